//! Battery endurance: agents go home by path before their battery runs out, land, swap
//! and fly again, every controller brought home by the same return rule; batteries that
//! cannot do the map are refused, and an agent the wind holds off runs dry where it is.

use physfield_core::config::{AirframeKind, CommsMode, Obstacle};
use physfield_core::episode::run_tile;
use physfield_core::{run_episode, Config, ControllerKind, EpisodeResult, Scenario};

/// The default square with batteries: 90 s at cruise, a base near the lower-left corner.
fn with_batteries(kind: ControllerKind) -> Config {
    let mut cfg = Config::default();
    cfg.controller.kind = kind;
    cfg.energy.capacity = 90.0;
    cfg.energy.reserve = 10.0;
    cfg.energy.swap_time = 10.0;
    cfg.energy.bases = vec![[2.0, 2.0]];
    cfg.episode.duration = 300.0;
    cfg
}

fn run(cfg: Config, seed: u64) -> EpisodeResult {
    let scn = Scenario::new(cfg).unwrap();
    run_episode(&scn, None, seed, true).unwrap()
}

/// For each agent, the samples it spent on the ground and where it was just before each
/// landing (NaN samples between take-offs; a failure's NaN runs to the end).
fn landings(ep: &EpisodeResult, agents: usize) -> (usize, Vec<[f64; 2]>) {
    let rec = ep.recording.as_ref().unwrap();
    let at = |s: usize, a: usize| {
        [rec.trajectory[(s * agents + a) * 2], rec.trajectory[(s * agents + a) * 2 + 1]]
    };
    let (mut ground, mut before) = (0, Vec::new());
    for a in 0..agents {
        for s in 1..rec.times.len() {
            if at(s, a)[0].is_nan() {
                ground += 1;
                if !at(s - 1, a)[0].is_nan() {
                    before.push(at(s - 1, a));
                }
            }
        }
    }
    (ground, before)
}

#[test]
fn every_controller_goes_home_swaps_and_flies_again_without_running_dry() {
    for kind in [
        ControllerKind::CoverageField,
        ControllerKind::Lawnmower,
        ControllerKind::Frontier,
        ControllerKind::RandomWalk,
    ] {
        let cfg = with_batteries(kind);
        let cfg_radius = cfg.agents.radius;
        let ep = run(cfg, 1);
        let e = ep.energy;
        assert_eq!(e.ran_dry, 0, "{kind:?}: {e:?}");
        // 300 s on 90-s batteries: every agent flies at least three sorties.
        assert!(e.sorties >= 15, "{kind:?}: {e:?}");
        assert!(e.to_base_s > 0.0 && e.ground_s >= 10.0 * 10.0 - 1e-6, "{kind:?}: {e:?}");
        let rec = ep.recording.as_ref().unwrap();
        assert_eq!(rec.energy.len(), rec.times.len() * 5);
        assert!(rec.energy.iter().all(|&l| l > 0.0 && l <= 1.0), "{kind:?}");
        // Each landing is at the base, within two radii (the sample before it a control
        // interval earlier, up to 0.1 m farther at the top speed), and the agent is gone meanwhile.
        let (ground, before) = landings(&ep, 5);
        assert!(ground > 0 && before.len() >= 10, "{kind:?}");
        for p in before {
            let off = ((p[0] - 2.0).powi(2) + (p[1] - 2.0).powi(2)).sqrt();
            assert!(off <= 2.0 * cfg_radius + 0.1 + 1e-9, "{kind:?} landed {off} m off the base");
        }
        assert!(ep.failure_times.iter().all(Option::is_none), "{kind:?}");
        // The planners hand out a leaver's lanes or cells and share with a returner, so
        // the sweep still ends complete (as it does without batteries).
        if matches!(kind, ControllerKind::Lawnmower | ControllerKind::Frontier) {
            assert!(ep.coverage_fraction >= 0.99, "{kind:?}: {}", ep.coverage_fraction);
        }
    }
}

#[test]
fn the_flight_home_goes_round_a_wall_by_its_gap() {
    let mut cfg = with_batteries(ControllerKind::Frontier);
    // A wall down the middle, open only at the top: the base is on the left.
    cfg.area.obstacles = vec![Obstacle::Box { center: [10.0, 8.0], size: [2.0, 16.0] }];
    cfg.agents.start_positions =
        Some(vec![[15.0, 3.0], [17.0, 3.0], [15.0, 6.0], [17.0, 6.0], [16.0, 9.0]]);
    cfg.energy.capacity = 120.0;
    cfg.episode.duration = 240.0;
    let ep = run(cfg, 2);
    assert_eq!(ep.energy.ran_dry, 0, "{:?}", ep.energy);
    assert!(ep.energy.sorties > 5, "{:?}", ep.energy);
    // Every agent started behind the wall, and each landing is at the base.
    let (_, before) = landings(&ep, 5);
    assert!(before.len() >= 5);
    for p in before {
        assert!(((p[0] - 2.0).powi(2) + (p[1] - 2.0).powi(2)).sqrt() <= 0.6 + 1e-9, "{p:?}");
    }
}

#[test]
fn batteries_the_map_is_too_big_for_are_refused_and_so_is_a_base_in_an_obstacle() {
    let mut cfg = with_batteries(ControllerKind::Lawnmower);
    cfg.energy.capacity = 40.0;
    let err = Scenario::new(cfg).err().unwrap().to_string();
    assert!(err.contains("energy.capacity") && err.contains("needs at least"), "{err}");

    let mut cfg = with_batteries(ControllerKind::Lawnmower);
    cfg.area.obstacles = vec![Obstacle::Circle { center: [2.0, 2.5], radius: 1.0 }];
    let err = Scenario::new(cfg).err().unwrap().to_string();
    assert!(err.contains("energy.bases[0]") && err.contains("area.obstacles[0]"), "{err}");

    let mut cfg = with_batteries(ControllerKind::Lawnmower);
    cfg.energy.bases.clear();
    let err = Scenario::new(cfg).err().unwrap().to_string();
    assert!(err.contains("energy.bases") && err.contains("at least one"), "{err}");

    let mut cfg = with_batteries(ControllerKind::Lawnmower);
    cfg.energy.bases = vec![[25.0, 2.0]];
    let err = Scenario::new(cfg).err().unwrap().to_string();
    assert!(err.contains("energy.bases[0][0]"), "{err}");

    let mut cfg = with_batteries(ControllerKind::Lawnmower);
    cfg.comms.mode = CommsMode::Local;
    let err = Scenario::new(cfg).err().unwrap().to_string();
    assert!(err.contains("energy.capacity") && err.contains("global"), "{err}");
}

#[test]
fn without_batteries_each_agent_flies_one_sortie_and_nothing_is_recorded() {
    let mut cfg = with_batteries(ControllerKind::Lawnmower);
    cfg.energy.capacity = 0.0;
    cfg.episode.duration = 20.0;
    let ep = run(cfg, 1);
    assert_eq!(ep.energy.sorties, 5);
    assert_eq!((ep.energy.ran_dry, ep.energy.to_base_s, ep.energy.airborne_s), (0, 0.0, 0.0));
    assert!(ep.recording.unwrap().energy.is_empty());
}

#[test]
fn episodes_with_batteries_in_one_tile_match_each_run_alone() {
    let mut cfg = with_batteries(ControllerKind::Lawnmower);
    cfg.episode.duration = 200.0;
    let scn = Scenario::new(cfg).unwrap();
    let jobs: Vec<_> = (0..4).map(|s| (None, s)).collect();
    let tiled = run_tile(&scn, &jobs, true);
    for (seed, got) in (0..4).zip(tiled) {
        let (mut got, mut alone) = (got.unwrap(), run_episode(&scn, None, seed, true).unwrap());
        // Bit for bit, NaN (an agent on the ground) included; the rest part by part, as a
        // whole recording in a failure message is unreadable.
        let bits = |ep: &mut EpisodeResult| {
            let rec = ep.recording.as_mut().unwrap();
            std::mem::take(&mut rec.trajectory).iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        };
        assert!(bits(&mut got) == bits(&mut alone), "seed {seed}: the trajectories differ");
        assert_eq!(got.energy, alone.energy, "seed {seed}");
        assert!(got == alone, "seed {seed}: the episodes differ");
    }
}

#[test]
fn a_fixed_wing_lands_within_its_turn_radius_and_flies_on() {
    let mut cfg = with_batteries(ControllerKind::Frontier);
    cfg.airframe.kind = AirframeKind::FixedWing;
    cfg.airframe.min_speed = 0.5;
    cfg.airframe.max_turn_rate = 60.0;
    let ep = run(cfg.clone(), 3);
    assert_eq!(ep.energy.ran_dry, 0, "{:?}", ep.energy);
    assert!(ep.energy.sorties >= 15, "{:?}", ep.energy);
    let radius = cfg.airframe.least_turn_radius();
    let (_, before) = landings(&ep, 5);
    for p in before {
        let off = ((p[0] - 2.0).powi(2) + (p[1] - 2.0).powi(2)).sqrt();
        assert!(off <= radius + 0.1 + 1e-9, "landed {off} m off, turn radius {radius}");
    }
}

#[test]
fn an_agent_a_strong_wind_holds_off_its_base_runs_dry_and_fails_where_it_is() {
    let mut cfg = with_batteries(ControllerKind::RandomWalk);
    // Blowing from the base at 95% of the top speed: the plan home assumes a quarter of
    // cruise, and an agent downwind gains less than that.
    cfg.wind.mean = [0.95 * cfg.agents.max_speed, 0.0];
    cfg.energy.capacity = 250.0;
    let ep = run(cfg, 1);
    assert!(ep.energy.ran_dry > 0, "{:?}", ep.energy);
    let dry = ep.failure_times.iter().filter(|t| t.is_some()).count();
    assert_eq!(dry, ep.energy.ran_dry as usize);
}
