//! The policy network (`[policy]`): its inputs, their meanings, its layers and genome.

use serde::{Deserialize, Serialize};

/// One named per-generator input of the policy network (`[policy] inputs`); what each
/// reads is `meaning`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyInput {
    MeanDistance,
    PreviousWeight,
    X,
    Y,
    Covered,
    TimeSinceVisit,
    NearestDistance,
    UncoveredNearby,
    ObstacleDistance,
    Coverable,
    PathNearestDistance,
    PathUncovered,
    VisitAge,
    TargetProbability,
    Known,
    TargetNearby,
    SecondNearestDistance,
}

impl PolicyInput {
    /// What the input reads, as the docs, the figures and an exported policy say it (the
    /// one place it is written).
    pub fn meaning(self) -> &'static str {
        use PolicyInput::*;
        match self {
            MeanDistance => "mean distance to the working agents / area diagonal",
            PreviousWeight => "previous weight / 100",
            X => "generator x / width",
            Y => "generator y / height",
            Covered => "covered fraction of the generator's own square",
            TimeSinceVisit => {
                "seconds since its square was last sensed / duration, clipped to 1 (1: never)"
            }
            NearestDistance => "distance to the nearest working agent / area diagonal",
            UncoveredNearby => "uncovered fraction of the cells within policy.neighbourhood",
            ObstacleDistance => {
                "distance to the nearest obstacle or wall / area diagonal (0 inside one)"
            }
            Coverable => "coverable fraction of the generator's own square",
            PathNearestDistance => {
                "path distance to the nearest working agent / area diagonal, clipped to 1 \
                 (1: none reaches)"
            }
            PathUncovered => {
                "path distance to the nearest uncovered coverable cell / area diagonal, \
                 clipped to 1 (1: none left or reachable)"
            }
            // On a clock that does not stretch with the episode (`VISIT_AGE_SCALE`), so a
            // network evolved on short episodes reads long ones alike.
            VisitAge => {
                "seconds since its square was last sensed / 30 s, clipped to 1 (1: never, or \
                 long ago)"
            }
            TargetProbability => {
                "the target belief's mass in the generator's square / the largest square's \
                 (0 without targets)"
            }
            Known => {
                "known fraction of the cells of the generator's own square (1 with known \
                 obstacles)"
            }
            TargetNearby => {
                "the target belief's mass within policy.neighbourhood / the largest \
                 generator's (0 without targets)"
            }
            SecondNearestDistance => {
                "distance to the second-nearest working agent / area diagonal (1: fewer than \
                 two working)"
            }
        }
    }
}

/// Seconds of `visit_age`'s unit: a square last sensed this long ago or more reads 1.
pub const VISIT_AGE_SCALE: f64 = 30.0;

impl PolicyInput {
    /// Whether the input reads path distances (the map then builds its path field).
    pub fn is_path(self) -> bool {
        matches!(self, PolicyInput::PathNearestDistance | PolicyInput::PathUncovered)
    }
}

/// The paper's four inputs, in its order.
pub const PAPER_INPUTS: [PolicyInput; 4] =
    [PolicyInput::MeanDistance, PolicyInput::PreviousWeight, PolicyInput::X, PolicyInput::Y];

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PolicyConfig {
    /// The network's per-generator inputs, in order.
    pub inputs: Vec<PolicyInput>,
    /// Radius of `uncovered_nearby`, metres.
    pub neighbourhood: f64,
    /// Hidden layer sizes of the network inputs → hidden… → 1.
    pub hidden: Vec<usize>,
    /// Seconds between field updates (the first one is at t = 0).
    pub field_update_interval: f64,
    /// The weights the network's output spans, [lo, hi] within ±100: lo + (hi − lo)·σ(o).
    pub weight_range: [f64; 2],
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            inputs: PAPER_INPUTS.to_vec(),
            neighbourhood: 3.0,
            hidden: vec![3],
            field_update_interval: 2.0,
            weight_range: [-WEIGHT_LIMIT, WEIGHT_LIMIT],
        }
    }
}

/// Policy weights are bounded to ±this value (paper Section III-C).
pub const WEIGHT_LIMIT: f64 = 100.0;

/// Number of genes of an `inputs` → `hidden` → 1 network: per layer W (inputs × outputs)
/// and b (docs/model.md).
pub fn genome_size(inputs: usize, hidden: &[usize]) -> usize {
    let mut sizes = vec![inputs];
    sizes.extend_from_slice(hidden);
    sizes.push(1);
    sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
}
