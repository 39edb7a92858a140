//! Obstacles found in flight (`sensing.obstacles = "sensed"`): the team learns the map by
//! line of sight, reactive controllers steer by what is known, the RL obstacle channel
//! shows the belief, and bad sensing is refused by name.

use physfield_core::config::{
    CommsMode, ControllerKind, Obstacle, RandomObstacles, SensedObstacles,
};
use physfield_core::controllers::Steered;
use physfield_core::stepping::{AgentView, Episodes};
use physfield_core::{run_episode, Config, Scenario};

fn maps(kind: ControllerKind, sensed: bool) -> Config {
    let mut cfg = Config::default();
    cfg.controller.kind = kind;
    cfg.area.random_obstacles = Some(RandomObstacles::default());
    cfg.episode.duration = 60.0;
    if sensed {
        cfg.sensing.obstacles = SensedObstacles::Sensed;
    }
    cfg
}

#[test]
fn the_team_learns_the_map_as_it_flies() {
    let scn = Scenario::new(maps(ControllerKind::CorrelatedWalk, true)).unwrap();
    let ep = run_episode(&scn, None, 4, true).unwrap();
    let curve = ep.recording.unwrap().known_curve;
    assert!(curve[0] > 0.05 && curve[0] < 0.4, "only around the starts at first: {}", curve[0]);
    assert!(curve.windows(2).all(|w| w[1] >= w[0]), "knowledge is never lost");
    assert_eq!(*curve.last().unwrap(), ep.known_fraction);
    assert!(ep.known_fraction > 0.9, "{}", ep.known_fraction);
    // Known obstacles: everything known from the start.
    let known = run_episode(
        &Scenario::new(maps(ControllerKind::CorrelatedWalk, false)).unwrap(),
        None,
        4,
        true,
    )
    .unwrap();
    assert!(known.recording.unwrap().known_curve.iter().all(|&k| k == 1.0));
}

#[test]
fn a_walker_that_cannot_see_an_obstacle_bumps_into_it() {
    let contacts = |sensed: bool| -> u32 {
        let scn = Scenario::new(maps(ControllerKind::CorrelatedWalk, sensed)).unwrap();
        (0..8)
            .map(|seed| run_episode(&scn, None, seed, false).unwrap().contacts.agent_obstacle)
            .sum()
    };
    let (known, sensed) = (contacts(false), contacts(true));
    assert_eq!(known, 0, "a walker turns before an obstacle it knows");
    assert!(sensed > 0, "it meets the ones it has not seen yet");
}

#[test]
fn the_rl_obstacle_channel_shows_what_is_known_not_the_truth() {
    let mut cfg = maps(ControllerKind::Physfield, true);
    cfg.area.random_obstacles = None;
    cfg.area.obstacles = vec![
        Obstacle::Box { center: [5.0, 5.0], size: [2.0, 2.0] },
        Obstacle::Box { center: [16.0, 16.0], size: [2.0, 2.0] },
    ];
    cfg.agents.start_positions =
        Some(vec![[2.5, 2.5], [2.5, 4.5], [3.5, 2.5], [2.0, 7.5], [7.5, 2.0]]);
    let scn = Scenario::new(cfg).unwrap();
    let view = AgentView { patch: 3, neighbours: 1 };
    let eps = Episodes::new(scn, Steered::Field, view, &[1], None).unwrap();
    let obstacles = &eps.field_observation()[3 * 400..4 * 400];
    let cell = |x: usize, y: usize| x * 20 + y;
    assert_eq!(obstacles[cell(4, 4)], 1.0, "the box beside the team is seen");
    assert_eq!(obstacles[cell(16, 16)], 0.0, "the far one is not known yet: shown free");
}

#[test]
fn a_zero_range_knows_only_the_cells_agents_stand_in() {
    let mut cfg = maps(ControllerKind::CorrelatedWalk, true);
    (cfg.sensing.range, cfg.episode.duration) = (0.0, 0.1);
    let ep = run_episode(&Scenario::new(cfg).unwrap(), None, 2, false).unwrap();
    assert!(ep.known_fraction <= 10.0 / 400.0, "{}", ep.known_fraction);
}

#[test]
fn bad_sensing_is_refused_by_name() {
    let refused = |change: fn(&mut Config)| {
        let mut cfg = maps(ControllerKind::CorrelatedWalk, true);
        change(&mut cfg);
        cfg.validate().unwrap_err().to_string()
    };
    let err = refused(|c| c.sensing.range = -1.0);
    assert!(err.starts_with("config sensing.range: must be in [0, 10000], got -1"), "{err}");
    let err = refused(|c| c.sensing.range = f64::NAN);
    assert!(err.starts_with("config sensing.range:"), "{err}");
    let err =
        Config::from_json(r#"{"sensing": {"obstacles": "guessed"}}"#).unwrap_err().to_string();
    assert!(err.starts_with("config sensing.obstacles:") && err.contains("sensed"), "{err}");
}

#[test]
fn frontier_searches_an_unknown_map_and_replans_round_what_it_finds() {
    let run = |sensed: bool| {
        let scn = Scenario::new(maps(ControllerKind::Frontier, sensed)).unwrap();
        (0..6).map(|seed| run_episode(&scn, None, seed, false).unwrap()).collect::<Vec<_>>()
    };
    let (known, sensed) = (run(false), run(true));
    let mean = |eps: &[physfield_core::EpisodeResult]| {
        eps.iter().map(|e| e.coverage_fraction).sum::<f64>() / eps.len() as f64
    };
    assert!(known.iter().all(|e| e.controller.replans == 0), "a known map needs no replan");
    assert!(sensed.iter().map(|e| e.controller.replans).sum::<u32>() > 0);
    assert!(mean(&sensed) > mean(&known) - 0.05, "{} {}", mean(&sensed), mean(&known));
    assert!(mean(&sensed) > 0.7, "{}", mean(&sensed));
}

#[test]
fn the_lawnmower_replans_round_what_it_finds_and_still_covers_the_map() {
    let run = |sensed: bool| {
        let mut cfg = maps(ControllerKind::Lawnmower, sensed);
        cfg.episode.duration = 120.0;
        let scn = Scenario::new(cfg).unwrap();
        (0..8).map(|seed| run_episode(&scn, None, seed, false).unwrap()).collect::<Vec<_>>()
    };
    let (known, sensed) = (run(false), run(true));
    let mean = |eps: &[physfield_core::EpisodeResult]| {
        eps.iter().map(|e| e.coverage_fraction).sum::<f64>() / eps.len() as f64
    };
    assert!(known.iter().all(|e| e.controller.replans == 0), "a known map needs no replan");
    assert!(sensed.iter().map(|e| e.controller.replans).sum::<u32>() > 0);
    assert!(mean(&sensed) > mean(&known) - 0.03, "{} {}", mean(&sensed), mean(&known));
}

#[test]
fn a_lawnmower_that_bumps_into_what_it_cannot_see_sweeps_on_beyond_it() {
    // A thin wall across the first two columns, between two rows of cell centres: no cell
    // centre lies in it, so it is never seen as occupied, but the first lanes run into it.
    let mut cfg = Config::default();
    cfg.controller.kind = ControllerKind::Lawnmower;
    cfg.sensing.obstacles = SensedObstacles::Sensed;
    (cfg.area.width, cfg.area.height, cfg.agents.count) = (3.0, 12.0, 1);
    cfg.agents.start_positions = Some(vec![[0.5, 0.5]]);
    cfg.area.obstacles = vec![Obstacle::Box { center: [0.95, 6.0], size: [1.9, 0.4] }];
    cfg.episode.duration = 60.0;
    let ep = run_episode(&Scenario::new(cfg).unwrap(), None, 1, false).unwrap();
    assert!(ep.contacts.agent_obstacle > 0, "it touched the bar");
    assert!(ep.controller.replans > 0, "and replanned round it");
    let column: Vec<u32> = ep.visits[..12].to_vec();
    assert!(column[8..].iter().all(|&v| v > 0), "the lane beyond is swept: {column:?}");
    assert!(ep.coverage_fraction > 0.95, "{}", ep.coverage_fraction);
}

#[test]
fn on_a_sensed_map_the_lawnmowers_survivors_take_over_a_failed_agents_lanes() {
    // With global comms a failure is seen; with local comms (5 m radios losing 20% of
    // messages) each survivor infers it from a teammate's silence.
    for local in [false, true] {
        let run = |replan: bool| {
            let mut cfg = maps(ControllerKind::Lawnmower, true);
            (cfg.episode.duration, cfg.agents.failures) = (120.0, 2);
            cfg.controller.lawnmower.replan = replan;
            if local {
                cfg.comms.mode = CommsMode::Local;
            }
            let scn = Scenario::new(cfg).unwrap();
            (0..6)
                .map(|seed| run_episode(&scn, None, seed, false).unwrap().coverage_fraction)
                .sum::<f64>()
                / 6.0
        };
        // (Inferred, a failure is taken over later, after the timeout, and from where the
        // teammate was last heard of: the known-map lawnmower gains about 4.6 points so.)
        let gain = if local { 0.03 } else { 0.05 };
        let (kept, replanned) = (run(false), run(true));
        assert!(replanned > kept + gain, "local {local}: {replanned} against {kept}");
    }
}

#[test]
fn a_repeating_lawnmower_on_a_sensed_map_sweeps_again() {
    let mut cfg = maps(ControllerKind::Lawnmower, true);
    (cfg.episode.duration, cfg.controller.lawnmower.repeat) = (240.0, true);
    let ep = run_episode(&Scenario::new(cfg).unwrap(), None, 3, false).unwrap();
    let coverable: Vec<u32> =
        ep.visits.iter().zip(&ep.coverable).filter(|(_, &c)| c).map(|(&v, _)| v).collect();
    let twice = coverable.iter().filter(|&&v| v >= 2).count() as f64 / coverable.len() as f64;
    assert!(twice > 0.8, "{twice}");
}

/// `cfg` with local comms that reach everyone at every control interval, losing nothing.
fn told_everything_at_once(mut cfg: Config) -> Config {
    cfg.comms.mode = CommsMode::Local;
    cfg.comms.range = 1.0e6;
    cfg.comms.loss = 0.0;
    cfg.comms.interval = cfg.episode.control_interval;
    cfg.comms.failure_timeout = 1.0;
    cfg
}

/// What an episode flew, exactly (Debug prints floats exactly, NaN equal to itself).
fn flown(scn: &std::sync::Arc<Scenario>, seed: u64) -> String {
    let policy = scn.policy(&vec![0.3; scn.config.genome_size()]).unwrap();
    let policy = (scn.config.controller.kind == ControllerKind::Physfield).then_some(&policy);
    let ep = run_episode(scn, policy, seed, true).unwrap();
    let rec = ep.recording.unwrap();
    format!("{:?} {:?} {:?}", rec.trajectory, rec.known_curve, ep.visits)
}

#[test]
fn local_comms_that_reach_everyone_at_once_fly_the_global_sensed_episode() {
    // (Not `frontier`: with local comms a claim is heard an exchange late, known map or not.)
    for kind in [
        ControllerKind::Physfield,
        ControllerKind::CoverageField,
        ControllerKind::CorrelatedWalk,
        ControllerKind::Stico,
        ControllerKind::Lawnmower,
    ] {
        let mut cfg = maps(kind, true);
        cfg.episode.duration = 12.0;
        if kind == ControllerKind::Physfield {
            use physfield_core::config::PolicyInput::*;
            cfg.policy.inputs = vec![Covered, ObstacleDistance, Coverable, UncoveredNearby, Known];
        }
        if kind == ControllerKind::CoverageField {
            // The walls and obstacles as paths see them, on the belief.
            cfg.field.distance = physfield_core::config::FieldDistance::Path;
        }
        let global = Scenario::new(cfg.clone()).unwrap();
        let local = Scenario::new(told_everything_at_once(cfg)).unwrap();
        assert!(flown(&local, 3) == flown(&global, 3), "{kind:?}");
    }
}

#[test]
fn with_local_comms_each_agent_acts_on_the_map_it_has_seen_or_been_told() {
    let mut cfg = maps(ControllerKind::Frontier, true);
    cfg.comms.mode = CommsMode::Local;
    cfg.comms.range = 2.0;
    let sensed = Scenario::new(cfg.clone()).unwrap();
    cfg.sensing.obstacles = SensedObstacles::Known;
    let known = Scenario::new(cfg).unwrap();
    let (mut map_bytes, mut covered) = (0i64, [0.0f64; 2]);
    for seed in 0..4 {
        let s = run_episode(&sensed, None, seed, false).unwrap();
        let k = run_episode(&known, None, seed, false).unwrap();
        // A message carries two bits per cell of the map (400 cells) besides the rest.
        assert!(s.comms.bytes >= 100 * s.comms.messages, "{:?}", s.comms);
        map_bytes += s.comms.bytes as i64 - k.comms.bytes as i64;
        covered[0] += s.coverage_fraction / 4.0;
        covered[1] += k.coverage_fraction / 4.0;
    }
    assert!(map_bytes > 0, "the map beliefs' bytes are counted");
    // Measured: 0.557 sensed against 0.500 known.
    assert!(covered[0] > covered[1] - 0.05, "{covered:?}");
}
