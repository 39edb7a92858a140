"""Property tests over many seeds and configs: physical sanity and coverage bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest
from geometry import obstacle_gap
from hypothesis import given, settings
from hypothesis import strategies as st

import physfield as pf
from physfield.config import CONTROLLERS
from physfield.registry import controller

OBSTACLES = [
    [],
    [{"kind": "box", "center": [10, 10], "size": [3, 5]}],
    [
        {"kind": "circle", "center": [6, 14], "radius": 2},
        {"kind": "box", "center": [15, 5], "size": [4, 2]},
    ],
]


RANDOM_MAPS = [
    None,
    {"count": [1, 4], "kinds": ["box", "circle"], "size": [1.0, 6.0], "clearance": 1.0},
    {"count": [2, 3], "kinds": ["circle"], "size": [0.5, 2.0], "clearance": 0.6},
]

INPUT_SETS = [
    ["mean_distance", "previous_weight", "x", "y"],
    ["covered", "time_since_visit", "nearest_distance", "uncovered_nearby", "previous_weight"],
    ["mean_distance", "previous_weight", "x", "covered"],
    ["uncovered_nearby"],
    ["obstacle_distance", "coverable", "covered", "previous_weight"],
    ["target_probability", "nearest_distance", "previous_weight"],
]

MOTIONS = ["static", "random_walk", "drift", "evasive"]


@st.composite
def configs(draw: st.DrawFn) -> pf.Config:
    count = draw(st.integers(1, 8))
    kind = draw(st.sampled_from(CONTROLLERS))
    targets = 3 if controller(kind).needs_targets else draw(st.sampled_from([0, 3]))
    return pf.Config.preset("paper").with_overrides(
        {
            "episode.duration": draw(st.sampled_from([4.0, 8.0])),
            "agents.count": count,
            "agents.failures": draw(st.integers(0, count)),
            "agents.failure_window": draw(st.sampled_from([[0.0, 4.0], [1.0, 2.0], [3.0, 9.0]])),
            "policy.inputs": draw(st.sampled_from(INPUT_SETS)),
            "controller.lawnmower.replan": draw(st.booleans()),
            "agents.noise": draw(st.sampled_from([0.0, 0.5, 2.0])),
            "agents.velocity_scale": draw(st.sampled_from([0.02, 0.2])),
            "agents.max_speed": draw(st.sampled_from([1.0, 3.0])),
            "area.obstacles": draw(st.sampled_from(OBSTACLES)),
            "area.random_obstacles": draw(st.sampled_from(RANDOM_MAPS)),
            "coverage.sensor_radius": draw(st.sampled_from([0.0, 1.5])),
            "controller.kind": kind,
            "targets.count": targets,
            "targets.motion": draw(st.sampled_from(MOTIONS)),
            "targets.drift": [0.5, -0.3],
        }
    )


@settings(max_examples=80, deadline=None)
@given(cfg=configs(), seed=st.integers(0, 2**64 - 1), with_genome=st.booleans())
def test_episode_invariants(cfg: pf.Config, seed: int, with_genome: bool) -> None:
    d = pf.genome_size(cfg)
    genome = np.random.default_rng(seed % 1000).standard_normal(d) if with_genome else None
    assert_invariants(cfg, pf.simulate(cfg, genome, seed))


@pytest.mark.parametrize("kind", CONTROLLERS)
def test_every_controller_keeps_the_invariants_on_random_maps(kind: str) -> None:
    cfg = pf.Config.preset("maps-30s").with_overrides(
        {
            "controller.kind": kind,
            "episode.duration": 20.0,
            "agents.max_speed": 2.0,
            "targets.count": 3 if controller(kind).needs_targets else 0,
        }
    )
    genome = np.random.default_rng(0).standard_normal(pf.genome_size(cfg))
    for seed in range(6):
        ep = pf.simulate(cfg, genome, seed)
        assert len(ep.obstacles) >= 1
        assert_invariants(cfg, ep)


def assert_invariants(cfg: pf.Config, ep: pf.Episode) -> None:
    r = cfg.agents.radius
    # Rapier's contacts are soft: an agent hitting a wall at 3 m/s (5 cm per step) may
    # overlap it by ~2 cm for a few steps before the solver pushes it out. The centre
    # itself never crosses a wall or enters an obstacle.
    tol = 0.05

    # Agents stay inside the walls ...
    xy = ep.trajectory
    # A failed agent is NaN from its failure on; the rest are checked.
    alive = ~np.isnan(xy[..., 0])
    assert alive[0].sum() == cfg.agents.count - (ep.failure_times <= 0).sum()
    xy = xy[alive]
    assert xy[..., 0].min() >= r - tol and xy[..., 0].max() <= cfg.area.width - r + tol
    assert xy[..., 1].min() >= r - tol and xy[..., 1].max() <= cfg.area.height - r + tol
    # ... and out of the obstacles.
    assert ep.obstacles[: len(cfg.area.obstacles)] == cfg.area.obstacles
    for o in ep.obstacles:
        gap = obstacle_gap(xy, o)
        assert gap.min() >= r - tol

    # Coverage never decreases and never exceeds the coverable area.
    curve = ep.coverage_curve
    assert np.all(np.diff(curve) >= 0)
    coverable_m2 = ep.coverable.sum() * cfg.coverage.cell**2
    assert curve[-1] <= coverable_m2
    # Visit counts agree with coverage: covered cells are exactly those with visits.
    assert ep.coverage_m2 == (ep.visits > 0).sum() * cfg.coverage.cell**2
    assert not np.any(ep.visits[~ep.coverable])
    assert ep.coverage_fraction == ep.coverage_m2 / coverable_m2

    # Every target is found once, within the episode, or never.
    found = ep.detection_times[~np.isnan(ep.detection_times)]
    assert len(ep.detection_times) == cfg.targets.count
    assert np.all((found > 0) & (found <= cfg.episode.duration + 1e-9))
