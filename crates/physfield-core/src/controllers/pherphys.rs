//! PherPhys (the paper's reference [4]): every agent drops a virtual pheromone at a fixed
//! interval; a pheromone's weight halves every `half_life` seconds and repels agents with
//! the generators' own kernel, 2·k·w·(p − g)/(|p − g|² + 1)², so its push tapers with
//! distance. The border ring keeps agents in as it does for the field controller; agents
//! also repel each other (Coulomb) and carry the same zero-mean noise. With a finite
//! `sense_range` an agent feels only the pheromones within that distance of it. With local
//! comms an agent feels the pheromones it dropped or heard of (`marks`).

use std::sync::Arc;

use rand_chacha::ChaCha8Rng;

use super::marks::Marks;
use super::{add, clip, scale, uniform_noise, Controller, ControllerStats, Repulsion, View};
use crate::comms::{Delivery, MARK_BYTES};
use crate::config::{CommsMode, PherphysConfig};
use crate::field;
use crate::scenario::{whole_steps, Scenario};

pub struct Pherphys {
    scn: Arc<Scenario>,
    params: PherphysConfig,
    steps_per_drop: usize,
    /// (x, y, time dropped, owner) of every live pheromone, oldest first: one list, or one
    /// per agent with local comms.
    marks: Marks<(f64, f64, f64, usize)>,
    /// Kernel input: the border ring, then the live pheromones of one list.
    xs: Vec<f64>,
    ys: Vec<f64>,
    ws: Vec<f64>,
    /// `ws` with the pheromones out of one agent's sense range set to zero.
    sensed: Vec<f64>,
    border: usize,
    repulsion: Repulsion,
}

/// w0 · 2^(−age / half_life).
fn decayed(params: &PherphysConfig, dropped: f64, t: f64) -> f64 {
    params.initial_weight * libm::pow(0.5, (t - dropped) / params.half_life)
}

impl Pherphys {
    pub fn new(scn: &Arc<Scenario>) -> Self {
        let cfg = &scn.config;
        let g = &scn.generators;
        let border = g.len() - g.interior;
        Self {
            scn: Arc::clone(scn),
            params: cfg.controller.pherphys.clone(),
            steps_per_drop: whole_steps(
                cfg.controller.pherphys.drop_interval,
                cfg.episode.physics_dt,
            ),
            marks: Marks::new(cfg.agents.count, cfg.comms.mode == CommsMode::Local),
            xs: g.xs[g.interior..].to_vec(),
            ys: g.ys[g.interior..].to_vec(),
            ws: g.weights[g.interior..].to_vec(),
            sensed: Vec::new(),
            border,
            repulsion: Repulsion::default(),
        }
    }

    /// Weight at time `t` of a pheromone dropped at `dropped`.
    pub fn weight(&self, dropped: f64, t: f64) -> f64 {
        decayed(&self.params, dropped, t)
    }

    /// Fills `sensed`: the border ring as it is, each pheromone's weight if it lies within
    /// `range` of `p`, else zero (a zero weight adds exactly nothing to the force).
    fn sensed_weights(&mut self, p: [f64; 2], range: f64) {
        self.sensed.clear();
        self.sensed.extend_from_slice(&self.ws[..self.border]);
        for j in self.border..self.ws.len() {
            let (dx, dy) = (self.xs[j] - p[0], self.ys[j] - p[1]);
            let inside = dx * dx + dy * dy <= range * range;
            self.sensed.push(if inside { self.ws[j] } else { 0.0 });
        }
    }

    /// The weights of all live pheromones agent 0 knows of at time `t`, oldest first.
    pub fn weights_at(&self, t: f64) -> Vec<f64> {
        self.marks.of(0).iter().map(|m| self.weight(m.2, t)).collect()
    }

    /// The kernel's input: the border ring, then list `list`'s pheromones at time `t`.
    fn load(&mut self, list: usize, t: f64) {
        self.xs.truncate(self.border);
        self.ys.truncate(self.border);
        self.ws.truncate(self.border);
        for &(x, y, dropped, _) in &self.marks.lists()[list] {
            self.xs.push(x);
            self.ys.push(y);
            self.ws.push(decayed(&self.params, dropped, t));
        }
    }
}

impl Controller for Pherphys {
    fn before_step(&mut self, view: &View) -> bool {
        let t = view.t;
        if view.step % self.steps_per_drop == 0 {
            // Only working agents drop pheromones.
            let fresh = view.positions.iter().enumerate().filter(|&(i, _)| view.working[i]);
            let fresh = fresh.map(|(i, p)| (i, (p[0], p[1], t, i)));
            let params = &self.params;
            self.marks.renew(|m| decayed(params, m.2, t) >= params.min_weight, fresh);
        }
        false
    }

    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], noise: &mut ChaCha8Rng) {
        let (t, positions) = (view.t, view.positions);
        let lists = self.marks.lists().len();
        if lists == 1 {
            self.load(0, t);
        }
        // A handle of its own: the loop below borrows `self` mutably.
        let scn = Arc::clone(&self.scn);
        let a = &scn.config.agents;
        let range = self.params.sense_range;
        self.repulsion.prepare(positions, view.working, a.repulsion_radius);
        for (i, &p) in positions.iter().enumerate() {
            if lists > 1 {
                self.load(self.marks.list_of(i), t);
            }
            let f = if range > 0.0 {
                self.sensed_weights(p, range);
                field::force(p, &self.xs, &self.ys, &self.sensed, self.scn.config.field.k)
            } else {
                field::force(p, &self.xs, &self.ys, &self.ws, self.scn.config.field.k)
            };
            let v = add(
                scale(f, a.velocity_scale),
                self.repulsion.at(positions, view.working, i, a.repulsion_radius, a.repulsion_gain),
            );
            commands[i] = clip(add(v, uniform_noise(noise, a.noise)), a.max_speed);
        }
    }

    fn exchange(&mut self, deliveries: &[Delivery]) {
        self.marks.merge(deliveries);
    }

    fn message_bytes(&self, agent: usize) -> u64 {
        MARK_BYTES * self.marks.of(agent).len() as u64
    }

    fn stats(&self) -> ControllerStats {
        ControllerStats { pheromones: self.marks.count() as u32, ..Default::default() }
    }
}
