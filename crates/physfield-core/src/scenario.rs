//! What every episode of one config shares: the validated config, the generator layout,
//! step counts and the fixed map; and the per-seed draws (map, start positions, failures)
//! that every controller sees alike.

use rand::seq::index::sample;
use rand::Rng;

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, OnceLock};

use crate::config::{Config, FieldDistance, FieldSolver, Obstacle, ValidConfig};
use crate::drawing::draw_obstacles;
use crate::energy::Energy;
use crate::error::{Error, Result};
use crate::field::{Generators, SplitPlan};
use crate::map::Map;
use crate::policy::Policy;
use crate::streams::{stream, STREAM_FAILURES, STREAM_STARTS};

/// Start positions keep at least this far from walls and obstacles (docs/model.md), metres.
const START_CLEARANCE: f64 = 1.0;
const START_ATTEMPTS: usize = 100_000;

/// Number of whole physics steps in `seconds`, at least one.
pub(crate) fn whole_steps(seconds: f64, dt: f64) -> usize {
    ((seconds / dt).round() as usize).max(1)
}

/// A validated config with everything that does not change between episodes precomputed.
#[derive(Debug)]
pub struct Scenario {
    pub config: Config,
    pub(crate) generators: Generators,
    pub(crate) steps: usize,
    pub(crate) steps_per_control: usize,
    pub(crate) steps_per_update: usize,
    /// Physics steps between exchanges of beliefs (`comms.mode = "local"`).
    pub(crate) steps_per_exchange: usize,
    /// The map of the fixed obstacles alone: every episode's, unless the config draws
    /// random obstacles, when each episode has its own.
    pub(crate) fixed_map: Arc<Map>,
    /// The split solver's lattice and far kernel, when `field.solver = "split"`.
    pub(crate) split: Option<SplitPlan>,
    /// The maps drawn last, by seed (for a config that draws maps): the episodes of one
    /// generation share their seeds, so each map, and its path field, is built once for
    /// all of them. Each slot is filled by whoever asks first; the others wait for it.
    recent_maps: Mutex<VecDeque<(u64, MapSlot)>>,
}

/// A map being drawn or drawn, shared by the episodes of its seed.
type MapSlot = Arc<OnceLock<Result<Arc<Map>>>>;

/// How many drawn maps a scenario keeps (a generation's seeds, with room to spare).
const RECENT_MAPS: usize = 8;

/// When each agent fails: `None` for the agents that work to the end.
pub type FailureTimes = Vec<Option<f64>>;

impl Scenario {
    /// Validates `config` and builds what its episodes share, once: runs hold it by `Arc`.
    pub fn new(config: Config) -> Result<Arc<Self>> {
        Self::checked(ValidConfig::new(config)?)
    }

    /// [`Scenario::from_valid`], refusing what only the map shows is wrong: batteries that
    /// cannot reach its far side and come back, or a base in an obstacle (a drawn map is
    /// checked as each is drawn).
    pub fn checked(config: ValidConfig) -> Result<Arc<Self>> {
        let scn = Self::from_valid(config);
        if !scn.config.draws_maps() {
            Energy::new(&scn.config, (&scn.fixed_map.grid, &scn.fixed_map.obstacles), 0)?;
        }
        Ok(scn)
    }

    /// [`Scenario::new`] of a config already validated.
    pub fn from_valid(config: ValidConfig) -> Arc<Self> {
        let config = config.into_inner();
        let dt = config.episode.physics_dt;
        let generators = Generators::layout(&config);
        let fixed_map = Arc::new(Map::new(&config, &generators, config.area.obstacles.clone()));
        let split = (config.field.solver == FieldSolver::Split)
            .then(|| SplitPlan::new(&config, &generators));
        Arc::new(Self {
            split,
            generators,
            steps: whole_steps(config.episode.duration, dt),
            steps_per_control: whole_steps(config.episode.control_interval, dt),
            steps_per_update: whole_steps(config.policy.field_update_interval, dt),
            steps_per_exchange: whole_steps(config.comms.interval, dt),
            fixed_map,
            config,
            recent_maps: Mutex::new(VecDeque::with_capacity(RECENT_MAPS + 1)),
        })
    }

    /// The map of episode `seed`: the shared one, or the one drawn from the seed (kept
    /// for the next episodes of that seed while it is among the last `RECENT_MAPS`).
    pub fn map(&self, seed: u64) -> Result<Arc<Map>> {
        if !self.config.draws_maps() {
            return Ok(Arc::clone(&self.fixed_map));
        }
        let slot = {
            let mut recent = self.recent_maps.lock().unwrap_or_else(|e| e.into_inner());
            match recent.iter().find(|(s, _)| *s == seed) {
                Some((_, slot)) => Arc::clone(slot),
                None => {
                    let slot = MapSlot::default();
                    recent.push_back((seed, Arc::clone(&slot)));
                    if recent.len() > RECENT_MAPS {
                        recent.pop_front();
                    }
                    slot
                }
            }
        };
        slot.get_or_init(|| {
            let obstacles = draw_obstacles(&self.config, seed)?;
            Ok(Arc::new(Map::new(&self.config, &self.generators, obstacles)))
        })
        .clone()
    }

    /// The policy network of `genome` for this config.
    pub fn policy(&self, genome: &[f64]) -> Result<Policy> {
        Policy::for_config(&self.config, genome)
    }

    /// F at each of `agents` of this config's generators with the interior `weights`
    /// (the border ring at its fixed weight), by the config's solver; with path distance,
    /// on the map of the fixed obstacles.
    pub fn field_force(&self, agents: &[[f64; 2]], weights: &[f64]) -> Result<Vec<[f64; 2]>> {
        let mut g = self.generators.clone();
        if weights.len() != g.interior {
            return Err(Error::input(
                "weights",
                format!(
                    "has {} values but there are {} interior generators",
                    weights.len(),
                    g.interior
                ),
            ));
        }
        crate::error::check_finite("weights", weights)?;
        crate::error::check_finite("agents", agents.as_flattened())?;
        g.interior_weights_mut().copy_from_slice(weights);
        let k = self.config.field.k;
        if self.config.field.distance == FieldDistance::Path {
            if self.config.draws_maps() {
                return Err(Error::input(
                    "config",
                    "draws a map per seed: its path distances belong to an episode's map",
                ));
            }
            let paths = self.fixed_map.paths(&self.generators).expect("built for path distance");
            let mut scratch = Default::default();
            return Ok(agents.iter().map(|&p| paths.force(p, &g, k, &mut scratch)).collect());
        }
        Ok(match &self.split {
            None => agents.iter().map(|&p| g.force(p, k)).collect(),
            Some(plan) => {
                let field = plan.field(&g);
                agents.iter().map(|&p| plan.force(&field, &g, p)).collect()
            }
        })
    }

    /// Every generator: the interior grid, the border ring, the polygon rings.
    pub fn generators(&self) -> &Generators {
        &self.generators
    }

    /// Interior generator positions, (x, y) per generator.
    pub fn generator_positions(&self) -> Vec<[f64; 2]> {
        let g = &self.generators;
        (0..g.interior).map(|i| [g.xs[i], g.ys[i]]).collect()
    }

    /// Interior generators: the weights one field decision sets.
    pub fn interior_generators(&self) -> usize {
        self.generators.interior
    }

    /// Physics steps in one episode.
    pub fn steps(&self) -> usize {
        self.steps
    }

    pub fn cells(&self) -> (usize, usize) {
        (self.fixed_map.grid.cells_x, self.fixed_map.grid.cells_y)
    }

    /// Which agents fail for `seed`, and when: `agents.failures` agents drawn without
    /// replacement, each at a uniform time in `agents.failure_window`, from the seed's own
    /// failure stream (so the other streams, and the paper's presets, are untouched).
    pub fn failure_times(&self, seed: u64) -> FailureTimes {
        let a = &self.config.agents;
        let mut times = vec![None; a.count];
        if a.failures == 0 {
            return times;
        }
        let mut rng = stream(seed, STREAM_FAILURES);
        let [t0, t1] = a.failure_window;
        for agent in sample(&mut rng, a.count, a.failures).into_vec() {
            times[agent] = Some(if t1 > t0 { rng.random_range(t0..=t1) } else { t0 });
        }
        times
    }

    /// Start positions for `seed` on its map's `obstacles`: the config's own, else
    /// uniformly random, non-overlapping, at least 1 m (or one radius, if larger) from
    /// walls and obstacles.
    pub fn start_positions(&self, seed: u64, obstacles: &[Obstacle]) -> Result<Vec<[f64; 2]>> {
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
        // Clear of the moving obstacles where they start, too.
        let moving: Vec<Obstacle> =
            cfg.area.moving_obstacles.iter().map(|m| m.shape(0.0)).collect();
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
            let clear_of_obstacles =
                obstacles.iter().chain(&moving).all(|o| o.distance(p) >= margin);
            let apart = starts.iter().all(|q| libm::hypot(p[0] - q[0], p[1] - q[1]) >= 2.0 * r);
            if clear_of_obstacles && apart {
                starts.push(p);
            }
        }
        Ok(starts)
    }
}

#[cfg(test)]
impl Scenario {
    /// The default config's scenario with episodes of `duration` seconds (unit tests).
    pub(crate) fn lasting(duration: f64) -> Arc<Self> {
        let mut cfg = Config::default();
        cfg.episode.duration = duration;
        Self::new(cfg).unwrap()
    }
}
