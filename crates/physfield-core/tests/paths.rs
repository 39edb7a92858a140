//! Path distance (`field.distance = "path"`): the field sees walls, and keeps the house's
//! promises: a tiled episode is the lone episode, any thread count gives the same scores,
//! and local comms that reach everyone at once fly the global episode. On a sensed map it
//! goes round the walls the team has found.

use physfield_core::config::{
    CommsMode, ControllerKind, FieldDistance, PolicyInput::*, SensedObstacles,
};
use physfield_core::episode::run_tile;
use physfield_core::{evaluate, policies, run_episode, Config, EpisodeResult, Obstacle, Scenario};
use std::sync::Arc;

/// Three 10 m × 10 m rooms in a row, 0.2 m cells (the walls on cell centres, a cell thick),
/// 1.2 m doors at alternate ends: the way on zigzags. The agents start in the first room.
fn three_rooms(kind: ControllerKind, distance: FieldDistance) -> Config {
    let mut cfg = Config::default();
    cfg.area.width = 30.0;
    cfg.area.height = 10.0;
    let wall = |x: f64, y0: f64, y1: f64| Obstacle::Box {
        center: [x, (y0 + y1) / 2.0],
        size: [0.2, y1 - y0],
    };
    cfg.area.obstacles = vec![
        wall(10.1, 0.0, 7.0),
        wall(10.1, 8.2, 10.0),
        wall(20.1, 0.0, 1.8),
        wall(20.1, 3.0, 10.0),
    ];
    cfg.coverage.cell = 0.2;
    cfg.coverage.sensor_radius = 0.5;
    cfg.field.distance = distance;
    cfg.agents.start_positions =
        Some(vec![[2.0, 2.0], [4.0, 2.0], [6.0, 2.0], [2.0, 6.0], [4.0, 6.0]]);
    cfg.controller.kind = kind;
    let c = &mut cfg.controller.coverage_field;
    (c.covered_weight, c.scale_uncovered) = (0.0, true);
    cfg.agents.noise = 1.0;
    cfg.policy.inputs = vec![Covered, PathUncovered, PathNearestDistance, PreviousWeight];
    cfg
}

fn genome(scn: &Scenario, n: usize) -> Vec<f64> {
    (0..n * scn.config.genome_size()).map(|i| (i as f64 * 0.61).sin() * 2.0).collect()
}

/// What an episode flew, exactly (Debug prints floats exactly, NaN equal to itself).
fn flown(ep: &EpisodeResult) -> String {
    let rec = ep.recording.as_ref().unwrap();
    format!("{:?} {:?} {:?}", rec.trajectory, rec.coverage_curve, ep.visits)
}

#[test]
fn the_path_field_finds_the_door_the_straight_one_presses_against_the_wall() {
    let covered = |distance| {
        let mut cfg = three_rooms(ControllerKind::CoverageField, distance);
        cfg.episode.duration = 120.0;
        let scn = Scenario::new(cfg).unwrap();
        (0..4).map(|s| run_episode(&scn, None, s, false).unwrap().coverage_fraction).sum::<f64>()
            / 4.0
    };
    let (straight, path) = (covered(FieldDistance::Euclidean), covered(FieldDistance::Path));
    // Measured: 0.209 against 0.599.
    assert!(path > straight + 0.25, "path {path:.3} against straight {straight:.3}");
}

#[test]
fn on_a_sensed_map_the_path_field_goes_round_the_walls_it_has_found() {
    let covered = |distance, sensing| {
        let mut cfg = three_rooms(ControllerKind::CoverageField, distance);
        (cfg.episode.duration, cfg.sensing.obstacles) = (120.0, sensing);
        let scn = Scenario::new(cfg).unwrap();
        (0..4).map(|s| run_episode(&scn, None, s, false).unwrap().coverage_fraction).sum::<f64>()
            / 4.0
    };
    let sensed = SensedObstacles::Sensed;
    let straight = covered(FieldDistance::Euclidean, sensed);
    let path = covered(FieldDistance::Path, sensed);
    let known = covered(FieldDistance::Path, SensedObstacles::Known);
    // Measured: 0.209 straight and 0.592 by path, sensed; 0.597 by path, known.
    assert!(path > straight + 0.25, "path {path:.3} against straight {straight:.3}");
    assert!(path > known - 0.05, "sensed {path:.3} against known {known:.3}");
}

#[test]
fn tiles_and_threads_change_no_bit_in_path_mode() {
    for (kind, sensing) in [
        (ControllerKind::Physfield, SensedObstacles::Known),
        (ControllerKind::CoverageField, SensedObstacles::Known),
        (ControllerKind::Physfield, SensedObstacles::Sensed),
    ] {
        let mut cfg = three_rooms(kind, FieldDistance::Path);
        cfg.sensing.obstacles = sensing;
        cfg.episode.duration = 10.0;
        cfg.agents.start_positions = None;
        cfg.agents.failures = 1;
        cfg.agents.failure_window = [2.0, 8.0];
        // A map per seed: each episode builds its own path field.
        cfg.area.random_obstacles = Some(physfield_core::config::RandomObstacles {
            count: [1, 2],
            size: [1.0, 2.0],
            ..Default::default()
        });
        let scn = Scenario::new(cfg).unwrap();
        let pols = policies(&scn, &genome(&scn, 2), 2).unwrap();
        let jobs: Vec<_> = (0..4).map(|i| (pols[i % 2].as_ref(), 50 + i as u64)).collect();
        let alone: Vec<String> =
            jobs.iter().map(|&(p, s)| flown(&run_episode(&scn, p, s, true).unwrap())).collect();
        for k in [2, 4] {
            for (c, chunk) in jobs.chunks(k).enumerate() {
                for (j, ep) in run_tile(&scn, chunk, true).into_iter().enumerate() {
                    assert!(flown(&ep.unwrap()) == alone[c * k + j], "{kind:?}, tile {k}");
                }
            }
        }
        let scores = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| evaluate(&scn, &pols, &[7, 8, 9], None)).unwrap()
        };
        assert_eq!(scores(1), scores(2), "{kind:?}");
    }
}

#[test]
fn local_comms_that_reach_everyone_at_once_fly_the_global_path_episode() {
    for kind in [ControllerKind::Physfield, ControllerKind::CoverageField] {
        let mut cfg = three_rooms(kind, FieldDistance::Path);
        cfg.episode.duration = 12.0;
        let global = Scenario::new(cfg.clone()).unwrap();
        cfg.comms.mode = CommsMode::Local;
        cfg.comms.range = 1.0e6;
        cfg.comms.loss = 0.0;
        cfg.comms.interval = cfg.episode.control_interval;
        cfg.comms.failure_timeout = 1.0;
        let local = Scenario::new(cfg).unwrap();
        let run = |scn: &Arc<Scenario>| {
            let policy = scn.policy(&genome(scn, 1)).unwrap();
            flown(&run_episode(scn, Some(&policy), 3, true).unwrap())
        };
        assert!(run(&local) == run(&global), "{kind:?}");
    }
}
