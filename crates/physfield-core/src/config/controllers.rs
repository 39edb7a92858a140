//! The controllers' own sections (`[controller]` and one table per kind).

use serde::{Deserialize, Serialize};

use super::ControllerKind;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerConfig {
    pub kind: ControllerKind,
    pub repulsive: RepulsiveConfig,
    pub pherphys: PherphysConfig,
    pub stico: SticoConfig,
    pub lawnmower: LawnmowerConfig,
    pub correlated_walk: CorrelatedWalkConfig,
    pub coverage_field: CoverageFieldConfig,
    pub frontier: FrontierConfig,
    pub probability_field: ProbabilityFieldConfig,
    pub greedy_search: GreedySearchConfig,
    pub cyclic_patrol: CyclicPatrolConfig,
}

/// The cyclic patrol (`cyclic-patrol`): one closed tour through every coverable cell, the
/// agents spaced evenly along it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CyclicPatrolConfig {
    /// The tour's lane spacing, metres; 0 = the sensor width (as the lawnmower's).
    pub lane_spacing: f64,
    /// A waypoint is reached within this distance, metres.
    pub arrival_radius: f64,
}

impl Default for CyclicPatrolConfig {
    fn default() -> Self {
        Self { lane_spacing: 0.0, arrival_radius: 0.2 }
    }
}

/// The hand-set search field (`probability-field`): a generator's weight falls from
/// `improbable_weight` to `probable_weight` with the target belief's mass in its square.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProbabilityFieldConfig {
    /// Weight of the most probable square (negative attracts).
    pub probable_weight: f64,
    /// Weight of a square the belief holds nothing in (positive repels).
    pub improbable_weight: f64,
}

impl Default for ProbabilityFieldConfig {
    fn default() -> Self {
        Self { probable_weight: -100.0, improbable_weight: 100.0 }
    }
}

/// The greedy searcher (`greedy-search`): each agent heads for the cell with the most
/// `p/p_max − cost_weight·path/diagonal`, teammates' goals discounted as `frontier` does.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GreedySearchConfig {
    /// β: a cell's worth less β times its path length over the area's diagonal.
    pub cost_weight: f64,
    /// A cell this near a teammate's goal is worth less, down to nothing at it, metres.
    pub claim_radius: f64,
    /// A waypoint is reached within this distance, metres.
    pub arrival_radius: f64,
    /// Seconds between two choices of one agent's goal (the belief moves on).
    pub replan_interval: f64,
}

impl Default for GreedySearchConfig {
    fn default() -> Self {
        Self { cost_weight: 1.0, claim_radius: 4.0, arrival_radius: 0.2, replan_interval: 1.0 }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FrontierConfig {
    /// β: a target's utility less β times its path length over the area's diagonal.
    pub cost_weight: f64,
    /// A cell this near a teammate's target is worth less, down to nothing at it, metres.
    pub claim_radius: f64,
    /// A waypoint is reached within this distance, metres.
    pub arrival_radius: f64,
}

impl Default for FrontierConfig {
    fn default() -> Self {
        Self { cost_weight: 1.0, claim_radius: 6.0, arrival_radius: 0.2 }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoverageFieldConfig {
    /// Weight of a generator whose square is covered (positive repels).
    pub covered_weight: f64,
    /// Weight of a generator whose square is not yet covered (negative attracts).
    pub uncovered_weight: f64,
    /// Scales the uncovered weight by the uncovered fraction of the square, so that a
    /// nearly covered square pulls little (an agent does not settle on it).
    pub scale_uncovered: bool,
}

impl Default for CoverageFieldConfig {
    fn default() -> Self {
        Self { covered_weight: 100.0, uncovered_weight: -100.0, scale_uncovered: false }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RepulsiveConfig {
    /// Gain of the 1/r² repulsion between agents.
    pub agent_gain: f64,
    /// Gain of the 1/r² repulsion from walls and obstacle surfaces.
    pub wall_gain: f64,
    /// Forces from farther than this are not sensed, metres.
    pub range: f64,
    /// Force to commanded velocity, (m/s) per unit force.
    pub velocity_scale: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PherphysConfig {
    /// Seconds between two pheromones dropped by one agent.
    pub drop_interval: f64,
    /// Weight of a fresh pheromone (same kernel as a generator: k·w/(d² + 1)).
    pub initial_weight: f64,
    /// Seconds for a pheromone's weight to halve.
    pub half_life: f64,
    /// Pheromones weaker than this evaporate.
    pub min_weight: f64,
    /// Pheromones farther than this from an agent are not sensed, metres; 0 = unlimited.
    pub sense_range: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SticoConfig {
    /// Radius of each agent's circle, metres; 0 = sized so the team's circles tile the
    /// area: each agent's circle fills a square of area/agents.
    pub circle_radius: f64,
    /// Seconds between two trail marks of one agent.
    pub drop_interval: f64,
    /// Seconds a trail mark lasts.
    pub trail_lifetime: f64,
    /// How far from the agent's centre its two antennas reach, metres.
    pub sense_distance: f64,
    /// Angle of each antenna from the heading, degrees: one toward the circle's centre
    /// (inner), one away from it (outer).
    pub antenna_angle: f64,
    /// Radius of the antenna's sensing disc, metres.
    pub sense_radius: f64,
    /// Seconds after a reversal before the next one.
    pub cooldown: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CorrelatedWalkConfig {
    /// Standard deviation of the heading change every control interval, degrees.
    pub turn_sigma: f64,
    /// Lévy walk instead: straight flights of power-law length, each in a uniformly random
    /// direction (`turn_sigma` is then unused).
    pub levy: bool,
    /// Exponent μ of the flight-length density p(l) ∝ l^−μ, l ≥ `levy_min_flight`.
    pub levy_mu: f64,
    /// Shortest Lévy flight, metres.
    pub levy_min_flight: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LawnmowerConfig {
    /// Lane spacing, metres; 0 = the sensor width (2·sensor_radius, or one coverage cell).
    pub lane_spacing: f64,
    /// A waypoint is reached within this distance, metres.
    pub arrival_radius: f64,
    /// When an agent fails, the survivors take over its unswept lanes.
    pub replan: bool,
    /// How an empty area is divided among the agents: full-height strips, or compact
    /// blocks of equal area (for large teams).
    pub partition: Partition,
    /// Sweep again, back along the route, each time it is done (a patrol).
    pub repeat: bool,
}

/// The lawnmower's division of an empty area (`controller.lawnmower.partition`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Partition {
    /// One full-height strip per agent, left to right.
    #[default]
    Strips,
    /// Rows of blocks as near square as the team allows, one per agent, all of equal area.
    Blocks,
}

impl Default for RepulsiveConfig {
    /// Agents push each other ten times harder than the walls push them, so a team of
    /// five on 20 m × 20 m spreads out instead of huddling where the walls' pushes cancel.
    fn default() -> Self {
        Self { agent_gain: 10.0, wall_gain: 1.0, range: 10.0, velocity_scale: 1.0 }
    }
}

impl Default for PherphysConfig {
    fn default() -> Self {
        Self {
            drop_interval: 1.0,
            initial_weight: 100.0,
            half_life: 20.0,
            min_weight: 1.0,
            sense_range: 0.0,
        }
    }
}

impl Default for SticoConfig {
    fn default() -> Self {
        Self {
            circle_radius: 0.0,
            drop_interval: 0.2,
            trail_lifetime: 60.0,
            sense_distance: 0.6,
            antenna_angle: 45.0,
            sense_radius: 0.3,
            cooldown: 1.0,
        }
    }
}

impl Default for CorrelatedWalkConfig {
    fn default() -> Self {
        Self { turn_sigma: TURN_SIGMA_DEFAULT, levy: false, levy_mu: 2.0, levy_min_flight: 1.0 }
    }
}

/// The correlated walk's default heading jitter, degrees per control interval: the best of
/// a sweep on the `paper` world (docs/baselines.md).
pub const TURN_SIGMA_DEFAULT: f64 = 4.0;

impl Default for LawnmowerConfig {
    fn default() -> Self {
        Self {
            lane_spacing: 0.0,
            arrival_radius: 0.2,
            replan: false,
            partition: Partition::Strips,
            repeat: false,
        }
    }
}
