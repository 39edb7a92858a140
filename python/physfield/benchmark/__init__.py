"""The benchmark (``physfield benchmark``, docs/benchmark.md): a shipped suite of worlds,
each an experiment file, every method that applies on held-out seeds, and one leaderboard
with intervals and ranks that know them."""

from physfield.benchmark.leaderboard import Cell, Interval, Leaderboard, rank, scores
from physfield.benchmark.provenance import Provenance
from physfield.benchmark.run import run_benchmark
from physfield.benchmark.suite import World, higher_is_better, load_world, select, worlds

__all__ = [
    "Cell",
    "Interval",
    "Leaderboard",
    "Provenance",
    "World",
    "higher_is_better",
    "load_world",
    "rank",
    "run_benchmark",
    "scores",
    "select",
    "worlds",
]
