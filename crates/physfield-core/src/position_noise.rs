//! The positions the controllers see (`[sensing.position]`, docs/uavs.md#position-noise):
//! each agent's true position plus its fix's error, a drifting bias and fresh noise drawn
//! every control interval from the episode's seed; and the coverage the team believes it
//! has, each sensor footprint registered where its fix put it. The scored coverage,
//! obstacle and target sensing and the physics keep the true positions.

use rand_chacha::ChaCha8Rng;

use crate::config::Config;
use crate::coverage::CoverageGrid;
use crate::streams::{normal_pair, stream, GaussMarkov, STREAM_POSITION};

/// Each agent's position fix.
pub(crate) struct PositionNoise {
    sigma: f64,
    bias: GaussMarkov,
    rng: ChaCha8Rng,
    /// Each agent's bias and its whole error now, metres.
    biases: Vec<[f64; 2]>,
    errors: Vec<[f64; 2]>,
    /// The true positions plus their errors: what the controllers see, now and one
    /// physics step before.
    seen: Vec<[f64; 2]>,
    seen_before: Vec<[f64; 2]>,
    /// The coverage as the fixes place it: what the controllers see of it.
    grid: CoverageGrid,
}

impl PositionNoise {
    /// The fixes of episode `seed` for agents at `starts` on the map whose empty coverage
    /// grid is `empty`, or `None` when the config's positions are exact.
    pub(crate) fn new(
        cfg: &Config,
        seed: u64,
        starts: &[[f64; 2]],
        empty: &CoverageGrid,
    ) -> Option<Self> {
        let p = &cfg.sensing.position;
        if !p.is_on() {
            return None;
        }
        let bias = GaussMarkov::new(p.bias_sigma, p.bias_tau, cfg.episode.control_interval);
        let mut rng = stream(seed, STREAM_POSITION);
        let biases = starts.iter().map(|_| bias.start(&mut rng)).collect();
        let mut noise = PositionNoise {
            sigma: p.sigma,
            bias,
            rng,
            biases,
            errors: vec![[0.0; 2]; starts.len()],
            seen: starts.to_vec(),
            seen_before: starts.to_vec(),
            grid: empty.clone(),
        };
        noise.draw_errors();
        noise.see(starts);
        for p in &noise.seen {
            noise.grid.observe(*p, None, 0.0);
        }
        Some(noise)
    }

    /// A new fix: every bias one control interval on, fresh noise on top.
    fn fix(&mut self) {
        for b in &mut self.biases {
            *b = self.bias.next(*b, &mut self.rng);
        }
        self.draw_errors();
    }

    fn draw_errors(&mut self) {
        for (e, b) in self.errors.iter_mut().zip(&self.biases) {
            let n = normal_pair(&mut self.rng);
            *e = [b[0] + self.sigma * n[0], b[1] + self.sigma * n[1]];
        }
    }

    /// The positions seen now, of agents truly at `positions`.
    fn see(&mut self, positions: &[[f64; 2]]) {
        self.seen_before.copy_from_slice(&self.seen);
        for ((s, p), e) in self.seen.iter_mut().zip(positions).zip(&self.errors) {
            *s = [p[0] + e[0], p[1] + e[1]];
        }
    }

    /// After a physics step to `t`, with the agents truly at `positions`: their fixes
    /// (a new one when `new_fix`), and what the working ones sensed since the last step,
    /// as the fixes place it (swept between two steps of one fix).
    pub(crate) fn after_step(
        &mut self,
        positions: &[[f64; 2]],
        working: &[bool],
        t: f64,
        new_fix: bool,
    ) {
        if new_fix {
            self.fix();
        }
        self.see(positions);
        for ((p, q), &ok) in self.seen.iter().zip(&self.seen_before).zip(working) {
            // A new fix jumps: the footprint lies at it, not swept along the jump.
            if ok {
                self.grid.observe(*p, (!new_fix).then_some(*q), t);
            }
        }
    }

    /// Where the controllers see the agents, now and one physics step before.
    pub(crate) fn seen(&self) -> &[[f64; 2]] {
        &self.seen
    }

    pub(crate) fn seen_before(&self) -> &[[f64; 2]] {
        &self.seen_before
    }

    /// The coverage the team believes it has.
    pub(crate) fn grid(&self) -> &CoverageGrid {
        &self.grid
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixes_err_by_their_sigma_and_the_believed_coverage_lies_where_they_put_it() {
        let mut cfg = Config::default();
        cfg.sensing.position.sigma = 0.2;
        cfg.sensing.position.bias_sigma = 0.5;
        cfg.sensing.position.bias_tau = 30.0;
        let empty = CoverageGrid::new(&cfg);
        let truth = [[10.0, 10.0], [4.0, 15.0]];
        let mut noise = PositionNoise::new(&cfg, 9, &truth, &empty).unwrap();
        let (mut errors, mut biases) = (Vec::new(), Vec::new());
        for step in 1..=20_000 {
            noise.after_step(&truth, &[true, false], step as f64 / 60.0, step % 6 == 0);
            let s = noise.seen()[0];
            errors.push([s[0] - truth[0][0], s[1] - truth[0][1]]);
            biases.push(noise.biases[0][0]);
        }
        // Each axis errs by √(σ² + σ_b²) about 0, and the bias drifts slowly: consecutive
        // fixes' biases correlate as e^(−0.1 s / 30 s).
        let rms = (errors.iter().map(|e| e[0] * e[0]).sum::<f64>() / errors.len() as f64).sqrt();
        assert!((rms - (0.2f64.powi(2) + 0.5f64.powi(2)).sqrt()).abs() < 0.15, "{rms}");
        let fixes: Vec<f64> = biases.iter().step_by(6).copied().collect();
        let lagged: f64 = fixes.windows(2).map(|w| w[0] * w[1]).sum();
        let correlation = lagged / fixes.iter().map(|b| b * b).sum::<f64>();
        assert!(correlation > 0.98, "{correlation}");
        // The believed coverage: cells where the working agent's fixes fell, none where
        // the failed one's did; the true cell under it may lie outside them.
        let grid = noise.grid();
        let cell = |p: [f64; 2]| p[0] as usize * grid.cells_y + p[1] as usize;
        assert!(grid.visits()[cell(noise.seen()[0])] > 0);
        assert_eq!(grid.visits()[cell(noise.seen()[1])], 0);
    }
}
