//! The coverage grid (docs/model.md): which cells the team has sensed, and how often.

use crate::config::{Config, Obstacle};

/// Square cells over the area, x-major (`index = ix * cells_y + iy`), as Python sees them.
#[derive(Clone, Debug)]
pub struct CoverageGrid {
    pub cells_x: usize,
    pub cells_y: usize,
    cell: f64,
    width: f64,
    height: f64,
    sensor_radius: f64,
    /// Area of each cell inside the search area, m²; zero for cells under obstacles.
    coverable_area: Vec<f64>,
    /// No cell is under an obstacle: the per-sample check of `coverable_area` is skipped
    /// (a load on every agent's every step, and it stalls there).
    all_coverable: bool,
    visits: Vec<u32>,
    /// Time each cell was last inside an agent's footprint; −∞ for never.
    last_seen: Vec<f64>,
    covered_m2: f64,
    covered_cells: usize,
    total_coverable_m2: f64,
}

impl CoverageGrid {
    /// The grid of the config's fixed obstacles.
    pub fn new(cfg: &Config) -> Self {
        Self::with_obstacles(cfg, &cfg.area.obstacles)
    }

    /// The grid of an area holding `obstacles` (an episode's map).
    pub fn with_obstacles(cfg: &Config, obstacles: &[Obstacle]) -> Self {
        let cell = cfg.coverage.cell;
        let (width, height) = (cfg.area.width, cfg.area.height);
        let cells_x = (width / cell).ceil() as usize;
        let cells_y = (height / cell).ceil() as usize;
        let mut coverable_area = Vec::with_capacity(cells_x * cells_y);
        for ix in 0..cells_x {
            for iy in 0..cells_y {
                let (x0, y0) = (ix as f64 * cell, iy as f64 * cell);
                coverable_area.push(((x0 + cell).min(width) - x0) * ((y0 + cell).min(height) - y0));
            }
        }
        let n = coverable_area.len();
        let mut grid = Self {
            cells_x,
            cells_y,
            cell,
            width,
            height,
            sensor_radius: cfg.coverage.sensor_radius,
            visits: vec![0; n],
            all_coverable: true,
            last_seen: vec![f64::NEG_INFINITY; n],
            coverable_area,
            covered_m2: 0.0,
            covered_cells: 0,
            total_coverable_m2: 0.0,
        };
        // A cell is blocked when its centre lies inside an obstacle. Only the cells that
        // meet an obstacle's bounding box are tested: an occupancy map has thousands.
        for o in obstacles {
            let [x0, y0, x1, y1] = o.bounds();
            let window = [
                grid.cell_index(x0, cells_x)..grid.cell_index(x1, cells_x) + 1,
                grid.cell_index(y0, cells_y)..grid.cell_index(y1, cells_y) + 1,
            ];
            for i in grid.cells_in(window, |_, centre| o.distance(centre) < 0.0) {
                grid.coverable_area[i] = 0.0;
            }
        }
        grid.total_coverable_m2 = grid.coverable_area.iter().sum();
        grid.all_coverable = grid.coverable_area.iter().all(|&a| a > 0.0);
        grid
    }

    fn cell_index(&self, v: f64, n: usize) -> usize {
        // v / 1 is v: the default 1 m cell skips a division on every agent's every step.
        let scaled = if self.cell == 1.0 { v } else { v / self.cell };
        // Truncation is floor for the non-negative values left by max(0), without a libm
        // call; clamping before the cast is the same index as after it, and cheaper.
        scaled.max(0.0).min((n - 1) as f64) as usize
    }

    pub(crate) fn cell_centre(&self, ix: usize, iy: usize) -> [f64; 2] {
        let x0 = ix as f64 * self.cell;
        let y0 = iy as f64 * self.cell;
        [
            (x0 + (x0 + self.cell).min(self.width)) / 2.0,
            (y0 + (y0 + self.cell).min(self.height)) / 2.0,
        ]
    }

    /// Whether an agent centred at `p` senses cell (ix, iy).
    fn senses(&self, p: [f64; 2], ix: usize, iy: usize) -> bool {
        if self.sensor_radius == 0.0 {
            self.cell_index(p[0], self.cells_x) == ix && self.cell_index(p[1], self.cells_y) == iy
        } else {
            let c = self.cell_centre(ix, iy);
            (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2) <= self.sensor_radius.powi(2)
        }
    }

    /// Records one agent sample at time `t`. A visit is counted when a cell enters the
    /// agent's footprint: it is sensed from `p` but was not from the same agent's previous
    /// position `prev`. Every sensed cell's last-seen time becomes `t`.
    #[inline]
    pub fn observe(&mut self, p: [f64; 2], prev: Option<[f64; 2]>, t: f64) {
        self.observe_noting(p, prev, t, |_| {});
    }

    /// `observe`, calling `first(i)` for each cell `i` this sample covers for the first time.
    #[inline]
    pub fn observe_noting(
        &mut self,
        p: [f64; 2],
        prev: Option<[f64; 2]>,
        t: f64,
        first: impl FnMut(usize),
    ) {
        if self.sensor_radius == 0.0 {
            self.observe_centre(p, prev, t, first);
        } else {
            self.observe_disc(p, prev, t, first);
        }
    }

    /// `observe` for the paper's sensor, the cell under the centre: one cell, no search
    /// (the same answers as `observe_disc` would give looking at that cell alone). Small
    /// enough to inline into the episode's step, which it runs for every agent.
    #[inline]
    fn observe_centre(
        &mut self,
        p: [f64; 2],
        prev: Option<[f64; 2]>,
        t: f64,
        mut first: impl FnMut(usize),
    ) {
        let (ix, iy) = (self.cell_index(p[0], self.cells_x), self.cell_index(p[1], self.cells_y));
        let i = ix * self.cells_y + iy;
        if !self.all_coverable && self.coverable_area[i] == 0.0 {
            return;
        }
        self.last_seen[i] = t;
        if !prev.is_some_and(|q| self.senses(q, ix, iy)) {
            self.visit(i, &mut first);
        }
    }

    fn observe_disc(
        &mut self,
        p: [f64; 2],
        prev: Option<[f64; 2]>,
        t: f64,
        mut first: impl FnMut(usize),
    ) {
        let r = self.sensor_radius;
        let (ix0, ix1) =
            (self.cell_index(p[0] - r, self.cells_x), self.cell_index(p[0] + r, self.cells_x));
        let (iy0, iy1) =
            (self.cell_index(p[1] - r, self.cells_y), self.cell_index(p[1] + r, self.cells_y));
        for ix in ix0..=ix1 {
            for iy in iy0..=iy1 {
                let i = ix * self.cells_y + iy;
                if self.coverable_area[i] == 0.0 || !self.senses(p, ix, iy) {
                    continue;
                }
                self.last_seen[i] = t;
                if prev.is_some_and(|q| self.senses(q, ix, iy)) {
                    continue;
                }
                self.visit(i, &mut first);
            }
        }
    }

    /// A new visit to coverable cell `i`; its first covers it.
    #[inline]
    fn visit(&mut self, i: usize, first: &mut impl FnMut(usize)) {
        if self.visits[i] == 0 {
            self.covered_m2 += self.coverable_area[i];
            self.covered_cells += 1;
            first(i);
        }
        self.visits[i] = self.visits[i].saturating_add(1);
    }

    /// Takes in what `other`, a grid of the same map, knows: each cell's larger visit
    /// count and latest sensing time. Commutative and idempotent, and a cell neither has
    /// sensed stays unsensed. (`covered_m2` adds the newly known cells in index order.)
    pub fn merge_from(&mut self, other: &CoverageGrid) {
        debug_assert_eq!(self.visits.len(), other.visits.len());
        for i in 0..self.visits.len() {
            let (mine, theirs) = (self.visits[i], other.visits[i]);
            if theirs > mine {
                if mine == 0 {
                    self.covered_m2 += self.coverable_area[i];
                    self.covered_cells += 1;
                }
                self.visits[i] = theirs;
            }
            if other.last_seen[i] > self.last_seen[i] {
                self.last_seen[i] = other.last_seen[i];
            }
        }
    }

    /// Area of coverable cell `i`, m².
    pub fn cell_area(&self, i: usize) -> f64 {
        self.coverable_area[i]
    }

    pub fn covered_m2(&self) -> f64 {
        self.covered_m2
    }

    pub fn covered_cells(&self) -> usize {
        self.covered_cells
    }

    pub fn coverable_m2(&self) -> f64 {
        self.total_coverable_m2
    }

    pub fn fraction(&self) -> f64 {
        if self.total_coverable_m2 > 0.0 {
            self.covered_m2 / self.total_coverable_m2
        } else {
            0.0
        }
    }

    /// Idleness at `t` (Machado et al. 2003): how long each coverable cell has gone
    /// unsensed (since the start, for one never sensed), as its area-weighted mean and its
    /// largest.
    pub fn idleness(&self, t: f64) -> (f64, f64) {
        let (mut weighted, mut area, mut worst) = (0.0, 0.0, 0.0_f64);
        for (&a, &seen) in self.coverable_area.iter().zip(&self.last_seen) {
            if a > 0.0 {
                let idle = t - seen.max(0.0);
                weighted += a * idle;
                area += a;
                worst = worst.max(idle);
            }
        }
        (if area > 0.0 { weighted / area } else { 0.0 }, worst)
    }

    pub fn visits(&self) -> &[u32] {
        &self.visits
    }

    /// When each cell was last sensed (−∞: never).
    pub fn last_seen(&self) -> &[f64] {
        &self.last_seen
    }

    /// Indices of the coverable cells whose centre satisfies `keep`, for a `keep` that
    /// holds only within `reach` (each axis) of `p`: x-major, as a scan of the whole grid
    /// would list them, looking at the cells near `p` alone.
    pub fn coverable_cells_near(
        &self,
        p: [f64; 2],
        reach: f64,
        mut keep: impl FnMut([f64; 2]) -> bool,
    ) -> Vec<usize> {
        self.cells_in(self.window(p, reach), |i, c| self.coverable_area[i] > 0.0 && keep(c))
    }

    /// The cells, coverable or not, within `reach` of `p` (each axis) whose centre
    /// satisfies `keep`.
    pub fn cells_near(
        &self,
        p: [f64; 2],
        reach: f64,
        mut keep: impl FnMut([f64; 2]) -> bool,
    ) -> Vec<usize> {
        self.cells_in(self.window(p, reach), |_, c| keep(c))
    }

    /// Cell index ranges holding every centre within `reach` of `p` (a cell's centre lies
    /// in the cell).
    fn window(&self, p: [f64; 2], reach: f64) -> [std::ops::Range<usize>; 2] {
        let range =
            |v: f64, n: usize| self.cell_index(v - reach, n)..self.cell_index(v + reach, n) + 1;
        [range(p[0], self.cells_x), range(p[1], self.cells_y)]
    }

    fn cells_in(
        &self,
        [xs, ys]: [std::ops::Range<usize>; 2],
        mut keep: impl FnMut(usize, [f64; 2]) -> bool,
    ) -> Vec<usize> {
        let mut cells = Vec::new();
        for ix in xs {
            for iy in ys.clone() {
                let i = ix * self.cells_y + iy;
                if keep(i, self.cell_centre(ix, iy)) {
                    cells.push(i);
                }
            }
        }
        cells
    }

    /// The cell holding point `p` (a point outside the area: the edge cell nearest it).
    pub fn index_at(&self, p: [f64; 2]) -> usize {
        self.cell_index(p[0], self.cells_x) * self.cells_y + self.cell_index(p[1], self.cells_y)
    }

    /// Whether an agent centred at `p` senses cell `i`.
    pub fn senses_cell(&self, p: [f64; 2], i: usize) -> bool {
        self.senses(p, i / self.cells_y, i % self.cells_y)
    }

    /// Calls `f(i)` for every coverable cell an agent centred at `p` senses now.
    pub fn for_each_sensed(&self, p: [f64; 2], mut f: impl FnMut(usize)) {
        if self.sensor_radius == 0.0 {
            let i = self.index_at(p);
            if self.coverable_area[i] > 0.0 {
                f(i);
            }
            return;
        }
        let [xs, ys] = self.window(p, self.sensor_radius);
        for ix in xs {
            for iy in ys.clone() {
                let i = ix * self.cells_y + iy;
                if self.coverable_area[i] > 0.0 && self.senses(p, ix, iy) {
                    f(i);
                }
            }
        }
    }

    /// Centre of cell `i` (x-major index).
    pub fn centre_of(&self, i: usize) -> [f64; 2] {
        self.cell_centre(i / self.cells_y, i % self.cells_y)
    }

    /// Whether cell `i` can be covered.
    pub fn is_coverable(&self, i: usize) -> bool {
        self.coverable_area[i] > 0.0
    }

    /// Side of a cell, metres.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Whether every coverable cell can be reached from every other one through
    /// coverable cells sharing a side (a flood fill; true for a grid with none).
    pub fn coverable_connected(&self) -> bool {
        let (nx, ny) = (self.cells_x, self.cells_y);
        let Some(first) = (0..nx * ny).find(|&i| self.is_coverable(i)) else {
            return true;
        };
        let mut seen = vec![false; nx * ny];
        let mut stack = vec![first];
        seen[first] = true;
        let mut reached = 1;
        while let Some(i) = stack.pop() {
            let (ix, iy) = (i / ny, i % ny);
            let sides = [
                (ix > 0).then(|| i - ny),
                (ix + 1 < nx).then(|| i + ny),
                (iy > 0).then(|| i - 1),
                (iy + 1 < ny).then(|| i + 1),
            ];
            for j in sides.into_iter().flatten() {
                if !seen[j] && self.is_coverable(j) {
                    seen[j] = true;
                    reached += 1;
                    stack.push(j);
                }
            }
        }
        reached == self.coverable_area.iter().filter(|&&a| a > 0.0).count()
    }

    /// Cells under obstacles cannot be covered.
    pub fn coverable_mask(&self) -> Vec<bool> {
        self.coverable_area.iter().map(|&a| a > 0.0).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Obstacle;

    #[test]
    fn agent_centre_covers_its_cell_once_per_entry() {
        let mut g = CoverageGrid::new(&Config::default());
        g.observe([0.5, 0.5], None, 0.0);
        g.observe([0.6, 0.5], Some([0.5, 0.5]), 0.0);
        assert_eq!(g.covered_m2(), 1.0);
        assert_eq!(g.visits()[0], 1);
        g.observe([1.5, 0.5], Some([0.6, 0.5]), 0.0);
        g.observe([0.5, 0.5], Some([1.5, 0.5]), 0.0);
        assert_eq!(g.covered_m2(), 2.0);
        assert_eq!(g.visits()[0], 2);
        assert_eq!(g.visits()[20], 1);
    }

    #[test]
    fn samples_outside_the_area_fall_in_its_edge_cells() {
        for cell in [1.0, 0.7] {
            let mut cfg = Config::default();
            cfg.coverage.cell = cell;
            let mut g = CoverageGrid::new(&cfg);
            let (nx, ny) = (g.cells_x, g.cells_y);
            g.observe([-3.0, 25.0], None, 0.0);
            g.observe([f64::NAN, 1e300], None, 0.0);
            assert_eq!(g.visits()[ny - 1], 2, "cell (0, last), {cell} m");
            g.observe([20.0, 0.0], None, 0.0);
            assert_eq!(g.visits()[(nx - 1) * ny], 1, "cell (last, 0), {cell} m");
        }
    }

    #[test]
    fn sensor_radius_covers_a_disc_of_cells() {
        let mut cfg = Config::default();
        cfg.coverage.sensor_radius = 1.0;
        let mut g = CoverageGrid::new(&cfg);
        g.observe([5.5, 5.5], None, 0.0);
        assert_eq!(g.covered_cells(), 5);
    }

    #[test]
    fn obstacle_cells_are_not_coverable() {
        let mut cfg = Config::default();
        cfg.area.obstacles.push(Obstacle::Box { center: [10.0, 10.0], size: [4.0, 4.0] });
        let mut g = CoverageGrid::new(&cfg);
        assert_eq!(g.coverable_m2(), 400.0 - 16.0);
        g.observe([10.5, 10.5], None, 0.0);
        assert_eq!(g.covered_m2(), 0.0);
    }

    #[test]
    fn partial_edge_cells_count_their_inside_area() {
        let mut cfg = Config::default();
        cfg.area.width = 2.5;
        cfg.area.height = 1.0;
        let g = CoverageGrid::new(&cfg);
        assert_eq!(g.cells_x, 3);
        assert!((g.coverable_m2() - 2.5).abs() < 1e-12);
    }
}
