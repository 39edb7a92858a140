"""``physfield benchmark``: ranks that know the intervals, the suite's worlds, a quick run
from the command line with its page in a real browser, resumption, and bad input refused
in one line before any episode runs."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from test_report import check_in_browser

from physfield import streams
from physfield.benchmark import Interval, World, rank, scores, select, worlds
from physfield.benchmark.leaderboard import Leaderboard, cells_of
from physfield.benchmark.suite import load_world
from physfield.errors import ArgumentError
from physfield.registry import controller


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "physfield.cli", "benchmark", *args],
        capture_output=True,
        text=True,
    )


def test_overlapping_intervals_share_a_place_and_one_apart_does_not() -> None:
    intervals = {
        "best": Interval(0.95, 0.93, 0.97),
        "beside it": Interval(0.92, 0.90, 0.94),  # overlaps the best: first too
        "apart": Interval(0.80, 0.78, 0.82),  # worse, intervals apart
        "next to apart": Interval(0.79, 0.70, 0.88),  # overlaps "apart", not the best
        "last": Interval(0.50, 0.50, 0.50),
    }
    places = rank(intervals, higher=True)
    assert places == {"best": 1, "beside it": 1, "apart": 3, "next to apart": 3, "last": 5}
    # Less is better: the same intervals upside down.
    times = {k: Interval(-v.mean, -v.hi, -v.lo) for k, v in intervals.items()}
    assert rank(times, higher=False) == places
    score = scores(intervals, higher=True)
    assert score["best"] == 1.0 and score["apart"] == pytest.approx(0.80 / 0.95)
    seconds = {"fast": Interval(60, 55, 65), "slow": Interval(120, 118, 122)}
    assert scores(seconds, higher=False) == {"fast": 1.0, "slow": 0.5}


def test_a_measure_that_breaks_ties_ranks_within_a_shared_place_only() -> None:
    found = {
        "a": Interval(1.0, 1.0, 1.0),
        "b": Interval(1.0, 1.0, 1.0),
        "c": Interval(0.6, 0.5, 0.7),
    }
    time = {"a": Interval(150, 140, 160), "b": Interval(100, 95, 105), "c": Interval(10, 9, 11)}
    # a and b tie on found; b finds them sooner; c, found less, stays third however fast.
    assert rank(found, True, time, then_higher=False) == {"b": 1, "a": 2, "c": 3}


def test_cells_hold_mean_interval_rank_score_and_what_is_shown_beside() -> None:
    world = World("w", "a world", "", "coverage_fraction", ("time_to_90",), None, 30.0, False)
    values = {
        "x": {"coverage_fraction": np.array([0.9, 1.0, 0.95]), "time_to_90": np.array([50.0] * 3)},
        "y": {"coverage_fraction": np.array([0.5, 0.52, 0.51]), "time_to_90": np.array([99.0] * 3)},
    }
    cells = cells_of(world, values)
    assert cells["x"].rank == 1 and cells["y"].rank == 2
    assert cells["x"].interval.mean == pytest.approx(0.95) and cells["x"].n == 3
    assert cells["y"].score == pytest.approx(0.51 / 0.95)
    assert cells["y"].beside == {"time_to_90": 99.0}
    board = Leaderboard([world], {"w": cells})
    summary = board.summary()
    assert (summary["x"].wins, summary["x"].ties, summary["x"].losses) == (1, 0, 0)
    assert (summary["y"].wins, summary["y"].losses) == (0, 1)
    md = board.markdown()
    assert "**0.950 [" in md and "(2)" in md and "1 / 0 / 0" in md


def test_the_suite_is_every_world_the_benchmark_promises_on_its_own_seed_stream() -> None:
    suite = worlds()
    names = [w.name for w in suite]
    for name in (
        "square",
        "square-failures",
        "random-maps",
        "floor-plans",
        "sensed-floor-plans",
        "sensed-local-failures",
        "square-local",
        "drifting-targets",
        "evasive-targets",
        "patrol",
        "traffic",
        "office",
        "search-area",
        "swarm",
    ):
        assert name in names
    assert [w.name for w in select(None, quick=True)] == [n for n in names if n != "swarm"]
    for w in suite:
        data = tomllib.loads(w.text)
        assert data["seed_stream"] == "benchmark" and data["seeds"] == 30, w.name
    # No other experiment or evolution draws the benchmark's tag.
    tags = [getattr(streams, n) for n in streams.__all__ if n.isupper()]
    assert tags.count(streams.BENCHMARK) == 1


def test_every_world_runs_every_sweeping_baseline_that_applies_and_its_shipped_field() -> None:
    for world in select(None, quick=False):
        exp = load_world(world, None, False, [])
        labels = [spec.label for spec in exp.controllers]
        assert labels[0].startswith("evolved field"), world.name
        cfg = next(iter(exp.configs.values()))
        kinds = {spec.kind for spec in exp.controllers}
        assert "frontier" in kinds and "correlated-walk" in kinds, world.name
        assert ("greedy-search" in kinds) == (cfg.targets.count > 0), world.name
        assert ("cyclic-patrol" in kinds) == (cfg.sensing.obstacles == "known"), world.name
        assert all(controller(k).sweeps for k in kinds), world.name
        replanning = any(label.endswith("(replan)") for label in labels)
        assert replanning == (cfg.agents.failures > 0), world.name


def test_a_quick_benchmark_writes_its_leaderboard_and_page(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    result = run_cli(
        "--quick",
        "--worlds",
        "square,patrol",
        "--seeds",
        "2",
        "--out",
        str(out),
        "--genome",
        "again=shipped:coverage",
    )
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader((out / "leaderboard.csv").open()))
    by_world = {w: [r for r in rows if r["world"] == w] for w in ("square", "patrol")}
    labels = [r["controller"] for r in by_world["patrol"]]
    assert labels[:2] == ["again", "evolved field"] and "cyclic-patrol" in labels
    for r in rows:
        assert r["n"] == "2" and float(r["ci_lo"]) <= float(r["mean"]) <= float(r["ci_hi"])
        assert 0 < float(r["score"]) <= 1 and int(r["rank"]) >= 1
    patrol = {r["controller"]: r for r in by_world["patrol"]}
    assert patrol["cyclic-patrol"]["measure"] == "idleness_worst"
    md = (out / "leaderboard.md").read_text()
    assert "wins / ties / losses" in md and "commit" in md and "patrol, 10 min" in md
    for world in ("square", "patrol"):
        folder = out / "worlds" / world
        assert (folder / "results.csv").exists() and (folder / "world.json").exists()
    page = (out / "report.html").read_text()
    assert "physfield benchmark" in page and "hsl(" in page
    check_in_browser(out / "report.html", tmp_path)


def test_resume_keeps_the_worlds_done_and_runs_what_changed(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    first = run_cli("--quick", "--worlds", "square", "--out", str(out))
    assert first.returncode == 0, first.stderr
    record = out / "worlds" / "square" / "world.json"
    before = record.read_bytes()
    episodes = (out / "worlds" / "square" / "episodes.csv").read_bytes()
    # Without --resume a used folder is refused, and nothing in it changes.
    again = run_cli("--quick", "--worlds", "square", "--out", str(out))
    assert again.returncode == 2 and "--resume" in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1
    resumed = run_cli("--quick", "--worlds", "square,patrol", "--out", str(out), "--resume")
    assert resumed.returncode == 0, resumed.stderr
    assert "square: done (kept from before)" in resumed.stderr
    assert (out / "worlds" / "square" / "episodes.csv").read_bytes() == episodes
    assert (out / "worlds" / "patrol" / "world.json").exists()
    # Other seeds: the world runs again.
    more = run_cli("--quick", "--worlds", "square", "--seeds", "4", "--out", str(out), "--resume")
    assert more.returncode == 0, more.stderr
    assert record.read_bytes() != before
    assert json.loads(record.read_text())["seeds"].__len__() == 4


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--worlds", "moon"], "--worlds moon: choose from square"),
        (["--genome", "noequals"], "--genome noequals: must be LABEL=RUN"),
        (["--genome", "x=runs/none-such"], "--genome runs/none-such: does not exist"),
        (["--genome", "x=shipped:nope"], "--genome shipped:nope: no genome ships"),
        (["--seeds", "0"], "--seeds"),
    ],
)
def test_bad_input_is_one_line_naming_the_flag_and_writes_nothing(
    tmp_path: Path, args: list[str], words: str
) -> None:
    out = tmp_path / "bench"
    result = run_cli("--quick", *args, "--out", str(out))
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], result.stderr
    assert not out.exists()


def test_select_names_the_unknown_world() -> None:
    with pytest.raises(ArgumentError, match="attic"):
        select(["square", "attic"], quick=False)


def test_a_profiled_episode_splits_its_time_into_stages() -> None:
    import physfield as pf
    from physfield import _core
    from physfield.world_costs import compared, measure

    cfg = pf.Config.preset("rooms").with_overrides({"episode.duration": 10.0})
    genome = np.random.default_rng(2).standard_normal(pf.genome_size(cfg))
    total, flown, stages = _core.profile_episode(cfg.core(), genome, 5)
    assert flown == 10.0  # the whole duration: nothing stops this episode early
    names = [name for name, _ in stages]
    assert names == ["rapier", "policy", "field", "controller", "coverage", "sensing"]
    assert all(s >= 0 for _, s in stages) and sum(s for _, s in stages) <= total
    assert dict(stages)["field"] > 0 and dict(stages)["rapier"] > 0
    m = measure(cfg, genome, [5])
    assert m["ms_per_agent_minute"] > 0 and abs(sum(m["shares"].values()) - 1.0) < 1e-9
    now = {"w": {"field": m}}
    assert compared(now, now) == {"w": {"field": 1.0}}


def test_a_world_no_controller_finished_ranks_all_of_them_and_nan_last() -> None:
    nan = float("nan")
    intervals = {
        "a": Interval(nan, nan, nan),
        "b": Interval(3.0, 2.0, 4.0),
        "c": Interval(nan, nan, nan),
    }
    places = rank(intervals, higher=False)
    assert places["b"] == 1 and places["a"] == 2 and places["c"] == 3
