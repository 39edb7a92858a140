//! One episode: random generator weights and start positions, the policy reshaping the
//! field every `field_update_interval`, agents following it through Rapier, coverage
//! updated after every physics step.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::agents::{Contacts, Swarm};
use crate::config::Config;
use crate::controllers::{self, Controller, ControllerStats};
use crate::coverage::CoverageGrid;
use crate::error::{Error, Result};
use crate::field::Generators;
use crate::policy::Policy;

/// Independent random streams of one episode, so that, say, a change in the agent count
/// leaves the initial field weights of a seed untouched.
pub(crate) const STREAM_WEIGHTS: u64 = 0;
const STREAM_STARTS: u64 = 1;
const STREAM_NOISE: u64 = 2;
pub(crate) const STREAM_CONTROLLER: u64 = 3;

/// Start positions keep at least this far from walls and obstacles (SPEC section 1), metres.
const START_CLEARANCE: f64 = 1.0;
const START_ATTEMPTS: usize = 100_000;

pub(crate) fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    rng
}

/// A validated config with everything that does not change between episodes precomputed.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub config: Config,
    pub(crate) generators: Generators,
    grid: CoverageGrid,
    steps: usize,
    steps_per_control: usize,
    pub(crate) steps_per_update: usize,
}

/// Number of whole physics steps in `seconds`, at least one.
pub(crate) fn whole_steps(seconds: f64, dt: f64) -> usize {
    ((seconds / dt).round() as usize).max(1)
}

impl Scenario {
    pub fn new(config: Config) -> Result<Self> {
        config.validate()?;
        let dt = config.episode.physics_dt;
        Ok(Self {
            generators: Generators::layout(&config),
            grid: CoverageGrid::new(&config),
            steps: whole_steps(config.episode.duration, dt),
            steps_per_control: whole_steps(config.episode.control_interval, dt),
            steps_per_update: whole_steps(config.policy.field_update_interval, dt),
            config,
        })
    }

    /// The policy network of `genome` for this config.
    pub fn policy(&self, genome: &[f64]) -> Result<Policy> {
        Policy::from_genome(&self.config.policy.hidden, genome)
    }

    /// Interior generator positions, (x, y) per generator.
    pub fn generator_positions(&self) -> Vec<[f64; 2]> {
        let g = &self.generators;
        (0..g.interior).map(|i| [g.xs[i], g.ys[i]]).collect()
    }

    pub fn cells(&self) -> (usize, usize) {
        (self.grid.cells_x, self.grid.cells_y)
    }

    pub fn coverable_mask(&self) -> Vec<bool> {
        self.grid.coverable_mask()
    }

    /// Start positions for `seed`: the config's own, else uniformly random, non-overlapping,
    /// at least 1 m (or one radius, if larger) from walls and obstacles.
    pub fn start_positions(&self, seed: u64) -> Result<Vec<[f64; 2]>> {
        let cfg = &self.config;
        if let Some(starts) = &cfg.agents.start_positions {
            return Ok(starts.clone());
        }
        let r = cfg.agents.radius;
        let margin = START_CLEARANCE.max(r);
        let (w, h) = (cfg.area.width, cfg.area.height);
        if w <= 2.0 * margin || h <= 2.0 * margin {
            return Err(Error::config(
                "area",
                format!("too small to keep agents {margin} m from the walls"),
            ));
        }
        let mut rng = stream(seed, STREAM_STARTS);
        let mut starts: Vec<[f64; 2]> = Vec::with_capacity(cfg.agents.count);
        let mut attempts = 0;
        while starts.len() < cfg.agents.count {
            attempts += 1;
            if attempts > START_ATTEMPTS {
                return Err(Error::config(
                    "agents.count",
                    format!("cannot place {} agents apart inside the free area", cfg.agents.count),
                ));
            }
            let p = [rng.random_range(margin..w - margin), rng.random_range(margin..h - margin)];
            let clear_of_obstacles = cfg.area.obstacles.iter().all(|o| o.distance(p) >= margin);
            let apart = starts.iter().all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= 2.0 * r);
            if clear_of_obstacles && apart {
                starts.push(p);
            }
        }
        Ok(starts)
    }
}

/// What `record = true` keeps: samples every control interval, and every field update.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    /// Sample times, s (T).
    pub times: Vec<f64>,
    /// Covered m² at each sample (T).
    pub coverage_curve: Vec<f64>,
    /// Agent positions at each sample, T × agents × 2, flat.
    pub trajectory: Vec<f64>,
    /// Time of each row of `field_weights`: the initial random field, then every update.
    pub field_times: Vec<f64>,
    /// Interior generator weights, rows × generators, flat.
    pub field_weights: Vec<f64>,
}

/// The outcome of one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeResult {
    pub coverage_m2: f64,
    pub coverage_fraction: f64,
    pub contacts: Contacts,
    pub controller: ControllerStats,
    /// Total path length of all agents, metres.
    pub distance_flown: f64,
    /// Cells x-major (`ix * cells_y + iy`).
    pub visits: Vec<u32>,
    pub recording: Option<Recording>,
}

/// Mutable state of a running episode, kept together so the loop reads like the model.
struct Run<'a> {
    controller: Box<dyn Controller + 'a>,
    swarm: Swarm,
    grid: CoverageGrid,
    noise: ChaCha8Rng,
    positions: Vec<[f64; 2]>,
    previous: Vec<[f64; 2]>,
    commands: Vec<[f64; 2]>,
    distance_flown: f64,
}

impl Run<'_> {
    fn observe_coverage(&mut self) {
        self.swarm.positions(&mut self.positions);
        for (p, q) in self.positions.iter().zip(&self.previous) {
            self.grid.observe(*p, Some(*q));
            let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
            self.distance_flown += (dx * dx + dy * dy).sqrt();
        }
        self.previous.copy_from_slice(&self.positions);
    }
}

impl Recording {
    fn sample(&mut self, t: f64, run: &Run) {
        self.times.push(t);
        self.coverage_curve.push(run.grid.covered_m2());
        self.trajectory.extend(run.positions.iter().flatten());
    }

    fn field(&mut self, t: f64, run: &Run) {
        if let Some(weights) = run.controller.field_weights() {
            self.field_times.push(t);
            self.field_weights.extend_from_slice(weights);
        }
    }
}

/// Runs one episode with the config's controller. For `physfield`, `policy = None` is the
/// static field: the random initial weights stay. With `record = false` nothing is
/// allocated after setup.
pub fn run_episode(
    scn: &Scenario,
    policy: Option<&Policy>,
    seed: u64,
    record: bool,
) -> Result<EpisodeResult> {
    let cfg = &scn.config;
    let starts = scn.start_positions(seed)?;
    let mut run = Run {
        controller: controllers::build(scn, policy, seed, &starts),
        swarm: Swarm::new(cfg, &starts),
        grid: scn.grid.clone(),
        noise: stream(seed, STREAM_NOISE),
        positions: starts.clone(),
        previous: starts.clone(),
        commands: vec![[0.0; 2]; starts.len()],
        distance_flown: 0.0,
    };
    for p in &starts {
        run.grid.observe(*p, None);
    }

    let mut recording = record.then(Recording::default);
    if let Some(rec) = recording.as_mut() {
        rec.sample(0.0, &run);
        rec.field(0.0, &run);
    }
    let dt = cfg.episode.physics_dt;
    for step in 0..scn.steps {
        let t = step as f64 * dt;
        if run.controller.before_step(step, t, &run.positions) {
            if let Some(rec) = recording.as_mut() {
                rec.field(t, &run);
            }
        }
        if step % scn.steps_per_control == 0 {
            run.controller.command(t, &run.positions, &mut run.commands, &mut run.noise);
        }
        run.swarm.step(&run.commands);
        run.observe_coverage();
        let done = step + 1;
        if done % scn.steps_per_control == 0 || done == scn.steps {
            if let Some(rec) = recording.as_mut() {
                rec.sample(done as f64 * dt, &run);
            }
        }
    }

    Ok(EpisodeResult {
        coverage_m2: run.grid.covered_m2(),
        coverage_fraction: run.grid.fraction(),
        contacts: run.swarm.contacts(),
        controller: run.controller.stats(),
        distance_flown: run.distance_flown,
        visits: run.grid.visits().to_vec(),
        recording,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn short(duration: f64) -> Scenario {
        let mut cfg = Config::default();
        cfg.episode.duration = duration;
        Scenario::new(cfg).unwrap()
    }

    #[test]
    fn same_seed_same_episode_other_seed_differs() {
        let scn = short(10.0);
        let a = run_episode(&scn, None, 7, true).unwrap();
        let b = run_episode(&scn, None, 7, true).unwrap();
        let c = run_episode(&scn, None, 8, true).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.recording.unwrap().trajectory, c.recording.unwrap().trajectory);
    }

    #[test]
    fn recording_has_a_sample_per_control_interval() {
        let scn = short(10.0);
        let genome = vec![0.1; 19];
        let policy = scn.policy(&genome).unwrap();
        let ep = run_episode(&scn, Some(&policy), 1, true).unwrap();
        let rec = ep.recording.unwrap();
        assert_eq!(rec.times.len(), 101);
        assert!((rec.times[100] - 10.0).abs() < 1e-9);
        assert_eq!(rec.trajectory.len(), 101 * 5 * 2);
        // Initial random field, then updates at t = 0, 2, 4, 6, 8.
        assert_eq!(rec.field_times, vec![0.0, 0.0, 2.0, 4.0, 6.0, 8.0]);
        assert_eq!(rec.field_weights.len(), 6 * 400);
        assert_eq!(*rec.coverage_curve.last().unwrap(), ep.coverage_m2);
    }

    #[test]
    fn policy_sets_every_weight_within_bounds() {
        let scn = short(2.5);
        let genome: Vec<f64> = (0..19).map(|i| (i as f64 * 0.77).sin() * 3.0).collect();
        let policy = scn.policy(&genome).unwrap();
        let rec = run_episode(&scn, Some(&policy), 3, true).unwrap().recording.unwrap();
        let initial = &rec.field_weights[..400];
        let updated = &rec.field_weights[400..800];
        assert!(updated.iter().all(|w| (-100.0..=100.0).contains(w)));
        assert_ne!(initial, updated);
    }

    #[test]
    fn given_start_positions_are_used() {
        let mut cfg = Config::default();
        cfg.agents.count = 2;
        cfg.agents.start_positions = Some(vec![[3.0, 4.0], [15.0, 16.0]]);
        cfg.episode.duration = 1.0;
        let scn = Scenario::new(cfg).unwrap();
        let rec = run_episode(&scn, None, 0, true).unwrap().recording.unwrap();
        assert_eq!(&rec.trajectory[..4], &[3.0, 4.0, 15.0, 16.0]);
    }

    #[test]
    fn random_starts_are_clear_of_walls_and_each_other() {
        let scn = short(1.0);
        for seed in 0..50 {
            let s = scn.start_positions(seed).unwrap();
            for (i, p) in s.iter().enumerate() {
                assert!(p[0] >= 1.0 && p[0] <= 19.0 && p[1] >= 1.0 && p[1] <= 19.0);
                for q in &s[i + 1..] {
                    assert!((p[0] - q[0]).hypot(p[1] - q[1]) >= 0.5);
                }
            }
        }
    }

    #[test]
    fn impossible_placement_is_an_error() {
        let mut cfg = Config::default();
        cfg.agents.count = 10_000;
        let scn = Scenario::new(cfg).unwrap();
        let err = scn.start_positions(0).unwrap_err();
        assert!(err.to_string().contains("agents.count"), "{err}");
    }
}
