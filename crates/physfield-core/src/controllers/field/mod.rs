//! The paper's controller: agents follow the global potential field, which the policy
//! reshapes every `field_update_interval` (never, without a policy: the static field).
//! The hand-set `coverage-field` is the same controller with a fixed rule in place of the
//! network: covered generators get `covered_weight`, uncovered ones `uncovered_weight`.
//! With local comms each agent has a field of its own: at every update it sets its weights
//! from the inputs as it believes them (its coverage belief, its teammates where it last
//! heard of them), and it follows that field.

use std::borrow::Cow;
use std::sync::Arc;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

mod believed;
mod inputs;

use believed::BelievedMap;

use super::pulls::Pulls;
use super::{add, clip, scale, uniform_noise, Controller, Repulsion, Steering, View};
use crate::config::{CommsMode, FieldCombine, FieldDistance, FieldSpeed, WEIGHT_LIMIT};
use crate::field::{Generators, SplitField};
use crate::map::Map;
use crate::neighbours::NeighbourGrid;
use crate::paths::{GridSearch, PathField, PathScratch};
use crate::policy::Policy;
use crate::scenario::Scenario;
use crate::streams::{stream, STREAM_WEIGHTS};

/// How the field is reshaped at each update.
enum Rule<'a> {
    /// Never: the random initial field stays.
    Static,
    /// The genome's network, from the configured inputs.
    Network(Cow<'a, Policy>),
    /// The hand-set coverage rule; `scaled`: the uncovered weight times the square's
    /// uncovered fraction.
    Coverage { covered: f64, uncovered: f64, scaled: bool },
    /// The hand-set search rule: from `improbable` to `probable` with the target belief's
    /// mass in the square, relative to the largest square's.
    Probability { probable: f64, improbable: f64 },
    /// Weights decided outside (an RL environment), applied at the next update.
    Steered { next: Vec<f64>, pending: bool },
}

pub struct FieldController<'a> {
    scn: Arc<Scenario>,
    rule: Rule<'a>,
    generators: Generators,
    /// The split solver's far field of `generators`, when the config asks for it; `stale`
    /// once the weights change, recomputed at the next command.
    split: Option<SplitField>,
    stale: bool,
    repulsion: Repulsion,
    /// Working agents binned for the `nearest_distance` input of a large team.
    nearest: Option<NeighbourGrid>,
    /// All generators' inputs, input-major, for one batched network pass.
    batch: Vec<f64>,
    work: Vec<f64>,
    /// The area diagonal the distance inputs are scaled by.
    diagonal: f64,
    /// Each agent's own field, with local comms.
    own: Option<OwnFields>,
    /// Whether the kernel's distance is the path's (`field.distance = "path"`).
    path_kernel: bool,
    /// What path queries and searches reuse from call to call.
    scratch: PathScratch,
    search: GridSearch,
    distances: Vec<f64>,
    /// The map as believed, with sensed obstacles: the team's; with local comms each
    /// agent's, then the team's last.
    believed: Vec<BelievedMap>,
    /// The sharpened sum's working state (`field.combine = "sharpened"`).
    pulls: Pulls,
}

/// Every agent's interior weights (local comms), and the team as one agent believes it.
struct OwnFields {
    weights: Vec<Vec<f64>>,
    positions: Vec<[f64; 2]>,
    working: Vec<bool>,
}

/// Euclidean distance; plain sqrt, since hypot's overflow care costs 4× here for nothing.
#[inline]
fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    squared_distance(a, b).sqrt()
}

#[inline]
fn squared_distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    dx * dx + dy * dy
}

impl<'a> FieldController<'a> {
    /// Interior weights drawn uniformly in [−100, 100] from the seed's weight stream.
    pub fn new(scn: &Arc<Scenario>, policy: Option<Cow<'a, Policy>>, seed: u64) -> Self {
        let rule = policy.map_or(Rule::Static, Rule::Network);
        Self::with_rule(scn, rule, seed)
    }

    /// The hand-set coverage field (controller kind `coverage-field`).
    pub fn coverage_field(scn: &Arc<Scenario>, seed: u64) -> Self {
        let c = &scn.config.controller.coverage_field;
        let rule = Rule::Coverage {
            covered: c.covered_weight,
            uncovered: c.uncovered_weight,
            scaled: c.scale_uncovered,
        };
        Self::with_rule(scn, rule, seed)
    }

    /// The hand-set search field (controller kind `probability-field`).
    pub fn probability_field(scn: &Arc<Scenario>, seed: u64) -> Self {
        let c = &scn.config.controller.probability_field;
        let rule =
            Rule::Probability { probable: c.probable_weight, improbable: c.improbable_weight };
        Self::with_rule(scn, rule, seed)
    }

    /// The field with its weights set from outside at every update (`Steering::Weights`);
    /// an update with no decision leaves the weights as they are.
    pub fn steered(scn: &Arc<Scenario>, seed: u64) -> Self {
        let next = vec![0.0; scn.generators.interior];
        Self::with_rule(scn, Rule::Steered { next, pending: false }, seed)
    }

    fn with_rule(scn: &Arc<Scenario>, rule: Rule<'a>, seed: u64) -> Self {
        let mut generators = scn.generators.clone();
        let mut rng = stream(seed, STREAM_WEIGHTS);
        for w in generators.interior_weights_mut() {
            *w = rng.random_range(-WEIGHT_LIMIT..=WEIGHT_LIMIT);
        }
        let batch = vec![0.0; scn.config.policy.inputs.len() * generators.interior];
        let diagonal = libm::hypot(scn.config.area.width, scn.config.area.height);
        let local = scn.config.comms.mode == CommsMode::Local;
        let own = local.then(|| OwnFields {
            weights: vec![generators.interior_weights().to_vec(); scn.config.agents.count],
            positions: Vec::new(),
            working: Vec::new(),
        });
        Self {
            own,
            scn: Arc::clone(scn),
            rule,
            generators,
            split: None,
            stale: true,
            repulsion: Repulsion::default(),
            nearest: None,
            batch,
            work: Vec::new(),
            diagonal,
            path_kernel: scn.config.field.distance == FieldDistance::Path,
            scratch: PathScratch::default(),
            search: GridSearch::default(),
            distances: Vec::new(),
            believed: (0..if local { scn.config.agents.count + 1 } else { 1 })
                .map(|_| BelievedMap::default())
                .collect(),
            pulls: Pulls::default(),
        }
    }

    /// Every interior generator gets its new weight from the network (docs/model.md), all
    /// generators in one batch. (A generator's inputs read only its own previous weight, so
    /// updating them all at once is updating them one by one.)
    fn update_field(&mut self, policy: &Policy, view: &View) {
        self.gather_inputs(view);
        let g = self.generators.interior;
        let weights = &mut self.generators.weights[..g];
        policy.new_weights_batch(&self.batch, g, weights, &mut self.work);
    }
}

impl FieldController<'_> {
    /// The field update of this step, if one is due; true when the weights changed. With
    /// local comms, every working agent reshapes its own field on what it believes.
    fn reshape(&mut self, view: &View) -> bool {
        if view.step % self.scn.steps_per_update != 0 {
            return false;
        }
        let (Some(mut own), Some(beliefs)) = (self.own.take(), view.beliefs) else {
            return self.reshape_with(view);
        };
        let g = self.generators.interior;
        let mut changed = false;
        if let Rule::Steered { .. } = self.rule {
            // One decision from outside, for every agent's field.
            changed = self.reshape_with(view);
            own.weights.iter_mut().for_each(|w| w.copy_from_slice(&self.generators.weights[..g]));
        } else {
            for a in (0..own.weights.len()).filter(|&a| view.working[a]) {
                beliefs.team_of(a, view.t, view.positions[a], &mut own.positions, &mut own.working);
                let believed = view.believed(a, &own.positions, &own.working, beliefs.grid(a));
                self.generators.weights[..g].copy_from_slice(&own.weights[a]);
                changed |= self.reshape_with(&believed);
                own.weights[a].copy_from_slice(&self.generators.weights[..g]);
            }
        }
        self.own = Some(own);
        changed
    }

    /// The field update by the rule, on what `view` shows.
    fn reshape_with(&mut self, view: &View) -> bool {
        match self.rule {
            Rule::Static => false,
            Rule::Network(_) => {
                // Taken out while `update_field` borrows `self` mutably, then put back.
                let rule = std::mem::replace(&mut self.rule, Rule::Static);
                if let Rule::Network(policy) = &rule {
                    self.update_field(policy, view);
                }
                self.rule = rule;
                true
            }
            Rule::Coverage { covered, uncovered, scaled } => {
                for i in 0..self.generators.interior {
                    let done = self.covered(i, view);
                    self.generators.weights[i] = match (done == 1.0, scaled) {
                        (true, _) => covered,
                        (false, true) => uncovered * (1.0 - done),
                        (false, false) => uncovered,
                    };
                }
                true
            }
            Rule::Probability { probable, improbable } => {
                let g = self.generators.interior;
                let mut relative = std::mem::take(&mut self.work);
                relative.resize(g, 0.0);
                Self::target_probability(view, &mut relative);
                for (w, r) in self.generators.weights[..g].iter_mut().zip(&relative) {
                    *w = improbable + (probable - improbable) * r;
                }
                self.work = relative;
                true
            }
            Rule::Steered { ref next, ref mut pending } => {
                let changed = std::mem::take(pending);
                if changed {
                    self.generators.weights[..next.len()].copy_from_slice(next);
                }
                changed
            }
        }
    }

    /// Recomputes the split solver's far field if the weights changed since.
    fn refresh_split(&mut self) {
        let Some(plan) = &self.scn.split else { return };
        if self.stale {
            match &mut self.split {
                Some(field) => plan.refresh(field, &self.generators.weights),
                None => self.split = Some(plan.field(&self.generators)),
            }
            self.stale = false;
        }
    }

    /// The sharpened heading of `agent` at `p` on `map` (after `Pulls::find_endgame`).
    fn heading(&mut self, p: [f64; 2], map: &Map, agent: usize) -> [f64; 2] {
        let paths = self.path_kernel.then(|| self.paths(map, Some(agent)));
        let cfg = &self.scn.config;
        self.pulls.heading(cfg, p, &self.generators, paths.as_deref(), &mut self.scratch)
    }

    /// F at `p` on `map`, by the config's distance and solver (after `refresh_split`).
    fn force(&mut self, p: [f64; 2], map: &Map, agent: usize) -> [f64; 2] {
        let k = self.scn.config.field.k;
        if self.path_kernel {
            let paths = self.paths(map, Some(agent));
            return paths.force(p, &self.generators, k, &mut self.scratch);
        }
        match (&self.scn.split, &self.split) {
            (Some(plan), Some(field)) => plan.force(field, &self.generators, p),
            _ => self.generators.force(p, k),
        }
    }
}

impl Controller for FieldController<'_> {
    fn before_step(&mut self, view: &View) -> bool {
        self.renew_believed(view, false);
        let changed = self.reshape(view);
        self.stale |= changed;
        changed
    }

    fn steer(&mut self, steering: Steering) {
        if let (Rule::Steered { next, pending }, Steering::Weights(w)) = (&mut self.rule, steering)
        {
            next.copy_from_slice(w);
            *pending = true;
        }
    }

    /// What `update_field` would write, the same bits, into `out` instead.
    fn decide(&mut self, policy: &Policy, view: &View, out: &mut [f64]) -> bool {
        self.renew_believed(view, true);
        self.gather_inputs(view);
        let g = self.generators.interior;
        policy.new_weights_batch(&self.batch, g, &mut out[..g], &mut self.work);
        true
    }

    /// v_cmd = scale·F(p) + Coulomb repulsion + zero-mean noise, clipped to max_speed; or,
    /// as `field.combine` and `field.speed` ask, the sharpened heading and full speed.
    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], noise: &mut ChaCha8Rng) {
        self.renew_believed(view, false);
        self.refresh_split();
        let scn = Arc::clone(&self.scn);
        let (a, field) = (&scn.config.agents, &scn.config.field);
        let positions = view.positions;
        self.repulsion.prepare(positions, view.working, a.repulsion_radius);
        let g = self.generators.interior;
        let sharpened = field.combine == FieldCombine::Sharpened;
        if sharpened && self.own.is_none() {
            self.pulls.find_endgame(&scn.config, view.map, view.coverage, view.map_belief, g);
        }
        for (i, p) in positions.iter().enumerate() {
            if let Some(own) = &self.own {
                self.generators.weights[..g].copy_from_slice(&own.weights[i]);
                if let (true, Some(beliefs)) = (sharpened, view.beliefs) {
                    let belief = view.map_belief_of(i);
                    self.pulls.find_endgame(&scn.config, view.map, beliefs.grid(i), belief, g);
                }
            }
            let clock = crate::stages::start();
            let f = match sharpened {
                true => self.heading(*p, view.map, i),
                false => self.force(*p, view.map, i),
            };
            clock.stop(crate::stages::Stage::Field);
            let repulsion =
                self.repulsion.at(positions, view.working, i, a.repulsion_radius, a.repulsion_gain);
            let along = match (field.speed, sharpened) {
                (FieldSpeed::Scaled, false) => scale(f, a.velocity_scale),
                // The sharpened heading is at most a unit long: shorter where pulls disagree.
                (FieldSpeed::Scaled, true) => scale(f, a.max_speed),
                (FieldSpeed::Full, _) => {
                    let length = (f[0] * f[0] + f[1] * f[1]).sqrt();
                    if length > 0.0 {
                        scale(f, a.max_speed / length)
                    } else {
                        [0.0, 0.0]
                    }
                }
            };
            let mut v = add(along, repulsion);
            v = add(v, uniform_noise(noise, a.noise));
            commands[i] = clip(v, a.max_speed);
        }
    }

    /// With local comms, agent 0's field.
    fn field_weights(&self) -> Option<&[f64]> {
        match &self.own {
            Some(own) => Some(&own.weights[0]),
            None => Some(self.generators.interior_weights()),
        }
    }
}

/// A path field borrowed from the map, or shared with the believed map.
enum PathsRef<'m> {
    Map(&'m PathField),
    Believed(Arc<PathField>),
}

impl std::ops::Deref for PathsRef<'_> {
    type Target = PathField;

    fn deref(&self) -> &PathField {
        match self {
            PathsRef::Map(paths) => paths,
            PathsRef::Believed(paths) => paths,
        }
    }
}

/// The map's path field to `generators`: there whenever the config reads path distances.
fn path_field<'m>(map: &'m Map, generators: &Generators) -> &'m PathField {
    map.paths(generators).expect("a config that reads path distances has a path field")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn the_coverage_field_is_plus_or_minus_100_by_coverage() {
        let mut cfg = Config::default();
        cfg.controller.kind = crate::config::ControllerKind::CoverageField;
        let scn = Scenario::new(cfg).unwrap();
        let mut field = FieldController::coverage_field(&scn, 0);
        let mut grid = scn.fixed_map.grid.clone();
        grid.observe([3.5, 4.5], None, 0.0);
        let at = [[3.5, 4.5]; 5];
        let view = View::of_team(0, 0.0, &at, &[true; 5], &grid, &scn.fixed_map);
        assert!(field.before_step(&view));
        let w = field.field_weights().unwrap();
        for (i, &weight) in w.iter().enumerate() {
            assert_eq!(weight, if i == 3 * 20 + 4 { 100.0 } else { -100.0 });
        }
    }
}
