"""Targets (docs/targets.md): the config, an episode's detections and their file, the
detection fitness, compare's target columns, and bad input refused by name."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield.cli.compare import default_controllers
from physfield.compare import baseline_specs, compare, metrics_of
from physfield.episode import DETECTION_METRICS, coverage_curves
from physfield.errors import ConfigError


def _world(**overrides: object) -> pf.Config:
    base = {
        "targets.count": 4,
        "targets.motion": "random_walk",
        "episode.duration": 40.0,
        "controller.kind": "correlated-walk",
    }
    return pf.Config().with_overrides({**base, **overrides})


def test_targets_are_off_by_default_and_every_preset_of_them_is_valid() -> None:
    assert pf.Config().targets.count == 0
    for name in ("targets-30s", "targets-2min", "targets", "targets-evasive"):
        cfg = pf.Config.preset(name)
        # Training sees twenty targets an episode (a less noisy fitness), the tests five.
        assert cfg.targets.count == (
            20 if name.startswith("targets-") and "evasive" not in name else 5
        )
        assert cfg.episode.stop == "all_found"
        assert cfg.evolution.fitness == "detection"
        assert "target_probability" in cfg.policy.inputs
    assert pf.Config.preset("targets-evasive").targets.motion == "evasive"


def test_an_episode_reports_when_each_target_was_found(tmp_path: Path) -> None:
    ep = pf.simulate(_world(), seed=3)
    assert ep.detection_times.shape == (4,)
    found = ep.detection_times[~np.isnan(ep.detection_times)]
    assert len(found) > 0 and np.all((found > 0) & (found <= 40.0))
    m = ep.metrics()
    assert m["found_fraction"] == len(found) / 4
    assert m["time_to_first"] == found.min()
    # A target never found counts the end plus the penalty (40 + 60 s).
    censored = np.where(np.isnan(ep.detection_times), 100.0, ep.detection_times)
    assert m["detection_mean"] == pytest.approx(censored.mean())
    assert ep.detection_cost == pytest.approx(censored.mean())
    assert ep.targets_found(40.0) == len(found)
    back = pf.Episode.load(ep.save(tmp_path / "ep.npz"))
    np.testing.assert_array_equal(back.detection_times, ep.detection_times)
    assert back.ended_at == ep.ended_at == 40.0


def test_without_targets_the_target_metrics_are_left_out_of_compare() -> None:
    ep = pf.simulate(pf.Config().with_overrides({"episode.duration": 2.0}), seed=1)
    assert all(math.isnan(ep.metrics()[k]) for k in DETECTION_METRICS)
    assert not set(DETECTION_METRICS) & set(metrics_of({"x": [ep]}))
    assert "greedy-search" not in default_controllers(pf.Config(), None).split(",")
    with_targets = pf.Config.preset("targets")
    assert "greedy-search" in default_controllers(with_targets, None).split(",")


def test_compare_scores_the_searchers_on_the_same_targets() -> None:
    cfg = _world(**{"targets.detect_probability": 1.0})
    specs = baseline_specs(["greedy-search", "probability-field"])
    results = compare(cfg, specs, seeds=[5, 6])
    assert set(DETECTION_METRICS) <= set(metrics_of(results))
    for episodes in results.values():
        assert all(ep.detection_times.shape == (4,) for ep in episodes)


def test_a_stopped_episode_holds_its_coverage_to_the_longest() -> None:
    cfg = _world(
        **{
            "episode.stop": "all_found",
            "episode.duration": 400.0,
            "targets.detect_probability": 1.0,
            "targets.motion": "static",
            "controller.kind": "lawnmower",
        }
    )
    a, b = pf.simulate(cfg, seed=1), pf.simulate(cfg, seed=2)
    assert a.ended_at < 400.0 and b.ended_at < 400.0
    assert a.ended_at == np.nanmax(a.detection_times)
    times, curves = coverage_curves([a, b])
    assert len(times) == max(len(a.times), len(b.times))
    assert curves.shape == (2, len(times))
    short = int(np.argmin([len(a.times), len(b.times)]))
    assert curves[short, -1] == [a, b][short].coverage_curve[-1]


def test_evaluate_scores_minus_the_mean_time_to_detection() -> None:
    cfg = _world(**{"controller.kind": "physfield", "policy.inputs": ["target_probability"]})
    cfg = cfg.model_copy(update={"evolution": {"fitness": "detection"}})
    genome = np.linspace(-1, 1, pf.genome_size(cfg))
    scores = pf.evaluate(cfg, genome[None, :], seeds=[4])
    ep = pf.simulate(cfg, genome, seed=4)
    assert scores[0, 0] == pytest.approx(-ep.detection_cost)


@pytest.mark.parametrize(
    ("overrides", "named"),
    [
        ({"targets.count": -1}, "targets.count"),
        ({"targets.speed": -0.5}, "targets.speed"),
        ({"targets.detect_probability": 1.2}, "targets.detect_probability"),
        ({"targets.prior": "gaussian", "targets.center": [30.0, 5.0]}, "targets.center[0]"),
        ({"targets.motion": "teleport"}, "targets.motion"),
        ({"targets.count": 0, "controller.kind": "greedy-search"}, "controller.kind"),
        ({"targets.count": 0, "episode.stop": "all_found"}, "episode.stop"),
    ],
)
def test_bad_targets_are_refused_in_one_line_naming_the_key(
    overrides: dict[str, object], named: str
) -> None:
    with pytest.raises(ConfigError) as err:
        _world(**overrides)
    message = str(err.value)
    assert "\n" not in message
    assert named in message, message


def test_traffic_counts_contacts_with_moving_obstacles_per_agent_minute() -> None:
    cfg = pf.Config.preset("traffic").with_overrides({"episode.duration": 20.0})
    assert len(cfg.area.moving_obstacles) == 3
    ep = pf.simulate(cfg.with_overrides({"controller.kind": "lawnmower"}), seed=2)
    rate = ep.metrics()["moving_contacts"]
    assert rate == ep.contacts["agent_moving"] / (5 * 20.0 / 60.0)
    results = compare(cfg, baseline_specs(["correlated-walk"]), seeds=[1, 2])
    assert "moving_contacts" in metrics_of(results)
    # Without moving obstacles the column is left out, and the rate is NaN.
    still = pf.simulate(pf.Config().with_overrides({"episode.duration": 2.0}), seed=1)
    assert math.isnan(still.metrics()["moving_contacts"])
    assert "moving_contacts" not in metrics_of({"x": [still]})


def test_a_moving_obstacle_that_leaves_the_area_is_refused_by_name() -> None:
    moving = {"kind": "circle", "radius": 1.0, "waypoints": [[5.0, 5.0], [19.5, 5.0]]}
    with pytest.raises(ConfigError, match=r"area\.moving_obstacles\[0\]\.waypoints\[1\]: the ob"):
        pf.Config().with_overrides({"area.moving_obstacles": [moving]})
    start = {"agents.count": 1, "agents.start_positions": [[5.0, 5.0]]}
    with pytest.raises(ConfigError, match="starts on agent 0"):
        pf.Config().with_overrides({**start, "area.moving_obstacles": [{"waypoints": [[5, 5]]}]})


def test_with_local_comms_every_message_carries_the_senders_target_belief() -> None:
    local = {"comms.mode": "local", "comms.range": 30.0, "comms.loss": 0.0}
    cfg = _world(**local, **{"episode.duration": 5.0})
    ep = pf.simulate(cfg, seed=1)
    without = pf.simulate(cfg.with_overrides({"targets.count": 0}), seed=1)
    # 5 exchanges (t = 0 to 4 s) of 5 senders, an f32 for each of the 400 cells each.
    extra = ep.comms["message_bytes"] - without.comms["message_bytes"]
    assert extra == 5 * 5 * 4 * 400


def test_the_targets_experiment_writes_its_table_and_figures(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    import subprocess
    import sys

    cfg = pf.Config.preset("targets")
    genome = np.random.default_rng(3).standard_normal(pf.genome_size(cfg))
    np.save(tmp_path / "g.npy", genome)
    out = tmp_path / "targets"
    args = ["experiment", "targets", "--set", "episode.duration=8", "--genome"]
    args += [str(tmp_path / "g.npy"), "--seeds", "2", "--out", str(out)]
    result = subprocess.run(
        [sys.executable, "-m", "physfield.cli", *args], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
    for name in ("targets.csv", "targets.md", "report.html", "targets_idleness.png"):
        assert (out / name).stat().st_size > 0, name
    for condition in ("drifting", "evasive"):
        assert (out / f"targets_found_{condition}.png").stat().st_size > 0
    rows = (out / "targets.csv").read_text().splitlines()
    # 2 conditions × (the field and 9 baselines) × 2 seeds.
    assert len(rows) == 1 + 2 * 10 * 2
    md = (out / "targets.md").read_text()
    for label in ("greedy-search", "lawnmower (repeat)", "### evasive targets"):
        assert label in md
    assert "time to find all, evolved field against greedy-search: " in md
    episodes = (out / "episodes.csv").read_text().splitlines()[0]
    assert "detection_mean" in episodes and "moving_contacts" not in episodes
