//! PhysField core: multi-agent area coverage with dynamic global potential fields.
//!
//! A grid of potential-field generators covers the area; Rapier 2D agents follow the
//! field's gradient; a small network reshapes the field every few seconds; coverage is
//! the area the team has sensed. Pure Rust: the Python bindings live in `physfield-py`.
//!
//! ```
//! use physfield_core::{run_episode, Config, Scenario};
//! let mut cfg = Config::default();
//! cfg.episode.duration = 5.0;
//! let scn = Scenario::new(cfg).unwrap();
//! let policy = scn.policy(&[0.1; 19]).unwrap();
//! let ep = run_episode(&scn, Some(&policy), 42, false).unwrap();
//! assert!(ep.coverage_m2 > 0.0);
//! ```

pub mod agents;
pub mod batch;
pub mod comms;
pub mod config;
pub mod controllers;
pub mod coverage;
pub mod drawing;
mod energy;
pub mod episode;
pub mod error;
pub mod field;
mod flight;
mod inputs;
pub mod map;
pub mod map_beliefs;
mod neighbours;
pub mod paths;
pub mod pilot;
pub mod policy;
mod position_noise;
mod records;
pub mod rooms;
pub mod scenario;
pub mod sensing;
pub mod shared;
pub mod sigmoid;
pub mod stages;
pub mod stepping;
mod streams;
pub mod targets;

pub use agents::Contacts;
pub use batch::{evaluate, evaluate_scored, evaluate_watched, policies, Progress, Score};
pub use config::{Config, ControllerKind, Obstacle, ValidConfig};
pub use energy::EnergyStats;
pub use episode::{run_episode, EpisodeResult, Recording, Scenario};
pub use error::{Error, Result};
pub use field::Generators;
pub use policy::{genome_size, Policy};
