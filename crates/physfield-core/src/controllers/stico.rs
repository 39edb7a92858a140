//! StiCo (Ranjbar-Sahraei, Weiss and Nakisaee, "A multi-robot coverage approach based on
//! stigmergic communication", MATES 2012): each agent circles at full speed in a fixed
//! direction, marking its path with a pheromone trail that evaporates after
//! `trail_lifetime`. Two antennas reach `sense_distance` ahead, `antenna_angle` to either
//! side of the heading: an inner one toward the circle's centre and an outer one away from
//! it. When the inner antenna senses another agent's trail, the agent reverses its circling
//! direction: at the same point and heading it now turns the other way, onto the tangent
//! circle on the far side, away from the trail. A trail sensed by the outer antenna only is
//! outside the agent's circle already, and changes nothing.
//!
//! At a wall or obstacle the agent turns back like a billiard ball: the heading's normal
//! component is reversed and so is the circling direction, the mirror image of the circle
//! it was on, so it moves away from the wall instead of running along it.
//!
//! With local comms an agent's antennas sense the trails it knows of: its own, and those
//! it heard of (`marks`).

use std::sync::Arc;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::marks::Marks;
use super::{reflect_off_walls, turn_margin, Controller, ControllerStats, View};
use crate::comms::{Delivery, MARK_BYTES};
use crate::config::{CommsMode, Config, SticoConfig};
use crate::neighbours::NeighbourGrid;
use crate::scenario::{whole_steps, Scenario};
use crate::streams::{stream, STREAM_CONTROLLER};

pub struct Stico {
    scn: Arc<Scenario>,
    params: SticoConfig,
    radius: f64,
    margin: f64,
    steps_per_drop: usize,
    /// Direction of travel of each agent, radians.
    headings: Vec<f64>,
    /// +1 counter-clockwise, −1 clockwise.
    turns: Vec<f64>,
    last_reversal: Vec<f64>,
    /// (x, y, owner, time dropped), oldest first: one list, or one per agent with local
    /// comms.
    marks: Marks<Mark>,
    /// Each list's marks binned by place once there are many, rebuilt after each drop or
    /// exchange: an antenna then looks at the marks near it, not at all of them (the same
    /// answer).
    mark_grids: Vec<Option<NeighbourGrid>>,
    grid_stale: bool,
    near: Vec<u32>,
    reversals: u32,
}

type Mark = (f64, f64, usize, f64);

/// Trails at least this long are searched through a neighbour grid.
const MARK_GRID_FROM: usize = 4096;

/// Whether an antenna at `a` senses a mark of another agent's trail within `radius`: by
/// scanning every mark, or those the grid holds near `a`.
fn senses_trail(
    marks: &[Mark],
    grid: Option<&NeighbourGrid>,
    radius: f64,
    agent: usize,
    a: [f64; 2],
    near: &mut Vec<u32>,
) -> bool {
    let r2 = radius * radius;
    let hit =
        |&(x, y, owner, _): &Mark| owner != agent && (x - a[0]).powi(2) + (y - a[1]).powi(2) < r2;
    match grid {
        None => marks.iter().any(hit),
        Some(grid) => {
            grid.near(a, radius, near);
            near.iter().any(|&j| hit(&marks[j as usize]))
        }
    }
}

/// The circle radius: the configured one, or (0) the radius at which the team's circles
/// tile the area, each filling a square of area / agents.
pub fn circle_radius(cfg: &Config) -> f64 {
    let st = &cfg.controller.stico;
    if st.circle_radius > 0.0 {
        st.circle_radius
    } else {
        (cfg.area.width * cfg.area.height / cfg.agents.count as f64).sqrt() / 2.0
    }
}

impl Stico {
    /// Random initial headings and circling directions, from the seed's controller stream.
    pub fn new(scn: &Arc<Scenario>, seed: u64) -> Self {
        let cfg = &scn.config;
        let n = cfg.agents.count;
        let mut rng = stream(seed, STREAM_CONTROLLER);
        let headings = (0..n).map(|_| rng.random_range(0.0..std::f64::consts::TAU)).collect();
        let turns = (0..n).map(|_| if rng.random::<bool>() { 1.0 } else { -1.0 }).collect();
        Self {
            scn: Arc::clone(scn),
            params: cfg.controller.stico.clone(),
            radius: circle_radius(cfg),
            margin: turn_margin(cfg),
            steps_per_drop: whole_steps(cfg.controller.stico.drop_interval, cfg.episode.physics_dt),
            headings,
            turns,
            last_reversal: vec![f64::NEG_INFINITY; n],
            marks: Marks::new(n, cfg.comms.mode == CommsMode::Local),
            mark_grids: Vec::new(),
            grid_stale: false,
            near: Vec::new(),
            reversals: 0,
        }
    }

    /// Where agent `i` at `p` has its inner antenna (toward its circle's centre).
    fn inner_antenna(&self, i: usize, p: [f64; 2]) -> [f64; 2] {
        let a = self.headings[i] + self.turns[i] * self.params.antenna_angle.to_radians();
        let d = self.params.sense_distance;
        [p[0] + d * libm::cos(a), p[1] + d * libm::sin(a)]
    }

    /// Test hook: point agent `i` along `heading` (radians), circling `turn` (±1).
    #[cfg(test)]
    fn set_heading(&mut self, i: usize, heading: f64, turn: f64) {
        self.headings[i] = heading;
        self.turns[i] = turn;
    }
}

impl Controller for Stico {
    fn before_step(&mut self, view: &View) -> bool {
        let t = view.t;
        if view.step % self.steps_per_drop == 0 {
            let lifetime = self.params.trail_lifetime;
            let working = view.working;
            let fresh = view.positions.iter().enumerate().filter(|&(i, _)| working[i]);
            let fresh = fresh.map(|(i, p)| (i, (p[0], p[1], i, t)));
            self.marks.renew(|m| t - m.3 < lifetime, fresh);
            self.grid_stale = true;
        }
        false
    }

    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], _n: &mut ChaCha8Rng) {
        let (t, positions) = (view.t, view.positions);
        let speed = self.scn.config.agents.max_speed;
        let dt = self.scn.config.episode.control_interval;
        let radius = self.params.sense_radius;
        let lists = self.marks.lists();
        self.mark_grids.resize_with(lists.len(), || None);
        if self.grid_stale {
            self.grid_stale = false;
            for (list, grid) in lists.iter().zip(&mut self.mark_grids) {
                *grid = (list.len() >= MARK_GRID_FROM).then(|| {
                    let points: Vec<[f64; 2]> = list.iter().map(|m| [m.0, m.1]).collect();
                    let mut grid = grid.take().unwrap_or_default();
                    // Cells of a metre at least: few enough to rebuild at every drop.
                    grid.rebuild(&points, |_| true, radius.max(1.0));
                    grid
                });
            }
        }
        for (i, &p) in positions.iter().enumerate() {
            self.headings[i] += self.turns[i] * speed / self.radius * dt;
            let h = [libm::cos(self.headings[i]), libm::sin(self.headings[i])];
            let obstacles = view.obstacles_near(i, p, self.margin);
            let back = reflect_off_walls(&self.scn.config, &obstacles, p, h, self.margin);
            if back != h {
                self.headings[i] = libm::atan2(back[1], back[0]);
                self.turns[i] = -self.turns[i];
            } else if t - self.last_reversal[i] >= self.params.cooldown && {
                let antenna = self.inner_antenna(i, p);
                let list = self.marks.list_of(i);
                let (marks, grid) = (&self.marks.lists()[list], self.mark_grids[list].as_ref());
                senses_trail(marks, grid, radius, i, antenna, &mut self.near)
            } {
                self.turns[i] = -self.turns[i];
                self.last_reversal[i] = t;
                self.reversals += 1;
            }
            let a = self.headings[i];
            commands[i] = [speed * libm::cos(a), speed * libm::sin(a)];
        }
    }

    fn exchange(&mut self, deliveries: &[Delivery]) {
        if !deliveries.is_empty() {
            self.marks.merge(deliveries);
            self.grid_stale = true;
        }
    }

    fn message_bytes(&self, agent: usize) -> u64 {
        MARK_BYTES * self.marks.of(agent).len() as u64
    }

    fn stats(&self) -> ControllerStats {
        ControllerStats {
            reversals: self.reversals,
            pheromones: self.marks.count() as u32,
            ..ControllerStats::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agents::Swarm;
    use crate::config::ControllerKind;

    #[test]
    fn an_agent_heading_into_a_wall_turns_away_from_it() {
        // 0.5 m from the left wall, flying straight at it, circling either way.
        for turn in [1.0, -1.0] {
            let mut cfg = Config::default();
            cfg.controller.kind = ControllerKind::Stico;
            cfg.agents.count = 1;
            let start = [0.5, 10.0];
            cfg.agents.start_positions = Some(vec![start]);
            let scn = Scenario::new(cfg).unwrap();
            let mut stico = Stico::new(&scn, 0);
            stico.set_heading(0, std::f64::consts::PI, turn);
            let mut swarm = Swarm::new(&scn.config, &[start]);
            let (mut p, mut cmd) = (vec![start], vec![[0.0; 2]]);
            let mut noise = stream(0, 99);
            let dt = scn.config.episode.physics_dt;
            let steps_per_control = whole_steps(scn.config.episode.control_interval, dt);
            let mut farthest = 0.0f64;
            let grid = scn.fixed_map.grid.clone();
            for step in 0..whole_steps(5.0, dt) {
                let t = step as f64 * dt;
                let view = View::of_team(step, t, &p, &[true], &grid, &scn.fixed_map);
                stico.before_step(&view);
                if step % steps_per_control == 0 {
                    stico.command(&view, &mut cmd, &mut noise);
                }
                swarm.step(&cmd);
                swarm.positions(&mut p);
                farthest = farthest.max(p[0][0]);
            }
            assert!(farthest > 1.5, "turn {turn}: at most {farthest} m from the wall");
        }
    }

    #[test]
    fn the_mark_grid_senses_exactly_the_marks_a_scan_senses() {
        use rand::SeedableRng;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let marks: Vec<Mark> = (0..5000)
            .map(|k| (rng.random_range(0.0..40.0), rng.random_range(0.0..40.0), k % 7, 0.0))
            .collect();
        let points: Vec<[f64; 2]> = marks.iter().map(|m| [m.0, m.1]).collect();
        let mut grid = NeighbourGrid::default();
        grid.rebuild(&points, |_| true, 0.3);
        let mut near = Vec::new();
        let mut hits = 0;
        for k in 0..20_000 {
            let a = [rng.random_range(-1.0..41.0), rng.random_range(-1.0..41.0)];
            let (agent, r) = (k % 7, [0.3, 0.05, 1.0][k % 3]);
            let scan = senses_trail(&marks, None, r, agent, a, &mut near);
            assert_eq!(senses_trail(&marks, Some(&grid), r, agent, a, &mut near), scan);
            hits += usize::from(scan);
        }
        assert!(hits > 1000 && hits < 19_000, "{hits}");
    }

    #[test]
    fn the_default_radius_tiles_the_area() {
        let cfg = Config::default();
        // 5 agents on 20 m × 20 m: squares of 80 m², circles of radius √80 / 2.
        assert!((circle_radius(&cfg) - 80f64.sqrt() / 2.0).abs() < 1e-12);
    }
}
