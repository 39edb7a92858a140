"""Where episodes run: this machine's cores here; a Dask cluster in ``physfield.distributed``.

Every batch path (evolution, comparison, experiments) asks a backend for its episodes, so
the same code runs locally and on a cluster and gives the same bits on either.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from typing import Protocol

import numpy as np

from physfield.config import Config
from physfield.episode import Episode
from physfield.simulation import evaluate, simulate

__all__ = ["Backend", "LocalBackend", "SimulateJob"]

#: One recorded episode to run: its config, genome (None: the static field) and seed.
SimulateJob = tuple[Config, np.ndarray | None, int]

#: Called with the number of episodes finished so far in the current call.
Progress = Callable[[int], None]


class Backend(Protocol):
    """What the batch paths need: fitness grids and recorded episodes, in input order."""

    def evaluate(
        self,
        cfg: Config,
        genomes: np.ndarray | None,
        seeds: Sequence[int] | np.ndarray,
        progress: Progress | None = None,
    ) -> np.ndarray:
        """``physfield.evaluate``: coverage of every genome on every seed, (P, E)."""
        ...

    def simulate_many(
        self, jobs: Sequence[SimulateJob], progress: Progress | None = None
    ) -> list[Episode]:
        """``physfield.simulate`` for every job, results in the jobs' order; ``progress``
        counts the episodes finished."""
        ...

    def close(self) -> None:
        """Lets go of what the backend holds (a cluster connection)."""
        ...


class LocalBackend:
    """All cores of this machine: one ``evaluate`` call per batch (the core's own threads),
    and recorded episodes in a thread pool (each ``simulate`` releases the GIL)."""

    def __init__(self, threads: int | None = None) -> None:
        self.threads = threads

    def evaluate(
        self,
        cfg: Config,
        genomes: np.ndarray | None,
        seeds: Sequence[int] | np.ndarray,
        progress: Progress | None = None,
    ) -> np.ndarray:
        return evaluate(cfg, genomes, seeds, threads=self.threads, progress=progress)

    def simulate_many(
        self, jobs: Sequence[SimulateJob], progress: Progress | None = None
    ) -> list[Episode]:
        workers = self.threads or os.cpu_count() or 1
        with ThreadPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(simulate, *job) for job in jobs]
            if progress is not None:
                for done, _ in enumerate(as_completed(futures), start=1):
                    progress(done)
            return [f.result() for f in futures]

    def close(self) -> None:
        pass
