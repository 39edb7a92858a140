"""PhysField: multi-agent area coverage with dynamic global potential fields.

A grid of potential-field generators covers the area, Rapier 2D agents follow the field's
gradient, and a small evolved network reshapes the field every few seconds. The heavy
work runs in Rust (``physfield._core``) with the GIL released, spread over all cores.

    >>> import physfield as pf
    >>> cfg = pf.Config.preset("paper")
    >>> ep = pf.simulate(cfg, genome=None, seed=0)
"""

from physfield.config import Config, presets
from physfield.episode import Episode
from physfield.errors import (
    ArgumentError,
    ClusterError,
    ConfigError,
    InputError,
    Interrupted,
    MissingExtra,
    PhysFieldError,
    RunError,
)
from physfield.registry import ControllerInfo, controllers
from physfield.rundir import RunDir
from physfield.simulation import (
    config_force,
    draw_maps,
    evaluate,
    field_force,
    genome_size,
    policy_forward,
    simulate,
)

__version__ = "0.1.0"

__all__ = [
    "ArgumentError",
    "ClusterError",
    "Config",
    "ConfigError",
    "ControllerInfo",
    "Episode",
    "InputError",
    "Interrupted",
    "MissingExtra",
    "PhysFieldError",
    "RunDir",
    "RunError",
    "config_force",
    "controllers",
    "draw_maps",
    "evaluate",
    "field_force",
    "genome_size",
    "policy_forward",
    "presets",
    "simulate",
]
