//! The paper's controller: agents follow the global potential field, which the policy
//! reshapes every `field_update_interval` (never, without a policy: the static field).

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{add, clip, coulomb, scale, uniform_noise, Controller};
use crate::episode::{stream, Scenario, STREAM_WEIGHTS};
use crate::field::{Generators, WEIGHT_LIMIT};
use crate::policy::Policy;

pub struct FieldController<'a> {
    scn: &'a Scenario,
    policy: Option<&'a Policy>,
    generators: Generators,
    scratch: Vec<f64>,
}

/// Euclidean distance; plain sqrt, since hypot's overflow care costs 4× here for nothing.
#[inline]
fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    (dx * dx + dy * dy).sqrt()
}

impl<'a> FieldController<'a> {
    /// Interior weights drawn uniformly in [−100, 100] from the seed's weight stream.
    pub fn new(scn: &'a Scenario, policy: Option<&'a Policy>, seed: u64) -> Self {
        let mut generators = scn.generators.clone();
        let mut rng = stream(seed, STREAM_WEIGHTS);
        for w in generators.interior_weights_mut() {
            *w = rng.random_range(-WEIGHT_LIMIT..=WEIGHT_LIMIT);
        }
        let scratch = policy.map(Policy::scratch).unwrap_or_default();
        Self { scn, policy, generators, scratch }
    }

    /// Every interior generator gets its new weight from the network (SPEC "Policy").
    fn update_field(&mut self, policy: &Policy, positions: &[[f64; 2]]) {
        let cfg = &self.scn.config;
        let diagonal = cfg.area.width.hypot(cfg.area.height);
        let n = positions.len() as f64;
        let g = &mut self.generators;
        for i in 0..g.interior {
            let at = [g.xs[i], g.ys[i]];
            let total: f64 = positions.iter().map(|p| distance(*p, at)).sum();
            let inputs = [
                total / n / diagonal,
                g.weights[i] / WEIGHT_LIMIT,
                at[0] / cfg.area.width,
                at[1] / cfg.area.height,
            ];
            g.weights[i] = policy.new_weight(&inputs, &mut self.scratch);
        }
    }
}

impl Controller for FieldController<'_> {
    fn before_step(&mut self, step: usize, _t: f64, positions: &[[f64; 2]]) -> bool {
        match self.policy {
            Some(policy) if step % self.scn.steps_per_update == 0 => {
                self.update_field(policy, positions);
                true
            }
            _ => false,
        }
    }

    /// v_cmd = scale·F(p) + Coulomb repulsion + zero-mean noise, clipped to max_speed.
    fn command(
        &mut self,
        _t: f64,
        positions: &[[f64; 2]],
        commands: &mut [[f64; 2]],
        noise: &mut ChaCha8Rng,
    ) {
        let cfg = &self.scn.config;
        let a = &cfg.agents;
        for (i, p) in positions.iter().enumerate() {
            let f = self.generators.force(*p, cfg.field.k);
            let mut v = add(
                scale(f, a.velocity_scale),
                coulomb(positions, i, a.repulsion_radius, a.repulsion_gain),
            );
            v = add(v, uniform_noise(noise, a.noise));
            commands[i] = clip(v, a.max_speed);
        }
    }

    fn field_weights(&self) -> Option<&[f64]> {
        Some(self.generators.interior_weights())
    }
}
