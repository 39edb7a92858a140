"""Obstacles found in flight (docs/maps.md#unknown-maps): the config, what an episode
knows of its map and its file, compare's columns, and what is refused by name."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield.compare import baseline_specs, compare, metrics_of
from physfield.errors import ConfigError

INPUTS = ["covered", "time_since_visit", "nearest_distance", "uncovered_nearby", "known"]


def _sensed(**overrides: object) -> pf.Config:
    base = {
        "sensing.obstacles": "sensed",
        "policy.inputs": INPUTS,
        "episode.duration": 30.0,
        "controller.kind": "correlated-walk",
    }
    return pf.Config.preset("maps").with_overrides({**base, **overrides})


def test_obstacles_are_known_by_default() -> None:
    assert pf.Config().sensing.obstacles == "known"
    ep = pf.simulate(pf.Config().with_overrides({"episode.duration": 2.0}), seed=1)
    assert ep.known_fraction == 1.0 and np.all(ep.known_curve == 1.0)


def test_a_sensed_episode_learns_its_map_and_keeps_the_curve(tmp_path: Path) -> None:
    ep = pf.simulate(_sensed(), seed=2)
    assert ep.known_curve.shape == ep.times.shape
    assert ep.known_curve[0] < ep.known_fraction == ep.known_curve[-1]
    assert np.all(np.diff(ep.known_curve) >= 0)
    m = ep.metrics()
    assert m["known_fraction"] == ep.known_fraction
    touches = ep.contacts["agent_wall"] + ep.contacts["agent_obstacle"]
    assert m["obstacle_contacts"] == pytest.approx(touches / (5 * 30.0 / 60.0))
    back = pf.Episode.load(ep.save(tmp_path / "ep.npz"))
    np.testing.assert_array_equal(back.known_curve, ep.known_curve)
    assert back.known_fraction == ep.known_fraction


def test_compare_shows_the_map_columns_only_for_sensed_maps() -> None:
    results = compare(_sensed(), baseline_specs(["correlated-walk", "stico"]), seeds=[1, 2])
    assert {"known_fraction", "obstacle_contacts"} <= set(metrics_of(results))
    known = compare(pf.Config.preset("maps"), baseline_specs(["stico"]), seeds=[1])
    assert "known_fraction" not in metrics_of(known)


@pytest.mark.parametrize(
    ("overrides", "named"),
    [
        ({"sensing.range": -1.0}, "sensing.range"),
        ({"sensing.obstacles": "guessed"}, "sensing.obstacles"),
    ],
)
def test_bad_sensing_is_refused_by_name(overrides: dict[str, object], named: str) -> None:
    with pytest.raises(ConfigError) as err:
        _sensed(**overrides)
    assert named in str(err.value) and "\n" not in str(err.value)


def test_on_sensed_floor_plans_the_field_goes_round_the_walls_it_has_found() -> None:
    cfg = pf.Config.preset("unknown-rooms").with_overrides(
        {"controller.kind": "coverage-field", "episode.duration": 60.0}
    )
    assert cfg.field.distance == "path"
    straight = cfg.with_overrides({"field.distance": "euclidean"})
    covered = [
        np.mean([pf.simulate(c, seed=s).coverage_fraction for s in (5, 6)]) for c in (cfg, straight)
    ]
    assert covered[0] > covered[1] + 0.1, covered


def test_with_local_comms_each_agent_holds_its_own_map_and_its_bytes_are_counted() -> None:
    local = {"comms.mode": "local", "comms.range": 3.0, "controller.kind": "frontier"}
    sensed = pf.simulate(_sensed(**local), seed=2)
    known = pf.simulate(_sensed(**local, **{"sensing.obstacles": "known"}), seed=2)
    cells = sensed.visits.size
    assert sensed.comms["message_bytes"] >= sensed.comms["messages"] * cells // 4
    assert sensed.comms["message_bytes"] > known.comms["message_bytes"]
    assert 0.0 < sensed.known_fraction < 1.0


def test_the_obstacle_inputs_run_on_a_sensed_map() -> None:
    cfg = _sensed(
        **{
            "policy.inputs": ["obstacle_distance", "coverable", "known"],
            "controller.kind": "physfield",
        }
    )
    genome = np.random.default_rng(2).standard_normal(pf.genome_size(cfg))
    first, again = (pf.simulate(cfg, genome, seed=4) for _ in range(2))
    assert first.coverage_fraction == again.coverage_fraction > 0.0
    assert first.known_fraction < 1.0


def test_the_lawnmower_replans_on_a_sensed_map_and_counts_it() -> None:
    known = pf.simulate(
        _sensed(**{"controller.kind": "lawnmower", "sensing.obstacles": "known"}), seed=3
    )
    sensed = pf.simulate(_sensed(**{"controller.kind": "lawnmower"}), seed=3)
    assert known.metrics()["replans"] == 0
    assert sensed.metrics()["replans"] > 0
    assert sensed.coverage_fraction > known.coverage_fraction - 0.05


def test_the_unknown_experiment_writes_its_table_and_figure(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    import subprocess
    import sys

    cfg = pf.Config.preset("unknown-maps")
    genome = np.random.default_rng(4).standard_normal(pf.genome_size(cfg))
    np.save(tmp_path / "g.npy", genome)
    out = tmp_path / "unknown"
    args = ["experiment", "unknown", "--set", "episode.duration=6", "--genome"]
    args += [str(tmp_path / "g.npy"), "--seeds", "2", "--out", str(out)]
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", *args], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    for name in ("unknown.csv", "unknown.md", "unknown.png", "report.html"):
        assert (out / name).stat().st_size > 0, name
    rows = (out / "unknown.csv").read_text().splitlines()
    # known and sensed × without and with failures × (the field and 7 baselines) × 2 seeds.
    assert len(rows) == 1 + 2 * 2 * 8 * 2
    assert rows[0].split(",")[4:] == [
        "coverage_fraction",
        "time_to_90",
        "obstacle_contacts",
        "known_fraction",
        "replans",
    ]
    md = (out / "unknown.md").read_text()
    assert "| lawnmower (replan) |" in md and "### 2 of 5 agents fail" in md
    assert "sensed coverage, evolved field against lawnmower: " in md
    # The known condition knows its whole map; the sensed one learns it.
    by = [r.split(",") for r in rows[1:]]
    assert all(float(r[7]) == 1.0 for r in by if r[0] == "known")
    assert all(float(r[7]) < 1.0 for r in by if r[0] == "sensed")


def test_the_unknown_experiment_needs_obstacles(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from physfield.cli import cli

    np.save(tmp_path / "g.npy", np.zeros(pf.genome_size(pf.Config())))
    args = ["experiment", "unknown", "--preset", "paper-30s", "--genome", str(tmp_path / "g.npy")]
    result = CliRunner().invoke(cli, args)
    assert result.exit_code == 2 and "needs obstacles" in result.output
