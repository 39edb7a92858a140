//! A small complex FFT of our own, for the split solver's far field: the same bits on
//! every CPU. Its twiddles come from `libm` (not the platform's `cos`), and it uses only
//! `+`, `−` and `×` (no fused multiply-add), so the AVX2 build and the portable build of
//! the same loops round identically.
//!
//! It transforms many signals at once: signal `b`'s element `k` sits at `k * stride + b`,
//! so every butterfly is a loop over contiguous signals that the compiler vectorizes.
//! The passes are Stockham's self-sorting form, radix 4, 3, 5 and 2: lengths 2^a · 3^b · 5^c.

/// The smallest length of the form 2^a · 3^b · 5^c that is at least `n`.
pub(crate) fn good_length(n: usize) -> usize {
    let mut best = usize::MAX;
    let mut three = 1usize;
    while three < 2 * n.max(1) {
        let mut odd = three;
        while odd < 2 * n.max(1) {
            let mut len = odd;
            while len < n {
                len *= 2;
            }
            best = best.min(len);
            odd *= 5;
        }
        three *= 3;
    }
    best
}

/// One Stockham pass: `radix`-point butterflies after `span` points are already combined.
#[derive(Debug)]
struct Pass {
    radix: usize,
    span: usize,
    /// Twiddle `r` of butterfly phase `j` at `j * radix + r`.
    twiddle_re: Vec<f64>,
    twiddle_im: Vec<f64>,
}

/// A forward transform of one length, planned once.
#[derive(Debug)]
pub(crate) struct Fft {
    len: usize,
    passes: Vec<Pass>,
}

impl Fft {
    /// The plan for `len` (of the form 2^a · 3^b · 5^c, as `good_length` gives).
    pub(crate) fn new(len: usize) -> Self {
        let mut radices = Vec::new();
        let mut rest = len;
        for radix in [4, 3, 5, 2] {
            while rest % radix == 0 {
                radices.push(radix);
                rest /= radix;
            }
        }
        assert_eq!(rest, 1, "FFT length {len} is not 2^a · 3^b · 5^c");
        let mut span = 1;
        let passes = radices
            .into_iter()
            .map(|radix| {
                let mut twiddle_re = Vec::with_capacity(span * radix);
                let mut twiddle_im = Vec::with_capacity(span * radix);
                for j in 0..span {
                    for r in 0..radix {
                        // e^(−2πi·j·r / (span·radix)), reduced to an exact fraction first.
                        let turn = (j * r) as f64 / (span * radix) as f64;
                        let angle = -2.0 * std::f64::consts::PI * turn;
                        twiddle_re.push(libm::cos(angle));
                        twiddle_im.push(libm::sin(angle));
                    }
                }
                let pass = Pass { radix, span, twiddle_re, twiddle_im };
                span *= radix;
                pass
            })
            .collect();
        Self { len, passes }
    }

    pub(crate) fn len(&self) -> usize {
        self.len
    }

    /// The forward transform (e^(−2πi·jk/n), unscaled) of `batch` signals held in
    /// `re`/`im`, element `k` of signal `b` at `k * stride + b`. `scratch_*` are working
    /// space of the same size.
    pub(crate) fn forward(
        &self,
        data: (&mut [f64], &mut [f64]),
        scratch: (&mut [f64], &mut [f64]),
        stride: usize,
        batch: usize,
    ) {
        self.dispatch(data, scratch, stride, batch, true);
    }

    /// `forward`, leaving the result where the last pass wrote it: true when that is the
    /// scratch (the caller reads it from there, and no copy is made).
    pub(crate) fn forward_in_place_or_scratch(
        &self,
        data: (&mut [f64], &mut [f64]),
        scratch: (&mut [f64], &mut [f64]),
        stride: usize,
        batch: usize,
    ) -> bool {
        self.dispatch(data, scratch, stride, batch, false)
    }

    /// The AVX2 build when the CPU has it, else the portable one; true when the result
    /// is left in the scratch.
    fn dispatch(
        &self,
        (re, im): (&mut [f64], &mut [f64]),
        (scratch_re, scratch_im): (&mut [f64], &mut [f64]),
        stride: usize,
        batch: usize,
        copy_back: bool,
    ) -> bool {
        assert!(batch <= stride && re.len() >= self.len * stride && im.len() == re.len());
        assert!(scratch_re.len() == re.len() && scratch_im.len() == re.len());
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked just above.
                return unsafe {
                    self.forward_avx2(re, im, scratch_re, scratch_im, stride, batch, copy_back)
                };
            }
        }
        self.forward_portable(re, im, scratch_re, scratch_im, stride, batch, copy_back)
    }

    /// The same source as `forward_portable`, compiled with AVX2 so the batch loops run four
    /// signals wide. Without FMA, the operations and their rounding are the portable build's.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn forward_avx2(
        &self,
        re: &mut [f64],
        im: &mut [f64],
        sre: &mut [f64],
        sim: &mut [f64],
        stride: usize,
        batch: usize,
        copy_back: bool,
    ) -> bool {
        self.run_passes(re, im, sre, sim, stride, batch, copy_back)
    }

    #[allow(clippy::too_many_arguments)]
    fn forward_portable(
        &self,
        re: &mut [f64],
        im: &mut [f64],
        sre: &mut [f64],
        sim: &mut [f64],
        stride: usize,
        batch: usize,
        copy_back: bool,
    ) -> bool {
        self.run_passes(re, im, sre, sim, stride, batch, copy_back)
    }

    /// The passes; true when the result is left in the scratch.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn run_passes(
        &self,
        re: &mut [f64],
        im: &mut [f64],
        sre: &mut [f64],
        sim: &mut [f64],
        stride: usize,
        batch: usize,
        copy_back: bool,
    ) -> bool {
        // Ping-pong between the data and the scratch; an odd number of passes ends in the
        // scratch, copied back.
        let mut in_data = true;
        for pass in &self.passes {
            if in_data {
                run_pass(pass, self.len, (re, im), (sre, sim), stride, batch);
            } else {
                run_pass(pass, self.len, (sre, sim), (re, im), stride, batch);
            }
            in_data = !in_data;
        }
        if !in_data && copy_back {
            for k in 0..self.len {
                let row = k * stride..k * stride + batch;
                re[row.clone()].copy_from_slice(&sre[row.clone()]);
                im[row.clone()].copy_from_slice(&sim[row]);
            }
            return false;
        }
        !in_data
    }
}

/// Rows `starts[r]..starts[r] + len` of `buf`, mutably at once.
///
/// The rows must not overlap; every pass writes each output row once.
#[inline(always)]
fn rows_mut<const R: usize>(buf: &mut [f64], starts: [usize; R], len: usize) -> [&mut [f64]; R] {
    for (a, &s) in starts.iter().enumerate() {
        assert!(s + len <= buf.len());
        for &t in &starts[a + 1..] {
            assert!(s + len <= t || t + len <= s, "overlapping rows");
        }
    }
    let ptr = buf.as_mut_ptr();
    // SAFETY: each row lies inside `buf` and no two overlap, both checked above.
    starts.map(|s| unsafe { std::slice::from_raw_parts_mut(ptr.add(s), len) })
}

#[inline(always)]
fn run_pass(
    pass: &Pass,
    len: usize,
    (src_re, src_im): (&[f64], &[f64]),
    (dst_re, dst_im): (&mut [f64], &mut [f64]),
    stride: usize,
    batch: usize,
) {
    let (radix, span) = (pass.radix, pass.span);
    let quarter = len / radix;
    for i in 0..quarter {
        let j = i % span;
        let out = (i / span) * span * radix + j;
        let tw = |r: usize| (pass.twiddle_re[j * radix + r], pass.twiddle_im[j * radix + r]);
        let src = |r: usize| {
            let at = (i + r * quarter) * stride;
            (&src_re[at..at + batch], &src_im[at..at + batch])
        };
        match radix {
            2 => {
                let ([y0r, y1r], [y0i, y1i]) = (
                    rows_mut(dst_re, [out, out + span].map(|o| o * stride), batch),
                    rows_mut(dst_im, [out, out + span].map(|o| o * stride), batch),
                );
                let ((a0r, a0i), (a1r, a1i)) = (src(0), src(1));
                let (w1r, w1i) = tw(1);
                for b in 0..batch {
                    let (t1r, t1i) = (a1r[b] * w1r - a1i[b] * w1i, a1r[b] * w1i + a1i[b] * w1r);
                    y0r[b] = a0r[b] + t1r;
                    y0i[b] = a0i[b] + t1i;
                    y1r[b] = a0r[b] - t1r;
                    y1i[b] = a0i[b] - t1i;
                }
            }
            3 => {
                let outs = [out, out + span, out + 2 * span].map(|o| o * stride);
                let ([y0r, y1r, y2r], [y0i, y1i, y2i]) =
                    (rows_mut(dst_re, outs, batch), rows_mut(dst_im, outs, batch));
                let ((a0r, a0i), (a1r, a1i), (a2r, a2i)) = (src(0), src(1), src(2));
                let ((w1r, w1i), (w2r, w2i)) = (tw(1), tw(2));
                // e^(−2πi/3) = c + i·s.
                let (c, s) = (-0.5, -0.866_025_403_784_438_6);
                for b in 0..batch {
                    let (t1r, t1i) = (a1r[b] * w1r - a1i[b] * w1i, a1r[b] * w1i + a1i[b] * w1r);
                    let (t2r, t2i) = (a2r[b] * w2r - a2i[b] * w2i, a2r[b] * w2i + a2i[b] * w2r);
                    let (sr, si) = (t1r + t2r, t1i + t2i);
                    let (dr, di) = (t1r - t2r, t1i - t2i);
                    let (ur, ui) = (a0r[b] + c * sr, a0i[b] + c * si);
                    // i·s·(dr + i·di) = −s·di + i·s·dr
                    let (vr, vi) = (-(s * di), s * dr);
                    y0r[b] = a0r[b] + sr;
                    y0i[b] = a0i[b] + si;
                    y1r[b] = ur + vr;
                    y1i[b] = ui + vi;
                    y2r[b] = ur - vr;
                    y2i[b] = ui - vi;
                }
            }
            4 => {
                let outs = [out, out + span, out + 2 * span, out + 3 * span].map(|o| o * stride);
                let ([y0r, y1r, y2r, y3r], [y0i, y1i, y2i, y3i]) =
                    (rows_mut(dst_re, outs, batch), rows_mut(dst_im, outs, batch));
                let ((a0r, a0i), (a1r, a1i)) = (src(0), src(1));
                let ((a2r, a2i), (a3r, a3i)) = (src(2), src(3));
                let ((w1r, w1i), (w2r, w2i), (w3r, w3i)) = (tw(1), tw(2), tw(3));
                for b in 0..batch {
                    let (t1r, t1i) = (a1r[b] * w1r - a1i[b] * w1i, a1r[b] * w1i + a1i[b] * w1r);
                    let (t2r, t2i) = (a2r[b] * w2r - a2i[b] * w2i, a2r[b] * w2i + a2i[b] * w2r);
                    let (t3r, t3i) = (a3r[b] * w3r - a3i[b] * w3i, a3r[b] * w3i + a3i[b] * w3r);
                    let (er, ei) = (a0r[b] + t2r, a0i[b] + t2i);
                    let (fr, fi) = (a0r[b] - t2r, a0i[b] - t2i);
                    let (gr, gi) = (t1r + t3r, t1i + t3i);
                    let (hr, hi) = (t1r - t3r, t1i - t3i);
                    // −i·(hr + i·hi) = hi − i·hr
                    y0r[b] = er + gr;
                    y0i[b] = ei + gi;
                    y2r[b] = er - gr;
                    y2i[b] = ei - gi;
                    y1r[b] = fr + hi;
                    y1i[b] = fi - hr;
                    y3r[b] = fr - hi;
                    y3i[b] = fi + hr;
                }
            }
            5 => {
                let outs = [0, 1, 2, 3, 4].map(|r| (out + r * span) * stride);
                let ([y0r, y1r, y2r, y3r, y4r], [y0i, y1i, y2i, y3i, y4i]) =
                    (rows_mut(dst_re, outs, batch), rows_mut(dst_im, outs, batch));
                let ((a0r, a0i), (a1r, a1i), (a2r, a2i)) = (src(0), src(1), src(2));
                let ((a3r, a3i), (a4r, a4i)) = (src(3), src(4));
                let ((w1r, w1i), (w2r, w2i), (w3r, w3i), (w4r, w4i)) = (tw(1), tw(2), tw(3), tw(4));
                // cos and sin of 2π/5 and 4π/5.
                let (c1, c2) = (0.309_016_994_374_947_45, -0.809_016_994_374_947_5);
                let (s1, s2) = (0.951_056_516_295_153_5, 0.587_785_252_292_473_1);
                for b in 0..batch {
                    let (t1r, t1i) = (a1r[b] * w1r - a1i[b] * w1i, a1r[b] * w1i + a1i[b] * w1r);
                    let (t2r, t2i) = (a2r[b] * w2r - a2i[b] * w2i, a2r[b] * w2i + a2i[b] * w2r);
                    let (t3r, t3i) = (a3r[b] * w3r - a3i[b] * w3i, a3r[b] * w3i + a3i[b] * w3r);
                    let (t4r, t4i) = (a4r[b] * w4r - a4i[b] * w4i, a4r[b] * w4i + a4i[b] * w4r);
                    let (p1r, p1i, m1r, m1i) = (t1r + t4r, t1i + t4i, t1r - t4r, t1i - t4i);
                    let (p2r, p2i, m2r, m2i) = (t2r + t3r, t2i + t3i, t2r - t3r, t2i - t3i);
                    let (u1r, u1i) = (a0r[b] + c1 * p1r + c2 * p2r, a0i[b] + c1 * p1i + c2 * p2i);
                    let (u2r, u2i) = (a0r[b] + c2 * p1r + c1 * p2r, a0i[b] + c2 * p1i + c1 * p2i);
                    let (v1r, v1i) = (s1 * m1r + s2 * m2r, s1 * m1i + s2 * m2i);
                    let (v2r, v2i) = (s2 * m1r - s1 * m2r, s2 * m1i - s1 * m2i);
                    y0r[b] = a0r[b] + p1r + p2r;
                    y0i[b] = a0i[b] + p1i + p2i;
                    // y1, y4 = u1 ∓ i·v1; y2, y3 = u2 ∓ i·v2.
                    y1r[b] = u1r + v1i;
                    y1i[b] = u1i - v1r;
                    y4r[b] = u1r - v1i;
                    y4i[b] = u1i + v1r;
                    y2r[b] = u2r + v2i;
                    y2i[b] = u2i - v2r;
                    y3r[b] = u2r - v2i;
                    y3i[b] = u2i + v2r;
                }
            }
            _ => unreachable!("radix {radix}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(re: &[f64], im: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = re.len();
        let mut out = (vec![0.0; n], vec![0.0; n]);
        for k in 0..n {
            for j in 0..n {
                let a = -2.0 * std::f64::consts::PI * ((j * k) % n) as f64 / n as f64;
                out.0[k] += re[j] * a.cos() - im[j] * a.sin();
                out.1[k] += re[j] * a.sin() + im[j] * a.cos();
            }
        }
        out
    }

    #[test]
    fn good_lengths_are_the_smallest_2a3b_at_least_n() {
        assert_eq!(good_length(1), 1);
        assert_eq!(good_length(5), 5);
        assert_eq!(good_length(7), 8);
        assert_eq!(good_length(331), 360);
        assert_eq!(good_length(324), 324);
        for n in 1..2000 {
            let g = good_length(n);
            assert!(g >= n && (n..g).all(|m| good_length(m) == g));
        }
    }

    #[test]
    fn every_length_matches_the_naive_transform_in_each_signal_of_a_batch() {
        for len in [1, 2, 3, 4, 5, 6, 8, 9, 10, 12, 15, 16, 18, 24, 25, 27, 30, 45, 60, 64, 72, 90]
        {
            let fft = Fft::new(len);
            let (stride, batch) = (5, 3);
            let value = |k: usize, b: usize| (((k * 31 + b * 17) % 23) as f64 - 11.0) / 7.0;
            let mut re: Vec<f64> =
                (0..len * stride).map(|i| value(i / stride, i % stride)).collect();
            let mut im: Vec<f64> =
                (0..len * stride).map(|i| value(i / stride + 3, i % stride + 1)).collect();
            let original = (re.clone(), im.clone());
            let mut scratch = (vec![0.0; re.len()], vec![0.0; re.len()]);
            fft.forward((&mut re, &mut im), (&mut scratch.0, &mut scratch.1), stride, batch);
            for b in 0..stride {
                let pick = |v: &[f64]| (0..len).map(|k| v[k * stride + b]).collect::<Vec<_>>();
                let (got_re, got_im) = (pick(&re), pick(&im));
                if b >= batch {
                    // Signals past the batch are left alone.
                    assert_eq!((got_re, got_im), (pick(&original.0), pick(&original.1)));
                    continue;
                }
                let (want_re, want_im) = naive(&pick(&original.0), &pick(&original.1));
                for k in 0..len {
                    assert!((got_re[k] - want_re[k]).abs() < 1e-12 * len as f64, "len {len}");
                    assert!((got_im[k] - want_im[k]).abs() < 1e-12 * len as f64, "len {len}");
                }
            }
        }
    }

    #[test]
    fn the_avx2_and_portable_builds_agree_bit_for_bit() {
        let len = 360;
        let fft = Fft::new(len);
        let (stride, batch) = (7, 7);
        let data: Vec<f64> = (0..len * stride).map(|i| ((i as f64) * 0.37).sin() * 100.0).collect();
        let run = |portable: bool| {
            let (mut re, mut im) = (data.clone(), data.iter().map(|v| v * 0.5).collect::<Vec<_>>());
            let (mut sre, mut sim) = (vec![0.0; re.len()], vec![0.0; re.len()]);
            if portable {
                fft.forward_portable(&mut re, &mut im, &mut sre, &mut sim, stride, batch, true);
            } else {
                fft.forward((&mut re, &mut im), (&mut sre, &mut sim), stride, batch);
            }
            (re, im)
        };
        let (a, b) = (run(false), run(true));
        assert!(a.0.iter().zip(&b.0).all(|(x, y)| x.to_bits() == y.to_bits()));
        assert!(a.1.iter().zip(&b.1).all(|(x, y)| x.to_bits() == y.to_bits()));
    }
}
