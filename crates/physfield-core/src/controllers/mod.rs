//! What drives the agents: the paper's field controller and the baselines it must beat.
//! Every controller sees the same world, agents, speed limit, seeds and coverage metric;
//! only the commanded velocities differ.

mod boustrophedon;
mod commanded;
mod correlated_walk;
mod cyclic_patrol;
mod field;
mod frontier;
mod lawnmower;
mod marks;
mod online_lawnmower;
mod path_finder;
mod pherphys;
mod pulls;
mod random_walk;
mod repulsive;
mod stico;
mod waypoints;

use std::borrow::Cow;
use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use crate::comms::{Beliefs, Delivery};
use crate::config::Obstacle;
use crate::config::{Config, ControllerKind};
use crate::coverage::CoverageGrid;
use crate::map::Map;
use crate::map_beliefs::MapBeliefs;
use crate::neighbours::NeighbourGrid;
use crate::policy::Policy;
use crate::scenario::Scenario;
use crate::sensing::MapBelief;
use crate::targets::{TargetBelief, TargetBeliefs};

pub use commanded::Commanded;
pub use correlated_walk::CorrelatedWalk;
pub use cyclic_patrol::CyclicPatrol;
pub use field::FieldController;
pub use frontier::Frontier;
pub use lawnmower::Lawnmower;
pub use online_lawnmower::OnlineLawnmower;
pub use pherphys::Pherphys;
pub use random_walk::RandomWalk;
pub use repulsive::Repulsive;
pub use stico::Stico;

/// Counts a controller reports about its own behaviour.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ControllerStats {
    /// StiCo: circling-direction reversals on sensing another agent's trail.
    pub reversals: u32,
    /// PherPhys and StiCo: pheromones or trail marks alive at the end.
    pub pheromones: u32,
    /// The planners (`frontier`, `greedy-search`, the lawnmower) on a map sensed in flight:
    /// paths or lanes given up because a newly found obstacle blocked them.
    pub replans: u32,
}

/// What a controller sees of its episode at one moment.
#[derive(Clone, Copy)]
pub struct View<'a> {
    /// The physics step about to run, and its time, seconds.
    pub step: usize,
    pub t: f64,
    /// Every agent's centre, failed ones included (where they stopped).
    pub positions: &'a [[f64; 2]],
    /// False for agents that have failed: they no longer move, sense, mark or repel.
    pub working: &'a [bool],
    /// What the team has sensed so far.
    pub coverage: &'a CoverageGrid,
    /// The episode's map: its obstacles and what the generators' inputs read of it.
    pub map: &'a Map,
    /// Each agent's own belief, when `comms.mode = "local"`: controllers then act on it
    /// instead of `coverage` and the true positions.
    pub beliefs: Option<&'a Beliefs>,
    /// Where an undetected target is believed to be, when the episode has targets.
    pub targets: Option<&'a TargetBeliefs>,
    /// Whose belief this view is (`believed`), or `None`: the team's.
    pub believer: Option<usize>,
    /// What the team (or, in a `believed` view, the believer) has sensed of the obstacles,
    /// when they are found in flight (`sensing.obstacles = "sensed"`): controllers then
    /// steer by it, not by `map`.
    pub map_belief: Option<&'a MapBelief>,
    /// Every agent's map belief, with sensed obstacles (each its own with local comms).
    pub map_beliefs: Option<&'a MapBeliefs>,
}

impl<'a> View<'a> {
    /// The team as it is before physics step `step` (at `t` seconds), with no beliefs:
    /// global comms, or a controller tried on its own.
    pub fn of_team(
        step: usize,
        t: f64,
        positions: &'a [[f64; 2]],
        working: &'a [bool],
        coverage: &'a CoverageGrid,
        map: &'a Map,
    ) -> Self {
        View {
            step,
            t,
            positions,
            working,
            coverage,
            map,
            beliefs: None,
            targets: None,
            believer: None,
            map_belief: None,
            map_beliefs: None,
        }
    }

    /// The same moment as agent `agent` believes it: its teammates where and as it last
    /// heard of them, its own coverage grid and its own target belief.
    pub fn believed<'b>(
        &'b self,
        agent: usize,
        positions: &'b [[f64; 2]],
        working: &'b [bool],
        coverage: &'b CoverageGrid,
    ) -> View<'b> {
        let map_belief = self.map_belief_of(agent);
        View { positions, working, coverage, believer: Some(agent), map_belief, ..*self }
    }

    /// What `agent` has sensed of the obstacles: its own belief with local comms, or the
    /// team's (`None` with known obstacles).
    pub fn map_belief_of(&self, agent: usize) -> Option<&'a MapBelief> {
        self.map_beliefs.map(|m| m.of(Some(agent))).or(self.map_belief)
    }

    /// The obstacles `agent` may steer by near `p` (within `reach`, each axis): the map's,
    /// or with sensed obstacles the cells it knows to be occupied, as boxes.
    pub fn obstacles_near(&self, agent: usize, p: [f64; 2], reach: f64) -> Cow<'a, [Obstacle]> {
        match self.map_belief_of(agent) {
            Some(belief) => Cow::Owned(belief.obstacles_near(p, reach)),
            None => Cow::Borrowed(&self.map.obstacles),
        }
    }

    /// The target belief of `agent` (its own, with local comms), if the episode has targets.
    pub fn target_belief(&self, agent: Option<usize>) -> Option<&'a TargetBelief> {
        self.targets.map(|t| t.of(agent))
    }
}

/// What an outside caller (an RL environment) decides for a steered episode.
pub enum Steering<'s> {
    /// The interior generators' next weights, applied at the next field update.
    Weights(&'s [f64]),
    /// Every agent's velocity command until the next control step.
    Velocities(&'s [[f64; 2]]),
}

/// Who decides in an episode an outside caller steps (`stepping`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Steered {
    /// The caller sets the field's weights every update; the agents follow the field.
    Field,
    /// The caller commands every agent's velocity every control interval.
    Agents,
}

/// One episode's controller. `before_step` runs before every physics step, `command`
/// every control interval. (`Send + Sync`: a batch of steered episodes is stepped and
/// observed from several threads.)
pub trait Controller: Send + Sync {
    /// Housekeeping before a physics step; true when the field changed.
    fn before_step(&mut self, _view: &View) -> bool {
        false
    }

    /// Writes every agent's commanded velocity (a failed agent's is ignored). `noise` is
    /// the episode's noise stream.
    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], noise: &mut ChaCha8Rng);

    /// Agent `agent` has just failed.
    fn on_failure(&mut self, _agent: usize, _view: &View) {}

    /// Agent `agent` has just left for a base to swap its battery (`[energy]`): its work
    /// is the others' now, as a failed agent's is (`on_rejoin` follows when it is back).
    fn on_leave(&mut self, agent: usize, view: &View) {
        self.on_failure(agent, view);
    }

    /// Agent `agent` has just taken off again after a swap: a new agent joining, in the
    /// air over its base.
    fn on_rejoin(&mut self, _agent: usize, _view: &View) {}

    /// The deliveries of this step's exchange of beliefs (local comms), for what the
    /// controller shares itself: the marks an agent knows.
    fn exchange(&mut self, _deliveries: &[Delivery]) {}

    /// Bytes agent `agent`'s message spends on the controller's own part.
    fn message_bytes(&self, _agent: usize) -> u64 {
        0
    }

    /// Takes an outside decision; controllers built by `build_steered` use it.
    fn steer(&mut self, _steering: Steering) {}

    /// The weights the network `policy` would set now, written into `out`, without
    /// changing anything (field controllers only; false for others).
    fn decide(&mut self, _policy: &Policy, _view: &View, _out: &mut [f64]) -> bool {
        false
    }

    /// Interior generator weights, for field-based controllers.
    fn field_weights(&self) -> Option<&[f64]> {
        None
    }

    fn stats(&self) -> ControllerStats {
        ControllerStats::default()
    }
}

/// The controller the config asks for, on the episode's `map`. `policy` only matters for
/// `physfield`.
pub fn build<'a>(
    scn: &Arc<Scenario>,
    policy: Option<Cow<'a, Policy>>,
    seed: u64,
    starts: &[[f64; 2]],
    map: &Map,
) -> Box<dyn Controller + 'a> {
    match scn.config.controller.kind {
        ControllerKind::Physfield => Box::new(FieldController::new(scn, policy, seed)),
        ControllerKind::StaticField => Box::new(FieldController::new(scn, None, seed)),
        ControllerKind::RandomWalk => Box::new(RandomWalk::new(&scn.config)),
        ControllerKind::Repulsive => Box::new(Repulsive::new(&scn.config)),
        ControllerKind::Pherphys => Box::new(Pherphys::new(scn)),
        ControllerKind::Stico => Box::new(Stico::new(scn, seed)),
        ControllerKind::Lawnmower if scn.config.senses_obstacles() => {
            Box::new(OnlineLawnmower::new(&scn.config, starts, map))
        }
        ControllerKind::Lawnmower => Box::new(Lawnmower::new(&scn.config, starts, map)),
        ControllerKind::CorrelatedWalk => Box::new(CorrelatedWalk::new(scn, seed)),
        ControllerKind::CoverageField => Box::new(FieldController::coverage_field(scn, seed)),
        ControllerKind::Frontier => Box::new(Frontier::new(&scn.config, map)),
        ControllerKind::ProbabilityField => Box::new(FieldController::probability_field(scn, seed)),
        ControllerKind::GreedySearch => Box::new(Frontier::greedy(&scn.config, map)),
        ControllerKind::CyclicPatrol => Box::new(CyclicPatrol::new(&scn.config, starts, map)),
    }
}

/// The controller of an episode an outside caller steps: the field controller with its
/// weights set from outside, or agents commanded directly.
pub fn build_steered(
    scn: &Arc<Scenario>,
    steered: Steered,
    seed: u64,
    agents: usize,
) -> Box<dyn Controller> {
    match steered {
        Steered::Field => Box::new(FieldController::steered(scn, seed)),
        Steered::Agents => Box::new(Commanded::new(&scn.config, agents)),
    }
}

/// Teams at least this large find their repulsion partners through a neighbour grid.
pub(crate) const NEIGHBOUR_GRID_FROM: usize = 32;

/// Coulomb repulsion between working agents closer than `radius`: gain·d/r³. A large team
/// bins its agents once per control step; either way each agent's sum adds the same
/// partners in index order, so the grid changes no bit.
#[derive(Clone, Debug, Default)]
pub(crate) struct Repulsion {
    grid: NeighbourGrid,
    near: Vec<u32>,
    gridded: bool,
}

impl Repulsion {
    /// Bins the working agents for this control step's `at` calls.
    pub(crate) fn prepare(&mut self, positions: &[[f64; 2]], working: &[bool], radius: f64) {
        self.gridded = positions.len() >= NEIGHBOUR_GRID_FROM && radius > 0.0;
        if self.gridded {
            self.grid.rebuild(positions, |j| working[j], radius);
        }
    }

    /// Agent `i`'s repulsion from the other working agents (after `prepare`).
    pub(crate) fn at(
        &mut self,
        positions: &[[f64; 2]],
        working: &[bool],
        i: usize,
        radius: f64,
        gain: f64,
    ) -> [f64; 2] {
        if !self.gridded {
            return coulomb(positions, working, i, radius, gain, 0..positions.len());
        }
        self.grid.near(positions[i], radius, &mut self.near);
        coulomb(positions, working, i, radius, gain, self.near.iter().map(|&j| j as usize))
    }
}

/// Agent `i`'s repulsion from the `partners` (ascending) that work and lie within `radius`.
fn coulomb(
    positions: &[[f64; 2]],
    working: &[bool],
    i: usize,
    radius: f64,
    gain: f64,
    partners: impl Iterator<Item = usize>,
) -> [f64; 2] {
    let p = positions[i];
    let mut v = [0.0, 0.0];
    for j in partners {
        let q = positions[j];
        let d = [p[0] - q[0], p[1] - q[1]];
        let r2 = d[0] * d[0] + d[1] * d[1];
        if j != i && working[j] && r2 < radius * radius && r2 > 0.0 {
            let s = gain / (r2 * r2.sqrt());
            v[0] += s * d[0];
            v[1] += s * d[1];
        }
    }
    v
}

/// How close to a wall or obstacle (centre to surface) an agent flying at full speed turns
/// back: its radius, one control interval of flight, and v²/a (twice the braking distance,
/// for the velocity lag's slow finish), so the agent has turned before its body touches.
pub(crate) fn turn_margin(cfg: &Config) -> f64 {
    let a = &cfg.agents;
    a.radius + a.max_speed * cfg.episode.control_interval + a.max_speed * a.max_speed / a.max_accel
}

/// The unit heading `h` of an agent at `p`, turned back when it is within `margin` of a wall
/// or one of the map's `obstacles` and heading toward it: the component along the surface
/// normal is reversed, as a billiard ball's is. Unchanged elsewhere.
pub(crate) fn reflect_off_walls(
    cfg: &Config,
    obstacles: &[Obstacle],
    p: [f64; 2],
    h: [f64; 2],
    margin: f64,
) -> [f64; 2] {
    let (w, ht) = (cfg.area.width, cfg.area.height);
    let mut h = h;
    if (p[0] < margin && h[0] < 0.0) || (p[0] > w - margin && h[0] > 0.0) {
        h[0] = -h[0];
    }
    if (p[1] < margin && h[1] < 0.0) || (p[1] > ht - margin && h[1] > 0.0) {
        h[1] = -h[1];
    }
    for o in obstacles {
        if o.distance(p) >= margin {
            continue;
        }
        let q = o.nearest_point(p);
        let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
        let r = (dx * dx + dy * dy).sqrt();
        if r == 0.0 {
            continue; // centre inside the obstacle: Rapier's contact pushes it out
        }
        let n = [dx / r, dy / r];
        let along = h[0] * n[0] + h[1] * n[1];
        if along < 0.0 {
            h = [h[0] - 2.0 * along * n[0], h[1] - 2.0 * along * n[1]];
        }
    }
    h
}

/// The collision-avoidance layer every controller's commands pass through where obstacles
/// move (`area.moving_obstacles`), as a robot's own safety layer would: an agent within
/// `turn_margin + speed·1 s` of a moving obstacle's surface loses the part of its command
/// toward it and is pushed away, harder the nearer it is, then clipped to `max_speed`.
/// Failed agents and agents inside one (Rapier pushes them out) are left alone.
pub(crate) fn steer_clear(
    cfg: &Config,
    moving: &[(Obstacle, f64)],
    positions: &[[f64; 2]],
    working: &[bool],
    commands: &mut [[f64; 2]],
) {
    let (base, max) = (turn_margin(cfg), cfg.agents.max_speed);
    for ((p, v), _) in positions.iter().zip(commands.iter_mut()).zip(working).filter(|(_, &ok)| ok)
    {
        for (o, speed) in moving {
            let (d, margin) = (o.distance(*p), base + speed);
            if d >= margin || d <= 0.0 {
                continue;
            }
            let q = o.nearest_point(*p);
            let r = libm::hypot(p[0] - q[0], p[1] - q[1]);
            if r == 0.0 {
                continue;
            }
            let n = [(p[0] - q[0]) / r, (p[1] - q[1]) / r];
            let along = v[0] * n[0] + v[1] * n[1];
            if along < 0.0 {
                *v = [v[0] - along * n[0], v[1] - along * n[1]];
            }
            *v = clip(add(*v, scale(n, max * (1.0 - d / margin))), max);
        }
    }
}

/// Zero-mean uniform noise in [−amplitude, amplitude] per axis.
pub(crate) fn uniform_noise(rng: &mut ChaCha8Rng, amplitude: f64) -> [f64; 2] {
    use rand::Rng;
    [amplitude * (2.0 * rng.random::<f64>() - 1.0), amplitude * (2.0 * rng.random::<f64>() - 1.0)]
}

/// `v` scaled down to at most `max` in magnitude.
pub(crate) fn clip(v: [f64; 2], max: f64) -> [f64; 2] {
    let speed = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if speed > max {
        [v[0] * max / speed, v[1] * max / speed]
    } else {
        v
    }
}

pub(crate) fn add(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] + b[0], a[1] + b[1]]
}

pub(crate) fn scale(a: [f64; 2], s: f64) -> [f64; 2] {
    [a[0] * s, a[1] * s]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn gridded_repulsion_equals_the_all_pairs_sum_bit_for_bit(
            points in prop::collection::vec((0.0..30.0f64, 0.0..30.0f64), 32..120),
            radius in 0.5..8.0f64,
            skip in 2usize..7,
        ) {
            let positions: Vec<[f64; 2]> = points.into_iter().map(|(x, y)| [x, y]).collect();
            let working: Vec<bool> = (0..positions.len()).map(|i| i % skip != 0).collect();
            let mut repulsion = Repulsion::default();
            repulsion.prepare(&positions, &working, radius);
            prop_assert!(repulsion.gridded);
            for i in 0..positions.len() {
                let all = coulomb(&positions, &working, i, radius, 1.3, 0..positions.len());
                let got = repulsion.at(&positions, &working, i, radius, 1.3);
                prop_assert_eq!((got[0].to_bits(), got[1].to_bits()), (all[0].to_bits(), all[1].to_bits()));
            }
        }
    }
}
