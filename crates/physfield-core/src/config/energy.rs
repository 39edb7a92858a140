//! Battery endurance (`[energy]`, docs/uavs.md#endurance): a battery per agent, the power
//! its flight draws, and the bases it swaps at. Off by default (`capacity = 0`).

use serde::{Deserialize, Serialize};

/// Each agent's battery and where it is swapped. Energy is counted in seconds of flight at
/// cruise (`agents.max_speed`), so a capacity reads as an endurance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnergyConfig {
    /// A full battery, seconds of flight at cruise (0: agents fly forever, the section off).
    pub capacity: f64,
    /// What an agent still holds when it lands, by plan: seconds at cruise kept for gusts,
    /// detours and the queue at the base.
    pub reserve: f64,
    /// Where batteries are swapped, (x, y) m: an agent goes home to the nearest by path.
    pub bases: Vec<[f64; 2]>,
    /// Seconds on the ground for a swap, landing to take-off.
    pub swap_time: f64,
    /// A multirotor's power in a hover, as a share of its power at cruise: the power at
    /// airspeed v is `hover + (1 - hover)·(v / cruise)²`.
    pub hover: f64,
    /// A fixed wing's induced power at cruise, as a share of its power there: the power at
    /// airspeed v is `induced·(cruise / v) + (1 - induced)·(v / cruise)³`.
    pub induced: f64,
}

impl Default for EnergyConfig {
    fn default() -> Self {
        Self {
            capacity: 0.0,
            reserve: 30.0,
            bases: Vec::new(),
            swap_time: 60.0,
            hover: 0.7,
            induced: 0.5,
        }
    }
}

impl EnergyConfig {
    /// Whether agents carry batteries (a positive capacity).
    pub fn is_on(&self) -> bool {
        self.capacity > 0.0
    }
}
