//! Tiling changes no result: an episode run beside others in one Rapier world gives the
//! bits it gives alone, for every controller, tile size, position and thread count.

use physfield_core::episode::run_tile;
use physfield_core::{evaluate, policies, run_episode, Config, ControllerKind, Obstacle, Scenario};
use std::sync::Arc;

fn scenario(kind: ControllerKind) -> Arc<Scenario> {
    let mut cfg = Config::default();
    cfg.controller.kind = kind;
    cfg.episode.duration = 12.0;
    cfg.agents.failures = 1; // failures too: a disabled body must not disturb its neighbours
    cfg.agents.failure_window = [2.0, 10.0];
    // Targets for the searchers, and traffic for everyone: moving bodies turn too.
    if kind.info().needs_targets {
        cfg.targets.count = 3;
    }
    cfg.area.moving_obstacles = vec![physfield_core::config::MovingObstacle {
        waypoints: vec![[3.0, 17.0], [17.0, 17.0]],
        ..Default::default()
    }];
    // Arenas lie turned in the shared world: a box longer than wide and a disc show that
    // their contacts turn with them.
    cfg.area.obstacles = vec![
        Obstacle::Box { center: [6.0, 13.0], size: [5.0, 1.0] },
        Obstacle::Circle { center: [14.0, 7.0], radius: 1.5 },
    ];
    if kind == ControllerKind::Physfield {
        use physfield_core::config::PolicyInput::*;
        cfg.policy.inputs = vec![Covered, TimeSinceVisit, NearestDistance, UncoveredNearby, X];
    }
    Scenario::new(cfg).unwrap()
}

#[test]
fn every_episode_of_a_tile_equals_the_episode_alone() {
    for kind in ControllerKind::ALL {
        let scn = scenario(kind);
        let d = scn.config.genome_size();
        let genomes: Vec<f64> = (0..3 * d).map(|i| (i as f64 * 0.61).sin() * 2.0).collect();
        let pols = policies(&scn, &genomes, 3).unwrap();
        let jobs: Vec<_> = (0..9).map(|i| (pols[i % 3].as_ref(), 100 + i as u64)).collect();
        let alone: Vec<_> =
            jobs.iter().map(|&(p, s)| run_episode(&scn, p, s, true).unwrap()).collect();
        for k in [2, 4, 9] {
            for (c, chunk) in jobs.chunks(k).enumerate() {
                for (j, ep) in run_tile(&scn, chunk, true).into_iter().enumerate() {
                    // Debug text is exact for floats (shortest round trip) and, unlike ==,
                    // equates the NaN of a failed agent's trajectory with itself.
                    let (got, want) =
                        (format!("{:?}", ep.unwrap()), format!("{:?}", alone[c * k + j]));
                    assert!(got == want, "{kind:?}, tile {k}, {c}/{j}");
                }
            }
        }
    }
}

#[test]
fn evaluate_is_the_same_for_every_tile_size_and_thread_count() {
    let mut cfg = Config::default();
    cfg.episode.duration = 8.0;
    let scn = Scenario::new(cfg).unwrap();
    let genomes: Vec<f64> = (0..10 * 19).map(|i| (i as f64 * 0.29).cos()).collect();
    let pols = policies(&scn, &genomes, 10).unwrap();
    let seeds = [3u64, 4, 5, 6];
    let single: Vec<f64> = (0..40)
        .map(|i| run_episode(&scn, pols[i / 4].as_ref(), seeds[i % 4], false).unwrap().coverage_m2)
        .collect();
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for tile in [None, Some(1), Some(3), Some(16), Some(32)] {
            let got = pool.install(|| evaluate(&scn, &pols, &seeds, tile)).unwrap();
            assert_eq!(got, single, "{threads} threads, tile {tile:?}");
        }
    }
}
