//! Targets to find (`[targets]`): how many, how they move, how they are seen.

use serde::{Deserialize, Serialize};

/// Targets to find (`[targets]`, docs/targets.md): none by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TargetsConfig {
    /// How many targets; 0: none (the coverage world).
    pub count: usize,
    /// How they move.
    pub motion: TargetMotion,
    /// Their speed, m/s (a random walk's, an evasive target's flight, and the drift's
    /// wander on top of it).
    pub speed: f64,
    /// The drift's velocity, m/s.
    pub drift: [f64; 2],
    /// An evasive target flees the nearest working agent within this distance, metres.
    pub wariness: f64,
    /// Whether the belief predicts an evasive target's flight (away from the nearest
    /// working agent within `wariness`), not a random walk at its speed.
    pub predict_flight: bool,
    /// The chance per second that an agent whose footprint holds a target detects it.
    pub detect_probability: f64,
    /// Where they start: uniform over the free area, or a Gaussian around `center`.
    pub prior: TargetPrior,
    /// The Gaussian prior's centre, metres.
    pub center: [f64; 2],
    /// The Gaussian prior's standard deviation per axis, metres.
    pub sigma: f64,
    /// What the `detection` fitness adds to the duration for a target never found, seconds.
    pub miss_penalty: f64,
}

/// `targets.motion`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetMotion {
    /// They stay where they start.
    #[default]
    Static,
    /// Straight legs at `speed`, each in a new uniform direction (one second each on
    /// average).
    RandomWalk,
    /// The `drift` velocity, plus a random walk at `speed`.
    Drift,
    /// Away from the nearest working agent within `wariness` at `speed`; else a random walk.
    Evasive,
}

/// `targets.prior`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetPrior {
    #[default]
    Uniform,
    Gaussian,
}

impl Default for TargetsConfig {
    fn default() -> Self {
        Self {
            count: 0,
            motion: TargetMotion::Static,
            speed: 0.2,
            drift: [0.0, 0.0],
            wariness: 3.0,
            predict_flight: false,
            detect_probability: 0.9,
            prior: TargetPrior::Uniform,
            center: [10.0, 10.0],
            sigma: 3.0,
            miss_penalty: 60.0,
        }
    }
}
