//! The grid graph every path search walks: a map's free cells, their eight moves, and the
//! searches over them (Dial's buckets in whole steps, Dijkstra and A* in metres).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::coverage::CoverageGrid;

/// The free cells of a grid and their neighbours: what both the sweeps and the grid search
/// walk over. Cells outside the grid are blocked.
#[derive(Clone, Debug)]
pub(crate) struct Cells {
    pub(crate) nx: usize,
    pub(crate) ny: usize,
    pub(crate) cell: f64,
    /// x-major (`ix * ny + iy`), as the coverage grid.
    pub(crate) free: Vec<bool>,
    /// The same, y-major (`iy * nx + ix`): a sweep reads a ring's rows in order.
    pub(super) free_by_row: Vec<bool>,
}

impl Cells {
    /// `nx` × `ny` cells of side `cell`, `free` x-major.
    pub(crate) fn new(nx: usize, ny: usize, cell: f64, free: Vec<bool>) -> Self {
        let free_by_row = (0..nx * ny).map(|i| free[(i % nx) * ny + i / nx]).collect();
        Self { nx, ny, cell, free, free_by_row }
    }

    /// The coverable cells of `grid`.
    pub(crate) fn of(grid: &CoverageGrid) -> Self {
        let free = (0..grid.cells_x * grid.cells_y).map(|i| grid.is_coverable(i)).collect();
        Self::new(grid.cells_x, grid.cells_y, grid.cell(), free)
    }

    pub(crate) fn is_free(&self, ix: i64, iy: i64) -> bool {
        ix >= 0
            && iy >= 0
            && (ix as usize) < self.nx
            && (iy as usize) < self.ny
            && self.free[ix as usize * self.ny + iy as usize]
    }

    /// The cell holding `p`, clamped into the grid.
    pub(crate) fn index_of(&self, p: [f64; 2]) -> usize {
        let at = |v: f64, n: usize| ((v / self.cell).max(0.0) as usize).min(n - 1);
        at(p[0], self.nx) * self.ny + at(p[1], self.ny)
    }

    /// The free cell an agent at `p` stands in: its own, or, when that one's centre lies in
    /// an obstacle, the free neighbour whose centre is nearest `p` (`None` if none is free).
    pub(crate) fn free_at(&self, p: [f64; 2], centre: impl Fn(usize) -> [f64; 2]) -> Option<usize> {
        let i = self.index_of(p);
        if self.free[i] {
            return Some(i);
        }
        let (ix, iy) = ((i / self.ny) as i64, (i % self.ny) as i64);
        let d2 = |j: usize| {
            let c = centre(j);
            (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2)
        };
        MOVES
            .iter()
            .filter(|&&(dx, dy)| self.is_free(ix + dx, iy + dy))
            .map(|&(dx, dy)| ((ix + dx) * self.ny as i64 + iy + dy) as usize)
            .min_by(|&a, &b| d2(a).total_cmp(&d2(b)).then(a.cmp(&b)))
    }

    /// Free cells diagonal to a convex corner of the blocked region: a blocked diagonal
    /// neighbour whose two sides (shared with this cell) are free. Ascending.
    pub(super) fn corners(&self) -> Vec<usize> {
        (0..self.free.len())
            .filter(|&i| {
                let (ix, iy) = ((i / self.ny) as i64, (i % self.ny) as i64);
                self.free[i]
                    && MOVES[4..].iter().any(|&(dx, dy)| {
                        !self.is_free(ix + dx, iy + dy)
                            && self.is_free(ix + dx, iy)
                            && self.is_free(ix, iy + dy)
                    })
            })
            .collect()
    }
}

/// The eight neighbours: the four sides, then the four diagonals.
pub(crate) const MOVES: [(i64, i64); 8] =
    [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

/// Grid-search steps, in fifths of a cell: a side step and a diagonal one (7/5 for √2:
/// a path at most 8% longer than the straight line).
pub(crate) const SIDE_STEP: u32 = 5;
pub(crate) const DIAGONAL_STEP: u32 = 7;

/// Shortest paths over a grid's free cells, 8-connected without cutting corners, in whole
/// steps (`SIDE_STEP`, `DIAGONAL_STEP`), by Dial's buckets: every cell settles once, in
/// order of cost, at a constant cost each.
#[derive(Clone, Debug, Default)]
pub(crate) struct GridSearch {
    /// Each cell's cost from the nearest source (`u32::MAX`: unreached).
    pub(crate) cost: Vec<u32>,
    buckets: Vec<Vec<u32>>,
}

impl GridSearch {
    /// Costs from the nearest of `sources` (free cells) to every free cell of `cells`.
    pub(crate) fn run(&mut self, cells: &Cells, sources: impl IntoIterator<Item = usize>) {
        let ny = cells.ny as i64;
        self.cost.clear();
        self.cost.resize(cells.free.len(), u32::MAX);
        let width = DIAGONAL_STEP as usize + 1;
        self.buckets.resize_with(width, Vec::new);
        self.buckets.iter_mut().for_each(Vec::clear);
        let mut pending = 0usize;
        for s in sources {
            if cells.free[s] && self.cost[s] != 0 {
                self.cost[s] = 0;
                self.buckets[0].push(s as u32);
                pending += 1;
            }
        }
        let mut d = 0u32;
        while pending > 0 {
            let slot = d as usize % width;
            let mut bucket = std::mem::take(&mut self.buckets[slot]);
            pending -= bucket.len();
            for &i in &bucket {
                if self.cost[i as usize] != d {
                    continue; // reached more cheaply since it was queued
                }
                let (ix, iy) = (i as i64 / ny, i as i64 % ny);
                for (k, &(dx, dy)) in MOVES.iter().enumerate() {
                    if !cells.is_free(ix + dx, iy + dy)
                        || (k >= 4 && !(cells.is_free(ix + dx, iy) && cells.is_free(ix, iy + dy)))
                    {
                        continue;
                    }
                    let j = ((ix + dx) * ny + iy + dy) as usize;
                    let step = if k < 4 { SIDE_STEP } else { DIAGONAL_STEP };
                    if d + step < self.cost[j] {
                        self.cost[j] = d + step;
                        self.buckets[(d + step) as usize % width].push(j as u32);
                        pending += 1;
                    }
                }
            }
            bucket.clear();
            self.buckets[slot] = bucket;
            d += 1;
        }
    }

    /// The cost of cell `c` in metres of a grid of `cell`-metre cells (∞: unreached).
    pub(crate) fn metres(&self, c: usize, cell: f64) -> f64 {
        match self.cost[c] {
            u32::MAX => f64::INFINITY,
            steps => steps as f64 * cell / SIDE_STEP as f64,
        }
    }
}

/// Euclidean distance (plain sqrt: no overflow care needed at area scales).
#[inline]
pub(super) fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// A queue entry of a best-first search: a key (a cost, or a cost plus an estimate) and a
/// node.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Open(pub(crate) f64, pub(crate) usize);

impl Eq for Open {}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Open {
    /// Nearest first (a max-heap reversed); ties by index, for a fixed order.
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

/// A graph with weighted moves over nodes `0..nodes()`: what `BestFirst` searches.
pub(crate) trait Graph {
    /// How many nodes.
    fn nodes(&self) -> usize;
    /// Calls `step(j, cost)` for each node `j` one move from node `i`, in a fixed order.
    fn moves_from(&self, i: usize, step: impl FnMut(usize, f64));
}

/// Shortest paths in metres from one node, nodes settled in order of cost plus an
/// estimate of what is left: with no estimate Dijkstra's search, with a consistent one
/// (a straight-line distance) A*. Keeps its arrays between runs, resetting only the nodes
/// the last run reached.
#[derive(Clone, Debug, Default)]
pub(crate) struct BestFirst {
    cost: Vec<f64>,
    came: Vec<u32>,
    touched: Vec<u32>,
    heap: BinaryHeap<Open>,
}

impl BestFirst {
    /// From node `from` of `graph`: calls `settle(node, cost)` for each node as it
    /// settles, until it returns true or none is left.
    pub(crate) fn run<G: Graph>(
        &mut self,
        graph: &G,
        from: usize,
        estimate: impl Fn(usize) -> f64,
        mut settle: impl FnMut(usize, f64) -> bool,
    ) {
        let n = graph.nodes();
        if self.cost.len() != n {
            self.cost = vec![f64::INFINITY; n];
            self.came = vec![u32::MAX; n];
            self.touched.clear();
        }
        for &i in &self.touched {
            self.cost[i as usize] = f64::INFINITY;
            self.came[i as usize] = u32::MAX;
        }
        self.touched.clear();
        self.heap.clear();
        self.cost[from] = 0.0;
        self.touched.push(from as u32);
        self.heap.push(Open(estimate(from), from));
        let Self { cost, came, touched, heap } = self;
        while let Some(Open(key, i)) = heap.pop() {
            let d = cost[i];
            if key > d + estimate(i) {
                continue; // reached more cheaply since it was queued
            }
            if settle(i, d) {
                return;
            }
            graph.moves_from(i, |j, step| {
                if d + step < cost[j] {
                    if cost[j] == f64::INFINITY {
                        touched.push(j as u32);
                    }
                    cost[j] = d + step;
                    came[j] = i as u32;
                    heap.push(Open(cost[j] + estimate(j), j));
                }
            });
        }
    }

    /// Node `i`'s cost from the last run's start (∞: not reached).
    pub(crate) fn cost(&self, i: usize) -> f64 {
        self.cost[i]
    }

    /// The node the last run reached node `i` from (`None`: its start, or not reached).
    pub(crate) fn came_from(&self, i: usize) -> Option<usize> {
        match self.came[i] {
            u32::MAX => None,
            before => Some(before as usize),
        }
    }
}
