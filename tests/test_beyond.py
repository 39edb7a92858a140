"""Beyond the paper: coverage-aware inputs, the hand-set coverage field, agent failures,
lawnmower replanning, the coverage presets and the failures experiment."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import physfield as pf
from physfield.config import POLICY_INPUTS

NEW_INPUTS = ["covered", "time_since_visit", "nearest_distance", "uncovered_nearby"]


def test_genome_size_and_policy_forward_follow_the_inputs() -> None:
    cfg = pf.Config.preset("paper").with_overrides({"policy.inputs": [*NEW_INPUTS, "x"]})
    assert pf.genome_size(cfg) == 5 * 3 + 3 + 3 + 1
    genome = np.linspace(-1, 1, pf.genome_size(cfg))
    weights = pf.policy_forward(cfg, genome, np.full((7, 5), 0.5))
    assert weights.shape == (7,) and np.all(np.abs(weights) <= 100)
    with pytest.raises(pf.InputError, match=r"inputs: must have shape \(n, 5\)"):
        pf.policy_forward(cfg, genome, np.zeros((3, 4)))
    with pytest.raises(pf.ConfigError, match=r"policy\.inputs"):
        pf.Config.preset("paper").with_overrides({"policy.inputs": ["altitude"]})


def test_coverage_field_weights_are_plus_or_minus_100_by_coverage() -> None:
    cfg = pf.Config.preset("paper").with_overrides(
        {"controller.kind": "coverage-field", "episode.duration": 21.0}
    )
    ep = pf.simulate(cfg, None, seed=4)
    updates = ep.field_weights[1:]  # row 0 is the random initial field
    assert np.all(np.abs(updates) == 100)
    last = updates[-1].reshape(ep.visits.shape)
    # Covered at the last update (t = 20 s) implies covered at the end; never covered
    # by the end means the last update saw it uncovered.
    assert np.all(ep.visits[last == 100] > 0)
    assert np.all(last[ep.visits == 0] == -100)
    # It updates at t = 0, 2, ..., 20.
    np.testing.assert_allclose(ep.field_times[1:], np.arange(0, 21, 2))


def test_a_failed_agent_stops_sensing_and_the_team_shrinks() -> None:
    cfg = pf.Config.preset("paper").with_overrides(
        {
            "controller.kind": "correlated-walk",
            "agents.count": 1,
            "agents.failures": 1,
            "agents.failure_window": [10.0, 10.0],
            "episode.duration": 30.0,
        }
    )
    ep = pf.simulate(cfg, None, seed=2)
    assert ep.failure_times[0] == pytest.approx(10.0, abs=1 / 60)
    after = ep.times >= ep.failure_times[0]
    assert np.isnan(ep.trajectory[after]).all() and not np.isnan(ep.trajectory[~after]).any()
    # Its cells stop growing after its failure; before it, they grew.
    assert np.all(ep.coverage_curve[after] == ep.coverage_curve[after][0])
    assert ep.coverage_curve[after][0] > ep.coverage_curve[0]
    assert ep.working(5.0) == 1 and ep.working(15.0) == 0
    # Five agents, two failing in the window: the working count drops from 5 to 3.
    team = pf.Config.preset("coverage-failures")
    ep = pf.simulate(team, None, seed=3)
    failed = np.isfinite(ep.failure_times)
    assert failed.sum() == 2
    assert np.all((ep.failure_times[failed] >= 20) & (ep.failure_times[failed] <= 60 + 1 / 60))
    assert ep.working(0) == 5 and ep.working(61) == 3
    # The same seed fails the same agents at the same times whatever the controller.
    other = pf.simulate(team.with_overrides({"controller.kind": "lawnmower"}), None, seed=3)
    np.testing.assert_array_equal(other.failure_times, ep.failure_times)


def test_failed_bodies_leave_the_world() -> None:
    # Two agents flying at each other; the one that fails first is no obstacle any more.
    cfg = pf.Config.preset("paper").with_overrides(
        {
            "controller.kind": "lawnmower",
            "agents.count": 2,
            "agents.failures": 2,
            "agents.failure_window": [0.0, 0.0],
            "episode.duration": 5.0,
        }
    )
    ep = pf.simulate(cfg, None, seed=0)
    assert np.isnan(ep.trajectory[1:]).all()
    assert ep.collisions == 0 and ep.distance_flown == 0.0
    assert ep.coverage_m2 == 2.0  # the cells under the two start positions


def test_lawnmower_replan_covers_more_under_failures() -> None:
    cfg = pf.Config.preset("coverage-failures").with_overrides({"controller.kind": "lawnmower"})
    seeds = list(range(10))
    fixed = pf.evaluate(cfg, None, seeds)[0]
    replan = pf.evaluate(cfg.with_overrides({"controller.lawnmower.replan": True}), None, seeds)[0]
    assert replan.mean() > fixed.mean() + 15
    assert np.all(replan >= fixed - 5)
    # Without failures the option changes nothing.
    whole = cfg.with_overrides({"agents.failures": 0})
    np.testing.assert_array_equal(
        pf.evaluate(whole, None, seeds),
        pf.evaluate(whole.with_overrides({"controller.lawnmower.replan": True}), None, seeds),
    )


def test_coverage_presets() -> None:
    c30, c120, fail = (
        pf.Config.preset(n) for n in ("coverage-30s", "coverage", "coverage-failures")
    )
    assert c30.episode.duration == 30 and c120.episode.duration == 120
    assert set(NEW_INPUTS) <= set(c120.policy.inputs)
    assert fail.agents.failures == 2 and fail.agents.failure_window == (20.0, 60.0)
    assert c120.with_overrides({"agents.failures": 2}) == fail
    # Same world as the paper: only the policy inputs and the search differ.
    paper = pf.Config.preset("paper").model_dump()
    mine = c120.model_dump()
    for section in ("area", "field", "agents", "coverage", "episode", "controller"):
        assert mine[section] == paper[section], section


def test_failures_experiment_writes_its_table(tmp_path: Path) -> None:
    from physfield.experiments.failures import run_failures

    cfg = pf.Config.preset("coverage").with_overrides({"episode.duration": 30.0})
    genome = np.zeros(pf.genome_size(cfg))
    summary = run_failures(cfg, genome, 3, tmp_path)
    assert list(summary) == ["no failures", "2 of 5 agents fail"]
    labels = set(summary["no failures"])
    assert {"evolved field", "coverage-field", "lawnmower", "lawnmower (replan)"} <= labels
    md = (tmp_path / "failures.md").read_text()
    assert "| lawnmower (replan) |" in md
    rows = (tmp_path / "failures.csv").read_text().splitlines()
    assert len(rows) == 1 + 2 * len(labels) * 3
    assert (tmp_path / "failures_coverage.png").exists()


@pytest.mark.parametrize("name", POLICY_INPUTS)
def test_every_input_alone_drives_an_episode(name: str) -> None:
    cfg = pf.Config.preset("paper").with_overrides(
        {"policy.inputs": [name], "episode.duration": 6.0, "agents.failures": 1}
    )
    genome = np.random.default_rng(0).standard_normal(pf.genome_size(cfg))
    ep = pf.simulate(cfg, genome, seed=1)
    assert ep.coverage_m2 > 0 and len(ep.field_times) == 4  # the initial field, t = 0, 2, 4
