//! The path field's queries: each generator's path distance and first leg from a point,
//! and the force along them, with the first-corner search (AVX2 and portable, the same
//! slots).

use super::field::PathField;
use super::grid::distance;
use crate::field::{force as straight_force, Generators};

/// "No path (or seen)": the sentinel of a generator's first corner from a cell.
const NO_SLOT: u8 = u8::MAX;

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
