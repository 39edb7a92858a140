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
        Self { obstacles: SensedObstacles::Known, range: 3.0 }
    }
}
