//! The independent random streams of one episode, all from its seed, so that, say, a
//! change in the agent count leaves the initial field weights of a seed untouched. Every
//! stream of the core is named here.

use rand::SeedableRng;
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

/// Stream `id` of episode `seed`.
pub(crate) fn stream(seed: u64, id: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(id);
    rng
}
