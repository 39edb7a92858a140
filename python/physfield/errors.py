"""PhysField's exceptions: all ``ValueError`` subclasses, raised by Rust and Python alike.

Library code raises them with their data (which argument, which value, what is wrong);
the CLI words them in its own terms (``--out DIR: …``), a library caller reads the fields.
"""

from __future__ import annotations

from pathlib import Path

from physfield._core import ConfigError, InputError, PhysFieldError

__all__ = [
    "ArgumentError",
    "ClusterError",
    "ConfigError",
    "InputError",
    "Interrupted",
    "MissingExtra",
    "PhysFieldError",
    "RunError",
]


class ArgumentError(PhysFieldError):
    """A bad value of a named argument of a library call (the CLI's option of that name)."""

    def __init__(self, argument: str, value: object, problem: str) -> None:
        self.argument, self.value, self.problem = argument, value, problem
        super().__init__(f"{argument} {value}: {problem}")


class RunError(ArgumentError):
    """A run directory cannot be used as asked: it holds another run, or none to resume.
    ``path`` is the run directory; ``resumable`` is set when the run can be continued
    (``evolve(..., resume=True)``)."""

    def __init__(
        self,
        argument: str,
        value: object,
        problem: str,
        *,
        path: Path | None = None,
        resumable: bool = False,
    ) -> None:
        self.path = Path(path) if path is not None else Path(str(value))
        self.resumable = resumable
        super().__init__(argument, value, problem)
        if resumable:
            self.args = (f"{self.args[0]}; continue it with evolve(..., resume=True)",)


class Interrupted(RunError):
    """The run was asked to stop; its files are those of the last whole generation."""

    def __init__(self, path: Path, generation: int) -> None:
        self.generation = generation
        what = f"after generation {generation}" if generation >= 0 else "before generation 0"
        super().__init__("out", path, f"interrupted {what}", resumable=True)


class ClusterError(PhysFieldError):
    """The Dask cluster cannot run the episodes: no worker, no scheduler, or a worker
    whose physfield differs from the client's. ``scheduler`` is its address, when the
    fault is reaching it; ``run`` the run directory whose last checkpoint is intact."""

    def __init__(self, message: str, scheduler: str | None = None, run: Path | None = None) -> None:
        self.scheduler, self.run, self.message = scheduler, run, message
        where = f"scheduler {scheduler}: " if scheduler is not None else ""
        hint = "; continue it with evolve(..., resume=True)" if run is not None else ""
        super().__init__(f"{where}{message}{hint}")


class MissingExtra(PhysFieldError):
    """A feature needs an optional extra that is not installed."""

    def __init__(self, extra: str, feature: str) -> None:
        self.extra, self.feature = extra, feature
        super().__init__(f"{feature} needs the {extra} extra: pip install 'physfield[{extra}]'")
