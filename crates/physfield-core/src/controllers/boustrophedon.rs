//! The boustrophedon cellular decomposition (Choset and Pignon, 1997) of a map's coverage
//! grid, and collision-free paths across it: what the lawnmower plans with once obstacles
//! exist.
//!
//! The sweep line moves along x one grid column at a time. Each column's free cells form
//! runs along y; a run continues the decomposition cell of the run before it when the two
//! overlap and neither overlaps another run (no critical point between them). Where runs
//! split, merge, appear or end (an obstacle's critical points), new cells begin. So every
//! cell is a stack of consecutive columns with one run each, sweepable by vertical lanes,
//! and the cells tile the free grid exactly.

use std::collections::BinaryHeap;

use crate::config::{Config, Obstacle};
use crate::coverage::CoverageGrid;
use crate::map::clearance_at;
use crate::paths::Open;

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

/// The eight moves of the grid search, as (dx, dy); bit `k` of a cell's `moves` allows
/// move `k`.
const MOVES: [(i64, i64); 8] =
    [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

/// Collision-free paths on the coverage grid: A* over the cells whose centre keeps
/// `margin` from every obstacle and wall, moving only along segments that keep it too (a
/// wall thinner than a cell can stand between two free cells), then shortened by line of
/// sight.
#[derive(Clone)]
pub struct PathFinder {
    cells_y: usize,
    cell: f64,
    centres: Vec<[f64; 2]>,
    passable: Vec<bool>,
    moves: Vec<u8>,
    margin: f64,
}

/// What `PathFinder::explore` keeps between calls: each cell's cost and predecessor (only
/// the cells it touched are reset), and its queue.
#[derive(Default)]
pub struct Search {
    cost: Vec<f64>,
    came: Vec<u32>,
    touched: Vec<u32>,
    heap: BinaryHeap<Open>,
}

impl PathFinder {
    pub fn new(cfg: &Config, grid: &CoverageGrid, obstacles: &[Obstacle], margin: f64) -> Self {
        let n = grid.cells_x * grid.cells_y;
        let centres: Vec<[f64; 2]> = (0..n).map(|i| grid.centre_of(i)).collect();
        let passable: Vec<bool> =
            centres.iter().map(|&p| clearance_at(cfg, obstacles, p) >= margin).collect();
        let (nx, ny) = (grid.cells_x as i64, grid.cells_y as i64);
        let moves = (0..n)
            .map(|i| {
                let (ix, iy) = ((i / grid.cells_y) as i64, (i % grid.cells_y) as i64);
                let mut bits = 0u8;
                for (k, &(dx, dy)) in MOVES.iter().enumerate() {
                    let (x, y) = (ix + dx, iy + dy);
                    if !passable[i] || x < 0 || y < 0 || x >= nx || y >= ny {
                        continue;
                    }
                    let j = (x * ny + y) as usize;
                    let (a, b) = (centres[i], centres[j]);
                    let half = libm::hypot(b[0] - a[0], b[1] - a[1]) / 2.0;
                    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
                    // Distance is 1-Lipschitz: clear at the midpoint by half the segment
                    // plus the margin means clear all along; else look along it.
                    let clear = passable[j]
                        && (clearance_at(cfg, obstacles, mid) >= margin + half
                            || line_of_sight(obstacles, a, b, margin));
                    if clear {
                        bits |= 1 << k;
                    }
                }
                bits
            })
            .collect();
        Self { cells_y: grid.cells_y, cell: grid.cell(), centres, passable, moves, margin }
    }

    /// A newly found obstacle `o` (a map sensed in flight): the cells it leaves too little
    /// room in become impassable, and the moves it blocks are taken away, exactly as
    /// `new` would have built them with `o` among its obstacles.
    pub fn block(&mut self, o: &Obstacle) {
        let ny = self.cells_y as i64;
        let nx = self.centres.len() as i64 / ny;
        let reach = self.margin + 2.0 * self.cell;
        let [x0, y0, x1, y1] = o.bounds();
        let at = |v: f64, n: i64| ((v / self.cell).floor() as i64).clamp(0, n - 1);
        let (xs, ys) =
            (at(x0 - reach, nx)..=at(x1 + reach, nx), at(y0 - reach, ny)..=at(y1 + reach, ny));
        for ix in xs.clone() {
            for iy in ys.clone() {
                let i = (ix * ny + iy) as usize;
                if self.passable[i] && o.distance(self.centres[i]) < self.margin {
                    self.passable[i] = false;
                    self.moves[i] = 0;
                }
            }
        }
        let one = std::slice::from_ref(o);
        for ix in xs {
            for iy in ys.clone() {
                let i = (ix * ny + iy) as usize;
                for (k, &(dx, dy)) in MOVES.iter().enumerate() {
                    let (x, y) = (ix + dx, iy + dy);
                    if self.moves[i] & (1 << k) == 0 || x < 0 || y < 0 || x >= nx || y >= ny {
                        continue;
                    }
                    let j = (x * ny + y) as usize;
                    let (a, b) = (self.centres[i], self.centres[j]);
                    let half = libm::hypot(b[0] - a[0], b[1] - a[1]) / 2.0;
                    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
                    let clear = self.passable[j]
                        && (o.distance(mid) >= self.margin + half
                            || line_of_sight(one, a, b, self.margin));
                    if !clear {
                        self.moves[i] &= !(1 << k);
                    }
                }
            }
        }
    }

    /// Whether the segment from `a` to `b` runs over passable cells alone.
    pub fn is_clear(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.passable_line(a, b)
    }

    /// The passable cell nearest `p`: its own cell when passable, else the nearest of all.
    pub fn cell_near(&self, p: [f64; 2]) -> Option<usize> {
        let own = self.cell_of(p);
        if self.passable[own] {
            return Some(own);
        }
        self.nearest(p)
    }

    /// How many cells the grid has.
    pub fn cells(&self) -> usize {
        self.centres.len()
    }

    /// Centre of cell `i`.
    pub fn centre(&self, i: usize) -> [f64; 2] {
        self.centres[i]
    }

    /// Dijkstra from cell `from` over the passable cells (the moves of `astar`): calls
    /// `visit(cell, cost)` for each cell as it settles, nearest first, until it returns
    /// true or none is left. `search` keeps the predecessors for `route`.
    pub fn explore(
        &self,
        from: usize,
        search: &mut Search,
        mut visit: impl FnMut(usize, f64) -> bool,
    ) {
        let n = self.centres.len();
        if search.cost.len() != n {
            search.cost = vec![f64::INFINITY; n];
            search.came = vec![u32::MAX; n];
        }
        for &i in &search.touched {
            search.cost[i as usize] = f64::INFINITY;
            search.came[i as usize] = u32::MAX;
        }
        search.touched.clear();
        search.heap.clear();
        search.cost[from] = 0.0;
        search.touched.push(from as u32);
        search.heap.push(Open(0.0, from));
        let ny = self.cells_y as i64;
        while let Some(Open(d, i)) = search.heap.pop() {
            if d > search.cost[i] {
                continue;
            }
            if visit(i, d) {
                return;
            }
            let (ix, iy) = ((i / self.cells_y) as i64, (i % self.cells_y) as i64);
            for (k, &(dx, dy)) in MOVES.iter().enumerate() {
                if self.moves[i] & (1 << k) == 0 {
                    continue;
                }
                let side = |x: i64, y: i64| self.passable[(x * ny + y) as usize];
                if dx != 0 && dy != 0 && !(side(ix + dx, iy) && side(ix, iy + dy)) {
                    continue;
                }
                let j = ((ix + dx) * ny + iy + dy) as usize;
                let step = libm::hypot(
                    self.centres[j][0] - self.centres[i][0],
                    self.centres[j][1] - self.centres[i][1],
                );
                if d + step < search.cost[j] {
                    if search.cost[j] == f64::INFINITY {
                        search.touched.push(j as u32);
                    }
                    search.cost[j] = d + step;
                    search.came[j] = i as u32;
                    search.heap.push(Open(d + step, j));
                }
            }
        }
    }

    /// Waypoints from `from` to the centre of cell `to`, `to` last, along the cells of the
    /// last `explore` (which reached `to`), shortened where the straight line between
    /// two of them runs over passable cells alone.
    pub fn route(&self, search: &Search, from: [f64; 2], to: usize) -> Vec<[f64; 2]> {
        let mut cells = vec![to];
        while let Some(&c) = cells.last() {
            match search.came[c] {
                u32::MAX => break,
                before => cells.push(before as usize),
            }
        }
        cells.reverse();
        let mut points = vec![from];
        points.extend(cells.iter().map(|&c| self.centres[c]));
        let mut out = Vec::new();
        let mut at = 0;
        while at + 1 < points.len() {
            let far = (at + 1..points.len())
                .rev()
                .find(|&j| self.passable_line(points[at], points[j]))
                .unwrap_or(at + 1);
            out.push(points[far]);
            at = far;
        }
        out
    }

    /// Whether the segment from `a` to `b` runs over passable cells alone (looked at every
    /// quarter cell).
    fn passable_line(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        let steps = (libm::hypot(b[0] - a[0], b[1] - a[1]) / (self.cell / 4.0)).ceil() as usize;
        (0..=steps).all(|k| {
            let t = if steps == 0 { 0.0 } else { k as f64 / steps as f64 };
            self.passable[self.cell_of([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t])]
        })
    }

    /// The cell holding `p`, clamped into the grid.
    pub fn cell_of(&self, p: [f64; 2]) -> usize {
        let ny = self.cells_y;
        let nx = self.centres.len() / ny;
        let at = |v: f64, n: usize| ((v / self.cell).max(0.0) as usize).min(n - 1);
        at(p[0], nx) * ny + at(p[1], ny)
    }

    /// The passable cell nearest `p`.
    fn nearest(&self, p: [f64; 2]) -> Option<usize> {
        let d =
            |i: usize| (self.centres[i][0] - p[0]).powi(2) + (self.centres[i][1] - p[1]).powi(2);
        (0..self.centres.len()).filter(|&i| self.passable[i]).min_by(|&a, &b| d(a).total_cmp(&d(b)))
    }

    /// Waypoints from `a` to `b`, `b` last, not counting `a`: straight when the line is
    /// clear, else along the grid (cell centres, shortened where a straight line is clear).
    pub fn path(&self, obstacles: &[Obstacle], a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 2]> {
        let clear = |p, q| line_of_sight(obstacles, p, q, self.margin);
        if clear(a, b) {
            return vec![b];
        }
        let (Some(from), Some(to)) = (self.nearest(a), self.nearest(b)) else {
            return vec![b];
        };
        let mut points = vec![a];
        points.extend(self.astar(from, to).into_iter().map(|i| self.centres[i]));
        points.push(b);
        // String pulling: from each kept point, on to the farthest one in sight.
        let mut out = Vec::new();
        let mut at = 0;
        while at + 1 < points.len() {
            let far = (at + 1..points.len())
                .rev()
                .find(|&j| clear(points[at], points[j]))
                .unwrap_or(at + 1);
            out.push(points[far]);
            at = far;
        }
        out
    }

    /// Cells from `from` to `to` (both included), 8-connected without cutting corners.
    fn astar(&self, from: usize, to: usize) -> Vec<usize> {
        let ny = self.cells_y as i64;
        let n = self.centres.len();
        let h = |i: usize| {
            libm::hypot(
                self.centres[i][0] - self.centres[to][0],
                self.centres[i][1] - self.centres[to][1],
            )
        };
        let mut cost = vec![f64::INFINITY; n];
        let mut came = vec![usize::MAX; n];
        let mut heap = BinaryHeap::new();
        cost[from] = 0.0;
        heap.push(Open(h(from), from));
        while let Some(Open(_, i)) = heap.pop() {
            if i == to {
                break;
            }
            let (ix, iy) = ((i / self.cells_y) as i64, (i % self.cells_y) as i64);
            for (k, &(dx, dy)) in MOVES.iter().enumerate() {
                let (x, y) = (ix + dx, iy + dy);
                if self.moves[i] & (1 << k) == 0 {
                    continue;
                }
                let j = (x * ny + y) as usize;
                let side = |x: i64, y: i64| self.passable[(x * ny + y) as usize];
                if dx != 0 && dy != 0 && !(side(ix + dx, iy) && side(ix, iy + dy)) {
                    continue;
                }
                let step = libm::hypot(
                    self.centres[j][0] - self.centres[i][0],
                    self.centres[j][1] - self.centres[i][1],
                );
                if cost[i] + step < cost[j] {
                    cost[j] = cost[i] + step;
                    came[j] = i;
                    heap.push(Open(cost[j] + h(j), j));
                }
            }
        }
        if came[to] == usize::MAX && from != to {
            return vec![to];
        }
        let mut path = vec![to];
        while *path.last().expect("non-empty") != from {
            path.push(came[*path.last().expect("non-empty")]);
        }
        path.reverse();
        path
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    fn grid_of(obstacles: Vec<Obstacle>) -> (Config, CoverageGrid) {
        let mut cfg = Config::default();
        cfg.area.obstacles = obstacles;
        let grid = CoverageGrid::new(&cfg);
        (cfg, grid)
    }

    #[test]
    fn blocking_an_obstacle_builds_the_grid_new_would_with_it() {
        let (cfg, grid) = grid_of(Vec::new());
        let found = [
            Obstacle::Box { center: [7.5, 7.5], size: [1.0, 1.0] },
            Obstacle::Box { center: [8.5, 7.5], size: [1.0, 1.0] },
            Obstacle::Box { center: [15.5, 3.5], size: [1.0, 1.0] },
        ];
        let mut grown = PathFinder::new(&cfg, &grid, &[], 0.35);
        for o in &found {
            grown.block(o);
        }
        let whole = PathFinder::new(&cfg, &grid, &found, 0.35);
        assert_eq!(grown.passable, whole.passable);
        assert_eq!(grown.moves, whole.moves);
        assert!(
            !grown.is_clear([5.5, 7.5], [10.5, 7.5]) && grown.is_clear([5.5, 12.5], [10.5, 12.5])
        );
    }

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

    #[test]
    fn planned_paths_never_cross_an_obstacle() {
        let obstacles = vec![
            Obstacle::Box { center: [10.0, 10.0], size: [2.0, 16.0] },
            Obstacle::Circle { center: [4.0, 14.0], radius: 2.0 },
        ];
        let (cfg, grid) = grid_of(obstacles.clone());
        let paths = PathFinder::new(&cfg, &grid, &obstacles, 0.3);
        for (a, b) in
            [([2.0, 10.0], [18.0, 10.0]), ([5.0, 17.5], [15.0, 2.0]), ([1.0, 1.0], [3.0, 18.0])]
        {
            let path = paths.path(&obstacles, a, b);
            assert_eq!(*path.last().unwrap(), b);
            let mut at = a;
            for &p in &path {
                assert!(line_of_sight(&obstacles, at, p, 0.25), "{at:?} → {p:?} on {a:?} → {b:?}");
                at = p;
            }
        }
    }
}
