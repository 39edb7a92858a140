//! The global potential field: generator layout and the force kernel (docs/model.md, eq. 2).
//!
//! Generators are kept as structure-of-arrays so the kernel streams three contiguous
//! slices. Interior generators come first, then the fixed border ring.

mod fft;
mod split;

pub(crate) use split::{SplitField, SplitPlan};

use rayon::prelude::*;

use crate::config::{ring_area, ring_segments, Config, Obstacle};
use crate::error::{check_finite, Error, Result};

pub use crate::config::WEIGHT_LIMIT;

/// Generator positions and weights, interior first, then border.
#[derive(Clone, Debug, PartialEq)]
pub struct Generators {
    pub xs: Vec<f64>,
    pub ys: Vec<f64>,
    pub weights: Vec<f64>,
    /// How many of the leading generators are interior (policy-controlled).
    pub interior: usize,
}

impl Generators {
    /// The regular grid of docs/model.md: interior generators at cell centres, the border
    /// ring half a spacing outside the area (corners included), weights zero for the interior.
    ///
    /// An area that is not a whole number of spacings is clipped as the coverage grid clips
    /// it: the last row and column of cells end at the area's edge, their generators sit at
    /// the centres of the clipped cells, and the ring stays half a spacing outside the edge.
    pub fn layout(cfg: &Config) -> Self {
        let s = cfg.field.generator_spacing;
        let xs_1d = axis(cfg.area.width, s);
        let ys_1d = axis(cfg.area.height, s);
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        // x-major order, matching the (cells_x, cells_y) arrays handed to Python.
        for &x in &xs_1d[1..xs_1d.len() - 1] {
            for &y in &ys_1d[1..ys_1d.len() - 1] {
                xs.push(x);
                ys.push(y);
            }
        }
        let interior = xs.len();
        let (last_x, last_y) = (xs_1d.len() - 1, ys_1d.len() - 1);
        for (i, &x) in xs_1d.iter().enumerate() {
            for (j, &y) in ys_1d.iter().enumerate() {
                if i == 0 || j == 0 || i == last_x || j == last_y {
                    xs.push(x);
                    ys.push(y);
                }
            }
        }
        for o in &cfg.area.obstacles {
            if let Obstacle::Polygon { points } = o {
                ring_generators(cfg, points, &mut xs, &mut ys);
            }
        }
        let mut weights = vec![0.0; xs.len()];
        weights[interior..].fill(cfg.field.border_weight);
        Self { xs, ys, weights, interior }
    }

    pub fn len(&self) -> usize {
        self.xs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.xs.is_empty()
    }

    /// The policy-controlled weights.
    pub fn interior_weights(&self) -> &[f64] {
        &self.weights[..self.interior]
    }

    pub fn interior_weights_mut(&mut self) -> &mut [f64] {
        &mut self.weights[..self.interior]
    }

    /// F(p) of all generators at `p`.
    pub fn force(&self, p: [f64; 2], k: f64) -> [f64; 2] {
        force(p, &self.xs, &self.ys, &self.weights, k)
    }
}

/// Generator coordinates along one axis of length `extent`: the ring half a spacing before
/// 0, the centre of every cell (the last one clipped at `extent`), the ring half a spacing
/// past `extent`.
fn axis(extent: f64, s: f64) -> Vec<f64> {
    let n = (extent / s).ceil() as usize;
    let whole = n as f64 * s == extent;
    let mut coords = Vec::with_capacity(n + 2);
    coords.push(-0.5 * s);
    for i in 0..n {
        let clipped = !whole && i + 1 == n;
        coords.push(if clipped { (i as f64 * s + extent) / 2.0 } else { (i as f64 + 0.5) * s });
    }
    coords.push(if whole { (n as f64 + 0.5) * s } else { extent + 0.5 * s });
    coords
}

/// F at every agent (flat N × 2) from generators (flat G × 2) of the given weights (G),
/// checked: shapes agree and every value is finite. Flat x, y pairs in, flat pairs out.
pub fn force_at(agents: &[f64], generators: &[f64], weights: &[f64], k: f64) -> Result<Vec<f64>> {
    if generators.len() != 2 * weights.len() {
        return Err(Error::input(
            "weights",
            format!(
                "has {} values but there are {} generators",
                weights.len(),
                generators.len() / 2
            ),
        ));
    }
    check_finite("agents", agents)?;
    check_finite("generators", generators)?;
    check_finite("weights", weights)?;
    if !k.is_finite() {
        return Err(Error::input("k", format!("must be finite, got {k}")));
    }
    let xs: Vec<f64> = generators.iter().step_by(2).copied().collect();
    let ys: Vec<f64> = generators.iter().skip(1).step_by(2).copied().collect();
    // Each agent's sum is independent, so splitting agents over threads changes nothing.
    Ok(agents.par_chunks(2).flat_map_iter(|p| force([p[0], p[1]], &xs, &ys, weights, k)).collect())
}

/// Border generators along a polygon's ring, as the border ring runs along the walls: one
/// per `generator_spacing` of each edge, half a spacing inside the polygon (the side the
/// agents may not enter). Edges on the area's own walls are skipped: the border ring is
/// there already.
fn ring_generators(cfg: &Config, points: &[[f64; 2]], xs: &mut Vec<f64>, ys: &mut Vec<f64>) {
    let s = cfg.field.generator_spacing;
    let (w, h) = (cfg.area.width, cfg.area.height);
    let on_wall = |a: [f64; 2], b: [f64; 2]| {
        let same = |u: f64, v: f64, edge: f64| (u - edge).abs() < 1e-9 && (v - edge).abs() < 1e-9;
        same(a[0], b[0], 0.0) || same(a[0], b[0], w) || same(a[1], b[1], 0.0) || same(a[1], b[1], h)
    };
    // Counter-clockwise rings have their inside on the left of each edge.
    let left = if ring_area(points) > 0.0 { 1.0 } else { -1.0 };
    for (a, b) in ring_segments(points) {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = libm::hypot(dx, dy);
        if len == 0.0 || on_wall(a, b) {
            continue;
        }
        let (ux, uy) = (dx / len, dy / len);
        let (nx, ny) = (-uy * left, ux * left);
        let count = (len / s).round().max(1.0) as usize;
        for k in 0..count {
            let t = (k as f64 + 0.5) * len / count as f64;
            xs.push(a[0] + ux * t + nx * s / 2.0);
            ys.push(a[1] + uy * t + ny * s / 2.0);
        }
    }
}

/// Potential of one generator of weight `w` at squared distance `d2` (docs/model.md, eq. 1).
pub fn potential(d2: f64, w: f64, k: f64) -> f64 {
    k * w / (d2 + 1.0)
}

/// Accumulator lanes: wide enough for two AVX2 registers, and the summation order is
/// fixed by the lanes, so every instruction set gives bit-identical sums.
const LANES: usize = 8;

/// F(p) = Σ 2·k·w·(p − g) / (|p − g|² + 1)² over the given generators.
///
/// Dispatches at run time to an AVX2 + FMA build of the same loop when the CPU has both;
/// every path rounds identically, so the same seed gives the same episode on every machine.
pub fn force(p: [f64; 2], xs: &[f64], ys: &[f64], ws: &[f64], k: f64) -> [f64; 2] {
    assert!(xs.len() == ys.len() && ys.len() == ws.len(), "generator arrays differ in length");
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { force_avx2(p, xs, ys, ws, k) };
        }
    }
    force_portable(p, xs, ys, ws, k)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn force_avx2(p: [f64; 2], xs: &[f64], ys: &[f64], ws: &[f64], k: f64) -> [f64; 2] {
    use std::arch::x86_64::*;
    // Lanes 0–3 in `[0]`, 4–7 in `[1]`: the same per-lane operations, in the same order,
    // as `accumulate`, so the portable build gives the same bits.
    let px = _mm256_set1_pd(p[0]);
    let py = _mm256_set1_pd(p[1]);
    let one = _mm256_set1_pd(1.0);
    let mut fx = [_mm256_setzero_pd(); 2];
    let mut fy = [_mm256_setzero_pd(); 2];
    let full = xs.len() / LANES * LANES;
    for i in (0..full).step_by(LANES) {
        for half in 0..2 {
            let at = i + 4 * half;
            // SAFETY: at + 3 < full <= the length of all three slices.
            let (x, y, w) = unsafe {
                (
                    _mm256_loadu_pd(xs.as_ptr().add(at)),
                    _mm256_loadu_pd(ys.as_ptr().add(at)),
                    _mm256_loadu_pd(ws.as_ptr().add(at)),
                )
            };
            let dx = _mm256_sub_pd(px, x);
            let dy = _mm256_sub_pd(py, y);
            let q = _mm256_fmadd_pd(dx, dx, _mm256_fmadd_pd(dy, dy, one));
            let s = _mm256_div_pd(w, _mm256_mul_pd(q, q));
            fx[half] = _mm256_fmadd_pd(s, dx, fx[half]);
            fy[half] = _mm256_fmadd_pd(s, dy, fy[half]);
        }
    }
    let mut lx = [0.0f64; LANES];
    let mut ly = [0.0f64; LANES];
    // SAFETY: each array holds exactly two 4-lane vectors.
    unsafe {
        _mm256_storeu_pd(lx.as_mut_ptr(), fx[0]);
        _mm256_storeu_pd(lx.as_mut_ptr().add(4), fx[1]);
        _mm256_storeu_pd(ly.as_mut_ptr(), fy[0]);
        _mm256_storeu_pd(ly.as_mut_ptr().add(4), fy[1]);
    }
    for i in full..xs.len() {
        accumulate(p, xs[i], ys[i], ws[i], &mut lx[i - full], &mut ly[i - full]);
    }
    [2.0 * k * lane_sum(&lx), 2.0 * k * lane_sum(&ly)]
}

fn force_portable(p: [f64; 2], xs: &[f64], ys: &[f64], ws: &[f64], k: f64) -> [f64; 2] {
    let mut fx = [0.0f64; LANES];
    let mut fy = [0.0f64; LANES];
    for (i, ((&x, &y), &w)) in xs.iter().zip(ys).zip(ws).enumerate() {
        accumulate(p, x, y, w, &mut fx[i % LANES], &mut fy[i % LANES]);
    }
    [2.0 * k * lane_sum(&fx), 2.0 * k * lane_sum(&fy)]
}

/// One generator's term, added to one lane. `mul_add` is a correctly rounded fused
/// multiply-add on every platform (in hardware or software), so fusing costs no
/// reproducibility and saves a third of the kernel's floating-point operations.
#[inline(always)]
fn accumulate(p: [f64; 2], x: f64, y: f64, w: f64, fx: &mut f64, fy: &mut f64) {
    let dx = p[0] - x;
    let dy = p[1] - y;
    let q = dx.mul_add(dx, dy.mul_add(dy, 1.0));
    let s = w / (q * q);
    *fx = s.mul_add(dx, *fx);
    *fy = s.mul_add(dy, *fy);
}

/// Pairwise sum of the lanes, in a fixed order.
#[inline(always)]
fn lane_sum(v: &[f64; LANES]) -> f64 {
    ((v[0] + v[4]) + (v[2] + v[6])) + ((v[1] + v[5]) + (v[3] + v[7]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_generator_closed_form() {
        // p − g = (1, 2): |p−g|² + 1 = 6, F = 2·k·w·(1, 2)/36.
        let f = force([1.0, 2.0], &[0.0], &[0.0], &[3.0], 0.5);
        assert!((f[0] - 2.0 * 0.5 * 3.0 / 36.0).abs() < 1e-15);
        assert!((f[1] - 2.0 * 0.5 * 3.0 * 2.0 / 36.0).abs() < 1e-15);
    }

    #[test]
    fn positive_weight_repels_negative_attracts() {
        let push = force([1.0, 0.0], &[0.0], &[0.0], &[10.0], 1.0);
        let pull = force([1.0, 0.0], &[0.0], &[0.0], &[-10.0], 1.0);
        assert!(push[0] > 0.0 && pull[0] < 0.0);
    }

    #[test]
    fn equals_minus_finite_difference_gradient_of_potential() {
        // F is the negative gradient of Σ f, f = k·w/(d²+1): it points downhill.
        let xs: Vec<f64> = (0..37).map(|i| (i % 7) as f64 * 1.3).collect();
        let ys: Vec<f64> = (0..37).map(|i| (i / 7) as f64 * 0.9).collect();
        let ws: Vec<f64> = (0..37).map(|i| ((i * 37) % 19) as f64 - 9.0).collect();
        let phi = |p: [f64; 2]| -> f64 {
            (0..xs.len())
                .map(|i| potential((p[0] - xs[i]).powi(2) + (p[1] - ys[i]).powi(2), ws[i], 0.7))
                .sum()
        };
        let h = 1e-6;
        for p in [[0.3, 0.2], [4.1, 2.5], [-1.0, 7.0]] {
            let f = force(p, &xs, &ys, &ws, 0.7);
            let gx = (phi([p[0] + h, p[1]]) - phi([p[0] - h, p[1]])) / (2.0 * h);
            let gy = (phi([p[0], p[1] + h]) - phi([p[0], p[1] - h])) / (2.0 * h);
            assert!((f[0] + gx).abs() < 1e-6 * (1.0 + gx.abs()), "{f:?} vs {gx}");
            assert!((f[1] + gy).abs() < 1e-6 * (1.0 + gy.abs()), "{f:?} vs {gy}");
        }
    }

    #[test]
    fn dispatched_and_portable_kernels_agree_bit_for_bit() {
        let n = 487;
        let xs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() * 10.0).collect();
        let ys: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos() * 10.0).collect();
        let ws: Vec<f64> = (0..n).map(|i| (i as f64 * 1.7).sin() * 100.0).collect();
        let a = force([1.5, -2.5], &xs, &ys, &ws, 1.0);
        let b = force_portable([1.5, -2.5], &xs, &ys, &ws, 1.0);
        assert_eq!(a[0].to_bits(), b[0].to_bits());
        assert_eq!(a[1].to_bits(), b[1].to_bits());
    }

    #[test]
    fn kernel_equals_naive_sum_of_terms() {
        let g = Generators::layout(&Config::default());
        let mut ws = g.weights.clone();
        for (i, w) in ws.iter_mut().enumerate().take(g.interior) {
            *w = ((i * 7919) % 201) as f64 - 100.0;
        }
        for p in [[0.1, 0.1], [7.3, 11.1], [19.9, 3.0]] {
            let mut naive = [0.0, 0.0];
            for ((x, y), w) in g.xs.iter().zip(&g.ys).zip(&ws) {
                let (dx, dy) = (p[0] - x, p[1] - y);
                let q = dx * dx + dy * dy + 1.0;
                naive[0] += 2.0 * w * dx / (q * q);
                naive[1] += 2.0 * w * dy / (q * q);
            }
            let f = force(p, &g.xs, &g.ys, &ws, 1.0);
            let scale = naive[0].abs() + naive[1].abs();
            assert!((f[0] - naive[0]).abs() < 1e-12 * scale, "{f:?} {naive:?}");
            assert!((f[1] - naive[1]).abs() < 1e-12 * scale, "{f:?} {naive:?}");
        }
    }

    #[test]
    fn layout_has_interior_grid_and_border_ring() {
        let g = Generators::layout(&Config::default());
        assert_eq!(g.interior, 400);
        assert_eq!(g.len() - g.interior, 22 * 22 - 400);
        assert_eq!((g.xs[0], g.ys[0]), (0.5, 0.5));
        assert_eq!((g.xs[1], g.ys[1]), (0.5, 1.5));
        assert!(g.weights[g.interior..].iter().all(|&w| w == 300.0));
        let border_min = g.xs[g.interior..].iter().cloned().fold(f64::INFINITY, f64::min);
        assert_eq!(border_min, -0.5);
    }

    #[test]
    fn polygon_rings_carry_border_generators_half_a_spacing_inside() {
        let mut cfg = Config::default();
        // A hole (a 4 × 2 box as a polygon) and a piece along the top wall, whose edge on
        // the wall gets none (the border ring is there).
        cfg.area.obstacles.push(Obstacle::Polygon {
            points: vec![[8.0, 8.0], [12.0, 8.0], [12.0, 10.0], [8.0, 10.0]],
        });
        cfg.area.obstacles.push(Obstacle::Polygon {
            points: vec![[0.0, 18.0], [20.0, 18.0], [20.0, 20.0], [0.0, 20.0]],
        });
        let plain = Generators::layout(&Config::default());
        let g = Generators::layout(&cfg);
        let extra: Vec<[f64; 2]> = (plain.len()..g.len()).map(|i| [g.xs[i], g.ys[i]]).collect();
        // The hole: 4 + 2 + 4 + 2 generators; the piece: 20 along y = 18 (its sides are walls).
        assert_eq!(extra.len(), 12 + 20);
        assert!(extra[..12].iter().all(|p| cfg.area.obstacles[0].distance(*p) < 0.0));
        assert!(extra[..12]
            .iter()
            .all(|p| (cfg.area.obstacles[0].distance(*p) + 0.5).abs() < 1e-9));
        assert!(extra[12..].iter().all(|p| (p[1] - 18.5).abs() < 1e-12));
        assert!(g.weights[g.interior..].iter().all(|&w| w == 300.0));
    }

    #[test]
    fn an_area_of_partial_cells_is_clipped_as_the_coverage_grid_is() {
        let mut cfg = Config::default();
        cfg.area.width = 20.4;
        let g = Generators::layout(&cfg);
        assert_eq!(g.interior, 21 * 20);
        let interior_x = &g.xs[..g.interior];
        // The last column sits at the centre of the clipped cell [20, 20.4], inside the area.
        assert!(interior_x.iter().all(|&x| x > 0.0 && x < 20.4));
        assert_eq!(interior_x[g.interior - 1], 20.2);
        assert_eq!(interior_x[0], 0.5);
        // The ring stays half a spacing outside every edge.
        let ring_max = g.xs[g.interior..].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        assert!((ring_max - 20.9).abs() < 1e-12, "{ring_max}");
        // Each generator is the centre of its coverage cell when both grids have 1 m cells.
        let grid = crate::coverage::CoverageGrid::new(&cfg);
        assert_eq!((grid.cells_x, grid.cells_y), (21, 20));
    }
}
