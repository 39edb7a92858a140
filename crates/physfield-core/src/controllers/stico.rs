//! StiCo (Ranjbar-Sahraei, Weiss and Nakisaee, "A multi-robot coverage approach based on
//! stigmergic communication", MATES 2012): each agent circles at full speed in a fixed
//! direction, marking its path with a pheromone trail. When the antenna ahead of it senses
//! another agent's trail (or a wall or obstacle) it reverses its circling direction, which
//! moves its circle elsewhere; marks evaporate after `trail_lifetime`.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{renew_marks, Controller, ControllerStats};
use crate::config::{Config, SticoConfig};
use crate::episode::{stream, whole_steps, Scenario, STREAM_CONTROLLER};

pub struct Stico<'a> {
    cfg: &'a Config,
    params: &'a SticoConfig,
    steps_per_drop: usize,
    /// Direction of travel of each agent, radians.
    headings: Vec<f64>,
    /// +1 counter-clockwise, −1 clockwise.
    turns: Vec<f64>,
    last_reversal: Vec<f64>,
    /// (x, y, owner, time dropped), oldest first.
    marks: Vec<(f64, f64, usize, f64)>,
    reversals: u32,
}

impl<'a> Stico<'a> {
    /// Random initial headings and circling directions, from the seed's controller stream.
    pub fn new(scn: &'a Scenario, seed: u64) -> Self {
        let cfg = &scn.config;
        let n = cfg.agents.count;
        let mut rng = stream(seed, STREAM_CONTROLLER);
        let headings = (0..n).map(|_| rng.random_range(0.0..std::f64::consts::TAU)).collect();
        let turns = (0..n).map(|_| if rng.random::<bool>() { 1.0 } else { -1.0 }).collect();
        Self {
            cfg,
            params: &cfg.controller.stico,
            steps_per_drop: whole_steps(cfg.controller.stico.drop_interval, cfg.episode.physics_dt),
            headings,
            turns,
            last_reversal: vec![f64::NEG_INFINITY; n],
            marks: Vec::new(),
            reversals: 0,
        }
    }

    /// Whether the antenna at `a` senses another agent's trail.
    fn senses_trail(&self, agent: usize, a: [f64; 2]) -> bool {
        let r2 = self.params.sense_radius * self.params.sense_radius;
        self.marks
            .iter()
            .any(|&(x, y, owner, _)| owner != agent && (x - a[0]).powi(2) + (y - a[1]).powi(2) < r2)
    }

    /// Whether the antenna at `a` is outside the area or inside an obstacle.
    fn senses_wall(&self, a: [f64; 2]) -> bool {
        let area = &self.cfg.area;
        let r = self.cfg.agents.radius;
        a[0] < r
            || a[1] < r
            || a[0] > area.width - r
            || a[1] > area.height - r
            || area.obstacles.iter().any(|o| o.distance(a) < r)
    }
}

impl Controller for Stico<'_> {
    fn before_step(&mut self, step: usize, t: f64, positions: &[[f64; 2]]) -> bool {
        if step % self.steps_per_drop == 0 {
            let lifetime = self.params.trail_lifetime;
            let fresh = positions.iter().enumerate().map(|(i, p)| (p[0], p[1], i, t));
            renew_marks(&mut self.marks, |m| t - m.3 < lifetime, fresh);
        }
        false
    }

    fn command(
        &mut self,
        t: f64,
        positions: &[[f64; 2]],
        commands: &mut [[f64; 2]],
        _n: &mut ChaCha8Rng,
    ) {
        let speed = self.cfg.agents.max_speed;
        let dt = self.cfg.episode.control_interval;
        for (i, &p) in positions.iter().enumerate() {
            self.headings[i] += self.turns[i] * speed / self.params.circle_radius * dt;
            let (sin, cos) = self.headings[i].sin_cos();
            let antenna =
                [p[0] + self.params.sense_distance * cos, p[1] + self.params.sense_distance * sin];
            if t - self.last_reversal[i] >= self.params.cooldown {
                let wall = self.senses_wall(antenna);
                if wall || self.senses_trail(i, antenna) {
                    self.turns[i] = -self.turns[i];
                    if wall {
                        // Turning the other way is not enough at a wall: head back inside.
                        self.headings[i] += std::f64::consts::PI;
                    }
                    self.last_reversal[i] = t;
                    self.reversals += 1;
                }
            }
            let (sin, cos) = self.headings[i].sin_cos();
            commands[i] = [speed * cos, speed * sin];
        }
    }

    fn stats(&self) -> ControllerStats {
        ControllerStats { reversals: self.reversals, pheromones: self.marks.len() as u32 }
    }
}
