//! The cyclic patrol (Chevaleyre 2004), the best known strategy for the worst idleness:
//! one closed tour through every coverable cell, the agents spaced evenly along it, all
//! flying it the same way. A place then waits at most the tour's length over the team's
//! speed, L/(k·v), between two visits.
//!
//! In an open area the tour is a comb: lanes a sensor width apart swept back and forth,
//! their turns one lane in from a wall, and back along that wall to the start, so no leg
//! meets another head on (an even number of lanes, across or up the area; with both counts
//! odd, as on a map, the closed sweep below). On a map the tour is the lawnmower's sweep
//! for a team of one (the cell decomposition and its paths), closed by the flight from its
//! end back to its start. At the start each agent flies to its own
//! slot, the slots L/k apart along the tour, placed where the team's flights there are
//! shortest. On the tour an agent flies at full speed unless the teammate ahead of it is
//! nearer than L/k along the tour, when it slows in proportion: no agent can fly faster
//! than full speed, so the gaps even out by waiting. When an agent fails the others space
//! themselves out again by the same rule, over those still working. With local comms an
//! agent knows its teammates where it last heard of them, and a teammate unheard of for
//! `comms.failure_timeout` as failed.

use rand_chacha::ChaCha8Rng;

use super::lawnmower::{lane_spacing, whole_sweep, Planner};
use super::waypoints::{arrival_radius, ease_toward, StallWatch};
use super::{Controller, View};
use crate::config::{CommsMode, Config, Partition};
use crate::map::Map;

/// The slowest an agent flies to let the gap ahead of it grow, as a share of full speed:
/// agents that start bunched spread out without stopping.
const MIN_SPEED_SHARE: f64 = 0.25;
/// How hard an agent slows for the gap ahead of it falling short of the even spacing: by
/// this times the shortfall's share of the spacing.
const SPACING_GAIN: f64 = 3.0;
/// Slot placements tried at the start, spread evenly over the tour.
const PLACEMENTS: usize = 256;
/// A teammate this near, metres, is what an agent stalled on its waypoint steps aside from.
const BLOCK_RADIUS: f64 = 1.0;

pub struct CyclicPatrol {
    /// The tour's waypoints; the last leads back to the first.
    tour: Vec<[f64; 2]>,
    /// The distance along the tour to each waypoint from the first.
    arc: Vec<f64>,
    length: f64,
    planner: Option<Planner>,
    /// Per agent: the waypoints of its flight to its slot, and the next one of them.
    entry: Vec<Vec<[f64; 2]>>,
    entry_next: Vec<usize>,
    /// Its slot's place along the tour: where it counts as being until it is on the tour.
    slot: Vec<f64>,
    /// The next tour waypoint of an agent on the tour.
    next: Vec<usize>,
    stall: Vec<StallWatch>,
    local: bool,
    max_speed: f64,
    arrival_radius: f64,
}

impl CyclicPatrol {
    pub fn new(cfg: &Config, starts: &[[f64; 2]], map: &Map) -> Self {
        let cp = &cfg.controller.cyclic_patrol;
        // The lawnmower's sweep for one agent, with the patrol's own spacing and arrival.
        let mut one = cfg.clone();
        one.controller.lawnmower.lane_spacing = cp.lane_spacing;
        one.controller.lawnmower.arrival_radius = cp.arrival_radius;
        one.controller.lawnmower.replan = false;
        one.controller.lawnmower.repeat = false;
        one.controller.lawnmower.partition = Partition::Strips;
        one.comms.mode = CommsMode::Global;
        let comb = match map.obstacles.is_empty() {
            true => comb(cfg.area.width, cfg.area.height, lane_spacing(&one)),
            false => None,
        };
        let (tour, planner) = match comb {
            Some(tour) => (tour, None),
            None => {
                let (mut tour, planner) = whole_sweep(&one, map);
                if let (Some(p), Some(&last), Some(&first)) = (&planner, tour.last(), tour.first())
                {
                    let back = p.path(last, first);
                    tour.extend_from_slice(&back[..back.len().saturating_sub(1)]);
                }
                (tour, planner)
            }
        };
        let mut arc = Vec::with_capacity(tour.len());
        let mut length = 0.0;
        for (i, &p) in tour.iter().enumerate() {
            if i > 0 {
                length += dist(tour[i - 1], p);
            }
            arc.push(length);
        }
        if let (Some(&last), Some(&first)) = (tour.last(), tour.first()) {
            length += dist(last, first);
        }
        let n = starts.len();
        let mut patrol = Self {
            tour,
            arc,
            length,
            planner,
            entry: vec![Vec::new(); n],
            entry_next: vec![0; n],
            slot: vec![0.0; n],
            next: vec![0; n],
            stall: vec![StallWatch::NEW; n],
            local: cfg.comms.mode == CommsMode::Local,
            max_speed: cfg.agents.max_speed,
            arrival_radius: arrival_radius(cfg, cp.arrival_radius),
        };
        patrol.place(starts);
        patrol
    }

    /// Gives each agent its slot: the slots L/k apart, taken in the order the agents'
    /// nearest places on the tour come in, at the offset whose flights there are shortest.
    fn place(&mut self, starts: &[[f64; 2]]) {
        let n = starts.len();
        if self.tour.is_empty() || n == 0 {
            return;
        }
        let spacing = self.length / n as f64;
        let nearest: Vec<f64> = starts.iter().map(|&p| self.project(p)).collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| nearest[a].total_cmp(&nearest[b]));
        // Offsets: the evenly spread ones, and each that puts an agent on its nearest place.
        let spread = (0..PLACEMENTS).map(|i| self.length * i as f64 / PLACEMENTS as f64);
        let own = order.iter().enumerate().map(|(r, &a)| nearest[a] - r as f64 * spacing);
        let cost = |offset: f64| -> f64 {
            let slot = |r: usize| (offset + r as f64 * spacing).rem_euclid(self.length);
            order.iter().enumerate().map(|(r, &a)| dist(starts[a], self.at(slot(r)).0)).sum()
        };
        let mut best = (f64::INFINITY, 0.0);
        for offset in spread.chain(own) {
            let c = cost(offset);
            if c < best.0 {
                best = (c, offset);
            }
        }
        for (r, &a) in order.iter().enumerate() {
            let s = (best.1 + r as f64 * spacing).rem_euclid(self.length);
            let (point, next) = self.at(s);
            self.slot[a] = s;
            self.next[a] = next;
            self.entry[a] = match &self.planner {
                Some(planner) => planner.path(starts[a], point),
                None => vec![point],
            };
        }
    }

    /// The place `s` along the tour, and the index of the waypoint after it.
    fn at(&self, s: f64) -> ([f64; 2], usize) {
        let m = self.tour.len();
        let i = self.arc.partition_point(|&a| a <= s).max(1) - 1;
        let (a, b) = (self.tour[i], self.tour[(i + 1) % m]);
        let end = if i + 1 < m { self.arc[i + 1] } else { self.length };
        let span = end - self.arc[i];
        let f = if span > 0.0 { ((s - self.arc[i]) / span).clamp(0.0, 1.0) } else { 0.0 };
        ([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])], (i + 1) % m)
    }

    /// The place along the tour nearest `p`.
    fn project(&self, p: [f64; 2]) -> f64 {
        let m = self.tour.len();
        let mut best = (f64::INFINITY, 0.0);
        for i in 0..m {
            let (a, b) = (self.tour[i], self.tour[(i + 1) % m]);
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len2 = dx * dx + dy * dy;
            let f = if len2 > 0.0 {
                (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = dist(p, [a[0] + f * dx, a[1] + f * dy]);
            if d < best.0 {
                best = (d, self.arc[i] + f * len2.sqrt());
            }
        }
        best.1
    }

    /// Where agent `i`, at `p`, is along the tour: its slot until it is on it.
    fn place_of(&self, i: usize, p: [f64; 2]) -> f64 {
        if self.entry_next[i] < self.entry[i].len() {
            return self.slot[i];
        }
        let next = self.next[i];
        let end = if next == 0 { self.length } else { self.arc[next] };
        (end - dist(p, self.tour[next])).rem_euclid(self.length)
    }

    /// The share of full speed agent `i` flies at: the gap to the teammate ahead over the
    /// even spacing, among the teammates it believes working.
    fn speed_share(&self, i: usize, view: &View) -> f64 {
        let me = self.place_of(i, view.positions[i]);
        let mut team = 1usize;
        let mut ahead = f64::INFINITY;
        for j in (0..view.positions.len()).filter(|&j| j != i) {
            let s = match (self.local, view.beliefs) {
                (true, Some(beliefs)) => {
                    if beliefs.believes_failed(i, j, view.t) {
                        continue;
                    }
                    self.project(beliefs.heard(i, j).at)
                }
                _ if !view.working[j] => continue,
                _ => self.place_of(j, view.positions[j]),
            };
            team += 1;
            // A teammate at the same place is ahead of the one of higher index.
            let gap = (s - me).rem_euclid(self.length);
            let gap = if gap == 0.0 && j < i { self.length } else { gap };
            ahead = ahead.min(gap);
        }
        if team == 1 {
            return 1.0;
        }
        let short = 1.0 - ahead / (self.length / team as f64);
        (1.0 - SPACING_GAIN * short).clamp(MIN_SPEED_SHARE, 1.0)
    }
}

/// The comb tour of an open `width` × `height` area, lanes about `spacing` apart: up and
/// down an even number of lanes, their lower turns one lane above the bottom wall, then
/// back along that wall (or the same across the area, when only the rows are even); `None`
/// when neither count is even, or there are fewer than two of either.
fn comb(width: f64, height: f64, spacing: f64) -> Option<Vec<[f64; 2]>> {
    let count = |side: f64| (side / spacing).round().max(1.0) as usize;
    let (columns, rows) = (count(width), count(height));
    let across = |lanes: usize, along: usize, lane_side: f64, along_side: f64| {
        let (lane, row) = (lane_side / lanes as f64, along_side / along as f64);
        let x = |i: usize| (i as f64 + 0.5) * lane;
        let (back, low, high) = (0.5 * row, 1.5 * row, along_side - 0.5 * row);
        let mut points = Vec::with_capacity(2 * lanes + 2);
        for i in 0..lanes {
            let (a, b) = if i % 2 == 0 { (low, high) } else { (high, low) };
            points.extend([[x(i), a], [x(i), b]]);
        }
        points.extend([[x(lanes - 1), back], [x(0), back]]);
        points
    };
    if columns >= 2 && rows >= 2 && columns % 2 == 0 {
        Some(across(columns, rows, width, height))
    } else if columns >= 2 && rows >= 2 && rows % 2 == 0 {
        // The same with x and y swapped: lanes across the area, back along the left wall.
        Some(across(rows, columns, height, width).into_iter().map(|[u, v]| [v, u]).collect())
    } else {
        None
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    libm::hypot(a[0] - b[0], a[1] - b[1])
}

/// Whether a working teammate of agent `i` is within `BLOCK_RADIUS`: what stalls an agent
/// on a leg a teammate flies the other way.
fn teammate_near(view: &View, i: usize) -> bool {
    let p = view.positions[i];
    (0..view.positions.len())
        .any(|j| j != i && view.working[j] && dist(p, view.positions[j]) < BLOCK_RADIUS)
}

/// Full speed toward `q` from `p` at `speed`, or, when `aside`, to the right of it: two
/// agents that meet head on both keep right, and pass.
fn toward(p: [f64; 2], q: [f64; 2], speed: f64, aside: bool) -> [f64; 2] {
    let d = dist(p, q);
    if d == 0.0 {
        return [0.0, 0.0];
    }
    let v = ease_toward([q[0] - p[0], q[1] - p[1]], d, speed);
    if aside {
        [v[1], -v[0]]
    } else {
        v
    }
}

impl Controller for CyclicPatrol {
    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], _noise: &mut ChaCha8Rng) {
        if self.tour.is_empty() {
            commands.fill([0.0, 0.0]);
            return;
        }
        let m = self.tour.len();
        for (i, &p) in view.positions.iter().enumerate() {
            if !view.working[i] {
                continue;
            }
            // A waypoint an agent gains nothing on for a while is passed over, unless a
            // teammate is in the way: then it steps aside.
            let mut aside = false;
            // On the way to its slot: full speed, waypoint by waypoint.
            let entering = self.entry_next[i] < self.entry[i].len();
            while let Some(&q) = self.entry[i].get(self.entry_next[i]) {
                // Watched under an index no tour waypoint has.
                let watched = usize::MAX - self.entry_next[i];
                let d = dist(p, q);
                if d >= self.arrival_radius && !self.stall[i].stalled(watched, d, view.t) {
                    break;
                }
                if d >= self.arrival_radius && teammate_near(view, i) {
                    aside = true;
                    break;
                }
                self.entry_next[i] += 1;
            }
            if let Some(&q) = self.entry[i].get(self.entry_next[i]) {
                commands[i] = toward(p, q, self.max_speed, aside);
                continue;
            }
            if entering {
                self.stall[i] = StallWatch::NEW;
            }
            // On the tour.
            for _ in 0..m {
                let q = self.tour[self.next[i]];
                let d = dist(p, q);
                if d >= self.arrival_radius && !self.stall[i].stalled(self.next[i], d, view.t) {
                    break;
                }
                if d >= self.arrival_radius && teammate_near(view, i) {
                    aside = true;
                    break;
                }
                self.next[i] = (self.next[i] + 1) % m;
            }
            let speed = self.max_speed * self.speed_share(i, view);
            commands[i] = toward(p, self.tour[self.next[i]], speed, aside);
        }
    }
}
