//! What every episode of one config shares: the validated config, the generator layout,
//! the empty coverage grid, step counts, which cells each generator's inputs read, and the
//! per-seed draws (start positions, failures) that every controller sees alike.

use rand::seq::index::sample;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::Config;
use crate::coverage::CoverageGrid;
use crate::error::{Error, Result};
use crate::field::Generators;
use crate::policy::Policy;

/// Independent random streams of one episode, so that, say, a change in the agent count
/// leaves the initial field weights of a seed untouched.
pub(crate) const STREAM_WEIGHTS: u64 = 0;
pub(crate) const STREAM_STARTS: u64 = 1;
pub(crate) const STREAM_NOISE: u64 = 2;
pub(crate) const STREAM_CONTROLLER: u64 = 3;
pub(crate) const STREAM_FAILURES: u64 = 4;

/// Start positions keep at least this far from walls and obstacles (SPEC section 1), metres.
const START_CLEARANCE: f64 = 1.0;
const START_ATTEMPTS: usize = 100_000;

pub(crate) fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    rng
}

/// Number of whole physics steps in `seconds`, at least one.
pub(crate) fn whole_steps(seconds: f64, dt: f64) -> usize {
    ((seconds / dt).round() as usize).max(1)
}

/// A validated config with everything that does not change between episodes precomputed.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub config: Config,
    pub(crate) generators: Generators,
    pub(crate) grid: CoverageGrid,
    pub(crate) steps: usize,
    pub(crate) steps_per_control: usize,
    pub(crate) steps_per_update: usize,
    /// Per interior generator: the coverable cells of its own square (`covered`,
    /// `time_since_visit`), flat, with offsets.
    pub(crate) own_cells: CellLists,
    /// Per interior generator: the coverable cells within `policy.neighbourhood`.
    pub(crate) nearby_cells: CellLists,
}

/// One list of cell indices per generator, stored flat: list `i` is
/// `cells[offsets[i]..offsets[i + 1]]`.
#[derive(Clone, Debug, Default)]
pub(crate) struct CellLists {
    offsets: Vec<usize>,
    cells: Vec<usize>,
}

impl CellLists {
    fn build(count: usize, mut cells_of: impl FnMut(usize) -> Vec<usize>) -> Self {
        let mut lists = Self { offsets: vec![0], cells: Vec::new() };
        for i in 0..count {
            lists.cells.extend(cells_of(i));
            lists.offsets.push(lists.cells.len());
        }
        lists
    }

    pub(crate) fn of(&self, i: usize) -> &[usize] {
        &self.cells[self.offsets[i]..self.offsets[i + 1]]
    }
}

/// When each agent fails: `None` for the agents that work to the end.
pub type FailureTimes = Vec<Option<f64>>;

impl Scenario {
    pub fn new(config: Config) -> Result<Self> {
        config.validate()?;
        let dt = config.episode.physics_dt;
        let generators = Generators::layout(&config);
        let grid = CoverageGrid::new(&config);
        let uses = |name| config.policy.inputs.contains(&name);
        use crate::config::PolicyInput::{Covered, TimeSinceVisit, UncoveredNearby};
        let field_kind =
            matches!(config.controller.kind, crate::config::ControllerKind::CoverageField);
        let half = config.field.generator_spacing / 2.0;
        let at = |i: usize| [generators.xs[i], generators.ys[i]];
        let own_cells = if uses(Covered) || uses(TimeSinceVisit) || field_kind {
            CellLists::build(generators.interior, |i| {
                let [x, y] = at(i);
                grid.coverable_cells_where(|c| {
                    (c[0] - x).abs() <= half + 1e-9 && (c[1] - y).abs() <= half + 1e-9
                })
            })
        } else {
            CellLists::default()
        };
        let r = config.policy.neighbourhood;
        let nearby_cells = if uses(UncoveredNearby) {
            CellLists::build(generators.interior, |i| {
                let [x, y] = at(i);
                grid.coverable_cells_where(|c| (c[0] - x).powi(2) + (c[1] - y).powi(2) <= r * r)
            })
        } else {
            CellLists::default()
        };
        Ok(Self {
            generators,
            grid,
            steps: whole_steps(config.episode.duration, dt),
            steps_per_control: whole_steps(config.episode.control_interval, dt),
            steps_per_update: whole_steps(config.policy.field_update_interval, dt),
            own_cells,
            nearby_cells,
            config,
        })
    }

    /// The policy network of `genome` for this config.
    pub fn policy(&self, genome: &[f64]) -> Result<Policy> {
        let p = &self.config.policy;
        Policy::from_genome(p.inputs.len(), &p.hidden, genome)
    }

    /// Interior generator positions, (x, y) per generator.
    pub fn generator_positions(&self) -> Vec<[f64; 2]> {
        let g = &self.generators;
        (0..g.interior).map(|i| [g.xs[i], g.ys[i]]).collect()
    }

    /// Physics steps in one episode.
    pub fn steps(&self) -> usize {
        self.steps
    }

    pub fn cells(&self) -> (usize, usize) {
        (self.grid.cells_x, self.grid.cells_y)
    }

    pub fn coverable_mask(&self) -> Vec<bool> {
        self.grid.coverable_mask()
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
    pub(crate) fn lasting(duration: f64) -> Self {
        let mut cfg = Config::default();
        cfg.episode.duration = duration;
        Self::new(cfg).unwrap()
    }
}
