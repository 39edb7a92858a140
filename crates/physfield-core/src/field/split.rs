//! The split solver (docs/model.md#the-split-solver): the force kernel cut into a near part
//! of compact support, summed exactly, and a smooth far part, computed once per weight
//! update on the generator lattice by an FFT convolution and interpolated to each agent.
//!
//! With s = r² and s₀ = R², the far potential kernel is the cubic Taylor expansion of
//! 1/(1 + s) about s₀ inside the cutoff and 1/(1 + s) beyond (C³ across it), so the far
//! force kernel g(s) = −dK/ds is the quadratic expansion of 1/(1 + s)² about s₀ inside
//! and 1/(1 + s)² beyond. The near kernel is the difference, exactly zero beyond R.
//!
//! Generators off the lattice (the clipped last row and column of an area that is not a
//! whole number of spacings, and the rings of polygon obstacles) are summed directly.

use std::cell::RefCell;

use super::fft::{good_length, Fft};
use super::{axis, force, Generators};
use crate::config::Config;

/// What every episode of one config shares: the lattice, the plans and the far kernel's
/// spectrum.
#[derive(Debug)]
pub(crate) struct SplitPlan {
    k: f64,
    spacing: f64,
    /// s₀ = R², and the far force kernel's expansion about it: c0 + c1·(s − s₀) + c2·(s − s₀)².
    cutoff2: f64,
    far: [f64; 3],
    /// Lattice nodes per axis, and their coordinates (the generators' own values).
    nodes: [usize; 2],
    node_xs: Vec<f64>,
    node_ys: Vec<f64>,
    /// Each generator's place in the padded lattice of the near sum, or none: off the
    /// lattice.
    node_of: Vec<Option<usize>>,
    /// The near sum's box: `near_rows` rows of `near_width` nodes (a multiple of the
    /// lanes) over the lattice padded by `near_pad` zero-weight nodes on every side, so
    /// that a box never needs clipping.
    near_rows: usize,
    near_width: usize,
    near_pad: usize,
    near_xs: Vec<f64>,
    near_ys: Vec<f64>,
    off_lattice: Vec<usize>,
    order: usize,
    /// Far-grid nodes beyond the lattice on each side, so that every stencil of an agent
    /// inside the area lies on the grid.
    margin: usize,
    fft_x: Fft,
    fft_y: Fft,
    /// The far kernel's 2-D spectrum, transposed (`ky * px + kx`), divided by px·py.
    kernel_re: Vec<f64>,
    kernel_im: Vec<f64>,
    /// Reciprocal Lagrange denominators of the interpolation stencil.
    denominators: Vec<f64>,
}

/// One episode's far field, recomputed when the weights change.
#[derive(Clone, Debug)]
pub(crate) struct SplitField {
    /// Every lattice generator's weight on the padded lattice (zero in the padding): the
    /// near sum reads it, and the far field's transform its unpadded part.
    near_weights: Vec<f64>,
    off_xs: Vec<f64>,
    off_ys: Vec<f64>,
    off_ws: Vec<f64>,
    /// The far force on the far grid (`ox * oy_count + oy`), without the factor 2k.
    far_x: Vec<f64>,
    far_y: Vec<f64>,
}

/// The transforms' working arrays, one set per thread (a few MB at 160 m): episodes on
/// one thread take turns, so their number does not multiply the memory.
#[derive(Default)]
struct Workspace {
    a: Buffer,
    b: Buffer,
    c: Buffer,
    scratch: Buffer,
}

/// Real and imaginary parts.
type Buffer = (Vec<f64>, Vec<f64>);

thread_local! {
    static WORKSPACE: RefCell<Workspace> = RefCell::new(Workspace::default());
}

/// Grows both arrays to at least `len` values, leaving those there as they were.
fn sized(v: &mut Buffer, len: usize) {
    if v.0.len() < len {
        v.0.resize(len, 0.0);
        v.1.resize(len, 0.0);
    }
}

/// The regular prefix of a generator axis: coordinates spaced exactly `s` apart, as
/// `Generators::layout` placed them.
fn lattice_axis(coords: &[f64], s: f64) -> Vec<f64> {
    let mut out = vec![coords[0]];
    for &c in &coords[1..] {
        let expected = coords[0] + out.len() as f64 * s;
        if (c - expected).abs() > 1e-9 * s.max(1.0) {
            break;
        }
        out.push(c);
    }
    out
}

/// `dst[j * rows + i] = src[i * stride + j]` for the first `cols` columns of `rows` rows.
fn transpose(src: &[f64], stride: usize, rows: usize, cols: usize, dst: &mut [f64]) {
    const BLOCK: usize = 16;
    for i0 in (0..rows).step_by(BLOCK) {
        for j0 in (0..cols).step_by(BLOCK) {
            for i in i0..(i0 + BLOCK).min(rows) {
                for j in j0..(j0 + BLOCK).min(cols) {
                    dst[j * rows + i] = src[i * stride + j];
                }
            }
        }
    }
}

impl SplitPlan {
    pub(crate) fn new(cfg: &Config, generators: &Generators) -> Self {
        let f = &cfg.field;
        let s = f.generator_spacing;
        let node_xs = lattice_axis(&axis(cfg.area.width, s), s);
        let node_ys = lattice_axis(&axis(cfg.area.height, s), s);
        let (nx, ny) = (node_xs.len(), node_ys.len());
        let node_index = |coords: &[f64], v: f64| {
            let i = ((v - coords[0]) / s).round();
            (i >= 0.0 && (i as usize) < coords.len() && coords[i as usize] == v)
                .then_some(i as usize)
        };
        let near_rows = (2.0 * f.split_radius / s).ceil() as usize + 2;
        let near_width = near_rows.div_ceil(LANES) * LANES;
        let near_pad = near_width;
        let node_of: Vec<Option<usize>> = (0..generators.len())
            .map(|g| {
                let ix = node_index(&node_xs, generators.xs[g])?;
                let iy = node_index(&node_ys, generators.ys[g])?;
                Some((ix + near_pad) * (ny + 2 * near_pad) + iy + near_pad)
            })
            .collect();
        let off_lattice = (0..generators.len()).filter(|&g| node_of[g].is_none()).collect();

        let padded = |coords: &[f64]| -> Vec<f64> {
            let below = (0..near_pad).map(|i| coords[0] - (near_pad - i) as f64 * s);
            let last = coords[coords.len() - 1];
            let above = (1..=near_pad).map(|i| last + i as f64 * s);
            below.chain(coords.iter().copied()).chain(above).collect()
        };
        let (near_xs, near_ys) = (padded(&node_xs), padded(&node_ys));
        let order = f.split_order;
        let margin = order / 2 + 1;
        // Offsets from a lattice node to a far-grid node span 2·n − 1 + 2·margin values;
        // a cyclic convolution that long does not wrap onto itself.
        let px = good_length(2 * nx - 1 + 2 * margin);
        let py = good_length(2 * ny - 1 + 2 * margin);
        let cutoff2 = f.split_radius * f.split_radius;
        let q = 1.0 + cutoff2;
        let far = [1.0 / (q * q), -2.0 / (q * q * q), 3.0 / (q * q * q * q)];
        let mut plan = Self {
            k: f.k,
            spacing: s,
            cutoff2,
            far,
            nodes: [nx, ny],
            node_xs,
            node_ys,
            node_of,
            near_rows,
            near_width,
            near_pad,
            near_xs,
            near_ys,
            off_lattice,
            order,
            margin,
            fft_x: Fft::new(px),
            fft_y: Fft::new(py),
            kernel_re: Vec::new(),
            kernel_im: Vec::new(),
            denominators: lagrange_denominators(order),
        };
        plan.kernel_spectrum();
        plan
    }

    /// The far force kernel g_far(s).
    #[inline(always)]
    fn far_kernel(&self, s2: f64) -> f64 {
        if s2 < self.cutoff2 {
            let t = s2 - self.cutoff2;
            self.far[0] + t * (self.far[1] + t * self.far[2])
        } else {
            let q = 1.0 + s2;
            1.0 / (q * q)
        }
    }

    /// The spectrum of (dx, dy)·g_far(dx² + dy²) over every lattice offset, placed
    /// cyclically, as x + i·y.
    fn kernel_spectrum(&mut self) {
        let (px, py) = (self.fft_x.len(), self.fft_y.len());
        let reach = |n: usize| (n + self.margin) as isize - 1;
        let (rx, ry) = (reach(self.nodes[0]), reach(self.nodes[1]));
        let n = px * py;
        let (mut re, mut im) = (vec![0.0; n], vec![0.0; n]);
        for dx in -rx..=rx {
            for dy in -ry..=ry {
                let (x, y) = (dx as f64 * self.spacing, dy as f64 * self.spacing);
                let g = self.far_kernel(x * x + y * y);
                let at =
                    dx.rem_euclid(px as isize) as usize * py + dy.rem_euclid(py as isize) as usize;
                re[at] = x * g;
                im[at] = y * g;
            }
        }
        let (mut sre, mut sim) = (vec![0.0; n], vec![0.0; n]);
        self.fft_x.forward((&mut re, &mut im), (&mut sre, &mut sim), py, py);
        let (mut tre, mut tim) = (vec![0.0; n], vec![0.0; n]);
        transpose(&re, py, px, py, &mut tre);
        transpose(&im, py, px, py, &mut tim);
        self.fft_y.forward((&mut tre, &mut tim), (&mut sre, &mut sim), px, px);
        let scale = 1.0 / n as f64;
        self.kernel_re = tre.iter().map(|v| v * scale).collect();
        self.kernel_im = tim.iter().map(|v| v * scale).collect();
    }

    fn far_grid(&self) -> [usize; 2] {
        [self.nodes[0] + 2 * self.margin, self.nodes[1] + 2 * self.margin]
    }

    /// An episode's far field, for the weights in `generators` (call `refresh` after every
    /// change of weights).
    pub(crate) fn field(&self, generators: &Generators) -> SplitField {
        let [ox, oy] = self.far_grid();
        let mut field = SplitField {
            near_weights: vec![0.0; self.near_xs.len() * self.near_ys.len()],
            off_xs: self.off_lattice.iter().map(|&g| generators.xs[g]).collect(),
            off_ys: self.off_lattice.iter().map(|&g| generators.ys[g]).collect(),
            off_ws: vec![0.0; self.off_lattice.len()],
            far_x: vec![0.0; ox * oy],
            far_y: vec![0.0; ox * oy],
        };
        self.refresh(&mut field, &generators.weights);
        field
    }

    /// Recomputes `field`'s far part for the generator `weights`.
    pub(crate) fn refresh(&self, field: &mut SplitField, weights: &[f64]) {
        for (g, &w) in weights.iter().enumerate() {
            if let Some(node) = self.node_of[g] {
                field.near_weights[node] = w;
            }
        }
        for (o, &g) in field.off_ws.iter_mut().zip(&self.off_lattice) {
            *o = weights[g];
        }
        WORKSPACE.with(|ws| self.convolve(&mut ws.borrow_mut(), field));
    }

    /// far = IFFT(FFT(weights) · kernel spectrum), as conj(FFT(conj(·))), on the far grid.
    fn convolve(&self, ws: &mut Workspace, field: &mut SplitField) {
        let (px, py) = (self.fft_x.len(), self.fft_y.len());
        let [nx, ny] = self.nodes;
        let [ox, oy] = self.far_grid();
        let m = self.margin as isize;
        let n = px * py;
        for buffer in [&mut ws.a, &mut ws.b, &mut ws.c, &mut ws.scratch] {
            sized(buffer, n);
        }
        // Each transform leaves its result in the data or the scratch; a swap of the two
        // buffers (not a copy) puts it back under its name.
        let transform = |fft: &Fft, data: &mut Buffer, scratch: &mut Buffer, len, stride, batch| {
            let moved = fft.forward_in_place_or_scratch(
                (&mut data.0[..len], &mut data.1[..len]),
                (&mut scratch.0[..len], &mut scratch.1[..len]),
                stride,
                batch,
            );
            if moved {
                std::mem::swap(data, scratch);
            }
        };
        // Weights, x-major with row stride py, zero-padded to px rows; the x pass reads
        // their first ny columns alone.
        let (pad, stride) = (self.near_pad, self.near_ys.len());
        for ix in 0..px {
            let row = ix * py..ix * py + ny;
            if ix < nx {
                let weights = &field.near_weights[(ix + pad) * stride + pad..][..ny];
                ws.a.0[row.clone()].copy_from_slice(weights);
            } else {
                ws.a.0[row.clone()].fill(0.0);
            }
            ws.a.1[row].fill(0.0);
        }
        transform(&self.fft_x, &mut ws.a, &mut ws.scratch, n, py, ny);
        // Transposed (ky-major, stride px), the rows past ny zero: the padding.
        transpose(&ws.a.0, py, px, ny, &mut ws.b.0);
        transpose(&ws.a.1, py, px, ny, &mut ws.b.1);
        ws.b.0[ny * px..n].fill(0.0);
        ws.b.1[ny * px..n].fill(0.0);
        // The weights are real: the spectrum at (−kx, −ky) is the conjugate of that at
        // (kx, ky), so the y pass transforms the first half of the kx alone.
        let half = px / 2 + 1;
        transform(&self.fft_y, &mut ws.b, &mut ws.scratch, n, px, half);
        let (bre, bim) = (&mut ws.b.0[..n], &mut ws.b.1[..n]);
        for ky in 0..py {
            let mirror = (py - ky) % py * px;
            for kx in half..px {
                bre[ky * px + kx] = bre[mirror + px - kx];
                bim[ky * px + kx] = -bim[mirror + px - kx];
            }
        }
        for (((r, i), &kr), &ki) in
            bre.iter_mut().zip(bim.iter_mut()).zip(&self.kernel_re).zip(&self.kernel_im)
        {
            let (wr, wi) = (*r, *i);
            *r = wr * kr - wi * ki;
            *i = -(wr * ki + wi * kr);
        }
        transform(&self.fft_y, &mut ws.b, &mut ws.scratch, n, px, px);
        // The far grid's rows, cyclic y index (oy − margin) mod py, into a (px × oy) array.
        for j in 0..oy {
            let y = (j as isize - m).rem_euclid(py as isize) as usize;
            for kx in 0..px {
                ws.c.0[kx * oy + j] = ws.b.0[y * px + kx];
                ws.c.1[kx * oy + j] = ws.b.1[y * px + kx];
            }
        }
        transform(&self.fft_x, &mut ws.c, &mut ws.scratch, px * oy, oy, oy);
        let (cre, cim) = (&ws.c.0, &ws.c.1);
        for i in 0..ox {
            let x = (i as isize - m).rem_euclid(px as isize) as usize;
            field.far_x[i * oy..][..oy].copy_from_slice(&cre[x * oy..][..oy]);
            for (o, &v) in field.far_y[i * oy..][..oy].iter_mut().zip(&cim[x * oy..][..oy]) {
                *o = -v;
            }
        }
    }

    /// F(p): the far field interpolated, the near part summed exactly and the off-lattice
    /// generators summed directly. An agent whose stencil leaves the far grid (outside
    /// the area) gets the direct sum over `generators`.
    pub(crate) fn force(
        &self,
        field: &SplitField,
        generators: &Generators,
        p: [f64; 2],
    ) -> [f64; 2] {
        let (Some(far), Some(near)) = (self.far_at(field, p), self.near_at(field, p)) else {
            return generators.force(p, self.k);
        };
        let off = force(p, &field.off_xs, &field.off_ys, &field.off_ws, self.k);
        let scale = 2.0 * self.k;
        [scale * (far[0] + near[0]) + off[0], scale * (far[1] + near[1]) + off[1]]
    }

    /// The far field at `p` by Lagrange interpolation over an order × order stencil.
    fn far_at(&self, field: &SplitField, p: [f64; 2]) -> Option<[f64; 2]> {
        let [ox, oy] = self.far_grid();
        let back = (self.order / 2 - 1) as isize;
        let stencil = |v: f64, origin: f64, count: usize| {
            let u = (v - origin) / self.spacing + self.margin as f64;
            let base = u.floor();
            let first = base as isize - back;
            let fits = u.is_finite() && first >= 0 && first as usize + self.order <= count;
            fits.then(|| (first as usize, lagrange(u - base, back, &self.denominators)))
        };
        let (ix, wx) = stencil(p[0], self.node_xs[0], ox)?;
        let (iy, wy) = stencil(p[1], self.node_ys[0], oy)?;
        let mut out = [0.0, 0.0];
        for (a, &wa) in wx[..self.order].iter().enumerate() {
            let row = (ix + a) * oy + iy;
            let (mut sx, mut sy) = (0.0, 0.0);
            for (b, &wb) in wy[..self.order].iter().enumerate() {
                sx += wb * field.far_x[row + b];
                sy += wb * field.far_y[row + b];
            }
            out[0] += wa * sx;
            out[1] += wa * sy;
        }
        Some(out)
    }

    /// The near part at `p`: lattice generators within the cutoff, without the factor 2k;
    /// none when its box leaves the padded lattice.
    fn near_at(&self, field: &SplitField, p: [f64; 2]) -> Option<[f64; 2]> {
        let reach = self.cutoff2.sqrt();
        let first = |v: f64, coords: &[f64], count: usize| {
            let i = ((v - reach - coords[0]) / self.spacing).floor();
            (i >= 0.0 && i as usize + count <= coords.len()).then_some(i as usize)
        };
        let x0 = first(p[0], &self.near_xs, self.near_rows)?;
        let y0 = first(p[1], &self.near_ys, self.near_width)?;
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return Some(unsafe { self.near_avx2(field, p, x0, y0) });
            }
        }
        Some(self.near_portable(field, p, x0, y0))
    }

    /// `near_portable` in AVX2 registers, four lanes at once: the same operations (no FMA)
    /// in the same order per lane, so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn near_avx2(&self, field: &SplitField, p: [f64; 2], x0: usize, y0: usize) -> [f64; 2] {
        use std::arch::x86_64::*;
        let (c2, [f0, f1, f2]) = (self.cutoff2, self.far);
        let stride = self.near_ys.len();
        let ys = &self.near_ys[y0..y0 + self.near_width];
        let (one, cut) = (_mm256_set1_pd(1.0), _mm256_set1_pd(c2));
        let (k0, k1, k2) = (_mm256_set1_pd(f0), _mm256_set1_pd(f1), _mm256_set1_pd(f2));
        let py = _mm256_set1_pd(p[1]);
        let mut ax = _mm256_setzero_pd();
        let mut ay = _mm256_setzero_pd();
        for ix in x0..x0 + self.near_rows {
            let dxs = p[0] - self.near_xs[ix];
            if dxs * dxs >= c2 {
                continue; // the whole row lies beyond the cutoff
            }
            let dx = _mm256_set1_pd(dxs);
            let dx2 = _mm256_mul_pd(dx, dx);
            let ws = &field.near_weights[ix * stride + y0..][..self.near_width];
            for (yc, wc) in ys.chunks_exact(LANES).zip(ws.chunks_exact(LANES)) {
                // SAFETY: both chunks hold exactly four values.
                let (y, w) =
                    unsafe { (_mm256_loadu_pd(yc.as_ptr()), _mm256_loadu_pd(wc.as_ptr())) };
                let dy = _mm256_sub_pd(py, y);
                let s2 = _mm256_add_pd(dx2, _mm256_mul_pd(dy, dy));
                let q = _mm256_add_pd(one, s2);
                let t = _mm256_sub_pd(s2, cut);
                let far =
                    _mm256_add_pd(k0, _mm256_mul_pd(t, _mm256_add_pd(k1, _mm256_mul_pd(t, k2))));
                let g = _mm256_sub_pd(_mm256_div_pd(one, _mm256_mul_pd(q, q)), far);
                let inside = _mm256_cmp_pd::<_CMP_LT_OQ>(s2, cut);
                let g = _mm256_and_pd(inside, _mm256_mul_pd(w, g));
                ax = _mm256_add_pd(ax, _mm256_mul_pd(g, dx));
                ay = _mm256_add_pd(ay, _mm256_mul_pd(g, dy));
            }
        }
        let (mut lx, mut ly) = ([0.0f64; LANES], [0.0f64; LANES]);
        // SAFETY: each array holds exactly four values.
        unsafe {
            _mm256_storeu_pd(lx.as_mut_ptr(), ax);
            _mm256_storeu_pd(ly.as_mut_ptr(), ay);
        }
        [(lx[0] + lx[2]) + (lx[1] + lx[3]), (ly[0] + ly[2]) + (ly[1] + ly[3])]
    }

    /// The box's rows (skipping those wholly beyond the cutoff), `near_width` nodes each
    /// from `y0`, in lanes of four. Nodes beyond the cutoff add zero. (Narrowing each row
    /// to its chord of the disc costs more per row than the terms it saves.)
    fn near_portable(&self, field: &SplitField, p: [f64; 2], x0: usize, y0: usize) -> [f64; 2] {
        let (c2, [f0, f1, f2]) = (self.cutoff2, self.far);
        let stride = self.near_ys.len();
        let ys = &self.near_ys[y0..y0 + self.near_width];
        let mut ax = [0.0f64; LANES];
        let mut ay = [0.0f64; LANES];
        for ix in x0..x0 + self.near_rows {
            let dx = p[0] - self.near_xs[ix];
            if dx * dx >= c2 {
                continue; // the whole row lies beyond the cutoff
            }
            let dx2 = dx * dx;
            let ws = &field.near_weights[ix * stride + y0..][..self.near_width];
            for (yc, wc) in ys.chunks_exact(LANES).zip(ws.chunks_exact(LANES)) {
                for l in 0..LANES {
                    let dy = p[1] - yc[l];
                    let s2 = dx2 + dy * dy;
                    let q = 1.0 + s2;
                    let t = s2 - c2;
                    let g = 1.0 / (q * q) - (f0 + t * (f1 + t * f2));
                    let g = if s2 < c2 { wc[l] * g } else { 0.0 };
                    ax[l] += g * dx;
                    ay[l] += g * dy;
                }
            }
        }
        [(ax[0] + ax[2]) + (ax[1] + ax[3]), (ay[0] + ay[2]) + (ay[1] + ay[3])]
    }
}

/// Accumulator lanes of the near sum.
const LANES: usize = 4;

/// 1 / Π_{b≠a} (a − b) over the stencil's nodes a, b ∈ −back..order−back.
fn lagrange_denominators(order: usize) -> Vec<f64> {
    let back = (order / 2 - 1) as isize;
    let nodes: Vec<isize> = (0..order as isize).map(|a| a - back).collect();
    nodes
        .iter()
        .map(|&a| 1.0 / nodes.iter().filter(|&&b| b != a).map(|&b| (a - b) as f64).product::<f64>())
        .collect()
}

/// The Lagrange weights at `t` ∈ [0, 1) of nodes −back..order−back: each the product of
/// (t − node) over the other nodes (from running products before and after it) times its
/// reciprocal denominator.
fn lagrange(t: f64, back: isize, reciprocals: &[f64]) -> [f64; 8] {
    let order = reciprocals.len();
    let mut offsets = [0.0; 8];
    for (b, o) in offsets[..order].iter_mut().enumerate() {
        *o = t - (b as isize - back) as f64;
    }
    let mut w = [0.0; 8];
    let mut before = 1.0;
    for a in 0..order {
        w[a] = before;
        before *= offsets[a];
    }
    let mut after = 1.0;
    for a in (0..order).rev() {
        w[a] *= after * reciprocals[a];
        after *= offsets[a];
    }
    w
}

#[cfg(test)]
mod tests {
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use crate::config::{Config, FieldSolver};
    use crate::scenario::Scenario;

    /// max |F_split − F_direct| / rms |F_direct| over `agents` random points in the area,
    /// on uniform ±100 weights.
    pub(crate) fn split_error(width: f64, height: f64, radius: f64, agents: usize) -> f64 {
        let mut cfg = Config::default();
        (cfg.area.width, cfg.area.height) = (width, height);
        cfg.field.split_radius = radius;
        let direct = Scenario::new(cfg.clone()).unwrap();
        cfg.field.solver = FieldSolver::Split;
        let split = Scenario::new(cfg).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let weights: Vec<f64> =
            (0..direct.interior_generators()).map(|_| rng.random_range(-100.0..=100.0)).collect();
        let points: Vec<[f64; 2]> = (0..agents)
            .map(|_| [rng.random_range(0.0..=width), rng.random_range(0.0..=height)])
            .collect();
        let want = direct.field_force(&points, &weights).unwrap();
        let got = split.field_force(&points, &weights).unwrap();
        let rms =
            (want.iter().map(|f| f[0] * f[0] + f[1] * f[1]).sum::<f64>() / agents as f64).sqrt();
        let worst = want
            .iter()
            .zip(&got)
            .map(|(a, b)| libm::hypot(a[0] - b[0], a[1] - b[1]))
            .fold(0.0, f64::max);
        worst / rms
    }

    #[test]
    fn the_split_force_is_within_1e_3_of_the_direct_sum() {
        for (w, h) in [(20.0, 20.0), (40.0, 40.0), (20.4, 13.7), (33.0, 8.0)] {
            let e = split_error(w, h, 6.0, 400);
            assert!(e < 1e-3, "{w} × {h}: {e}");
        }
    }

    #[test]
    fn a_cutoff_too_short_fails_the_error_bound() {
        assert!(split_error(40.0, 40.0, 2.0, 400) > 1e-3);
    }
}
#[cfg(test)]
mod lanes {
    use crate::config::{Config, FieldSolver};
    use crate::scenario::Scenario;

    #[test]
    fn the_avx2_and_portable_near_sums_agree_bit_for_bit() {
        let mut cfg = Config::default();
        (cfg.area.width, cfg.area.height, cfg.field.solver) = (30.0, 25.0, FieldSolver::Split);
        let scn = Scenario::new(cfg).unwrap();
        let plan = scn.split.as_ref().unwrap();
        let mut g = scn.generators.clone();
        for (i, w) in g.interior_weights_mut().iter_mut().enumerate() {
            *w = ((i * 7919) % 201) as f64 - 100.0;
        }
        let field = plan.field(&g);
        for i in 0..200 {
            let p = [(i as f64 * 0.37) % 30.0, (i as f64 * 0.61) % 25.0];
            let reach = plan.cutoff2.sqrt();
            let x0 = ((p[0] - reach - plan.near_xs[0]) / plan.spacing).floor() as usize;
            let y0 = ((p[1] - reach - plan.near_ys[0]) / plan.spacing).floor() as usize;
            let a = plan.near_at(&field, p).unwrap();
            let b = plan.near_portable(&field, p, x0, y0);
            assert_eq!((a[0].to_bits(), a[1].to_bits()), (b[0].to_bits(), b[1].to_bits()), "{p:?}");
        }
    }
}
