//! The episode configuration: plain serde structs with the documented defaults (see the
//! docs' model page), JSON in and out, and `ValidConfig`, a config that passed `validate`
//! (in `validate.rs`).

mod kinds;
mod obstacle;
mod schema;
mod validate;

pub use kinds::{registry_json, ControllerInfo, ControllerKind, REGISTRY};
pub use obstacle::{obstacles_json, ring_area, ring_segments, Obstacle};
pub use schema::{schema_json, variants, End, Range, RANGES, RULES};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Everything one episode needs. Sections mirror the TOML file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub area: AreaConfig,
    pub field: FieldConfig,
    pub agents: AgentsConfig,
    pub policy: PolicyConfig,
    pub coverage: CoverageConfig,
    pub episode: EpisodeConfig,
    pub controller: ControllerConfig,
    pub comms: CommsConfig,
    pub targets: TargetsConfig,
    pub sensing: SensingConfig,
}

/// What the agents know of the obstacles (`[sensing]`, docs/maps.md#unknown-maps).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingConfig {
    /// `known`: every obstacle from the start (the paper's world); `sensed`: found in
    /// flight, within `range` and in line of sight.
    pub obstacles: SensedObstacles,
    /// How far an agent sees obstacles, metres.
    pub range: f64,
}

/// `sensing.obstacles`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensedObstacles {
    #[default]
    Known,
    Sensed,
}

impl Default for SensingConfig {
    fn default() -> Self {
        Self { obstacles: SensedObstacles::Known, range: 3.0 }
    }
}

/// Targets to find (`[targets]`, docs/targets.md): none by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetsConfig {
    /// How many targets; 0: none (the coverage world).
    pub count: usize,
    /// How they move.
    pub motion: TargetMotion,
    /// Their speed, m/s (a random walk's, an evasive target's flight, and the drift's
    /// wander on top of it).
    pub speed: f64,
    /// The drift's velocity, m/s.
    pub drift: [f64; 2],
    /// An evasive target flees the nearest working agent within this distance, metres.
    pub wariness: f64,
    /// Whether the belief predicts an evasive target's flight (away from the nearest
    /// working agent within `wariness`), not a random walk at its speed.
    pub predict_flight: bool,
    /// The chance per second that an agent whose footprint holds a target detects it.
    pub detect_probability: f64,
    /// Where they start: uniform over the free area, or a Gaussian around `center`.
    pub prior: TargetPrior,
    /// The Gaussian prior's centre, metres.
    pub center: [f64; 2],
    /// The Gaussian prior's standard deviation per axis, metres.
    pub sigma: f64,
    /// What the `detection` fitness adds to the duration for a target never found, seconds.
    pub miss_penalty: f64,
}

/// `targets.motion`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetMotion {
    /// They stay where they start.
    #[default]
    Static,
    /// Straight legs at `speed`, each in a new uniform direction (one second each on
    /// average).
    RandomWalk,
    /// The `drift` velocity, plus a random walk at `speed`.
    Drift,
    /// Away from the nearest working agent within `wariness` at `speed`; else a random walk.
    Evasive,
}

/// `targets.prior`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetPrior {
    #[default]
    Uniform,
    Gaussian,
}

impl Default for TargetsConfig {
    fn default() -> Self {
        Self {
            count: 0,
            motion: TargetMotion::Static,
            speed: 0.2,
            drift: [0.0, 0.0],
            wariness: 3.0,
            predict_flight: false,
            detect_probability: 0.9,
            prior: TargetPrior::Uniform,
            center: [10.0, 10.0],
            sigma: 3.0,
            miss_penalty: 60.0,
        }
    }
}

/// What each agent knows of the others (`[comms]`, docs/comms.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommsConfig {
    /// `global`: every controller reads the team's one map (the paper's world); `local`:
    /// each agent acts on its own belief, exchanged with the teammates within `range`.
    pub mode: CommsMode,
    /// Radio range, metres (one past the area's diagonal reaches everyone).
    pub range: f64,
    /// Seconds between exchanges (a multiple of the control interval, at least one).
    pub interval: f64,
    /// Probability that one message (one sender to one receiver) is lost.
    pub loss: f64,
    /// A teammate unheard for this long is believed failed, seconds.
    pub failure_timeout: f64,
}

/// `comms.mode`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CommsMode {
    /// One shared map that every agent reads at once.
    #[default]
    Global,
    /// One belief per agent, merged with what its neighbours send.
    Local,
}

impl Default for CommsConfig {
    fn default() -> Self {
        Self { mode: CommsMode::Global, range: 5.0, interval: 1.0, loss: 0.2, failure_timeout: 5.0 }
    }
}

/// One named per-generator input of the policy network (`[policy] inputs`); what each
/// reads is `meaning`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyInput {
    MeanDistance,
    PreviousWeight,
    X,
    Y,
    Covered,
    TimeSinceVisit,
    NearestDistance,
    UncoveredNearby,
    ObstacleDistance,
    Coverable,
    PathNearestDistance,
    PathUncovered,
    VisitAge,
    TargetProbability,
    Known,
    TargetNearby,
    SecondNearestDistance,
}

impl PolicyInput {
    /// What the input reads, as the docs, the figures and an exported policy say it (the
    /// one place it is written).
    pub fn meaning(self) -> &'static str {
        use PolicyInput::*;
        match self {
            MeanDistance => "mean distance to the working agents / area diagonal",
            PreviousWeight => "previous weight / 100",
            X => "generator x / width",
            Y => "generator y / height",
            Covered => "covered fraction of the generator's own square",
            TimeSinceVisit => {
                "seconds since its square was last sensed / duration, clipped to 1 (1: never)"
            }
            NearestDistance => "distance to the nearest working agent / area diagonal",
            UncoveredNearby => "uncovered fraction of the cells within policy.neighbourhood",
            ObstacleDistance => {
                "distance to the nearest obstacle or wall / area diagonal (0 inside one)"
            }
            Coverable => "coverable fraction of the generator's own square",
            PathNearestDistance => {
                "path distance to the nearest working agent / area diagonal, clipped to 1 \
                 (1: none reaches)"
            }
            PathUncovered => {
                "path distance to the nearest uncovered coverable cell / area diagonal, \
                 clipped to 1 (1: none left or reachable)"
            }
            // On a clock that does not stretch with the episode (`VISIT_AGE_SCALE`), so a
            // network evolved on short episodes reads long ones alike.
            VisitAge => {
                "seconds since its square was last sensed / 30 s, clipped to 1 (1: never, or \
                 long ago)"
            }
            TargetProbability => {
                "the target belief's mass in the generator's square / the largest square's \
                 (0 without targets)"
            }
            Known => {
                "known fraction of the cells of the generator's own square (1 with known \
                 obstacles)"
            }
            TargetNearby => {
                "the target belief's mass within policy.neighbourhood / the largest \
                 generator's (0 without targets)"
            }
            SecondNearestDistance => {
                "distance to the second-nearest working agent / area diagonal (1: fewer than \
                 two working)"
            }
        }
    }
}

/// Seconds of `visit_age`'s unit: a square last sensed this long ago or more reads 1.
pub const VISIT_AGE_SCALE: f64 = 30.0;

impl PolicyInput {
    /// Whether the input reads path distances (the map then builds its path field).
    pub fn is_path(self) -> bool {
        matches!(self, PolicyInput::PathNearestDistance | PolicyInput::PathUncovered)
    }
}

/// The paper's four inputs, in its order.
pub const PAPER_INPUTS: [PolicyInput; 4] =
    [PolicyInput::MeanDistance, PolicyInput::PreviousWeight, PolicyInput::X, PolicyInput::Y];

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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AreaConfig {
    /// Extent along x, metres.
    pub width: f64,
    /// Extent along y, metres.
    pub height: f64,
    /// Static obstacles inside the area, the same in every episode.
    pub obstacles: Vec<Obstacle>,
    /// Obstacles drawn anew for every episode from its seed, added to the fixed ones.
    pub random_obstacles: Option<RandomObstacles>,
    /// A floor plan drawn anew for every episode from its seed: its walls join the fixed
    /// obstacles, before any random ones (furniture).
    pub random_rooms: Option<RandomRooms>,
    /// Obstacles that move along looped waypoints (vehicles, people), the same in every
    /// episode: kinematic bodies agents collide with (docs/targets.md, "Traffic").
    pub moving_obstacles: Vec<MovingObstacle>,
}

/// A box or circle that moves along `waypoints` (the last joins the first) at `speed`,
/// starting at the first (`[[area.moving_obstacles]]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MovingObstacle {
    pub kind: ObstacleKind,
    /// A box's sides, metres.
    pub size: [f64; 2],
    /// A circle's radius, metres.
    pub radius: f64,
    /// Where its centre passes, in order, looped, metres.
    pub waypoints: Vec<[f64; 2]>,
    /// m/s along the loop.
    pub speed: f64,
}

impl Default for MovingObstacle {
    fn default() -> Self {
        Self {
            kind: ObstacleKind::Box,
            size: [1.0, 1.0],
            radius: 0.5,
            waypoints: vec![[10.0, 10.0]],
            speed: 0.5,
        }
    }
}

impl MovingObstacle {
    /// Its shape with its centre at `center`.
    pub fn at(&self, center: [f64; 2]) -> Obstacle {
        match self.kind {
            ObstacleKind::Box => Obstacle::Box { center, size: self.size },
            ObstacleKind::Circle => Obstacle::Circle { center, radius: self.radius },
        }
    }

    /// Its centre `t` seconds into the episode: `speed · t` along the looped waypoints.
    pub fn center(&self, t: f64) -> [f64; 2] {
        let w = &self.waypoints;
        let leg = |i: usize| {
            let (a, b) = (w[i], w[(i + 1) % w.len()]);
            libm::hypot(b[0] - a[0], b[1] - a[1])
        };
        let loop_length: f64 = (0..w.len()).map(leg).sum();
        if w.len() < 2 || loop_length == 0.0 || self.speed == 0.0 {
            return w[0];
        }
        let mut s = (self.speed * t) % loop_length;
        for i in 0..w.len() {
            let l = leg(i);
            if s <= l && l > 0.0 {
                let (a, b) = (w[i], w[(i + 1) % w.len()]);
                let f = s / l;
                return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
            }
            s -= l;
        }
        w[0]
    }

    /// Its shape `t` seconds into the episode.
    pub fn shape(&self, t: f64) -> Obstacle {
        self.at(self.center(t))
    }
}

/// How each episode draws its own floor plan (`[area.random_rooms]`, docs/maps.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomRooms {
    /// How many rooms, uniform in [min, max].
    pub rooms: [usize; 2],
    /// Width of a door, metres.
    pub door: f64,
    /// Thickness of a wall, metres.
    pub wall: f64,
    /// Of the walls between two rooms left without a door by the spanning tree, the
    /// fraction that get one (0: one way between any two rooms; 1: a door in every wall).
    pub loops: f64,
}

/// A room of a random floor plan is at least a door and twice this across, metres; a door
/// keeps half of it from the walls that end its stretch.
pub const DOOR_MARGIN: f64 = 1.0;

impl RandomRooms {
    /// The least side of a room of these plans, metres.
    pub fn min_side(&self) -> f64 {
        self.door + 2.0 * DOOR_MARGIN
    }

    /// The most rooms of `min_side` that fit in a `width` × `height` area.
    pub fn most_rooms(&self, width: f64, height: f64) -> usize {
        let s = self.min_side();
        ((width / s).floor() * (height / s).floor()) as usize
    }
}

impl Default for RandomRooms {
    fn default() -> Self {
        Self { rooms: [4, 8], door: 1.2, wall: 0.2, loops: 0.0 }
    }
}

/// The shape of a random obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObstacleKind {
    Box,
    Circle,
}

/// How each episode draws its own map (`[area.random_obstacles]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomObstacles {
    /// How many obstacles, uniform in [min, max].
    pub count: [usize; 2],
    /// The shapes drawn from, uniformly.
    pub kinds: Vec<ObstacleKind>,
    /// A box's sides and a circle's diameter, uniform in [min, max], metres.
    pub size: [f64; 2],
    /// The least free gap between two obstacles and between an obstacle and a wall,
    /// metres.
    pub clearance: f64,
}

impl Default for RandomObstacles {
    fn default() -> Self {
        Self {
            count: [1, 4],
            kinds: vec![ObstacleKind::Box, ObstacleKind::Circle],
            size: [1.0, 6.0],
            clearance: 1.0,
        }
    }
}

/// Most random obstacles one map may have.
pub const MAX_RANDOM_OBSTACLES: usize = 100;

/// Most vertices of one polygon obstacle.
pub const MAX_POLYGON_POINTS: usize = 100_000;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldConfig {
    /// Distance between neighbouring generators (and their cell size), metres.
    pub generator_spacing: f64,
    /// Fixed weight of the ring of border generators.
    pub border_weight: f64,
    /// The constant k of the potential k·w / (d² + 1).
    pub k: f64,
    /// How the force at an agent is summed: every generator, or near ones exactly plus a
    /// far field interpolated from the generator lattice (docs/model.md#the-split-solver).
    pub solver: FieldSolver,
    /// The split solver's cutoff: generators closer than this are summed exactly, metres.
    pub split_radius: f64,
    /// Points per axis of the split solver's far-field interpolation (4, 6 or 8).
    pub split_order: usize,
    /// What the kernel's d is: the straight line, or the shortest path round obstacles
    /// (docs/model.md#path-distance).
    pub distance: FieldDistance,
    /// How an agent reads the field: the paper's force, or the sharpened sum of its pulls
    /// (docs/model.md#how-agents-read-the-field).
    pub combine: FieldCombine,
    /// β of the sharpened sum: each attracting generator's direction weighted by its pull
    /// to the power β.
    pub sharpness: f64,
    /// How fast an agent flies along the field: `velocity_scale` times it, or at
    /// `max_speed` along its direction.
    pub speed: FieldSpeed,
    /// The end game: a generator's square at least this covered (and not all of it) is
    /// replaced by its uncovered cells as attractors of `endgame_weight`; 0 = off.
    pub endgame: f64,
    /// The weight of each uncovered cell of the end game.
    pub endgame_weight: f64,
}

/// How an agent reads the field (`field.combine`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldCombine {
    /// F(p): every generator's force, summed (the paper's).
    #[default]
    Sum,
    /// The direction Σ s_g·u_g over the attracting generators, u_g the unit direction
    /// toward g (along its path's first leg with path distance) and s_g ∝ p_g^β, p_g its
    /// pull |w_g|/(d_g² + 1): the strongest pull leads, without its balance points.
    Sharpened,
}

/// How fast an agent flies along the field (`field.speed`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldSpeed {
    /// `agents.velocity_scale` times the field (the paper's).
    #[default]
    Scaled,
    /// `agents.max_speed` along the field's direction.
    Full,
}

/// The distance from an agent to a generator in the kernel (`field.distance`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldDistance {
    /// |p − g|: the paper's.
    #[default]
    Euclidean,
    /// The length of the shortest path through free cells; the force follows its first leg.
    Path,
}

/// How the field's force is computed (`field.solver`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldSolver {
    /// Σ over every generator: the paper's sum, and the default.
    #[default]
    Direct,
    /// The exact sum within `split_radius`, plus a smooth far part computed on the
    /// generator lattice once per weight update.
    Split,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentsConfig {
    pub count: usize,
    /// Ball radius, metres.
    pub radius: f64,
    /// Body mass, kg.
    pub mass: f64,
    /// Field force to commanded velocity, (m/s) per unit force.
    pub velocity_scale: f64,
    /// Agents closer than this repel each other, metres.
    pub repulsion_radius: f64,
    /// Coulomb gain: repulsion magnitude is gain / r².
    pub repulsion_gain: f64,
    /// Half-width of the zero-mean uniform velocity noise per axis, m/s.
    pub noise: f64,
    /// Commanded speed limit, m/s.
    pub max_speed: f64,
    /// Time constant of the first-order velocity lag, s.
    pub velocity_tau: f64,
    /// Acceleration bound of the velocity tracking, m/s².
    pub max_accel: f64,
    /// Fixed start positions (one per agent); random when absent.
    pub start_positions: Option<Vec<[f64; 2]>>,
    /// How many agents fail during the episode (chosen from the seed).
    pub failures: usize,
    /// Failure times are uniform in [t0, t1], seconds.
    pub failure_window: [f64; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyConfig {
    /// The network's per-generator inputs, in order.
    pub inputs: Vec<PolicyInput>,
    /// Radius of `uncovered_nearby`, metres.
    pub neighbourhood: f64,
    /// Hidden layer sizes of the network inputs → hidden… → 1.
    pub hidden: Vec<usize>,
    /// Seconds between field updates (the first one is at t = 0).
    pub field_update_interval: f64,
    /// The weights the network's output spans, [lo, hi] within ±100: lo + (hi − lo)·σ(o).
    pub weight_range: [f64; 2],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoverageConfig {
    /// Side of a square coverage cell, metres.
    pub cell: f64,
    /// A cell is covered when its centre is within this distance of an agent; 0 = the cell
    /// under the agent centre.
    pub sensor_radius: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Simulated seconds.
    pub duration: f64,
    /// Rapier time step, s.
    pub physics_dt: f64,
    /// Seconds between agent velocity commands (and recorded samples).
    pub control_interval: f64,
    /// When the episode ends: at `duration`, or as soon as every target is found.
    pub stop: EpisodeStop,
}

/// `episode.stop`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeStop {
    #[default]
    Duration,
    AllFound,
}

impl Default for AreaConfig {
    fn default() -> Self {
        Self {
            width: 20.0,
            height: 20.0,
            obstacles: Vec::new(),
            random_obstacles: None,
            random_rooms: None,
            moving_obstacles: Vec::new(),
        }
    }
}

impl Default for FieldConfig {
    fn default() -> Self {
        Self {
            generator_spacing: 1.0,
            border_weight: 300.0,
            k: 1.0,
            solver: FieldSolver::Direct,
            split_radius: 6.0,
            split_order: 6,
            distance: FieldDistance::Euclidean,
            combine: FieldCombine::Sum,
            sharpness: 4.0,
            speed: FieldSpeed::Scaled,
            endgame: 0.0,
            endgame_weight: -20.0,
        }
    }
}

impl Default for AgentsConfig {
    fn default() -> Self {
        Self {
            count: 5,
            radius: 0.25,
            mass: 1.0,
            velocity_scale: 0.02,
            repulsion_radius: 2.0,
            repulsion_gain: 1.0,
            noise: 0.5,
            max_speed: 1.0,
            velocity_tau: 0.3,
            max_accel: 3.0,
            start_positions: None,
            failures: 0,
            failure_window: [20.0, 60.0],
        }
    }
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            inputs: PAPER_INPUTS.to_vec(),
            neighbourhood: 3.0,
            hidden: vec![3],
            field_update_interval: 2.0,
            weight_range: [-WEIGHT_LIMIT, WEIGHT_LIMIT],
        }
    }
}

impl Default for CoverageConfig {
    fn default() -> Self {
        Self { cell: 1.0, sensor_radius: 0.0 }
    }
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            duration: 120.0,
            physics_dt: 1.0 / 60.0,
            control_interval: 0.1,
            stop: EpisodeStop::Duration,
        }
    }
}

/// Policy weights are bounded to ±this value (paper Section III-C).
pub const WEIGHT_LIMIT: f64 = 100.0;

/// Most generators or coverage cells one episode may have (keeps memory bounded).
pub const MAX_GRID_CELLS: f64 = 1.0e6;
/// Most physics steps in one episode.
pub const MAX_PHYSICS_STEPS: f64 = 1.0e8;

impl Config {
    /// Whether each episode draws its own map (random obstacles or a floor plan).
    pub fn draws_maps(&self) -> bool {
        self.area.random_obstacles.is_some() || self.area.random_rooms.is_some()
    }

    /// Whether obstacles are found in flight (`sensing.obstacles = "sensed"`).
    pub fn senses_obstacles(&self) -> bool {
        self.sensing.obstacles == SensedObstacles::Sensed
    }

    /// Whether the episode has targets to find.
    pub fn has_targets(&self) -> bool {
        self.targets.count > 0
    }

    /// Whether a map of this config needs its path field: the kernel or an input reads
    /// path distances.
    pub fn uses_paths(&self) -> bool {
        self.field.distance == FieldDistance::Path || self.policy.inputs.iter().any(|i| i.is_path())
    }

    /// Parses JSON (as the Python layer sends it) and validates it, naming the key path of
    /// any error.
    pub fn from_json(text: &str) -> Result<Self> {
        ValidConfig::from_json(text).map(ValidConfig::into_inner)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a Config always serializes")
    }

    /// Length of the genome of this config's network (19 for the default 4 → 3 → 1).
    pub fn genome_size(&self) -> usize {
        genome_size(self.policy.inputs.len(), &self.policy.hidden)
    }
}

/// A config that has passed [`Config::validate`]: what a `Scenario` is built from, so
/// nothing built from it checks the ranges again.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidConfig(Config);

impl ValidConfig {
    pub fn new(config: Config) -> Result<Self> {
        config.validate()?;
        Ok(Self(config))
    }

    /// Parses JSON and validates it, naming the key path of any error.
    pub fn from_json(text: &str) -> Result<Self> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let cfg: Config = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            Error::config(&key, worded(&key, e.inner()))
        })?;
        Self::new(cfg)
    }

    pub fn into_inner(self) -> Config {
        self.0
    }
}

impl std::ops::Deref for ValidConfig {
    type Target = Config;
    fn deref(&self) -> &Config {
        &self.0
    }
}

/// What serde found wrong with `key`'s value, as every other refusal says it: the range
/// (the schema's, where the key has one) and the value, not a place in a document no user
/// wrote. serde's own words stay for what this does not recognise.
fn worded(key: &str, err: &serde_json::Error) -> String {
    let text = err.to_string();
    let place = format!(" at line {} column {}", err.line(), err.column());
    let text = text.strip_suffix(&place).unwrap_or(&text);
    let parsed = ["invalid value: ", "invalid type: "].iter().find_map(|head| {
        let rest = text.strip_prefix(head)?;
        let (got, expected) = rest.split_once(", expected ")?;
        Some((got.replace('`', ""), expected))
    });
    let Some((got, expected)) = parsed else {
        return text.to_string();
    };
    let got = got.trim_start_matches("integer ").trim_start_matches("floating point ");
    let range = schema::RANGES.iter().find(|r| r.key == key).map(|r| r.text());
    let whole = matches!(expected, "usize" | "u32" | "u64" | "u8" | "u16");
    match (range, whole) {
        (Some(range), true) => format!("must be a whole number in {range}, got {got}"),
        (Some(range), false) => format!("must be a number in {range}, got {got}"),
        (None, true) => format!("must be a whole number, 0 or more, got {got}"),
        (None, false) => format!("must be {expected}, got {got}"),
    }
}

/// Number of genes of an `inputs` → `hidden` → 1 network: per layer W (inputs × outputs)
/// and b (docs/model.md).
pub fn genome_size(inputs: usize, hidden: &[usize]) -> usize {
    let mut sizes = vec![inputs];
    sizes.extend_from_slice(hidden);
    sizes.push(1);
    sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_of_the_wrong_type_is_refused_with_its_range_not_a_place_in_the_json() {
        let mut json: serde_json::Value =
            serde_json::from_str(&Config::default().to_json()).unwrap();
        json["targets"]["count"] = serde_json::json!(-1);
        let err = ValidConfig::from_json(&json.to_string()).unwrap_err().to_string();
        assert_eq!(err, "config targets.count: must be a whole number in [0, 10000], got -1");
        json["targets"]["count"] = serde_json::json!(2.5);
        let err = ValidConfig::from_json(&json.to_string()).unwrap_err().to_string();
        assert_eq!(err, "config targets.count: must be a whole number in [0, 10000], got 2.5");
        json["targets"]["count"] = serde_json::json!(1);
        json["agents"]["radius"] = serde_json::json!("wide");
        let err = ValidConfig::from_json(&json.to_string()).unwrap_err().to_string();
        assert!(err.starts_with("config agents.radius: must be a number in ("), "{err}");
        assert!(err.ends_with("got string \"wide\""), "{err}");
    }

    #[test]
    fn defaults_are_the_spec_defaults_and_valid() {
        let c = Config::default();
        c.validate().unwrap();
        assert_eq!(c.genome_size(), 19);
        assert_eq!(c.agents.count, 5);
        assert_eq!(c.episode.duration, 120.0);
    }

    #[test]
    fn unknown_key_is_named_with_its_path() {
        let err = Config::from_json(r#"{"agents": {"cuont": 3}}"#).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("agents.cuont"), "{msg}");
    }

    #[test]
    fn json_round_trip() {
        let mut c = Config::default();
        c.area.obstacles.push(Obstacle::Circle { center: [10.0, 10.0], radius: 2.0 });
        assert_eq!(Config::from_json(&c.to_json()).unwrap(), c);
    }
}
