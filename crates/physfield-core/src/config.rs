//! The episode configuration (SPEC section 1): plain serde structs with the SPEC defaults,
//! and one `validate` that names the offending key and its allowed range.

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
}

/// Which method drives the agents; `physfield` is the paper's, the rest are baselines.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// The policy reshapes the field every `field_update_interval` (static without a genome).
    #[default]
    Physfield,
    /// The random initial field, never updated, whatever genome is given.
    StaticField,
    /// The agents' noise term alone.
    RandomWalk,
    /// Howard, Matarić & Sukhatme (2002): agents repel each other, the walls and obstacles.
    Repulsive,
    /// Virtual pheromones with physics (the paper's reference [4]).
    Pherphys,
    /// StiCo (Ranjbar-Sahraei et al. 2012): circling agents reverse on sensing a trail.
    Stico,
    /// Boustrophedon sweeps, one strip per agent.
    Lawnmower,
    /// Full speed with a jittered heading, reflecting off walls: the honest floor.
    CorrelatedWalk,
    /// The hand-set coverage field: covered generators repel, uncovered ones attract.
    CoverageField,
}

impl ControllerKind {
    /// Every kind, in declaration order (for tests and tools that try them all).
    pub const ALL: [ControllerKind; 9] = [
        ControllerKind::Physfield,
        ControllerKind::StaticField,
        ControllerKind::RandomWalk,
        ControllerKind::Repulsive,
        ControllerKind::Pherphys,
        ControllerKind::Stico,
        ControllerKind::Lawnmower,
        ControllerKind::CorrelatedWalk,
        ControllerKind::CoverageField,
    ];
}

/// One named per-generator input of the policy network (`[policy] inputs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyInput {
    /// Mean distance from the generator to the working agents / area diagonal.
    MeanDistance,
    /// The generator's previous weight / 100.
    PreviousWeight,
    /// Generator x / width.
    X,
    /// Generator y / height.
    Y,
    /// Covered fraction of the coverable cells in the generator's own square.
    Covered,
    /// Seconds since any of those cells was last sensed / duration, clipped to 1 (1: never).
    TimeSinceVisit,
    /// Distance to the nearest working agent / area diagonal (1 when none works).
    NearestDistance,
    /// Uncovered fraction of the coverable cells within `policy.neighbourhood` metres.
    UncoveredNearby,
    /// Distance from the generator to the nearest obstacle or wall / area diagonal (0
    /// inside an obstacle).
    ObstacleDistance,
    /// Coverable fraction of the cells in the generator's own square.
    Coverable,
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
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoverageFieldConfig {
    /// Weight of a generator whose square is covered (positive repels).
    pub covered_weight: f64,
    /// Weight of a generator whose square is not yet covered (negative attracts).
    pub uncovered_weight: f64,
}

impl Default for CoverageFieldConfig {
    fn default() -> Self {
        Self { covered_weight: 100.0, uncovered_weight: -100.0 }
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
/// a sweep on the `paper` world (README, "Baselines").
pub const TURN_SIGMA_DEFAULT: f64 = 4.0;

impl Default for LawnmowerConfig {
    fn default() -> Self {
        Self { lane_spacing: 0.0, arrival_radius: 0.2, replan: false }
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

/// An axis-aligned box or a circle, in area coordinates (origin at the lower-left corner).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Obstacle {
    Box { center: [f64; 2], size: [f64; 2] },
    Circle { center: [f64; 2], radius: f64 },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldConfig {
    /// Distance between neighbouring generators (and their cell size), metres.
    pub generator_spacing: f64,
    /// Fixed weight of the ring of border generators.
    pub border_weight: f64,
    /// The constant k of the potential k·w / (d² + 1).
    pub k: f64,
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
}

impl Default for AreaConfig {
    fn default() -> Self {
        Self { width: 20.0, height: 20.0, obstacles: Vec::new(), random_obstacles: None }
    }
}

impl Default for FieldConfig {
    fn default() -> Self {
        Self { generator_spacing: 1.0, border_weight: 300.0, k: 1.0 }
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
        Self { duration: 120.0, physics_dt: 1.0 / 60.0, control_interval: 0.1 }
    }
}

/// Policy weights are bounded to ±this value (paper Section III-C).
pub const WEIGHT_LIMIT: f64 = 100.0;

/// Most generators or coverage cells one episode may have (keeps memory bounded).
pub const MAX_GRID_CELLS: f64 = 1.0e6;
/// Most physics steps in one episode.
pub const MAX_PHYSICS_STEPS: f64 = 1.0e8;

/// `lo <= value <= hi` and finite, else an error naming `field` and the range.
fn in_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value.is_finite() && (lo..=hi).contains(&value) {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be in [{lo}, {hi}], got {value}")))
    }
}

/// `lo < value <= hi` and finite.
fn positive_up_to(field: &str, value: f64, hi: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 && value <= hi {
        Ok(())
    } else {
        Err(Error::config(field, format!("must be in (0, {hi}], got {value}")))
    }
}

impl Config {
    /// Parses JSON (as the Python layer sends it) and validates it, naming the key path of
    /// any error.
    pub fn from_json(text: &str) -> Result<Self> {
        ValidConfig::from_json(text).map(ValidConfig::into_inner)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a Config always serializes")
    }

    /// Checks every value against its allowed range.
    pub fn validate(&self) -> Result<()> {
        let a = &self.area;
        positive_up_to("area.width", a.width, 1.0e4)?;
        positive_up_to("area.height", a.height, 1.0e4)?;
        for (i, o) in a.obstacles.iter().enumerate() {
            self.validate_obstacle(i, o)?;
        }
        if let Some(r) = &a.random_obstacles {
            self.validate_random_obstacles(r)?;
        }

        let f = &self.field;
        positive_up_to("field.generator_spacing", f.generator_spacing, 1.0e3)?;
        let generators =
            (a.width / f.generator_spacing).ceil() * (a.height / f.generator_spacing).ceil();
        if generators > MAX_GRID_CELLS {
            return Err(Error::config(
                "field.generator_spacing",
                format!("gives {generators} generators, at most {MAX_GRID_CELLS} allowed"),
            ));
        }
        in_range("field.border_weight", f.border_weight, -1.0e6, 1.0e6)?;
        in_range("field.k", f.k, 0.0, 1.0e6)?;

        let g = &self.agents;
        if !(1..=10_000).contains(&g.count) {
            return Err(Error::config(
                "agents.count",
                format!("must be in [1, 10000], got {}", g.count),
            ));
        }
        positive_up_to("agents.radius", g.radius, 100.0)?;
        positive_up_to("agents.mass", g.mass, 1.0e6)?;
        in_range("agents.velocity_scale", g.velocity_scale, 0.0, 1.0e6)?;
        in_range("agents.repulsion_radius", g.repulsion_radius, 0.0, 1.0e4)?;
        in_range("agents.repulsion_gain", g.repulsion_gain, 0.0, 1.0e6)?;
        in_range("agents.noise", g.noise, 0.0, 1.0e3)?;
        positive_up_to("agents.max_speed", g.max_speed, 1.0e3)?;
        positive_up_to("agents.velocity_tau", g.velocity_tau, 1.0e3)?;
        positive_up_to("agents.max_accel", g.max_accel, 1.0e5)?;
        if 2.0 * g.radius >= a.width.min(a.height) {
            return Err(Error::config(
                "agents.radius",
                format!("an agent of diameter {} does not fit in the area", 2.0 * g.radius),
            ));
        }
        if let Some(starts) = &g.start_positions {
            self.validate_starts(starts)?;
        }

        let p = &self.policy;
        if p.hidden.len() > 8 {
            return Err(Error::config(
                "policy.hidden",
                format!("at most 8 layers, got {}", p.hidden.len()),
            ));
        }
        for (i, &h) in p.hidden.iter().enumerate() {
            if !(1..=1024).contains(&h) {
                return Err(Error::config(
                    format!("policy.hidden[{i}]"),
                    format!("must be in [1, 1024], got {h}"),
                ));
            }
        }
        positive_up_to("policy.field_update_interval", p.field_update_interval, 1.0e6)?;
        if p.inputs.is_empty() || p.inputs.len() > 16 {
            return Err(Error::config(
                "policy.inputs",
                format!("must name 1 to 16 inputs, got {}", p.inputs.len()),
            ));
        }
        positive_up_to("policy.neighbourhood", p.neighbourhood, 1.0e4)?;
        if g.failures > g.count {
            return Err(Error::config(
                "agents.failures",
                format!("must be in [0, agents.count = {}], got {}", g.count, g.failures),
            ));
        }
        let [t0, t1] = g.failure_window;
        in_range("agents.failure_window[0]", t0, 0.0, 1.0e6)?;
        in_range("agents.failure_window[1]", t1, t0, 1.0e6)?;
        let cf = &self.controller.coverage_field;
        in_range("controller.coverage_field.covered_weight", cf.covered_weight, -100.0, 100.0)?;
        in_range("controller.coverage_field.uncovered_weight", cf.uncovered_weight, -100.0, 100.0)?;

        let c = &self.coverage;
        positive_up_to("coverage.cell", c.cell, 1.0e3)?;
        let cells = (a.width / c.cell).ceil() * (a.height / c.cell).ceil();
        if cells > MAX_GRID_CELLS {
            return Err(Error::config(
                "coverage.cell",
                format!("gives {cells} cells, at most {MAX_GRID_CELLS} allowed"),
            ));
        }
        in_range("coverage.sensor_radius", c.sensor_radius, 0.0, 1.0e3)?;

        let r = &self.controller.repulsive;
        in_range("controller.repulsive.agent_gain", r.agent_gain, 0.0, 1.0e6)?;
        in_range("controller.repulsive.wall_gain", r.wall_gain, 0.0, 1.0e6)?;
        positive_up_to("controller.repulsive.range", r.range, 1.0e4)?;
        in_range("controller.repulsive.velocity_scale", r.velocity_scale, 0.0, 1.0e6)?;
        let ph = &self.controller.pherphys;
        positive_up_to("controller.pherphys.drop_interval", ph.drop_interval, 1.0e4)?;
        in_range("controller.pherphys.initial_weight", ph.initial_weight, 0.0, 1.0e6)?;
        positive_up_to("controller.pherphys.half_life", ph.half_life, 1.0e6)?;
        positive_up_to("controller.pherphys.min_weight", ph.min_weight, 1.0e6)?;
        in_range("controller.pherphys.sense_range", ph.sense_range, 0.0, 1.0e4)?;
        let st = &self.controller.stico;
        in_range("controller.stico.circle_radius", st.circle_radius, 0.0, 1.0e3)?;
        positive_up_to("controller.stico.drop_interval", st.drop_interval, 1.0e4)?;
        positive_up_to("controller.stico.trail_lifetime", st.trail_lifetime, 1.0e6)?;
        in_range("controller.stico.sense_distance", st.sense_distance, 0.0, 1.0e3)?;
        in_range("controller.stico.antenna_angle", st.antenna_angle, 0.0, 90.0)?;
        positive_up_to("controller.stico.sense_radius", st.sense_radius, 1.0e3)?;
        in_range("controller.stico.cooldown", st.cooldown, 0.0, 1.0e4)?;
        let lm = &self.controller.lawnmower;
        in_range("controller.lawnmower.lane_spacing", lm.lane_spacing, 0.0, 1.0e3)?;
        positive_up_to("controller.lawnmower.arrival_radius", lm.arrival_radius, 1.0e3)?;
        let cw = &self.controller.correlated_walk;
        in_range("controller.correlated_walk.turn_sigma", cw.turn_sigma, 0.0, 360.0)?;
        if !(cw.levy_mu.is_finite() && cw.levy_mu > 1.0 && cw.levy_mu <= 3.0) {
            return Err(Error::config(
                "controller.correlated_walk.levy_mu",
                format!("must be in (1, 3], got {}", cw.levy_mu),
            ));
        }
        positive_up_to("controller.correlated_walk.levy_min_flight", cw.levy_min_flight, 1.0e4)?;

        let e = &self.episode;
        positive_up_to("episode.duration", e.duration, 1.0e6)?;
        in_range("episode.physics_dt", e.physics_dt, 1.0e-4, 0.1)?;
        in_range("episode.control_interval", e.control_interval, e.physics_dt, 1.0e3)?;
        if e.duration / e.physics_dt > MAX_PHYSICS_STEPS {
            return Err(Error::config(
                "episode.duration",
                format!(
                    "needs more than {MAX_PHYSICS_STEPS} physics steps; raise episode.physics_dt"
                ),
            ));
        }
        Ok(())
    }

    fn validate_obstacle(&self, i: usize, o: &Obstacle) -> Result<()> {
        let field = format!("area.obstacles[{i}]");
        let (w, h) = (self.area.width, self.area.height);
        let center = match o {
            Obstacle::Box { center, size } => {
                positive_up_to(&format!("{field}.size[0]"), size[0], w)?;
                positive_up_to(&format!("{field}.size[1]"), size[1], h)?;
                center
            }
            Obstacle::Circle { center, radius } => {
                positive_up_to(&format!("{field}.radius"), *radius, w.max(h))?;
                center
            }
        };
        in_range(&format!("{field}.center[0]"), center[0], 0.0, w)?;
        in_range(&format!("{field}.center[1]"), center[1], 0.0, h)
    }

    fn validate_random_obstacles(&self, r: &RandomObstacles) -> Result<()> {
        let field = "area.random_obstacles";
        let [lo, hi] = r.count;
        if lo > hi || hi > MAX_RANDOM_OBSTACLES {
            return Err(Error::config(
                format!("{field}.count"),
                format!("must be [min, max] with min <= max <= {MAX_RANDOM_OBSTACLES}, got [{lo}, {hi}]"),
            ));
        }
        if r.kinds.is_empty() {
            return Err(Error::config(
                format!("{field}.kinds"),
                "must name at least one of \"box\", \"circle\"",
            ));
        }
        let side = self.area.width.min(self.area.height);
        let [s0, s1] = r.size;
        positive_up_to(&format!("{field}.size[0]"), s0, side)?;
        in_range(&format!("{field}.size[1]"), s1, s0, side)?;
        in_range(&format!("{field}.clearance"), r.clearance, 0.0, side)?;
        // The smallest obstacle must fit between the walls, and the fewest of them in the
        // area, each with its clearance; a map that passes may still fail to be drawn, and
        // that error names this key too.
        if s0 + 2.0 * r.clearance > side {
            return Err(Error::config(
                format!("{field}.size[0]"),
                format!(
                    "an obstacle of {s0} m with {} m clearance does not fit in the area",
                    r.clearance
                ),
            ));
        }
        let footprint = lo as f64 * (s0 + r.clearance).powi(2);
        if footprint > self.area.width * self.area.height {
            return Err(Error::config(
                format!("{field}.count"),
                format!(
                    "{lo} obstacles of at least {s0} m with {} m clearance do not fit in the area",
                    r.clearance
                ),
            ));
        }
        Ok(())
    }

    fn validate_starts(&self, starts: &[[f64; 2]]) -> Result<()> {
        let field = "agents.start_positions";
        if starts.len() != self.agents.count {
            return Err(Error::config(
                field,
                format!("has {} positions but agents.count is {}", starts.len(), self.agents.count),
            ));
        }
        let r = self.agents.radius;
        for (i, p) in starts.iter().enumerate() {
            in_range(&format!("{field}[{i}][0]"), p[0], r, self.area.width - r)?;
            in_range(&format!("{field}[{i}][1]"), p[1], r, self.area.height - r)?;
            if let Some(j) = self.area.obstacles.iter().position(|o| o.distance(*p) < r) {
                return Err(Error::config(
                    format!("{field}[{i}]"),
                    format!("overlaps area.obstacles[{j}]"),
                ));
            }
            // Overlapping bodies would be pushed apart by Rapier: not the start asked for.
            if let Some(j) =
                starts[..i].iter().position(|q| libm::hypot(p[0] - q[0], p[1] - q[1]) < 2.0 * r)
            {
                return Err(Error::config(
                    format!("{field}[{i}]"),
                    format!("is closer than two radii ({} m) to {field}[{j}]", 2.0 * r),
                ));
            }
        }
        Ok(())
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
        let cfg: Config = serde_path_to_error::deserialize(de)
            .map_err(|e| Error::config(e.path().to_string(), e.inner().to_string()))?;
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

/// Number of genes of an `inputs` → `hidden` → 1 network: per layer W (inputs × outputs)
/// and b (SPEC section 1).
pub fn genome_size(inputs: usize, hidden: &[usize]) -> usize {
    let mut sizes = vec![inputs];
    sizes.extend_from_slice(hidden);
    sizes.push(1);
    sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
}

/// Obstacles as the config writes them, in JSON (an episode's map, for Python).
pub fn obstacles_json(obstacles: &[Obstacle]) -> String {
    serde_json::to_string(obstacles).expect("obstacles always serialize")
}

impl Obstacle {
    /// The point of the obstacle nearest to `p` (`p` itself when inside).
    pub fn nearest_point(&self, p: [f64; 2]) -> [f64; 2] {
        match self {
            Obstacle::Box { center, size } => [
                p[0].clamp(center[0] - size[0] / 2.0, center[0] + size[0] / 2.0),
                p[1].clamp(center[1] - size[1] / 2.0, center[1] + size[1] / 2.0),
            ],
            Obstacle::Circle { center, radius } => {
                let d = [p[0] - center[0], p[1] - center[1]];
                let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
                if r <= *radius {
                    p
                } else {
                    [center[0] + d[0] * radius / r, center[1] + d[1] * radius / r]
                }
            }
        }
    }

    /// Distance from `p` to the obstacle's surface; negative inside.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        match self {
            Obstacle::Box { center, size } => {
                let dx = (p[0] - center[0]).abs() - size[0] / 2.0;
                let dy = (p[1] - center[1]).abs() - size[1] / 2.0;
                let outside = libm::hypot(dx.max(0.0), dy.max(0.0));
                outside + dx.max(dy).min(0.0)
            }
            Obstacle::Circle { center, radius } => {
                libm::hypot(p[0] - center[0], p[1] - center[1]) - radius
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_spec_defaults_and_valid() {
        let c = Config::default();
        c.validate().unwrap();
        assert_eq!(c.genome_size(), 19);
        assert_eq!(c.agents.count, 5);
        assert_eq!(c.episode.duration, 120.0);
    }

    #[test]
    fn controller_kinds_all_lists_every_kind() {
        // An exhaustive match: a new kind fails to compile here until ALL has it too.
        let position = |k: ControllerKind| match k {
            ControllerKind::Physfield => 0,
            ControllerKind::StaticField => 1,
            ControllerKind::RandomWalk => 2,
            ControllerKind::Repulsive => 3,
            ControllerKind::Pherphys => 4,
            ControllerKind::Stico => 5,
            ControllerKind::Lawnmower => 6,
            ControllerKind::CorrelatedWalk => 7,
            ControllerKind::CoverageField => 8,
        };
        for (i, &k) in ControllerKind::ALL.iter().enumerate() {
            assert_eq!(position(k), i);
        }
    }

    #[test]
    fn unknown_key_is_named_with_its_path() {
        let err = Config::from_json(r#"{"agents": {"cuont": 3}}"#).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("agents.cuont"), "{msg}");
    }

    #[test]
    fn out_of_range_names_field_and_range() {
        let err = Config::from_json(r#"{"agents": {"max_speed": -1.0}}"#).unwrap_err();
        assert_eq!(err.to_string(), "config agents.max_speed: must be in (0, 1000], got -1");
    }

    #[test]
    fn obstacle_distance_is_signed() {
        let b = Obstacle::Box { center: [5.0, 5.0], size: [2.0, 2.0] };
        assert!((b.distance([8.0, 5.0]) - 2.0).abs() < 1e-12);
        assert!((b.distance([5.0, 5.0]) + 1.0).abs() < 1e-12);
        let c = Obstacle::Circle { center: [0.0, 0.0], radius: 1.0 };
        assert!((c.distance([3.0, 4.0]) - 4.0).abs() < 1e-12);
    }

    #[test]
    fn random_obstacles_are_checked_by_name() {
        let refused = |edit: fn(&mut RandomObstacles)| {
            let mut c = Config::default();
            let mut r = RandomObstacles::default();
            edit(&mut r);
            c.area.random_obstacles = Some(r);
            c.validate().unwrap_err().to_string()
        };
        assert!(refused(|r| r.kinds.clear()).starts_with("config area.random_obstacles.kinds:"));
        let err = refused(|r| r.count = [3, 2]);
        assert!(err.starts_with("config area.random_obstacles.count: must be [min, max]"), "{err}");
        let err = refused(|r| r.size = [4.0, 2.0]);
        assert!(
            err.starts_with("config area.random_obstacles.size[1]: must be in [4, 20]"),
            "{err}"
        );
        let err = refused(|r| r.size = [19.0, 19.0]);
        assert!(err.contains("size[0]: an obstacle of 19 m with 1 m clearance does not fit"));
        let err = refused(|r| (r.count, r.size) = ([30, 30], [3.0, 3.0]));
        assert!(err.starts_with("config area.random_obstacles.count: 30 obstacles"), "{err}");
    }

    #[test]
    fn json_round_trip() {
        let mut c = Config::default();
        c.area.obstacles.push(Obstacle::Circle { center: [10.0, 10.0], radius: 2.0 });
        assert_eq!(Config::from_json(&c.to_json()).unwrap(), c);
    }
}
