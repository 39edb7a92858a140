//! How the agents fly (`[airframe]`, `[wind]`): the vehicle a command passes through and
//! the air it flies in, both off by default (docs/uavs.md).

use serde::{Deserialize, Serialize};

/// The vehicle a command passes through (`[airframe]`, docs/uavs.md#airframes). Its top
/// speed and acceleration are `agents.max_speed` and `agents.max_accel`, which every
/// controller already plans with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AirframeConfig {
    /// `holonomic`: any velocity within the speed limit (a multirotor, the paper's discs);
    /// `unicycle`: flies along its heading, turning at `max_turn_rate`, slowing for a turn
    /// and able to turn on the spot; `fixed_wing`: never slower than `min_speed`, and
    /// circling at the least turn radius when commanded to stop.
    pub kind: AirframeKind,
    /// The fastest turn, degrees per second (unicycle and fixed-wing).
    pub max_turn_rate: f64,
    /// The slowest flight, m/s: a fixed-wing's stall margin (positive for `fixed_wing`).
    pub min_speed: f64,
}

/// `airframe.kind`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AirframeKind {
    #[default]
    Holonomic,
    Unicycle,
    FixedWing,
}

impl Default for AirframeConfig {
    fn default() -> Self {
        Self { kind: AirframeKind::Holonomic, max_turn_rate: 90.0, min_speed: 0.0 }
    }
}

impl AirframeConfig {
    /// Whether commands pass through a heading model (off for `holonomic`).
    pub fn has_heading(&self) -> bool {
        self.kind != AirframeKind::Holonomic
    }

    /// The radius of the tightest circle a vehicle that cannot stop flies, metres (0 for
    /// one that can): `min_speed` over the turn rate.
    pub fn least_turn_radius(&self) -> f64 {
        if self.has_heading() && self.min_speed > 0.0 {
            self.min_speed / self.max_turn_rate.to_radians()
        } else {
            0.0
        }
    }
}

/// The air the agents fly in (`[wind]`, docs/uavs.md#wind): a mean plus gusts, one wind
/// over the whole area, drawn per episode from its seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WindConfig {
    /// The mean wind, m/s (x, y): the way the air moves.
    pub mean: [f64; 2],
    /// The gusts' standard deviation on each axis, m/s (an Ornstein–Uhlenbeck process;
    /// 0: a steady wind).
    pub sigma: f64,
    /// The gusts' correlation time, seconds.
    pub tau: f64,
    /// false: the controllers' commands are air velocities, so the wind carries the agents
    /// off them; true: each autopilot takes the mean wind off its command (it knows the
    /// mean, not the gusts), so commands are ground velocities up to the gusts.
    pub compensate: bool,
}

impl Default for WindConfig {
    fn default() -> Self {
        Self { mean: [0.0, 0.0], sigma: 0.0, tau: 5.0, compensate: false }
    }
}

impl WindConfig {
    /// Whether there is any wind.
    pub fn blows(&self) -> bool {
        self.mean != [0.0, 0.0] || self.sigma > 0.0
    }
}
