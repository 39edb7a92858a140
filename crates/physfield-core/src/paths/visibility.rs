//! The light sweep: which cells of a grid see a source cell's centre, swept outward ring
//! by ring (the visibility the path field is built from).

use std::cell::RefCell;

use rayon::prelude::*;

use super::grid::Cells;

/// A cell is seen from a source when at least this much of the sweep's light reaches it.
pub(super) const SEEN: f32 = 0.5;
/// Light dimmer than this is dark: it can no longer add up to a seen cell's half.
pub(super) const DARK: f32 = 1.0 / 64.0;

impl Cells {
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
    pub(super) fn sweep(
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
}

/// A sweep's light on two rings, the one before and the one being lit: four sides each
/// (bottom and top rows, left and right columns), a side `stride` long, its middle the
/// source's row or column. Dark between sweeps; within one, only the places a ring's light
#[derive(Default)]
pub(super) struct Light {
    pub(super) rings: [Vec<f32>; 2],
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
    pub(super) static VIEW_LIGHT: RefCell<(Light, Vec<u32>)> = RefCell::new(Default::default());
}

/// A range of positions along one side of a sweep's ring (empty when `lo > hi`).
#[derive(Clone, Copy, Debug)]
pub(super) struct Span {
    pub(super) lo: i64,
    pub(super) hi: i64,
}

impl Default for Span {
    fn default() -> Self {
        Span::EMPTY
    }
}

impl Span {
    pub(super) const EMPTY: Span = Span { lo: i64::MAX, hi: i64::MIN };

    pub(super) fn at(v: i64) -> Self {
        Span { lo: v, hi: v }
    }

    pub(super) fn include(&mut self, v: i64) {
        self.lo = self.lo.min(v);
        self.hi = self.hi.max(v);
    }

    /// One position wider each way (still empty if empty).
    pub(super) fn widened(self) -> Self {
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

/// The marked cells of a map, by line in both of a sweep's orders: per column (x) the y
/// of each, per row (y) the x of each, ascending.
#[derive(Clone, Debug)]
pub(super) struct CellMarks {
    column_offsets: Vec<u32>,
    in_columns: Vec<u32>,
    row_offsets: Vec<u32>,
    in_rows: Vec<u32>,
}

impl CellMarks {
    /// The cells `marked` (x-major) of an `nx` × `ny` grid.
    pub(super) fn new(nx: usize, ny: usize, marked: impl Fn(usize) -> bool) -> Self {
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

    pub(super) fn bytes(&self) -> usize {
        4 * (self.column_offsets.len() + self.in_columns.len())
            + 4 * (self.row_offsets.len() + self.in_rows.len())
    }
}

/// Cell-major: bit `g` of each cell's `words` set when the sweep from generator `g`'s cell
/// `sources[g]` sees the cell.
pub(super) fn sweep_generators(cells: &Cells, sources: &[usize], words: usize) -> Vec<u64> {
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
