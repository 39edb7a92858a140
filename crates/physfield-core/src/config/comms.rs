//! Local communication (`[comms]`): range, loss and how often agents exchange.

use serde::{Deserialize, Serialize};

/// What each agent knows of the others (`[comms]`, docs/comms.md).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommsConfig {
    /// `global`: every controller reads the team's one map (the paper's world); `local`:
    /// each agent acts on its own belief, exchanged with the teammates within `range`.
    pub mode: CommsMode,
    /// Radio range, metres (one past the area's diagonal reaches everyone).
    pub range: f64,
    /// Seconds between exchanges (a multiple of the control interval, at least one).
    pub interval: f64,
    /// Probability that one message (one sender to one receiver) is lost.
    pub loss: f64,
    /// A teammate unheard for this long is believed failed, seconds.
    pub failure_timeout: f64,
}

/// `comms.mode`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CommsMode {
    /// One shared map that every agent reads at once.
    #[default]
    Global,
    /// One belief per agent, merged with what its neighbours send.
    Local,
}

impl Default for CommsConfig {
    fn default() -> Self {
        Self { mode: CommsMode::Global, range: 5.0, interval: 1.0, loss: 0.2, failure_timeout: 5.0 }
    }
}
