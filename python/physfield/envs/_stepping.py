"""What both environments share: the Rust stepper, seeds, and checked actions."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from physfield import _core
from physfield.config import Config, Obstacle
from physfield.errors import InputError
from physfield.simulation import float64_array

__all__ = ["episode_seeds", "floats", "stepper"]


def stepper(
    cfg: Config | None,
    steer: str,
    count: int,
    patch: int = 7,
    neighbours: int = 4,
    tile: int | None = None,
    threads: int | None = None,
) -> tuple[Config, _core.Stepper]:
    """A Rust stepper of ``count`` episodes (seeds 0…; reset them before use)."""
    cfg = Config() if cfg is None else cfg
    if not isinstance(cfg, Config):
        raise InputError(f"config: must be a physfield.Config, got {type(cfg).__name__}")
    if not isinstance(count, int) or count < 1:
        raise InputError(f"num_envs: must be a positive integer, got {count!r}")
    for name, value in (("patch", patch), ("neighbours", neighbours)):
        if not isinstance(value, int) or value < 0:
            raise InputError(f"{name}: must be a non-negative integer, got {value!r}")
    seeds = np.arange(count, dtype=np.uint64)
    # The rewards add up to what evolution maximises (``evolution.fitness``).
    fitness = cfg.evolution.fitness
    return cfg, _core.Stepper(cfg.core(), steer, seeds, patch, neighbours, tile, threads, fitness)


def episode_seeds(
    seed: int | Sequence[int] | None, count: int, rng: np.random.Generator
) -> np.ndarray:
    """Episode seeds for ``count`` episodes: ``seed + i`` for an int (Gymnasium's
    convention for vector environments), the list as given, or drawn from ``rng``."""
    if seed is None:
        return rng.integers(0, 2**63, size=count, dtype=np.uint64)
    if isinstance(seed, int | np.integer):
        if seed < 0:
            raise InputError(f"seed: must be non-negative, got {seed}")
        return np.arange(int(seed), int(seed) + count, dtype=np.uint64)
    seeds = np.asarray(seed)
    if seeds.shape != (count,) or not np.issubdtype(seeds.dtype, np.integer) or (seeds < 0).any():
        raise InputError(f"seed: must be {count} non-negative integers, got {seed!r}")
    return seeds.astype(np.uint64)


def floats(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of ``shape``, or an error naming it. The
    core checks that every element is finite and in the box."""
    array = float64_array(name, value)
    if array.shape != shape:
        raise InputError(f"{name}: must have shape {shape}, got {array.shape}")
    return array


def episode_obstacles(stepper: _core.Stepper, i: int) -> tuple[Obstacle, ...]:
    """Episode ``i``'s map: its obstacles, fixed ones first."""
    from physfield.episode import parse_obstacles

    return parse_obstacles(stepper.obstacles()[i])
