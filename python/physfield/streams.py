"""Every seed stream the Python side draws, named in one place (as the Rust core names an
episode's streams in ``streams.rs``). A stream is ``SeedSequence([seed, TAG, ...])``: each
job draws from its own, so adding one never moves another's numbers."""

from __future__ import annotations

import numpy as np

__all__ = [
    "BENCHMARK",
    "CMA_RESTARTS",
    "COMMS",
    "COMPARE",
    "EXPERIMENT_FILE",
    "FAILURES",
    "GA",
    "GENERATION",
    "MAPS",
    "RANDOM_GENOMES",
    "RESELECT",
    "ROOMS",
    "SHAPES",
    "TARGETS",
    "TEST",
    "VALIDATION",
    "rng",
    "seeds",
]

#: The GA's own draws (initial population, pairing, mutation).
GA = 0x6A
#: One generation's episode seeds: ``[run seed, GENERATION, generation]``.
GENERATION = 1
#: A run's held-out test seeds (``summary.json``).
TEST = 2
#: The random genomes a run's best is compared with.
RANDOM_GENOMES = 3
#: The shapes experiment's episode seeds.
SHAPES = 4
#: ``physfield compare``'s episode seeds.
COMPARE = 5
#: The failures experiment's episode seeds.
FAILURES = 6
#: The maps experiment's held-out maps.
MAPS = 7
#: The comms experiment's held-out seeds.
COMMS = 8
#: The rooms experiment's held-out floor plans.
ROOMS = 9
#: An experiment file's held-out seeds: ``[the file's stream, EXPERIMENT_FILE]``.
EXPERIMENT_FILE = 10
#: The targets experiment's held-out seeds.
TARGETS = 11
#: The benchmark's held-out seeds (``physfield benchmark``): no evolution, test or other
#: experiment draws from it.
BENCHMARK = 12
#: The seeds recipes and options are chosen on (``scripts/ablate.py``): never the
#: benchmark's, which only score.
VALIDATION = 13
#: CMA-ES's BIPOP restarts: each small-population run's size and step.
CMA_RESTARTS = 14
#: The episodes ``evolution.reselect`` scores every generation's best on again.
RESELECT = 15


def seeds(seed: int, tag: int, count: int, *more: int) -> np.ndarray:
    """``count`` uint64 episode seeds of stream ``tag`` of ``seed``."""
    return np.random.SeedSequence([seed, tag, *more]).generate_state(count, np.uint64)


def rng(seed: int, tag: int) -> np.random.Generator:
    """A NumPy generator on stream ``tag`` of ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([seed, tag]))
