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
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, model_validator

from physfield import _core
from physfield.errors import ConfigError, PhysFieldError

__all__ = [
    "CONTROLLERS",
    "POLICY_INPUTS",
    "AgentsConfig",
    "AreaConfig",
    "BoxObstacle",
    "CircleObstacle",
    "Config",
    "ControllerConfig",
    "CorrelatedWalkConfig",
    "CoverageConfig",
    "CoverageFieldConfig",
    "EpisodeConfig",
    "EvolutionConfig",
    "FieldConfig",
    "PolicyConfig",
    "PolygonObstacle",
    "RandomObstaclesConfig",
    "presets",
    "reference_markdown",
]


class _Section(BaseModel):
    # Frozen: a Config is validated once and compiled into the core's ``CoreConfig``, which
    # every call reuses; a change is a new Config (``with_overrides``).
    model_config = ConfigDict(extra="forbid", frozen=True)


class BoxObstacle(_Section):
    """An axis-aligned box: centre and full size, metres."""

    kind: Literal["box"] = "box"
    center: tuple[float, float]
    size: tuple[float, float]


class CircleObstacle(_Section):
    """A circle: centre and radius, metres."""

    kind: Literal["circle"] = "circle"
    center: tuple[float, float]
    radius: float


class PolygonObstacle(_Section):
    """A simple polygon: its ring of vertices (not closed: the last joins the first),
    metres. Real areas (``area.shape``) become these: the parts of the bounding box outside
    the outline, and its holes."""

    kind: Literal["polygon"] = "polygon"
    points: tuple[tuple[float, float], ...]


Obstacle = Annotated[BoxObstacle | CircleObstacle | PolygonObstacle, Field(discriminator="kind")]


class RandomObstaclesConfig(_Section):
    """Obstacles drawn anew for every episode from its seed: how many, which shapes, how
    big (a box's sides, a circle's diameter) and the least free gap between any two and
    between each and the walls, metres."""

    count: tuple[int, int] = (1, 4)
    kinds: tuple[Literal["box", "circle"], ...] = ("box", "circle")
    size: tuple[float, float] = (1.0, 6.0)
    clearance: float = 1.0


class AreaConfig(_Section):
    """The search area, origin at its lower-left corner: a rectangle, or a real area read
    from a file (``shape``: a GeoJSON outline; ``occupancy``: a ROS map), whose bounding
    box then sets ``width`` and ``height``; fixed obstacles, and random ones
    (``random_obstacles``) that give each episode its own map."""

    width: float = 20.0
    height: float = 20.0
    obstacles: tuple[Obstacle, ...] = ()
    random_obstacles: RandomObstaclesConfig | None = None
    shape: str | None = None
    crs: Literal["metres", "lonlat"] = "metres"
    occupancy: str | None = None
    # Metres per area unit for a shape or occupancy file: the paper's world magnified.
    scale: float = Field(1.0, gt=0, le=1e4)
    # What ``shape`` or ``occupancy`` gave (not written to TOML: the file is).
    file_obstacles: tuple[Obstacle, ...] = Field(default=(), exclude=True)

    @model_validator(mode="before")
    @classmethod
    def _read_area_file(cls, data: Any) -> Any:
        if not isinstance(data, dict) or not (data.get("shape") or data.get("occupancy")):
            return data
        if data.get("shape") and data.get("occupancy"):
            raise ConfigError("config area: give shape or occupancy, not both")
        area = _area_file(
            str(data.get("shape") or data["occupancy"]),
            "shape" if data.get("shape") else "occupancy",
            str(data.get("crs", "metres")),
            float(data.get("scale", 1.0)),
        )
        return {
            **data,
            "width": area.width,
            "height": area.height,
            "file_obstacles": area.obstacles,
        }


class FieldConfig(_Section):
    """The generator grid and the potential k·w/(d²+1)."""

    generator_spacing: float = 1.0
    border_weight: float = 300.0
    k: float = 1.0


class AgentsConfig(_Section):
    """The team: bodies, the velocity command and its tracking."""

    count: int = 5
    radius: float = 0.25
    mass: float = 1.0
    velocity_scale: float = 0.02
    repulsion_radius: float = 2.0
    repulsion_gain: float = 1.0
    noise: float = 0.5
    max_speed: float = 1.0
    velocity_tau: float = 0.3
    max_accel: float = 3.0
    start_positions: tuple[tuple[float, float], ...] | None = None
    failures: int = 0
    failure_window: tuple[float, float] = (20.0, 60.0)


PolicyInput = Literal[
    "mean_distance",
    "previous_weight",
    "x",
    "y",
    "covered",
    "time_since_visit",
    "nearest_distance",
    "uncovered_nearby",
    "obstacle_distance",
    "coverable",
]
POLICY_INPUTS: tuple[str, ...] = PolicyInput.__args__  # type: ignore[attr-defined]
PAPER_INPUTS = ("mean_distance", "previous_weight", "x", "y")


class PolicyConfig(_Section):
    """The network inputs → hidden… → 1 and how often it reshapes the field."""

    inputs: tuple[PolicyInput, ...] = PAPER_INPUTS  # type: ignore[assignment]
    neighbourhood: float = 3.0
    hidden: tuple[int, ...] = (3,)
    field_update_interval: float = 2.0


class CoverageConfig(_Section):
    """The coverage grid; sensor_radius 0 means the cell under the agent centre."""

    cell: float = 1.0
    sensor_radius: float = 0.0


class EpisodeConfig(_Section):
    """Episode length and time steps, seconds."""

    duration: float = 120.0
    physics_dt: float = 1.0 / 60.0
    control_interval: float = 0.1


class RepulsiveConfig(_Section):
    """Howard, Matarić & Sukhatme (2002) deployment: 1/r² repulsion within ``range``."""

    agent_gain: float = 10.0
    wall_gain: float = 1.0
    range: float = 10.0
    velocity_scale: float = 1.0


class PherphysConfig(_Section):
    """Virtual pheromones with physics: drop interval, weight, half-life, evaporation."""

    drop_interval: float = 1.0
    initial_weight: float = 100.0
    half_life: float = 20.0
    min_weight: float = 1.0
    sense_range: float = 0.0


class SticoConfig(_Section):
    """StiCo: circle radius (0 = tile the area), trail marks, two antennas, a cooldown."""

    circle_radius: float = 0.0
    drop_interval: float = 0.2
    trail_lifetime: float = 60.0
    sense_distance: float = 0.6
    antenna_angle: float = 45.0
    sense_radius: float = 0.3
    cooldown: float = 1.0


class LawnmowerConfig(_Section):
    """Boustrophedon: lane spacing (0 = the sensor width) and waypoint arrival radius."""

    lane_spacing: float = 0.0
    arrival_radius: float = 0.2
    replan: bool = False


class CorrelatedWalkConfig(_Section):
    """Full speed, heading jittered by N(0, turn_sigma°) per control interval; or Lévy."""

    turn_sigma: float = 4.0
    levy: bool = False
    levy_mu: float = 2.0
    levy_min_flight: float = 1.0


ControllerKind = Literal[
    "physfield",
    "static-field",
    "random-walk",
    "repulsive",
    "pherphys",
    "stico",
    "lawnmower",
    "correlated-walk",
    "coverage-field",
]
CONTROLLERS: tuple[str, ...] = ControllerKind.__args__  # type: ignore[attr-defined]


class CoverageFieldConfig(_Section):
    """The hand-set field: covered generators get covered_weight, the rest uncovered_weight."""

    covered_weight: float = 100.0
    uncovered_weight: float = -100.0


class ControllerConfig(_Section):
    """What drives the agents: the paper's field controller, or a baseline."""

    kind: ControllerKind = "physfield"
    repulsive: RepulsiveConfig = Field(default_factory=RepulsiveConfig)
    pherphys: PherphysConfig = Field(default_factory=PherphysConfig)
    stico: SticoConfig = Field(default_factory=SticoConfig)
    lawnmower: LawnmowerConfig = Field(default_factory=LawnmowerConfig)
    correlated_walk: CorrelatedWalkConfig = Field(default_factory=CorrelatedWalkConfig)
    coverage_field: CoverageFieldConfig = Field(default_factory=CoverageFieldConfig)


class EvolutionConfig(_Section):
    """The search (docs/model.md): the paper's GA by default, or CMA-ES."""

    optimizer: Literal["ga", "cma"] = "ga"
    population: int = Field(50, ge=2, le=100_000)
    generations: int = Field(20, ge=1, le=100_000)
    episodes_per_eval: int = Field(1, ge=1, le=10_000)
    selectivity: float = Field(0.05, ge=0.0, le=1.0)
    mutation_rate: float = Field(0.01, ge=0.0, le=1.0)
    mutation_sigma: float = Field(0.5, ge=0.0, le=1.0e3)
    cma_sigma: float = Field(1.0, gt=0.0, le=1.0e3)
    test_seeds: int = Field(20, ge=2, le=100_000)
    seed: int = Field(0, ge=0, lt=2**63)


@functools.lru_cache(maxsize=32)
def _area_file_cached(path: str, kind: str, crs: str, scale: float, stamp: tuple[int, int]) -> Any:
    from physfield import areas

    if kind == "shape":
        return areas.load_shape(path, crs, scale)
    return areas.load_occupancy(path, scale)


def _area_file(path: str, kind: str, crs: str, scale: float) -> Any:
    """The area a shape or occupancy file gives, read once per file version (configs are
    copied often: ``with_overrides`` reads the file again otherwise)."""
    try:
        st = Path(path).stat()
        stamp = (st.st_mtime_ns, st.st_size)
    except OSError:
        stamp = (0, 0)  # the reader names the missing file
    return _area_file_cached(path, kind, crs, scale, stamp)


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


def reference_markdown() -> str:
    """The config reference (docs/configuration.md): every key of every section with its
    default, from the core's defaults (the one source; a test checks Python's agree and the
    page holds exactly this)."""
    defaults = json.loads(_core.default_config())
    defaults["evolution"] = EvolutionConfig().model_dump(mode="json")
    lines = ["| key | default |", "|---|---|"]

    def walk(node: dict[str, Any], prefix: str) -> None:
        for key, value in node.items():
            path = f"{prefix}{key}"
            if isinstance(value, dict):
                walk(value, f"{path}.")
            else:
                shown = "none" if value is None else json.dumps(value, ensure_ascii=False)
                lines.append(f"| `{path}` | `{shown}` |")

    walk(defaults, "")
    return "\n".join(lines) + "\n"


def presets() -> list[str]:
    """Names of the presets shipped with the package."""
    files = resources.files("physfield").joinpath("presets").iterdir()
    return sorted(f.name.removesuffix(".toml") for f in files if f.name.endswith(".toml"))


class Config(_Section):
    """A whole simulation config. Build one with ``preset``, ``from_toml`` or ``from_dict``."""

    area: AreaConfig = Field(default_factory=AreaConfig)
    field: FieldConfig = Field(default_factory=FieldConfig)
    agents: AgentsConfig = Field(default_factory=AgentsConfig)
    policy: PolicyConfig = Field(default_factory=PolicyConfig)
    coverage: CoverageConfig = Field(default_factory=CoverageConfig)
    episode: EpisodeConfig = Field(default_factory=EpisodeConfig)
    controller: ControllerConfig = Field(default_factory=ControllerConfig)
    evolution: EvolutionConfig = Field(default_factory=EvolutionConfig)

    # The core's reading of this config, made once on construction (which is when every
    # range is checked) and passed to every call into the core.
    _core_config: _core.CoreConfig | None = PrivateAttr(default=None)

    def model_post_init(self, context: Any, /) -> None:
        _reject_non_finite(self.model_dump(mode="python"), "")
        self._core_config = _core.CoreConfig(self.core_json())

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
        """A copy with top-level sections replaced by ``update``, validated again (a copy
        that skipped validation could carry a stale core config)."""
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
        """One of the shipped presets: ``paper`` or ``paper-30s``."""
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
        in): what a checkpoint and a Dask worker check a config by."""
        return hashlib.sha256(self.to_toml().encode()).hexdigest()[:16]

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
