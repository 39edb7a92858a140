//! The controller registry: every kind of controller, declared once, with what the tools
//! around it need to know (its name, label, config section and capabilities). `compare`,
//! the experiments, the CLI's help and the docs read it through the bindings
//! (`physfield.controllers()`); `controllers::build` is the one match on the kind.

use serde::{Deserialize, Serialize};

/// One controller kind as the tools see it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ControllerInfo {
    /// As a config and the CLI spell it (`controller.kind`).
    pub kind: &'static str,
    /// As a reader meets it in a table or a figure.
    pub label: &'static str,
    /// What it is, in a line.
    pub summary: &'static str,
    /// Its own config section (`controller.<section>`), if it has parameters of its own.
    pub section: Option<&'static str>,
    /// Runs a genome: the evolved policy.
    pub needs_genome: bool,
    /// Keeps sweeping the area. False for references that settle or barely move, whose rows
    /// a table marks with `note`.
    pub sweeps: bool,
    /// Leaves marks (pheromones, trails) that agents sense and, with local comms, share.
    pub drops_marks: bool,
    /// Hands a failed agent's work to the others when `controller.<section>.replan` is on.
    pub replans: bool,
    /// Steers by the target belief: it needs targets to search for (`targets.count > 0`).
    pub needs_targets: bool,
    /// Plans on the map as known in advance: refused where obstacles are sensed in flight.
    pub known_map: bool,
    /// Reads the coverage of each generator's own square, so a map keeps their cell lists.
    pub reads_squares: bool,
    /// What a reader must know to read its row fairly (for those that do not sweep).
    pub note: Option<&'static str>,
}

/// Declares `ControllerKind` (every variant with its config name) and `REGISTRY` (one
/// `ControllerInfo` per variant, in the same order) from one table, so neither can miss one.
macro_rules! controller_kinds {
    ($($(#[$attr:meta])* $variant:ident = $kind:literal { $($field:ident: $value:expr),* $(,)? })*) => {
        /// Which method drives the agents; `physfield` is the paper's, the rest are baselines.
        #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
        pub enum ControllerKind {
            $($(#[$attr])* #[serde(rename = $kind)] $variant,)*
        }

        /// Every registered controller, in declaration order.
        pub static REGISTRY: [ControllerInfo; ControllerKind::ALL.len()] = [
            $(ControllerInfo { kind: $kind, $($field: $value),* },)*
        ];

        impl ControllerKind {
            /// Every kind, in declaration order (for tests and tools that try them all).
            pub const ALL: [ControllerKind; [$($kind),*].len()] = [$(ControllerKind::$variant),*];
        }
    };
}

controller_kinds! {
    /// The policy reshapes the field every `field_update_interval` (static without a genome).
    #[default]
    Physfield = "physfield" {
        label: "evolved field",
        summary: "the paper: the genome's policy reshapes the field every 2 s",
        section: None, needs_genome: true, sweeps: true, drops_marks: false, replans: false, needs_targets: false, known_map: false, reads_squares: false,
        note: None,
    }
    /// The random initial field, never updated, whatever genome is given.
    StaticField = "static-field" {
        label: "static field",
        summary: "the random initial field, never updated",
        section: None, needs_genome: false, sweeps: false, drops_marks: false, replans: false, needs_targets: false, known_map: false, reads_squares: false,
        note: Some("never updated"),
    }
    /// The agents' noise term alone.
    RandomWalk = "random-walk" {
        label: "random walk",
        summary: "the agents' zero-mean noise alone: a noise-only reference",
        section: None, needs_genome: false, sweeps: false, drops_marks: false, replans: false, needs_targets: false, known_map: false, reads_squares: false,
        note: Some("noise only"),
    }
    /// Howard, Matarić & Sukhatme (2002): agents repel each other, the walls and obstacles.
    Repulsive = "repulsive" {
        label: "repulsive deployment",
        summary: "Howard et al. (2002): agents repel each other and the walls, then stop",
        section: Some("repulsive"), needs_genome: false, sweeps: false, drops_marks: false,
        replans: false, needs_targets: false, known_map: false, reads_squares: false, note: Some("static deployment"),
    }
    /// Virtual pheromones with physics (the paper's reference [4]).
    Pherphys = "pherphys" {
        label: "PherPhys",
        summary: "virtual pheromones with physics: decaying marks repel with the field's kernel",
        section: Some("pherphys"), needs_genome: false, sweeps: true, drops_marks: true,
        replans: false, needs_targets: false, known_map: false, reads_squares: false, note: None,
    }
    /// StiCo (Ranjbar-Sahraei et al. 2012): circling agents reverse on sensing a trail.
    Stico = "stico" {
        label: "StiCo",
        summary: "StiCo (Ranjbar-Sahraei et al. 2012): circling agents reverse on a trail",
        section: Some("stico"), needs_genome: false, sweeps: true, drops_marks: true,
        replans: false, needs_targets: false, known_map: false, reads_squares: false, note: None,
    }
    /// Boustrophedon sweeps, one strip per agent.
    Lawnmower = "lawnmower" {
        label: "lawnmower",
        summary: "boustrophedon strips, or the cell decomposition of a map: the planner",
        section: Some("lawnmower"), needs_genome: false, sweeps: true, drops_marks: false,
        replans: true, needs_targets: false, known_map: false, reads_squares: false, note: None,
    }
    /// Full speed with a jittered heading, reflecting off walls: the honest floor.
    CorrelatedWalk = "correlated-walk" {
        label: "correlated walk",
        summary: "full speed, heading jittered, reflecting off walls: the floor",
        section: Some("correlated_walk"), needs_genome: false, sweeps: true, drops_marks: false,
        replans: false, needs_targets: false, known_map: false, reads_squares: false, note: None,
    }
    /// The hand-set coverage field: covered generators repel, uncovered ones attract.
    CoverageField = "coverage-field" {
        label: "coverage field",
        summary: "the hand-set field: covered generators repel, uncovered ones attract",
        section: Some("coverage_field"), needs_genome: false, sweeps: true, drops_marks: false,
        replans: false, needs_targets: false, known_map: false, reads_squares: true, note: None,
    }
    /// Frontier coverage (Yamauchi 1997, coordinated as Burgard et al. 2005): each agent
    /// heads for an uncovered cell by path distance, teammates' targets discounted.
    Frontier = "frontier" {
        label: "frontier",
        summary: "frontier coverage (Yamauchi 1997; Burgard et al. 2005), by path distance",
        section: Some("frontier"), needs_genome: false, sweeps: true, drops_marks: false,
        replans: false, needs_targets: false, known_map: false, reads_squares: false, note: None,
    }
    /// The hand-set search field: a generator's weight falls with the target belief's mass
    /// in its square, so the field pulls agents to where a target most likely is.
    ProbabilityField = "probability-field" {
        label: "probability field",
        summary: "the hand-set search field: weights fall with the target probability",
        section: Some("probability_field"), needs_genome: false, sweeps: true,
        drops_marks: false, replans: false, needs_targets: true, known_map: false, reads_squares: true, note: None,
    }
    /// A greedy searcher: each agent heads for the most probable cell near it by path
    /// distance, teammates' goals discounted as `frontier` does.
    GreedySearch = "greedy-search" {
        label: "greedy search",
        summary: "each agent heads for the most probable cell near it, deconflicted",
        section: Some("greedy_search"), needs_genome: false, sweeps: true, drops_marks: false,
        replans: false, needs_targets: true, known_map: false, reads_squares: false, note: None,
    }
    /// The cyclic patrol (Chevaleyre 2004): one closed tour through every coverable cell,
    /// the agents spaced evenly along it, re-spaced when one fails.
    CyclicPatrol = "cyclic-patrol" {
        label: "cyclic patrol",
        summary: "Chevaleyre (2004): one closed tour of every cell, agents spaced evenly on it",
        section: Some("cyclic_patrol"), needs_genome: false, sweeps: true, drops_marks: false,
        replans: false, needs_targets: false, known_map: true, reads_squares: false, note: None,
    }
}

impl ControllerKind {
    /// This kind's registry entry.
    pub fn info(self) -> &'static ControllerInfo {
        &REGISTRY[self as usize]
    }
}

/// The registry as JSON: one record per kind, in declaration order (for the bindings).
pub fn registry_json() -> String {
    serde_json::to_string(&REGISTRY).expect("the registry is plain data")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_kind_is_registered_under_the_name_serde_gives_it() {
        for (i, kind) in ControllerKind::ALL.into_iter().enumerate() {
            assert_eq!(kind as usize, i);
            let spelled = serde_json::to_string(&kind).unwrap();
            assert_eq!(spelled, format!("\"{}\"", kind.info().kind));
            let back: ControllerKind = serde_json::from_str(&spelled).unwrap();
            assert_eq!(back, kind);
        }
    }

    #[test]
    fn a_replanning_controller_has_a_section_to_turn_it_on_in() {
        for info in &REGISTRY {
            assert!(!info.replans || info.section.is_some(), "{}", info.kind);
            assert_eq!(info.note.is_some(), !info.sweeps, "{}", info.kind);
        }
    }
}
