"""The named per-generator inputs of the field policy (``[policy] inputs``): what each one
is, the range it takes in an episode, and the value a response figure holds it at."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physfield.config import Config

__all__ = ["INPUTS", "InputInfo", "held_inputs", "sample_inputs"]


@dataclass(frozen=True)
class InputInfo:
    description: str
    low: float
    high: float
    held: float


INPUTS: dict[str, InputInfo] = {
    "mean_distance": InputInfo("mean distance to the working agents / area diagonal", 0, 0.8, 0.35),
    "previous_weight": InputInfo("previous weight / 100", -1, 1, 0.0),
    "x": InputInfo("generator x / width", 0, 1, 0.5),
    "y": InputInfo("generator y / height", 0, 1, 0.5),
    "covered": InputInfo("covered fraction of the generator's own square", 0, 1, 0.0),
    "time_since_visit": InputInfo(
        "seconds since its square was last sensed / duration, clipped to 1 (1: never)", 0, 1, 1.0
    ),
    "nearest_distance": InputInfo(
        "distance to the nearest working agent / area diagonal", 0, 0.8, 0.2
    ),
    "uncovered_nearby": InputInfo(
        "uncovered fraction of the cells within policy.neighbourhood", 0, 1, 0.5
    ),
    "obstacle_distance": InputInfo(
        "distance to the nearest obstacle or wall / area diagonal (0 inside one)", 0, 0.5, 0.1
    ),
    "coverable": InputInfo("coverable fraction of the generator's own square", 0, 1, 1.0),
    "path_nearest_distance": InputInfo(
        "path distance to the nearest working agent / area diagonal, clipped to 1 (1: none "
        "reaches)",
        0,
        1,
        0.2,
    ),
    "visit_age": InputInfo(
        "seconds since its square was last sensed / 30 s, clipped to 1 (1: never, or long ago)",
        0,
        1,
        1.0,
    ),
    "path_uncovered": InputInfo(
        "path distance to the nearest uncovered coverable cell / area diagonal, clipped to 1 "
        "(1: none left or reachable)",
        0,
        1,
        0.05,
    ),
}


def sample_inputs(cfg: Config, count: int, seed: int = 0) -> np.ndarray:
    """(count, len(inputs)) rows spread uniformly over each input's range."""
    rng = np.random.default_rng(seed)
    info = [INPUTS[name] for name in cfg.policy.inputs]
    low, high = np.array([i.low for i in info]), np.array([i.high for i in info])
    return rng.uniform(low, high, (count, len(info)))


def held_inputs(cfg: Config, count: int, overrides: dict[str, float] | None = None) -> np.ndarray:
    """(count, len(inputs)) rows of every input at its held value (or ``overrides``)."""
    values = [(overrides or {}).get(name, INPUTS[name].held) for name in cfg.policy.inputs]
    return np.tile(np.array(values, dtype=np.float64), (count, 1))
