//! The field (`[field]`): generators, kernel, how agents read it, distance and solver.

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldConfig {
    /// Distance between neighbouring generators (and their cell size), metres.
    pub generator_spacing: f64,
    /// Fixed weight of the ring of border generators.
    pub border_weight: f64,
    /// The constant k of the potential k·w / (d² + 1).
    pub k: f64,
    /// How the force at an agent is summed: every generator, or near ones exactly plus a
    /// far field interpolated from the generator lattice (docs/model.md#the-split-solver).
    pub solver: FieldSolver,
    /// The split solver's cutoff: generators closer than this are summed exactly, metres.
    pub split_radius: f64,
    /// Points per axis of the split solver's far-field interpolation (4, 6 or 8).
    pub split_order: usize,
    /// What the kernel's d is: the straight line, or the shortest path round obstacles
    /// (docs/model.md#path-distance).
    pub distance: FieldDistance,
    /// How an agent reads the field: the paper's force, or the sharpened sum of its pulls
    /// (docs/model.md#how-agents-read-the-field).
    pub combine: FieldCombine,
    /// β of the sharpened sum: each attracting generator's direction weighted by its pull
    /// to the power β.
    pub sharpness: f64,
    /// How fast an agent flies along the field: `velocity_scale` times it, or at
    /// `max_speed` along its direction.
    pub speed: FieldSpeed,
    /// The end game: a generator's square at least this covered (and not all of it) is
    /// replaced by its uncovered cells as attractors of `endgame_weight`; 0 = off.
    pub endgame: f64,
    /// The weight of each uncovered cell of the end game.
    pub endgame_weight: f64,
}

/// How an agent reads the field (`field.combine`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldCombine {
    /// F(p): every generator's force, summed (the paper's).
    #[default]
    Sum,
    /// The direction Σ s_g·u_g over the attracting generators, u_g the unit direction
    /// toward g (along its path's first leg with path distance) and s_g ∝ p_g^β, p_g its
    /// pull |w_g|/(d_g² + 1): the strongest pull leads, without its balance points.
    Sharpened,
}

/// How fast an agent flies along the field (`field.speed`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldSpeed {
    /// `agents.velocity_scale` times the field (the paper's).
    #[default]
    Scaled,
    /// `agents.max_speed` along the field's direction.
    Full,
}

/// The distance from an agent to a generator in the kernel (`field.distance`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldDistance {
    /// |p − g|: the paper's.
    #[default]
    Euclidean,
    /// The length of the shortest path through free cells; the force follows its first leg.
    Path,
}

/// How the field's force is computed (`field.solver`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FieldSolver {
    /// Σ over every generator: the paper's sum, and the default.
    #[default]
    Direct,
    /// The exact sum within `split_radius`, plus a smooth far part computed on the
    /// generator lattice once per weight update.
    Split,
}

impl Default for FieldConfig {
    fn default() -> Self {
        Self {
            generator_spacing: 1.0,
            border_weight: 300.0,
            k: 1.0,
            solver: FieldSolver::Direct,
            split_radius: 6.0,
            split_order: 6,
            distance: FieldDistance::Euclidean,
            combine: FieldCombine::Sum,
            sharpness: 4.0,
            speed: FieldSpeed::Scaled,
            endgame: 0.0,
            endgame_weight: -20.0,
        }
    }
}
