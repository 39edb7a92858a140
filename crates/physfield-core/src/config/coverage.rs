//! The coverage grid (`[coverage]`).

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CoverageConfig {
    /// Side of a square coverage cell, metres.
    pub cell: f64,
    /// A cell is covered when its centre is within this distance of an agent; 0 = the cell
    /// under the agent centre.
    pub sensor_radius: f64,
}

impl Default for CoverageConfig {
    fn default() -> Self {
        Self { cell: 1.0, sensor_radius: 0.0 }
    }
}

/// Most generators or coverage cells one episode may have (keeps memory bounded).
pub const MAX_GRID_CELLS: f64 = 1.0e6;
