"""Fuzzing with hypothesis: generated configs (every section, obstacles, start positions,
failures, policy inputs), genomes and seeds. Each either raises a ConfigError or InputError
that names a key, or simulates with the agents inside the area and out of the obstacles,
coverage monotone and finite; valid ones also step through both RL environments soundly.
No other outcome is allowed. CI runs a few hundred examples;
``make fuzz`` runs ``PHYSFIELD_FUZZ_EXAMPLES`` (10 000) and prints how many of each outcome
it saw."""

from __future__ import annotations

import collections
import math
import os
import re

import numpy as np
import pytest
from geometry import obstacle_gap
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import physfield as pf
from physfield.config import CONTROLLERS, POLICY_INPUTS

EXAMPLES = int(os.environ.get("PHYSFIELD_FUZZ_EXAMPLES", "300"))
OUTCOMES: collections.Counter[str] = collections.Counter()
REASONS: collections.Counter[str] = collections.Counter()
# A refusal names the key path (config a.b[i].c) or the argument.
NAMED = re.compile(r"^(config [a-z_]+(\.[a-z_]+|\[\d+\])*(\.[a-z_\d]+|\[\d+\])*: |[a-z_]+: )")


@pytest.fixture(scope="module", autouse=True)
def report_outcomes():  # type: ignore[no-untyped-def]
    yield
    total = sum(OUTCOMES.values())
    print(f"\nfuzz: {total} examples: " + ", ".join(f"{k} {v}" for k, v in OUTCOMES.items()))
    print("most frequent refusals: " + ", ".join(f"{k} {v}" for k, v in REASONS.most_common(8)))


def numbers(lo: float, hi: float, wild: bool = True) -> st.SearchStrategy[float]:
    """Mostly sensible values, sometimes out of range, zero or negative."""
    sensible = st.floats(lo, hi, allow_nan=False)
    if not wild:
        return sensible
    odd = st.sampled_from([0.0, -1.0, 1e7, math.inf, math.nan])
    # One draw in 60 is odd (not 0: hypothesis favours boundary values).
    return st.integers(0, 59).flatmap(lambda i: odd if i == 37 else sensible)


@st.composite
def obstacles(draw: st.DrawFn, w: float, h: float) -> dict[str, object]:
    center = [draw(st.floats(0, w)), draw(st.floats(0, h))]
    if draw(st.booleans()):
        return {"kind": "box", "center": center, "size": [draw(numbers(0.2, 6))] * 2}
    return {"kind": "circle", "center": center, "radius": draw(numbers(0.2, 4))}


@st.composite
def raw_configs(draw: st.DrawFn) -> dict[str, object]:
    w, h = draw(st.floats(2, 40)), draw(st.floats(2, 40))
    count = draw(
        st.integers(0, 39).flatmap(lambda i: st.integers(0, 12) if i == 23 else st.integers(1, 8))
    )
    agents: dict[str, object] = {
        "count": count,
        "radius": draw(numbers(0.05, 1.0)),
        "noise": draw(numbers(0, 3)),
        "max_speed": draw(numbers(0.1, 5)),
        "velocity_scale": draw(numbers(0, 1)),
        "repulsion_radius": draw(numbers(0, 5)),
        "velocity_tau": draw(numbers(0.01, 2)),
        "max_accel": draw(numbers(0.5, 20)),
        "failures": draw(st.integers(0, max(count, 0))),
        "failure_window": sorted([draw(numbers(0, 5)), draw(numbers(0, 5))]),
    }
    if draw(st.integers(0, 3)) == 0:
        agents["start_positions"] = [
            [draw(st.floats(0.2, w - 0.2)), draw(st.floats(0.2, h - 0.2))] for _ in range(count)
        ]
    return {
        "area": {
            "width": w,
            "height": h,
            "obstacles": draw(st.lists(obstacles(w, h), max_size=2)),
        },
        "field": {
            "generator_spacing": draw(numbers(0.5, 4)),
            "border_weight": draw(numbers(0, 500)),
        },
        "agents": agents,
        "policy": {
            "hidden": draw(st.lists(st.integers(1, 6), min_size=0, max_size=3)),
            "inputs": draw(st.lists(st.sampled_from(POLICY_INPUTS), min_size=1, max_size=6)),
            "neighbourhood": draw(numbers(0.5, 6)),
            "field_update_interval": draw(numbers(0.1, 5)),
        },
        "coverage": {"cell": draw(numbers(0.25, 3)), "sensor_radius": draw(numbers(0, 3))},
        "episode": {
            "duration": draw(numbers(0.1, 4, wild=False)),
            "physics_dt": draw(st.sampled_from([1 / 60, 1 / 30, 0.01])),
            "control_interval": draw(st.sampled_from([0.05, 0.1, 0.5])),
        },
        "controller": {
            "kind": draw(st.sampled_from(CONTROLLERS)),
            "stico": {"circle_radius": draw(numbers(0, 6))},
            "lawnmower": {"replan": draw(st.booleans())},
            "pherphys": {"sense_range": draw(numbers(0, 10))},
            "correlated_walk": {
                "turn_sigma": draw(numbers(0, 90)),
                "levy": draw(st.booleans()),
                "levy_mu": draw(numbers(1.01, 3)),
            },
        },
    }


def _inside(ep: pf.Episode, cfg: pf.Config) -> None:
    r, tol = cfg.agents.radius, 0.05 + 0.05 * cfg.agents.max_speed  # soft contacts
    xy = ep.trajectory[~np.isnan(ep.trajectory[..., 0])]  # failed agents are NaN
    if xy.size == 0:  # every agent failed at t = 0
        return
    assert np.isfinite(xy).all()
    assert xy[..., 0].min() >= r - tol and xy[..., 0].max() <= cfg.area.width - r + tol
    assert xy[..., 1].min() >= r - tol and xy[..., 1].max() <= cfg.area.height - r + tol
    for o in cfg.area.obstacles:
        gap = obstacle_gap(xy, o)
        # An obstacle may overlap a start point only when no start is given: then the
        # placement keeps 1 m away. Agents never sink into an obstacle.
        assert gap.min() >= -tol


@settings(
    max_examples=EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    raw=raw_configs(),
    seed=st.integers(0, 2**64 - 1),
    genome_kind=st.sampled_from(["none", "normal", "wrong-size", "nan"]),
)
def test_fuzzed_configs_are_refused_by_name_or_simulate_soundly(
    raw: dict[str, object], seed: int, genome_kind: str
) -> None:
    try:
        cfg = pf.Config.from_dict(raw)
        d = pf.genome_size(cfg)
        genome = {
            "none": None,
            "normal": np.random.default_rng(seed % 997).standard_normal(d),
            "wrong-size": np.zeros(d + 1),
            "nan": np.full(d, np.nan),
        }[genome_kind]
        ep = pf.simulate(cfg, genome, seed)
    except (pf.ConfigError, pf.InputError) as err:
        assert NAMED.match(str(err)), str(err)
        OUTCOMES[type(err).__name__] += 1
        REASONS[str(err).split(":")[0]] += 1
        return
    _inside(ep, cfg)
    curve = ep.coverage_curve
    assert np.isfinite(curve).all() and np.all(np.diff(curve) >= 0)
    assert math.isfinite(ep.coverage_m2) and ep.coverage_m2 == curve[-1]
    OUTCOMES["simulated"] += 1


@settings(
    max_examples=max(1, EXAMPLES // 3),
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(
    raw=raw_configs(),
    seed=st.integers(0, 2**63 - 1),
    patch=st.sampled_from([1, 3, 7, 9]),
    neighbours=st.integers(0, 6),
)
def test_fuzzed_configs_step_soundly_in_both_environments(
    raw: dict[str, object], seed: int, patch: int, neighbours: int
) -> None:
    from physfield.envs import FieldEnv, coverage_v0

    try:
        cfg = pf.Config.from_dict(raw)
        field = FieldEnv(cfg)
        agents = coverage_v0.batch(2, config=cfg, patch=patch, neighbours=neighbours, threads=1)
        obs, info = field.reset(seed=seed)
        team = agents.reset(seed=seed % 2**32)
    except (pf.ConfigError, pf.InputError) as err:
        assert NAMED.match(str(err)), str(err)
        OUTCOMES[f"environments: {type(err).__name__}"] += 1
        return
    rng = np.random.default_rng(seed % 997)
    total, truncated = info["covered_m2"], False
    while not truncated:
        obs, reward, _, truncated, info = field.step(field.action_space.sample())
        assert field.observation_space.contains(obs) and reward >= 0
        total += reward
    assert total == pytest.approx(info["covered_m2"], abs=1e-9)
    done, start = False, agents.covered_m2()
    gained = np.zeros(2)
    while not done:
        team, rewards, _, done = agents.step(rng.uniform(-1, 1, (2, agents.agents, 2)))
        assert np.isfinite(team).all() and (np.abs(team) <= 1).all() and (rewards >= 0).all()
        gained += rewards
    np.testing.assert_allclose(start + gained, agents.covered_m2(), atol=1e-9)
    OUTCOMES["environments: stepped"] += 1
