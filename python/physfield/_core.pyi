"""Type stubs of the Rust extension module (kept by hand; see crates/physfield-py)."""

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = [
    "ConfigError",
    "InputError",
    "PhysFieldError",
    "default_config",
    "evaluate",
    "field_force",
    "genome_size",
    "policy_forward",
    "simulate",
    "validate_config",
]

class PhysFieldError(ValueError): ...
class ConfigError(PhysFieldError): ...
class InputError(PhysFieldError): ...

def validate_config(config_json: str) -> None: ...
def default_config() -> str: ...
def genome_size(config_json: str) -> int: ...
def field_force(
    agents: npt.NDArray[np.float64],
    generators: npt.NDArray[np.float64],
    weights: npt.NDArray[np.float64],
    k: float = 1.0,
) -> npt.NDArray[np.float64]: ...
def policy_forward(
    config_json: str, genome: npt.NDArray[np.float64], inputs: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]: ...
def simulate(
    config_json: str, genome: npt.NDArray[np.float64] | None, seed: int
) -> dict[str, Any]: ...
def evaluate(
    config_json: str,
    genomes: npt.NDArray[np.float64] | None,
    seeds: npt.NDArray[np.uint64],
    threads: int | None = None,
    tile: int | None = None,
    progress: Callable[[int], object] | None = None,
) -> npt.NDArray[np.float64]: ...
