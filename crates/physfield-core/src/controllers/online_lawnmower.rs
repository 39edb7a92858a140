//! The lawnmower on a map sensed in flight (`sensing.obstacles = "sensed"`,
//! docs/maps.md#unknown-maps): boustrophedon coverage that replans as it finds obstacles,
//! in the spirit of Acar and Choset's online decomposition (2002).
//!
//! It starts from the plan of the open area (one strip or block per agent, as the
//! lawnmower makes it with no obstacle known), its lanes in the order they are swept. Each
//! lane is cut where a known-occupied cell leaves the agent less than its planning margin;
//! the free pieces stay to be swept. When the team finds an obstacle that blocks the lane
//! an agent is sweeping, or the path it flies to its next lane, the agent replans (counted
//! in `replans`): the rest of its lane goes back among its pieces, cut round the obstacle.
//! Each time an agent is done with a piece it takes the piece whose nearer end is nearest
//! along the known map (unknown cells free), which sweeps the cell it is in before it
//! leaves for the next, as the online decomposition does; the first piece is the plan's.
//! A piece no path reaches is given up: known obstacles never go away.
//!
//! With `replan = true` a failed agent's pieces (its lane in progress whole) go to the
//! working agents as the lawnmower's own replanning gives them out; with `repeat = true`
//! an agent that is done sweeps all its lanes again, cut by what is known by then. With
//! local comms each agent plans on a path grid of its own and cuts its pieces by its own
//! map belief; with `replan = true` too, an agent that has not heard of a teammate for
//! `comms.failure_timeout` believes it failed and takes over its share of the teammate's
//! plan from where it was last heard of, as the known-map lawnmower does.

use rand_chacha::ChaCha8Rng;

use super::boustrophedon::{line_of_sight, Lane};
use super::lawnmower::{on_newly_believed_failed, Lawnmower};
use super::path_finder::{BelievedPaths, PathFinder};
use super::waypoints::{arrival_radius, arrive, ease_toward, StallWatch, PLAN_SLACK};
use super::{Controller, ControllerStats, View};
use crate::config::{CommsMode, Config, Obstacle};
use crate::map::Map;
use crate::paths::BestFirst;

/// A teammate whose body is this near a stalled agent's may be what holds it, metres.
const CROWD_SLACK: f64 = 0.5;

/// One agent's work: the pieces still to sweep, every lane it was given (what a repeat
/// sweeps again), and the leg it flies now: the path to a piece's near end, then its far
/// end.
#[derive(Clone, Debug, Default)]
struct Sweeper {
    todo: Vec<Lane>,
    own: Vec<Lane>,
    leg: Vec<[f64; 2]>,
    next: usize,
    /// The piece the leg sweeps (its last two waypoints).
    lane: Option<Lane>,
    /// The watch on its progress along the leg.
    stall: StallWatch,
}

impl Sweeper {
    fn on_lane(&self) -> bool {
        self.lane.is_some() && self.next + 1 >= self.leg.len()
    }
}

pub struct OnlineLawnmower {
    /// The open-area plan: where each agent's own lanes lie, for handing out lanes.
    plan: Lawnmower,
    /// The team's path grid; with local comms each agent's own.
    paths: BelievedPaths,
    sweepers: Vec<Sweeper>,
    search: BestFirst,
    margin: f64,
    /// The agents' radius, and how near a teammate must be to a stalled agent to be what
    /// holds it, metres.
    radius: f64,
    crowd: f64,
    max_speed: f64,
    arrival_radius: f64,
    replan: bool,
    repeat: bool,
    /// Whether the agents have taken their first legs (the plan's first lanes).
    started: bool,
    replans: u32,
    /// With local comms and `replan`: which teammates each agent believes failed.
    believed_failed: Option<Vec<Vec<bool>>>,
}

impl OnlineLawnmower {
    pub fn new(cfg: &Config, starts: &[[f64; 2]], map: &Map) -> Self {
        let plan = Lawnmower::open_plan(cfg, starts);
        let margin = cfg.agents.radius + PLAN_SLACK;
        let sweepers = (0..starts.len())
            .map(|a| {
                let lanes = plan.lanes_of(a).to_vec();
                Sweeper { todo: lanes.clone(), own: lanes, ..Sweeper::default() }
            })
            .collect();
        let lm = &cfg.controller.lawnmower;
        let grids = if cfg.comms.mode == CommsMode::Local { starts.len() } else { 1 };
        Self {
            plan,
            paths: BelievedPaths::new(PathFinder::new(cfg, map.grid(), &[], margin), grids),
            sweepers,
            search: BestFirst::default(),
            margin,
            radius: cfg.agents.radius,
            crowd: 2.0 * cfg.agents.radius + CROWD_SLACK,
            max_speed: cfg.agents.max_speed,
            arrival_radius: arrival_radius(cfg, lm.arrival_radius),
            replan: lm.replan,
            repeat: lm.repeat,
            started: false,
            replans: 0,
            believed_failed: (cfg.comms.mode == CommsMode::Local && lm.replan)
                .then(|| vec![vec![false; starts.len()]; starts.len()]),
        }
    }

    /// Takes the obstacles found since the last call (by the team, or with local comms by
    /// each agent as it believes the map) into the path grids and the pieces.
    fn take_in_new_obstacles(&mut self, view: &View) {
        for (k, new) in self.paths.take_in(view) {
            self.recut(k, view.positions, &new);
        }
    }

    /// Cuts obstacles `new`, just taken into path grid `k`, out of the pieces of the agents
    /// planning on it; an agent whose leg one of them blocks replans.
    fn recut(&mut self, k: usize, positions: &[[f64; 2]], new: &[Obstacle]) {
        let margin = self.margin;
        let shared = self.paths.len() == 1;
        for (a, s) in self.sweepers.iter_mut().enumerate() {
            if !shared && a != k {
                continue;
            }
            s.todo = s.todo.iter().flat_map(|&l| free_pieces(l, new, margin)).collect();
            let Some(lane) = s.lane else { continue };
            let p = positions[a];
            // The rest of the leg: the lane from where the agent is on it, or the path to
            // the lane and then the whole lane.
            let rest = if s.on_lane() { [[lane[0][0], along(lane, p)], lane[1]] } else { lane };
            let far_end = s.leg.len().saturating_sub(1);
            let mut from = p;
            let path_clear = s.leg[s.next.min(far_end)..far_end].iter().all(|&w| {
                let clear = line_of_sight(new, from, w, margin);
                from = w;
                clear
            });
            let pieces = free_pieces(rest, new, margin);
            if !path_clear || pieces != [rest] {
                s.todo.splice(0..0, pieces);
                (s.leg, s.next, s.lane) = (Vec::new(), 0, None);
                self.replans += 1;
            }
        }
    }

    /// Agent `a`'s next leg: the piece whose nearer end is nearest along the known map
    /// (the plan's first piece to begin with); none when no piece is left or reachable.
    fn next_leg(&mut self, a: usize, p: [f64; 2], first: bool) {
        let s = &mut self.sweepers[a];
        (s.leg, s.next, s.lane, s.stall) = (Vec::new(), 0, None, StallWatch::NEW);
        if s.todo.is_empty() {
            return;
        }
        let paths = self.paths.of(a);
        let Some(from) = paths.cell_near(p) else {
            s.todo.clear();
            return;
        };
        let ends: Vec<Option<usize>> =
            s.todo.iter().flat_map(|l| l.map(|e| paths.cell_near(e))).collect();
        let mut wanted = vec![false; paths.cells()];
        for &c in ends.iter().flatten() {
            wanted[c] = true;
        }
        if first {
            // The plan's first lane, entered where the plan enters it.
            if let Some(c) = ends[0] {
                wanted.iter_mut().for_each(|w| *w = false);
                wanted[c] = true;
            }
        }
        let reached = reach(paths, &mut self.search, from, |c| wanted[c]);
        let Some(cell) = reached else {
            s.todo.clear(); // nothing left that a path reaches
            return;
        };
        // The first piece in order with an end in the cell reached, entered from that end
        // (the nearer one, if both).
        let k = ends.iter().position(|&e| e == Some(cell)).expect("an end in the cell");
        let (piece, end) = (k / 2, k % 2);
        let lane = s.todo.remove(piece);
        let lane = if end == 0 { lane } else { [lane[1], lane[0]] };
        let mut leg = paths.route(&self.search, p, cell);
        leg.pop(); // the cell's centre: the lane's end lies in the cell
        leg.extend(lane);
        (s.leg, s.lane) = (leg, Some(lane));
    }

    /// Hands failed agent `failed`'s pieces, its lane in progress whole, to the working.
    fn reassign(&mut self, failed: usize, working: &[bool]) {
        let s = &mut self.sweepers[failed];
        let mut lanes = std::mem::take(&mut s.todo);
        lanes.extend(s.lane.take());
        (s.leg, s.next) = (Vec::new(), 0);
        let own = std::mem::take(&mut s.own);
        let (todo, own) = (self.plan.share_out(lanes, working), self.plan.share_out(own, working));
        for ((s, todo), own) in self.sweepers.iter_mut().zip(todo).zip(own) {
            s.todo.extend(todo);
            s.own.extend(own);
        }
    }

    /// With local comms no agent sees a failure: each working agent that newly believes a
    /// teammate failed (unheard of for `comms.failure_timeout`) takes over its share
    /// (`Lawnmower::share_out`, over the teammates it believes working) of that teammate's
    /// plan from the lane nearest where it was last heard of, cut round the obstacles it
    /// knows.
    fn infer_failures(&mut self, view: &View) {
        let (Some(mut failed), Some(beliefs)) = (self.believed_failed.take(), view.beliefs) else {
            return;
        };
        on_newly_believed_failed(&mut failed, view, beliefs, |a, j, working| {
            let lanes = self.plan.lanes_from(j, beliefs.heard(a, j).at).to_vec();
            let known: Vec<Obstacle> = view
                .map_belief_of(a)
                .map(|b| b.occupied_since(0).iter().map(|&c| b.cell_box(c)).collect())
                .unwrap_or_default();
            let s = &mut self.sweepers[a];
            for lane in self.plan.share_out(lanes, working).swap_remove(a) {
                s.todo.extend(free_pieces(lane, &known, self.margin));
                s.own.push(lane);
            }
        });
        self.believed_failed = Some(failed);
    }

    /// The command that flies agent `a` along its leg. An agent that has gained nothing
    /// on its waypoint for a while, with no teammate beside it, has touched an obstacle it
    /// did not see (one that reaches into a cell believed free): it takes the place just
    /// in front of it as an obstacle, as a bumper would, and replans. If that frees
    /// nothing it flies round what holds it, or gives the waypoint up where the straight
    /// line is clear.
    fn fly(&mut self, a: usize, view: &View) -> [f64; 2] {
        let p = view.positions[a];
        let s = &mut self.sweepers[a];
        let ahead = arrive(&s.leg, &mut s.next, p, self.arrival_radius, libm::hypot);
        let Some((mut d, mut dist)) = ahead.filter(|&(_, dist)| dist > 0.0) else {
            return [0.0, 0.0];
        };
        if !s.stall.stalled(s.next, dist, view.t) {
            return ease_toward(d, dist, self.max_speed);
        }
        let crowded = view.positions.iter().enumerate().any(|(j, q)| {
            j != a && view.working[j] && libm::hypot(q[0] - p[0], q[1] - p[1]) < self.crowd
        });
        if !crowded {
            // A box as wide as the agent, just in front of it.
            let r = self.radius;
            let center = [p[0] + 2.0 * r * d[0] / dist, p[1] + 2.0 * r * d[1] / dist];
            let bump = Obstacle::Box { center, size: [2.0 * r, 2.0 * r] };
            let k = self.paths.index_of(a);
            self.paths.grid_mut(k).block(&bump);
            self.recut(k, view.positions, &[bump]);
            if self.sweepers[a].lane.is_none() {
                return [0.0, 0.0]; // a new leg is chosen next control step
            }
        }
        let paths = self.paths.of(a);
        let s = &mut self.sweepers[a];
        let w = s.leg[s.next];
        match (paths.is_clear(p, w), paths.cell_near(p), paths.cell_near(w)) {
            (false, Some(from), Some(to)) => {
                if reach(paths, &mut self.search, from, |c| c == to).is_some() {
                    let mut detour = paths.route(&self.search, p, to);
                    detour.pop();
                    s.leg.splice(s.next..s.next, detour);
                } else {
                    s.next += 1;
                }
            }
            _ => s.next += 1,
        }
        let Some(&w) = s.leg.get(s.next) else { return [0.0, 0.0] };
        d = [w[0] - p[0], w[1] - p[1]];
        dist = libm::hypot(d[0], d[1]);
        if dist == 0.0 {
            return [0.0, 0.0];
        }
        ease_toward(d, dist, self.max_speed)
    }
}

/// The first cell `goal` accepts that Dijkstra from `from` settles on `paths` (nearest
/// first); `search` keeps its predecessors for `PathFinder::route`.
fn reach(
    paths: &PathFinder,
    search: &mut BestFirst,
    from: usize,
    goal: impl Fn(usize) -> bool,
) -> Option<usize> {
    let mut reached = None;
    paths.explore(from, search, |c, _| {
        if goal(c) {
            reached = Some(c);
        }
        reached.is_some()
    });
    reached
}

/// Where on `lane` (its y) the agent at `p` is, clamped to the lane.
fn along(lane: Lane, p: [f64; 2]) -> f64 {
    let (lo, hi) = (lane[0][1].min(lane[1][1]), lane[0][1].max(lane[1][1]));
    p[1].clamp(lo, hi)
}

/// The pieces of vertical `lane` that keep `margin` from every box in `boxes`, in the
/// lane's direction.
fn free_pieces(lane: Lane, boxes: &[Obstacle], margin: f64) -> Vec<Lane> {
    let x = lane[0][0];
    let mut spans: Vec<(f64, f64)> = boxes
        .iter()
        .filter_map(|o| {
            let [x0, y0, x1, y1] = o.bounds();
            let dx = (x0 - x).max(x - x1).max(0.0);
            (dx < margin).then(|| {
                let h = (margin * margin - dx * dx).sqrt();
                (y0 - h, y1 + h)
            })
        })
        .collect();
    let up = lane[1][1] >= lane[0][1];
    let (lo, hi) = if up { (lane[0][1], lane[1][1]) } else { (lane[1][1], lane[0][1]) };
    if spans.iter().all(|&(a, b)| b <= lo || a >= hi) {
        return vec![lane];
    }
    spans.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut pieces = Vec::new();
    let mut from = lo;
    for (a, b) in spans {
        if a > from {
            pieces.push((from, a.min(hi)));
        }
        from = from.max(b);
        if from >= hi {
            break;
        }
    }
    if from < hi {
        pieces.push((from, hi));
    }
    let mut lanes: Vec<Lane> = pieces
        .into_iter()
        .filter(|&(a, b)| b > a)
        .map(|(a, b)| if up { [[x, a], [x, b]] } else { [[x, b], [x, a]] })
        .collect();
    if !up {
        lanes.reverse();
    }
    lanes
}

impl Controller for OnlineLawnmower {
    fn on_failure(&mut self, agent: usize, view: &View) {
        // With local comms, no agent sees the failure; it infers it (`infer_failures`).
        if self.replan && self.believed_failed.is_none() {
            self.reassign(agent, view.working);
        }
    }

    /// A swap is planned for: its pieces are handed out with or without `replan`.
    fn on_leave(&mut self, agent: usize, view: &View) {
        if self.believed_failed.is_none() {
            self.reassign(agent, view.working);
        }
    }

    /// Back from a swap, it takes the half of the pieces left to the busiest teammate on
    /// duty that lie farthest from that teammate.
    fn on_rejoin(&mut self, agent: usize, view: &View) {
        let busiest = (0..self.sweepers.len())
            .filter(|&j| j != agent && view.working[j])
            .max_by_key(|&j| (self.sweepers[j].todo.len(), std::cmp::Reverse(j)));
        let Some(j) = busiest.filter(|&j| self.sweepers[j].todo.len() > 1) else {
            return;
        };
        let at = view.positions[j];
        let near = |lane: &Lane| libm::hypot(lane[0][0] - at[0], lane[0][1] - at[1]);
        let todo = &mut self.sweepers[j].todo;
        todo.sort_by(|a, b| near(a).total_cmp(&near(b)));
        let taken = todo.split_off(todo.len() / 2);
        let s = &mut self.sweepers[agent];
        (s.todo, s.leg, s.next, s.lane) = (taken, Vec::new(), 0, None);
        s.stall = StallWatch::NEW;
    }

    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], _n: &mut ChaCha8Rng) {
        self.take_in_new_obstacles(view);
        self.infer_failures(view);
        let first = !self.started;
        self.started = true;
        for (a, &p) in view.positions.iter().enumerate() {
            if !view.working[a] {
                commands[a] = [0.0, 0.0];
                continue;
            }
            let s = &mut self.sweepers[a];
            if s.next >= s.leg.len() {
                if s.todo.is_empty() && self.repeat && !s.own.is_empty() {
                    let known: Vec<Obstacle> = view
                        .map_belief_of(a)
                        .map(|b| b.occupied_since(0).iter().map(|&c| b.cell_box(c)).collect())
                        .unwrap_or_default();
                    s.own.reverse();
                    let margin = self.margin;
                    s.todo = s.own.iter().flat_map(|&l| free_pieces(l, &known, margin)).collect();
                }
                self.next_leg(a, p, first);
            }
            commands[a] = self.fly(a, view);
        }
    }

    fn stats(&self) -> ControllerStats {
        ControllerStats { replans: self.replans, ..ControllerStats::default() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(x: f64, y: f64) -> Obstacle {
        Obstacle::Box { center: [x, y], size: [1.0, 1.0] }
    }

    #[test]
    fn a_lane_is_cut_round_the_boxes_that_block_it_and_kept_in_its_direction() {
        let up = [[2.5, 0.5], [2.5, 19.5]];
        assert_eq!(free_pieces(up, &[cell(4.5, 8.5)], 0.35), vec![up], "a box a column away");
        let cut = free_pieces(up, &[cell(2.5, 8.5), cell(2.5, 9.5), cell(2.5, 14.5)], 0.35);
        let ys: Vec<[f64; 2]> = cut.iter().map(|l| [l[0][1], l[1][1]]).collect();
        let expect = [[0.5, 7.65], [10.35, 13.65], [15.35, 19.5]];
        assert_eq!(ys.len(), 3);
        for (got, want) in ys.iter().zip(expect) {
            assert!((got[0] - want[0]).abs() < 1e-9 && (got[1] - want[1]).abs() < 1e-9, "{ys:?}");
        }
        let down = [[2.5, 19.5], [2.5, 0.5]];
        let back = free_pieces(down, &[cell(2.5, 8.5), cell(2.5, 9.5), cell(2.5, 14.5)], 0.35);
        let reversed: Vec<Lane> = cut.iter().rev().map(|l| [l[1], l[0]]).collect();
        assert_eq!(back, reversed);
        assert!(free_pieces(up, &[Obstacle::Box { center: [2.5, 10.0], size: [1.0, 20.0] }], 0.35)
            .is_empty());
    }
}
