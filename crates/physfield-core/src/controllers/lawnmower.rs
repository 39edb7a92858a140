//! Boustrophedon coverage, the planned and centralised upper reference. In an empty area
//! it is split into one vertical strip per agent (or, with `partition = "blocks"`, into
//! compact blocks of equal area, for large teams) and each agent sweeps its part back and
//! forth in lanes one sensor width apart, at full speed, slowing only to reach each turn.
//! Once the map has obstacles it plans around them instead: the free area is split by the
//! boustrophedon cellular decomposition (`boustrophedon`), each cell swept by lanes, the
//! cells visited in a short order and divided among the agents by area, and every flight
//! between lanes follows a collision-free path on the coverage grid.
//!
//! With `replan = true`, when an agent fails its unswept lanes (the one in progress whole)
//! go to the working agents, each lane to the one whose own lanes lie nearest in x,
//! appended to its route nearest lane first. Without it, the plan stays as it was.
//!
//! With local comms no agent sees a failure: an agent that has not heard of a teammate for
//! `comms.failure_timeout` believes it failed, guesses its progress from where it was last
//! heard of (the nearest point of its planned route), and takes over the lanes from there
//! on that the same rule, over the teammates it believes working, gives to itself.

use rand_chacha::ChaCha8Rng;

use super::boustrophedon::{decompose, lanes_of, Cell, Lane};
use super::path_finder::PathFinder;
use super::waypoints::{arrival_radius, arrive, ease_toward, StallWatch, PLAN_SLACK};
use super::{Controller, View};
use crate::comms::Beliefs;
use crate::config::{signed_clearance, CommsMode, Config, Obstacle, Partition};
use crate::map::Map;

/// One agent's plan: the waypoints it flies in order, and for each the lane it sweeps or
/// flies to (an index into `lanes`, its lanes in the order it takes them).
#[derive(Clone, Debug, Default)]
struct Route {
    points: Vec<[f64; 2]>,
    lane_of: Vec<usize>,
    lanes: Vec<Lane>,
}

impl Route {
    /// Its lanes from the one its point nearest `at` belongs to on (none: an empty route).
    fn lanes_from(&self, at: [f64; 2]) -> &[Lane] {
        let nearest = (0..self.points.len())
            .min_by(|&x, &y| dist(self.points[x], at).total_cmp(&dist(self.points[y], at)));
        nearest.map_or(&[], |point| &self.lanes[self.lane_of[point]..])
    }

    /// The same sweep, flown back from its end (a repeating lawnmower's next pass).
    fn reverse(&mut self) {
        self.points.reverse();
        self.lane_of.reverse();
    }
}

/// Planning around obstacles: the map, and how to fly across it.
pub(super) struct Planner {
    obstacles: Vec<Obstacle>,
    paths: PathFinder,
    /// The least clearance from walls and obstacles a waypoint needs to be reached: the
    /// agent's radius, less the arrival radius.
    reach: f64,
    /// The area's size, whose walls count in that clearance.
    area: [f64; 2],
}

impl Planner {
    /// Whether no agent can come within arrival of `p`: it lies nearer a wall or an
    /// obstacle than `reach` (a lane the decomposition put beside a wall, say).
    pub(super) fn out_of_reach(&self, p: [f64; 2]) -> bool {
        signed_clearance(self.area, &self.obstacles, p) < self.reach
    }

    /// Waypoints from `a` to `b` that keep clear of obstacles, `b` last, `a` not counted.
    pub(super) fn path(&self, a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 2]> {
        self.paths.path(&self.obstacles, a, b)
    }
}

/// The route one agent sweeps the whole map by, from its first lane's start on, and the
/// planner that flies it between places (none in an open area): the lawnmower's plan for a
/// team of one, which `cyclic-patrol` closes into its tour.
pub(super) fn whole_sweep(cfg: &Config, map: &Map) -> (Vec<[f64; 2]>, Option<Planner>) {
    let mut mower = Lawnmower::new(cfg, &[[0.0, 0.0]], map);
    let route = mower.routes.swap_remove(0);
    // What comes before the first lane is the flight from the corner it was planned from.
    let first = route
        .lanes
        .first()
        .map_or(0, |lane| route.points.iter().position(|&p| p == lane[0]).unwrap_or(0));
    (route.points[first..].to_vec(), mower.planner.take())
}

pub struct Lawnmower {
    routes: Vec<Route>,
    next: Vec<usize>,
    /// Mean x of each agent's own lanes: where replanning finds its nearest lanes.
    home_x: Vec<f64>,
    /// Each block's middle y, when the area is cut into blocks: replanning then looks for
    /// the nearest block in both axes, as rows of blocks share their x.
    home_y: Option<Vec<f64>>,
    max_speed: f64,
    arrival_radius: f64,
    /// Whether a stall in the open gives the waypoint up (in a wind; see `command`).
    skips_stalls: bool,
    replan: bool,
    /// Sweep the route again, backwards, each time it is done.
    repeat: bool,
    planner: Option<Planner>,
    /// Per agent: the watch on its progress, and the waypoint it last flew a detour to.
    stall: Vec<StallWatch>,
    detoured: Vec<Option<[f64; 2]>>,
    /// With local comms: the plan as made at the start (what every agent knows of the
    /// others' routes), and which teammates each agent believes failed.
    local: Option<LocalReplan>,
}

struct LocalReplan {
    planned: Vec<Route>,
    believed_failed: Vec<Vec<bool>>,
}

/// The narrowest lane spacing used, metres.
const MIN_LANE_SPACING: f64 = 1.0e-3;

/// Lane ends of one strip [x0, x1] × [0, height], lanes `spacing` apart.
pub fn strip_waypoints(x0: f64, x1: f64, height: f64, spacing: f64) -> Vec<[f64; 2]> {
    // The nearest whole number of lanes. Lanes closer than a millimetre mean nothing to a
    // robot; the cap also keeps a tiny sensor radius (found by fuzzing: 1e-220 m) from
    // asking for an endless route.
    let lanes = ((x1 - x0) / spacing.max(MIN_LANE_SPACING)).round().max(1.0) as usize;
    let margin = (spacing / 2.0).min(height / 2.0);
    block_waypoints([x0, x1], [0.0, height], [margin, margin], lanes)
}

/// Lane ends of one block [x0, x1] × [y0, y1]: `lanes` vertical lanes, evenly spaced,
/// turning `margins` (below, above) inside the block.
fn block_waypoints(
    [x0, x1]: [f64; 2],
    [y0, y1]: [f64; 2],
    [below, above]: [f64; 2],
    lanes: usize,
) -> Vec<[f64; 2]> {
    let lane_width = (x1 - x0) / lanes as f64;
    let (low, high) = (y0 + below, y1 - above);
    let mut points = Vec::with_capacity(2 * lanes);
    for lane in 0..lanes {
        let x = x0 + (lane as f64 + 0.5) * lane_width;
        let (a, b) = if lane % 2 == 0 { (low, high) } else { (high, low) };
        points.push([x, a]);
        points.push([x, b]);
    }
    points
}

/// The sensor width the lanes are spaced by.
pub(super) fn lane_spacing(cfg: &Config) -> f64 {
    let lm = &cfg.controller.lawnmower;
    let spacing = if lm.lane_spacing > 0.0 {
        lm.lane_spacing
    } else if cfg.coverage.sensor_radius > 0.0 {
        2.0 * cfg.coverage.sensor_radius
    } else {
        cfg.coverage.cell
    };
    spacing.max(MIN_LANE_SPACING)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    libm::hypot(a[0] - b[0], a[1] - b[1])
}

/// Agents in the order of their start x (ties by index), so strips or shares handed out
/// left to right are never crossed to be reached.
fn by_start_x(starts: &[[f64; 2]]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..starts.len()).collect();
    order.sort_by(|&a, &b| starts[a][0].total_cmp(&starts[b][0]));
    order
}

impl Lawnmower {
    pub fn new(cfg: &Config, starts: &[[f64; 2]], map: &Map) -> Self {
        let n = starts.len();
        let mut mower = Self::unplanned(cfg, n);
        if map.obstacles.is_empty() && cfg.controller.lawnmower.partition == Partition::Blocks {
            mower.plan_blocks(cfg, starts);
        } else if map.obstacles.is_empty() {
            mower.plan_strips(cfg, starts);
        } else {
            mower.plan_cells(cfg, starts, map);
        }
        if cfg.comms.mode == CommsMode::Local && mower.replan {
            let planned = mower.routes.clone();
            mower.local = Some(LocalReplan { planned, believed_failed: vec![vec![false; n]; n] });
        }
        mower
    }

    /// The plan of the area with no obstacle known (strips, or blocks): what the lawnmower
    /// starts from on a map sensed in flight (`OnlineLawnmower`).
    pub(super) fn open_plan(cfg: &Config, starts: &[[f64; 2]]) -> Self {
        let mut mower = Self::unplanned(cfg, starts.len());
        if cfg.controller.lawnmower.partition == Partition::Blocks {
            mower.plan_blocks(cfg, starts);
        } else {
            mower.plan_strips(cfg, starts);
        }
        mower
    }

    /// A lawnmower of `n` agents with no route yet.
    fn unplanned(cfg: &Config, n: usize) -> Self {
        Self {
            routes: vec![Route::default(); n],
            next: vec![0; n],
            home_x: vec![0.0; n],
            home_y: None,
            max_speed: cfg.agents.max_speed,
            arrival_radius: arrival_radius(cfg, cfg.controller.lawnmower.arrival_radius),
            skips_stalls: cfg.wind.blows(),
            replan: cfg.controller.lawnmower.replan,
            repeat: cfg.controller.lawnmower.repeat,
            planner: None,
            stall: vec![StallWatch::NEW; n],
            detoured: vec![None; n],
            local: None,
        }
    }

    /// Agent `agent`'s lanes, in the order it sweeps them.
    pub(super) fn lanes_of(&self, agent: usize) -> &[Lane] {
        &self.routes[agent].lanes
    }

    /// One vertical strip per agent, assigned left to right by start x.
    fn plan_strips(&mut self, cfg: &Config, starts: &[[f64; 2]]) {
        let strip = cfg.area.width / starts.len() as f64;
        let spacing = lane_spacing(cfg);
        for (k, &agent) in by_start_x(starts).iter().enumerate() {
            let (x0, x1) = (k as f64 * strip, (k + 1) as f64 * strip);
            let points = strip_waypoints(x0, x1, cfg.area.height, spacing);
            let route = &mut self.routes[agent];
            route.lane_of = (0..points.len()).map(|i| i / 2).collect();
            route.lanes = points.chunks_exact(2).map(|l| [l[0], l[1]]).collect();
            route.points = points;
            self.home_x[agent] = (x0 + x1) / 2.0;
        }
    }

    /// Rows of blocks, one block per agent, each of the area's n-th part: about √(n·H/W)
    /// rows, the agents spread over them as evenly as whole numbers allow, each row as tall
    /// as its share of the agents. Agents take rows in the order of their start y, and
    /// blocks within a row in the order of their start x.
    fn plan_blocks(&mut self, cfg: &Config, starts: &[[f64; 2]]) {
        let (w, h) = (cfg.area.width, cfg.area.height);
        let n = starts.len();
        let rows = ((n as f64 * h / w).sqrt().round() as usize).clamp(1, n);
        let spacing = lane_spacing(cfg);
        let mut by_y: Vec<usize> = (0..n).collect();
        by_y.sort_by(|&a, &b| starts[a][1].total_cmp(&starts[b][1]));
        let mut home_y = vec![0.0; n];
        let (mut taken, mut y0) = (0, 0.0);
        for row in 0..rows {
            let count = (row + 1) * n / rows - row * n / rows;
            let y1 = if row + 1 == rows { h } else { y0 + h * count as f64 / n as f64 };
            let team: Vec<usize> = by_y[taken..taken + count].to_vec();
            let row_starts: Vec<[f64; 2]> = team.iter().map(|&a| starts[a]).collect();
            for (k, &local) in by_start_x(&row_starts).iter().enumerate() {
                let agent = team[local];
                let (x0, x1) = (w * k as f64 / count as f64, w * (k + 1) as f64 / count as f64);
                // Lanes no wider than the sensor: a block's width is no whole number of
                // cells, and a wider lane would leave a column of cells between two.
                let lanes = ((x1 - x0) / spacing.max(MIN_LANE_SPACING)).ceil().max(1.0) as usize;
                // Half a lane from a wall, as a strip turns; a quarter from a neighbouring
                // row, so the cells the row boundary cuts are reached from one side or the
                // other (half a lane on both would leave a band a cell wide between turns).
                let edge = |on_wall: bool| if on_wall { 0.5 } else { 0.25 } * spacing;
                let margins =
                    [edge(row == 0), edge(row + 1 == rows)].map(|m: f64| m.min((y1 - y0) / 2.0));
                let points = block_waypoints([x0, x1], [y0, y1], margins, lanes);
                let route = &mut self.routes[agent];
                route.lane_of = (0..points.len()).map(|i| i / 2).collect();
                route.lanes = points.chunks_exact(2).map(|l| [l[0], l[1]]).collect();
                route.points = points;
                self.home_x[agent] = (x0 + x1) / 2.0;
                home_y[agent] = (y0 + y1) / 2.0;
            }
            taken += count;
            y0 = y1;
        }
        self.home_y = Some(home_y);
    }

    /// How far `lane` lies from `agent`'s own lanes: in x, or from its block's middle.
    pub(super) fn home_distance(&self, agent: usize, lane: &Lane) -> f64 {
        match &self.home_y {
            None => (self.home_x[agent] - lane[0][0]).abs(),
            Some(home_y) => {
                let mid = [(lane[0][0] + lane[1][0]) / 2.0, (lane[0][1] + lane[1][1]) / 2.0];
                dist([self.home_x[agent], home_y[agent]], mid)
            }
        }
    }

    /// The decomposition's cells in a short order (nearest next, from the lowest-left),
    /// their lanes cut into one share of about equal area per agent, each share flown
    /// along collision-free paths.
    fn plan_cells(&mut self, cfg: &Config, starts: &[[f64; 2]], map: &Map) {
        let grid = map.grid();
        let margin = cfg.agents.radius + PLAN_SLACK;
        let spacing = lane_spacing(cfg);
        let cells = visiting_order(decompose(grid), grid.cell());
        // Every lane in visiting order, with the free area it sweeps (its run's cells).
        let mut lanes: Vec<(Lane, f64)> = Vec::new();
        for cell in &cells {
            let cell_lanes = lanes_of(cfg, grid, &map.obstacles, cell, spacing, margin);
            let area = cell.size() as f64 / cell_lanes.len() as f64;
            lanes.extend(cell_lanes.into_iter().map(|l| (l, area)));
        }
        let total: f64 = lanes.iter().map(|l| l.1).sum();
        let n = starts.len();
        let mut shares: Vec<Vec<Lane>> = vec![Vec::new(); n];
        let mut swept = 0.0;
        for (lane, area) in lanes {
            // The share whose slice of the total area this lane's middle falls in.
            let k = (((swept + area / 2.0) / total * n as f64) as usize).min(n - 1);
            shares[k].push(lane);
            swept += area;
        }
        let mean_x = |share: &[Lane]| {
            if share.is_empty() {
                f64::INFINITY
            } else {
                share.iter().map(|l| l[0][0]).sum::<f64>() / share.len() as f64
            }
        };
        shares.sort_by(|a, b| mean_x(a).total_cmp(&mean_x(b)));
        let planner = Planner {
            paths: PathFinder::new(cfg, grid, &map.obstacles, margin),
            obstacles: map.obstacles.clone(),
            reach: cfg.agents.radius - cfg.controller.lawnmower.arrival_radius,
            area: [cfg.area.width, cfg.area.height],
        };
        for (share, &agent) in shares.into_iter().zip(&by_start_x(starts)) {
            self.home_x[agent] = mean_x(&share);
            let mut at = starts[agent];
            for lane in share {
                at = append_lane(&mut self.routes[agent], Some(&planner), at, lane);
            }
        }
        self.planner = Some(planner);
    }

    /// Hands the failed agent's unswept lanes to the working agents.
    fn reassign(&mut self, failed: usize, working: &[bool]) {
        if !working.contains(&true) {
            return; // nobody to hand them to: they stay, for whoever comes back
        }
        // The lane in progress is swept again, whole, from the first point leading to it.
        let lanes = self.cut_route(failed, self.lane_in_progress(failed));
        let taken = self.share_out(lanes, working);
        for (agent, lanes) in taken.into_iter().enumerate() {
            self.append_lanes(agent, lanes);
        }
    }

    /// The lane `agent` flies now, or past its last lane when its route is done.
    fn lane_in_progress(&self, agent: usize) -> usize {
        let route = &self.routes[agent];
        route.lane_of.get(self.next[agent]).copied().unwrap_or(route.lanes.len())
    }

    /// Cuts `agent`'s route before lane `lane`, from the first point leading to it, its next
    /// waypoint no later than the cut; the lanes cut off.
    fn cut_route(&mut self, agent: usize, lane: usize) -> Vec<Lane> {
        let route = &mut self.routes[agent];
        let first = route.lane_of.iter().position(|&l| l == lane).unwrap_or(route.points.len());
        route.points.truncate(first);
        route.lane_of.truncate(first);
        self.next[agent] = self.next[agent].min(first);
        route.lanes.split_off(lane)
    }

    /// Agent `agent`, back from a swap: with lanes of its own left (nobody was on duty to
    /// take them), it flies on; else it takes every lane left to teammates away at a base,
    /// or if none the far half of the lanes left to the teammate on duty with the most, flown
    /// from where it is. (A repeating route flown backwards keeps its lanes: only a pass in
    /// planned order is cut.)
    fn take_share(&mut self, agent: usize, view: &View) {
        if self.next[agent] < self.routes[agent].points.len() {
            return;
        }
        let away: Vec<usize> = (0..self.routes.len())
            .filter(|&j| {
                j != agent && !view.working[j] && self.next[j] < self.routes[j].points.len()
            })
            .collect();
        if !away.is_empty() {
            let mut lanes = Vec::new();
            for j in away {
                lanes.extend(self.cut_route(j, self.lane_in_progress(j)));
            }
            return self.fly_lanes(agent, view.positions[agent], lanes);
        }
        let left = |j: usize| {
            let route = &self.routes[j];
            let in_order = route.lane_of.windows(2).all(|w| w[0] <= w[1]);
            match in_order {
                true => route.lanes.len().saturating_sub(self.lane_in_progress(j) + 1),
                false => 0,
            }
        };
        let busiest = (0..self.routes.len())
            .filter(|&j| j != agent && view.working[j])
            .max_by_key(|&j| (left(j), std::cmp::Reverse(j)));
        let Some((j, remaining)) = busiest.map(|j| (j, left(j))).filter(|&(_, r)| r > 0) else {
            return;
        };
        // An in-order route holds every lane's points, so the far half starts at its first.
        let cut = self.routes[j].lanes.len() - remaining.div_ceil(2);
        let lanes = self.cut_route(j, cut);
        self.fly_lanes(agent, view.positions[agent], lanes);
    }

    /// `agent`'s route becomes `lanes` (in order, or reversed if its far end is nearer),
    /// flown from `at`.
    fn fly_lanes(&mut self, agent: usize, at: [f64; 2], mut lanes: Vec<Lane>) {
        if lanes.is_empty() {
            return;
        }
        let nearest_end = |lane: &Lane| dist(at, lane[0]).min(dist(at, lane[1]));
        if nearest_end(&lanes[lanes.len() - 1]) < nearest_end(&lanes[0]) {
            lanes.reverse();
        }
        let count = lanes.len() as f64;
        let mid = |lane: &Lane, k: usize| lane.iter().map(|p| p[k]).sum::<f64>() / 2.0;
        self.home_x[agent] = lanes.iter().map(|l| mid(l, 0)).sum::<f64>() / count;
        if let Some(home_y) = self.home_y.as_mut() {
            home_y[agent] = lanes.iter().map(|l| mid(l, 1)).sum::<f64>() / count;
        }
        let mine = &mut self.routes[agent];
        mine.points.truncate(self.next[agent]);
        mine.lane_of.truncate(self.next[agent]);
        let mut from = at;
        for lane in lanes {
            from = append_lane(mine, self.planner.as_ref(), from, lane);
        }
        self.stall[agent] = StallWatch::NEW;
        self.detoured[agent] = None;
    }

    /// Each lane to the `working` agent whose own lanes lie nearest it.
    pub(super) fn share_out(&self, lanes: Vec<Lane>, working: &[bool]) -> Vec<Vec<Lane>> {
        let mut taken: Vec<Vec<Lane>> = vec![Vec::new(); self.routes.len()];
        for lane in lanes {
            let nearest = (0..working.len()).filter(|&i| working[i]).min_by(|&a, &b| {
                self.home_distance(a, &lane).total_cmp(&self.home_distance(b, &lane))
            });
            if let Some(agent) = nearest {
                taken[agent].push(lane);
            }
        }
        taken
    }

    /// Appends `lanes` to `agent`'s route, the nearest its own lanes first.
    fn append_lanes(&mut self, agent: usize, mut lanes: Vec<Lane>) {
        lanes.sort_by(|a, b| self.home_distance(agent, a).total_cmp(&self.home_distance(agent, b)));
        for lane in lanes {
            let route = &mut self.routes[agent];
            match route.points.last().copied() {
                Some(last) => {
                    append_lane(route, self.planner.as_ref(), last, lane);
                }
                None => push_lane(route, lane),
            }
        }
    }

    /// With local comms: each working agent that newly believes a teammate failed takes
    /// over its share of that teammate's lanes from where it was last heard of.
    fn infer_failures(&mut self, view: &View) {
        let (Some(mut local), Some(beliefs)) = (self.local.take(), view.beliefs) else {
            return;
        };
        let planned = &local.planned;
        on_newly_believed_failed(&mut local.believed_failed, view, beliefs, |a, j, working| {
            let lanes = planned[j].lanes_from(beliefs.heard(a, j).at).to_vec();
            let mine = self.share_out(lanes, working).swap_remove(a);
            self.append_lanes(a, mine);
        });
        self.local = Some(local);
    }

    /// Agent `agent`'s lanes of this plan from the one nearest `at` on.
    pub(super) fn lanes_from(&self, agent: usize, at: [f64; 2]) -> &[Lane] {
        self.routes[agent].lanes_from(at)
    }
}

/// With local comms: for each working agent `a` that newly believes teammate `j` failed
/// (unheard of for `comms.failure_timeout`), marks it and calls `take_over(a, j, working)`,
/// `working` the teammates `a` believes working now.
pub(super) fn on_newly_believed_failed(
    believed_failed: &mut [Vec<bool>],
    view: &View,
    beliefs: &Beliefs,
    mut take_over: impl FnMut(usize, usize, &[bool]),
) {
    let n = believed_failed.len();
    for a in (0..n).filter(|&a| view.working[a]) {
        for j in 0..n {
            if believed_failed[a][j] || !beliefs.believes_failed(a, j, view.t) {
                continue;
            }
            believed_failed[a][j] = true;
            let working: Vec<bool> = believed_failed[a].iter().map(|&f| !f).collect();
            take_over(a, j, &working);
        }
    }
}

/// Adds `lane` to `route`, entered from the end nearer `at`, after the path there; the
/// point the route then ends at.
fn append_lane(route: &mut Route, planner: Option<&Planner>, at: [f64; 2], lane: Lane) -> [f64; 2] {
    let [a, b] = lane;
    let lane = if dist(at, b) < dist(at, a) { [b, a] } else { [a, b] };
    if let Some(p) = planner {
        let path = p.paths.path(&p.obstacles, at, lane[0]);
        let index = route.lanes.len();
        for &q in &path[..path.len() - 1] {
            route.points.push(q);
            route.lane_of.push(index);
        }
    }
    push_lane(route, lane);
    lane[1]
}

/// Both ends of `lane` onto `route`, as they are.
fn push_lane(route: &mut Route, lane: Lane) {
    let index = route.lanes.len();
    route.points.extend(lane);
    route.lane_of.extend([index, index]);
    route.lanes.push(lane);
}

/// Cells ordered nearest next (by the distance between their centroids), starting from
/// the cell of the lowest-left run.
fn visiting_order(mut cells: Vec<Cell>, cell: f64) -> Vec<Cell> {
    let centre = |c: &Cell| {
        let (mut x, mut y, mut n) = (0.0, 0.0, 0.0);
        for r in &c.runs {
            let len = r.iy1 - r.iy0 + 1;
            x += (r.ix as f64 + 0.5) * len as f64;
            y += (r.iy0 + r.iy1 + 1) as f64 / 2.0 * len as f64;
            n += len as f64;
        }
        [x / n * cell, y / n * cell]
    };
    let start = (0..cells.len()).min_by_key(|&i| (cells[i].runs[0].ix, cells[i].runs[0].iy0));
    let mut order = Vec::with_capacity(cells.len());
    let Some(first) = start else {
        return order;
    };
    let mut at = centre(&cells[first]);
    order.push(cells.swap_remove(first));
    while !cells.is_empty() {
        let nearest = (0..cells.len())
            .min_by(|&a, &b| dist(at, centre(&cells[a])).total_cmp(&dist(at, centre(&cells[b]))))
            .expect("cells left");
        at = centre(&cells[nearest]);
        order.push(cells.swap_remove(nearest));
    }
    order
}

impl Controller for Lawnmower {
    fn on_failure(&mut self, agent: usize, view: &View) {
        // With local comms, no agent sees the failure; it infers it (`infer_failures`).
        if self.replan && self.local.is_none() {
            self.reassign(agent, view.working);
        }
    }

    /// A swap is planned for, not a surprise: the lanes are handed out with or without
    /// `replan` (which is for failures).
    fn on_leave(&mut self, agent: usize, view: &View) {
        if self.local.is_none() {
            self.reassign(agent, view.working);
        }
    }

    fn on_rejoin(&mut self, agent: usize, view: &View) {
        self.take_share(agent, view);
    }

    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], _n: &mut ChaCha8Rng) {
        self.infer_failures(view);
        let positions = view.positions;
        for (i, &p) in positions.iter().enumerate() {
            if self.repeat && view.working[i] && self.next[i] >= self.routes[i].points.len() {
                self.routes[i].reverse();
                self.next[i] = 0;
            }
            let route = &self.routes[i].points;
            // (A plain root, not hypot: the lawnmower's plans have always flown by it.)
            let root = |dx: f64, dy: f64| (dx * dx + dy * dy).sqrt();
            let (mut d, mut dist) = arrive(route, &mut self.next[i], p, self.arrival_radius, root)
                .unwrap_or(([0.0, 0.0], 0.0));
            let stalled =
                self.next[i] < route.len() && self.stall[i].stalled(self.next[i], dist, view.t);
            let gave_way = if let (Some(planner), true) = (&self.planner, stalled) {
                let target = route[self.next[i]];
                // A waypoint out of reach, or one the agent stalls on again after a
                // detour to it, is given up (flying round again would pin it there).
                let give_up = planner.out_of_reach(target) || self.detoured[i] == Some(target);
                let path = match give_up {
                    true => Vec::new(),
                    false => planner.paths.path(&planner.obstacles, p, target),
                };
                let route = &mut self.routes[i];
                if path.len() > 1 {
                    self.detoured[i] = Some(target);
                    let (at, lane) = (self.next[i], route.lane_of[self.next[i]]);
                    let detour = path.len() - 1;
                    route.points.splice(at..at, path[..detour].iter().copied());
                    route.lane_of.splice(at..at, std::iter::repeat_n(lane, detour));
                } else {
                    self.next[i] += 1;
                }
                true
            } else if stalled && self.skips_stalls && view.working[i] {
                // In the open in a wind, a stall is the wind holding the agent off (its
                // easing in cannot beat it): the waypoint is given up. Without wind it
                // waits, as for traffic that moves on. (A failed agent's route is what
                // its teammates take over, so it stays as it was.)
                self.next[i] += 1;
                true
            } else {
                false
            };
            if let (true, Some(&target)) = (gave_way, self.routes[i].points.get(self.next[i])) {
                d = [target[0] - p[0], target[1] - p[1]];
                dist = (d[0] * d[0] + d[1] * d[1]).sqrt();
            }
            let route = &self.routes[i].points;
            commands[i] = if self.next[i] >= route.len() || dist == 0.0 {
                [0.0, 0.0]
            } else {
                ease_toward(d, dist, self.max_speed)
            };
        }
    }
}
