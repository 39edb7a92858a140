"""The sections of a config: one pydantic model each, frozen, unknown keys refused. The
ranges live in the Rust core, which every ``Config`` is checked against (``config.py``)."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator

from physfield.core_schema import schema
from physfield.errors import ConfigError

__all__ = [
    "PAPER_INPUTS",
    "POLICY_INPUTS",
    "AgentsConfig",
    "AirframeConfig",
    "AreaConfig",
    "BoxObstacle",
    "CircleObstacle",
    "CommsConfig",
    "CoverageConfig",
    "EnergyConfig",
    "EpisodeConfig",
    "EvolutionConfig",
    "FieldConfig",
    "MovingObstacle",
    "Obstacle",
    "PolicyConfig",
    "PolicyInput",
    "PolygonObstacle",
    "PositionNoiseConfig",
    "RandomObstaclesConfig",
    "RandomRoomsConfig",
    "Section",
    "SensingConfig",
    "TargetsConfig",
    "WindConfig",
    "read_area_file",
]


class Section(BaseModel):
    # Frozen: a Config is validated once and compiled into the core's ``CoreConfig``, which
    # every call reuses; a change is a new Config (``with_overrides``).
    model_config = ConfigDict(extra="forbid", frozen=True)


class BoxObstacle(Section):
    """An axis-aligned box: centre and full size, metres."""

    kind: Literal["box"] = "box"
    center: tuple[float, float]
    size: tuple[float, float]


class CircleObstacle(Section):
    """A circle: centre and radius, metres."""

    kind: Literal["circle"] = "circle"
    center: tuple[float, float]
    radius: float


class PolygonObstacle(Section):
    """A simple polygon: its ring of vertices (not closed: the last joins the first),
    metres. Real areas (``area.shape``) become these: the parts of the bounding box outside
    the outline, and its holes."""

    kind: Literal["polygon"] = "polygon"
    points: tuple[tuple[float, float], ...]


Obstacle = Annotated[BoxObstacle | CircleObstacle | PolygonObstacle, Field(discriminator="kind")]


class RandomObstaclesConfig(Section):
    """Obstacles drawn anew for every episode from its seed: how many, which shapes, how
    big (a box's sides, a circle's diameter) and the least free gap between any two and
    between each and the walls, metres."""

    count: tuple[int, int] = (1, 4)
    kinds: tuple[Literal["box", "circle"], ...] = ("box", "circle")
    size: tuple[float, float] = (1.0, 6.0)
    clearance: float = 1.0


class RandomRoomsConfig(Section):
    """A floor plan drawn anew for every episode from its seed (docs/maps.md#floor-plans):
    ``rooms`` by recursive division of the area, doors ``door`` metres wide on a spanning
    tree of the rooms and on ``loops`` of the other walls between two rooms, walls
    ``wall`` metres thick."""

    rooms: tuple[int, int] = (4, 8)
    door: float = 1.2
    wall: float = 0.2
    loops: float = 0.0


class MovingObstacle(Section):
    """A box (``size``, its sides) or circle (``radius``) whose centre moves along
    ``waypoints`` (looped: the last joins the first) at ``speed`` m/s, from the first
    (docs/targets.md#traffic-areamoving_obstacles)."""

    kind: Literal["box", "circle"] = "box"
    size: tuple[float, float] = (1.0, 1.0)
    radius: float = 0.5
    waypoints: tuple[tuple[float, float], ...] = ((10.0, 10.0),)
    speed: float = 0.5


#: Metres per area unit: positive, at most 10 km.
Scale = Annotated[float, Field(gt=0, le=1e4)]
_SCALE: TypeAdapter[float] = TypeAdapter(Scale)


class AreaConfig(Section):
    """The search area, origin at its lower-left corner: a rectangle, or a real area read
    from a file (``shape``: a GeoJSON outline; ``occupancy``: a ROS map), whose bounding
    box then sets ``width`` and ``height``; fixed obstacles, and random ones
    (``random_obstacles``) and random floor plans (``random_rooms``) that give each episode
    its own map."""

    width: float = 20.0
    height: float = 20.0
    obstacles: tuple[Obstacle, ...] = ()
    random_obstacles: RandomObstaclesConfig | None = None
    random_rooms: RandomRoomsConfig | None = None
    moving_obstacles: tuple[MovingObstacle, ...] = ()
    shape: str | None = None
    crs: Literal["metres", "lonlat"] = "metres"
    occupancy: str | None = None
    # Metres per area unit for a shape or occupancy file: the paper's world magnified.
    scale: Scale = 1.0
    # What ``shape`` or ``occupancy`` gave (not written to TOML: the file is).
    file_obstacles: tuple[Obstacle, ...] = Field(default=(), exclude=True)

    @model_validator(mode="before")
    @classmethod
    def _read_area_file(cls, data: Any) -> Any:
        if not isinstance(data, dict) or not (data.get("shape") or data.get("occupancy")):
            return data
        if data.get("shape") and data.get("occupancy"):
            raise ConfigError("config area: give shape or occupancy, not both")
        try:
            scale = _SCALE.validate_python(data.get("scale", 1.0))
        except ValidationError:
            return data  # the field's own check names the bad scale; no file is read
        area = _area_file(
            str(data.get("shape") or data["occupancy"]),
            "shape" if data.get("shape") else "occupancy",
            str(data.get("crs", "metres")),
            scale,
        )
        return {
            **data,
            "width": area.width,
            "height": area.height,
            "file_obstacles": area.obstacles,
        }


class FieldConfig(Section):
    """The generator grid and the potential k·w/(d²+1); d is the straight line, or with
    ``distance = "path"`` the shortest path round obstacles (docs/model.md#path-distance).
    How agents read it (docs/model.md#how-agents-read-the-field): ``combine = "sum"``, the
    paper's force, or ``"sharpened"``, the attracting pulls' directions weighted by pull to
    the power ``sharpness``; ``speed = "scaled"`` (``velocity_scale`` times it) or ``"full"``
    (``max_speed`` along it); ``endgame`` > 0: a square at least that covered gives its pull
    to its uncovered cells, each at ``endgame_weight``."""

    generator_spacing: float = 1.0
    border_weight: float = 300.0
    k: float = 1.0
    solver: Literal["direct", "split"] = "direct"
    split_radius: float = 6.0
    split_order: int = 6
    distance: Literal["euclidean", "path"] = "euclidean"
    combine: Literal["sum", "sharpened"] = "sum"
    sharpness: float = 4.0
    speed: Literal["scaled", "full"] = "scaled"
    endgame: float = 0.0
    endgame_weight: float = -20.0


class AgentsConfig(Section):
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


# The inputs the core knows (its schema), checked as a Literal like the controller kinds.
POLICY_INPUTS: tuple[str, ...] = schema().enums["policy.inputs"]
if TYPE_CHECKING:
    PolicyInput = str
else:
    PolicyInput = Literal[POLICY_INPUTS]
PAPER_INPUTS = ("mean_distance", "previous_weight", "x", "y")


class PolicyConfig(Section):
    """The network inputs → hidden… → 1, how often it reshapes the field, and the weights
    its output spans (``weight_range``, within ±100)."""

    inputs: tuple[PolicyInput, ...] = PAPER_INPUTS  # type: ignore[assignment]
    neighbourhood: float = 3.0
    hidden: tuple[int, ...] = (3,)
    field_update_interval: float = 2.0
    weight_range: tuple[float, float] = (-100.0, 100.0)


class CoverageConfig(Section):
    """The coverage grid; sensor_radius 0 means the cell under the agent centre."""

    cell: float = 1.0
    sensor_radius: float = 0.0


class EpisodeConfig(Section):
    """Episode length and time steps, seconds; ``stop = "all_found"`` ends it as soon as
    every target is found."""

    duration: float = 120.0
    physics_dt: float = 1.0 / 60.0
    control_interval: float = 0.1
    stop: Literal["duration", "all_found"] = "duration"


class CommsConfig(Section):
    """What each agent knows of the others (docs/comms.md): ``global``, one shared map
    read at once; ``local``, each agent's own belief, exchanged every ``interval`` seconds
    with the teammates within ``range`` metres, each message lost with probability
    ``loss``; a teammate unheard for ``failure_timeout`` seconds is believed failed."""

    mode: Literal["global", "local"] = "global"
    range: float = 5.0
    interval: float = 1.0
    loss: float = 0.2
    failure_timeout: float = 5.0


class PositionNoiseConfig(Section):
    """The error on the positions the controllers and the network see, as a GPS fix has
    it (docs/uavs.md#position-noise): ``sigma`` metres of fresh noise every control
    interval plus a bias of ``bias_sigma`` metres drifting over ``bias_tau`` seconds, per
    agent and axis. Coverage and physics keep the true positions. All zero: none."""

    sigma: float = 0.0
    bias_sigma: float = 0.0
    bias_tau: float = 60.0


class SensingConfig(Section):
    """What the agents know of the obstacles (docs/maps.md#unknown-maps): ``known``, every
    one from the start; ``sensed``, found in flight within ``range`` metres and in line of
    sight. ``position``: the error on the positions they see."""

    obstacles: Literal["known", "sensed"] = "known"
    range: float = 3.0
    position: PositionNoiseConfig = Field(default_factory=PositionNoiseConfig)


class AirframeConfig(Section):
    """The vehicle every command passes through (docs/uavs.md#airframes): ``holonomic``,
    any velocity (the paper's discs); ``unicycle``, along its heading, turning at most
    ``max_turn_rate`` degrees a second and slowing for a turn; ``fixed_wing``, never below
    ``min_speed`` m/s, circling at its least radius when told to stop. The top speed and
    acceleration are ``agents.max_speed`` and ``agents.max_accel``."""

    kind: Literal["holonomic", "unicycle", "fixed_wing"] = "holonomic"
    max_turn_rate: float = 90.0
    min_speed: float = 0.0


class WindConfig(Section):
    """The air the agents fly in (docs/uavs.md#wind): a ``mean`` (m/s, x and y) plus gusts
    of ``sigma`` m/s per axis with correlation time ``tau`` seconds, per episode from its
    seed. The controllers' commands are air velocities; with ``compensate`` each autopilot
    takes the mean wind off them."""

    mean: tuple[float, float] = (0.0, 0.0)
    sigma: float = 0.0
    tau: float = 5.0
    compensate: bool = False


class EnergyConfig(Section):
    """Battery endurance (docs/uavs.md#endurance): a full battery holds ``capacity`` seconds
    of flight at cruise (``agents.max_speed``; 0: agents fly forever). An agent turns for the
    nearest of ``bases`` by path when what is left reaches the flight home plus ``reserve``
    seconds, lands, swaps for ``swap_time`` seconds and takes off again. Power at airspeed v
    is ``hover + (1 - hover)·(v/cruise)²`` for a multirotor and ``induced·(cruise/v) +
    (1 - induced)·(v/cruise)³`` for a fixed wing, as shares of the power at cruise."""

    capacity: float = 0.0
    reserve: float = 30.0
    bases: list[tuple[float, float]] = Field(default_factory=list)
    swap_time: float = 60.0
    hover: float = 0.7
    induced: float = 0.5


class TargetsConfig(Section):
    """Targets to find (docs/targets.md): ``count`` of them (0: none), moving by
    ``motion`` (``speed`` m/s; a ``drift`` velocity; evasive ones flee agents within
    ``wariness`` metres, and with ``predict_flight`` the belief predicts it), detected with
    probability ``detect_probability`` per second in an agent's footprint, starting from a
    ``uniform`` or ``gaussian`` prior (``center``, ``sigma``); the ``detection`` fitness
    counts a target never found as the episode's end plus ``miss_penalty`` seconds."""

    count: int = 0
    motion: Literal["static", "random_walk", "drift", "evasive"] = "static"
    speed: float = 0.2
    drift: tuple[float, float] = (0.0, 0.0)
    wariness: float = 3.0
    predict_flight: bool = False
    detect_probability: float = 0.9
    prior: Literal["uniform", "gaussian"] = "uniform"
    center: tuple[float, float] = (10.0, 10.0)
    sigma: float = 3.0
    miss_penalty: float = 60.0


#: What evolution can score a genome by (``evolution.fitness``, and a mixture's worlds').
Fitness = Literal["coverage", "coverage_mean", "idleness", "idleness_worst", "detection"]


class EvolutionWorld(Section):
    """One world of a mixture (``evolution.worlds``): a preset, its weight, and the fitness
    it is scored by (its preset's own, unless named)."""

    preset: str
    weight: float = Field(1.0, gt=0.0, le=1.0e6)
    fitness: Fitness | None = None


class EvolutionConfig(Section):
    """The search (docs/model.md): the paper's GA by default, or CMA-ES."""

    optimizer: Literal["ga", "cma"] = "ga"
    #: What evolution maximises: the area covered (the paper's), the area covered averaged
    #: over the episode (``coverage_mean``: among teams that cover it all, the sooner),
    #: minus the mean idleness (``idleness``: a patrol that leaves no place unseen for
    #: long), minus the worst (``idleness_worst``: the place it neglects most), or minus
    #: the mean time to detection (``detection``: a search that finds targets fast).
    fitness: Fitness = "coverage"
    population: int = Field(50, ge=2, le=100_000)
    generations: int = Field(20, ge=1, le=100_000)
    episodes_per_eval: int = Field(1, ge=1, le=10_000)
    selectivity: float = Field(0.05, ge=0.0, le=1.0)
    mutation_rate: float = Field(0.01, ge=0.0, le=1.0)
    mutation_sigma: float = Field(0.5, ge=0.0, le=1.0e3)
    cma_sigma: float = Field(1.0, gt=0.0, le=1.0e3)
    test_seeds: int = Field(20, ge=2, le=100_000)
    seed: int = Field(0, ge=0, lt=2**63)
    #: How a genome's episodes make its fitness: their ``mean`` (the paper's), or ``cvar``,
    #: the mean of its worst ``cvar_fraction`` of them (a field not tuned to easy maps).
    aggregate: Literal["mean", "cvar"] = "mean"
    cvar_fraction: float = Field(0.25, gt=0.0, le=1.0)
    #: Shorter episodes for the first generations: ``[[generation, seconds], ...]``, each
    #: from its generation on, ascending, the last at ``episode.duration``; the best genome
    #: is chosen among the generations scored on ``episode.duration``.
    duration_schedule: tuple[tuple[int, float], ...] = ()
    #: Score each genome on a mixture of worlds instead of this config's own: each a
    #: preset flown with this config's network and reading of the field, its fitness over
    #: the mean of a reference controller's (``reference``) on the same seeds, weighted.
    worlds: tuple[EvolutionWorld, ...] = ()
    reference: str = "frontier"
    #: CMA-ES restarts: a run starts again once pycma's stop rules fire (not for equal
    #: fitness) or its best has not risen for ``restart_patience`` generations, ``restarts``
    #: times at most, with twice the population (``ipop``) or, in turn, small populations
    #: too (``bipop``).
    restarts: int = Field(0, ge=0, le=1000)
    restart_regime: Literal["ipop", "bipop"] = "ipop"
    restart_patience: int = Field(5, ge=1, le=100_000)
    #: Episodes the run may spend (0: ``generations`` decides). With a budget the run goes
    #: on while the next generation fits in it, whatever ``generations`` says.
    budget: int = Field(0, ge=0, le=10**12)
    #: Episodes each generation's best genome is scored on again once the run ends (0:
    #: none): the one with the best fitness there becomes the run's best. A generation's
    #: best won on that generation's own few seeds, some easier than others.
    reselect: int = Field(0, ge=0, le=10_000)

    @model_validator(mode="after")
    def _restarts_need_cma(self) -> EvolutionConfig:
        if self.restarts and self.optimizer != "cma":
            raise ValueError(
                f'config evolution.restarts: needs optimizer = "cma", got {self.restarts} '
                f"restarts with {self.optimizer!r}"
            )
        if self.budget and self.budget < self.population * self.episodes_per_eval:
            raise ValueError(
                f"config evolution.budget: must be 0 or at least one generation "
                f"({self.population * self.episodes_per_eval} episodes), got {self.budget}"
            )
        return self

    @model_validator(mode="after")
    def _schedule_ascends(self) -> EvolutionConfig:
        stages = self.duration_schedule
        for k, (generation, seconds) in enumerate(stages):
            if generation < 0 or (k and generation <= stages[k - 1][0]):
                raise ValueError(
                    "config evolution.duration_schedule: generations must ascend from 0 on, "
                    f"got {[list(s) for s in stages]}"
                )
            if not 0 < seconds <= 1e6:
                raise ValueError(
                    "config evolution.duration_schedule: seconds must be in (0, 1e6], got "
                    f"{seconds}"
                )
        return self


@functools.lru_cache(maxsize=32)
def read_area_file(path: str, kind: str, crs: str, scale: float, stamp: tuple[int, int]) -> Any:
    """The ``areas.Area`` of a shape or occupancy file, cached per file version (``stamp``:
    its modification time and size)."""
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
    return read_area_file(path, kind, crs, scale, stamp)
