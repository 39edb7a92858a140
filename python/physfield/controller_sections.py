"""The controllers' config sections (``[controller]`` and ``[controller.<section>]``), one
frozen pydantic model each, beside the kind that names the controller: the registry's
kinds, checked as a Literal (docs/baselines.md)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import Field

from physfield.registry import kinds
from physfield.sections import Section

__all__ = [
    "CONTROLLERS",
    "ControllerConfig",
    "CorrelatedWalkConfig",
    "CoverageFieldConfig",
    "CyclicPatrolConfig",
    "FrontierConfig",
    "GreedySearchConfig",
    "LawnmowerConfig",
    "PherphysConfig",
    "ProbabilityFieldConfig",
    "RepulsiveConfig",
    "SticoConfig",
]


class RepulsiveConfig(Section):
    """Howard, Matarić & Sukhatme (2002) deployment: 1/r² repulsion within ``range``."""

    agent_gain: float = 10.0
    wall_gain: float = 1.0
    range: float = 10.0
    velocity_scale: float = 1.0


class PherphysConfig(Section):
    """Virtual pheromones with physics: drop interval, weight, half-life, evaporation."""

    drop_interval: float = 1.0
    initial_weight: float = 100.0
    half_life: float = 20.0
    min_weight: float = 1.0
    sense_range: float = 0.0


class SticoConfig(Section):
    """StiCo: circle radius (0 = tile the area), trail marks, two antennas, a cooldown."""

    circle_radius: float = 0.0
    drop_interval: float = 0.2
    trail_lifetime: float = 60.0
    sense_distance: float = 0.6
    antenna_angle: float = 45.0
    sense_radius: float = 0.3
    cooldown: float = 1.0


class LawnmowerConfig(Section):
    """Boustrophedon: lane spacing (0 = the sensor width), waypoint arrival radius,
    replanning after failures, and how an empty area is divided (strips or blocks)."""

    lane_spacing: float = 0.0
    arrival_radius: float = 0.2
    replan: bool = False
    partition: Literal["strips", "blocks"] = "strips"
    repeat: bool = False


class CorrelatedWalkConfig(Section):
    """Full speed, heading jittered by N(0, turn_sigma°) per control interval; or Lévy."""

    turn_sigma: float = 4.0
    levy: bool = False
    levy_mu: float = 2.0
    levy_min_flight: float = 1.0


# The kinds the core registers (`physfield.controllers()`), checked as a Literal so that a
# misspelt kind gets pydantic's own message listing them.
CONTROLLERS: tuple[str, ...] = kinds()
if TYPE_CHECKING:
    ControllerKind = str
else:
    ControllerKind = Literal[CONTROLLERS]


class CoverageFieldConfig(Section):
    """The hand-set field: covered generators get covered_weight, the rest uncovered_weight
    (with ``scale_uncovered``, times the uncovered fraction of their square)."""

    covered_weight: float = 100.0
    uncovered_weight: float = -100.0
    scale_uncovered: bool = False


class FrontierConfig(Section):
    """Frontier coverage (Burgard et al. 2005): a target's utility less ``cost_weight``
    times its path length over the area's diagonal; a cell within ``claim_radius`` metres
    of a teammate's target is worth less; waypoints reached within ``arrival_radius``."""

    cost_weight: float = 1.0
    claim_radius: float = 6.0
    arrival_radius: float = 0.2


class ProbabilityFieldConfig(Section):
    """The hand-set search field: a generator's weight goes from ``improbable_weight`` (no
    target belief in its square) to ``probable_weight`` (the most probable square)."""

    probable_weight: float = -100.0
    improbable_weight: float = 100.0


class GreedySearchConfig(Section):
    """The greedy searcher: each agent heads for the cell with the most target probability
    (over the largest) less ``cost_weight`` times its path over the diagonal, a teammate's
    goal discounting cells within ``claim_radius``; it chooses again every
    ``replan_interval`` seconds."""

    cost_weight: float = 1.0
    claim_radius: float = 4.0
    arrival_radius: float = 0.2
    replan_interval: float = 1.0


class CyclicPatrolConfig(Section):
    """The cyclic patrol (Chevaleyre 2004): one closed tour of every cell, its lanes
    ``lane_spacing`` metres apart (0: the sensor's width), waypoints reached within
    ``arrival_radius``."""

    lane_spacing: float = 0.0
    arrival_radius: float = 0.2


class ControllerConfig(Section):
    """What drives the agents: the paper's field controller, or a baseline."""

    kind: ControllerKind = "physfield"
    repulsive: RepulsiveConfig = Field(default_factory=RepulsiveConfig)
    pherphys: PherphysConfig = Field(default_factory=PherphysConfig)
    stico: SticoConfig = Field(default_factory=SticoConfig)
    lawnmower: LawnmowerConfig = Field(default_factory=LawnmowerConfig)
    correlated_walk: CorrelatedWalkConfig = Field(default_factory=CorrelatedWalkConfig)
    coverage_field: CoverageFieldConfig = Field(default_factory=CoverageFieldConfig)
    frontier: FrontierConfig = Field(default_factory=FrontierConfig)
    probability_field: ProbabilityFieldConfig = Field(default_factory=ProbabilityFieldConfig)
    greedy_search: GreedySearchConfig = Field(default_factory=GreedySearchConfig)
    cyclic_patrol: CyclicPatrolConfig = Field(default_factory=CyclicPatrolConfig)
