//! The episode configuration: plain serde structs with the documented defaults (see the
//! docs' model page), one file per section (`area.rs`, `field.rs`, …), JSON in and out,
//! and `ValidConfig`, a config that passed `validate` (in `validate.rs`).

mod agents;
mod area;
mod comms;
mod controllers;
mod coverage;
mod energy;
mod episode;
mod field;
mod flight;
mod kinds;
mod obstacle;
mod policy;
mod schema;
mod sensing;
mod targets;
mod validate;

pub use agents::*;
pub use area::*;
pub use comms::*;
pub use controllers::*;
pub use coverage::*;
pub use energy::*;
pub use episode::*;
pub use field::*;
pub use flight::*;
pub use kinds::{registry_json, ControllerInfo, ControllerKind, REGISTRY};
pub use obstacle::{
    clearance_at, obstacles_json, ring_area, ring_segments, signed_clearance, Obstacle,
};
pub use policy::*;
pub use schema::{schema_json, variants, End, Range, RANGES, RULES};
pub use sensing::*;
pub use targets::*;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Everything one episode needs. Sections mirror the TOML file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub area: AreaConfig,
    pub field: FieldConfig,
    pub agents: AgentsConfig,
    pub policy: PolicyConfig,
    pub coverage: CoverageConfig,
    pub episode: EpisodeConfig,
    pub controller: ControllerConfig,
    pub comms: CommsConfig,
    pub targets: TargetsConfig,
    pub sensing: SensingConfig,
    pub airframe: AirframeConfig,
    pub wind: WindConfig,
    pub energy: EnergyConfig,
}

impl Config {
    /// Whether each episode draws its own map (random obstacles or a floor plan).
    pub fn draws_maps(&self) -> bool {
        self.area.random_obstacles.is_some() || self.area.random_rooms.is_some()
    }

    /// Whether obstacles are found in flight (`sensing.obstacles = "sensed"`).
    pub fn senses_obstacles(&self) -> bool {
        self.sensing.obstacles == SensedObstacles::Sensed
    }

    /// Whether the episode has targets to find.
    pub fn has_targets(&self) -> bool {
        self.targets.count > 0
    }

    /// Whether a map of this config needs its path field: the kernel or an input reads
    /// path distances.
    pub fn uses_paths(&self) -> bool {
        self.field.distance == FieldDistance::Path || self.policy.inputs.iter().any(|i| i.is_path())
    }

    /// Parses JSON (as the Python layer sends it) and validates it, naming the key path of
    /// any error.
    pub fn from_json(text: &str) -> Result<Self> {
        ValidConfig::from_json(text).map(ValidConfig::into_inner)
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a Config always serializes")
    }

    /// Length of the genome of this config's network (19 for the default 4 → 3 → 1).
    pub fn genome_size(&self) -> usize {
        genome_size(self.policy.inputs.len(), &self.policy.hidden)
    }
}

/// A config that has passed [`Config::validate`]: what a `Scenario` is built from, so
/// nothing built from it checks the ranges again.
#[derive(Clone, Debug, PartialEq)]
pub struct ValidConfig(Config);

impl ValidConfig {
    pub fn new(config: Config) -> Result<Self> {
        config.validate()?;
        Ok(Self(config))
    }

    /// Parses JSON and validates it, naming the key path of any error.
    pub fn from_json(text: &str) -> Result<Self> {
        let de = &mut serde_json::Deserializer::from_str(text);
        let cfg: Config = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            Error::config(&key, worded(&key, e.inner()))
        })?;
        Self::new(cfg)
    }

    pub fn into_inner(self) -> Config {
        self.0
    }
}

impl std::ops::Deref for ValidConfig {
    type Target = Config;
    fn deref(&self) -> &Config {
        &self.0
    }
}

/// What serde found wrong with `key`'s value, as every other refusal says it: the range
/// (the schema's, where the key has one) and the value, not a place in a document no user
/// wrote. serde's own words stay for what this does not recognise.
fn worded(key: &str, err: &serde_json::Error) -> String {
    let text = err.to_string();
    let place = format!(" at line {} column {}", err.line(), err.column());
    let text = text.strip_suffix(&place).unwrap_or(&text);
    let parsed = ["invalid value: ", "invalid type: "].iter().find_map(|head| {
        let rest = text.strip_prefix(head)?;
        let (got, expected) = rest.split_once(", expected ")?;
        Some((got.replace('`', ""), expected))
    });
    let Some((got, expected)) = parsed else {
        return text.to_string();
    };
    let got = got.trim_start_matches("integer ").trim_start_matches("floating point ");
    let range = schema::RANGES.iter().find(|r| r.key == key).map(|r| r.text());
    let whole = matches!(expected, "usize" | "u32" | "u64" | "u8" | "u16");
    match (range, whole) {
        (Some(range), true) => format!("must be a whole number in {range}, got {got}"),
        (Some(range), false) => format!("must be a number in {range}, got {got}"),
        (None, true) => format!("must be a whole number, 0 or more, got {got}"),
        (None, false) => format!("must be {expected}, got {got}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_of_the_wrong_type_is_refused_with_its_range_not_a_place_in_the_json() {
        let mut json: serde_json::Value =
            serde_json::from_str(&Config::default().to_json()).unwrap();
        json["targets"]["count"] = serde_json::json!(-1);
        let err = ValidConfig::from_json(&json.to_string()).unwrap_err().to_string();
        assert_eq!(err, "config targets.count: must be a whole number in [0, 10000], got -1");
        json["targets"]["count"] = serde_json::json!(2.5);
        let err = ValidConfig::from_json(&json.to_string()).unwrap_err().to_string();
        assert_eq!(err, "config targets.count: must be a whole number in [0, 10000], got 2.5");
        json["targets"]["count"] = serde_json::json!(1);
        json["agents"]["radius"] = serde_json::json!("wide");
        let err = ValidConfig::from_json(&json.to_string()).unwrap_err().to_string();
        assert!(err.starts_with("config agents.radius: must be a number in ("), "{err}");
        assert!(err.ends_with("got string \"wide\""), "{err}");
    }

    #[test]
    fn defaults_are_the_spec_defaults_and_valid() {
        let c = Config::default();
        c.validate().unwrap();
        assert_eq!(c.genome_size(), 19);
        assert_eq!(c.agents.count, 5);
        assert_eq!(c.episode.duration, 120.0);
    }

    #[test]
    fn unknown_key_is_named_with_its_path() {
        let err = Config::from_json(r#"{"agents": {"cuont": 3}}"#).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("agents.cuont"), "{msg}");
    }

    #[test]
    fn json_round_trip() {
        let mut c = Config::default();
        c.area.obstacles.push(Obstacle::Circle { center: [10.0, 10.0], radius: 2.0 });
        assert_eq!(Config::from_json(&c.to_json()).unwrap(), c);
    }
}
