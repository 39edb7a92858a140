//! Frontier coverage, the standard anchor of multi-robot exploration (Yamauchi 1997), with
//! the coordination of Burgard et al. (2005): each agent heads for an uncovered cell by path
//! distance, and a cell near a target a teammate has claimed is worth less to the others.
//!
//! A target is a cell an agent may stand in (its centre keeps the agent's radius and a
//! slack from obstacles) holding an uncovered coverable cell within the sensor radius less
//! the arrival radius (an agent that arrives senses all of them; with the paper's sensor,
//! the cell itself). Agent
//! `i` takes the target `t` with the most `U(t) − β·c(t)/D`: `c` its path length from the
//! agent, `D` the area's diagonal, `β` = `cost_weight`, and `U(t) = 1 − max(0, 1 − r/R)`,
//! `r` the distance to the nearest target a teammate holds and `R` = `claim_radius`. The
//! search is Dijkstra over the coverage grid, stopped once no cell farther can do better;
//! the agent flies its path, shortened where the line between two of its cells is clear.
//! Agents choose in index order. An agent takes a new target when it arrives, when its
//! target's footprint is covered (by anyone, as far as it knows), and when it has gained
//! nothing on its next waypoint for a while. A failed agent's claim lapses.
//!
//! With local comms each agent judges coverage on its own belief, knows a teammate's claim
//! as last heard (claims travel with the beliefs, one hop per exchange, the later one
//! kept), and ignores the claims of teammates it believes failed.
//!
//! On a map sensed in flight (`sensing.obstacles = "sensed"`) the search runs on what is
//! known, unknown cells taken as free: a cell may be a target unless known to be occupied,
//! each newly found obstacle is taken out of the grid as it is seen, and an agent whose
//! path it blocks chooses again at once (a replan). With local comms each agent plans on a
//! grid of its own, from its own map belief.
//!
//! The greedy searcher (`greedy-search`) is the same machine with another worth: a cell's
//! target probability over the belief's largest, `W(t) = p(t)/p_max` (cells under
//! `MIN_WORTH` are no goal), and utility `W(t)·(1 − max(0, 1 − r/R)) − β·c(t)/D`. Its agents
//! also choose again every `replan_interval`, since the belief moves on under them.

use rand_chacha::ChaCha8Rng;

use super::path_finder::{BelievedPaths, PathFinder};
use super::waypoints::{self, arrive, StallWatch, PLAN_SLACK};
use super::{Controller, ControllerStats, View};
use crate::config::{CommsMode, Config};
use crate::coverage::CoverageGrid;
use crate::map::Map;
use crate::paths::BestFirst;
use crate::shared::{merge_one_hop, Delivery};

/// With no target left, seconds before an agent looks again.
const IDLE_SECONDS: f64 = 1.0;
/// A greedy searcher's goal holds at least this share of the belief's largest cell.
const MIN_WORTH: f64 = 1e-3;
/// Bytes a message spends on one claim (id u16, cell u32, time f32).
pub const CLAIM_BYTES: u64 = 10;

/// A target an agent holds, and since when (`cell = NONE`: none).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Claim {
    cell: u32,
    t: f64,
}

const NONE: u32 = u32::MAX;
const NO_CLAIM: Claim = Claim { cell: NONE, t: f64::NEG_INFINITY };

/// Where one agent is going.
#[derive(Clone, Debug, Default)]
struct Plan {
    target: Option<usize>,
    points: Vec<[f64; 2]>,
    next: usize,
    /// The watch on progress toward the next waypoint: stalled, it looks again.
    stall: StallWatch,
    /// With nothing to head for, when to look again.
    idle_until: f64,
}

/// What a cell is worth heading for.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Goal {
    /// Frontier coverage: a cell whose footprint holds an uncovered cell.
    Uncovered,
    /// Greedy search: the target belief's probability there; agents choose again every
    /// `replan` seconds.
    Probable { replan: f64 },
}

pub struct Frontier {
    goal: Goal,
    /// The team's path grid; on a sensed map with local comms, each agent's own.
    paths: BelievedPaths,
    /// On a sensed map, the paths given up for an obstacle found on them.
    replans: u32,
    search: BestFirst,
    plans: Vec<Plan>,
    /// claims[a][j]: the claim agent `a` knows teammate `j` holds (global comms: one row,
    /// the team's); `sent` keeps the senders' rows during an exchange.
    claims: Vec<Vec<Claim>>,
    sent: Vec<Vec<Claim>>,
    local: bool,
    /// Cells (dx, dy) an agent arriving at a cell's centre is sure to sense.
    footprint: Vec<(i64, i64)>,
    cells: (i64, i64),
    max_speed: f64,
    arrival_radius: f64,
    cost_weight: f64,
    claim_radius: f64,
    diagonal: f64,
}

impl Frontier {
    pub fn new(cfg: &Config, map: &Map) -> Self {
        let f = &cfg.controller.frontier;
        let radii = (f.arrival_radius, f.claim_radius);
        Self::with_goal(cfg, map, Goal::Uncovered, f.cost_weight, radii)
    }

    /// The greedy searcher (controller kind `greedy-search`).
    pub fn greedy(cfg: &Config, map: &Map) -> Self {
        let g = &cfg.controller.greedy_search;
        let goal = Goal::Probable { replan: g.replan_interval };
        Self::with_goal(cfg, map, goal, g.cost_weight, (g.arrival_radius, g.claim_radius))
    }

    fn with_goal(
        cfg: &Config,
        map: &Map,
        goal: Goal,
        cost_weight: f64,
        (arrival_radius, claim_radius): (f64, f64),
    ) -> Self {
        let grid = map.grid();
        // On a sensed map nothing is known at first but the walls.
        let known: &[_] = if cfg.senses_obstacles() { &[] } else { &map.obstacles };
        let paths = PathFinder::new(cfg, grid, known, cfg.agents.radius + PLAN_SLACK);
        let n = cfg.agents.count;
        let local = cfg.comms.mode == CommsMode::Local;
        let grids = if local && cfg.senses_obstacles() { n } else { 1 };
        let arrival_radius = waypoints::arrival_radius(cfg, arrival_radius);
        let sure = (cfg.coverage.sensor_radius - arrival_radius).max(0.0);
        let reach = (sure / grid.cell()).ceil() as i64;
        let r2 = sure * sure;
        let footprint = (-reach..=reach)
            .flat_map(|dx| (-reach..=reach).map(move |dy| (dx, dy)))
            .filter(|&(dx, dy)| ((dx * dx + dy * dy) as f64) * grid.cell().powi(2) <= r2)
            .collect();
        Self {
            goal,
            paths: BelievedPaths::new(paths, grids),
            replans: 0,
            search: BestFirst::default(),
            plans: vec![Plan::default(); n],
            claims: vec![vec![NO_CLAIM; n]; if local { n } else { 1 }],
            sent: Vec::new(),
            local,
            footprint,
            cells: (grid.cells_x as i64, grid.cells_y as i64),
            max_speed: cfg.agents.max_speed,
            arrival_radius,
            cost_weight,
            claim_radius,
            diagonal: libm::hypot(cfg.area.width, cfg.area.height),
        }
    }

    /// Whether agent `a` arriving at passable cell `c` would sense an uncovered cell.
    fn is_target(&self, c: usize, a: usize, grid: &CoverageGrid, view: &View) -> bool {
        let (nx, ny) = self.cells;
        let (ix, iy) = (c as i64 / ny, c as i64 % ny);
        // On a sensed map, a cell not known to be occupied may be covered.
        let open = |j: usize| match view.map_belief_of(a) {
            Some(belief) => !belief.is_occupied(j),
            None => grid.is_coverable(j),
        };
        self.footprint.iter().any(|&(dx, dy)| {
            let (x, y) = (ix + dx, iy + dy);
            let j = (x * ny + y) as usize;
            x >= 0 && y >= 0 && x < nx && y < ny && open(j) && grid.visits()[j] == 0
        })
    }

    /// On a sensed map: takes the newly found obstacles out of each grid (the team's, or
    /// each agent's from its own belief), and has every agent whose path one now blocks
    /// choose again.
    fn take_in_new_obstacles(&mut self, view: &View) {
        let own = self.paths.len() > 1;
        for (k, _) in self.paths.take_in(view) {
            let planners = if own { k..k + 1 } else { 0..self.plans.len() };
            for a in planners {
                let (grid, plan) = (self.paths.of(a), &mut self.plans[a]);
                if plan.target.is_none() {
                    continue;
                }
                let mut from = view.positions[a];
                let mut clear = true;
                for &w in &plan.points[plan.next.min(plan.points.len())..] {
                    clear &= grid.is_clear(from, w);
                    from = w;
                }
                if !clear {
                    *plan = Plan::default();
                    self.replans += 1;
                }
            }
        }
    }

    /// What heading for passable cell `c` is worth to agent `a`, in [0, 1] (`None`: not a
    /// goal).
    fn worth(&self, c: usize, a: usize, view: &View, grid: &CoverageGrid) -> Option<f64> {
        match self.goal {
            Goal::Uncovered => self.is_target(c, a, grid, view).then_some(1.0),
            Goal::Probable { .. } => {
                let belief = view.target_belief(Some(a))?;
                let w = belief.probability(c) / belief.max_probability();
                (w >= MIN_WORTH).then_some(w)
            }
        }
    }

    /// The targets agent `a` knows its teammates hold (those it believes working).
    fn held_by_others(&self, a: usize, view: &View) -> Vec<[f64; 2]> {
        let row = &self.claims[if self.local { a } else { 0 }];
        (0..row.len())
            .filter(|&j| j != a && row[j].cell != NONE && view.working[j])
            .filter(|&j| view.beliefs.is_none_or(|b| !b.believes_failed(a, j, view.t)))
            .map(|j| self.paths.of(a).centre(row[j].cell as usize))
            .collect()
    }

    /// A new target for agent `a`, and its path there.
    fn retarget(&mut self, a: usize, view: &View, grid: &CoverageGrid) {
        let p = view.positions[a];
        let others = self.held_by_others(a, view);
        let mut search = std::mem::take(&mut self.search);
        let mut best: Option<(usize, f64)> = None;
        let paths = self.paths.of(a);
        if let Some(from) = paths.cell_near(p) {
            let (beta, diagonal, radius) = (self.cost_weight, self.diagonal, self.claim_radius);
            paths.explore(from, &mut search, |c, cost| {
                let cost = beta * cost / diagonal;
                if best.is_some_and(|(_, u)| 1.0 - cost <= u) {
                    return true; // nothing farther can do better
                }
                if let Some(worth) = self.worth(c, a, view, grid) {
                    let at = paths.centre(c);
                    let near = others
                        .iter()
                        .map(|q| libm::hypot(q[0] - at[0], q[1] - at[1]))
                        .fold(f64::INFINITY, f64::min);
                    let utility = worth * (1.0 - (1.0 - near / radius).max(0.0)) - cost;
                    if best.is_none_or(|(_, u)| utility > u) {
                        best = Some((c, utility));
                    }
                }
                false
            });
        }
        let route = best.map(|(target, _)| (target, self.paths.of(a).route(&search, p, target)));
        let plan = &mut self.plans[a];
        *plan = Plan { idle_until: view.t + IDLE_SECONDS, ..Plan::default() };
        let claim = match route {
            Some((target, points)) => {
                plan.target = Some(target);
                plan.points = points;
                plan.stall = StallWatch::watching(0, view.t);
                Claim { cell: target as u32, t: view.t }
            }
            None => Claim { cell: NONE, t: view.t },
        };
        self.search = search;
        self.claims[if self.local { a } else { 0 }][a] = claim;
    }

    /// Whether agent `a` must look for a new target now.
    fn must_retarget(&mut self, a: usize, view: &View, grid: &CoverageGrid) -> bool {
        let plan = &mut self.plans[a];
        let Some(target) = plan.target else {
            return view.t >= plan.idle_until;
        };
        if plan.next >= plan.points.len() {
            return true;
        }
        let p = view.positions[a];
        let w = plan.points[plan.next];
        let dist = libm::hypot(w[0] - p[0], w[1] - p[1]);
        if plan.stall.stalled(plan.next, dist, view.t) {
            return true;
        }
        match self.goal {
            Goal::Uncovered => !self.is_target(target, a, grid, view),
            Goal::Probable { replan } => {
                let since = self.claims[if self.local { a } else { 0 }][a].t;
                view.t - since >= replan - 1e-9
            }
        }
    }
}

impl Controller for Frontier {
    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], _noise: &mut ChaCha8Rng) {
        self.take_in_new_obstacles(view);
        for (a, command) in commands.iter_mut().enumerate() {
            *command = [0.0, 0.0];
            if !view.working[a] {
                continue;
            }
            let grid = view.beliefs.map_or(view.coverage, |b| b.grid(a));
            if self.must_retarget(a, view, grid) {
                self.retarget(a, view, grid);
            }
            let p = view.positions[a];
            let plan = &mut self.plans[a];
            let ahead = arrive(&plan.points, &mut plan.next, p, self.arrival_radius, libm::hypot);
            if let Some(([dx, dy], dist)) = ahead {
                // Full speed: a target reached is followed by the next at once, so easing
                // in to each would only slow the sweep.
                let speed = self.max_speed;
                *command = [speed * dx / dist, speed * dy / dist];
            }
        }
    }

    fn on_failure(&mut self, agent: usize, _view: &View) {
        if !self.local {
            self.claims[0][agent] = NO_CLAIM;
        }
    }

    /// Back from a swap, it chooses afresh from where it is.
    fn on_rejoin(&mut self, agent: usize, _view: &View) {
        let plan = &mut self.plans[agent];
        (plan.target, plan.points, plan.next) = (None, Vec::new(), 0);
        (plan.stall, plan.idle_until) = (StallWatch::NEW, 0.0);
    }

    fn exchange(&mut self, deliveries: &[Delivery]) {
        merge_one_hop(&mut self.claims, &mut self.sent, deliveries, |mine, theirs| {
            for (m, t) in mine.iter_mut().zip(theirs) {
                if t.t > m.t {
                    *m = *t;
                }
            }
        });
    }

    fn stats(&self) -> ControllerStats {
        ControllerStats { replans: self.replans, ..ControllerStats::default() }
    }

    fn message_bytes(&self, agent: usize) -> u64 {
        let row = &self.claims[if self.local { agent } else { 0 }];
        let known = row.iter().filter(|c| c.t > f64::NEG_INFINITY).count();
        CLAIM_BYTES * known as u64
    }
}
