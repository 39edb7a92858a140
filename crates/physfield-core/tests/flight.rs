//! UAVs as they fly: the wind carries the agents off their air-relative commands (or not,
//! when the autopilot takes the mean off), a fixed wing circles when told to stop, the
//! lawnmower still sweeps with a heading to turn and gives up a waypoint the wind holds it
//! off, and position noise changes what the controllers see but not what the team covers;
//! every section keeps tiles bit-identical.

use physfield_core::config::AirframeKind;
use physfield_core::episode::run_tile;
use physfield_core::{run_episode, Config, ControllerKind, EpisodeResult, Scenario};

/// One agent at the centre of the empty area that commands nothing (the noise-only walk
/// without noise): whatever moves it is the wind or its airframe.
fn still_agent() -> Config {
    let mut cfg = Config::default();
    cfg.controller.kind = ControllerKind::RandomWalk;
    cfg.agents.count = 1;
    cfg.agents.noise = 0.0;
    cfg.agents.start_positions = Some(vec![[10.0, 10.0]]);
    cfg.episode.duration = 10.0;
    cfg
}

fn run(cfg: Config, seed: u64) -> EpisodeResult {
    let scn = Scenario::new(cfg).unwrap();
    run_episode(&scn, None, seed, true).unwrap()
}

/// The agent's samples, (x, y) per control interval, and the interval.
fn track(ep: &EpisodeResult) -> (Vec<[f64; 2]>, f64) {
    let rec = ep.recording.as_ref().unwrap();
    let points = rec.trajectory.chunks_exact(2).map(|p| [p[0], p[1]]).collect();
    (points, rec.times[1] - rec.times[0])
}

#[test]
fn a_steady_wind_carries_an_agent_that_commands_nothing_unless_its_autopilot_takes_it_off() {
    let mut cfg = still_agent();
    cfg.wind.mean = [0.5, -0.25];
    let drifted = run(cfg.clone(), 1);
    let (points, _) = track(&drifted);
    let end = points.last().unwrap();
    // 10 s at the wind's speed, 5 m east and 2.5 m south, less what the body's velocity
    // lag (velocity_tau) loses as it starts from rest over the ground.
    let tau = cfg.agents.velocity_tau;
    let want = [15.0 - 0.5 * tau, 7.5 + 0.25 * tau];
    assert!((end[0] - want[0]).abs() < 0.02 && (end[1] - want[1]).abs() < 0.02, "{end:?}");
    cfg.wind.compensate = true;
    let held = run(cfg, 1);
    let (points, _) = track(&held);
    assert!(points.iter().all(|p| (p[0] - 10.0).abs() < 1e-4 && (p[1] - 10.0).abs() < 1e-4));
}

#[test]
fn gusts_push_a_held_agent_about_by_their_sigma_and_are_the_seeds_own() {
    let mut cfg = still_agent();
    cfg.wind.mean = [0.3, 0.0];
    cfg.wind.compensate = true;
    cfg.wind.sigma = 0.2;
    cfg.wind.tau = 1.0;
    cfg.episode.duration = 60.0;
    cfg.agents.start_positions = Some(vec![[10.0, 10.0]]);
    let a = run(cfg.clone(), 3);
    let (points, dt) = track(&a);
    // The held agent's ground speed is the gust (after its velocity lag): its RMS over a
    // minute lies near sigma·√2 (both axes), well away from 0 and from the mean wind.
    let speeds: Vec<f64> =
        points.windows(2).map(|w| libm::hypot(w[1][0] - w[0][0], w[1][1] - w[0][1]) / dt).collect();
    let rms = (speeds.iter().map(|s| s * s).sum::<f64>() / speeds.len() as f64).sqrt();
    assert!((0.1..0.45).contains(&rms), "{rms}");
    assert_eq!(format!("{a:?}"), format!("{:?}", run(cfg.clone(), 3)));
    assert_ne!(a.recording, run(cfg, 4).recording);
}

#[test]
fn a_fixed_wing_told_to_stop_circles_at_its_least_radius_never_below_its_least_speed() {
    let mut cfg = still_agent();
    cfg.airframe.kind = AirframeKind::FixedWing;
    cfg.airframe.min_speed = 0.6;
    cfg.airframe.max_turn_rate = 60.0;
    let ep = run(cfg, 1);
    let (points, dt) = track(&ep);
    let radius = 0.6 / 60f64.to_radians();
    let (xs, ys): (Vec<f64>, Vec<f64>) = points.iter().map(|p| (p[0], p[1])).unzip();
    let span = |v: &[f64]| {
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    // One circle of that radius, flown over and over (chord sampling shaves a little).
    for s in [span(&xs), span(&ys)] {
        assert!((s - 2.0 * radius).abs() < 0.05 * radius, "{s} against {}", 2.0 * radius);
    }
    for w in points.windows(2) {
        let speed = libm::hypot(w[1][0] - w[0][0], w[1][1] - w[0][1]) / dt;
        assert!(speed > 0.6 * 0.98 && speed <= 0.6 * 1.001, "{speed}");
    }
}

#[test]
fn a_unicycle_or_a_fixed_wing_still_sweeps_the_area_with_the_lawnmower() {
    let mut cfg = Config::default();
    cfg.controller.kind = ControllerKind::Lawnmower;
    cfg.agents.count = 2;
    cfg.episode.duration = 60.0;
    let holonomic = run(cfg.clone(), 1);
    cfg.airframe.max_turn_rate = 90.0;
    for (kind, min_speed) in [(AirframeKind::Unicycle, 0.0), (AirframeKind::FixedWing, 0.5)] {
        cfg.airframe.kind = kind;
        cfg.airframe.min_speed = min_speed;
        let ep = run(cfg.clone(), 1);
        let (got, open) = (ep.coverage_m2, holonomic.coverage_m2);
        assert!(got > 0.6 * open, "{kind:?}: {got} against {open}");
    }
}

#[test]
fn position_noise_changes_what_the_controllers_see_not_what_the_team_covers() {
    let mut cfg = Config::default();
    cfg.controller.kind = ControllerKind::Lawnmower;
    cfg.episode.duration = 60.0;
    let exact = run(cfg.clone(), 2);
    cfg.sensing.position.sigma = 0.3;
    cfg.sensing.position.bias_sigma = 0.5;
    let noisy = run(cfg.clone(), 2);
    assert_ne!(noisy.distance_flown, exact.distance_flown);
    // Coverage is where the agents truly flew: every visited cell lies under a sample of
    // the true trajectory's sensor (within a step's travel and the sensor's radius).
    let rec = noisy.recording.as_ref().unwrap();
    let cell = cfg.coverage.cell;
    let (cx, cy) = ((cfg.area.width / cell) as usize, (cfg.area.height / cell) as usize);
    let reach = cfg.coverage.sensor_radius + cell + 0.2;
    for ix in 0..cx {
        for iy in 0..cy {
            if noisy.visits[ix * cy + iy] == 0 {
                continue;
            }
            let c = [(ix as f64 + 0.5) * cell, (iy as f64 + 0.5) * cell];
            let near = rec
                .trajectory
                .chunks_exact(2)
                .any(|p| libm::hypot(p[0] - c[0], p[1] - c[1]) <= reach);
            assert!(near, "cell {ix},{iy} covered far from every true position");
        }
    }
    // A metre of error costs a lawnmower some ground, not the sweep.
    assert!(noisy.coverage_m2 > 0.7 * exact.coverage_m2);
    assert_eq!(format!("{noisy:?}"), format!("{:?}", run(cfg, 2)));
}

#[test]
fn tiles_stay_bit_identical_with_wind_an_airframe_and_position_noise() {
    let mut cfg = Config::default();
    cfg.episode.duration = 8.0;
    cfg.agents.failures = 1;
    cfg.agents.failure_window = [2.0, 6.0];
    cfg.wind.mean = [0.2, 0.1];
    cfg.wind.sigma = 0.1;
    cfg.airframe.kind = AirframeKind::FixedWing;
    cfg.airframe.min_speed = 0.3;
    cfg.sensing.position.sigma = 0.2;
    cfg.sensing.position.bias_sigma = 0.3;
    let scn = Scenario::new(cfg).unwrap();
    let jobs: Vec<_> = (0..5).map(|i| (None, 40 + i as u64)).collect();
    let alone: Vec<_> = jobs.iter().map(|&(p, s)| run_episode(&scn, p, s, true).unwrap()).collect();
    for (ep, want) in run_tile(&scn, &jobs, true).into_iter().zip(&alone) {
        assert_eq!(format!("{:?}", ep.unwrap()), format!("{want:?}"));
    }
}

#[test]
fn the_lawnmower_gives_up_a_waypoint_a_steady_wind_holds_it_short_of() {
    // Easing in, it commands its distance as its speed: a 0.3 m/s wind holds it 0.3 m
    // short of each waypoint, outside its 0.2 m arrival radius, until its stall watch
    // gives the waypoint up.
    let mut cfg = Config::default();
    cfg.controller.kind = ControllerKind::Lawnmower;
    cfg.episode.duration = 60.0;
    let still = run(cfg.clone(), 5);
    cfg.wind.mean = [0.3, 0.1];
    let windy = run(cfg, 5);
    assert!(
        windy.coverage_m2 > 0.7 * still.coverage_m2,
        "{} against {}",
        windy.coverage_m2,
        still.coverage_m2
    );
}
