//! The honest floor: every agent flies at `max_speed` and jitters its heading by
//! N(0, `turn_sigma`) every control interval (a correlated random walk), turning back off
//! walls and obstacles as a billiard ball does. With `levy = true` it is a Lévy walk
//! instead: straight flights whose lengths follow p(l) ∝ l^−μ, each in a fresh uniformly
//! random direction. No sensing of coverage or of other agents.

use std::sync::Arc;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{reflect_off_walls, turn_margin, Controller, View};
use crate::config::CorrelatedWalkConfig;
use crate::scenario::Scenario;
use crate::streams::{stream, STREAM_CONTROLLER};

pub struct CorrelatedWalk {
    scn: Arc<Scenario>,
    params: CorrelatedWalkConfig,
    /// Unit heading of each agent.
    headings: Vec<[f64; 2]>,
    /// Lévy walk: metres left in each agent's current flight.
    flight_left: Vec<f64>,
    rng: ChaCha8Rng,
    margin: f64,
}

/// A standard normal draw (Box–Muller), with libm so every platform gives the same bits.
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // in (0, 1]: ln is finite
    let u2: f64 = rng.random();
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(std::f64::consts::TAU * u2)
}

fn uniform_heading(rng: &mut ChaCha8Rng) -> [f64; 2] {
    let a = rng.random_range(0.0..std::f64::consts::TAU);
    [libm::cos(a), libm::sin(a)]
}

impl CorrelatedWalk {
    /// Uniformly random initial headings (and first Lévy flights) from the seed's
    /// controller stream.
    pub fn new(scn: &Arc<Scenario>, seed: u64) -> Self {
        let cfg = &scn.config;
        let params = cfg.controller.correlated_walk.clone();
        let mut rng = stream(seed, STREAM_CONTROLLER);
        let n = cfg.agents.count;
        let headings: Vec<[f64; 2]> = (0..n).map(|_| uniform_heading(&mut rng)).collect();
        let mut walk = Self {
            scn: Arc::clone(scn),
            params,
            headings,
            flight_left: vec![0.0; n],
            rng,
            margin: turn_margin(cfg),
        };
        if walk.params.levy {
            for i in 0..n {
                walk.flight_left[i] = walk.flight_length();
            }
        }
        walk
    }

    /// A Lévy flight length: Pareto with density ∝ l^−μ above the shortest flight.
    fn flight_length(&mut self) -> f64 {
        let u: f64 = 1.0 - self.rng.random::<f64>();
        self.params.levy_min_flight * libm::pow(u, -1.0 / (self.params.levy_mu - 1.0))
    }

    fn turn(&mut self, i: usize) {
        let [hx, hy] = self.headings[i];
        let angle = self.params.turn_sigma.to_radians() * standard_normal(&mut self.rng);
        let (s, c) = (libm::sin(angle), libm::cos(angle));
        self.headings[i] = [c * hx - s * hy, s * hx + c * hy];
    }
}

impl Controller for CorrelatedWalk {
    fn command(&mut self, view: &View, commands: &mut [[f64; 2]], _n: &mut ChaCha8Rng) {
        let positions = view.positions;
        let speed = self.scn.config.agents.max_speed;
        let step = speed * self.scn.config.episode.control_interval;
        for (i, &p) in positions.iter().enumerate() {
            if self.params.levy {
                self.flight_left[i] -= step;
                if self.flight_left[i] <= 0.0 {
                    self.headings[i] = uniform_heading(&mut self.rng);
                    self.flight_left[i] = self.flight_length();
                }
            } else {
                self.turn(i);
            }
            let obstacles = view.obstacles_near(i, p, self.margin);
            self.headings[i] =
                reflect_off_walls(&self.scn.config, &obstacles, p, self.headings[i], self.margin);
            let [hx, hy] = self.headings[i];
            commands[i] = [speed * hx, speed * hy];
        }
    }
}
