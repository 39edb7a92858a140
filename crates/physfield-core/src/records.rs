//! What an episode measures as it runs: idleness and the covered area sampled once a
//! simulated second, and with `record = true` the recording (samples every control
//! interval, the field at every update).

use crate::coverage::CoverageGrid;

/// What `record = true` keeps: samples every control interval, and every field update.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    /// Sample times, s (T).
    pub times: Vec<f64>,
    /// Covered m² at each sample (T).
    pub coverage_curve: Vec<f64>,
    /// Mean idleness over the coverable cells at each sample, seconds (T).
    pub idleness_curve: Vec<f64>,
    /// The fraction of the map the team knows at each sample (T; all 1 with known
    /// obstacles).
    pub known_curve: Vec<f64>,
    /// Agent positions at each sample, T × agents × 2, flat.
    pub trajectory: Vec<f64>,
    /// Time of each row of `field_weights`: the initial random field, then every update.
    pub field_times: Vec<f64>,
    /// Interior generator weights, rows × generators, flat.
    pub field_weights: Vec<f64>,
    /// With `[energy]`, each battery's charge at each sample as a share of a full one,
    /// T × agents, flat (empty without).
    pub energy: Vec<f64>,
}

/// Idleness and the covered area, sampled once a simulated second (cheap on large grids,
/// and enough for a patrol measured in minutes).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Idleness {
    sum_of_means: f64,
    samples: usize,
    worst: f64,
    next_at: f64,
    /// The covered m² summed over the samples (the `coverage_mean` fitness).
    sum_of_covered: f64,
}

impl Idleness {
    /// Nothing sampled yet; the first sample at 1 s.
    pub(crate) fn first_at_one_second() -> Self {
        Idleness { next_at: 1.0, ..Idleness::default() }
    }

    pub(crate) fn sample(&mut self, grid: &CoverageGrid, t: f64) {
        if t + 1e-9 < self.next_at {
            return;
        }
        let (mean, worst) = grid.idleness(t);
        self.sum_of_means += mean;
        self.sum_of_covered += grid.covered_m2();
        self.samples += 1;
        self.worst = self.worst.max(worst);
        self.next_at += 1.0;
    }

    /// The sum of the per-second means so far (an RL reward's running total).
    pub(crate) fn sum_of_means(&self) -> f64 {
        self.sum_of_means
    }

    /// The worst idleness seen so far.
    pub(crate) fn worst(&self) -> f64 {
        self.worst
    }

    /// The covered m² summed over the samples so far (an RL reward's running total).
    pub(crate) fn sum_of_covered(&self) -> f64 {
        self.sum_of_covered
    }

    pub(crate) fn mean_covered(&self) -> f64 {
        self.per_sample(self.sum_of_covered)
    }

    pub(crate) fn mean(&self) -> f64 {
        self.per_sample(self.sum_of_means)
    }

    /// `sum` over the samples taken (0 before the first).
    fn per_sample(&self, sum: f64) -> f64 {
        if self.samples > 0 {
            sum / self.samples as f64
        } else {
            0.0
        }
    }
}

impl Recording {
    /// A sample at `t`: the coverage, the known fraction, the positions.
    pub(crate) fn sample(
        &mut self,
        t: f64,
        (grid, known): (&CoverageGrid, f64),
        positions: &[[f64; 2]],
        working: &[bool],
    ) {
        self.times.push(t);
        self.known_curve.push(known);
        self.coverage_curve.push(grid.covered_m2());
        self.idleness_curve.push(grid.idleness(t).0);
        for (p, &ok) in positions.iter().zip(working) {
            // A failed agent is gone: NaN from its failure on.
            self.trajectory.extend(if ok { *p } else { [f64::NAN; 2] });
        }
    }

    /// A field update at `t`: the interior weights, for field-based controllers.
    pub(crate) fn field(&mut self, t: f64, weights: Option<&[f64]>) {
        if let Some(weights) = weights {
            self.field_times.push(t);
            self.field_weights.extend_from_slice(weights);
        }
    }
}
