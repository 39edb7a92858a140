//! The agents (`[agents]`): team size, body, speed, noise and failures.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentsConfig {
    pub count: usize,
    /// Ball radius, metres.
    pub radius: f64,
    /// Body mass, kg.
    pub mass: f64,
    /// Field force to commanded velocity, (m/s) per unit force.
    pub velocity_scale: f64,
    /// Agents closer than this repel each other, metres.
    pub repulsion_radius: f64,
    /// Coulomb gain: repulsion magnitude is gain / r².
    pub repulsion_gain: f64,
    /// Half-width of the zero-mean uniform velocity noise per axis, m/s.
    pub noise: f64,
    /// Commanded speed limit, m/s.
    pub max_speed: f64,
    /// Time constant of the first-order velocity lag, s.
    pub velocity_tau: f64,
    /// Acceleration bound of the velocity tracking, m/s².
    pub max_accel: f64,
    /// Fixed start positions (one per agent); random when absent.
    pub start_positions: Option<Vec<[f64; 2]>>,
    /// How many agents fail during the episode (chosen from the seed).
    pub failures: usize,
    /// Failure times are uniform in [t0, t1], seconds.
    pub failure_window: [f64; 2],
}

impl Default for AgentsConfig {
    fn default() -> Self {
        Self {
            count: 5,
            radius: 0.25,
            mass: 1.0,
            velocity_scale: 0.02,
            repulsion_radius: 2.0,
            repulsion_gain: 1.0,
            noise: 0.5,
            max_speed: 1.0,
            velocity_tau: 0.3,
            max_accel: 3.0,
            start_positions: None,
            failures: 0,
            failure_window: [20.0, 60.0],
        }
    }
}
