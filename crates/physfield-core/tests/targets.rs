//! Targets (`[targets]`): detection, the belief-driven controllers, `episode.stop =
//! "all_found"`, the detection score, and bad input.

use physfield_core::config::{ControllerKind, EpisodeStop, PolicyInput, TargetMotion, TargetPrior};
use physfield_core::stepping::{AgentView, Episodes};
use physfield_core::{run_episode, Config, Scenario, Score};

fn with_targets(kind: ControllerKind, duration: f64) -> Config {
    let mut cfg = Config::default();
    cfg.controller.kind = kind;
    cfg.episode.duration = duration;
    cfg.targets.count = 4;
    cfg.targets.motion = TargetMotion::RandomWalk;
    cfg
}

#[test]
fn targets_are_found_the_same_way_for_the_same_seed() {
    let scn = Scenario::new(with_targets(ControllerKind::CorrelatedWalk, 90.0)).unwrap();
    let a = run_episode(&scn, None, 3, false).unwrap();
    let b = run_episode(&scn, None, 3, false).unwrap();
    assert_eq!(a.detection_times.len(), 4);
    let bits = |v: &[f64]| v.iter().map(|t| t.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.detection_times), bits(&b.detection_times));
    let found: Vec<f64> = a.detection_times.iter().copied().filter(|t| !t.is_nan()).collect();
    assert!(!found.is_empty(), "a walker finds some of 4 targets in 90 s");
    assert!(found.iter().all(|&t| t > 0.0 && t <= 90.0));
    // The detection cost is the mean time, an unfound target counting 90 s + the penalty.
    let cost: f64 = a.detection_times.iter().map(|t| if t.is_nan() { 150.0 } else { *t }).sum();
    assert!((a.detection_cost - cost / 4.0).abs() < 1e-9);
}

#[test]
fn no_targets_no_detections() {
    let mut cfg = Config::default();
    cfg.episode.duration = 5.0;
    let scn = Scenario::new(cfg).unwrap();
    let ep = run_episode(&scn, None, 1, false).unwrap();
    assert!(ep.detection_times.is_empty());
    assert_eq!((ep.detection_cost, ep.ended_at), (0.0, 5.0));
}

#[test]
fn an_episode_can_stop_once_every_target_is_found() {
    let mut cfg = with_targets(ControllerKind::Lawnmower, 600.0);
    (cfg.targets.motion, cfg.targets.detect_probability) = (TargetMotion::Static, 1.0);
    cfg.episode.stop = EpisodeStop::AllFound;
    let scn = Scenario::new(cfg).unwrap();
    let ep = run_episode(&scn, None, 2, true).unwrap();
    let last = ep.detection_times.iter().copied().fold(0.0, f64::max);
    assert!(ep.detection_times.iter().all(|t| !t.is_nan()), "a sure sensor's sweep finds all");
    assert_eq!(ep.ended_at, last);
    assert!(ep.ended_at < 300.0);
    let rec = ep.recording.unwrap();
    assert_eq!(*rec.times.last().unwrap(), last, "the recording ends with the episode");
}

#[test]
fn greedy_search_heads_for_where_the_prior_puts_the_targets() {
    let mut cfg = with_targets(ControllerKind::GreedySearch, 20.0);
    cfg.targets.motion = TargetMotion::Static;
    (cfg.targets.prior, cfg.targets.center, cfg.targets.sigma) =
        (TargetPrior::Gaussian, [16.0, 16.0], 1.5);
    cfg.agents.start_positions =
        Some(vec![[2.0, 2.0], [3.0, 2.0], [2.0, 3.0], [3.0, 3.0], [4.0, 2.0]]);
    let scn = Scenario::new(cfg.clone()).unwrap();
    let ep = run_episode(&scn, None, 5, true).unwrap();
    let rec = ep.recording.unwrap();
    let at = |k: usize| &rec.trajectory[k * 10..(k + 1) * 10];
    let mean_distance =
        |p: &[f64]| p.chunks(2).map(|q| (q[0] - 16.0).hypot(q[1] - 16.0)).sum::<f64>() / 5.0;
    let t = rec.times.iter().position(|&t| t >= 14.0).unwrap();
    assert!(mean_distance(at(t)) < 6.5, "{}", mean_distance(at(t)));
    // The coverage frontier has no such pull: it sweeps from where it starts.
    cfg.controller.kind = ControllerKind::Frontier;
    let ep = run_episode(&Scenario::new(cfg).unwrap(), None, 5, true).unwrap();
    let rec = ep.recording.unwrap();
    let frontier = mean_distance(&rec.trajectory[t * 10..(t + 1) * 10]);
    assert!(frontier > 9.0, "{frontier}");
}

#[test]
fn the_probability_field_pulls_to_the_most_probable_square() {
    let mut cfg = with_targets(ControllerKind::ProbabilityField, 2.5);
    (cfg.targets.prior, cfg.targets.center, cfg.targets.sigma) =
        (TargetPrior::Gaussian, [5.0, 15.0], 2.0);
    let scn = Scenario::new(cfg).unwrap();
    let rec = run_episode(&scn, None, 1, true).unwrap().recording.unwrap();
    // The update at t = 0 (row 1): the generators at the prior's centre attract most.
    let weights = &rec.field_weights[400..800];
    let at = |x: f64, y: f64| weights[((x - 0.5) * 20.0 + (y - 0.5)) as usize];
    assert!((at(4.5, 14.5) + 100.0).abs() < 1e-9, "{}", at(4.5, 14.5));
    assert!(at(15.5, 4.5) > 99.0, "no belief there: it repels");
    assert!(at(4.5, 14.5) < at(7.5, 14.5) && at(7.5, 14.5) < at(10.5, 14.5));
}

#[test]
fn detection_rewards_add_up_to_minus_the_detection_cost() {
    let mut cfg = with_targets(ControllerKind::Physfield, 12.0);
    cfg.policy.inputs = vec![PolicyInput::TargetProbability, PolicyInput::PreviousWeight];
    cfg.targets.count = 3;
    let scn = Scenario::new(cfg.clone()).unwrap();
    let genome: Vec<f64> = (0..scn.config.genome_size()).map(|i| (i as f64 * 0.7).sin()).collect();
    let policy = scn.policy(&genome).unwrap();
    let view = AgentView { patch: 3, neighbours: 2 };
    let seeds = [4, 9];
    let mut eps =
        Episodes::new(scn.clone(), physfield_core::controllers::Steered::Field, view, &seeds, None)
            .unwrap()
            .scored(Score::Detection);
    let mut total = [0.0; 2];
    while !eps.finished() {
        let w = eps.policy_weights(&policy).unwrap();
        for (t, g) in total.iter_mut().zip(eps.advance_field(&w, 1.0, "weights").unwrap()) {
            *t += g;
        }
    }
    for (i, &seed) in seeds.iter().enumerate() {
        let alone = run_episode(&scn, Some(&policy), seed, false).unwrap();
        assert!(
            (total[i] + alone.detection_cost).abs() < 1e-9,
            "{} {}",
            total[i],
            alone.detection_cost
        );
    }
}

#[test]
fn bad_targets_are_refused_by_name() {
    let refused = |change: fn(&mut Config)| {
        let mut cfg = with_targets(ControllerKind::Physfield, 10.0);
        change(&mut cfg);
        cfg.validate().unwrap_err().to_string()
    };
    let err = refused(|c| c.targets.detect_probability = 1.5);
    assert_eq!(err, "config targets.detect_probability: must be in [0, 1], got 1.5");
    let err = refused(|c| c.targets.speed = -0.1);
    assert!(err.starts_with("config targets.speed: must be in [0, 1000]"), "{err}");
    let err = refused(|c| c.targets.speed = f64::NAN);
    assert!(err.starts_with("config targets.speed:"), "{err}");
    let err = refused(|c| {
        c.targets.prior = TargetPrior::Gaussian;
        c.targets.center = [25.0, 5.0];
    });
    assert_eq!(err, "config targets.center[0]: must be in [0, 20], got 25");
    let err = refused(|c| {
        c.targets.count = 0;
        c.controller.kind = ControllerKind::GreedySearch;
    });
    assert!(err.starts_with("config controller.kind: \"greedy-search\" searches"), "{err}");
    let err = refused(|c| {
        c.targets.count = 0;
        c.episode.stop = EpisodeStop::AllFound;
    });
    assert!(err.starts_with("config episode.stop:"), "{err}");
    let err = Config::from_json(r#"{"targets": {"count": -2}}"#).unwrap_err().to_string();
    assert!(err.starts_with("config targets.count:"), "{err}");
    let err = Config::from_json(r#"{"targets": {"motion": "teleport"}}"#).unwrap_err().to_string();
    assert!(err.starts_with("config targets.motion:") && err.contains("random_walk"), "{err}");
}
