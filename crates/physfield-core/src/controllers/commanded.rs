//! Agents commanded from outside (an RL policy per agent): each velocity command, clipped
//! to `max_speed`, held until the next one. No field, no noise, no repulsion.

use rand_chacha::ChaCha8Rng;

use super::{clip, Controller, Steering, View};
use crate::config::Config;

pub struct Commanded {
    velocities: Vec<[f64; 2]>,
    max_speed: f64,
}

impl Commanded {
    /// Every agent hovers until it is first commanded.
    pub fn new(cfg: &Config, agents: usize) -> Self {
        Self { velocities: vec![[0.0; 2]; agents], max_speed: cfg.agents.max_speed }
    }
}

impl Controller for Commanded {
    fn steer(&mut self, steering: Steering) {
        if let Steering::Velocities(v) = steering {
            self.velocities.copy_from_slice(v);
        }
    }

    fn command(&mut self, _view: &View, commands: &mut [[f64; 2]], _noise: &mut ChaCha8Rng) {
        for (c, v) in commands.iter_mut().zip(&self.velocities) {
            *c = clip(*v, self.max_speed);
        }
    }
}
