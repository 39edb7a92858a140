"""Reliability and security: no pickle anywhere, one line for every bad file, NaN refused
by name, disk faults, one writer per run, Ctrl-C, and crafted files that must not run."""

from __future__ import annotations

import errno
import fcntl
import os
import pickle
import re
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_evolve import cli, reproducible, small_cfg

import physfield as pf
import physfield.evolve as evolve_module
import physfield.run_state as run_state
from physfield.cli.progress import STOPPING
from physfield.evolve import RunError, evolve
from physfield.files import FileFormatError

PACKAGE = Path(pf.__file__).parent


def test_the_package_never_unpickles() -> None:
    offenders = []
    for path in PACKAGE.rglob("*.py"):
        text = path.read_text()
        uses_pickle = re.search(
            r"^\s*(import|from)\s+(c?pickle|cloudpickle|dill|shelve)\b", text, re.M
        )
        if uses_pickle or re.search(r"pickle\.loads?\(|allow_pickle\s*=\s*True", text):
            offenders.append(path.name)
        if "torch.load(" in text and "weights_only=True" not in text:
            offenders.append(f"{path.name} (torch.load)")
    assert offenders == []


class _Payload:
    """Unpickling this creates the marker file: proof that code ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):  # type: ignore[no-untyped-def]
        return (os.system, (f"touch {self.marker}",))


def _hostile(path: Path, marker: Path) -> None:
    path.write_bytes(pickle.dumps(_Payload(marker)))


def _one_line_refusal(result: subprocess.CompletedProcess[str], *words: str) -> None:
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.stderr
    for w in words:
        assert w in lines[0], lines[0]


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    run = tmp_path_factory.mktemp("runs") / "run"
    evolve(small_cfg(), run)
    return run


def _snapshot(folder: Path) -> dict[str, bytes]:
    """Every file's bytes, but the lock's (it names the last process that held it)."""
    files = (p for p in folder.rglob("*") if p.is_file() and p.name != ".lock")
    return {str(p.relative_to(folder)): p.read_bytes() for p in files}


def test_crafted_pickles_never_run(tmp_path: Path, finished_run: Path) -> None:
    marker = tmp_path / "pwned"
    # A run whose checkpoint is a pickle, resumed.
    run = tmp_path / "run"
    evolve(small_cfg(**{"evolution.generations": 2}), run)
    (run / "summary.json").unlink()
    _hostile(run / "checkpoint.npz", marker)
    _one_line_refusal(cli("evolve", "--resume", str(run)), "checkpoint", "pickled")
    # best.npz of a run, as a genome for simulate and for plot.
    for name in ("best.npz",):
        _hostile(run / name, marker)
    _one_line_refusal(
        cli("simulate", "--genome", str(run), "--out", str(tmp_path / "e")), "best.npz"
    )
    # A genome file, .npy and .npz.
    for suffix in (".npy", ".npz"):
        genome = tmp_path / f"genome{suffix}"
        _hostile(genome, marker)
        result = cli("simulate", "--genome", str(genome), "--out", str(tmp_path / "e"))
        _one_line_refusal(result, "genome file", "pickled")
    # An episode file, plotted and animated.
    episode = tmp_path / "episode.npz"
    _hostile(episode, marker)
    _one_line_refusal(cli("plot", str(episode)), "episode file", "pickled")
    _one_line_refusal(cli("animate", str(episode), "--out", str(tmp_path / "a.gif")), "pickled")
    # An old-style checkpoint.pkl is not even opened.
    old = tmp_path / "old"
    evolve(small_cfg(**{"evolution.generations": 2}), old)
    (old / "summary.json").unlink()
    (old / "checkpoint.npz").unlink()
    _hostile(old / "checkpoint.pkl", marker)
    _one_line_refusal(cli("evolve", "--resume", str(old)), "checkpoint.pkl", "never read")
    assert not marker.exists()
    assert not (tmp_path / "e").exists()


def _break(path: Path, how: str) -> None:
    data = path.read_bytes()
    if how == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif how == "garbage":
        path.write_bytes(os.urandom(len(data)))
    elif how == "empty":
        path.write_bytes(b"")


@pytest.mark.parametrize("how", ["truncated", "garbage", "empty", "missing"])
def test_every_bad_file_is_one_line_and_changes_nothing(tmp_path: Path, how: str) -> None:
    run = tmp_path / "run"
    evolve(small_cfg(**{"evolution.generations": 2}), run)
    pf.simulate(small_cfg(), None, 1).save(tmp_path / "ep" / "episode.npz")
    (run / "summary.json").unlink()
    cases = [
        ("checkpoint.npz", ["evolve", "--resume", str(run)], "checkpoint"),
        ("best.npz", ["simulate", "--genome", str(run), "--out", str(tmp_path / "x")], "best.npz"),
        ("config.toml", ["evolve", "--resume", str(run)], "config.toml"),
    ]
    for name, args, words in cases:
        target = run / name
        saved = target.read_bytes()
        if how == "missing":
            target.unlink()
        else:
            _break(target, how)
        before = _snapshot(tmp_path)
        result = cli(*args)
        if not (how == "missing" and name == "checkpoint.npz"):
            # (A run without a checkpoint resumes from the start, which is correct.)
            _one_line_refusal(result, words)
            assert _snapshot(tmp_path) == before
        target.write_bytes(saved)
    episode = tmp_path / "ep" / "episode.npz"
    if how == "missing":
        episode.unlink()
        assert cli("plot", str(episode)).returncode == 2
    else:
        _break(episode, how)
        _one_line_refusal(cli("plot", str(episode)), "episode file")
        with pytest.raises(FileFormatError, match="episode file"):
            pf.Episode.load(episode)


def test_checkpoint_of_another_version_or_config_is_refused(tmp_path: Path) -> None:
    import json

    run = tmp_path / "run"
    evolve(small_cfg(**{"evolution.generations": 2}), run)
    (run / "summary.json").unlink()
    ckpt = run / "checkpoint.npz"
    with np.load(ckpt, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    state = json.loads(str(arrays["state_json"]))
    for key, value, words in [
        ("version", 99, "format version 99"),
        ("config_hash", "0" * 16, "another config"),
        ("format", "zip", "not a PhysField checkpoint"),
    ]:
        bad = {**state, key: value}
        np.savez(ckpt, **{**arrays, "state_json": np.array(json.dumps(bad))})
        _one_line_refusal(cli("evolve", "--resume", str(run)), "checkpoint", words)
    np.savez(ckpt, **arrays)
    assert cli("evolve", "--resume", str(run), "--quiet").returncode == 0


def test_history_npz_and_policy_json_bad_files(tmp_path: Path, finished_run: Path) -> None:
    from physfield.evolve import generation_best
    from physfield.files import read_policy_json

    (tmp_path / "history.npz").write_bytes(b"PK\x03\x04 not really")
    with pytest.raises(FileFormatError, match="history"):
        generation_best(tmp_path, 0)
    (tmp_path / "p.json").write_text('{"format": "physfield-policy/1", "genome": [1, "x"]}')
    with pytest.raises(FileFormatError, match="finite numbers"):
        read_policy_json(tmp_path / "p.json")
    (tmp_path / "p.json").write_text("{not json")
    with pytest.raises(FileFormatError, match="not JSON"):
        read_policy_json(tmp_path / "p.json")
    _one_line_refusal(
        cli("simulate", "--genome", str(tmp_path / "p.json"), "--out", str(tmp_path / "o")),
        "policy file",
    )
    (finished_run / "history.csv").read_text()  # the fixture's run is fine
    bad_run = tmp_path / "badrun"
    bad_run.mkdir()
    for name in ("config.toml", "best.npz"):
        (bad_run / name).write_bytes((finished_run / name).read_bytes())
    (bad_run / "history.csv").write_text("generation,mean\n0,abc\n")
    _one_line_refusal(cli("plot", str(bad_run)), "history")


@pytest.mark.parametrize(
    ("source", "value"),
    [("python", float("nan")), ("python", float("-inf")), ("toml", "nan"), ("set", "inf")],
)
def test_non_finite_config_values_are_named(tmp_path: Path, source: str, value: object) -> None:
    message = "config agents.noise: must be a finite number"
    if source == "python":
        with pytest.raises(pf.ConfigError, match=message):
            pf.Config.preset("paper").with_overrides({"agents.noise": value})
        return
    args = ["--set", f"agents.noise={value}"]
    if source == "toml":
        (tmp_path / "c.toml").write_text(f"[agents]\nnoise = {value}\n")
        args = ["--config", str(tmp_path / "c.toml")]
    result = cli("simulate", *args, "--out", str(tmp_path / "o"))
    _one_line_refusal(result, "agents.noise: must be a finite number")


def test_overlapping_start_positions_are_refused() -> None:
    with pytest.raises(pf.ConfigError, match=r"start_positions\[1\]: is closer than two radii"):
        pf.Config.preset("paper").with_overrides(
            {"agents.count": 2, "agents.start_positions": [[5.0, 5.0], [5.3, 5.0]]}
        )
    with pytest.raises(pf.ConfigError, match=r"start_positions\[0\]: overlaps area.obstacles"):
        pf.Config.from_dict(
            {
                "area": {"obstacles": [{"kind": "circle", "center": [5, 5], "radius": 1}]},
                "agents": {"count": 1, "start_positions": [[5.0, 5.5]]},
            }
        )


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS])
def test_a_failing_disk_stops_the_run_and_keeps_the_checkpoint(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, code: int
) -> None:
    whole = tmp_path / "whole"
    evolve(small_cfg(), whole)
    run = tmp_path / "run"
    real = evolve_module.atomic_write
    calls = {"n": 0}

    def failing(path: Path, write):  # type: ignore[no-untyped-def]
        calls["n"] += 1
        if calls["n"] > 11:  # config.toml, then 4 files per generation: fail in generation 3
            raise OSError(code, os.strerror(code), str(path))
        real(path, write)

    # The loop writes config.toml and the summary, run_state the generation's files.
    for module in (evolve_module, run_state):
        monkeypatch.setattr(module, "atomic_write", failing)
    with pytest.raises(RunError, match=r"cannot write .*the last checkpoint is intact"):
        evolve(small_cfg(), run)
    kept = (run / "checkpoint.npz").read_bytes()
    for module in (evolve_module, run_state):
        monkeypatch.setattr(module, "atomic_write", real)
    with np.load(run / "checkpoint.npz", allow_pickle=False) as data:
        assert '"generation": 2' in str(data["state_json"])
    assert kept  # whole, loadable, and resumable to the uninterrupted result
    evolve(small_cfg(), run, resume=True)
    assert reproducible(run) == reproducible(whole)


def test_a_second_writer_is_refused_with_the_holders_pid(tmp_path: Path) -> None:
    run = tmp_path / "run"
    evolve(small_cfg(**{"evolution.generations": 2}), run)
    (run / "summary.json").unlink()
    before = _snapshot(run)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import fcntl, os, sys, time\n"
            f"fd = os.open({str(run / '.lock')!r}, os.O_RDWR)\n"
            "fcntl.flock(fd, fcntl.LOCK_EX)\n"
            "os.ftruncate(fd, 0); os.write(fd, f'{os.getpid()}\\n'.encode())\n"
            "print('locked', flush=True); time.sleep(30)\n",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        for args in (["--resume", str(run)], ["--preset", "paper-30s", "--out", str(run)]):
            _one_line_refusal(cli("evolve", *args), f"pid {holder.pid}", "is writing this run")
        assert _snapshot(run) == before
    finally:
        holder.kill()
        holder.wait()
    # The OS released the dead holder's lock: the run resumes.
    assert cli("evolve", "--resume", str(run), "--quiet").returncode == 0
    fd = os.open(run / ".lock", os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # nobody holds it any more
    os.close(fd)


def _start_long_run(out: Path) -> subprocess.Popen[str]:
    # 2-minute episodes: a generation lasts long enough for a second Ctrl-C to land in it.
    args = ["--preset", "paper", "--population", "16", "--generations", "12"]
    args += ["--set", "evolution.test_seeds=2"]
    return subprocess.Popen(
        [sys.executable, "-m", "physfield.cli", "evolve", *args, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.parametrize("presses", [1, 2])
def test_ctrl_c_stops_cleanly_and_resumes_identically(tmp_path: Path, presses: int) -> None:
    proc = _start_long_run(tmp_path / "cut")
    assert proc.stdout is not None
    # Every step waits on a line the process prints, never on the clock.
    assert proc.stdout.readline().startswith("generation")  # the first generation is written
    proc.send_signal(signal.SIGINT)
    assert proc.stderr is not None
    seen = ""
    if presses == 2:
        # The second press once the first is acknowledged, while a generation computes.
        while STOPPING not in seen:
            line = proc.stderr.readline()
            assert line, f"the process ended before acknowledging Ctrl-C: {seen}"
            seen += line
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    err = seen + err
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    if presses == 1:
        assert f"--resume {tmp_path / 'cut'}" in err
    else:
        # At once; or, if the generation ended just before the second press, the clean stop.
        assert "stopped;" in err or "interrupted" in err
    assert not (tmp_path / "cut" / "summary.json").exists()
    assert not list((tmp_path / "cut").glob(".*.tmp"))
    resumed = cli("evolve", "--resume", str(tmp_path / "cut"), "--quiet")
    assert resumed.returncode == 0, resumed.stderr
    whole = _start_long_run(tmp_path / "whole")
    whole.communicate(timeout=300)
    assert reproducible(tmp_path / "cut") == reproducible(tmp_path / "whole")


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_a_runs_files_get_the_mode_open_would_give(tmp_path: Path, umask: int, mode: int) -> None:
    # A collaborator or a cluster job in the same group must be able to read the results.
    old = os.umask(umask)
    try:
        run = tmp_path / "run"
        evolve(small_cfg(**{"evolution.generations": 1}), run)
        pf.simulate(small_cfg(), None, 0).save(tmp_path / "episode.npz")
    finally:
        os.umask(old)
    files = [*run.iterdir(), tmp_path / "episode.npz"]
    assert {"best.npz", "config.toml", "history.csv", "checkpoint.npz"} <= {f.name for f in files}
    assert {f.name: f.stat().st_mode & 0o777 for f in files} == {f.name: mode for f in files}
