//! Collision-free paths for the planners (the lawnmowers and frontier): the grid graph of
//! the cells whose centre keeps a margin from every obstacle and wall, its moves only
//! along segments that keep it too, searched by the grid layer's Dijkstra and A* and
//! shortened by line of sight.

use crate::config::clearance_at;
use crate::config::{Config, Obstacle};
use crate::coverage::CoverageGrid;
use crate::paths::{BestFirst, Graph, MOVES};

use super::boustrophedon::line_of_sight;
use super::View;

/// Collision-free paths on the coverage grid: A* over the cells whose centre keeps
/// `margin` from every obstacle and wall, moving only along segments that keep it too (a
/// wall thinner than a cell can stand between two free cells), then shortened by line of
/// sight.
#[derive(Clone)]
pub(crate) struct PathFinder {
    cells_y: usize,
    cell: f64,
    centres: Vec<[f64; 2]>,
    passable: Vec<bool>,
    /// Bit `k` of a cell's byte allows move `MOVES[k]`.
    moves: Vec<u8>,
    margin: f64,
}

impl PathFinder {
    pub(crate) fn new(
        cfg: &Config,
        grid: &CoverageGrid,
        obstacles: &[Obstacle],
        margin: f64,
    ) -> Self {
        let n = grid.cells_x * grid.cells_y;
        let centres: Vec<[f64; 2]> = (0..n).map(|i| grid.centre_of(i)).collect();
        let passable: Vec<bool> =
            centres.iter().map(|&p| clearance_at(cfg, obstacles, p) >= margin).collect();
        let mut paths = Self {
            cells_y: grid.cells_y,
            cell: grid.cell(),
            centres,
            passable,
            moves: vec![0; n],
            margin,
        };
        for i in 0..n {
            if !paths.passable[i] {
                continue;
            }
            for (k, j) in paths.neighbours(i) {
                let clear = paths.passable[j]
                    && paths.move_keeps_clear(i, j, |p| clearance_at(cfg, obstacles, p), obstacles);
                if clear {
                    paths.moves[i] |= 1 << k;
                }
            }
        }
        paths
    }

    /// A newly found obstacle `o` (a map sensed in flight): the cells it leaves too little
    /// room in become impassable, and the moves it blocks are taken away, exactly as
    /// `new` would have built them with `o` among its obstacles.
    pub(crate) fn block(&mut self, o: &Obstacle) {
        let ny = self.cells_y as i64;
        let nx = self.centres.len() as i64 / ny;
        let reach = self.margin + 2.0 * self.cell;
        let [x0, y0, x1, y1] = o.bounds();
        let at = |v: f64, n: i64| ((v / self.cell).floor() as i64).clamp(0, n - 1);
        let (xs, ys) =
            (at(x0 - reach, nx)..=at(x1 + reach, nx), at(y0 - reach, ny)..=at(y1 + reach, ny));
        let near = || xs.clone().flat_map(|ix| ys.clone().map(move |iy| (ix * ny + iy) as usize));
        for i in near() {
            if self.passable[i] && o.distance(self.centres[i]) < self.margin {
                self.passable[i] = false;
                self.moves[i] = 0;
            }
        }
        let one = std::slice::from_ref(o);
        for i in near() {
            for (k, j) in self.neighbours(i) {
                if self.moves[i] & (1 << k) == 0 {
                    continue;
                }
                let clear = self.passable[j] && self.move_keeps_clear(i, j, |p| o.distance(p), one);
                if !clear {
                    self.moves[i] &= !(1 << k);
                }
            }
        }
    }

    /// The cells one move from cell `i` inside the grid, with the move's place in `MOVES`.
    fn neighbours(&self, i: usize) -> impl Iterator<Item = (usize, usize)> {
        let ny = self.cells_y as i64;
        let nx = self.centres.len() as i64 / ny;
        let (ix, iy) = (i as i64 / ny, i as i64 % ny);
        MOVES.iter().enumerate().filter_map(move |(k, &(dx, dy))| {
            let (x, y) = (ix + dx, iy + dy);
            (x >= 0 && y >= 0 && x < nx && y < ny).then_some((k, (x * ny + y) as usize))
        })
    }

    /// Whether the segment between the centres of cells `i` and `j` keeps `margin` from
    /// `obstacles`, whose clearance at a point is `clearance`. Distance is 1-Lipschitz:
    /// clear at the midpoint by half the segment plus the margin means clear all along;
    /// else look along it.
    fn move_keeps_clear(
        &self,
        i: usize,
        j: usize,
        clearance: impl Fn([f64; 2]) -> f64,
        obstacles: &[Obstacle],
    ) -> bool {
        let (a, b) = (self.centres[i], self.centres[j]);
        let half = libm::hypot(b[0] - a[0], b[1] - a[1]) / 2.0;
        let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        clearance(mid) >= self.margin + half || line_of_sight(obstacles, a, b, self.margin)
    }

    /// Whether the segment from `a` to `b` runs over passable cells alone.
    pub(crate) fn is_clear(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.passable_line(a, b)
    }

    /// The passable cell nearest `p`: its own cell when passable, else the nearest of all.
    pub(crate) fn cell_near(&self, p: [f64; 2]) -> Option<usize> {
        let own = self.cell_of(p);
        if self.passable[own] {
            return Some(own);
        }
        self.nearest(p)
    }

    /// How many cells the grid has.
    pub(crate) fn cells(&self) -> usize {
        self.centres.len()
    }

    /// Centre of cell `i`.
    pub(crate) fn centre(&self, i: usize) -> [f64; 2] {
        self.centres[i]
    }

    /// Dijkstra from cell `from` over the passable cells (the moves of `path`): calls
    /// `visit(cell, cost)` for each cell as it settles, nearest first, until it returns
    /// true or none is left. `search` keeps the predecessors for `route`.
    pub(crate) fn explore(
        &self,
        from: usize,
        search: &mut BestFirst,
        visit: impl FnMut(usize, f64) -> bool,
    ) {
        search.run(self, from, |_| 0.0, visit);
    }

    /// Waypoints from `from` to the centre of cell `to`, `to` last, along the cells of the
    /// last `explore` (which reached `to`), shortened where the straight line between
    /// two of them runs over passable cells alone.
    pub(crate) fn route(&self, search: &BestFirst, from: [f64; 2], to: usize) -> Vec<[f64; 2]> {
        let mut cells = vec![to];
        while let Some(before) = search.came_from(*cells.last().expect("non-empty")) {
            cells.push(before);
        }
        cells.reverse();
        let mut points = vec![from];
        points.extend(cells.iter().map(|&c| self.centres[c]));
        pull_string(&points, |a, b| self.passable_line(a, b))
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
    pub(crate) fn cell_of(&self, p: [f64; 2]) -> usize {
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
    /// clear, else along the grid (cell centres by A*, shortened where a straight line is
    /// clear).
    pub(crate) fn path(&self, obstacles: &[Obstacle], a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 2]> {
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
        pull_string(&points, clear)
    }

    /// Cells from `from` to `to` (both included), 8-connected without cutting corners (just
    /// `to` when no path reaches it).
    fn astar(&self, from: usize, to: usize) -> Vec<usize> {
        let target = self.centres[to];
        let estimate =
            |i: usize| libm::hypot(self.centres[i][0] - target[0], self.centres[i][1] - target[1]);
        let mut search = BestFirst::default();
        search.run(self, from, estimate, |i, _| i == to);
        if search.came_from(to).is_none() && from != to {
            return vec![to];
        }
        let mut path = vec![to];
        while let Some(before) = search.came_from(*path.last().expect("non-empty")) {
            path.push(before);
        }
        path.reverse();
        path
    }
}

impl Graph for PathFinder {
    fn nodes(&self) -> usize {
        self.centres.len()
    }

    /// The allowed moves from cell `i`, a diagonal one only where both cells beside it are
    /// passable (no corner cut), each as long as the segment between the cells' centres.
    fn moves_from(&self, i: usize, mut step: impl FnMut(usize, f64)) {
        let ny = self.cells_y as i64;
        let (ix, iy) = ((i / self.cells_y) as i64, (i % self.cells_y) as i64);
        let side = |x: i64, y: i64| self.passable[(x * ny + y) as usize];
        for (k, &(dx, dy)) in MOVES.iter().enumerate() {
            if self.moves[i] & (1 << k) == 0
                || dx != 0 && dy != 0 && !(side(ix + dx, iy) && side(ix, iy + dy))
            {
                continue;
            }
            let j = ((ix + dx) * ny + iy + dy) as usize;
            let length = libm::hypot(
                self.centres[j][0] - self.centres[i][0],
                self.centres[j][1] - self.centres[i][1],
            );
            step(j, length);
        }
    }
}

/// The planners' path grids: the team's, or on a sensed map with local comms each agent's
/// own, each taking in the cells its believer has found occupied since it last looked.
#[derive(Clone)]
pub(crate) struct BelievedPaths {
    grids: Vec<PathFinder>,
    /// How many of its believer's known-occupied cells each grid has taken in.
    taken: Vec<usize>,
}

impl BelievedPaths {
    /// `grids` copies of `grid` (one: the team's; one per agent: each agent's own).
    pub(crate) fn new(grid: PathFinder, grids: usize) -> Self {
        Self { grids: vec![grid; grids], taken: vec![0; grids] }
    }

    /// How many grids there are.
    pub(crate) fn len(&self) -> usize {
        self.grids.len()
    }

    /// Which grid agent `a` plans on.
    pub(crate) fn index_of(&self, a: usize) -> usize {
        a.min(self.grids.len() - 1)
    }

    /// The grid agent `a` plans on.
    pub(crate) fn of(&self, a: usize) -> &PathFinder {
        &self.grids[self.index_of(a)]
    }

    /// Grid `k`, to block what its believer bumped into.
    pub(crate) fn grid_mut(&mut self, k: usize) -> &mut PathFinder {
        &mut self.grids[k]
    }

    /// Takes into each grid, in order, the cells its believer (the team, or agent `k`)
    /// has found occupied since the last call, each as a box; the grids that took any in,
    /// each with its boxes. Nothing on a map known in advance.
    pub(crate) fn take_in(&mut self, view: &View) -> Vec<(usize, Vec<Obstacle>)> {
        let own = self.grids.len() > 1;
        let mut found = Vec::new();
        for k in 0..self.grids.len() {
            let Some(belief) = (if own { view.map_belief_of(k) } else { view.map_belief }) else {
                break;
            };
            let new: Vec<Obstacle> =
                belief.occupied_since(self.taken[k]).iter().map(|&c| belief.cell_box(c)).collect();
            self.taken[k] += new.len();
            if new.is_empty() {
                continue;
            }
            for o in &new {
                self.grids[k].block(o);
            }
            found.push((k, new));
        }
        found
    }
}

/// String pulling: from each kept point of `points`, on to the farthest one in sight by
/// `clear`; the points kept, the first left out.
fn pull_string(points: &[[f64; 2]], clear: impl Fn([f64; 2], [f64; 2]) -> bool) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let mut at = 0;
    while at + 1 < points.len() {
        let far =
            (at + 1..points.len()).rev().find(|&j| clear(points[at], points[j])).unwrap_or(at + 1);
        out.push(points[far]);
        at = far;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controllers::boustrophedon::grid_of;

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
