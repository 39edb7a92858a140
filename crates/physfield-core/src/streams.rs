//! The independent random streams of one episode, all from its seed, so that, say, a
//! change in the agent count leaves the initial field weights of a seed untouched. Every
//! stream of the core is named here.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub(crate) const STREAM_WEIGHTS: u64 = 0;
pub(crate) const STREAM_STARTS: u64 = 1;
pub(crate) const STREAM_NOISE: u64 = 2;
pub(crate) const STREAM_CONTROLLER: u64 = 3;
pub(crate) const STREAM_FAILURES: u64 = 4;
/// The episode's random obstacles (`area.random_obstacles`): episode seeds are map seeds.
pub(crate) const STREAM_MAP: u64 = 5;
/// Which messages are lost (`comms.loss`).
pub(crate) const STREAM_COMMS: u64 = 6;
/// The episode's floor plan (`area.random_rooms`): episode seeds are plan seeds.
pub(crate) const STREAM_ROOMS: u64 = 7;
/// The targets' starts, motion and detections (`[targets]`).
pub(crate) const STREAM_TARGETS: u64 = 8;
/// The gusts (`[wind]`).
pub(crate) const STREAM_WIND: u64 = 9;
/// The errors on the positions the controllers see (`[sensing.position]`).
pub(crate) const STREAM_POSITION: u64 = 10;

/// Stream `id` of episode `seed`.
pub(crate) fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    rng
}

/// A standard normal draw from `rng`: the first of a Box–Muller pair.
pub(crate) fn normal(rng: &mut ChaCha8Rng) -> f64 {
    normal_pair(rng)[0]
}

/// Two independent standard normal draws from `rng` (Box–Muller, the whole pair).
pub(crate) fn normal_pair(rng: &mut ChaCha8Rng) -> [f64; 2] {
    let u = 1.0 - rng.random::<f64>();
    let v = rng.random::<f64>();
    let (r, a) = (libm::sqrt(-2.0 * libm::log(u)), std::f64::consts::TAU * v);
    [r * libm::cos(a), r * libm::sin(a)]
}

/// A first-order Gauss–Markov (Ornstein–Uhlenbeck) process in the plane, sampled every
/// `dt`: standard deviation `sigma` when stationary, correlation time `tau`;
/// `x' = a x + sigma √(1−a²) n` with `a = e^(−dt/τ)`, exact at the sample instants for any
/// `dt`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct GaussMarkov {
    sigma: f64,
    a: f64,
    b: f64,
}

impl GaussMarkov {
    pub(crate) fn new(sigma: f64, tau: f64, dt: f64) -> Self {
        let a = libm::exp(-dt / tau);
        Self { sigma, a, b: sigma * libm::sqrt(1.0 - a * a) }
    }

    /// A draw from the stationary distribution on each axis: where the process starts.
    pub(crate) fn start(&self, rng: &mut ChaCha8Rng) -> [f64; 2] {
        let n = normal_pair(rng);
        [self.sigma * n[0], self.sigma * n[1]]
    }

    /// `x` one sample later, on each axis.
    pub(crate) fn next(&self, x: [f64; 2], rng: &mut ChaCha8Rng) -> [f64; 2] {
        let n = normal_pair(rng);
        [self.a * x[0] + self.b * n[0], self.a * x[1] + self.b * n[1]]
    }
}
