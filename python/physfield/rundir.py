"""A run directory: its file names, its config, its best genome and its lock, in one type
that ``evolve``, the CLI, ``figures`` and ``plot`` share.

A run directory holds ``config.toml`` (the full resolved config), ``history.csv`` and
``history.npz`` (every generation), ``best.npz``, ``checkpoint.npz`` (the state after the
last whole generation, pickle-free), ``.lock`` (held by the one process writing the run)
and, at the end, ``summary.json``.
"""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from physfield.config import Config
from physfield.errors import RunError
from physfield.files import read_genome

__all__ = ["RunDir"]


@dataclass(frozen=True)
class RunDir:
    """The run directory at ``path`` (which may not exist yet)."""

    path: Path

    CONFIG = "config.toml"
    HISTORY = "history.csv"
    HISTORY_GENOMES = "history.npz"
    BEST = "best.npz"
    CHECKPOINT = "checkpoint.npz"
    SUMMARY = "summary.json"
    LOCK = ".lock"
    #: A checkpoint of the pickle era: never read, since a crafted pickle runs any code.
    LEGACY_CHECKPOINT = "checkpoint.pkl"

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    @staticmethod
    def holds_run(path: Path) -> bool:
        """True when ``path`` is a run directory (it has a config and a history)."""
        return (path / RunDir.HISTORY).exists() and (path / RunDir.CONFIG).exists()

    @property
    def has_config(self) -> bool:
        return (self / self.CONFIG).exists()

    @property
    def complete(self) -> bool:
        return (self / self.SUMMARY).exists()

    def config(self) -> Config:
        """The run's full config, from its ``config.toml``."""
        return Config.from_toml(self / self.CONFIG)

    def best_genome(self) -> np.ndarray:
        """The best genome so far, from ``best.npz``."""
        return read_genome(self / self.BEST)

    def _held_by_another(self) -> RunError:
        try:
            pid = (self / self.LOCK).read_text().strip()
        except OSError:
            pid = ""
        holder = f"pid {pid}" if pid.isdigit() else "another process"
        return RunError("out", self.path, f"another evolve ({holder}) is writing this run")

    @contextmanager
    def lock(self) -> Iterator[None]:
        """An exclusive ``flock`` on ``.lock`` for as long as the run writes; the OS drops
        it when the holder dies, so a killed run never leaves the directory locked."""
        # 0o666 less the umask, as open() makes a file.
        fd = os.open(self / self.LOCK, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise self._held_by_another() from None
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
            yield
        finally:
            os.close(fd)

    def refuse_if_locked(self) -> None:
        """Refuses, writing nothing, while another process holds the run's lock."""
        if not (self / self.LOCK).exists():
            return
        fd = os.open(self / self.LOCK, os.O_RDONLY)
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            raise self._held_by_another() from None
        finally:
            os.close(fd)
