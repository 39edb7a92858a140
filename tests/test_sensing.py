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
        ({"comms.mode": "local"}, "sensing.obstacles"),
        ({"policy.inputs": ["obstacle_distance"]}, "policy.inputs"),
        ({"field.distance": "path"}, "field.distance"),
    ],
)
def test_what_is_not_built_for_sensed_maps_is_refused_by_name(
    overrides: dict[str, object], named: str
) -> None:
    with pytest.raises(ConfigError) as err:
        _sensed(**overrides)
    assert named in str(err.value) and "\n" not in str(err.value)
