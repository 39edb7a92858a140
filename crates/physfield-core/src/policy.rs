//! The field policy: a small MLP, inputs → hidden… → 1, logistic sigmoid on every layer
//! (the paper's network has 4 inputs; `[policy] inputs` may name others).
//!
//! Genome layout (docs/model.md), layer after layer: W (inputs × outputs, row-major), then b.

pub use crate::config::genome_size;
use crate::config::{Config, WEIGHT_LIMIT};
use crate::error::{check_finite, Error, Result};

/// The paper's inputs per generator: mean agent distance, previous weight, x, y.
pub const INPUTS: usize = 4;

/// The same sigmoid in every build and on every lane count (`crate::sigmoid`).
pub use crate::sigmoid::sigmoid;

#[derive(Clone, Debug, PartialEq)]
struct Layer {
    inputs: usize,
    outputs: usize,
    /// outputs × inputs (the genome's W transposed), so each unit reads its weights
    /// contiguously: `w[j * inputs + i]` links input i to unit j.
    w: Vec<f64>,
    b: Vec<f64>,
}

/// A network built from a genome.
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {
    inputs: usize,
    layers: Vec<Layer>,
    widest: usize,
    /// The weights σ(o) spans: [lo, hi] (`policy.weight_range`; the paper's ±100).
    range: [f64; 2],
}

impl Policy {
    /// The network of `genome` for `cfg`'s `[policy]` (its inputs and hidden layers).
    pub fn for_config(cfg: &Config, genome: &[f64]) -> Result<Self> {
        let policy = Self::from_genome(cfg.policy.inputs.len(), &cfg.policy.hidden, genome)?;
        Ok(Self { range: cfg.policy.weight_range, ..policy })
    }

    pub fn from_genome(inputs: usize, hidden: &[usize], genome: &[f64]) -> Result<Self> {
        let expected = genome_size(inputs, hidden);
        if genome.len() != expected {
            return Err(Error::input(
                "genome",
                format!(
                    "has {} genes, the network {inputs} → {hidden:?} → 1 needs {expected}",
                    genome.len()
                ),
            ));
        }
        check_finite("genome", genome)?;
        let n_inputs = inputs;
        let mut sizes = vec![inputs];
        sizes.extend_from_slice(hidden);
        sizes.push(1);
        let mut rest = genome;
        let mut layers = Vec::with_capacity(sizes.len() - 1);
        for pair in sizes.windows(2) {
            let (inputs, outputs) = (pair[0], pair[1]);
            let (w, tail) = rest.split_at(inputs * outputs);
            let (b, tail) = tail.split_at(outputs);
            let transposed =
                (0..outputs).flat_map(|j| (0..inputs).map(move |i| w[i * outputs + j])).collect();
            layers.push(Layer { inputs, outputs, w: transposed, b: b.to_vec() });
            rest = tail;
        }
        let widest = sizes.iter().copied().max().unwrap_or(1);
        Ok(Self { inputs: n_inputs, layers, widest, range: [-WEIGHT_LIMIT, WEIGHT_LIMIT] })
    }

    /// Scratch space `forward` needs: two buffers as wide as the widest layer.
    pub fn scratch(&self) -> Vec<f64> {
        vec![0.0; 2 * self.widest]
    }

    /// Inputs per generator.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// σ(o) of the output unit for one input vector (`inputs()` values).
    pub fn forward(&self, x: &[f64], scratch: &mut [f64]) -> f64 {
        let (cur, next) = scratch.split_at_mut(self.widest);
        cur[..self.inputs].copy_from_slice(x);
        for layer in &self.layers {
            let rows = layer.w.chunks_exact(layer.inputs);
            for ((out, weights), &b) in next[..layer.outputs].iter_mut().zip(rows).zip(&layer.b) {
                let acc = cur[..layer.inputs].iter().zip(weights).fold(b, |a, (x, w)| a + x * w);
                *out = sigmoid(acc);
            }
            cur[..layer.outputs].copy_from_slice(&next[..layer.outputs]);
        }
        cur[0]
    }

    /// New weights for many input rows (flat M × inputs), checked for finite inputs.
    pub fn new_weights(&self, inputs: &[f64]) -> Result<Vec<f64>> {
        if inputs.len() % self.inputs != 0 {
            return Err(Error::input("inputs", format!("must have {} columns", self.inputs)));
        }
        check_finite("inputs", inputs)?;
        let mut scratch = self.scratch();
        Ok(inputs.chunks_exact(self.inputs).map(|x| self.new_weight(x, &mut scratch)).collect())
    }

    /// The new generator weight, lo + (hi − lo)·σ(o) (the paper's −100 + 200·σ(o)).
    pub fn new_weight(&self, x: &[f64], scratch: &mut [f64]) -> f64 {
        self.weight(self.forward(x, scratch))
    }

    #[inline]
    fn weight(&self, y: f64) -> f64 {
        let [lo, hi] = self.range;
        lo + (hi - lo) * y
    }

    /// New weights of `m` generators at once from structure-of-arrays inputs
    /// (`inputs[j * m + g]`: input j of generator g), into `out`: each unit's sums over all
    /// generators, then one sigmoid over them all. The same bits as `new_weight` on each.
    pub fn new_weights_batch(
        &self,
        inputs: &[f64],
        m: usize,
        out: &mut [f64],
        work: &mut Vec<f64>,
    ) {
        assert_eq!(inputs.len(), self.inputs * m, "inputs must be inputs × m");
        work.resize(2 * self.widest * m, 0.0);
        let (cur, next) = work.split_at_mut(self.widest * m);
        cur[..self.inputs * m].copy_from_slice(inputs);
        for layer in &self.layers {
            for (unit, (weights, &b)) in
                layer.w.chunks_exact(layer.inputs).zip(&layer.b).enumerate()
            {
                let acc = &mut next[unit * m..(unit + 1) * m];
                acc.fill(b);
                // Input by input, as `forward` folds them: a + x·w, in the same order.
                for (j, &w) in weights.iter().enumerate() {
                    for (a, &x) in acc.iter_mut().zip(&cur[j * m..(j + 1) * m]) {
                        *a += x * w;
                    }
                }
                crate::sigmoid::sigmoid_in_place(acc);
            }
            cur[..layer.outputs * m].copy_from_slice(&next[..layer.outputs * m]);
        }
        for (o, &y) in out.iter_mut().zip(&cur[..m]) {
            *o = self.weight(y);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_genome_has_19_genes() {
        assert_eq!(genome_size(4, &[3]), 19);
        assert_eq!(genome_size(4, &[]), 5);
        assert_eq!(genome_size(4, &[3, 2]), 4 * 3 + 3 + 3 * 2 + 2 + 2 + 1);
        assert_eq!(genome_size(6, &[3]), 6 * 3 + 3 + 3 + 1);
    }

    #[test]
    fn forward_matches_hand_computation() {
        let genome: Vec<f64> = (0..19).map(|i| (i as f64 - 9.0) / 10.0).collect();
        let p = Policy::from_genome(4, &[3], &genome).unwrap();
        let x = [0.2, -0.5, 0.3, 0.9];
        let w1 = &genome[0..12];
        let b1 = &genome[12..15];
        let w2 = &genome[15..18];
        let b2 = genome[18];
        let h: Vec<f64> = (0..3)
            .map(|j| sigmoid((0..4).map(|i| x[i] * w1[i * 3 + j]).sum::<f64>() + b1[j]))
            .collect();
        let o = sigmoid((0..3).map(|j| h[j] * w2[j]).sum::<f64>() + b2);
        let got = p.new_weight(&x, &mut p.scratch());
        assert!((got - (-100.0 + 200.0 * o)).abs() < 1e-12);
    }

    #[test]
    fn the_batch_gives_the_bits_of_one_generator_at_a_time() {
        let genome: Vec<f64> =
            (0..6 * 5 + 5 + 5 * 2 + 2 + 2 + 1).map(|i| (i as f64 * 0.7).sin() * 3.0).collect();
        let p = Policy::from_genome(6, &[5, 2], &genome).unwrap();
        let m = 403; // not a multiple of the lanes
        let rows: Vec<[f64; 6]> = (0..m)
            .map(|g| std::array::from_fn(|j| ((g * 7 + j * 3) as f64 * 0.37).cos() * 1.5))
            .collect();
        let soa: Vec<f64> = (0..6).flat_map(|j| rows.iter().map(move |r| r[j])).collect();
        let (mut out, mut work) = (vec![0.0; m], Vec::new());
        p.new_weights_batch(&soa, m, &mut out, &mut work);
        let mut scratch = p.scratch();
        for (g, r) in rows.iter().enumerate() {
            assert_eq!(out[g].to_bits(), p.new_weight(r, &mut scratch).to_bits(), "generator {g}");
        }
    }

    #[test]
    fn weights_stay_in_bounds_for_extreme_genomes() {
        let p = Policy::from_genome(4, &[3], &[1e6; 19]).unwrap();
        let mut s = p.scratch();
        let w = p.new_weight(&[1.0, 1.0, 1.0, 1.0], &mut s);
        assert!((-100.0..=100.0).contains(&w));
    }

    #[test]
    fn wrong_length_or_nan_genome_is_rejected() {
        assert!(Policy::from_genome(4, &[3], &[0.0; 18])
            .unwrap_err()
            .to_string()
            .contains("needs 19"));
        let mut g = vec![0.0; 19];
        g[4] = f64::NAN;
        assert!(Policy::from_genome(4, &[3], &g).unwrap_err().to_string().contains("element 4"));
    }
}
