"""The simulation calls of the Python API (docs/api.md): thin, checked wrappers over the Rust core.

Arguments are converted to contiguous float64 arrays here, so lists and other dtypes work;
the core checks shapes against the config and rejects NaN, naming the argument.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import numpy as np
import numpy.typing as npt

from physfield import _core
from physfield.config import Config, Obstacle
from physfield.episode import Episode, parse_obstacles
from physfield.errors import InputError

__all__ = [
    "core_config",
    "draw_maps",
    "evaluate",
    "field_force",
    "genome_size",
    "policy_forward",
    "simulate",
]

ArrayLike = npt.ArrayLike


def float64_array(name: str, value: ArrayLike) -> np.ndarray:
    """``value`` as a C-contiguous float64 array, or an ``InputError`` naming it."""
    try:
        return np.ascontiguousarray(value, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise InputError(f"{name}: cannot be read as float64 numbers ({err})") from None


def checked_floats(name: str, value: ArrayLike, ndim: int) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of ``ndim`` dimensions, or an ``InputError``
    naming it."""
    array = float64_array(name, value)
    if array.ndim != ndim:
        raise InputError(f"{name}: must be {ndim}-dimensional, got shape {array.shape}")
    return array


def checked_seeds(name: str, value: int | Sequence[int] | np.ndarray, ndim: int) -> np.ndarray:
    """``value`` as uint64 episode seeds of ``ndim`` dimensions, or an ``InputError`` naming it."""
    array = np.asarray(value)
    if array.dtype == object or not (array.size == 0 or np.issubdtype(array.dtype, np.integer)):
        raise InputError(f"{name}: must be integers, got dtype {array.dtype}")
    if array.ndim != ndim:
        raise InputError(f"{name}: must be {ndim}-dimensional, got shape {array.shape}")
    if array.size and (int(array.min()) < 0 or int(array.max()) >= 2**64):
        raise InputError(f"{name}: must be in [0, 2**64 - 1]")
    return np.ascontiguousarray(array, dtype=np.uint64).reshape(array.shape)


def core_config(cfg: Config) -> _core.CoreConfig:
    """The core's handle of ``cfg`` (made once per config), or an ``InputError``."""
    if not isinstance(cfg, Config):
        raise InputError(f"cfg: must be a physfield.Config, got {type(cfg).__name__}")
    return cfg.core()


def genome_size(cfg: Config) -> int:
    """Number of genes of the config's network (19 for the default 4 → 3 → 1)."""
    return core_config(cfg).genome_size


def field_force(
    agents: ArrayLike, generators: ArrayLike, weights: ArrayLike, k: float = 1.0
) -> np.ndarray:
    """F(p) = Σ 2·k·w·(p − g)/(|p − g|² + 1)² at each agent: (N, 2), (G, 2), (G,) → (N, 2)."""
    return _core.field_force(
        checked_floats("agents", agents, 2),
        checked_floats("generators", generators, 2),
        checked_floats("weights", weights, 1),
        float(k),
    )


def config_force(cfg: Config, agents: ArrayLike, weights: ArrayLike) -> np.ndarray:
    """F at each agent (N, 2) of the config's generators, the interior ones at ``weights``
    (G,) and the border ring at its fixed weight, by the config's ``field.solver``
    (docs/model.md#the-split-solver) → (N, 2)."""
    return _core.config_force(
        core_config(cfg), checked_floats("agents", agents, 2), checked_floats("weights", weights, 1)
    )


def policy_forward(cfg: Config, genome: ArrayLike, inputs: ArrayLike) -> np.ndarray:
    """New generator weights, in ``policy.weight_range``, for input rows (M, len(inputs)),
    one column per ``policy.inputs``, for one genome (D,)."""
    return _core.policy_forward(
        core_config(cfg), checked_floats("genome", genome, 1), checked_floats("inputs", inputs, 2)
    )


def simulate(cfg: Config, genome: ArrayLike | None = None, seed: int = 0) -> Episode:
    """Runs and records one episode. ``genome=None`` is the static field."""
    core = core_config(cfg)
    genes = None if genome is None else checked_floats("genome", genome, 1)
    seed_value = int(checked_seeds("seed", seed, 0))
    started = time.perf_counter()
    record = _core.simulate(core, genes, seed_value)
    wall = time.perf_counter() - started
    return Episode.from_core(record, cfg, genes, seed_value, wall)


def draw_maps(cfg: Config, seeds: Sequence[int] | np.ndarray) -> list[tuple[Obstacle, ...]]:
    """The map of each episode seed: its obstacles, the config's fixed ones first, then
    those ``area.random_obstacles`` draws for it; the same maps ``simulate`` and
    ``evaluate`` use, without running the episodes."""
    maps = _core.draw_maps(core_config(cfg), checked_seeds("seeds", seeds, 1))
    return [parse_obstacles(m) for m in maps]


def evaluate(
    cfg: Config,
    genomes: ArrayLike | None,
    seeds: Sequence[int] | np.ndarray,
    threads: int | None = None,
    tile: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> np.ndarray:
    """The fitness of every genome (P, D) on every seed (E,) → (P, E), in parallel: the
    coverage in m², with ``evolution.fitness = "idleness"`` minus the mean idleness in
    seconds, or with ``"detection"`` minus the mean time to detection in seconds (higher is
    better each way).

    ``genomes=None`` evaluates the static field and returns shape (1, E). Episodes run in
    tiles that share one Rapier world (``tile`` episodes each, 1 to 32; chosen when None),
    spread over all cores or over ``threads`` threads; the result is the same either way.
    ``progress``, when given, is called from this thread about every 0.1 s and at the end
    with the number of episodes finished so far; if it raises, the call stops early and
    raises that.
    """
    core = core_config(cfg)
    genes = None if genomes is None else checked_floats("genomes", genomes, 2)
    if threads is not None and (not isinstance(threads, int) or threads < 1):
        raise InputError(f"threads: must be a positive integer, got {threads!r}")
    if tile is not None and (not isinstance(tile, int) or isinstance(tile, bool)):
        raise InputError(f"tile: must be an integer, got {tile!r}")
    if progress is not None and not callable(progress):
        raise InputError(f"progress: must be callable, got {type(progress).__name__}")
    seeds_ = checked_seeds("seeds", seeds, 1)
    fitness = cfg.evolution.fitness
    return _core.evaluate(core, genes, seeds_, threads, tile, progress, fitness)
