//! The episode (`[episode]`): duration, steps and when it stops.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// Simulated seconds.
    pub duration: f64,
    /// Rapier time step, s.
    pub physics_dt: f64,
    /// Seconds between agent velocity commands (and recorded samples).
    pub control_interval: f64,
    /// When the episode ends: at `duration`, or as soon as every target is found.
    pub stop: EpisodeStop,
}

/// `episode.stop`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EpisodeStop {
    #[default]
    Duration,
    AllFound,
}

impl Default for EpisodeConfig {
    fn default() -> Self {
        Self {
            duration: 120.0,
            physics_dt: 1.0 / 60.0,
            control_interval: 0.1,
            stop: EpisodeStop::Duration,
        }
    }
}

/// Most physics steps in one episode.
pub const MAX_PHYSICS_STEPS: f64 = 1.0e8;
