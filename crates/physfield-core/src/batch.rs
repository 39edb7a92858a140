//! Many independent episodes in parallel: one rayon task per episode, results in input order.

use rayon::prelude::*;

use crate::episode::{run_episode, Scenario};
use crate::error::Result;
use crate::policy::Policy;

/// Coverage (m²) of every policy on every seed, row-major: `out[p * seeds.len() + e]`.
/// `None` stands for the static field. Each episode draws only from its own seed, so the
/// output is the same whatever the number of threads.
pub fn evaluate(scn: &Scenario, policies: &[Option<Policy>], seeds: &[u64]) -> Result<Vec<f64>> {
    let e = seeds.len();
    (0..policies.len() * e)
        .into_par_iter()
        .map(|i| {
            run_episode(scn, policies[i / e].as_ref(), seeds[i % e], false).map(|r| r.coverage_m2)
        })
        .collect()
}

/// Builds the policies of a row-major `population × genome_size` array of genes.
pub fn policies(scn: &Scenario, genomes: &[f64], population: usize) -> Result<Vec<Option<Policy>>> {
    let d = scn.config.genome_size();
    if genomes.len() != population * d {
        return Err(crate::Error::input(
            "genomes",
            format!(
                "has {} genes, {population} genomes of {d} need {}",
                genomes.len(),
                population * d
            ),
        ));
    }
    (0..population)
        .map(|p| {
            scn.policy(&genomes[p * d..(p + 1) * d]).map(Some).map_err(|e| match e {
                crate::Error::Input { message, .. } => {
                    crate::Error::input(format!("genomes[{p}]"), message)
                }
                other => other,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Config;

    #[test]
    fn evaluate_equals_single_episodes_in_order() {
        let mut cfg = Config::default();
        cfg.episode.duration = 5.0;
        let scn = Scenario::new(cfg).unwrap();
        let genomes: Vec<f64> = (0..38).map(|i| (i as f64 * 0.3).cos()).collect();
        let pols = policies(&scn, &genomes, 2).unwrap();
        let seeds = [4, 9, 11];
        let out = evaluate(&scn, &pols, &seeds).unwrap();
        for p in 0..2 {
            for (e, &seed) in seeds.iter().enumerate() {
                let one = run_episode(&scn, pols[p].as_ref(), seed, true).unwrap();
                assert_eq!(out[p * 3 + e].to_bits(), one.coverage_m2.to_bits());
            }
        }
    }

    #[test]
    fn thread_count_does_not_change_results() {
        let mut cfg = Config::default();
        cfg.episode.duration = 5.0;
        let scn = Scenario::new(cfg).unwrap();
        let pols = vec![None; 3];
        let seeds: Vec<u64> = (0..4).collect();
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let a = one.install(|| evaluate(&scn, &pols, &seeds)).unwrap();
        let b = two.install(|| evaluate(&scn, &pols, &seeds)).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn bad_genome_is_named_by_index() {
        let scn = Scenario::new(Config::default()).unwrap();
        let mut genomes = vec![0.0; 38];
        genomes[25] = f64::INFINITY;
        let err = policies(&scn, &genomes, 2).unwrap_err().to_string();
        assert!(err.starts_with("genomes[1]"), "{err}");
    }
}
