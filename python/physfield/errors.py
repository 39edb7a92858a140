"""PhysField's exceptions: all ``ValueError`` subclasses, raised by Rust and Python alike."""

from physfield._core import ConfigError, InputError, PhysFieldError

__all__ = ["ClusterError", "ConfigError", "InputError", "PhysFieldError"]


class ClusterError(PhysFieldError):
    """The Dask cluster cannot run the episodes: no worker, no scheduler, or a worker
    whose physfield differs from the client's."""
