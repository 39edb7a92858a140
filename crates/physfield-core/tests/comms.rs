//! Local comms: with an unlimited range, no loss and an exchange every control step, every
//! agent knows what the team knows when it acts, so each controller flies the episode it
//! flies with global comms, bit for bit; and lost messages are the seed's alone.

use physfield_core::config::{CommsMode, PolicyInput::*};
use physfield_core::episode::run_tile;
use physfield_core::{policies, run_episode, Config, ControllerKind, EpisodeResult, Scenario};
use std::sync::Arc;

fn scenario(kind: ControllerKind, local: bool, range: f64, loss: f64) -> Arc<Scenario> {
    let mut cfg = Config::default();
    cfg.controller.kind = kind;
    cfg.episode.duration = 20.0;
    cfg.policy.inputs =
        vec![Covered, TimeSinceVisit, NearestDistance, UncoveredNearby, PreviousWeight];
    cfg.policy.neighbourhood = 3.0;
    if local {
        cfg.comms.mode = CommsMode::Local;
        cfg.comms.range = range;
        cfg.comms.loss = loss;
        cfg.comms.interval = cfg.episode.control_interval;
        cfg.comms.failure_timeout = 1.0;
    }
    Scenario::new(cfg).unwrap()
}

/// What an episode flew: its trajectory and coverage, exact (Debug prints floats exactly).
fn flown(ep: &EpisodeResult) -> String {
    let rec = ep.recording.as_ref().unwrap();
    format!("{:?} {:?} {:?} {:?}", rec.trajectory, rec.coverage_curve, ep.visits, ep.controller)
}

fn episode(scn: &Arc<Scenario>, seed: u64) -> EpisodeResult {
    let genome: Vec<f64> =
        (0..scn.config.genome_size()).map(|i| (i as f64 * 0.61).sin() * 2.0).collect();
    let policy = scn.policy(&genome).unwrap();
    run_episode(scn, Some(&policy), seed, true).unwrap()
}

#[test]
fn local_comms_that_reach_everyone_at_once_fly_the_global_episode() {
    use ControllerKind::*;
    for kind in [Physfield, CoverageField, Pherphys, Stico, Lawnmower, CorrelatedWalk] {
        let global = episode(&scenario(kind, false, 0.0, 0.0), 4);
        let local = episode(&scenario(kind, true, 1.0e6, 0.0), 4);
        assert_eq!(flown(&local), flown(&global), "{kind:?}");
        assert_eq!(global.comms.messages, 0);
        // 5 agents × 200 exchanges (one per control step of the 20 s), each heard by the 4
        // others.
        assert_eq!(local.comms.messages, 5 * 200);
        assert_eq!(local.comms.delivered, 4 * local.comms.messages);
        // Sampled just before the next exchange: a control step of news not yet shared.
        assert!(local.comms.known > 0.95, "{kind:?}: {}", local.comms.known);
        assert_eq!(local.comms.redundant_m2, 0.0, "{kind:?}");
    }
}

#[test]
fn short_range_and_loss_leave_beliefs_behind_and_cost_redundant_work() {
    let full = episode(&scenario(ControllerKind::CoverageField, true, 1.0e6, 0.0), 2);
    let short = episode(&scenario(ControllerKind::CoverageField, true, 3.0, 0.5), 2);
    assert!(short.comms.delivered < full.comms.delivered / 4);
    assert!(short.comms.known < 0.9 && short.comms.staleness > full.comms.staleness);
    assert!(short.comms.redundant_m2 > 0.0);
}

#[test]
fn lost_messages_are_the_seeds_alone_whatever_the_tile_or_position() {
    for kind in [ControllerKind::Physfield, ControllerKind::Pherphys] {
        let scn = scenario(kind, true, 6.0, 0.3);
        let d = scn.config.genome_size();
        let genomes: Vec<f64> = (0..2 * d).map(|i| (i as f64 * 0.37).cos()).collect();
        let pols = policies(&scn, &genomes, 2).unwrap();
        let jobs: Vec<_> = (0..6).map(|i| (pols[i % 2].as_ref(), 30 + i as u64)).collect();
        let alone: Vec<String> = jobs
            .iter()
            .map(|&(p, s)| run_episode(&scn, p, s, true).unwrap())
            .map(|ep| format!("{} {:?}", flown(&ep), ep.comms))
            .collect();
        for k in [2, 6] {
            for (c, chunk) in jobs.chunks(k).enumerate() {
                for (j, ep) in run_tile(&scn, chunk, true).into_iter().enumerate() {
                    let ep = ep.unwrap();
                    assert_eq!(
                        format!("{} {:?}", flown(&ep), ep.comms),
                        alone[c * k + j],
                        "{kind:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn bad_comms_values_are_refused_by_name() {
    let refused = |edit: fn(&mut Config), key: &str| {
        let mut cfg = Config::default();
        cfg.comms.mode = CommsMode::Local;
        edit(&mut cfg);
        let err = Scenario::new(cfg).unwrap_err().to_string();
        assert!(err.contains(key), "{err}");
    };
    refused(|c| c.comms.range = -1.0, "comms.range");
    refused(|c| c.comms.range = f64::NAN, "comms.range");
    refused(|c| c.comms.loss = 1.5, "comms.loss");
    refused(|c| c.comms.loss = -0.1, "comms.loss");
    refused(|c| c.comms.interval = 0.05, "comms.interval");
    refused(|c| c.comms.failure_timeout = 0.5, "comms.failure_timeout");
    refused(|c| c.field.solver = physfield_core::config::FieldSolver::Split, "comms.mode");
}
