//! The boustrophedon cellular decomposition (Choset and Pignon, 1997) of a map's coverage
//! grid and its sweep lanes: what the lawnmower plans with once obstacles exist (its
//! paths between them come from `path_finder.rs`).
//!
//! The sweep line moves along x one grid column at a time. Each column's free cells form
//! runs along y; a run continues the decomposition cell of the run before it when the two
//! overlap and neither overlaps another run (no critical point between them). Where runs
//! split, merge, appear or end (an obstacle's critical points), new cells begin. So every
//! cell is a stack of consecutive columns with one run each, sweepable by vertical lanes,
//! and the cells tile the free grid exactly.

use crate::config::clearance_at;
use crate::config::{Config, Obstacle};
use crate::coverage::CoverageGrid;

/// One column's run of free grid cells: column `ix`, rows `iy0..=iy1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Run {
    pub ix: usize,
    pub iy0: usize,
    pub iy1: usize,
}

impl Run {
    fn overlaps(&self, other: &Run) -> bool {
        self.iy0 <= other.iy1 && other.iy0 <= self.iy1
    }

    fn len(&self) -> usize {
        self.iy1 - self.iy0 + 1
    }
}

/// A decomposition cell: runs of consecutive columns, left to right.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Cell {
    pub runs: Vec<Run>,
}

impl Cell {
    /// Grid cells it holds.
    pub fn size(&self) -> usize {
        self.runs.iter().map(Run::len).sum()
    }
}

/// The free runs of column `ix`, bottom to top.
fn column_runs(grid: &CoverageGrid, ix: usize) -> Vec<Run> {
    let ny = grid.cells_y;
    let mut runs = Vec::new();
    let mut start = None;
    for iy in 0..=ny {
        let free = iy < ny && grid.is_coverable(ix * ny + iy);
        match (free, start) {
            (true, None) => start = Some(iy),
            (false, Some(iy0)) => {
                runs.push(Run { ix, iy0, iy1: iy - 1 });
                start = None;
            }
            _ => {}
        }
    }
    runs
}

/// The decomposition of the grid's coverable cells, in the order cells close.
pub fn decompose(grid: &CoverageGrid) -> Vec<Cell> {
    let mut done = Vec::new();
    // Cells still open: each ends in a run of the previous column.
    let mut open: Vec<Cell> = Vec::new();
    let mut previous: Vec<Run> = Vec::new();
    for ix in 0..grid.cells_x {
        let runs = column_runs(grid, ix);
        let mut next_open = Vec::with_capacity(runs.len());
        let mut continued = vec![false; open.len()];
        for run in &runs {
            let touching: Vec<usize> =
                (0..previous.len()).filter(|&k| previous[k].overlaps(run)).collect();
            let sole = match touching[..] {
                [k] if runs.iter().filter(|r| r.overlaps(&previous[k])).count() == 1 => Some(k),
                _ => None,
            };
            match sole {
                Some(k) => {
                    let mut cell = std::mem::replace(&mut open[k], Cell { runs: Vec::new() });
                    cell.runs.push(*run);
                    continued[k] = true;
                    next_open.push(cell);
                }
                None => next_open.push(Cell { runs: vec![*run] }),
            }
        }
        for (cell, kept) in open.into_iter().zip(continued) {
            if !kept {
                done.push(cell);
            }
        }
        open = next_open;
        previous = runs;
    }
    done.extend(open);
    done
}

/// A sweep lane: from `0` to `1`, vertical.
pub type Lane = [[f64; 2]; 2];

/// Lanes `spacing` apart over each cell, bottom to top; one cell's lanes after another's.
/// Lane ends sit at the centres of each run's end cells, slid along the lane to keep
/// `margin` from obstacles where the run allows.
pub fn lanes_of(
    cfg: &Config,
    grid: &CoverageGrid,
    obstacles: &[Obstacle],
    cell: &Cell,
    spacing: f64,
    margin: f64,
) -> Vec<Lane> {
    let c = grid.cell();
    let first = cell.runs[0].ix;
    let x0 = first as f64 * c;
    let x1 = ((cell.runs[cell.runs.len() - 1].ix + 1) as f64 * c).min(cfg.area.width);
    let count = ((x1 - x0) / spacing).round().max(1.0) as usize;
    let width = (x1 - x0) / count as f64;
    (0..count)
        .map(|k| {
            let x = x0 + (k as f64 + 0.5) * width;
            let column = ((x / c) as usize).clamp(first, first + cell.runs.len() - 1);
            let run = cell.runs[column - first];
            let ny = grid.cells_y;
            let lo = grid.centre_of(run.ix * ny + run.iy0)[1];
            let hi = grid.centre_of(run.ix * ny + run.iy1)[1];
            let clear = |y: f64| clearance_at(cfg, obstacles, [x, y]) >= margin;
            let mid = (lo + hi) / 2.0;
            let slide = |from: f64| {
                let steps = 20;
                (0..=steps)
                    .map(|s| from + (mid - from) * s as f64 / steps as f64)
                    .find(|&y| clear(y))
                    .unwrap_or(from)
            };
            [[x, slide(lo)], [x, slide(hi)]]
        })
        .collect()
}

/// Whether the straight flight from `a` to `b` keeps `margin` from the obstacles (the walls
/// bound a convex area: a flight between two points inside stays inside)
/// (checked every tenth of the margin, at least every 5 cm).
pub fn line_of_sight(obstacles: &[Obstacle], a: [f64; 2], b: [f64; 2], margin: f64) -> bool {
    let length = libm::hypot(b[0] - a[0], b[1] - a[1]);
    let step = (margin / 10.0).clamp(1e-3, 0.05);
    let n = (length / step).ceil() as usize;
    (0..=n).all(|k| {
        let t = if n == 0 { 0.0 } else { k as f64 / n as f64 };
        let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
        obstacles.iter().all(|o| o.distance(p) >= margin)
    })
}

/// The default area holding `obstacles`, and its coverage grid (the planners' tests).
#[cfg(test)]
pub(super) fn grid_of(obstacles: Vec<Obstacle>) -> (Config, CoverageGrid) {
    let mut cfg = Config::default();
    cfg.area.obstacles = obstacles;
    let grid = CoverageGrid::new(&cfg);
    (cfg, grid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    /// Every coverable cell in exactly one decomposition cell, and nothing else.
    fn assert_tiles_exactly(grid: &CoverageGrid, cells: &[Cell]) {
        let mut seen = HashSet::new();
        for cell in cells {
            for (k, run) in cell.runs.iter().enumerate() {
                if k > 0 {
                    let before = cell.runs[k - 1];
                    assert_eq!(run.ix, before.ix + 1, "consecutive columns");
                    assert!(run.overlaps(&before), "runs of a cell touch");
                }
                for iy in run.iy0..=run.iy1 {
                    let i = run.ix * grid.cells_y + iy;
                    assert!(grid.is_coverable(i), "cell {i} is under an obstacle");
                    assert!(seen.insert(i), "cell {i} is in two cells");
                }
            }
        }
        let coverable = (0..grid.cells_x * grid.cells_y).filter(|&i| grid.is_coverable(i)).count();
        assert_eq!(seen.len(), coverable, "every coverable cell is in a cell");
    }

    #[test]
    fn an_empty_area_is_one_cell() {
        let (_, grid) = grid_of(vec![]);
        let cells = decompose(&grid);
        assert_eq!(cells.len(), 1);
        assert_tiles_exactly(&grid, &cells);
    }

    #[test]
    fn one_box_splits_the_area_into_four_cells() {
        let (_, grid) = grid_of(vec![Obstacle::Box { center: [10.0, 10.0], size: [4.0, 4.0] }]);
        let cells = decompose(&grid);
        assert_tiles_exactly(&grid, &cells);
        // Left of it, below, above, right of it.
        assert_eq!(cells.len(), 4);
        let sizes: Vec<usize> = cells.iter().map(Cell::size).collect();
        assert_eq!(sizes.iter().sum::<usize>(), 400 - 16);
        assert!(sizes.contains(&(8 * 20)) && sizes.iter().filter(|&&s| s == 4 * 8).count() == 2);
    }

    #[test]
    fn two_boxes_and_a_circle_tile_exactly() {
        for obstacles in [
            vec![
                Obstacle::Box { center: [6.0, 6.0], size: [3.0, 4.0] },
                Obstacle::Box { center: [14.0, 13.0], size: [4.0, 3.0] },
            ],
            vec![Obstacle::Circle { center: [9.3, 11.7], radius: 3.1 }],
            vec![
                Obstacle::Box { center: [10.0, 5.0], size: [2.0, 2.0] },
                Obstacle::Box { center: [10.0, 15.0], size: [2.0, 2.0] },
            ],
        ] {
            let (_, grid) = grid_of(obstacles);
            let cells = decompose(&grid);
            assert_tiles_exactly(&grid, &cells);
            assert!(cells.len() >= 4, "{}", cells.len());
        }
    }
}
