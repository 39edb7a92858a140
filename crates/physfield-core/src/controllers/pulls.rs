//! The sharpened sum of an agent's pulls (`field.combine = "sharpened"`,
//! docs/model.md#how-agents-read-the-field): where the paper's force adds every
//! generator's gradient, and so balances to nothing between two attractors (where agents
//! chatter), this heads along Σ_g s_g·u_g over the attracting generators: u_g the unit
//! direction toward g (along its path's first leg with path distance), s_g = (p_g/p_max)^β,
//! p_g = |w_g|/(d_g² + 1) its pull. With β large the strongest pull alone leads.
//!
//! The end game (`field.endgame`): a generator whose square is at least that covered, but
//! not all of it, stops pulling; its uncovered cells pull instead, each at
//! `field.endgame_weight`, so the last slivers of a square draw an agent to them rather than
//! to its centre. A cell pulls from the straight line within a metre of the agent, and with
//! path distance from farther along its square's generator's path (its length plus the
//! cell's offset from the generator).

use crate::config::{Config, FieldDistance};
use crate::coverage::CoverageGrid;
use crate::field::Generators;
use crate::map::Map;
use crate::paths::{PathField, PathScratch};
use crate::sensing::MapBelief;

/// Nearer than this, metres, an end-game cell pulls along the straight line.
const STRAIGHT_WITHIN: f64 = 1.0;

/// `x` to the power `beta`: by repeated products for a whole `beta` up to 64 (the common
/// case, and many times cheaper), else `libm::pow`; either way the same bits on every
/// machine.
fn power(x: f64, beta: f64) -> f64 {
    if beta.fract() == 0.0 && (0.0..=64.0).contains(&beta) {
        let (mut result, mut base, mut n) = (1.0, x, beta as u32);
        while n > 0 {
            if n & 1 == 1 {
                result *= base;
            }
            base *= base;
            n >>= 1;
        }
        result
    } else {
        libm::pow(x, beta)
    }
}

/// What the sharpened sum reuses from call to call.
#[derive(Clone, Debug, Default)]
pub(super) struct Pulls {
    /// Per generator: the distance from the agent, and the unit direction toward it (NaN
    /// distance: not attracting, or no path reaches it).
    distance: Vec<f64>,
    toward: Vec<[f64; 2]>,
    /// The end game's cells: each cell's centre and its square's generator.
    cells: Vec<([f64; 2], usize)>,
    /// Whether each interior generator has given its pull to its cells.
    replaced: Vec<bool>,
    /// Each pull and its direction, of the agent last asked about.
    terms: Vec<(f64, [f64; 2])>,
}

impl Pulls {
    /// The end game's cells on `coverage` (the team's, or an agent's own belief): the
    /// uncovered cells of every square at least `field.endgame` covered, not all. On a
    /// sensed map, of the cells not known occupied.
    pub(super) fn find_endgame(
        &mut self,
        cfg: &Config,
        map: &Map,
        coverage: &CoverageGrid,
        belief: Option<&MapBelief>,
        interior: usize,
    ) {
        self.cells.clear();
        self.replaced.clear();
        self.replaced.resize(interior, false);
        let threshold = cfg.field.endgame;
        if threshold <= 0.0 {
            return;
        }
        let visits = coverage.visits();
        let open = |c: usize| belief.is_none_or(|b| !b.is_occupied(c));
        for i in 0..interior {
            let cells = map.inputs.own_cells.of(i);
            let (done, all) = cells
                .iter()
                .filter(|&&c| open(c))
                .fold((0usize, 0usize), |(d, a), &c| (d + usize::from(visits[c] > 0), a + 1));
            if all == 0 || done == all || (done as f64) < threshold * all as f64 {
                continue;
            }
            self.replaced[i] = true;
            for &c in cells.iter().filter(|&&c| open(c) && visits[c] == 0) {
                self.cells.push((coverage.centre_of(c), i));
            }
        }
    }

    /// The sharpened heading of an agent at `p` (zero where nothing attracts): the
    /// generators' pulls by `gens`' weights, on `paths` where the config measures along
    /// paths, and the end game's cells found last.
    pub(super) fn heading(
        &mut self,
        cfg: &Config,
        p: [f64; 2],
        gens: &Generators,
        paths: Option<&PathField>,
        scratch: &mut PathScratch,
    ) -> [f64; 2] {
        let f = &cfg.field;
        let n = gens.weights.len();
        self.distance.clear();
        self.distance.resize(n, f64::NAN);
        self.toward.clear();
        self.toward.resize(n, [0.0, 0.0]);
        let replaced = &self.replaced;
        let attracting =
            |j: usize| gens.weights[j] < 0.0 && !replaced.get(j).copied().unwrap_or(false);
        let path = f.distance == FieldDistance::Path;
        let (distance, toward) = (&mut self.distance, &mut self.toward);
        match paths {
            Some(paths) if path => {
                // The end game's squares need their generators' paths too.
                let wanted = |j: usize| attracting(j) || replaced.get(j).copied().unwrap_or(false);
                paths.each_leg(p, gens, scratch, wanted, |j, d, u| {
                    distance[j] = d;
                    toward[j] = u;
                });
            }
            _ => {
                for j in 0..n {
                    if attracting(j) || replaced.get(j).copied().unwrap_or(false) {
                        let (dx, dy) = (gens.xs[j] - p[0], gens.ys[j] - p[1]);
                        let d = (dx * dx + dy * dy).sqrt();
                        distance[j] = d;
                        toward[j] = if d > 0.0 { [dx / d, dy / d] } else { [0.0, 0.0] };
                    }
                }
            }
        }
        // Every pull and its direction, then each share: over the strongest, to the power β
        // (no overflow, however sharp).
        let pull = |w: f64, d: f64| w.abs() / (d * d + 1.0);
        let mut terms = std::mem::take(&mut self.terms);
        terms.clear();
        for j in (0..n).filter(|&j| attracting(j) && self.distance[j].is_finite()) {
            terms.push((pull(gens.weights[j], self.distance[j]), self.toward[j]));
        }
        for &(cell, owner) in &self.cells {
            let (dx, dy) = (cell[0] - p[0], cell[1] - p[1]);
            let straight = (dx * dx + dy * dy).sqrt();
            terms.push(
                if !path || straight < STRAIGHT_WITHIN || !self.distance[owner].is_finite() {
                    let u =
                        if straight > 0.0 { [dx / straight, dy / straight] } else { [0.0, 0.0] };
                    (pull(f.endgame_weight, straight), u)
                } else {
                    let offset = libm::hypot(cell[0] - gens.xs[owner], cell[1] - gens.ys[owner]);
                    (pull(f.endgame_weight, self.distance[owner] + offset), self.toward[owner])
                },
            );
        }
        let strongest = terms.iter().map(|t| t.0).fold(0.0, f64::max);
        let (mut h, mut total) = ([0.0, 0.0], 0.0);
        if strongest > 0.0 {
            for &(s, u) in &terms {
                let share = power(s / strongest, f.sharpness);
                h = [h[0] + share * u[0], h[1] + share * u[1]];
                total += share;
            }
        }
        self.terms = terms;
        // An average of unit directions: full length where they agree, shorter where not.
        if total > 0.0 {
            [h[0] / total, h[1] / total]
        } else {
            [0.0, 0.0]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::FieldCombine;

    /// Two interior generators at (5, 5) and (9, 5), weights `w`, no ring.
    fn two(w: [f64; 2]) -> (Config, Generators) {
        let mut cfg = Config::default();
        cfg.field.combine = FieldCombine::Sharpened;
        let gens =
            Generators { xs: vec![5.0, 9.0], ys: vec![5.0, 5.0], weights: w.to_vec(), interior: 2 };
        (cfg, gens)
    }

    fn heading(cfg: &Config, gens: &Generators, p: [f64; 2]) -> [f64; 2] {
        Pulls::default().heading(cfg, p, gens, None, &mut PathScratch::default())
    }

    #[test]
    fn between_two_equal_attractors_the_nearer_leads_where_their_forces_cancel() {
        let (cfg, gens) = two([-100.0, -100.0]);
        // Halfway the forces cancel exactly; a little nearer the first, the sharpened
        // heading points at it, nearly whole (its pull to the 4th outweighs the other's).
        let mut g = gens.clone();
        assert_eq!(g.force([7.0, 5.0], 1.0)[0], 0.0);
        let h = heading(&cfg, &g, [6.5, 5.0]);
        assert!(h[0] < -0.6 && h[1].abs() < 1e-12, "{h:?}");
        // Repelling and silent generators pull nobody: only the attractor at (9, 5) leads.
        g.weights = vec![100.0, -10.0];
        let h = heading(&cfg, &g, [6.5, 5.0]);
        assert!((h[0] - 1.0).abs() < 1e-12, "{h:?}");
        g.weights = vec![0.0, 0.0];
        assert_eq!(heading(&cfg, &g, [6.5, 5.0]), [0.0, 0.0]);
    }

    #[test]
    fn sharpness_zero_averages_the_directions_and_large_follows_the_strongest() {
        let (mut cfg, gens) = two([-100.0, -50.0]);
        cfg.field.sharpness = 0.0;
        assert_eq!(heading(&cfg, &gens, [7.0, 5.0]), [0.0, 0.0]); // one each way
        cfg.field.sharpness = 64.0;
        let h = heading(&cfg, &gens, [7.0, 5.0]);
        assert!((h[0] + 1.0).abs() < 1e-12, "{h:?}"); // the heavier, equally far
    }

    #[test]
    fn a_whole_power_is_the_same_as_pow_and_a_fraction_is_pow() {
        for x in [0.0, 0.3, 0.999, 1.0] {
            assert!((power(x, 4.0) - x.powi(4)).abs() <= 1e-15);
            assert_eq!(power(x, 2.5), libm::pow(x, 2.5));
        }
    }

    #[test]
    fn in_the_end_game_a_nearly_covered_square_pulls_from_its_last_cells() {
        // 0.5 m cells: generator (3.5, 4.5)'s square holds 4 cells; cover three.
        let mut cfg = Config::default();
        cfg.coverage.cell = 0.5;
        cfg.field.combine = FieldCombine::Sharpened;
        cfg.field.endgame = 0.7;
        let gens = Generators::layout(&cfg);
        let map = Map::new(&cfg, &gens, Vec::new());
        let mut grid = map.grid.clone();
        for c in [[3.25, 4.25], [3.75, 4.25], [3.25, 4.75]] {
            grid.observe(c, None, 0.0);
        }
        let mut field = gens.clone();
        field.weights.iter_mut().for_each(|w| *w = 0.0);
        let square = 3 * 20 + 4;
        field.weights[square] = -100.0;
        let mut pulls = Pulls::default();
        pulls.find_endgame(&cfg, &map, &grid, None, gens.interior);
        assert_eq!(pulls.cells, vec![([3.75, 4.75], square)]);
        // From below-left of the square the heading is to the uncovered cell, not the centre.
        let p = [2.0, 2.0];
        let h = pulls.heading(&cfg, p, &field, None, &mut PathScratch::default());
        let to_cell = [1.75 / 1.75f64.hypot(2.75), 2.75 / 1.75f64.hypot(2.75)];
        assert!((h[0] - to_cell[0]).abs() < 1e-12 && (h[1] - to_cell[1]).abs() < 1e-12, "{h:?}");
        // Covered less than the threshold, the square pulls from its generator as before.
        let mut grid = map.grid.clone();
        grid.observe([3.25, 4.25], None, 0.0);
        pulls.find_endgame(&cfg, &map, &grid, None, gens.interior);
        assert!(pulls.cells.is_empty());
    }
}
