//! What the agents know of the obstacles (`[sensing]`).

use serde::{Deserialize, Serialize};

/// What the agents know of the obstacles (`[sensing]`, docs/maps.md#unknown-maps).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingConfig {
    /// `known`: every obstacle from the start (the paper's world); `sensed`: found in
    /// flight, within `range` and in line of sight.
    pub obstacles: SensedObstacles,
    /// How far an agent sees obstacles, metres.
    pub range: f64,
    /// The error on the positions the controllers see (`[sensing.position]`).
    pub position: PositionNoiseConfig,
}

/// The error on the positions the controllers and the network see, as a GPS fix has it
/// (`[sensing.position]`, docs/uavs.md#position-noise): fresh noise each fix plus a
/// slowly drifting bias, per agent, from the episode's seed. Coverage and physics keep the
/// true positions. All zero: none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositionNoiseConfig {
    /// Each fix's own error, metres (standard deviation per axis, drawn anew every control
    /// interval).
    pub sigma: f64,
    /// The drifting bias, metres (its standard deviation per axis: a first-order
    /// Gauss–Markov process).
    pub bias_sigma: f64,
    /// The bias's correlation time, seconds.
    pub bias_tau: f64,
}

impl Default for PositionNoiseConfig {
    fn default() -> Self {
        Self { sigma: 0.0, bias_sigma: 0.0, bias_tau: 60.0 }
    }
}

impl PositionNoiseConfig {
    /// Whether the controllers see anything but the true positions.
    pub fn is_on(&self) -> bool {
        self.sigma > 0.0 || self.bias_sigma > 0.0
    }
}

/// `sensing.obstacles`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensedObstacles {
    #[default]
    Known,
    Sensed,
}

impl Default for SensingConfig {
    fn default() -> Self {
        Self {
            obstacles: SensedObstacles::Known,
            range: 3.0,
            position: PositionNoiseConfig::default(),
        }
    }
}
