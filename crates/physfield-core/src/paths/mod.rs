//! Path distance (`field.distance = "path"`, docs/model.md#path-distance): the length of the
//! shortest path between two points that keeps to a map's free cells, for the field's
//! kernel and its inputs; and the grid search that the path inputs and the planners share.
//!
//! A map's free cells are its coverable cells (centres outside every obstacle). In a plane
//! with obstacles the shortest path between two points is straight where they see each
//! other, and otherwise bends only at convex corners of the obstacles (the visibility
//! graph: Lozano-Pérez and Wesley, 1979). So a `PathField` keeps, once per map:
//! - which generators each cell sees: a sweep of light outward from every generator;
//! - the corners (free cells diagonal to a blocked cell's convex corner) and which cells
//!   see each of them, from a sweep from every corner;
//! - every corner's path distance to every generator (Dijkstra over the corners).
//!
//! An agent at `p`, in cell `c`, is `|p − g|` from a generator `g` that `c` sees (the
//! straight-line kernel, bit for bit), and otherwise `|p − k| + D(k, g)` through the corner
//! `k` that `c` sees and that minimises the path from `c`'s centre (kept per cell once
//! asked for), the path's first leg running from `p` to that corner. A generator in a
//! blocked cell, or one no path reaches, has no influence.

mod field;
mod grid;
mod kernel;
#[cfg(test)]
mod tests;
mod visibility;

pub(crate) use field::silent_generators;
pub use field::PathField;
pub(crate) use grid::{BestFirst, Cells, Graph, GridSearch, MOVES};
pub(crate) use kernel::PathScratch;
