//! Targets to find (`[targets]`, docs/targets.md): points that start where the prior
//! puts them, move by their motion model inside the area and off obstacles (at the
//! coverage grid's resolution: a target stays in coverable cells), and are detected with
//! probability `detect_probability` per second by each working agent whose footprint (the
//! cells its sensor covers) holds them. All of it draws from the episode's target stream.
//!
//! The team's belief of where an undetected target is, a probability per coverage cell,
//! starts as the prior; every physics step a cell in a working agent's footprint is scaled
//! by the chance of missing a target there (negative information), and every control
//! interval the motion model predicts it forward (a random walk diffuses it, a drift
//! carries it along) and it is renormalised. Evasive targets are predicted as a random
//! walk at their speed, or with `predict_flight` as they move: the mass of a cell within
//! `wariness` of a working agent flows away from the nearest one at their speed (the
//! agents' true positions, with local comms too), and the rest diffuses as a walk.
//!
//! With local comms (`comms.mode = "local"`) each agent also holds a belief of its own,
//! which only its own footprint informs; at every exchange a receiver takes in its
//! sender's, cell by cell the smaller probability (the negative information of both, the
//! history they share counted once), renormalised. A message carries one f32 per cell.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::{Config, TargetMotion, TargetPrior, TargetsConfig};
use crate::coverage::CoverageGrid;
use crate::error::{Error, Result};
use crate::shared::{Belief, Shared};
use crate::streams::{normal, stream, STREAM_TARGETS};

/// Mean length of a random walk's straight leg, seconds.
pub const LEG_SECONDS: f64 = 1.0;
/// Most draws of a start position before the prior is said to leave no free place.
const START_TRIES: usize = 100_000;
/// Most of a cell one diffusion or drift substep moves (keeps the scheme stable).
const SUBSTEP_SHARE: f64 = 0.2;

/// The sub-steps a flow whose largest share is `largest` takes, so none moves more than
/// `SUBSTEP_SHARE` of a cell at once.
fn substeps(largest: f64) -> f64 {
    (largest / SUBSTEP_SHARE).ceil().max(1.0)
}

/// The targets of one episode: where they are, and which the team has found (what it
/// believes of them is a `TargetBeliefs`, apart).
#[derive(Clone, Debug)]
pub struct Targets {
    cfg: TargetsConfig,
    positions: Vec<[f64; 2]>,
    /// Each target's current leg direction (unit vector).
    headings: Vec<[f64; 2]>,
    found_at: Vec<Option<f64>>,
    rng: ChaCha8Rng,
    /// The chance that one agent misses a target in its footprint for one physics step.
    miss_per_step: f64,
    control_interval: f64,
    area: [f64; 2],
}

/// The team's target belief, and with local comms each agent's own.
pub type TargetBeliefs = Shared<TargetBelief>;

impl Shared<TargetBelief> {
    /// The prior over `grid`'s cells, for the team and (local comms) each agent.
    pub fn of_targets(cfg: &Config, grid: &CoverageGrid) -> Self {
        Shared::new(TargetBelief::new(cfg, grid), cfg.comms.mode, cfg.agents.count)
    }

    /// After a physics step: nothing was seen in each working agent's footprint, which
    /// misses a target there with chance `miss` (the team's belief and the agent's own).
    pub fn sense(
        &mut self,
        grid: &CoverageGrid,
        positions: &[[f64; 2]],
        working: &[bool],
        miss: f64,
    ) {
        for (i, (p, _)) in positions.iter().zip(working).enumerate().filter(|(_, (_, &ok))| ok) {
            self.learn(i, |belief| grid.for_each_sensed(*p, |c| belief.scale(c, miss)));
        }
    }

    /// Every control interval: every belief predicted forward and renormalised.
    pub fn advance(&mut self, positions: &[[f64; 2]], working: &[bool]) {
        self.each(|belief| belief.predict(positions, working));
    }
}

/// One probability per coverage cell (x-major), zero under obstacles: where an undetected
/// target is believed to be.
#[derive(Clone, Debug)]
pub struct TargetBelief {
    p: Vec<f64>,
    /// Σ p (the belief is renormalised every control interval).
    total: f64,
    /// The largest p / total at the last renormalisation.
    max: f64,
    cells: (usize, usize),
    open: Vec<bool>,
    prior: Vec<f64>,
    /// Per control interval, the diffusion share per side and the drift, in cells.
    diffusion: f64,
    drift: [f64; 2],
    scratch: Vec<f64>,
    /// With `predict_flight`, how an evasive target flees.
    flight: Option<Flight>,
}

/// The flight of an evasive target as the belief predicts it (`predict_flight`).
#[derive(Clone, Debug)]
struct Flight {
    /// Every cell's centre (x-major).
    centres: Vec<[f64; 2]>,
    wariness: f64,
    /// Cells moved per control interval.
    cells_per_interval: f64,
    /// Per cell this interval, its flight in cells along x and y ([0, 0]: no agent near),
    /// and whether it flees.
    velocity: Vec<[f64; 2]>,
    flees: Vec<bool>,
}

/// A uniform direction.
fn heading(rng: &mut ChaCha8Rng) -> [f64; 2] {
    let a = rng.random::<f64>() * std::f64::consts::TAU;
    [libm::cos(a), libm::sin(a)]
}

impl Targets {
    /// The targets of episode `seed` on the map whose empty coverage grid is `grid`, or
    /// `None` when the config has none.
    pub fn new(cfg: &Config, grid: &CoverageGrid, seed: u64) -> Result<Option<Self>> {
        let t = &cfg.targets;
        if t.count == 0 {
            return Ok(None);
        }
        let mut rng = stream(seed, STREAM_TARGETS);
        let area = [cfg.area.width, cfg.area.height];
        let free = |p: [f64; 2]| {
            p[0] > 0.0 && p[1] > 0.0 && p[0] < area[0] && p[1] < area[1] && {
                grid.is_coverable(grid.index_at(p))
            }
        };
        let mut positions = Vec::with_capacity(t.count);
        for _ in 0..t.count {
            let p = (0..START_TRIES)
                .map(|_| match t.prior {
                    TargetPrior::Uniform => {
                        [rng.random::<f64>() * area[0], rng.random::<f64>() * area[1]]
                    }
                    TargetPrior::Gaussian => [
                        t.center[0] + t.sigma * normal(&mut rng),
                        t.center[1] + t.sigma * normal(&mut rng),
                    ],
                })
                .find(|&p| free(p))
                .ok_or_else(|| {
                    Error::config("targets.prior", "leaves no free place in the area to start")
                })?;
            positions.push(p);
        }
        let headings = (0..t.count).map(|_| heading(&mut rng)).collect();
        let dt = cfg.episode.physics_dt;
        Ok(Some(Self {
            cfg: t.clone(),
            positions,
            headings,
            found_at: vec![None; t.count],
            rng,
            miss_per_step: libm::pow(1.0 - t.detect_probability, dt),
            control_interval: cfg.episode.control_interval,
            area,
        }))
    }

    /// After a physics step ending at `t`: each working agent senses its footprint; a
    /// target there is detected with the step's chance (`TargetBeliefs::sense` learns that
    /// nothing was seen there).
    pub fn sense(&mut self, grid: &CoverageGrid, positions: &[[f64; 2]], working: &[bool], t: f64) {
        let detect = 1.0 - self.miss_per_step;
        for (p, _) in positions.iter().zip(working).filter(|(_, &ok)| ok) {
            for (k, q) in self.positions.iter().enumerate() {
                if self.found_at[k].is_none()
                    && grid.senses_cell(*p, grid.index_at(*q))
                    && self.rng.random::<f64>() < detect
                {
                    self.found_at[k] = Some(t);
                }
            }
        }
    }

    /// Every control interval: the undetected targets move, and the belief is predicted
    /// forward and renormalised.
    pub fn advance(&mut self, grid: &CoverageGrid, positions: &[[f64; 2]], working: &[bool]) {
        let dt = self.control_interval;
        let turn = (dt / LEG_SECONDS).min(1.0);
        let c = &self.cfg;
        for k in 0..self.positions.len() {
            if self.found_at[k].is_some() || c.motion == TargetMotion::Static {
                continue;
            }
            if self.rng.random::<f64>() < turn {
                self.headings[k] = heading(&mut self.rng);
            }
            let p = self.positions[k];
            let h = self.headings[k];
            let wander = [c.speed * h[0], c.speed * h[1]];
            let v = match c.motion {
                TargetMotion::Static => [0.0, 0.0],
                TargetMotion::RandomWalk => wander,
                TargetMotion::Drift => [c.drift[0] + wander[0], c.drift[1] + wander[1]],
                TargetMotion::Evasive => match nearest(p, positions, working, c.wariness) {
                    Some([dx, dy]) => {
                        let r = libm::hypot(dx, dy).max(1e-9);
                        [c.speed * dx / r, c.speed * dy / r]
                    }
                    None => wander,
                },
            };
            let q = [p[0] + v[0] * dt, p[1] + v[1] * dt];
            let inside = q[0] > 0.0 && q[1] > 0.0 && q[0] < self.area[0] && q[1] < self.area[1];
            if inside && grid.is_coverable(grid.index_at(q)) {
                self.positions[k] = q;
            } else {
                // Blocked: it stays, and a walker turns elsewhere.
                self.headings[k] = heading(&mut self.rng);
            }
        }
    }

    /// The chance that one agent misses a target in its footprint for one physics step.
    pub fn miss_per_step(&self) -> f64 {
        self.miss_per_step
    }

    /// Whether every target has been found.
    pub fn all_found(&self) -> bool {
        self.found_at.iter().all(Option::is_some)
    }

    /// When each target was found, seconds (NaN: not found).
    pub fn detection_times(&self) -> Vec<f64> {
        self.found_at.iter().map(|f| f.unwrap_or(f64::NAN)).collect()
    }

    /// Where the targets are now (a found target where it was found).
    pub fn positions(&self) -> &[[f64; 2]] {
        &self.positions
    }

    /// The `detection` cost at `t`: the mean over targets of the time each took to find,
    /// an unfound one counting `t` so far, plus `miss_penalty` once the episode is over.
    pub fn detection_cost(&self, t: f64, over: bool) -> f64 {
        let n = self.found_at.len() as f64;
        let penalty = if over { self.cfg.miss_penalty } else { 0.0 };
        let sum: f64 = self.found_at.iter().map(|f| f.unwrap_or(t + penalty)).sum();
        sum / n
    }
}

/// From the nearest working agent within `radius` of `p` to `p`, if there is one.
fn nearest(p: [f64; 2], positions: &[[f64; 2]], working: &[bool], radius: f64) -> Option<[f64; 2]> {
    let mut best: Option<(f64, [f64; 2])> = None;
    for (q, _) in positions.iter().zip(working).filter(|(_, &ok)| ok) {
        let d = [p[0] - q[0], p[1] - q[1]];
        let r2 = d[0] * d[0] + d[1] * d[1];
        if r2 <= radius * radius && best.is_none_or(|(b, _)| r2 < b) {
            best = Some((r2, d));
        }
    }
    best.map(|(_, d)| d)
}

impl Flight {
    /// This interval's flight of every cell: away from the nearest working agent within
    /// `wariness` of its centre, as `Targets::advance` moves a target there.
    fn aim(&mut self, positions: &[[f64; 2]], working: &[bool]) {
        for ((c, v), flees) in self.centres.iter().zip(&mut self.velocity).zip(&mut self.flees) {
            (*v, *flees) = match nearest(*c, positions, working, self.wariness) {
                Some([dx, dy]) => {
                    let r = libm::hypot(dx, dy).max(1e-9);
                    let k = self.cells_per_interval / r;
                    ([k * dx, k * dy], true)
                }
                None => ([0.0; 2], false),
            };
        }
    }
}

impl TargetBelief {
    fn new(cfg: &Config, grid: &CoverageGrid) -> Self {
        let t = &cfg.targets;
        let n = grid.cells_x * grid.cells_y;
        let open: Vec<bool> = (0..n).map(|i| grid.is_coverable(i)).collect();
        let prior: Vec<f64> = (0..n)
            .map(|i| {
                let a = grid.cell_area(i);
                match t.prior {
                    TargetPrior::Uniform => a,
                    TargetPrior::Gaussian => {
                        let c = grid.centre_of(i);
                        let d2 = (c[0] - t.center[0]).powi(2) + (c[1] - t.center[1]).powi(2);
                        a * libm::exp(-d2 / (2.0 * t.sigma * t.sigma))
                    }
                }
            })
            .collect();
        let total: f64 = prior.iter().sum();
        // A prior so narrow no cell holds any of it: the centre's cell takes it all.
        let prior = if total > 0.0 {
            prior.iter().map(|p| p / total).collect()
        } else {
            let mut p = vec![0.0; n];
            p[grid.index_at(t.center)] = 1.0;
            p
        };
        let (dt, cell) = (cfg.episode.control_interval, grid.cell());
        // A persistent walk's variance per axis grows by speed² · leg · dt; the scheme's
        // by 2·D cells² per step.
        let variance = t.speed * t.speed * LEG_SECONDS * dt;
        let diffusion = match t.motion {
            TargetMotion::Static => 0.0,
            _ => variance / (2.0 * cell * cell),
        };
        let drift = match t.motion {
            TargetMotion::Drift => [t.drift[0] * dt / cell, t.drift[1] * dt / cell],
            _ => [0.0, 0.0],
        };
        let max = prior.iter().copied().fold(0.0, f64::max);
        let flight = (t.predict_flight && t.motion == TargetMotion::Evasive).then(|| Flight {
            centres: (0..n).map(|i| grid.centre_of(i)).collect(),
            wariness: t.wariness,
            cells_per_interval: t.speed * dt / cell,
            velocity: vec![[0.0; 2]; n],
            flees: vec![false; n],
        });
        Self {
            p: prior.clone(),
            total: 1.0,
            max,
            cells: (grid.cells_x, grid.cells_y),
            open,
            prior,
            diffusion,
            drift,
            scratch: vec![0.0; n],
            flight,
        }
    }

    #[inline]
    fn scale(&mut self, i: usize, by: f64) {
        let before = self.p[i];
        self.p[i] *= by;
        self.total -= before - self.p[i];
    }

    /// The probability that an undetected target is in cell `i`.
    pub fn probability(&self, i: usize) -> f64 {
        self.p[i] / self.total
    }

    /// The largest cell probability (at the last control interval).
    pub fn max_probability(&self) -> f64 {
        self.max
    }

    /// Every cell's probability (x-major, as the coverage grid).
    pub fn probabilities(&self) -> Vec<f64> {
        self.p.iter().map(|p| p / self.total).collect()
    }

    /// Takes in `other`'s negative information: cell by cell the smaller probability,
    /// renormalised (commutative and idempotent).
    fn merge_in(&mut self, other: &TargetBelief) {
        let (mine, theirs) = (self.total, other.total);
        for (p, q) in self.p.iter_mut().zip(&other.p) {
            *p = (*p / mine).min(q / theirs);
        }
        self.total = self.p.iter().sum();
        if self.total.is_nan() || self.total <= 1e-300 {
            self.p.copy_from_slice(&self.prior);
            self.total = 1.0;
        }
        self.max = self.p.iter().copied().fold(0.0, f64::max) / self.total;
    }

    /// One control interval of the motion model (the agents at `positions`, those
    /// `working` fled), then renormalisation.
    fn predict(&mut self, positions: &[[f64; 2]], working: &[bool]) {
        let total: f64 = self.p.iter().sum();
        if total > 1e-300 {
            self.p.iter_mut().for_each(|p| *p /= total);
        } else {
            // Everything was searched with a sure sensor: start again from the prior.
            self.p.copy_from_slice(&self.prior);
        }
        let mut flight = self.flight.take();
        if let Some(f) = &mut flight {
            f.aim(positions, working);
        }
        if self.diffusion > 0.0 {
            let steps = substeps(self.diffusion);
            let share = self.diffusion / steps;
            for _ in 0..steps as usize {
                match &flight {
                    None => self.flow(|_, _, _| share, true),
                    // A fleeing target does not wander.
                    Some(f) => self.flow(|i, _, _| if f.flees[i] { 0.0 } else { share }, true),
                }
            }
        }
        if let Some(f) = &flight {
            let fastest = f.velocity.iter().fold(0.0_f64, |m, v| m.max(v[0].abs()).max(v[1].abs()));
            if fastest > 0.0 {
                let steps = substeps(fastest);
                for _ in 0..steps as usize {
                    self.flow(|i, ax, sign| sign * f.velocity[i][ax] / steps, false);
                }
            }
        }
        self.flight = flight;
        let [dx, dy] = self.drift;
        if dx != 0.0 || dy != 0.0 {
            let steps = substeps(dx.abs().max(dy.abs()));
            for _ in 0..steps as usize {
                self.flow(|_, ax, sign| if ax == 0 { sign * dx } else { sign * dy } / steps, false);
            }
        }
        self.total = self.p.iter().sum();
        self.max = self.p.iter().copied().fold(0.0, f64::max) / self.total;
    }

    /// Moves mass between open side neighbours: from cell `i`, `share(i, axis, ±1)` of it
    /// to the neighbour in that direction (a negative share moves none: upwind drift), or
    /// with `both`, `share(i, axis, 1)` to each side (diffusion). A blocked or outside
    /// neighbour takes nothing: the mass stays, as a target stays when it meets a wall.
    fn flow(&mut self, share: impl Fn(usize, usize, f64) -> f64, both: bool) {
        let (nx, ny) = self.cells;
        let out = &mut self.scratch;
        out.copy_from_slice(&self.p);
        for ix in 0..nx {
            for iy in 0..ny {
                let i = ix * ny + iy;
                let m = self.p[i];
                if m == 0.0 {
                    continue;
                }
                let sides = [
                    (0, 1.0, (ix + 1 < nx).then(|| i + ny)),
                    (0, -1.0, (ix > 0).then(|| i - ny)),
                    (1, 1.0, (iy + 1 < ny).then(|| i + 1)),
                    (1, -1.0, (iy > 0).then(|| i - 1)),
                ];
                for (axis, sign, j) in sides {
                    let s = if both { share(i, axis, 1.0) } else { share(i, axis, sign) };
                    if let (Some(j), true) = (j, s > 0.0) {
                        if self.open[j] {
                            out[i] -= s * m;
                            out[j] += s * m;
                        }
                    }
                }
            }
        }
        std::mem::swap(&mut self.p, &mut self.scratch);
    }
}

impl Belief for TargetBelief {
    fn merge_from(&mut self, other: &Self) {
        self.merge_in(other);
    }

    /// An f32 per cell.
    fn message_bytes(&self) -> u64 {
        4 * self.p.len() as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::CommsMode;
    use crate::shared::Exchanged;

    /// Episode `seed`'s targets and the team's belief of them, stepped as a run steps them.
    struct Searched {
        truth: Targets,
        beliefs: TargetBeliefs,
    }

    impl Searched {
        fn new(cfg: &Config, grid: &CoverageGrid, seed: u64) -> Self {
            let truth = Targets::new(cfg, grid, seed).unwrap().unwrap();
            Self { truth, beliefs: TargetBeliefs::of_targets(cfg, grid) }
        }

        fn sense(&mut self, grid: &CoverageGrid, at: &[[f64; 2]], working: &[bool], t: f64) {
            self.truth.sense(grid, at, working, t);
            self.beliefs.sense(grid, at, working, self.truth.miss_per_step());
        }

        fn advance(&mut self, grid: &CoverageGrid, at: &[[f64; 2]], working: &[bool]) {
            self.truth.advance(grid, at, working);
            self.beliefs.advance(at, working);
        }
    }

    fn config(motion: TargetMotion) -> Config {
        let mut cfg = Config::default();
        cfg.targets.count = 3;
        cfg.targets.motion = motion;
        cfg
    }

    #[test]
    fn no_targets_by_default() {
        let cfg = Config::default();
        assert!(Targets::new(&cfg, &CoverageGrid::new(&cfg), 1).unwrap().is_none());
    }

    #[test]
    fn the_belief_is_a_distribution_that_drops_where_agents_look() {
        let cfg = config(TargetMotion::RandomWalk);
        let grid = CoverageGrid::new(&cfg);
        let mut targets = Searched::new(&cfg, &grid, 4);
        let at = [[3.5, 3.5]];
        let before = targets.beliefs.team().probability(3 * 20 + 3);
        assert!((before - 1.0 / 400.0).abs() < 1e-12);
        for step in 0..60 {
            targets.sense(&grid, &at, &[true], step as f64 / 60.0);
        }
        targets.advance(&grid, &at, &[true]);
        let p = targets.beliefs.team().probabilities();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let looked = p[3 * 20 + 3];
        assert!(looked < 0.2 * before, "{looked}");
        assert!(p[10 * 20 + 10] > before, "elsewhere it grows");
        assert!(p.iter().all(|&v| v >= 0.0));
    }

    #[test]
    fn with_local_comms_each_agent_learns_from_its_own_look_and_from_messages() {
        let mut cfg = config(TargetMotion::Static);
        cfg.comms.mode = CommsMode::Local;
        let grid = CoverageGrid::new(&cfg);
        let mut targets = Searched::new(&cfg, &grid, 4);
        let mut at = vec![[15.5, 15.5]; 5];
        at[0] = [3.5, 3.5];
        for step in 0..60 {
            targets.sense(&grid, &at, &[true, true, false, false, false], step as f64 / 60.0);
        }
        targets.advance(&grid, &at, &[true; 5]);
        let looked = 3 * 20 + 3;
        let b = &targets.beliefs;
        assert!(b.of(Some(0)).probability(looked) < 0.2 / 400.0);
        assert!(b.of(Some(1)).probability(looked) > 1.0 / 400.0, "agent 1 did not look there");
        assert!(b.of(None).probability(looked) < 0.2 / 400.0, "the team saw it all");
        assert_eq!(targets.beliefs.message_bytes(), 4 * 400);
        // Agent 0 tells agent 1: now both know.
        targets.beliefs.exchange(&[(0, 1)]);
        let b = &targets.beliefs;
        assert!(b.of(Some(1)).probability(looked) < 0.2 / 400.0);
        let p = b.of(Some(1)).probabilities();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(b.of(Some(2)).probability(looked) > 0.99 / 400.0, "agent 2 heard nothing");
    }

    #[test]
    fn a_drift_carries_the_belief_and_walls_keep_it() {
        let mut cfg = config(TargetMotion::Drift);
        (cfg.targets.drift, cfg.targets.speed) = ([1.0, 0.0], 0.0);
        let grid = CoverageGrid::new(&cfg);
        let mut targets = Searched::new(&cfg, &grid, 4);
        for _ in 0..300 {
            targets.advance(&grid, &[], &[]);
        }
        let p = targets.beliefs.team().probabilities();
        let right: f64 = p[19 * 20..].iter().sum();
        assert!(right > 0.9, "after 30 s at 1 m/s the mass lies on the right wall: {right}");
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        for q in targets.truth.positions() {
            assert!(q[0] > 18.0 && q[0] < 20.0, "{q:?}");
        }
    }

    #[test]
    fn a_sure_sensor_finds_a_target_it_flies_over() {
        let mut cfg = config(TargetMotion::Static);
        cfg.targets.detect_probability = 1.0;
        let grid = CoverageGrid::new(&cfg);
        let mut targets = Searched::new(&cfg, &grid, 9);
        let on = targets.truth.positions()[1];
        targets.sense(&grid, &[on], &[true], 0.5);
        let times = targets.truth.detection_times();
        assert_eq!(times[1], 0.5);
        // A failed agent sees nothing.
        let other = targets.truth.positions()[0];
        targets.sense(&grid, &[other], &[false], 0.6);
        assert!(targets.truth.detection_times()[0].is_nan());
        assert!(!targets.truth.all_found());
    }

    #[test]
    fn an_evasive_target_flees_the_nearest_agent() {
        let mut cfg = config(TargetMotion::Evasive);
        (cfg.targets.count, cfg.targets.speed) = (1, 0.5);
        let grid = CoverageGrid::new(&cfg);
        let mut targets = Searched::new(&cfg, &grid, 2);
        targets.truth.positions[0] = [10.0, 10.0];
        targets.advance(&grid, &[[9.0, 10.0], [1.0, 1.0]], &[true, true]);
        assert!((targets.truth.positions()[0][0] - 10.05).abs() < 1e-12);
        assert_eq!(targets.truth.positions()[0][1], 10.0);
    }

    #[test]
    fn a_predicted_flight_empties_the_cells_near_an_agent_and_fills_those_beyond() {
        let mut cfg = config(TargetMotion::Evasive);
        (cfg.targets.speed, cfg.targets.wariness) = (0.5, 3.0);
        let grid = CoverageGrid::new(&cfg);
        let at = [[10.0, 10.0]];
        let mass = |predict_flight: bool| {
            let mut cfg = cfg.clone();
            cfg.targets.predict_flight = predict_flight;
            let mut targets = Searched::new(&cfg, &grid, 4);
            for _ in 0..40 {
                targets.advance(&grid, &at, &[true]);
            }
            let p = targets.beliefs.team().probabilities();
            assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert!(p.iter().all(|&v| v >= 0.0));
            let within = |r: f64| -> f64 {
                (0..p.len())
                    .filter(|&i| {
                        libm::hypot(grid.centre_of(i)[0] - 10.0, grid.centre_of(i)[1] - 10.0) < r
                    })
                    .map(|i| p[i])
                    .sum()
            };
            (within(2.0), within(4.0) - within(3.0))
        };
        let (walk_near, walk_ring) = mass(false);
        let (flight_near, flight_ring) = mass(true);
        // A walk keeps the uniform prior; a flight (4 s at 0.5 m/s) all but clears 2 m round the
        // agent and piles up just past the wariness.
        assert!((walk_near - 12.0 / 400.0).abs() < 1e-9, "{walk_near}");
        assert!(flight_near < 0.2 * walk_near, "{flight_near}");
        assert!(flight_ring > 1.5 * walk_ring, "{flight_ring} against {walk_ring}");
        // A failed agent scares nothing.
        let mut cfg = cfg.clone();
        cfg.targets.predict_flight = true;
        let mut targets = Searched::new(&cfg, &grid, 4);
        targets.advance(&grid, &at, &[false]);
        assert!((targets.beliefs.team().probability(10 * 20 + 10) - 1.0 / 400.0).abs() < 1e-12);
    }

    #[test]
    fn a_gaussian_prior_starts_them_near_its_centre() {
        let mut cfg = config(TargetMotion::Static);
        cfg.targets.count = 200;
        (cfg.targets.prior, cfg.targets.center, cfg.targets.sigma) =
            (TargetPrior::Gaussian, [5.0, 15.0], 1.0);
        let grid = CoverageGrid::new(&cfg);
        let targets = Searched::new(&cfg, &grid, 3);
        let near = targets
            .truth
            .positions()
            .iter()
            .filter(|p| libm::hypot(p[0] - 5.0, p[1] - 15.0) < 3.0)
            .count();
        assert!(near > 190, "{near}");
        let centre = targets.beliefs.team().probability(5 * 20 + 15);
        assert!(centre > 0.1 && (centre - targets.beliefs.team().max_probability()).abs() < 1e-15);
    }
}
