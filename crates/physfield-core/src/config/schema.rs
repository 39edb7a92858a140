//! The config's schema: every number's allowed range (key, range, reason) as one table,
//! which `validate` runs and the configuration reference prints; every enumerated key's
//! variants, as serde reads them; and what each policy input means. Python's config is
//! checked against it (`_core.config_schema`).

use serde::de::{self, Deserialize, Deserializer, Visitor};
use serde::Serialize;

use super::*;

/// One end of a range.
#[derive(Clone, Copy, Debug)]
pub enum End {
    /// Included.
    At(f64),
    /// Excluded (`(0, …]`: positive).
    Above(f64),
    /// Another key's value, included (`control_interval` from `physics_dt` up).
    Key(&'static str, fn(&Config) -> f64),
}

/// A number's allowed range and why.
#[derive(Clone, Copy, Debug)]
pub struct Range {
    pub key: &'static str,
    pub low: End,
    pub high: f64,
    pub reason: &'static str,
    pub value: fn(&Config) -> f64,
}

impl Range {
    /// The range as an error and the reference write it: `[0, 1]`, `(0, 1000]`,
    /// `[episode.physics_dt, 1000]`.
    pub fn text(&self) -> String {
        let high = self.high;
        match self.low {
            End::At(lo) => format!("[{lo}, {high}]"),
            End::Above(lo) => format!("({lo}, {high}]"),
            End::Key(key, _) => format!("[{key}, {high}]"),
        }
    }

    /// Whether `cfg`'s value lies in the range, finite; else the error naming the key.
    pub fn check(&self, cfg: &Config) -> Result<()> {
        let v = (self.value)(cfg);
        let above_low = match self.low {
            End::At(lo) => v >= lo,
            End::Above(lo) => v > lo,
            End::Key(_, at) => v >= at(cfg),
        };
        if v.is_finite() && above_low && v <= self.high {
            return Ok(());
        }
        let shown = match self.low {
            End::Key(_, at) => format!("[{}, {}]", at(cfg), self.high),
            _ => self.text(),
        };
        Err(Error::config(self.key, format!("must be in {shown}, got {v}")))
    }
}

macro_rules! ranges {
    ($($root:ident $(. $field:ident)* $([$index:literal])?
       $low:ident($($lo:tt)+), $high:expr, $reason:expr;)*) => {
        /// Every number with a fixed range, in the order `validate` checks them; each key
        /// spelled from the very field it reads, so the two cannot disagree.
        pub static RANGES: &[Range] = &[
            $(Range {
                key: ranges!(@key $root $(. $field)* $([$index])?),
                low: ranges!(@end $low $($lo)+),
                high: $high,
                reason: $reason,
                value: |c: &Config| c.$root $(. $field)* $([$index])? as f64,
            },)*
        ];
    };
    (@key $root:ident $(. $field:ident)* $([$index:literal])?) => {
        concat!(stringify!($root), $(".", stringify!($field),)* $("[", stringify!($index), "]")?)
    };
    (@end at $lo:expr) => { End::At($lo) };
    (@end above $lo:expr) => { End::Above($lo) };
    (@end key $root:ident $(. $field:ident)* $([$index:literal])?) => {
        End::Key(
            ranges!(@key $root $(. $field)* $([$index])?),
            |c: &Config| c.$root $(. $field)* $([$index])? as f64,
        )
    };
}

const METRE: &str = "metres; a sanity bound above";
const GAIN: &str = "a gain: not negative";
const SECONDS: &str = "seconds, positive";

ranges! {
    area.width above(0.0), 1.0e4, "metres, positive (10 km at most)";
    area.height above(0.0), 1.0e4, "metres, positive (10 km at most)";
    field.generator_spacing above(0.0), 1.0e3, METRE;
    field.border_weight at(-1.0e6), 1.0e6, "a weight of either sign";
    field.k at(0.0), 1.0e6, "the kernel's constant: not negative";
    field.sharpness at(0.0), 64.0, "β, the power of each pull: 0 averages the directions";
    field.endgame at(0.0), 1.0, "a covered fraction of a square; 0: off";
    field.endgame_weight at(-100.0), 0.0, "an attracting weight (-100 to 0)";
    agents.count at(1.0), 10_000.0, "a team of at least one";
    agents.radius above(0.0), 100.0, "a body: positive";
    agents.mass above(0.0), 1.0e6, "a body: positive";
    agents.velocity_scale at(0.0), 1.0e6, GAIN;
    agents.repulsion_radius at(0.0), 1.0e4, METRE;
    agents.repulsion_gain at(0.0), 1.0e6, GAIN;
    agents.noise at(0.0), 1.0e3, "an amplitude: not negative";
    agents.max_speed above(0.0), 1.0e3, "m/s: agents that move";
    agents.velocity_tau above(0.0), 1.0e3, SECONDS;
    agents.max_accel above(0.0), 1.0e5, "m/s²: agents that can turn";
    policy.field_update_interval above(0.0), 1.0e6, SECONDS;
    policy.neighbourhood above(0.0), 1.0e4, METRE;
    agents.failure_window[0] at(0.0), 1.0e6, "seconds into the episode";
    agents.failure_window[1] key(agents.failure_window[0]), 1.0e6, "a window's end, not before its start";
    controller.coverage_field.covered_weight at(-100.0), 100.0, "a generator weight (±100)";
    controller.coverage_field.uncovered_weight at(-100.0), 100.0, "a generator weight (±100)";
    coverage.cell above(0.0), 1.0e3, METRE;
    coverage.sensor_radius at(0.0), 1.0e3, "metres; 0: the cell under the agent";
    controller.repulsive.agent_gain at(0.0), 1.0e6, GAIN;
    controller.repulsive.wall_gain at(0.0), 1.0e6, GAIN;
    controller.repulsive.range above(0.0), 1.0e4, METRE;
    controller.repulsive.velocity_scale at(0.0), 1.0e6, GAIN;
    controller.pherphys.drop_interval above(0.0), 1.0e4, SECONDS;
    controller.pherphys.initial_weight at(0.0), 1.0e6, "a repelling weight: not negative";
    controller.pherphys.half_life above(0.0), 1.0e6, SECONDS;
    controller.pherphys.min_weight above(0.0), 1.0e6, "a mark lapses below it: positive";
    controller.pherphys.sense_range at(0.0), 1.0e4, "metres; 0: unlimited";
    controller.stico.circle_radius at(0.0), 1.0e3, "metres; 0: tile the area";
    controller.stico.drop_interval above(0.0), 1.0e4, SECONDS;
    controller.stico.trail_lifetime above(0.0), 1.0e6, SECONDS;
    controller.stico.sense_distance at(0.0), 1.0e3, METRE;
    controller.stico.antenna_angle at(0.0), 90.0, "degrees off the heading";
    controller.stico.sense_radius above(0.0), 1.0e3, METRE;
    controller.stico.cooldown at(0.0), 1.0e4, "seconds, not negative";
    controller.lawnmower.lane_spacing at(0.0), 1.0e3, "metres; 0: the sensor's width";
    controller.lawnmower.arrival_radius above(0.0), 1.0e3, METRE;
    controller.cyclic_patrol.lane_spacing at(0.0), 1.0e3, "metres; 0: the sensor's width";
    controller.cyclic_patrol.arrival_radius above(0.0), 1.0e3, METRE;
    controller.frontier.cost_weight at(0.0), 1.0e3, "a cost: not negative";
    controller.frontier.claim_radius above(0.0), 1.0e4, METRE;
    controller.frontier.arrival_radius above(0.0), 1.0e3, METRE;
    controller.correlated_walk.turn_sigma at(0.0), 360.0, "degrees per control interval";
    controller.correlated_walk.levy_mu above(1.0), 3.0, "a Lévy exponent: flights of finite mean need μ > 1";
    controller.correlated_walk.levy_min_flight above(0.0), 1.0e4, METRE;
    episode.duration above(0.0), 1.0e6, SECONDS;
    episode.physics_dt at(1.0e-4), 0.1, "seconds: Rapier is stable at 0.1 s and below";
    episode.control_interval key(episode.physics_dt), 1.0e3, "seconds, one physics step at least";
    comms.range at(0.0), 1.0e6, "metres, finite; past the area's: unlimited";
    comms.loss at(0.0), 1.0, "a probability";
    sensing.range at(0.0), 1.0e4, "metres, finite: how far an agent sees obstacles";
    sensing.position.sigma at(0.0), 1.0e3, "metres per axis, not negative; 0: exact fixes";
    sensing.position.bias_sigma at(0.0), 1.0e3, "metres per axis, not negative; 0: no bias";
    sensing.position.bias_tau above(0.0), 1.0e6, SECONDS;
    airframe.max_turn_rate above(0.0), 3600.0, "degrees per second: positive";
    wind.mean[0] at(-1.0e3), 1.0e3, "m/s along x";
    wind.mean[1] at(-1.0e3), 1.0e3, "m/s along y";
    wind.sigma at(0.0), 1.0e3, "m/s per axis, not negative; 0: no gusts";
    wind.tau above(0.0), 1.0e6, SECONDS;
    energy.capacity at(0.0), 1.0e7, "seconds of flight at cruise; 0: no batteries";
    energy.reserve at(0.0), 1.0e6, "seconds at cruise, not negative";
    energy.swap_time at(0.0), 1.0e6, "seconds, not negative";
    energy.hover at(0.0), 10.0, "a share of the power at cruise, not negative";
    energy.induced at(0.0), 1.0, "a share of the power at cruise, in [0, 1]";
    targets.count at(0.0), 1.0e4, "targets; 0: none";
    targets.speed at(0.0), 1.0e3, "m/s, not negative";
    targets.drift[0] at(-1.0e3), 1.0e3, "m/s along x";
    targets.drift[1] at(-1.0e3), 1.0e3, "m/s along y";
    targets.wariness at(0.0), 1.0e4, METRE;
    targets.detect_probability at(0.0), 1.0, "a probability per second";
    targets.sigma above(0.0), 1.0e4, METRE;
    targets.miss_penalty at(0.0), 1.0e6, "seconds, not negative";
    controller.probability_field.probable_weight at(-100.0), 100.0, "a generator weight (±100)";
    controller.probability_field.improbable_weight at(-100.0), 100.0, "a generator weight (±100)";
    controller.greedy_search.cost_weight at(0.0), 1.0e3, "a cost: not negative";
    controller.greedy_search.claim_radius above(0.0), 1.0e4, METRE;
    controller.greedy_search.arrival_radius above(0.0), 1.0e3, METRE;
    controller.greedy_search.replan_interval above(0.0), 1.0e4, SECONDS;
}

/// Numbers whose range depends on other keys or modes, checked in `validate` by code
/// (each named here so the reference can say so, and a test can find every number).
pub static RULES: &[(&str, &str)] = &[
    (
        "field.split_radius",
        "with the split solver: [field.generator_spacing, the area's shorter side]",
    ),
    ("field.split_order", "with the split solver: 4, 6 or 8"),
    ("agents.failures", "[0, agents.count]"),
    ("agents.start_positions", "one per agent, inside the area, off obstacles, two radii apart"),
    ("policy.hidden", "at most 8 layers of 1 to 1024"),
    ("policy.weight_range", "[lo, hi] with -100 <= lo < hi <= 100"),
    ("comms.interval", "with local comms: [episode.control_interval, 1000]"),
    ("comms.failure_timeout", "with local comms: [comms.interval, 1e6]"),
    ("area.random_obstacles", "count, size and clearance that fit the area"),
    ("area.random_rooms", "rooms, door and wall that fit the area; loops in [0, 1]"),
    ("area.obstacles", "inside the area, of positive size"),
    ("targets.center", "with a Gaussian prior: inside the area"),
    (
        "area.moving_obstacles",
        "of positive size and a speed in [0, 1000]; inside the area at every waypoint; clear of \
         fixed starts",
    ),
    ("episode.stop", "\"all_found\" needs targets.count > 0"),
    ("airframe.min_speed", "[0, agents.max_speed]; positive for a fixed wing"),
    ("energy.bases", "with batteries: at least one, inside the area and off obstacles"),
    (
        "energy.capacity",
        "with batteries: enough to reach the farthest coverable cell and back, plus the reserve; \
         global comms",
    ),
];

/// The variants serde reads for the enum `T`, found by asking its `Deserialize` (which
/// names them when it reads an enum), so no list is written twice.
pub fn variants<'de, T: Deserialize<'de>>() -> &'static [&'static str] {
    struct Asked(Option<&'static [&'static str]>);
    struct Ask<'a>(&'a mut Asked);
    #[derive(Debug)]
    struct Stop;
    impl std::fmt::Display for Stop {
        fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
            f.write_str("asked")
        }
    }
    impl std::error::Error for Stop {}
    impl de::Error for Stop {
        fn custom<M: std::fmt::Display>(_: M) -> Self {
            Stop
        }
    }
    impl<'de> Deserializer<'de> for Ask<'_> {
        type Error = Stop;
        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> std::result::Result<V::Value, Stop> {
            Err(Stop)
        }
        fn deserialize_enum<V: Visitor<'de>>(
            self,
            _name: &'static str,
            variants: &'static [&'static str],
            _: V,
        ) -> std::result::Result<V::Value, Stop> {
            self.0 .0 = Some(variants);
            Err(Stop)
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
            byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map struct
            identifier ignored_any
        }
    }
    let mut asked = Asked(None);
    let _ = T::deserialize(Ask(&mut asked));
    asked.0.expect("an enum names its variants")
}

/// Every enumerated key and its variants.
pub fn enums() -> Vec<(&'static str, &'static [&'static str])> {
    vec![
        ("field.solver", variants::<FieldSolver>()),
        ("field.distance", variants::<FieldDistance>()),
        ("field.combine", variants::<FieldCombine>()),
        ("field.speed", variants::<FieldSpeed>()),
        ("comms.mode", variants::<CommsMode>()),
        ("controller.kind", variants::<ControllerKind>()),
        ("controller.lawnmower.partition", variants::<Partition>()),
        ("area.random_obstacles.kinds", variants::<ObstacleKind>()),
        ("policy.inputs", variants::<PolicyInput>()),
        ("targets.motion", variants::<TargetMotion>()),
        ("targets.prior", variants::<TargetPrior>()),
        ("episode.stop", variants::<EpisodeStop>()),
        ("sensing.obstacles", variants::<SensedObstacles>()),
        ("airframe.kind", variants::<AirframeKind>()),
    ]
}

/// The input serde reads as `name` (one of its variants).
fn input_named(name: &str) -> PolicyInput {
    serde_json::from_value(serde_json::Value::String(name.into())).expect("a variant's name")
}

#[derive(Serialize)]
struct RangeRecord {
    key: &'static str,
    range: String,
    reason: &'static str,
}

#[derive(Serialize)]
struct Schema {
    ranges: Vec<RangeRecord>,
    rules: Vec<RangeRecord>,
    enums: Vec<(&'static str, &'static [&'static str])>,
    inputs: Vec<(&'static str, &'static str)>,
}

/// The schema as JSON, for the bindings: ranges (key, range, reason), the rules between
/// keys, enums and their variants, and each policy input's meaning.
pub fn schema_json() -> String {
    let ranges = RANGES
        .iter()
        .map(|r| RangeRecord { key: r.key, range: r.text(), reason: r.reason })
        .collect();
    let rules =
        RULES.iter().map(|&(key, range)| RangeRecord { key, range: range.into(), reason: "" });
    let inputs =
        variants::<PolicyInput>().iter().map(|&name| (name, input_named(name).meaning())).collect();
    let schema = Schema { ranges, rules: rules.collect(), enums: enums(), inputs };
    serde_json::to_string(&schema).expect("the schema is plain data")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every number in the default config, by key (array elements as `key[i]`).
    fn numbers(node: &serde_json::Value, key: String, out: &mut Vec<String>) {
        match node {
            serde_json::Value::Object(map) => {
                for (k, v) in map {
                    let sub = if key.is_empty() { k.clone() } else { format!("{key}.{k}") };
                    numbers(v, sub, out);
                }
            }
            serde_json::Value::Array(items) => {
                for (i, v) in items.iter().enumerate() {
                    numbers(v, format!("{key}[{i}]"), out);
                }
            }
            serde_json::Value::Number(_) => out.push(key),
            _ => {}
        }
    }

    #[test]
    fn every_number_has_a_range_or_a_rule() {
        let mut cfg = Config::default();
        cfg.area.random_obstacles = Some(RandomObstacles::default());
        cfg.area.random_rooms = Some(RandomRooms::default());
        cfg.area.moving_obstacles = vec![MovingObstacle::default()];
        let json: serde_json::Value = serde_json::from_str(&cfg.to_json()).unwrap();
        let mut keys = Vec::new();
        numbers(&json, String::new(), &mut keys);
        for key in keys {
            let ruled = |k: &str| {
                key == k || key.starts_with(&format!("{k}[")) || key.starts_with(&format!("{k}."))
            };
            assert!(
                RANGES.iter().any(|r| r.key == key) || RULES.iter().any(|(k, _)| ruled(k)),
                "{key} has no range"
            );
        }
    }

    #[test]
    fn a_range_error_names_the_key_and_the_range() {
        let mut cfg = Config::default();
        (cfg.episode.physics_dt, cfg.episode.control_interval) = (0.01, 0.001);
        let err = cfg.validate().unwrap_err().to_string();
        assert_eq!(err, "config episode.control_interval: must be in [0.01, 1000], got 0.001");
        cfg = Config::default();
        cfg.controller.correlated_walk.levy_mu = 1.0;
        let err = cfg.validate().unwrap_err().to_string();
        assert_eq!(err, "config controller.correlated_walk.levy_mu: must be in (1, 3], got 1");
    }

    #[test]
    fn variants_are_serde_s_own() {
        assert_eq!(variants::<FieldSolver>(), ["direct", "split"]);
        let kinds = variants::<ControllerKind>();
        assert_eq!(kinds.len(), ControllerKind::ALL.len());
        for (name, info) in kinds.iter().zip(&REGISTRY) {
            assert_eq!(*name, info.kind);
        }
        for name in variants::<PolicyInput>() {
            assert!(!input_named(name).meaning().is_empty());
        }
    }
}
