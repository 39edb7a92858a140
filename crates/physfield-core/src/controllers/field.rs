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

use super::pulls::Pulls;
use super::{
    add, clip, scale, uniform_noise, Controller, Repulsion, Steering, View, NEIGHBOUR_GRID_FROM,
};
use crate::config::{
    CommsMode, FieldCombine, FieldDistance, FieldSpeed, PolicyInput, VISIT_AGE_SCALE, WEIGHT_LIMIT,
};
use crate::field::{Generators, SplitField};
use crate::map::Map;
use crate::neighbours::NeighbourGrid;
use crate::paths::{silent_generators, Cells, GridSearch, PathField, PathScratch};
use crate::policy::Policy;
use crate::scenario::Scenario;
use crate::sensing::MapBelief;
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

/// The map as the team believes it, with sensed obstacles (docs/maps.md#unknown-maps):
/// what the obstacle inputs and the path distances read, renewed at a field update when
/// cells were found occupied since the last renewal (unknown cells count as free).
#[derive(Default)]
struct BelievedMap {
    /// The cells known occupied at the last renewal (`None`: never renewed).
    occupied: Option<usize>,
    paths: Option<Arc<PathField>>,
    obstacle_distance: Vec<f64>,
    coverable: Vec<f64>,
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

    /// Which believed map a view's believer reads: its own with local comms, else the
    /// team's.
    fn slot(&self, believer: Option<usize>) -> usize {
        // (Not `self.own`, which a reshape takes out while it runs.)
        match (self.believed.len() > 1, believer) {
            (true, Some(a)) => a,
            _ => self.believed.len() - 1,
        }
    }

    /// Renews the believed maps the field steers by (with local comms each agent's, and
    /// the team's when `team`) whose belief found cells occupied since their last renewal:
    /// at a field update, or the first time one is asked for. Nothing without sensed
    /// obstacles.
    fn renew_believed(&mut self, view: &View, team: bool) {
        if view.map_beliefs.is_none() && view.map_belief.is_none() {
            return;
        }
        if self.believed.len() > 1 {
            for a in 0..view.positions.len() {
                self.renew_one(a, view.map_belief_of(a), view);
            }
            if !team {
                return;
            }
        }
        let team = self.believed.len() - 1;
        let belief = view.map_beliefs.map(|m| m.team()).or(view.map_belief);
        self.renew_one(team, belief, view);
    }

    /// Renews believed map `slot` from `belief` when it is due.
    fn renew_one(&mut self, slot: usize, belief: Option<&MapBelief>, view: &View) {
        let Some(belief) = belief else { return };
        let occupied = belief.occupied_count();
        let due = view.step % self.scn.steps_per_update == 0;
        if self.believed[slot].occupied.is_some_and(|seen| seen == occupied || !due) {
            return;
        }
        let (cfg, gens) = (&self.scn.config, &self.scn.generators);
        let b = &mut self.believed[slot];
        b.occupied = Some(occupied);
        view.map.inputs.believed_obstacle_inputs(
            cfg,
            gens,
            belief,
            &mut b.obstacle_distance,
            &mut b.coverable,
        );
        if cfg.uses_paths() {
            let grid = view.map.grid();
            let free = (0..grid.visits().len()).map(|i| !belief.is_occupied(i)).collect();
            let cells = Cells::new(grid.cells_x, grid.cells_y, grid.cell(), free);
            // No obstacle is known in advance: a generator in a cell known occupied is
            // blocked by the cells themselves.
            let silent = silent_generators(gens, &[]);
            b.paths = Some(Arc::new(PathField::believed(grid, cells, gens, &silent)));
        }
    }

    /// The path field `believer`'s field steers by: the map's, or the believed map's.
    fn paths<'m>(&self, map: &'m Map, believer: Option<usize>) -> PathsRef<'m> {
        match &self.believed[self.slot(believer)].paths {
            Some(paths) => PathsRef::Believed(Arc::clone(paths)),
            None => PathsRef::Map(path_field(map, &self.scn.generators)),
        }
    }

    /// Covered fraction of generator `i`'s own square (1 when it holds no coverable cell);
    /// on a sensed map, of its cells not known occupied.
    fn covered(&self, i: usize, view: &View) -> f64 {
        let cells = view.map.inputs.own_cells.of(i);
        let visits = view.coverage.visits();
        let (done, all) = match view.map_belief {
            None => (cells.iter().filter(|&&c| visits[c] > 0).count(), cells.len()),
            Some(b) => cells
                .iter()
                .filter(|&&c| !b.is_occupied(c))
                .fold((0, 0), |(d, a), &c| (d + usize::from(visits[c] > 0), a + 1)),
        };
        if all == 0 {
            return 1.0;
        }
        done as f64 / all as f64
    }

    /// The target belief's mass in each interior generator's square over the largest
    /// square's, into `out` (zeros without targets, or where the belief holds nothing).
    fn target_probability(view: &View, out: &mut [f64]) {
        let Some(belief) = view.target_belief(view.believer) else {
            out.fill(0.0);
            return;
        };
        for (i, o) in out.iter_mut().enumerate() {
            *o = view.map.inputs.own_cells.of(i).iter().map(|&c| belief.probability(c)).sum();
        }
        let max = out.iter().copied().fold(0.0, f64::max);
        if max > 0.0 {
            out.iter_mut().for_each(|o| *o /= max);
        }
    }

    /// The `target_nearby` input: each generator's belief mass within
    /// `policy.neighbourhood`, over the largest (0 without targets).
    fn target_nearby(view: &View, out: &mut [f64]) {
        let Some(belief) = view.target_belief(view.believer) else {
            out.fill(0.0);
            return;
        };
        // The mass before each cell, so a run's mass is one difference.
        let mut before = Vec::with_capacity(view.coverage.visits().len() + 1);
        let mut sum = 0.0;
        before.push(0.0);
        for p in belief.probabilities() {
            sum += p;
            before.push(sum);
        }
        for (i, o) in out.iter_mut().enumerate() {
            let (runs, _) = view.map.inputs.nearby_cells.of(i);
            *o = runs.iter().map(|&[a, b]| before[b as usize] - before[a as usize]).sum();
        }
        let max = out.iter().copied().fold(0.0, f64::max);
        if max > 0.0 {
            out.iter_mut().for_each(|o| *o /= max);
        }
    }

    /// One input of every interior generator, into `out` (one value per generator). Input
    /// by input over all generators, so the distance sums are plain loops the compiler
    /// vectorizes; each generator's sum still adds the agents in their order.
    fn input_column(&mut self, input: PolicyInput, view: &View, out: &mut [f64]) {
        let cfg = &self.scn.config;
        let g = out.len();
        let (xs, ys) = (&self.generators.xs[..g], &self.generators.ys[..g]);
        let working = || view.positions.iter().zip(view.working).filter(|(_, &ok)| ok);
        let n = working().count() as f64;
        // Each working agent's distance to every generator, combined into `out` in turn.
        let per_agent = |out: &mut [f64], combine: fn(f64, f64) -> f64| {
            for (p, _) in working() {
                for ((o, &x), &y) in out.iter_mut().zip(xs).zip(ys) {
                    *o = combine(*o, distance(*p, [x, y]));
                }
            }
        };
        match input {
            // No agent left working: as far as can be.
            PolicyInput::MeanDistance | PolicyInput::NearestDistance if n == 0.0 => out.fill(1.0),
            PolicyInput::MeanDistance => {
                out.fill(0.0);
                per_agent(out, |total, d| total + d);
                out.iter_mut().for_each(|o| *o = *o / n / self.diagonal);
            }
            PolicyInput::NearestDistance => {
                if let Some(grid) = &self.nearest {
                    grid.nearest_each(view.positions, (xs, ys), squared_distance, out);
                } else {
                    out.fill(f64::INFINITY);
                    per_agent(out, f64::min);
                }
                out.iter_mut().for_each(|o| *o /= self.diagonal);
            }
            PolicyInput::PreviousWeight => {
                for (o, &w) in out.iter_mut().zip(&self.generators.weights) {
                    *o = w / WEIGHT_LIMIT;
                }
            }
            PolicyInput::X => out.iter_mut().zip(xs).for_each(|(o, &x)| *o = x / cfg.area.width),
            PolicyInput::Y => out.iter_mut().zip(ys).for_each(|(o, &y)| *o = y / cfg.area.height),
            PolicyInput::Covered => {
                out.iter_mut().enumerate().for_each(|(i, o)| *o = self.covered(i, view))
            }
            PolicyInput::TimeSinceVisit | PolicyInput::VisitAge => {
                let scale = match input {
                    PolicyInput::VisitAge => VISIT_AGE_SCALE,
                    _ => cfg.episode.duration,
                };
                let seen = view.coverage.last_seen();
                for (i, o) in out.iter_mut().enumerate() {
                    let cells = view.map.inputs.own_cells.of(i);
                    let last = cells.iter().map(|&c| seen[c]).fold(f64::NEG_INFINITY, f64::max);
                    *o = ((view.t - last) / scale).min(1.0);
                }
            }
            PolicyInput::UncoveredNearby => {
                // Unsensed cells before each index, so a run's count is one difference; on a
                // sensed map, of the cells not known occupied, counted the same way.
                let visits = view.coverage.visits();
                let free = |c: usize| view.map_belief.is_none_or(|b| !b.is_occupied(c));
                let mut before = Vec::with_capacity(visits.len() + 1);
                let mut free_before = Vec::with_capacity(visits.len() + 1);
                before.push(0u32);
                free_before.push(0u32);
                let (mut open, mut free_so_far) = (0u32, 0u32);
                for (c, &v) in visits.iter().enumerate() {
                    let f = free(c);
                    open += u32::from(v == 0 && f);
                    free_so_far += u32::from(f);
                    before.push(open);
                    free_before.push(free_so_far);
                }
                let count = |prefix: &[u32], runs: &[[u32; 2]]| -> u32 {
                    runs.iter().map(|&[a, b]| prefix[b as usize] - prefix[a as usize]).sum()
                };
                for (i, o) in out.iter_mut().enumerate() {
                    let (runs, cells) = view.map.inputs.nearby_cells.of(i);
                    let open = count(&before, runs);
                    let cells = match view.map_belief {
                        Some(_) => count(&free_before, runs) as usize,
                        None => cells,
                    };
                    *o = if cells == 0 { 0.0 } else { open as f64 / cells as f64 };
                }
            }
            PolicyInput::TargetProbability => Self::target_probability(view, out),
            PolicyInput::TargetNearby => Self::target_nearby(view, out),
            PolicyInput::SecondNearestDistance if n < 2.0 => out.fill(1.0),
            PolicyInput::SecondNearestDistance => {
                // The two smallest distances of each generator, the agents in their order.
                let mut first = vec![f64::INFINITY; g];
                out.fill(f64::INFINITY);
                for (p, _) in working() {
                    for (((o, f), &x), &y) in out.iter_mut().zip(&mut first).zip(xs).zip(ys) {
                        let d = distance(*p, [x, y]);
                        (*f, *o) = if d < *f { (d, *f) } else { (*f, o.min(d)) };
                    }
                }
                out.iter_mut().for_each(|o| *o /= self.diagonal);
            }
            PolicyInput::Known => {
                for (i, o) in out.iter_mut().enumerate() {
                    let cells = view.map.inputs.square_cells.of(i);
                    *o = match view.map_belief {
                        Some(b) if !cells.is_empty() => {
                            cells.iter().filter(|&&c| b.is_known(c)).count() as f64
                                / cells.len() as f64
                        }
                        _ => 1.0,
                    };
                }
            }
            PolicyInput::ObstacleDistance => out.copy_from_slice(match view.map_belief {
                Some(_) => &self.believed[self.slot(view.believer)].obstacle_distance,
                None => &view.map.inputs.obstacle_distance,
            }),
            PolicyInput::Coverable => out.copy_from_slice(match view.map_belief {
                Some(_) => &self.believed[self.slot(view.believer)].coverable,
                None => &view.map.inputs.coverable,
            }),
            PolicyInput::PathNearestDistance => {
                let paths = self.paths(view.map, view.believer);
                out.fill(f64::INFINITY);
                let mut d = std::mem::take(&mut self.distances);
                d.resize(g, 0.0);
                for (p, _) in view.positions.iter().zip(view.working).filter(|(_, &ok)| ok) {
                    paths.distances(*p, &self.generators, &mut self.scratch, &mut d);
                    out.iter_mut().zip(&d).for_each(|(o, &d)| *o = o.min(d));
                }
                self.distances = d;
                out.iter_mut().for_each(|o| *o = (*o / self.diagonal).min(1.0));
            }
            PolicyInput::PathUncovered => {
                let paths = self.paths(view.map, view.believer);
                let grid = view.coverage;
                // Free as the paths know it: coverable, or not known occupied.
                let open = (0..grid.visits().len())
                    .filter(|&c| grid.visits()[c] == 0 && paths.cells.free[c]);
                self.search.run(&paths.cells, open);
                for (i, o) in out.iter_mut().enumerate() {
                    let d = paths
                        .generator_cell(i)
                        .map_or(f64::INFINITY, |c| self.search.metres(c, grid.cell()));
                    *o = (d / self.diagonal).min(1.0);
                }
            }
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

    /// Every interior generator's inputs into `batch`, input-major.
    fn gather_inputs(&mut self, view: &View) {
        let cfg = &self.scn.config;
        let team = view.positions.len();
        if team >= NEIGHBOUR_GRID_FROM && cfg.policy.inputs.contains(&PolicyInput::NearestDistance)
        {
            // Cells about one agent each: a query looks at a few cells whatever the team.
            let cell = (cfg.area.width * cfg.area.height / team as f64)
                .sqrt()
                .max(cfg.field.generator_spacing);
            let grid = self.nearest.get_or_insert_with(NeighbourGrid::default);
            // Over the whole area too, so that every generator lies inside the grid.
            let area = [[0.0, 0.0], [cfg.area.width, cfg.area.height]];
            grid.rebuild_over(view.positions, |j| view.working[j], cell, Some(area));
        }
        let g = self.generators.interior;
        let mut batch = std::mem::take(&mut self.batch);
        // (`max(1)`: a chunk size must be positive; with no generator the batch is empty.)
        let columns = batch.chunks_exact_mut(g.max(1));
        let scn = Arc::clone(&self.scn);
        for (input, column) in scn.config.policy.inputs.iter().zip(columns) {
            self.input_column(*input, view, column);
        }
        self.batch = batch;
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
    use crate::config::{Config, PolicyInput::*};

    /// One agent at (3.5, 4.5) on the default area, every new input asked for.
    fn setup() -> (Arc<Scenario>, [[f64; 2]; 1]) {
        let mut cfg = Config::default();
        cfg.agents.count = 1;
        cfg.policy.inputs = vec![Covered, TimeSinceVisit, NearestDistance, UncoveredNearby];
        cfg.policy.neighbourhood = 1.0;
        (Scenario::new(cfg).unwrap(), [[3.5, 4.5]])
    }

    #[test]
    fn coverage_inputs_match_a_direct_computation() {
        let (scn, at) = setup();
        let mut field = FieldController::new(&scn, None, 0);
        // Generator `i`'s inputs, in order, out of the input-major batch.
        let mut inputs_for = |i: usize, view: &View, out: &mut [f64]| {
            field.gather_inputs(view);
            let g = field.generators.interior;
            out.iter_mut().enumerate().for_each(|(k, o)| *o = field.batch[k * g + i]);
        };
        let mut grid = scn.fixed_map.grid.clone();
        grid.observe(at[0], None, 0.0); // the first step covers the cell under the agent
        let under = 3 * 20 + 4; // generator (and cell) x-major index of (3.5, 4.5)
        let neighbour = 3 * 20 + 5; // the generator just above, never sensed
        let mut out = [0.0; 4];
        for t in [0.0, 6.0, 30.0] {
            let view = View::of_team(0, t, &at, &[true], &grid, &scn.fixed_map);
            inputs_for(under, &view, &mut out);
            assert_eq!(out[0], 1.0, "covered");
            assert_eq!(out[1], t / 120.0, "time_since_visit grows with the elapsed time");
            assert_eq!(out[2], 0.0, "the agent sits on the generator");
            // Cells within 1 m: itself and its four neighbours, of which one is covered.
            assert_eq!(out[3], 4.0 / 5.0, "uncovered_nearby");
            inputs_for(neighbour, &view, &mut out);
            assert_eq!((out[0], out[1]), (0.0, 1.0), "never sensed: uncovered, time 1");
            assert_eq!(out[2], 1.0 / 20f64.hypot(20.0), "one metre from the agent");
        }
        // A failed agent is nobody's nearest.
        let view = View::of_team(0, 1.0, &at, &[false], &grid, &scn.fixed_map);
        inputs_for(under, &view, &mut out);
        assert_eq!(out[2], 1.0);
    }

    #[test]
    fn the_cornering_inputs_read_the_second_agent_and_the_belief_around() {
        let mut cfg = Config::default();
        cfg.agents.count = 3;
        cfg.policy.inputs = vec![SecondNearestDistance, TargetNearby];
        cfg.policy.neighbourhood = 1.0;
        cfg.targets.count = 1;
        let scn = Scenario::new(cfg.clone()).unwrap();
        let mut field = FieldController::new(&scn, None, 0);
        let grid = scn.fixed_map.grid.clone();
        let mut targets = crate::targets::Targets::new(&cfg, &grid, 1).unwrap().unwrap();
        // Three sweeps of the agent at (3.5, 4.5) empty its cell of the belief.
        for step in 0..180 {
            targets.sense(&grid, &[[3.5, 4.5]], &[true], step as f64 / 60.0);
        }
        let at = [[3.5, 4.5], [6.5, 4.5], [3.5, 0.5]];
        let mut view = View::of_team(0, 0.0, &at, &[true, true, false], &grid, &scn.fixed_map);
        view.targets = Some(&targets.beliefs);
        field.gather_inputs(&view);
        let g = field.generators.interior;
        let (under, corner) = (3 * 20 + 4, 19 * 20 + 19);
        let diagonal = 20f64.hypot(20.0);
        // Under agent 0 the second nearest is agent 1, 3 m off; the failed one counts not.
        assert_eq!(field.batch[under], 3.0 / diagonal);
        assert_eq!(field.batch[corner], 16f64.hypot(15.0) / diagonal, "agent 0, after 1");
        // Round the searched cell the belief is one cell short: 4 of 5, against 5 of 5
        // wherever nobody looked.
        let nearby = |i: usize| field.batch[g + i];
        assert_eq!(nearby(10 * 20 + 10), 1.0);
        assert!((nearby(under) - 0.8).abs() < 1e-3, "{}", nearby(under));
        // With one agent working there is no second.
        let view = View::of_team(0, 0.0, &at, &[true, false, false], &grid, &scn.fixed_map);
        field.gather_inputs(&view);
        assert_eq!(field.batch[under], 1.0);
        assert_eq!(field.batch[g + under], 0.0, "no targets in this view");
    }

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

#[cfg(test)]
mod path_tests {
    use super::*;
    use crate::config::{Config, Obstacle, PolicyInput::*};

    /// One agent at (3.5, 4.5) in the default area with a 1.2 m wall across x = 10 (y < 16;
    /// the generators at x = 9.5 and 10.5 inside it), the path inputs asked for, 0.5 m cells.
    fn walled() -> (Arc<Scenario>, Map) {
        let mut cfg = Config::default();
        cfg.coverage.cell = 0.5;
        cfg.area.obstacles = vec![Obstacle::Box { center: [10.0, 8.0], size: [1.2, 16.0] }];
        cfg.policy.inputs = vec![PathNearestDistance, PathUncovered, NearestDistance];
        let scn = Scenario::new(cfg.clone()).unwrap();
        let map = Map::new(&cfg, &scn.generators, cfg.area.obstacles.clone());
        (scn, map)
    }

    #[test]
    fn path_inputs_go_round_walls() {
        let (scn, map) = walled();
        let mut field = FieldController::new(&scn, None, 0);
        let mut grid = map.grid.clone();
        let at = [[3.5, 4.5]];
        // Everything left of the wall is covered: the nearest uncovered cell is across it.
        for i in 0..grid.visits().len() {
            if grid.centre_of(i)[0] < 10.0 {
                grid.observe(grid.centre_of(i), None, 0.0);
            }
        }
        let view = View::of_team(0, 0.0, &at, &[true], &grid, &map);
        field.gather_inputs(&view);
        let g = field.generators.interior;
        let input = |k: usize, i: usize| field.batch[k * g + i];
        let diagonal = 20f64.hypot(20.0);
        let index = |x: f64, y: f64| ((x - 0.5) * 20.0 + (y - 0.5)) as usize;
        // Across the wall at (12.5, 4.5): straight 9 m, by path over its top end near 25 m.
        let across = index(12.5, 4.5);
        assert!((input(2, across) * diagonal - 9.0).abs() < 1e-9);
        let path = input(0, across) * diagonal;
        assert!(path > 23.0 && path < 27.0, "{path}");
        // On the agent's side: the straight line.
        assert!((input(0, index(3.5, 9.5)) * diagonal - 5.0).abs() < 1e-9);
        // Uncovered cells: none on this side, so the way to them goes round the wall too.
        assert_eq!(input(1, across), 0.0, "its own cell is uncovered");
        // From the cell (3.75, 4.75) over the wall's end to (10.75, 16.25): about 14.3 m.
        let here = input(1, index(3.5, 4.5)) * diagonal;
        assert!(here > 13.5 && here < 1.09 * 14.2, "{here}");
        // A generator inside the wall has neither path: as far as can be.
        assert_eq!(input(0, index(10.5, 4.5)), 1.0);
        assert_eq!(input(1, index(10.5, 4.5)), 1.0);
    }
}

#[cfg(test)]
mod believed_tests {
    use super::*;
    use crate::config::{Config, Obstacle, PolicyInput::*, SensedObstacles};
    use crate::sensing::MapBelief;

    #[test]
    fn on_a_sensed_map_the_obstacle_and_path_inputs_read_the_belief() {
        // The default area, a 1.2 m wall across x = 10 (y < 16), 0.5 m cells, sensed at 3 m.
        let mut cfg = Config::default();
        cfg.coverage.cell = 0.5;
        cfg.area.obstacles = vec![Obstacle::Box { center: [10.0, 8.0], size: [1.2, 16.0] }];
        cfg.policy.inputs = vec![PathNearestDistance, ObstacleDistance, Coverable, Covered];
        cfg.sensing.obstacles = SensedObstacles::Sensed;
        let scn = Scenario::new(cfg.clone()).unwrap();
        let map = Map::new(&cfg, &scn.generators, cfg.area.obstacles.clone());
        let mut field = FieldController::new(&scn, None, 0);
        let mut belief = MapBelief::new(&cfg, &map.grid);
        // The two free cells of the square of the generator at (9.5, 4.5) are covered; its
        // other two lie in the wall.
        let mut grid = map.grid.clone();
        grid.observe([9.25, 4.25], None, 0.0);
        grid.observe([9.25, 4.75], None, 0.0);
        let at = [[3.5, 4.5]];
        let diagonal = 20f64.hypot(20.0);
        let index = |x: f64, y: f64| ((x - 0.5) * 20.0 + (y - 0.5)) as usize;
        let (across, beside, in_wall) = (index(12.5, 4.5), index(8.5, 4.5), index(9.5, 4.5));
        let mut inputs = |step: usize, belief: &MapBelief| {
            let mut view = View::of_team(step, 0.0, &at, &[true], &grid, &map);
            view.map_belief = Some(belief);
            field.renew_believed(&view, true);
            field.gather_inputs(&view);
            let g = field.generators.interior;
            let b = &field.batch;
            [across, beside, in_wall].map(|i| [b[i], b[g + i], b[2 * g + i], b[3 * g + i]])
        };
        // Nothing known: straight lines, the walls of the area, every cell free.
        let [a, b, w] = inputs(0, &belief);
        assert!((a[0] * diagonal - 9.0).abs() < 1e-9, "straight across: {}", a[0] * diagonal);
        assert!((b[1] * diagonal - 4.5).abs() < 1e-9, "to the area's wall");
        assert_eq!(w[2], 1.0, "nothing known occupied");
        assert_eq!(w[3], 0.5, "covered: 2 of the 4 cells not known occupied");
        // The wall's near face seen from along it; the inputs change at the next update.
        for y in 0..20 {
            belief.sense(&map.grid, [8.5, y as f64 + 0.5]);
        }
        let update = scn.steps_per_update;
        // The obstacle and path inputs wait for an update; `covered` reads the belief as is.
        let between = inputs(update - 1, &belief);
        let renewed = |v: [[f64; 4]; 3]| v.map(|x| [x[0], x[1], x[2]]);
        assert_eq!(renewed(between), renewed([a, b, w]), "not renewed between updates");
        assert_eq!(between[2][3], 1.0);
        let [a, b, w] = inputs(update, &belief);
        let path = a[0] * diagonal;
        assert!(path > 23.0 && path < 27.0, "round the wall's end: {path}");
        assert!((b[1] * diagonal - 1.0).abs() < 1e-9, "to the face's cells (the truth: 0.9)");
        assert_eq!(w[2], 0.5, "half its square known occupied");
        assert_eq!(w[3], 1.0, "covered: both cells not known occupied");
    }
}
