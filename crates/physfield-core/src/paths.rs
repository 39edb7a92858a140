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

use std::cell::RefCell;
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::sync::OnceLock;

use rayon::prelude::*;

use crate::coverage::CoverageGrid;
use crate::field::{force as straight_force, Generators};

/// A cell is seen from a source when at least this much of the sweep's light reaches it.
const SEEN: f32 = 0.5;
/// Light dimmer than this is dark: it can no longer add up to a seen cell's half.
const DARK: f32 = 1.0 / 64.0;
/// "Blocked": the sentinel of a generator's cell.
const NONE: u32 = u32::MAX;
/// "More than one generator": a believed field's cell (`LazyViews::sole_generator`).
const SEVERAL: u32 = u32::MAX - 1;
/// "No path (or seen)": the sentinel of a generator's first corner from a cell.
const NO_SLOT: u8 = u8::MAX;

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
    free_by_row: Vec<bool>,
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

    fn is_free(&self, ix: i64, iy: i64) -> bool {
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
        EIGHT
            .iter()
            .filter(|&&(dx, dy)| self.is_free(ix + dx, iy + dy))
            .map(|&(dx, dy)| ((ix + dx) * self.ny as i64 + iy + dy) as usize)
            .min_by(|&a, &b| d2(a).total_cmp(&d2(b)).then(a.cmp(&b)))
    }

    /// Calls `seen(cell)` for the cells seen from the centre of free cell `source`, `source`
    /// first: a sweep outward ring by ring (Chebyshev rings), each cell lit by
    /// interpolating the two cells of the ring before that its ray back to the source
    /// crosses, dark where blocked or where a diagonal ray would squeeze between two
    /// blocked cells. A cell is seen when at least half lit. Light only dims outward, so
    /// each side of a ring is swept only where the side before it was lit, one cell wider,
    /// and the sweep stops at the first ring with no cell half lit.
    ///
    /// With `only`, `seen` is called for the source and the seen cells `only` marks.
    ///
    /// A ring's light depends on the ring before only, so `light` keeps just those two
    /// rings, each side a short run of its own: the sweep reads and writes them in order,
    /// whichever way the side runs through the map.
    fn sweep(
        &self,
        source: usize,
        light: &mut Light,
        only: Option<&CellMarks>,
        mut seen: impl FnMut(usize),
    ) {
        let (nx, ny) = (self.nx as i64, self.ny as i64);
        if source == usize::MAX || !self.free[source] {
            return; // a generator in an obstacle, or in a blocked cell
        }
        seen(source);
        let (si, sj) = ((source / self.ny) as i64, (source % self.ny) as i64);
        let last = si.max(nx - 1 - si).max(sj).max(ny - 1 - sj);
        light.start(last as usize);
        let stride = light.stride;
        // Side `side`'s run of a ring, and offset `d`'s place in it.
        let run = |side: usize| side * stride..(side + 1) * stride;
        let at = |d: i64| (d + last) as usize;
        // The lit part of each side of the ring before: rows (bottom, top) by x, corners
        // included; columns (left, right) by y, corners excluded.
        let mut rows = [Span::at(si); 2];
        let mut columns = [Span::EMPTY; 2];
        // [row][column side]: whether the ring before's corner there is lit (the source is
        // every corner of ring 0).
        let mut corners = [[true; 2]; 2];
        for r in 1..=last {
            let inv = 1.0 / r as f32;
            let mut bright = false;
            let before = std::mem::take(&mut corners);
            let (was, now, written) = light.rings(r as usize);
            for (side, (iy, sy)) in [(sj - r, -1), (sj + r, 1)].into_iter().enumerate() {
                let wide = rows[side].widened();
                rows[side] = Span::EMPTY;
                if iy < 0 || iy >= ny {
                    continue;
                }
                let (lo, hi) = (wide.lo.max(si - r).max(0), wide.hi.min(si + r).min(nx - 1));
                if lo > hi {
                    continue;
                }
                let (lo, hi) = (lo - si, hi - si);
                let (was_row, now_row) = (&was[run(side)], &mut now[run(side)]);
                let free_row = &self.free_by_row[(iy * nx) as usize..((iy + 1) * nx) as usize];
                shade_run(was_row, now_row, free_row, last, si, lo.max(1 - r), hi.min(r - 1), inv);
                written[side].include(at(lo) as i64);
                written[side].include(at(hi) as i64);
                // The ring's corners: back along y is this ring's column, still dark; and a
                // diagonal ray does not squeeze between two blocked cells.
                for d in [-r, r] {
                    let (ix, sx) = (si + d, d.signum());
                    if d < lo
                        || d > hi
                        || !free_row[ix as usize]
                        || !self.is_free(ix - sx, iy) && !self.is_free(ix, iy - sy)
                    {
                        continue;
                    }
                    now_row[at(d)] = shade(0.0, was_row[at(d - sx)], r as f32 * inv);
                }
                let from = si + lo;
                let marks = only.map(|m| (m.row(iy as usize), from));
                let lit = &now_row[at(lo)..=at(hi)];
                if let Some((first, end, seen_any)) =
                    scan_run(lit, marks, |k| seen(((from + k as i64) * ny + iy) as usize))
                {
                    rows[side] = Span { lo: from + first as i64, hi: from + end as i64 };
                    bright |= seen_any;
                }
                let ends = [-r, r].map(|d| if d < lo || d > hi { 0.0 } else { now_row[at(d)] });
                for (end, v) in ends.into_iter().enumerate() {
                    if v > 0.0 {
                        // A corner is its column's end, too, for the ring after.
                        now[run(2 + end)][at(sy * r)] = v;
                        written[2 + end].include(at(sy * r) as i64);
                        corners[side][end] = true;
                    }
                }
            }
            for (side, (ix, _)) in [(si - r, -1), (si + r, 1)].into_iter().enumerate() {
                let mut wide = columns[side].widened();
                // Fed by the ring before's corners on this side, too.
                if before[0][side] {
                    wide.include(sj - (r - 1));
                }
                if before[1][side] {
                    wide.include(sj + (r - 1));
                }
                columns[side] = Span::EMPTY;
                if ix < 0 || ix >= nx {
                    continue;
                }
                let (lo, hi) =
                    (wide.lo.max(sj - r + 1).max(0), wide.hi.min(sj + r - 1).min(ny - 1));
                if lo > hi {
                    continue;
                }
                let (lo, hi) = (lo - sj, hi - sj);
                let (was_col, now_col) = (&was[run(2 + side)], &mut now[run(2 + side)]);
                let free_col = &self.free[(ix * ny) as usize..((ix + 1) * ny) as usize];
                shade_run(was_col, now_col, free_col, last, sj, lo, hi, inv);
                written[2 + side].include(at(lo) as i64);
                written[2 + side].include(at(hi) as i64);
                let from = sj + lo;
                let marks = only.map(|m| (m.column(ix as usize), from));
                let lit = &now_col[at(lo)..=at(hi)];
                if let Some((first, end, seen_any)) =
                    scan_run(lit, marks, |k| seen((ix * ny + from + k as i64) as usize))
                {
                    columns[side] = Span { lo: from + first as i64, hi: from + end as i64 };
                    bright |= seen_any;
                }
            }
            if !bright {
                break;
            }
        }
        light.finish();
    }

    /// Free cells diagonal to a convex corner of the blocked region: a blocked diagonal
    /// neighbour whose two sides (shared with this cell) are free. Ascending.
    fn corners(&self) -> Vec<usize> {
        (0..self.free.len())
            .filter(|&i| {
                let (ix, iy) = ((i / self.ny) as i64, (i % self.ny) as i64);
                self.free[i]
                    && EIGHT[4..].iter().any(|&(dx, dy)| {
                        !self.is_free(ix + dx, iy + dy)
                            && self.is_free(ix + dx, iy)
                            && self.is_free(ix, iy + dy)
                    })
            })
            .collect()
    }
}

/// A sweep's light on two rings, the one before and the one being lit: four sides each
/// (bottom and top rows, left and right columns), a side `stride` long, its middle the
/// source's row or column. Dark between sweeps; within one, only the places a ring's light
/// was written to are darkened again for the ring after next.
#[derive(Default)]
struct Light {
    rings: [Vec<f32>; 2],
    /// Per ring and side, the places written to since the ring was last dark.
    written: [[Span; 4]; 2],
    stride: usize,
}

impl Light {
    /// Dark, but for ring 0 (the source, on every side): for sweeps of `last` rings.
    fn start(&mut self, last: usize) {
        self.stride = 2 * last + 1;
        for ring in &mut self.rings {
            if ring.len() < 4 * self.stride {
                ring.resize(4 * self.stride, 0.0);
            }
        }
        for side in 0..4 {
            self.rings[0][side * self.stride + last] = 1.0;
            self.written[0][side] = Span::at(last as i64);
        }
    }

    /// Ring `r - 1`'s light, and ring `r`'s (dark), with what is written to it.
    fn rings(&mut self, r: usize) -> (&[f32], &mut [f32], &mut [Span; 4]) {
        let (was, now) = (1 - r % 2, r % 2);
        self.darken(now);
        let [even, odd] = &mut self.rings;
        let (was_ring, now_ring) = if was == 0 { (&*even, odd) } else { (&*odd, even) };
        (was_ring, now_ring, &mut self.written[now])
    }

    /// Dark again, for the next sweep.
    fn finish(&mut self) {
        self.darken(0);
        self.darken(1);
    }

    fn darken(&mut self, ring: usize) {
        for (side, span) in self.written[ring].iter_mut().enumerate() {
            if span.lo <= span.hi {
                let at = side * self.stride;
                self.rings[ring][at + span.lo as usize..=at + span.hi as usize].fill(0.0);
            }
            *span = Span::EMPTY;
        }
    }
}

thread_local! {
    /// The light of the views swept on first use, and the marked cells each sees, kept from
    /// sweep to sweep, so that a view allocates only what it keeps.
    static VIEW_LIGHT: RefCell<(Light, Vec<u32>)> = RefCell::new(Default::default());
}

/// A range of positions along one side of a sweep's ring (empty when `lo > hi`).
#[derive(Clone, Copy, Debug)]
struct Span {
    lo: i64,
    hi: i64,
}

impl Default for Span {
    fn default() -> Self {
        Span::EMPTY
    }
}

impl Span {
    const EMPTY: Span = Span { lo: i64::MAX, hi: i64::MIN };

    fn at(v: i64) -> Self {
        Span { lo: v, hi: v }
    }

    fn include(&mut self, v: i64) {
        self.lo = self.lo.min(v);
        self.hi = self.hi.max(v);
    }

    /// One position wider each way (still empty if empty).
    fn widened(self) -> Self {
        if self.lo > self.hi {
            self
        } else {
            Span { lo: self.lo - 1, hi: self.hi + 1 }
        }
    }
}

/// A sweep's light at a cell from `a` (its neighbour one step back toward the source along
/// the ray's major axis) and `b` (one step back diagonally), `t` the ray's slope toward `b`.
fn shade(a: f32, b: f32, t: f32) -> f32 {
    (1.0 - t) * a + t * b
}

/// A lit run of a ring side, read back: its first and last lit places (`None`: none
/// lit), and whether any is seen; `seen(k)` for each seen place `k`, in order (only the
/// places `marked` lists, when given: the marked cells' places along the run's line of
/// the map, ascending, and the line's place of the run's start).
fn scan_run(
    lit: &[f32],
    marked: Option<(&[u32], i64)>,
    mut seen: impl FnMut(usize),
) -> Option<(usize, usize, bool)> {
    // Dark is 0: a lit cell has at least `DARK`.
    let first = lit.iter().position(|&v| v > 0.0)?;
    let end = lit.iter().rposition(|&v| v > 0.0).unwrap_or(first);
    let seen_any = lit[first..=end].iter().any(|&v| v >= SEEN);
    if seen_any {
        match marked {
            None => {
                for (k, &v) in lit.iter().enumerate().take(end + 1).skip(first) {
                    if v >= SEEN {
                        seen(k);
                    }
                }
            }
            Some((line, from)) => {
                let (lo, hi) = (from + first as i64, from + end as i64);
                let start = line.partition_point(|&p| i64::from(p) < lo);
                for &p in line[start..].iter().take_while(|&&p| i64::from(p) <= hi) {
                    let k = (i64::from(p) - from) as usize;
                    if lit[k] >= SEEN {
                        seen(k);
                    }
                }
            }
        }
    }
    Some((first, end, seen_any))
}

/// Ring `r`'s light at offsets `from..=to` along one side (none a corner of the ring:
/// `|d| < r`), from the ring before's on the same side, into `now`: kept where the cell is
/// free and at least `DARK`, dark (0) elsewhere. A ring side is indexed by `mid + d`, the
/// map's line of cells along it by `at + d`. The step back diagonally is toward the middle,
/// so each half is one straight pass over contiguous runs.
#[allow(clippy::too_many_arguments)]
fn shade_run(
    was: &[f32],
    now: &mut [f32],
    free: &[bool],
    mid: i64,
    at: i64,
    from: i64,
    to: i64,
    inv: f32,
) {
    let mut pass = |first: i64, last: i64, toward: i64| {
        if first > last {
            return;
        }
        let len = (last - first + 1) as usize;
        let w = (mid + first) as usize;
        let b = (mid + first + toward) as usize;
        let (was_a, was_b) = (&was[w..w + len], &was[b..b + len]);
        let free = &free[(at + first) as usize..(at + first) as usize + len];
        let (start, step) = (first as i32, if toward > 0 { -1.0f32 } else { 1.0 });
        for (k, out) in now[w..w + len].iter_mut().enumerate() {
            let t = step * (start + k as i32) as f32 * inv;
            let v = shade(was_a[k], was_b[k], t);
            *out = if free[k] && v >= DARK { v } else { 0.0 };
        }
    };
    pass(from, to.min(-1), 1);
    pass(from.max(0), to, -1);
}

/// The eight neighbours: the four sides, then the four diagonals.
const EIGHT: [(i64, i64); 8] =
    [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

/// One map's path distances to every generator (interior, border ring and polygon rings,
/// in the layout's order).
#[derive(Clone, Debug)]
pub struct PathField {
    pub(crate) cells: Cells,
    centres: Vec<[f64; 2]>,
    generators: usize,
    /// The cell each generator is seen from (`NONE`: blocked, no influence).
    generator_cells: Vec<u32>,
    /// Words of one cell's bitset over the generators.
    words: usize,
    /// Cell-major: bit `g` of cell `c`'s words is set when `c` sees generator `g` (empty
    /// when each cell's view is found on first use).
    sees: Vec<u64>,
    corners: Vec<[f64; 2]>,
    /// Per cell, the corners it sees: `seen_corners[seen_offsets[c]..seen_offsets[c + 1]]`
    /// (empty when each cell's view is found on first use).
    seen_offsets: Vec<u32>,
    seen_corners: Vec<u32>,
    /// Each cell's view found the first time it is asked for (`PathField::believed`).
    lazy: Option<LazyViews>,
    /// Corner-major: the path distance from each corner to each generator (∞: none).
    corner_paths: Vec<f64>,
    /// Per cell, once an agent has stood in it: for each generator the cell does not
    /// see, the place in the cell's corner list of the corner its shortest path leaves
    /// the cell's centre by (`NO_SLOT`: no path).
    first_corners: Vec<OnceLock<Box<[u8]>>>,
}

/// The views of a path field whose cells are swept the first time they are asked about.
#[derive(Clone, Debug)]
struct LazyViews {
    /// Per cell, the generators seen from it:
    /// `generators_in[generator_offsets[c]..generator_offsets[c + 1]]`.
    generator_offsets: Vec<u32>,
    generators_in: Vec<u32>,
    /// Per cell, the one generator seen from it (`NONE`: none, `SEVERAL`: look them up):
    /// nearly every generator's cell holds only it.
    sole_generator: Vec<u32>,
    /// Per cell, the index of its corner (`NONE`: not a corner).
    corner_at: Vec<u32>,
    /// The cells any generator is seen from, and the corners: most cells are neither, and
    /// a view's sweep passes them by.
    marks: CellMarks,
    views: Vec<OnceLock<CellView>>,
}

/// The marked cells of a map, by line in both of a sweep's orders: per column (x) the y
/// of each, per row (y) the x of each, ascending.
#[derive(Clone, Debug)]
struct CellMarks {
    column_offsets: Vec<u32>,
    in_columns: Vec<u32>,
    row_offsets: Vec<u32>,
    in_rows: Vec<u32>,
}

impl CellMarks {
    /// The cells `marked` (x-major) of an `nx` × `ny` grid.
    fn new(nx: usize, ny: usize, marked: impl Fn(usize) -> bool) -> Self {
        let lines = |lines: usize, along: usize, cell: &dyn Fn(usize, usize) -> usize| {
            let mut offsets = vec![0u32];
            let mut places = Vec::new();
            for line in 0..lines {
                places.extend((0..along).filter(|&k| marked(cell(line, k))).map(|k| k as u32));
                offsets.push(places.len() as u32);
            }
            (offsets, places)
        };
        let (column_offsets, in_columns) = lines(nx, ny, &|x, y| x * ny + y);
        let (row_offsets, in_rows) = lines(ny, nx, &|y, x| x * ny + y);
        Self { column_offsets, in_columns, row_offsets, in_rows }
    }

    fn column(&self, x: usize) -> &[u32] {
        &self.in_columns[self.column_offsets[x] as usize..self.column_offsets[x + 1] as usize]
    }

    fn row(&self, y: usize) -> &[u32] {
        &self.in_rows[self.row_offsets[y] as usize..self.row_offsets[y + 1] as usize]
    }

    fn bytes(&self) -> usize {
        4 * (self.column_offsets.len() + self.in_columns.len())
            + 4 * (self.row_offsets.len() + self.in_rows.len())
    }
}

impl LazyViews {
    /// Sets the bits in `sees` of the generators seen from cell `c`.
    fn light_up_generators(&self, c: usize, sees: &mut [u64]) {
        match self.sole_generator[c] {
            NONE => {}
            SEVERAL => {
                let (from, to) = (self.generator_offsets[c], self.generator_offsets[c + 1]);
                for &j in &self.generators_in[from as usize..to as usize] {
                    sees[j as usize / 64] |= 1 << (j % 64);
                }
            }
            j => sees[j as usize / 64] |= 1 << (j % 64),
        }
    }
}

/// What one cell sees, from a sweep from its centre.
#[derive(Clone, Debug)]
struct CellView {
    /// Bit `g` set when the cell sees generator `g`.
    sees: Box<[u64]>,
    /// The corners it sees, ascending.
    corners: Box<[u32]>,
}

/// What one query leaves behind, kept by its caller so that no call allocates.
#[derive(Clone, Debug, Default)]
pub(crate) struct PathScratch {
    /// Per corner of the cell: the first leg from the agent (dx, dy, length), and the sum
    /// of the kernel's magnitudes of the generators reached through it.
    legs: Vec<[f64; 3]>,
    along: Vec<f64>,
    /// The weights of the generators the cell sees (0 for the rest).
    masked: Vec<f64>,
}

impl PathField {
    /// The path field of `grid`'s free cells for `generators` (each seen from the cell
    /// holding it, clamped into the grid: the border ring from the edge cells), those
    /// marked `silent` (inside an obstacle, say) without influence.
    pub fn new(grid: &CoverageGrid, generators: &Generators, silent: &[bool]) -> Self {
        Self::build(grid, Cells::of(grid), generators, silent, false)
    }

    /// The path field of `cells` (the free cells of a map as it is believed: sensed
    /// obstacles), on `grid`'s geometry, for a map that changes as it is learnt: built
    /// without a sweep from every generator. A cell sees a generator when the generator's
    /// cell is seen from the cell's centre, by a sweep from the cell the first time an
    /// agent stands in it; a corner's generators come from its own sweep.
    pub(crate) fn believed(
        grid: &CoverageGrid,
        cells: Cells,
        generators: &Generators,
        silent: &[bool],
    ) -> Self {
        Self::build(grid, cells, generators, silent, true)
    }

    fn build(
        grid: &CoverageGrid,
        cells: Cells,
        generators: &Generators,
        silent: &[bool],
        lazy: bool,
    ) -> Self {
        let centres: Vec<[f64; 2]> = (0..cells.free.len()).map(|i| grid.centre_of(i)).collect();
        let corner_cells = cells.corners();
        let g = generators.len();
        let sources: Vec<usize> = (0..g)
            .map(|i| match silent[i] {
                true => usize::MAX,
                false => cells.index_of([generators.xs[i], generators.ys[i]]),
            })
            .chain(corner_cells.iter().copied())
            .collect();
        let n = cells.free.len();
        let words = g.div_ceil(64);
        // One sweep per source, in parallel (each gives the same cells on any thread): a
        // block of 64 generators is one word of every cell's bitset; a corner keeps its list.
        let sees = if lazy { Vec::new() } else { sweep_generators(&cells, &sources[..g], words) };
        let seen: Vec<Vec<u32>> = corner_cells
            .par_iter()
            .map_init(Light::default, |light, &s| {
                let mut list = Vec::new();
                cells.sweep(s, light, None, |c| list.push(c as u32));
                list
            })
            .collect();
        let corners: Vec<[f64; 2]> = corner_cells.iter().map(|&c| centres[c]).collect();
        let mut corner_at = vec![NONE; n];
        for (i, &c) in corner_cells.iter().enumerate() {
            corner_at[c] = i as u32;
        }
        let between = corner_distances(&corners, &corner_at, &seen);
        let k = corners.len();
        let valid = |c: usize| c != usize::MAX && cells.free[c];
        // Per corner, the generators it sees (`k` rows of `words`).
        let (corner_sees, seen_offsets, seen_corners, lazy) = if lazy {
            let at: Vec<Vec<u32>> = sources[..g]
                .iter()
                .map(|&c| if valid(c) { vec![c as u32] } else { vec![] })
                .collect();
            let (generator_offsets, generators_in) = transpose(n, &at);
            let sole_generator: Vec<u32> = (0..n)
                .map(|c| match generator_offsets[c + 1] - generator_offsets[c] {
                    0 => NONE,
                    1 => generators_in[generator_offsets[c] as usize],
                    _ => SEVERAL,
                })
                .collect();
            let marks = CellMarks::new(cells.nx, cells.ny, |c| {
                sole_generator[c] != NONE || corner_at[c] != NONE
            });
            let lazy = LazyViews {
                generator_offsets,
                generators_in,
                sole_generator,
                corner_at,
                marks,
                views: (0..n).map(|_| OnceLock::new()).collect(),
            };
            let mut corner_sees = vec![0u64; k * words];
            for (first, list) in seen.iter().enumerate() {
                let sees = &mut corner_sees[first * words..(first + 1) * words];
                for &c in list {
                    lazy.light_up_generators(c as usize, sees);
                }
            }
            (corner_sees, Vec::new(), Vec::new(), Some(lazy))
        } else {
            let corner_sees = corner_cells
                .iter()
                .flat_map(|&c| &sees[c * words..(c + 1) * words])
                .copied()
                .collect();
            let (seen_offsets, seen_corners) = transpose(n, &seen);
            (corner_sees, seen_offsets, seen_corners, None)
        };
        // Per generator: through each corner it sees, on to every corner.
        let rows: Vec<Vec<f64>> = (0..g)
            .into_par_iter()
            .map(|j| {
                let at = [generators.xs[j], generators.ys[j]];
                let mut row = vec![f64::INFINITY; k];
                for first in 0..k {
                    if corner_sees[first * words + j / 64] >> (j % 64) & 1 == 0 {
                        continue;
                    }
                    let leg = distance(at, corners[first]);
                    for (r, &d) in row.iter_mut().zip(&between[first * k..(first + 1) * k]) {
                        // (No NaN here: a plain comparison, which vectorises.)
                        let through = leg + d;
                        *r = if through < *r { through } else { *r };
                    }
                }
                row
            })
            .collect();
        let mut corner_paths = vec![f64::INFINITY; k * g];
        for (j, row) in rows.iter().enumerate() {
            for (c, &d) in row.iter().enumerate() {
                corner_paths[c * g + j] = d;
            }
        }
        let generator_cells =
            sources[..g].iter().map(|&c| if valid(c) { c as u32 } else { NONE }).collect();
        Self {
            cells,
            centres,
            generators: g,
            generator_cells,
            words,
            sees,
            corners,
            seen_offsets,
            seen_corners,
            lazy,
            corner_paths,
            first_corners: (0..n).map(|_| OnceLock::new()).collect(),
        }
    }

    /// Corners found in the map.
    pub fn corners(&self) -> usize {
        self.corners.len()
    }

    /// Bytes held once an agent has stood in every free cell (each free cell's row of
    /// first corners found, and its view when found on first use): what the field can
    /// grow to.
    pub fn memory_at_most(&self) -> usize {
        let found: usize = self.first_corners.iter().filter_map(|r| r.get()).map(|r| r.len()).sum();
        let free = self.cells.free.iter().filter(|&&f| f).count();
        let views = self.lazy.as_ref().map_or(0, |lazy| {
            let most = 8 * self.words + 4 * self.corners.len();
            Self::views_memory(lazy)
                + lazy.views.iter().filter(|v| v.get().is_none()).count() * most
        });
        self.memory() - found + free * self.generators
            - self.lazy.as_ref().map_or(0, Self::views_memory)
            + views
    }

    /// Bytes held, the rows of first corners (and views) found so far included.
    pub fn memory(&self) -> usize {
        let rows: usize = self.first_corners.iter().filter_map(|r| r.get()).map(|r| r.len()).sum();
        8 * (self.sees.len() + self.corner_paths.len() + 2 * self.centres.len())
            + 4 * (self.seen_offsets.len() + self.seen_corners.len())
            + self.cells.free.len()
            + std::mem::size_of::<OnceLock<Box<[u8]>>>() * self.first_corners.len()
            + rows
            + self.lazy.as_ref().map_or(0, Self::views_memory)
    }

    /// Bytes of the views found on first use, and of what they are found from.
    fn views_memory(lazy: &LazyViews) -> usize {
        let found: usize = lazy
            .views
            .iter()
            .filter_map(|v| v.get())
            .map(|v| 8 * v.sees.len() + 4 * v.corners.len())
            .sum();
        4 * (lazy.generator_offsets.len() + lazy.generators_in.len() + lazy.corner_at.len())
            + 4 * lazy.sole_generator.len()
            + lazy.marks.bytes()
            + std::mem::size_of::<OnceLock<CellView>>() * lazy.views.len()
            + found
    }

    /// The free cell generator `g` is seen from (`None`: it has no influence).
    pub(crate) fn generator_cell(&self, g: usize) -> Option<usize> {
        let c = self.generator_cells[g];
        (c != NONE).then_some(c as usize)
    }

    fn seen(&self, cell: usize, g: usize) -> bool {
        self.sees_of(cell)[g / 64] >> (g % 64) & 1 == 1
    }

    /// Cell `cell`'s bitset of the generators it sees.
    fn sees_of(&self, cell: usize) -> &[u64] {
        match &self.lazy {
            None => &self.sees[cell * self.words..(cell + 1) * self.words],
            Some(lazy) => &self.view(lazy, cell).sees,
        }
    }

    /// What `cell` sees, swept the first time it is asked for.
    fn view<'v>(&self, lazy: &'v LazyViews, cell: usize) -> &'v CellView {
        lazy.views[cell].get_or_init(|| self.sweep_view(lazy, cell))
    }

    /// What `cell` sees, by a sweep from its centre.
    fn sweep_view(&self, lazy: &LazyViews, cell: usize) -> CellView {
        let mut sees = vec![0u64; self.words];
        let mut corners = Vec::new();
        VIEW_LIGHT.with_borrow_mut(|(light, marked)| {
            // The sweep only notes the few seen cells that matter; they are read after.
            marked.clear();
            self.cells.sweep(cell, light, Some(&lazy.marks), |c| marked.push(c as u32));
            for &c in marked.iter() {
                let c = c as usize;
                lazy.light_up_generators(c, &mut sees);
                if lazy.corner_at[c] != NONE {
                    corners.push(lazy.corner_at[c]);
                }
            }
        });
        corners.sort_unstable();
        CellView { sees: sees.into_boxed_slice(), corners: corners.into_boxed_slice() }
    }

    /// The free cell of an agent at `p` (see `Cells::free_at`).
    fn cell_at(&self, p: [f64; 2]) -> Option<usize> {
        self.cells.free_at(p, |i| self.centres[i])
    }

    /// The corners cell `cell` sees, by place in its list.
    fn corners_of(&self, cell: usize) -> &[u32] {
        if let Some(lazy) = &self.lazy {
            return &self.view(lazy, cell).corners;
        }
        let (from, to) = (self.seen_offsets[cell] as usize, self.seen_offsets[cell + 1] as usize);
        &self.seen_corners[from..to]
    }

    /// For each generator `cell` does not see, the place in `corners_of(cell)` of the corner
    /// its shortest path from the cell's centre leaves by: found the first time it is
    /// asked for, kept after (the same row whoever asks first).
    fn first_corners(&self, cell: usize) -> &[u8] {
        self.first_corners[cell].get_or_init(|| {
            let g = self.generators;
            let centre = self.centres[cell];
            // A cell seeing more corners than a slot can name keeps the first 255.
            let slots: Vec<(f64, &[f64])> = (self.corners_of(cell).iter().take(NO_SLOT as usize))
                .map(|&k| {
                    let k = k as usize;
                    (distance(centre, self.corners[k]), &self.corner_paths[k * g..(k + 1) * g])
                })
                .collect();
            let mut row = first_slots(&slots, g);
            let sees = self.sees_of(cell);
            for (j, via) in row.iter_mut().enumerate() {
                if sees[j / 64] >> (j % 64) & 1 == 1 {
                    *via = NO_SLOT; // seen: the straight line
                }
            }
            row.into_boxed_slice()
        })
    }

    /// The first legs from `p` to the corners of its cell, into `s.legs`; the cell.
    fn legs(&self, p: [f64; 2], s: &mut PathScratch) -> Option<usize> {
        let cell = self.cell_at(p)?;
        s.legs.clear();
        for &k in self.corners_of(cell).iter().take(NO_SLOT as usize) {
            let q = self.corners[k as usize];
            let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
            s.legs.push([dx, dy, (dx * dx + dy * dy).sqrt()]);
        }
        Some(cell)
    }

    /// The path distance from `p` to each of the first `out.len()` generators (∞ where no
    /// path reaches).
    pub(crate) fn distances(
        &self,
        p: [f64; 2],
        gens: &Generators,
        s: &mut PathScratch,
        out: &mut [f64],
    ) {
        let Some(cell) = self.legs(p, s) else {
            out.fill(f64::INFINITY);
            return;
        };
        let (corners, first) = (self.corners_of(cell), self.first_corners(cell));
        let g = self.generators;
        for (j, o) in out.iter_mut().enumerate() {
            *o = if self.seen(cell, j) {
                distance(p, [gens.xs[j], gens.ys[j]])
            } else if first[j] == NO_SLOT {
                f64::INFINITY
            } else {
                let slot = first[j] as usize;
                s.legs[slot][2] + self.corner_paths[corners[slot] as usize * g + j]
            };
        }
    }

    /// Each generator's path distance from `p` and the unit direction of the path's first
    /// leg, told to `visit(j, d, u)` for the generators `want` picks that a path reaches
    /// (none from a point in no free cell; `u` is zero where `p` is on its first corner).
    pub(crate) fn each_leg(
        &self,
        p: [f64; 2],
        gens: &Generators,
        s: &mut PathScratch,
        want: impl Fn(usize) -> bool,
        mut visit: impl FnMut(usize, f64, [f64; 2]),
    ) {
        let Some(cell) = self.legs(p, s) else {
            return;
        };
        let (corners, first) = (self.corners_of(cell), self.first_corners(cell));
        let g = self.generators;
        let words = self.sees_of(cell);
        for j in (0..gens.weights.len()).filter(|&j| want(j)) {
            if words[j / 64] >> (j % 64) & 1 == 1 {
                let (dx, dy) = (gens.xs[j] - p[0], gens.ys[j] - p[1]);
                let d = (dx * dx + dy * dy).sqrt();
                visit(j, d, if d > 0.0 { [dx / d, dy / d] } else { [0.0, 0.0] });
            } else if first[j] != NO_SLOT {
                let slot = first[j] as usize;
                let [dx, dy, leg] = s.legs[slot];
                let d = leg + self.corner_paths[corners[slot] as usize * g + j];
                // The leg runs from the corner to `p`: the way on is back along it.
                visit(j, d, if leg > 0.0 { [-dx / leg, -dy / leg] } else { [0.0, 0.0] });
            }
        }
    }

    /// F(p) with path distances: the straight-line kernel over the generators `p`'s cell
    /// sees, plus, for every other generator a path reaches, 2·k·w·d/(d² + 1)² along the
    /// path's first leg, away from its corner (summed per corner, then turned along it).
    pub(crate) fn force(
        &self,
        p: [f64; 2],
        gens: &Generators,
        k: f64,
        s: &mut PathScratch,
    ) -> [f64; 2] {
        let Some(cell) = self.legs(p, s) else {
            return [0.0, 0.0];
        };
        let (corners, first) = (self.corners_of(cell), self.first_corners(cell));
        let g = self.generators;
        s.masked.clear();
        s.masked.resize(g, 0.0);
        s.along.clear();
        s.along.resize(s.legs.len(), 0.0);
        let words = self.sees_of(cell);
        for (j, &w) in gens.weights.iter().enumerate() {
            if words[j / 64] >> (j % 64) & 1 == 1 {
                s.masked[j] = w;
            } else if first[j] != NO_SLOT {
                let slot = first[j] as usize;
                let d = s.legs[slot][2] + self.corner_paths[corners[slot] as usize * g + j];
                let q = d * d + 1.0;
                s.along[slot] += w * d / (q * q);
            }
        }
        let mut f = straight_force(p, &gens.xs, &gens.ys, &s.masked, k);
        for (&[dx, dy, leg], &sum) in s.legs.iter().zip(&s.along) {
            if leg > 0.0 {
                // (On the corner itself the leg has no direction.)
                let scale = 2.0 * k * sum / leg;
                f[0] += scale * dx;
                f[1] += scale * dy;
            }
        }
        f
    }
}

/// For each of `g` generators, the first of `slots` (a corner's leg from a cell's centre,
/// and its path distances to every generator) whose path to it is shortest (`NO_SLOT`:
/// none reaches it). Dispatches at run time to an AVX2 build of the same comparisons,
/// four generators at a time: the same sums and the same strict `<`, so the same slots.
fn first_slots(slots: &[(f64, &[f64])], g: usize) -> Vec<u8> {
    let mut out = vec![NO_SLOT; g];
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            let done = unsafe { first_slots_avx2(slots, &mut out) };
            first_slots_portable(slots, &mut out[done..], done);
            return out;
        }
    }
    first_slots_portable(slots, &mut out, 0);
    out
}

/// `first_slots` for generators `from..from + out.len()`, one at a time.
fn first_slots_portable(slots: &[(f64, &[f64])], out: &mut [u8], from: usize) {
    for (j, via) in (from..).zip(out.iter_mut()) {
        let mut best = f64::INFINITY;
        for (slot, &(leg, row)) in slots.iter().enumerate() {
            let d = leg + row[j];
            if d < best {
                (best, *via) = (d, slot as u8);
            }
        }
    }
}

/// `first_slots` for the generators in whole blocks of sixteen (four vectors at once, so
/// that each comparison waits on no other); how many it did.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn first_slots_avx2(slots: &[(f64, &[f64])], out: &mut [u8]) -> usize {
    use std::arch::x86_64::*;
    const BLOCK: usize = 16;
    let full = out.len() / BLOCK * BLOCK;
    assert!(slots.iter().all(|&(_, row)| row.len() >= full), "a corner's row is too short");
    for j in (0..full).step_by(BLOCK) {
        let mut best = [_mm256_set1_pd(f64::INFINITY); BLOCK / 4];
        let mut via = [_mm256_set1_pd(f64::from(NO_SLOT)); BLOCK / 4];
        for (slot, &(leg, row)) in slots.iter().enumerate() {
            let (leg, slot) = (_mm256_set1_pd(leg), _mm256_set1_pd(slot as f64));
            for (v, (best, via)) in best.iter_mut().zip(&mut via).enumerate() {
                // SAFETY: j + 4v + 3 < full <= every row's length, asserted above.
                let d = _mm256_add_pd(leg, unsafe { _mm256_loadu_pd(row.as_ptr().add(j + 4 * v)) });
                let shorter = _mm256_cmp_pd::<_CMP_LT_OQ>(d, *best);
                *best = _mm256_blendv_pd(*best, d, shorter);
                *via = _mm256_blendv_pd(*via, slot, shorter);
            }
        }
        let mut lanes = [0.0f64; BLOCK];
        for (v, via) in via.iter().enumerate() {
            // SAFETY: `lanes` holds BLOCK / 4 vectors of 4 lanes.
            unsafe { _mm256_storeu_pd(lanes.as_mut_ptr().add(4 * v), *via) };
        }
        for (o, lane) in out[j..j + BLOCK].iter_mut().zip(lanes) {
            *o = lane as u8;
        }
    }
    full
}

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
                for (k, &(dx, dy)) in EIGHT.iter().enumerate() {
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
fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt()
}

/// Per cell, the sources (by index) whose lists hold it, ascending: flat, with offsets.
fn transpose(cells: usize, lists: &[Vec<u32>]) -> (Vec<u32>, Vec<u32>) {
    let mut counts = vec![0u32; cells + 1];
    for list in lists {
        for &c in list {
            counts[c as usize + 1] += 1;
        }
    }
    for i in 0..cells {
        counts[i + 1] += counts[i];
    }
    let offsets = counts.clone();
    let mut next = counts;
    let mut flat = vec![0u32; *offsets.last().unwrap_or(&0) as usize];
    for (k, list) in lists.iter().enumerate() {
        for &c in list {
            flat[next[c as usize] as usize] = k as u32;
            next[c as usize] += 1;
        }
    }
    (offsets, flat)
}

/// A queue entry of a Dijkstra search: a cost and a cell (or corner).
#[derive(PartialEq)]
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

/// Cell-major: bit `g` of each cell's `words` set when the sweep from generator `g`'s cell
/// `sources[g]` sees the cell.
fn sweep_generators(cells: &Cells, sources: &[usize], words: usize) -> Vec<u64> {
    let n = cells.free.len();
    let blocks: Vec<Vec<u64>> = sources
        .par_chunks(64)
        .map_init(Light::default, |light, block| {
            let mut bits = vec![0u64; n];
            for (j, &s) in block.iter().enumerate() {
                cells.sweep(s, light, None, |c| bits[c] |= 1 << j);
            }
            bits
        })
        .collect();
    let mut sees = vec![0u64; n * words];
    for (w, bits) in blocks.iter().enumerate() {
        for (c, &b) in bits.iter().enumerate() {
            sees[c * words + w] = b;
        }
    }
    sees
}

/// All-pairs path distances between the corners (corner-major, ∞: none), over the
/// straight legs between corners that see each other both ways (`corner_at`: each cell's
/// corner, `NONE` where it is none).
fn corner_distances(corners: &[[f64; 2]], corner_at: &[u32], seen: &[Vec<u32>]) -> Vec<f64> {
    let k = corners.len();
    let mut sees = vec![false; k * k];
    for (a, list) in seen.iter().enumerate() {
        for &c in list {
            let b = corner_at[c as usize];
            if b != NONE {
                sees[a * k + b as usize] = true;
            }
        }
    }
    let legs: Vec<Vec<(usize, f64)>> = (0..k)
        .map(|a| {
            (0..k)
                .filter(|&b| b != a && sees[a * k + b] && sees[b * k + a])
                .map(|b| (b, distance(corners[a], corners[b])))
                .collect()
        })
        .collect();
    let rows: Vec<Vec<f64>> = (0..k)
        .into_par_iter()
        .map(|from| {
            let mut dist = vec![f64::INFINITY; k];
            let mut heap = BinaryHeap::new();
            dist[from] = 0.0;
            heap.push(Open(0.0, from));
            while let Some(Open(d, a)) = heap.pop() {
                if d > dist[a] {
                    continue;
                }
                for &(b, leg) in &legs[a] {
                    if d + leg < dist[b] {
                        dist[b] = d + leg;
                        heap.push(Open(dist[b], b));
                    }
                }
            }
            dist
        })
        .collect();
    rows.concat()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, Obstacle};

    /// A 20 m square of 0.2 m cells with a wall across x = 10 from y = 0 to y = 16, whose
    /// only way round is the 4 m gap at the top.
    fn walled() -> (Config, CoverageGrid, Generators) {
        let mut cfg = Config::default();
        cfg.coverage.cell = 0.2;
        cfg.area.obstacles = vec![Obstacle::Box { center: [10.0, 8.0], size: [0.4, 16.0] }];
        let grid = CoverageGrid::new(&cfg);
        (cfg.clone(), grid, Generators::layout(&cfg))
    }

    /// Which generators lie in one of `cfg`'s obstacles.
    fn inside(cfg: &Config, g: &Generators) -> Vec<bool> {
        (0..g.len())
            .map(|i| cfg.area.obstacles.iter().any(|o| o.distance([g.xs[i], g.ys[i]]) < 0.0))
            .collect()
    }

    fn generator(g: &Generators, at: [f64; 2]) -> usize {
        (0..g.len()).find(|&i| g.xs[i] == at[0] && g.ys[i] == at[1]).unwrap()
    }

    #[test]
    fn an_empty_area_is_straight_lines_everywhere() {
        let mut cfg = Config::default();
        cfg.coverage.cell = 0.5;
        let grid = CoverageGrid::new(&cfg);
        let gens = Generators::layout(&cfg);
        let field = PathField::new(&grid, &gens, &inside(&cfg, &gens));
        assert_eq!(field.corners(), 0);
        let mut s = PathScratch::default();
        let mut out = vec![0.0; gens.len()];
        for p in [[0.3, 0.3], [7.7, 12.1], [19.9, 0.1]] {
            field.distances(p, &gens, &mut s, &mut out);
            for (j, &d) in out.iter().enumerate() {
                assert_eq!(d, distance(p, [gens.xs[j], gens.ys[j]]), "{p:?} to {j}");
            }
            let f = field.force(p, &gens, 1.0, &mut s);
            assert_eq!(f, gens.force(p, 1.0), "the straight kernel, bit for bit");
        }
    }

    #[test]
    fn a_wall_makes_the_path_go_round_it() {
        let (cfg, grid, gens) = walled();
        let field = PathField::new(&grid, &gens, &inside(&cfg, &gens));
        assert!(field.corners() >= 2, "{}", field.corners());
        let mut s = PathScratch::default();
        let mut out = vec![0.0; gens.interior];
        let p = [8.0, 4.0];
        field.distances(p, &gens, &mut s, &mut out);
        // Straight on this side of the wall.
        let same = generator(&gens, [6.5, 10.5]);
        assert_eq!(out[same], distance(p, [6.5, 10.5]));
        // Across the wall: up to its top end (10, 16), then down.
        let across = generator(&gens, [12.5, 4.5]);
        let round = distance(p, [9.8, 16.0]) + distance([10.2, 16.0], [12.5, 4.5]) + 0.4;
        assert!((out[across] - round).abs() < 0.5, "{} against {round}", out[across]);
        assert!(out[across] > distance(p, [12.5, 4.5]) + 10.0);
        // The force of that generator alone points along the first leg: up, toward the gap.
        let mut only = gens.clone();
        only.weights.iter_mut().for_each(|w| *w = 0.0);
        only.weights[across] = -100.0;
        let f = field.force(p, &only, 1.0, &mut s);
        assert!(f[1] > 0.0 && f[1] > 3.0 * f[0].abs(), "{f:?}");
    }

    #[test]
    fn a_believed_field_of_the_whole_map_measures_what_the_known_one_does() {
        let (cfg, grid, gens) = walled();
        let silent = inside(&cfg, &gens);
        let known = PathField::new(&grid, &gens, &silent);
        let believed = PathField::believed(&grid, Cells::of(&grid), &gens, &silent);
        assert_eq!(believed.corners(), known.corners());
        let before = believed.memory();
        let mut s = PathScratch::default();
        let (mut a, mut b) = (vec![0.0; gens.interior], vec![0.0; gens.interior]);
        let mut worst = 0.0f64;
        for p in [[3.1, 3.3], [8.0, 4.0], [9.5, 17.0], [15.0, 2.0], [10.0, 19.0]] {
            known.distances(p, &gens, &mut s, &mut a);
            believed.distances(p, &gens, &mut s, &mut b);
            for (j, (&a, &b)) in a.iter().zip(&b).enumerate() {
                assert_eq!(a.is_finite(), b.is_finite(), "{p:?} to {j}");
                if a.is_finite() {
                    worst = worst.max((a - b).abs());
                }
            }
        }
        // The views are swept from the cell, not from the generator: the same to a cell.
        assert!(worst <= grid.cell(), "{worst}");
        assert!(believed.memory() > before, "each cell's view is kept once found");
        assert!(believed.memory_at_most() >= believed.memory());
    }

    #[test]
    fn paths_never_shorter_than_straight_and_within_a_cell_where_seen() {
        let (cfg, grid, gens) = walled();
        let field = PathField::new(&grid, &gens, &inside(&cfg, &gens));
        let mut s = PathScratch::default();
        let mut out = vec![0.0; gens.interior];
        for p in [[3.1, 3.3], [9.5, 17.0], [15.0, 2.0], [10.0, 19.0]] {
            field.distances(p, &gens, &mut s, &mut out);
            for (j, &d) in out.iter().enumerate() {
                let straight = distance(p, [gens.xs[j], gens.ys[j]]);
                assert!(d >= straight - 1e-9, "{p:?} to {j}: {d} < {straight}");
                let blocked = (p[0] - 10.0) * (gens.xs[j] - 10.0) < 0.0 && gens.ys[j] < 16.0;
                if !blocked && p[1] > 16.5 && gens.ys[j] > 16.5 {
                    assert!(d - straight <= 0.2, "{p:?} to {j}: {d} against {straight}");
                }
            }
        }
    }

    #[test]
    fn the_grid_search_goes_round_walls_within_8_percent() {
        let (_, grid, _) = walled();
        let cells = Cells::of(&grid);
        let mut search = GridSearch::default();
        let from = cells.index_of([8.0, 4.0]);
        search.run(&cells, [from]);
        // Straight, in the open.
        let open = search.metres(cells.index_of([3.0, 12.0]), 0.2);
        let straight = distance(grid.centre_of(from), grid.centre_of(cells.index_of([3.0, 12.0])));
        assert!(open >= straight - 1e-9 && open <= 1.09 * straight, "{open} against {straight}");
        // Round the wall's top end.
        let across = search.metres(cells.index_of([12.0, 4.0]), 0.2);
        assert!(across > 24.0 && across < 1.09 * 24.3, "{across}");
        // A cell inside the wall is never reached.
        assert_eq!(search.metres(cells.index_of([10.0, 4.0]), 0.2), f64::INFINITY);
    }

    #[test]
    fn a_generator_in_a_wall_has_no_influence() {
        let mut cfg = Config::default();
        cfg.area.obstacles = vec![Obstacle::Box { center: [10.5, 10.5], size: [3.0, 3.0] }];
        let grid = CoverageGrid::new(&cfg);
        let gens = Generators::layout(&cfg);
        let field = PathField::new(&grid, &gens, &inside(&cfg, &gens));
        let inside = generator(&gens, [10.5, 10.5]);
        let mut s = PathScratch::default();
        let mut out = vec![0.0; gens.interior];
        field.distances([2.0, 2.0], &gens, &mut s, &mut out);
        assert_eq!(out[inside], f64::INFINITY);
        let mut only = gens.clone();
        only.weights.iter_mut().for_each(|w| *w = 0.0);
        only.weights[inside] = 100.0;
        assert_eq!(field.force([2.0, 2.0], &only, 1.0, &mut s), [0.0, 0.0]);
    }

    /// Whether the segment from `a` to `b` keeps `margin` from every obstacle (sampled every
    /// 2 cm; a negative margin lets it cut that deep into them).
    fn clear(obstacles: &[Obstacle], a: [f64; 2], b: [f64; 2], margin: f64) -> bool {
        let n = (distance(a, b) / 0.02).ceil().max(1.0) as usize;
        (0..=n).all(|i| {
            let t = i as f64 / n as f64;
            let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
            obstacles.iter().all(|o| o.distance(p) >= margin)
        })
    }

    #[test]
    fn sweeps_agree_with_segment_tests_away_from_shadow_edges() {
        let (cfg, grid, _) = walled();
        let cells = Cells::of(&grid);
        let mut light = Light::default();
        for at in [[6.1, 6.1], [11.3, 15.5], [9.5, 18.3]] {
            let source = cells.index_of(at);
            let mut seen = Vec::new();
            cells.sweep(source, &mut light, None, |c| seen.push(c as u32));
            let lit: std::collections::HashSet<u32> = seen.iter().copied().collect();
            let from = grid.centre_of(source);
            let obstacles = &cfg.area.obstacles;
            let mut wrong = 0;
            for c in (0..cells.free.len()).filter(|&c| cells.free[c]) {
                let to = grid.centre_of(c);
                let sight = clear(obstacles, from, to, 0.0);
                // A ray that grazes the wall's end within a cell may go either way.
                let grazes = clear(obstacles, from, to, -0.2) != sight
                    || clear(obstacles, from, to, 0.2) != sight;
                if !grazes && sight != lit.contains(&(c as u32)) {
                    wrong += 1;
                }
            }
            assert_eq!(wrong, 0, "from {at:?}");
        }
    }

    /// The sweep as first written, its light kept over the whole map (darkened after): the
    /// two-ring sweep must see what it sees, cell for cell and in the same order.
    fn map_sized_sweep(
        cells: &Cells,
        source: usize,
        light: &mut Vec<f32>,
        mut seen: impl FnMut(usize),
    ) {
        let (nx, ny) = (cells.nx as i64, cells.ny as i64);
        light.resize(cells.free.len(), 0.0);
        if source == usize::MAX || !cells.free[source] {
            return; // a generator in an obstacle, or in a blocked cell
        }
        light[source] = 1.0;
        seen(source);
        let (si, sj) = ((source / cells.ny) as i64, (source % cells.ny) as i64);
        let last = si.max(nx - 1 - si).max(sj).max(ny - 1 - sj);
        // Cell `i` lit from `a` (its neighbour one step back along the ray's major axis)
        // and `b` (one step back diagonally), `t` the ray's slope toward `b`; whether lit.
        let mut light_up = |i: i64, a: i64, b: i64, t: f32, brightest: &mut f32| {
            let v = (1.0 - t) * light[a as usize] + t * light[b as usize];
            if v < DARK {
                return false;
            }
            light[i as usize] = v;
            *brightest = brightest.max(v);
            if v >= SEEN {
                seen(i as usize);
            }
            true
        };
        // The lit part of each side of the ring before: rows (bottom, top) by x, corners
        // included; columns (left, right) by y, corners excluded.
        let mut rows = [Span::at(si); 2];
        let mut columns = [Span::EMPTY; 2];
        // [row][column side]: whether the ring before's corner there is lit (the source is
        // every corner of ring 0).
        let mut corners = [[true; 2]; 2];
        let mut reached = 0;
        for r in 1..=last {
            reached = r;
            let inv = 1.0 / r as f32;
            let mut brightest = 0.0f32;
            let before = std::mem::take(&mut corners);
            for (side, (iy, sy)) in [(sj - r, -1), (sj + r, 1)].into_iter().enumerate() {
                let wide = rows[side].widened();
                rows[side] = Span::EMPTY;
                if iy < 0 || iy >= ny {
                    continue;
                }
                for ix in wide.lo.max(si - r).max(0)..=wide.hi.min(si + r).min(nx - 1) {
                    let i = ix * ny + iy;
                    if !cells.free[i as usize] {
                        continue;
                    }
                    let (sx, ax) = ((ix - si).signum(), (ix - si).abs());
                    // A diagonal ray does not squeeze between two blocked cells.
                    if ax == r && !cells.is_free(ix - sx, iy) && !cells.is_free(ix, iy - sy) {
                        continue;
                    }
                    if light_up(i, i - sy, i - sx * ny - sy, ax as f32 * inv, &mut brightest) {
                        rows[side].include(ix);
                        if ax == r {
                            corners[side][usize::from(sx > 0)] = true;
                        }
                    }
                }
            }
            for (side, (ix, sx)) in [(si - r, -1), (si + r, 1)].into_iter().enumerate() {
                let mut wide = columns[side].widened();
                // Fed by the ring before's corners on this side, too.
                if before[0][side] {
                    wide.include(sj - (r - 1));
                }
                if before[1][side] {
                    wide.include(sj + (r - 1));
                }
                columns[side] = Span::EMPTY;
                if ix < 0 || ix >= nx {
                    continue;
                }
                for iy in wide.lo.max(sj - r + 1).max(0)..=wide.hi.min(sj + r - 1).min(ny - 1) {
                    let i = ix * ny + iy;
                    if !cells.free[i as usize] {
                        continue;
                    }
                    let (sy, ay) = ((iy - sj).signum(), (iy - sj).abs());
                    if light_up(i, i - sx * ny, i - sx * ny - sy, ay as f32 * inv, &mut brightest) {
                        columns[side].include(iy);
                    }
                }
            }
            if brightest < SEEN {
                break;
            }
        }
        // Dark again: every cell lit lies within the last ring reached (a row at a time).
        let (y0, y1) = ((sj - reached).max(0), (sj + reached).min(ny - 1));
        for ix in (si - reached).max(0)..=(si + reached).min(nx - 1) {
            light[(ix * ny + y0) as usize..=(ix * ny + y1) as usize].fill(0.0);
        }
    }

    /// Walls of a floor plan of rooms with doors, on 24 × 16 m.
    fn rooms() -> Config {
        let mut cfg = Config::default();
        (cfg.area.width, cfg.area.height, cfg.coverage.cell) = (24.0, 16.0, 0.2);
        let wall = |center: [f64; 2], size: [f64; 2]| Obstacle::Box { center, size };
        cfg.area.obstacles = vec![
            wall([6.5, 2.5], [0.2, 5.0]),
            wall([6.5, 11.1], [0.2, 9.8]),
            wall([12.5, 0.8], [0.2, 1.6]),
            wall([12.5, 9.4], [0.2, 13.2]),
            wall([14.95, 6.5], [4.9, 0.2]),
            wall([21.3, 6.5], [5.4, 0.2]),
            Obstacle::Circle { center: [3.0, 13.0], radius: 0.7 },
            Obstacle::Box { center: [18.0, 12.0], size: [1.0, 0.6] },
        ];
        cfg
    }

    #[test]
    fn the_two_ring_sweep_sees_what_a_map_sized_one_does() {
        for cfg in [walled().0, rooms()] {
            let cells = Cells::of(&CoverageGrid::new(&cfg));
            let marked = |c: usize| c % 7 == 0 || c % 11 == 3;
            let marks = CellMarks::new(cells.nx, cells.ny, marked);
            let (mut light, mut map_light) = (Light::default(), Vec::new());
            for source in (0..cells.free.len()).step_by(5) {
                let (mut two_rings, mut map_sized, mut only) = (vec![], vec![], vec![]);
                cells.sweep(source, &mut light, None, |c| two_rings.push(c));
                map_sized_sweep(&cells, source, &mut map_light, |c| map_sized.push(c));
                assert_eq!(two_rings, map_sized, "from {source}");
                cells.sweep(source, &mut light, Some(&marks), |c| only.push(c));
                // The marked cells among those seen (the source is always called first).
                let expected: Vec<usize> = map_sized
                    .iter()
                    .enumerate()
                    .filter(|&(k, &c)| k == 0 || marked(c))
                    .map(|(_, &c)| c)
                    .collect();
                assert_eq!(only, expected, "from {source}, marked only");
            }
            assert!(light.rings.iter().flatten().all(|&v| v == 0.0), "dark again after");
        }
    }
}
