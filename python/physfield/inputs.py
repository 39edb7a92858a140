"""The named per-generator inputs of the field policy (``[policy] inputs``): what each one
is, the range it takes in an episode, and the value a response figure holds it at."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physfield.config import Config
from physfield.core_schema import schema

__all__ = ["INPUTS", "InputInfo", "held_inputs", "sample_inputs"]


@dataclass(frozen=True)
class InputInfo:
    description: str
    low: float
    high: float
    held: float


# The span each input takes in an episode and the value a response figure holds it at; its
# meaning is the core's (`schema().inputs`), written once.
_SPANS: dict[str, tuple[float, float, float]] = {
    "mean_distance": (0, 0.8, 0.35),
    "previous_weight": (-1, 1, 0.0),
    "x": (0, 1, 0.5),
    "y": (0, 1, 0.5),
    "covered": (0, 1, 0.0),
    "time_since_visit": (0, 1, 1.0),
    "nearest_distance": (0, 0.8, 0.2),
    "uncovered_nearby": (0, 1, 0.5),
    "obstacle_distance": (0, 0.5, 0.1),
    "coverable": (0, 1, 1.0),
    "path_nearest_distance": (0, 1, 0.2),
    "visit_age": (0, 1, 1.0),
    "path_uncovered": (0, 1, 0.05),
    "target_probability": (0, 1, 1.0),
    "known": (0, 1, 1.0),
    "target_nearby": (0, 1, 1.0),
    "second_nearest_distance": (0, 0.8, 0.3),
}

INPUTS: dict[str, InputInfo] = {
    name: InputInfo(meaning, *_SPANS[name]) for name, meaning in schema().inputs.items()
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
