"""The command line: episodes written to disk, one-line errors, nothing clobbered."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import click
import numpy as np

import physfield as pf


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "physfield.cli", *args], capture_output=True, text=True
    )


def test_simulate_writes_an_episode(tmp_path: Path) -> None:
    out = tmp_path / "ep"
    result = run(
        "simulate", "--random", "--seed", "4", "--set", "episode.duration=5", "--out", str(out)
    )
    assert result.returncode == 0, result.stderr
    ep = pf.Episode.load(out / "episode.npz")
    assert ep.seed == 4 and ep.genome is not None and ep.config.episode.duration == 5
    assert f"coverage {ep.coverage_m2:.1f}" in result.stdout


def test_simulate_runs_a_genome_file(tmp_path: Path) -> None:
    genome = np.random.default_rng(0).standard_normal(19)
    np.savez(tmp_path / "best.npz", genome=genome)
    out = tmp_path / "ep"
    args = ["--genome", str(tmp_path / "best.npz"), "--set", "episode.duration=5"]
    result = run("simulate", *args, "--out", str(out))
    assert result.returncode == 0, result.stderr
    cfg = pf.Config.preset("paper").with_overrides({"episode.duration": 5.0})
    assert (
        pf.Episode.load(out / "episode.npz").coverage_m2 == pf.simulate(cfg, genome, 0).coverage_m2
    )


def test_bad_config_value_is_one_line_and_writes_nothing(tmp_path: Path) -> None:
    out = tmp_path / "ep"
    result = run("simulate", "--set", "agents.count=0", "--out", str(out))
    assert result.returncode == 2
    assert result.stderr.strip() == "error: config agents.count: must be in [1, 10000], got 0"
    assert not out.exists()


def _commands(group: click.Group, path: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    out = []
    for name, command in group.commands.items():
        if isinstance(command, click.Group):
            out += _commands(command, (*path, name))
        else:
            out.append((*path, name))
    return out


def test_every_option_of_every_command_says_what_it_does() -> None:
    from physfield.cli import cli

    commands = _commands(cli)
    assert ("simulate",) in commands and ("experiment", "rooms") in commands
    for path in commands:
        command = cli
        for name in path:
            command = command.commands[name]  # type: ignore[attr-defined]
        for param in command.params:
            if isinstance(param, click.Option):
                assert (param.help or "").strip(), f"physfield {' '.join(path)} {param.opts[0]}"
    # And --help prints them, here for the command a newcomer runs first.
    result = run("simulate", "--help")
    assert result.returncode == 0
    for option in ("--preset", "--config", "--set", "--genome", "--random", "--seed", "--out"):
        assert option in result.stdout
