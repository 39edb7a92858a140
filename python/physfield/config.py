"""Typed, validated configuration (docs/configuration.md), presets shipped as TOML files.

Pydantic checks types and rejects unknown keys; the value ranges live in one place, the
Rust core, which every ``Config`` is checked against on construction.
"""

from __future__ import annotations

import functools
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import Field, PrivateAttr, ValidationError
from pydantic.fields import FieldInfo

from physfield import _core
from physfield.controller_sections import CONTROLLERS, ControllerConfig
from physfield.core_schema import schema
from physfield.errors import ConfigError, PhysFieldError
from physfield.sections import (
    POLICY_INPUTS,
    AgentsConfig,
    AirframeConfig,
    AreaConfig,
    CommsConfig,
    CoverageConfig,
    EnergyConfig,
    EpisodeConfig,
    EvolutionConfig,
    FieldConfig,
    Obstacle,
    PolicyConfig,
    Section,
    SensingConfig,
    TargetsConfig,
    WindConfig,
)

# The sections live in ``sections.py`` and ``controller_sections.py``; these names are
# re-exported for the package.
__all__ = ["CONTROLLERS", "POLICY_INPUTS", "Config", "Obstacle", "presets", "reference_markdown"]


def _anchored(data: dict[str, Any], base: Path) -> dict[str, Any]:
    """``data`` with a relative ``area.shape`` or ``area.occupancy`` taken from ``base``
    (the TOML file's folder), not from wherever the program runs."""
    area = data.get("area")
    if not isinstance(area, dict):
        return data
    area = dict(area)
    for key in ("shape", "occupancy"):
        if isinstance(area.get(key), str) and not Path(area[key]).is_absolute():
            area[key] = str(base / area[key])
    return {**data, "area": area}


def _describe(err: ValidationError) -> str:
    first = err.errors()[0]
    path = ".".join(str(p) for p in first["loc"])
    if first["type"] == "extra_forbidden":
        return f"config {path}: unknown key"
    return f"config {path}: {first['msg']}"


def _reject_non_finite(node: Any, path: str) -> None:
    """NaN and ±inf are named here: JSON, the core's input, cannot carry them."""
    if isinstance(node, dict):
        for key, value in node.items():
            _reject_non_finite(value, f"{path}.{key}" if path else str(key))
    elif isinstance(node, list | tuple):
        for i, value in enumerate(node):
            _reject_non_finite(value, f"{path}[{i}]")
    elif isinstance(node, float) and not math.isfinite(node):
        raise ConfigError(f"config {path}: must be a finite number, got {node}")


#: Keys added after checkpoints were first written, with their defaults: left out of
#: `Config.fingerprint` while they hold them (keys whose default is none are left out of
#: the TOML already).
_LATER_DEFAULTS: dict[tuple[str, ...], object] = {
    ("field", "solver"): "direct",
    ("field", "split_radius"): 6.0,
    ("field", "split_order"): 6,
    ("controller", "lawnmower", "partition"): "strips",
    ("comms", "mode"): "global",
    ("comms", "range"): 5.0,
    ("comms", "interval"): 1.0,
    ("comms", "loss"): 0.2,
    ("comms", "failure_timeout"): 5.0,
    ("field", "distance"): "euclidean",
    ("controller", "coverage_field", "scale_uncovered"): False,
    ("controller", "frontier", "cost_weight"): 1.0,
    ("controller", "frontier", "claim_radius"): 6.0,
    ("controller", "frontier", "arrival_radius"): 0.2,
    ("policy", "weight_range"): [-100.0, 100.0],
    ("evolution", "fitness"): "coverage",
    ("controller", "lawnmower", "repeat"): False,
    ("episode", "stop"): "duration",
    ("area", "moving_obstacles"): [],
    ("field", "combine"): "sum",
    ("field", "sharpness"): 4.0,
    ("field", "speed"): "scaled",
    ("field", "endgame"): 0.0,
    ("field", "endgame_weight"): -20.0,
    ("evolution", "aggregate"): "mean",
    ("evolution", "cvar_fraction"): 0.25,
    ("evolution", "duration_schedule"): [],
    ("evolution", "worlds"): [],
    ("evolution", "reference"): "frontier",
    ("targets", "predict_flight"): False,
    ("evolution", "restarts"): 0,
    ("evolution", "restart_regime"): "ipop",
    ("evolution", "restart_patience"): 5,
    ("evolution", "budget"): 0,
    ("evolution", "reselect"): 0,
}

#: Sections added after checkpoints were first written: left out of `Config.fingerprint`
#: while they hold their defaults.
_LATER_SECTIONS: tuple[tuple[str, ...], ...] = (
    ("controller", "probability_field"),
    ("controller", "greedy_search"),
    ("targets",),
    ("sensing", "position"),
    ("sensing",),
    ("controller", "cyclic_patrol"),
    ("airframe",),
    ("wind",),
    ("energy",),
)


def _allowed(key: str) -> str:
    """What ``key`` may hold, from the core's schema (or, for ``evolution``, pydantic's)."""
    core = schema()
    if key in core.ranges:
        span, reason = core.ranges[key]
        return f"{span}: {reason}"
    if key in core.enums:
        return ", ".join(f"`{v}`" for v in core.enums[key])
    if key in core.rules:
        return core.rules[key]
    elements = [(k, *v) for k, v in core.ranges.items() if k.startswith(f"{key}[")]
    if elements:
        return "; ".join(f"`{k[len(key) :]}` {span}: {reason}" for k, span, reason in elements)
    section, _, name = key.partition(".")
    if section == "evolution":
        return _EVOLUTION_SHAPES.get(name) or _pydantic_range(EvolutionConfig.model_fields[name])
    return ""


#: What the evolution keys that hold lists or names may hold.
_EVOLUTION_SHAPES = {
    "duration_schedule": "`[[generation, seconds], ...]`, generations ascending from 0, the "
    "last at `episode.duration`; not with `worlds`",
    "worlds": "`[{preset, weight, fitness}, ...]`: presets, weights in (0, 1e6], each scored "
    "by `fitness` (its preset's own unless given)",
    "reference": "a baseline kind (`controller.kind`), e.g. `frontier`",
    "budget": "[0, 1e12]: episodes; 0: `generations` decides, else at least one generation",
    "reselect": "[0, 10000]: episodes each generation's best is scored on again at the end; "
    "0: none",
}


def _pydantic_range(field: FieldInfo) -> str:
    """A pydantic field's bounds, as the core writes ranges."""
    bounds = {type(m).__name__: m for m in field.metadata}
    low = bounds.get("Ge") or bounds.get("Gt")
    high = bounds.get("Le") or bounds.get("Lt")
    if field.annotation is not None and hasattr(field.annotation, "__args__"):
        return ", ".join(f"`{v}`" for v in field.annotation.__args__)
    if low is None or high is None:
        return ""
    left = "[" if "Ge" in bounds else "("
    right = "]" if "Le" in bounds else ")"
    lo = getattr(low, "ge", getattr(low, "gt", None))
    hi = getattr(high, "le", getattr(high, "lt", None))
    return f"{left}{_number(lo)}, {_number(hi)}{right}"


def _number(v: object) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def reference_markdown() -> str:
    """The config reference (docs/configuration.md): every key of every section with its
    default, from the core's defaults (the one source; a test checks Python's agree and the
    page holds exactly this)."""
    defaults = json.loads(_core.default_config())
    defaults["evolution"] = EvolutionConfig().model_dump(mode="json")
    lines = ["| key | default | allowed |", "|---|---|---|"]

    def walk(node: dict[str, Any], prefix: str) -> None:
        for key, value in node.items():
            path = f"{prefix}{key}"
            if isinstance(value, dict):
                walk(value, f"{path}.")
            else:
                shown = "none" if value is None else json.dumps(value, ensure_ascii=False)
                allowed = "`true`, `false`" if isinstance(value, bool) else _allowed(path)
                lines.append(f"| `{path}` | `{shown}` | {allowed} |")

    walk(defaults, "")
    return "\n".join(lines) + "\n"


@functools.cache
def _section_defaults(path: tuple[str, ...]) -> dict[str, Any]:
    """The default values of the section at ``path``, as a fingerprint dumps them (the
    keys of ``_LATER_DEFAULTS`` already left out)."""
    node: Any = Config().model_dump(mode="json", exclude_none=True)
    for key in path:
        node = node[key]
    later = {p[-1] for p in (*_LATER_DEFAULTS, *_LATER_SECTIONS) if p[:-1] == path}
    return {k: v for k, v in node.items() if k not in later}


def presets() -> list[str]:
    """Names of the presets shipped with the package."""
    files = resources.files("physfield").joinpath("presets").iterdir()
    return sorted(f.name.removesuffix(".toml") for f in files if f.name.endswith(".toml"))


class Config(Section):
    """A whole simulation config. Build one with ``preset``, ``from_toml`` or ``from_dict``."""

    area: AreaConfig = Field(default_factory=AreaConfig)
    field: FieldConfig = Field(default_factory=FieldConfig)
    agents: AgentsConfig = Field(default_factory=AgentsConfig)
    policy: PolicyConfig = Field(default_factory=PolicyConfig)
    coverage: CoverageConfig = Field(default_factory=CoverageConfig)
    episode: EpisodeConfig = Field(default_factory=EpisodeConfig)
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    comms: CommsConfig = Field(default_factory=CommsConfig)
    targets: TargetsConfig = Field(default_factory=TargetsConfig)
    sensing: SensingConfig = Field(default_factory=SensingConfig)
    airframe: AirframeConfig = Field(default_factory=AirframeConfig)
    wind: WindConfig = Field(default_factory=WindConfig)
    energy: EnergyConfig = Field(default_factory=EnergyConfig)
    evolution: EvolutionConfig = Field(default_factory=EvolutionConfig)

    # The core's reading of this config, made once on construction (which is when every
    # range is checked) and passed to every call into the core.
    _core_config: _core.CoreConfig | None = PrivateAttr(default=None)

    def model_post_init(self, context: Any, /) -> None:
        _reject_non_finite(self.model_dump(mode="python"), "")
        e = self.evolution
        for world in e.worlds:
            if world.preset not in presets():
                raise ConfigError(
                    f"config evolution.worlds: preset {world.preset!r} is unknown, choose from "
                    f"{presets()}"
                )
        if e.reference not in CONTROLLERS or e.reference == "physfield":
            raise ConfigError(
                f"config evolution.reference: must be a baseline of {list(CONTROLLERS)[1:]}, "
                f"got {e.reference!r}"
            )
        if e.worlds and e.duration_schedule:
            raise ConfigError(
                "config evolution.duration_schedule: not with evolution.worlds (each world "
                "keeps its own episode length)"
            )
        stages = e.duration_schedule
        if stages and stages[-1][1] != self.episode.duration:
            raise ConfigError(
                "config evolution.duration_schedule: its last stage must be episode.duration "
                f"({self.episode.duration:g} s), on which the best genome is chosen; got "
                f"{stages[-1][1]:g} s"
            )
        self.core()

    def core(self) -> _core.CoreConfig:
        """The config as the Rust core holds it: parsed and validated once, shared by every
        ``simulate``, ``evaluate``, stepper and Dask task of this config."""
        if self._core_config is None:  # after unpickling: the handle does not travel
            self._core_config = _core.CoreConfig(self.core_json())
        return self._core_config

    def __eq__(self, other: object) -> bool:
        # The values alone: two readings of one config hold different core handles.
        return isinstance(other, Config) and self.__dict__ == other.__dict__

    def __hash__(self) -> int:
        return hash(self.fingerprint())

    def __getstate__(self) -> dict[Any, Any]:
        state = super().__getstate__()
        return {**state, "__pydantic_private__": {"_core_config": None}}

    def model_copy(self, *, update: Mapping[str, Any] | None = None, deep: bool = False) -> Config:
        """A new config with top-level sections replaced by ``update``, validated again (a
        copy that skipped validation could carry a stale core config). Without ``update``
        it is ``self``: a config is frozen, so a copy would be the same value; ``deep`` is
        accepted for pydantic's signature and changes nothing."""
        if not update:
            return self
        return Config.model_validate({**dict(self), **update})

    def core_json(self) -> str:
        """The config as the Rust core reads it: an area file's obstacles first, then the
        config's own."""
        data = self.model_dump(mode="json", exclude={"evolution"})
        area = data["area"]
        for key in ("shape", "crs", "occupancy", "scale"):
            area.pop(key)
        file_obstacles = [o.model_dump(mode="json") for o in self.area.file_obstacles]
        area["obstacles"] = file_obstacles + area["obstacles"]
        return json.dumps(data)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Config:
        """Builds a config from nested dicts; unknown keys raise ``ConfigError``."""
        try:
            return cls.model_validate(data)
        except ValidationError as err:
            # A range error from the core comes wrapped; hand it on as it was raised.
            original = err.errors()[0].get("ctx", {}).get("error")
            if isinstance(original, PhysFieldError):  # a range error, a bad area file
                raise original from None
            raise ConfigError(_describe(err)) from None

    @classmethod
    def preset(cls, name: str) -> Config:
        """One of the shipped presets (``presets()`` lists them)."""
        if name not in presets():
            raise ConfigError(f"preset {name!r}: unknown, choose one of {presets()}")
        preset = resources.files("physfield").joinpath("presets", f"{name}.toml")
        data = tomllib.loads(preset.read_text())
        return cls.from_dict(_anchored(data, Path(str(preset)).parent))

    @classmethod
    def from_toml(cls, path: str | Path) -> Config:
        """Reads a TOML file; missing keys take their defaults. A missing, unreadable or
        malformed file raises ``ConfigError`` naming it."""
        try:
            data = tomllib.loads(Path(path).read_bytes().decode("utf-8"))
        except OSError as err:
            raise ConfigError(f"config file {path}: cannot read ({err.strerror})") from None
        except UnicodeDecodeError:
            raise ConfigError(f"config file {path}: not a text file (TOML is UTF-8)") from None
        except tomllib.TOMLDecodeError as err:
            raise ConfigError(f"config file {path}: {err}") from None
        try:
            return cls.from_dict(_anchored(data, Path(path).resolve().parent))
        except ConfigError as err:
            raise ConfigError(f"config file {path}: {str(err).removeprefix('config ')}") from None

    def fingerprint(self) -> str:
        """A short, stable fingerprint of the full config (its TOML, every default filled
        in): what a checkpoint and a Dask worker check a config by. Keys added since
        checkpoints were first written count only when they differ from their default, so
        a run written before they existed still resumes."""
        data = self.model_dump(mode="json", exclude_none=True)
        for path, default in _LATER_DEFAULTS.items():
            *sections, key = path
            node = data
            for section in sections:
                node = node[section]
            if node.get(key) == default:
                del node[key]
        for path in _LATER_SECTIONS:
            *sections, key = path
            node = data
            for section in sections:
                node = node[section]
            if node.get(key) == _section_defaults(path):
                del node[key]
        if data.get("comms") == {}:
            del data["comms"]
        if data["controller"].get("frontier") == {}:
            del data["controller"]["frontier"]
        return hashlib.sha256(tomli_w.dumps(data).encode()).hexdigest()[:16]

    def to_toml(self) -> str:
        """The full config as TOML text (``from_toml`` reads it back unchanged)."""
        return tomli_w.dumps(self.model_dump(mode="json", exclude_none=True))

    def with_overrides(self, overrides: dict[str, Any]) -> Config:
        """A copy with dotted keys replaced, e.g. ``{"agents.count": 8}``."""
        data = self.model_dump(mode="json")
        for dotted, value in overrides.items():
            *path, key = dotted.split(".")
            node = data
            for part in path:
                node = node.get(part) if isinstance(node, dict) else None
                if not isinstance(node, dict):
                    break
            if not path or not isinstance(node, dict) or not key:
                raise ConfigError(f"config {dotted}: unknown key")
            node[key] = value
        return Config.from_dict(data)
