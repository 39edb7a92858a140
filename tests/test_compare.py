"""Baselines through the Python API and ``physfield compare``."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield.compare import (
    COMMS_METRICS,
    CONTROLLER_NOTES,
    METRICS,
    SENSING_METRICS,
    compare,
    markdown_table,
    parse_controllers,
)
from physfield.config import CONTROLLERS
from physfield.episode import DETECTION_METRICS, ENERGY_METRICS


@pytest.mark.parametrize("kind", CONTROLLERS)
def test_every_controller_runs_through_simulate_and_evaluate(kind: str) -> None:
    targets = 3 if pf.controllers()[CONTROLLERS.index(kind)].needs_targets else 0
    cfg = pf.Config.preset("paper").with_overrides(
        {"episode.duration": 6.0, "controller.kind": kind, "targets.count": targets}
    )
    genome = np.zeros(19) if kind == "physfield" else None
    ep = pf.simulate(cfg, genome, seed=2)
    assert ep.coverage_m2 > 0
    scores = pf.evaluate(cfg, None if genome is None else genome[None], [2])
    assert scores[0, 0] == ep.coverage_m2
    # Only the field controllers have a field to record.
    fields = ("physfield", "static-field", "coverage-field", "probability-field")
    assert (len(ep.field_times) > 0) == (kind in fields)


def test_metrics_of_an_episode() -> None:
    cfg = pf.Config.preset("paper").with_overrides(
        {
            "episode.duration": 60.0,
            "controller.kind": "lawnmower",
            "area.width": 6.0,
            "area.height": 6.0,
            "agents.count": 1,
        }
    )
    ep = pf.simulate(cfg, None, seed=0)
    m = ep.metrics()
    assert m["coverage_fraction"] == pytest.approx(1.0)
    assert 0 < m["time_to_50"] < m["time_to_90"] <= 60
    assert ep.coverage_curve[np.searchsorted(ep.times, m["time_to_50"])] >= 18
    assert 1.0 <= m["redundancy"] < 1.5
    assert math.isnan(
        pf.simulate(cfg.with_overrides({"episode.duration": 2.0}), None, 0).time_to(0.9)
    )


def test_compare_small_case_has_every_controller(tmp_path: Path) -> None:
    cfg = pf.Config.preset("paper").with_overrides({"episode.duration": 5.0})
    np.save(tmp_path / "g.npy", np.ones(19))
    names = (
        "physfield:"
        + str(tmp_path / "g.npy")
        + ",static-field,random-walk,correlated-walk,repulsive,pherphys,stico,lawnmower"
    )
    specs = parse_controllers(names)
    results = compare(cfg, specs, [1, 2, 3])
    assert len(results) == 8 and all(len(eps) == 3 for eps in results.values())
    table = markdown_table(results)
    for spec in specs:
        note = CONTROLLER_NOTES.get(spec.label)
        assert (f"| {spec.label} ({note}) |" if note else f"| {spec.label} |") in table
    assert "| repulsive (static deployment) |" in table
    # Same seeds: each controller's first episode is exactly simulate() on seed 1.
    lawn = cfg.with_overrides({"controller.kind": "lawnmower"})
    assert results["lawnmower"][0].coverage_m2 == pf.simulate(lawn, None, 1).coverage_m2
    assert "nan" not in table


def test_compare_cli_writes_csv_table_and_figure(tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    args = [
        "--controllers",
        "static-field,lawnmower",
        "--seeds",
        "3",
        "--set",
        "episode.duration=5",
    ]
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", "compare", *args, "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "| lawnmower |" in result.stdout
    # Two tables: the paper's centre-cell metric, then a 1 m sensor.
    md = (out / "compare.md").read_text()
    assert md.index("sensor_radius = 0") < md.index("sensor_radius = 1 m")
    with open(out / "compare.csv") as f:
        rows = list(csv.DictReader(f))
    # A known world without targets, traffic, radios or batteries has none of their columns.
    left_out = (*DETECTION_METRICS, "moving_contacts", *SENSING_METRICS, *COMMS_METRICS)
    left_out += ENERGY_METRICS
    columns = {m for m in METRICS if m not in left_out}
    assert len(rows) == 12 and set(rows[0]) == {"controller", "sensor_radius", "seed", *columns}
    by_radius = {r: [x for x in rows if float(x["sensor_radius"]) == r] for r in (0.0, 1.0)}
    assert all(len(v) == 6 for v in by_radius.values())
    # A wider sensor never covers less on the same episode.
    for a, b in zip(by_radius[0.0], by_radius[1.0], strict=True):
        assert float(b["coverage_m2"]) >= float(a["coverage_m2"])
    for row in rows:
        assert not math.isnan(float(row["coverage_m2"]))
    assert (out / "coverage_over_time.png").exists()


def test_unknown_controller_is_refused() -> None:
    with pytest.raises(pf.ArgumentError, match="'sweeper': unknown"):
        parse_controllers("sweeper")
    with pytest.raises(pf.ArgumentError, match="needs a genome"):
        parse_controllers("physfield")


def test_stico_circles_at_the_tiling_radius_cover_more_than_small_ones() -> None:
    # The default radius tiles the square with the team's circles; 1.5 m circles leave
    # most of it between them.
    cfg = pf.Config.preset("paper").with_overrides({"controller.kind": "stico"})
    seeds = list(range(30))
    tiling = pf.evaluate(cfg, None, seeds)[0]
    small = pf.evaluate(cfg.with_overrides({"controller.stico.circle_radius": 1.5}), None, seeds)
    assert tiling.mean() > small[0].mean() + 100


def test_correlated_walk_is_the_full_speed_floor() -> None:
    cfg = pf.Config.preset("paper").with_overrides(
        {"controller.kind": "correlated-walk", "episode.duration": 60.0}
    )
    seeds = list(range(10))
    episodes = [pf.simulate(cfg, None, s) for s in seeds]
    mean_speed = np.mean([ep.distance_flown for ep in episodes]) / (60.0 * 5)
    assert mean_speed == pytest.approx(cfg.agents.max_speed, rel=0.05)
    walk = np.mean([ep.coverage_m2 for ep in episodes])
    noise = pf.evaluate(cfg.with_overrides({"controller.kind": "random-walk"}), None, seeds)
    assert walk > 2 * noise.mean()
