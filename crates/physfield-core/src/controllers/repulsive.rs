//! Potential-field deployment after Howard, Matarić and Sukhatme, "Mobile sensor network
//! deployment using potential fields" (DARS 2002): every agent is pushed away from the
//! other agents and from walls and obstacles by 1/r² forces within its sensing range, and
//! the team spreads out until the forces balance. No noise: the method is deterministic.

use rand_chacha::ChaCha8Rng;

use super::{clip, Controller, Repulsion, View};
use crate::config::{Config, RepulsiveConfig};

pub struct Repulsive {
    params: RepulsiveConfig,
    width: f64,
    height: f64,
    max_speed: f64,
    repulsion: Repulsion,
}

impl Repulsive {
    pub fn new(cfg: &Config) -> Self {
        Self {
            params: cfg.controller.repulsive.clone(),
            width: cfg.area.width,
            height: cfg.area.height,
            max_speed: cfg.agents.max_speed,
            repulsion: Repulsion::default(),
        }
    }

    /// 1/r² push away from the nearest point `q` of a wall or obstacle.
    fn push_from(&self, p: [f64; 2], q: [f64; 2], force: &mut [f64; 2]) {
        let d = [p[0] - q[0], p[1] - q[1]];
        let r2 = d[0] * d[0] + d[1] * d[1];
        if r2 > 0.0 && r2 < self.params.range * self.params.range {
            let s = self.params.wall_gain / (r2 * r2.sqrt());
            force[0] += s * d[0];
            force[1] += s * d[1];
        }
    }
}

impl Controller for Repulsive {
    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], _n: &mut ChaCha8Rng) {
        let (positions, working) = (view.positions, view.working);
        let (range, gain) = (self.params.range, self.params.agent_gain);
        self.repulsion.prepare(positions, working, range);
        for (i, &p) in positions.iter().enumerate() {
            let mut f = self.repulsion.at(positions, working, i, range, gain);
            for wall in [[0.0, p[1]], [self.width, p[1]], [p[0], 0.0], [p[0], self.height]] {
                self.push_from(p, wall, &mut f);
            }
            for o in view.obstacles_near(i, p, self.params.range).iter() {
                self.push_from(p, o.nearest_point(p), &mut f);
            }
            let v = [self.params.velocity_scale * f[0], self.params.velocity_scale * f[1]];
            commands[i] = clip(v, self.max_speed);
        }
    }
}
