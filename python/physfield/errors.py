"""PhysField's exceptions: all ``ValueError`` subclasses, raised by Rust and Python alike."""

from physfield._core import ConfigError, InputError, PhysFieldError

__all__ = ["ConfigError", "InputError", "PhysFieldError"]
