"""Experiments as data: an experiment file runs every condition × controller on the same
held-out seeds, writes its table, episodes, summary and figure, refuses a bad file in one
line before any episode, and keeps the conditions done when interrupted."""

from __future__ import annotations

import csv
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield import streams
from physfield.backend import LocalBackend
from physfield.compare import ControllerSpec
from physfield.experiments.runner import load_experiment, run_experiment
from physfield.files import FileFormatError

# The issue's own example, shortened: a sweep of two radio ranges, three controllers.
EXAMPLE = """
base = "coverage"
seeds = 3
duration = 6.0
controllers = ["coverage-field", "pherphys", "physfield:cov.npz"]
against = "coverage-field"
[sweep]
"comms.mode" = ["local"]
"comms.range" = [1.0, 5.0]
"""


def write(folder: Path, text: str, name: str = "sweep.toml") -> Path:
    cfg = pf.Config.preset("coverage")
    genome = np.random.default_rng(1).standard_normal(pf.genome_size(cfg))
    np.savez(folder / "cov.npz", genome=genome)
    (folder / name).write_text(text)
    return folder / name


def rows(path: Path) -> list[dict[str, str]]:
    with open(path) as f:
        return list(csv.DictReader(f))


def test_a_sweep_runs_every_condition_and_controller_on_the_same_seeds(tmp_path: Path) -> None:
    file = write(tmp_path, EXAMPLE)
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "experiment", "run", str(file), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    # Progress per episode, a line each away from a terminal.
    assert "1/18 episodes" in result.stderr and "18/18 episodes" in result.stderr
    assert "condition 2/2" in result.stderr
    table = rows(out / "results.csv")
    assert [(r["condition"], r["controller"]) for r in table] == [
        (f"comms.mode=local, comms.range={r}", c)
        for r in ("1.0", "5.0")
        for c in ("coverage-field", "pherphys", "physfield:cov.npz")
    ]
    # A row's mean is the mean of those episodes, as simulate gives them.
    exp = load_experiment(file)
    cfg = exp.base.with_overrides({"comms.mode": "local", "comms.range": 5.0})
    cfg = cfg.with_overrides({"controller.kind": "coverage-field"})
    direct = np.mean([pf.simulate(cfg, None, s).coverage_fraction for s in exp.seeds])
    assert float(table[3]["coverage_fraction_mean"]) == pytest.approx(direct, abs=1e-12)
    assert len(rows(out / "episodes.csv")) == 18
    md = (out / "results.md").read_text()
    assert "**comms.mode=local, comms.range=5.0**" in md and "Against coverage-field" in md
    assert (out / "results.png").stat().st_size > 0


def test_worlds_replanning_twins_tuned_baselines_and_failures_in_a_file(tmp_path: Path) -> None:
    text = """
base = "rooms-30s"
seeds = 2
duration = 4.0
with_failures = true
controllers = [
    "lawnmower",
    "lawnmower (replan)",
    { label = "pherphys (ring)", kind = "pherphys", set = { "field.border_weight" = 100.0 } },
]
[conditions."floor plans"]
[conditions.office]
area = "office"
"""
    exp = load_experiment(write(tmp_path, text))
    assert list(exp.conditions) == [
        "floor plans, no failures",
        "floor plans, 2 of 5 agents fail",
        "office, no failures",
        "office, 2 of 5 agents fail",
    ]
    assert exp.configs["office, no failures"].area == pf.Config.preset("office").area
    assert exp.configs["floor plans, 2 of 5 agents fail"].agents.failures == 2
    specs = {s.label: s.overrides for s in exp.controllers}
    assert specs["lawnmower (replan)"] == (("controller.lawnmower.replan", True),)
    assert specs["pherphys (ring)"] == (("field.border_weight", 100.0),)
    results = run_experiment(exp, tmp_path / "out", figure=False)
    office = results["office, 2 of 5 agents fail"]["lawnmower"]
    again = pf.simulate(
        exp.configs["office, 2 of 5 agents fail"].with_overrides({"controller.kind": "lawnmower"}),
        None,
        office[0].seed,
    )
    assert office[0].coverage_m2 == again.coverage_m2


def test_the_shipped_experiments_are_files_the_runner_reads() -> None:
    from physfield.experiments import comms
    from physfield.experiments.runner import shipped
    from physfield.registry import controller

    cfg = pf.Config.preset("maps-30s")
    field = ControllerSpec("evolved field", "physfield", np.zeros(pf.genome_size(cfg)))
    failures = shipped("failures", cfg, [field], seeds=3)
    maps = shipped("maps", cfg, [field], seeds=3)
    labels = [s.label for s in failures.controllers]
    assert labels[:2] == ["evolved field", "coverage-field"] and labels[-1] == "lawnmower (replan)"
    # The maps experiment runs the failures experiment's baselines that sweep.
    sweeping = [s.label for s in failures.controllers if controller(s.kind).sweeps]
    assert [s.label for s in maps.controllers] == sweeping
    assert list(failures.conditions) == ["no failures", "2 of 5 agents fail"]
    assert failures.seeds == [int(s) for s in streams.seeds(0, streams.FAILURES, 3)]
    # The comms file's conditions are its settings, global first; the base's own is added.
    local = pf.Config.preset("local-30s").with_overrides({"comms.range": 3.0})
    assert comms.settings(local)[0] == comms.Setting() and len(comms.GRID) == 16
    assert comms.settings(local)[-1] == comms.Setting(3.0, local.comms.loss)
    rooms = shipped("rooms", pf.Config.preset("rooms-30s"), [field], 2, drop=("office",))
    assert {p[0] for p in rooms.parts.values()} == {"floor plans"}


def test_conditions_and_a_sweep_combine(tmp_path: Path) -> None:
    exp = load_experiment(
        write(
            tmp_path,
            """
base = "paper"
controllers = ["lawnmower"]
[conditions.calm]
"agents.noise" = 0.0
[conditions.failing]
"agents.failures" = 2
[sweep]
"agents.count" = [3, 5]
""",
        )
    )
    assert exp.conditions == {
        "calm, agents.count=3": {"agents.noise": 0.0, "agents.count": 3},
        "calm, agents.count=5": {"agents.noise": 0.0, "agents.count": 5},
        "failing, agents.count=3": {"agents.failures": 2, "agents.count": 3},
        "failing, agents.count=5": {"agents.failures": 2, "agents.count": 5},
    }
    assert len(exp.seeds) == 10 and exp.measures == ("coverage_fraction", "time_to_90")


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('base = "paper"\ncontrollers = ["lawnmower"]\nsede = 3\n', "unknown key 'sede'"),
        ('base = "nowhere"\ncontrollers = ["lawnmower"]\n', "base: 'nowhere' is neither"),
        ('base = "paper"\ncontrollers = ["sweeper"]\n', "controllers: 'sweeper' is unknown"),
        ('base = "paper"\ncontrollers = ["physfield"]\n', "physfield needs a genome"),
        ('base = "paper"\nseeds = 1\ncontrollers = ["lawnmower"]\n', "seeds: must be an integer"),
        (
            'base = "paper"\ncontrollers = ["lawnmower"]\n[sweep]\n"agents.count" = [0]\n',
            "condition 'agents.count=0': config agents.count: must be in [1, 10000]",
        ),
        ('base = "paper"\ncontrollers = ["lawnmower"]\nmeasures = ["speed"]\n', "measures"),
        ('base = "paper"\ncontrollers = [\n', "is not TOML"),
        ('base = "paper"\ncontrollers = ["stico (replan)"]\n', "stico does not replan"),
        ('base = "paper"\ncontrollers = ["stico"]\nseed_stream = "mine"\n', "seed_stream"),
        (
            'base = "paper"\ncontrollers = ["stico"]\n[conditions.x]\narea = "attic"\n',
            "area must name a preset",
        ),
        (
            'base = "paper"\ncontrollers = [{ label = "x", kind = "physfield" }]\n',
            "x: a genome (genome = FILE_OR_RUN) for physfield alone",
        ),
        (
            'base = "paper"\n'
            'controllers = [{ label = "x", kind = "physfield", genome = "shipped:nope" }]\n',
            "controllers: shipped:nope: no genome ships for that recipe",
        ),
    ],
)
def test_a_bad_file_is_one_line_and_runs_nothing(tmp_path: Path, text: str, words: str) -> None:
    file = write(tmp_path, text)
    with pytest.raises(FileFormatError) as err:
        load_experiment(file)
    message = str(err.value)
    assert words in message and str(file) in message and "\n" not in message, message
    out = tmp_path / "out"
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "experiment", "run", str(file), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert result.returncode != 0 and result.stderr.count("\n") == 1, result.stderr
    assert not out.exists()


class StopsAtSecondCondition(LocalBackend):
    """A backend that is interrupted (Ctrl-C) when the second condition starts."""

    def __init__(self) -> None:
        super().__init__()
        self.calls = 0

    def simulate_many(self, jobs: Sequence[object], progress: object = None) -> list[pf.Episode]:
        self.calls += 1
        if self.calls > 1:  # one call a condition
            raise KeyboardInterrupt
        return super().simulate_many(jobs, progress)  # type: ignore[arg-type]


def test_an_interrupted_run_keeps_the_conditions_done(tmp_path: Path) -> None:
    text = 'base = "paper-30s"\nseeds = 2\nduration = 3.0\ncontrollers = ["lawnmower", "stico"]\n'
    exp = load_experiment(write(tmp_path, text + '[sweep]\n"agents.count" = [2, 3, 4]\n'))
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_experiment(exp, out, StopsAtSecondCondition())
    table = rows(out / "results.csv")
    assert [(r["condition"], r["controller"]) for r in table] == [
        ("agents.count=2", "lawnmower"),
        ("agents.count=2", "stico"),
    ]
    assert not list(out.glob(".*.tmp"))  # no half-written file left behind
