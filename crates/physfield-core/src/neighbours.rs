//! A uniform neighbour grid (a cell list): points binned into square cells once, so that
//! the points near a place are found without looking at all of them. Queries return
//! exactly what an all-pairs search finds, in index order, so sums over them keep their
//! bits.

/// Point indices binned by cell, each cell's indices ascending.
#[derive(Clone, Debug, Default)]
pub(crate) struct NeighbourGrid {
    origin: [f64; 2],
    cell: f64,
    dims: [usize; 2],
    /// Cell `c` holds `items[starts[c]..starts[c + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

/// Most cells per axis: keeps a grid small when points spread far apart.
const MAX_CELLS_PER_AXIS: usize = 1024;

impl NeighbourGrid {
    /// Bins the `points` for which `keep` holds into cells of side `cell` (at least) over
    /// their bounding box.
    pub(crate) fn rebuild(&mut self, points: &[[f64; 2]], keep: impl Fn(usize) -> bool, cell: f64) {
        self.rebuild_over(points, keep, cell, None);
    }

    /// `rebuild` over a box that holds `bounds` (`[min, max]`) as well as the points.
    pub(crate) fn rebuild_over(
        &mut self,
        points: &[[f64; 2]],
        keep: impl Fn(usize) -> bool,
        cell: f64,
        bounds: Option<[[f64; 2]; 2]>,
    ) {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        if let Some([b_lo, b_hi]) = bounds {
            (lo, hi) = (b_lo, b_hi);
        }
        for (i, p) in points.iter().enumerate() {
            if keep(i) {
                for a in 0..2 {
                    lo[a] = lo[a].min(p[a]);
                    hi[a] = hi[a].max(p[a]);
                }
            }
        }
        if lo[0] > hi[0] || lo[1] > hi[1] {
            (lo, hi) = ([0.0; 2], [0.0; 2]);
        }
        let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        self.cell = cell.max(extent / MAX_CELLS_PER_AXIS as f64).max(f64::MIN_POSITIVE);
        self.origin = lo;
        self.dims = [0, 1].map(|a| ((hi[a] - lo[a]) / self.cell) as usize + 1);
        let cells = self.dims[0] * self.dims[1];
        self.starts.clear();
        self.starts.resize(cells + 1, 0);
        self.cell_of.clear();
        for (i, p) in points.iter().enumerate() {
            let c = if keep(i) { self.cell_index(*p) } else { u32::MAX };
            self.cell_of.push(c);
            if c != u32::MAX {
                self.starts[c as usize + 1] += 1;
            }
        }
        for c in 0..cells {
            self.starts[c + 1] += self.starts[c];
        }
        self.items.clear();
        self.items.resize(self.starts[cells] as usize, 0);
        let mut next = self.starts.clone();
        // Points in index order: each cell's list comes out ascending.
        for (i, &c) in self.cell_of.iter().enumerate() {
            if c != u32::MAX {
                self.items[next[c as usize] as usize] = i as u32;
                next[c as usize] += 1;
            }
        }
    }

    /// The cell of `p`, clamped to the grid (clamping keeps the cell order, so a query's
    /// box of cells still holds every point inside it).
    fn axis_cell(&self, v: f64, axis: usize) -> usize {
        let u = ((v - self.origin[axis]) / self.cell).floor();
        u.clamp(0.0, (self.dims[axis] - 1) as f64) as usize
    }

    fn cell_index(&self, p: [f64; 2]) -> u32 {
        (self.axis_cell(p[0], 0) * self.dims[1] + self.axis_cell(p[1], 1)) as u32
    }

    fn cell_items(&self, cx: usize, cy: usize) -> &[u32] {
        let c = cx * self.dims[1] + cy;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// Every binned point within `radius` of `p` (and some a little farther), ascending,
    /// into `out`.
    pub(crate) fn near(&self, p: [f64; 2], radius: f64, out: &mut Vec<u32>) {
        out.clear();
        let (x0, x1) = (self.axis_cell(p[0] - radius, 0), self.axis_cell(p[0] + radius, 0));
        let (y0, y1) = (self.axis_cell(p[1] - radius, 1), self.axis_cell(p[1] + radius, 1));
        for cx in x0..=x1 {
            for cy in y0..=y1 {
                out.extend_from_slice(self.cell_items(cx, cy));
            }
        }
        out.sort_unstable();
    }

    /// The distance from each query to its nearest binned point (∞ when there are none;
    /// `out[i]` for the query at (`xs[i]`, `ys[i]`)), for queries inside the grid
    /// (`rebuild_over` their bounds). The queries of one cell share a short list
    /// of candidates: the binned points that can be nearest to some place in the cell.
    /// `squared` is the squared distance: the root of the least square is the least root,
    /// bit for bit, and a minimum does not depend on the order it is taken in.
    pub(crate) fn nearest_each(
        &self,
        points: &[[f64; 2]],
        (xs, ys): (&[f64], &[f64]),
        squared: impl Fn([f64; 2], [f64; 2]) -> f64,
        out: &mut [f64],
    ) {
        if self.items.is_empty() {
            out.fill(f64::INFINITY);
            return;
        }
        let cells = self.dims[0] * self.dims[1];
        let mut by_cell: Vec<Vec<u32>> = vec![Vec::new(); cells];
        for (i, (&x, &y)) in xs.iter().zip(ys).enumerate() {
            by_cell[self.cell_index([x, y]) as usize].push(i as u32);
        }
        let mut candidates: Vec<(f64, [f64; 2])> = Vec::new();
        for (c, members) in by_cell.iter().enumerate() {
            if members.is_empty() {
                continue;
            }
            let (cx, cy) = (c / self.dims[1], c % self.dims[1]);
            self.candidates_of_cell(points, cx, cy, &mut candidates);
            // Nearest to the cell first: once a candidate's distance to the cell exceeds
            // the best found, no later one can be nearer (a margin covers the rounding).
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
            for &i in members {
                let q = [xs[i as usize], ys[i as usize]];
                let mut best = f64::INFINITY;
                for &(to_cell, a) in &candidates {
                    if to_cell * to_cell * (1.0 - 1e-9) > best {
                        break;
                    }
                    best = best.min(squared(q, a));
                }
                out[i as usize] = best.sqrt();
            }
        }
    }

    /// The points that may be the nearest to some place in cell (cx, cy), with their
    /// distance to the cell: every point no farther from the cell than the least farthest
    /// distance of a point found near it.
    fn candidates_of_cell(
        &self,
        points: &[[f64; 2]],
        cx: usize,
        cy: usize,
        out: &mut Vec<(f64, [f64; 2])>,
    ) {
        let slack = 1e-9 * self.cell;
        let lo = [0, 1].map(|a| self.origin[a] + [cx, cy][a] as f64 * self.cell - slack);
        let hi = [lo[0] + self.cell + 2.0 * slack, lo[1] + self.cell + 2.0 * slack];
        let nearest_to_box = |p: [f64; 2]| {
            let d = [0, 1].map(|a| (lo[a] - p[a]).max(p[a] - hi[a]).max(0.0));
            libm::hypot(d[0], d[1])
        };
        let farthest_from_box = |p: [f64; 2]| {
            let d = [0, 1].map(|a| (p[a] - lo[a]).abs().max((p[a] - hi[a]).abs()));
            libm::hypot(d[0], d[1])
        };
        let (cx, cy) = (cx as isize, cy as isize);
        let inside = |x: isize, y: isize| {
            x >= 0 && y >= 0 && x < self.dims[0] as isize && y < self.dims[1] as isize
        };
        let rings = self.dims[0].max(self.dims[1]) as isize;
        // The first ring holding a point: every place in the cell is within that point's
        // farthest distance, so the answer is no farther.
        let mut bound = f64::INFINITY;
        let mut k = 0;
        while k <= rings && bound == f64::INFINITY {
            for (x, y) in ring(cx, cy, k).filter(|&(x, y)| inside(x, y)) {
                for &i in self.cell_items(x as usize, y as usize) {
                    bound = bound.min(farthest_from_box(points[i as usize]));
                }
            }
            k += 1;
        }
        // Points in ring K + 1 or beyond are at least K cells from the cell.
        let reach = ((bound / self.cell) * (1.0 + 1e-9)).ceil() as isize + 1;
        out.clear();
        for k in 0..=reach.min(rings) {
            for (x, y) in ring(cx, cy, k).filter(|&(x, y)| inside(x, y)) {
                for &i in self.cell_items(x as usize, y as usize) {
                    let p = points[i as usize];
                    let to_cell = nearest_to_box(p);
                    if to_cell <= bound * (1.0 + 1e-9) {
                        out.push((to_cell, p));
                    }
                }
            }
        }
    }
}

/// The cells at Chebyshev distance `k` from (cx, cy).
fn ring(cx: isize, cy: isize, k: isize) -> impl Iterator<Item = (isize, isize)> {
    let side = (-k..=k).flat_map(move |d| {
        let edges = [(cx + d, cy - k), (cx + d, cy + k)];
        let sides = [(cx - k, cy + d), (cx + k, cy + d)];
        let inner = d > -k && d < k;
        edges.into_iter().chain(sides.into_iter().filter(move |_| inner))
    });
    let centre = (k == 0).then_some((cx, cy));
    centre.into_iter().chain(side.filter(move |_| k > 0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
        ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
    }

    #[test]
    fn rings_are_the_cells_at_each_chebyshev_distance() {
        for k in 0..4 {
            let cells: Vec<_> = ring(0, 0, k).collect();
            let mut sorted = cells.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), cells.len(), "no cell twice");
            assert_eq!(cells.len(), if k == 0 { 1 } else { 8 * k as usize });
            assert!(cells.iter().all(|&(x, y)| x.abs().max(y.abs()) == k));
        }
    }

    proptest! {
        #[test]
        fn near_holds_every_point_an_all_pairs_search_finds_in_order(
            points in prop::collection::vec((-50.0..50.0f64, -50.0..50.0f64), 0..120),
            skip in 1usize..5,
            radius in 0.1..20.0f64,
            cell in 0.5..10.0f64,
        ) {
            let points: Vec<[f64; 2]> = points.into_iter().map(|(x, y)| [x, y]).collect();
            let keep = |i: usize| i % skip != 0;
            let mut grid = NeighbourGrid::default();
            grid.rebuild(&points, keep, cell);
            let mut out = Vec::new();
            for (i, &p) in points.iter().enumerate() {
                grid.near(p, radius, &mut out);
                let within = |j: &usize| keep(*j) && distance(p, points[*j]) < radius;
                let want: Vec<usize> = (0..points.len()).filter(within).collect();
                let got: Vec<usize> = out.iter().map(|&j| j as usize).filter(within).collect();
                prop_assert_eq!(got, want, "point {}", i);
                prop_assert!(out.windows(2).all(|w| w[0] < w[1]));
            }
        }

        #[test]
        fn nearest_each_is_the_all_pairs_minimum_bit_for_bit(
            points in prop::collection::vec((0.0..80.0f64, 0.0..80.0f64), 1..100),
            queries in prop::collection::vec((0.0..80.0f64, 0.0..80.0f64), 1..200),
            cell in 0.5..30.0f64,
            clustered in any::<bool>(),
        ) {
            // Clustered: every point squeezed into one corner, far from most queries.
            let squeeze = if clustered { 0.05 } else { 1.0 };
            let points: Vec<[f64; 2]> =
                points.into_iter().map(|(x, y)| [x * squeeze, y * squeeze]).collect();
            let queries: Vec<[f64; 2]> = queries.into_iter().map(|(x, y)| [x, y]).collect();
            let mut grid = NeighbourGrid::default();
            grid.rebuild_over(&points, |_| true, cell, Some([[0.0, 0.0], [80.0, 80.0]]));
            let squared = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
            let mut out = vec![0.0; queries.len()];
            let (qx, qy): (Vec<f64>, Vec<f64>) = queries.iter().map(|q| (q[0], q[1])).unzip();
            grid.nearest_each(&points, (&qx, &qy), squared, &mut out);
            for (q, got) in queries.iter().zip(&out) {
                let want = points.iter().map(|&p| distance(*q, p)).fold(f64::INFINITY, f64::min);
                prop_assert_eq!(got.to_bits(), want.to_bits());
            }
        }
    }
}
