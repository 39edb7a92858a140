//! Many independent episodes in parallel: the (policy, seed) grid is cut into tiles of
//! episodes that share one Rapier world, one rayon task per tile, results in input order.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

use rayon::prelude::*;

use crate::agents::MAX_ARENAS;
use crate::episode::{run_tile, Scenario};
use crate::error::Result;
use crate::policy::Policy;

/// Most episodes per tile chosen automatically: all a world holds. Per episode, larger
/// tiles cost less (criterion `tiles`, one thread: 15.5, 9.4, 8.2, 7.4 and 7.3 ms at 1, 4,
/// 8, 16 and 32).
pub const AUTO_TILE_MAX: usize = MAX_ARENAS;

/// Episodes per tile for `jobs` episodes: one tile per thread, as large as a world holds,
/// and all of equal size (100 episodes on 2 threads are 4 tiles of 25, not 32 + 32 + 32 +
/// 4). Tiles of one config take the same time, so one per thread balances; two per thread
/// would halve them, and small tiles cost a fifth more per episode.
pub fn auto_tile(jobs: usize) -> usize {
    let threads = rayon::current_num_threads().max(1);
    let tiles = threads.max(jobs.div_ceil(AUTO_TILE_MAX));
    jobs.div_ceil(tiles).clamp(1, AUTO_TILE_MAX)
}

/// Coverage (m²) of every policy on every seed, row-major: `out[p * seeds.len() + e]`.
/// `None` stands for the static field. Each episode draws only from its own seed and its
/// arena never touches another's, so the output is the same whatever the number of threads
/// or the tile size (`tile`: episodes per world, 1 to 32; `None` chooses).
pub fn evaluate(
    scn: &Arc<Scenario>,
    policies: &[Option<Policy>],
    seeds: &[u64],
    tile: Option<usize>,
) -> Result<Vec<f64>> {
    evaluate_watched(scn, policies, seeds, tile, &Progress::default())
}

/// What a caller on another thread can see of a running [`evaluate_watched`]: how many
/// episodes have finished, and a flag that skips the tiles not yet started.
#[derive(Debug, Default)]
pub struct Progress {
    pub done: AtomicUsize,
    pub cancel: AtomicBool,
}

/// What an evaluation scores each episode by (evolution's fitness; higher is better).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Score {
    /// The area covered, m² (the paper's).
    #[default]
    Coverage,
    /// The area covered, averaged over the episode (sampled every second), m²: among teams
    /// that cover everything, the sooner scores more.
    CoverageMean,
    /// Minus the mean idleness, seconds: a patrol that leaves no place unseen for long.
    Idleness,
    /// Minus the worst idleness, seconds: a patrol judged by the place it neglects most.
    IdlenessWorst,
    /// Minus the mean time to detection, seconds (a target never found counts the
    /// episode's end plus `targets.miss_penalty`): a search that finds targets fast.
    Detection,
}

impl Score {
    /// The score named `name` (`"coverage"`, `"coverage_mean"`, `"idleness"`,
    /// `"idleness_worst"` or `"detection"`).
    pub fn named(name: &str) -> Result<Self> {
        match name {
            "coverage" => Ok(Score::Coverage),
            "coverage_mean" => Ok(Score::CoverageMean),
            "idleness" => Ok(Score::Idleness),
            "idleness_worst" => Ok(Score::IdlenessWorst),
            "detection" => Ok(Score::Detection),
            other => Err(crate::Error::input(
                "fitness",
                format!(
                    "must be \"coverage\", \"coverage_mean\", \"idleness\", \"idleness_worst\" \
                     or \"detection\", got {other:?}"
                ),
            )),
        }
    }

    fn of(self, ep: &crate::EpisodeResult) -> f64 {
        match self {
            Score::Coverage => ep.coverage_m2,
            Score::CoverageMean => ep.coverage_mean,
            Score::Idleness => -ep.idleness_mean,
            Score::IdlenessWorst => -ep.idleness_worst,
            Score::Detection => -ep.detection_cost,
        }
    }
}

/// [`evaluate`], counting finished episodes into `progress.done` (a whole tile at a time).
/// Once `progress.cancel` is set, tiles not yet started are skipped and their entries are
/// NaN: the caller is about to discard the result.
pub fn evaluate_watched(
    scn: &Arc<Scenario>,
    policies: &[Option<Policy>],
    seeds: &[u64],
    tile: Option<usize>,
    progress: &Progress,
) -> Result<Vec<f64>> {
    evaluate_scored(scn, policies, seeds, tile, progress, Score::Coverage)
}

/// [`evaluate_watched`], each episode scored by `score`.
pub fn evaluate_scored(
    scn: &Arc<Scenario>,
    policies: &[Option<Policy>],
    seeds: &[u64],
    tile: Option<usize>,
    progress: &Progress,
    score: Score,
) -> Result<Vec<f64>> {
    let e = seeds.len();
    let jobs: Vec<(Option<&Policy>, u64)> =
        (0..policies.len() * e).map(|i| (policies[i / e].as_ref(), seeds[i % e])).collect();
    let k = tile.unwrap_or_else(|| auto_tile(jobs.len())).clamp(1, MAX_ARENAS);
    let tiles: Vec<Vec<Result<f64>>> = jobs
        .par_chunks(k)
        .map(|chunk| {
            if progress.cancel.load(Ordering::Relaxed) {
                return vec![Ok(f64::NAN); chunk.len()];
            }
            let scores: Vec<Result<f64>> = run_tile(scn, chunk, false)
                .into_iter()
                .map(|r| r.map(|ep| score.of(&ep)))
                .collect();
            progress.done.fetch_add(chunk.len(), Ordering::Relaxed);
            scores
        })
        .collect();
    tiles.into_iter().flatten().collect()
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
    use crate::episode::run_episode;

    #[test]
    fn evaluate_equals_single_episodes_in_order() {
        let mut cfg = Config::default();
        cfg.episode.duration = 5.0;
        let scn = Scenario::new(cfg).unwrap();
        let genomes: Vec<f64> = (0..38).map(|i| (i as f64 * 0.3).cos()).collect();
        let pols = policies(&scn, &genomes, 2).unwrap();
        let seeds = [4, 9, 11];
        let out = evaluate(&scn, &pols, &seeds, None).unwrap();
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
        let a = one.install(|| evaluate(&scn, &pols, &seeds, None)).unwrap();
        let b = two.install(|| evaluate(&scn, &pols, &seeds, None)).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn progress_counts_every_episode_and_cancel_skips_tiles() {
        let mut cfg = Config::default();
        cfg.episode.duration = 2.0;
        let scn = Scenario::new(cfg).unwrap();
        let pols = vec![None; 2];
        let seeds: Vec<u64> = (0..5).collect();
        let progress = Progress::default();
        let out = evaluate_watched(&scn, &pols, &seeds, Some(3), &progress).unwrap();
        assert_eq!(progress.done.load(Ordering::Relaxed), 10);
        assert_eq!(out, evaluate(&scn, &pols, &seeds, Some(3)).unwrap());
        let cancelled = Progress::default();
        cancelled.cancel.store(true, Ordering::Relaxed);
        let out = evaluate_watched(&scn, &pols, &seeds, Some(3), &cancelled).unwrap();
        assert!(out.iter().all(|v| v.is_nan()));
        assert_eq!(cancelled.done.load(Ordering::Relaxed), 0);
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
