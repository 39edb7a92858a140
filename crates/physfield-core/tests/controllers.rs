//! Behaviour checks that each baseline is the method it claims to be.

use physfield_core::controllers::{Controller, Pherphys, View};
use physfield_core::coverage::CoverageGrid;
use physfield_core::map::Map;
use physfield_core::{run_episode, Config, ControllerKind, Generators, Scenario};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::Arc;

/// A view of agents at `positions`, all working, at physics step `step` (60 per second).
fn with_view<R>(positions: &[[f64; 2]], step: usize, f: impl FnOnce(&View) -> R) -> R {
    let cfg = Config::default();
    let grid = CoverageGrid::new(&cfg);
    let map = Map::new(&cfg, &Generators::layout(&cfg), Vec::new());
    let working = vec![true; positions.len()];
    let t = step as f64 / 60.0;
    f(&View::of_team(step, t, positions, &working, &grid, &map))
}

fn scenario(kind: ControllerKind, edit: impl FnOnce(&mut Config)) -> Arc<Scenario> {
    let mut cfg = Config::default();
    cfg.controller.kind = kind;
    if kind.info().needs_targets {
        cfg.targets.count = 3;
    }
    edit(&mut cfg);
    Scenario::new(cfg).unwrap()
}

fn final_positions(scn: &Arc<Scenario>, seed: u64) -> Vec<[f64; 2]> {
    let rec = run_episode(scn, None, seed, true).unwrap().recording.unwrap();
    let n = scn.config.agents.count;
    rec.trajectory[rec.trajectory.len() - 2 * n..].chunks(2).map(|c| [c[0], c[1]]).collect()
}

/// Mean distance from each agent to its nearest neighbour: how evenly a team is deployed.
fn mean_nearest_neighbour(p: &[[f64; 2]]) -> f64 {
    let nearest = |i: usize| {
        (0..p.len())
            .filter(|&j| j != i)
            .map(|j| (p[i][0] - p[j][0]).hypot(p[i][1] - p[j][1]))
            .fold(f64::INFINITY, f64::min)
    };
    (0..p.len()).map(nearest).sum::<f64>() / p.len() as f64
}

#[test]
fn every_controller_is_deterministic_per_seed() {
    for kind in ControllerKind::ALL {
        let scn = scenario(kind, |c| c.episode.duration = 8.0);
        let a = run_episode(&scn, None, 3, true).unwrap();
        let b = run_episode(&scn, None, 3, true).unwrap();
        // Debug text, not ==: a target never found is NaN, which == never equates.
        assert!(format!("{a:?}") == format!("{b:?}"), "{kind:?}");
        assert!(a.coverage_m2 > 0.0, "{kind:?}");
    }
}

#[test]
fn lawnmower_covers_its_strip_in_the_time_its_length_needs() {
    // One agent, 6 × 6 m, 1 m lanes: 6 lanes of 5 m plus 5 turns of 1 m is 35 m of path,
    // about 40 s at 1 m/s with the start and the slow-downs.
    let scn = scenario(ControllerKind::Lawnmower, |c| {
        c.area.width = 6.0;
        c.area.height = 6.0;
        c.agents.count = 1;
        c.agents.start_positions = Some(vec![[1.0, 1.0]]);
        c.episode.duration = 50.0;
    });
    let ep = run_episode(&scn, None, 0, false).unwrap();
    assert!(ep.coverage_fraction >= 0.97, "{}", ep.coverage_fraction);
    // Five agents on the default area sweep their own strips: a quarter of the area in 30 s.
    let scn = scenario(ControllerKind::Lawnmower, |c| c.episode.duration = 30.0);
    let ep = run_episode(&scn, None, 1, false).unwrap();
    assert!(ep.coverage_m2 >= 100.0, "{}", ep.coverage_m2);
}

#[test]
fn stico_reverses_on_meeting_a_trail_and_not_alone() {
    // A lone agent circling mid-area never meets another trail or a wall.
    let alone = scenario(ControllerKind::Stico, |c| {
        c.agents.count = 1;
        c.agents.start_positions = Some(vec![[10.0, 10.0]]);
        c.episode.duration = 30.0;
    });
    assert_eq!(run_episode(&alone, None, 0, false).unwrap().controller.reversals, 0);
    // Two agents whose circles overlap cross each other's trails.
    let pair = scenario(ControllerKind::Stico, |c| {
        c.agents.count = 2;
        c.agents.start_positions = Some(vec![[9.0, 10.0], [11.0, 10.0]]);
        c.episode.duration = 30.0;
    });
    assert!(run_episode(&pair, None, 0, false).unwrap().controller.reversals >= 1);
}

#[test]
fn pheromone_weights_decay_at_the_configured_rate() {
    let scn = scenario(ControllerKind::Pherphys, |c| {
        c.controller.pherphys.half_life = 10.0;
        c.controller.pherphys.initial_weight = 80.0;
    });
    let mut ph = Pherphys::new(&scn);
    with_view(&[[5.0, 5.0], [6.0, 6.0]], 0, |v| ph.before_step(v));
    assert_eq!(ph.weights_at(0.0), vec![80.0, 80.0]);
    let w = ph.weights_at(10.0);
    assert!((w[0] - 40.0).abs() < 1e-12 && (w[1] - 40.0).abs() < 1e-12, "{w:?}");
    assert!((ph.weights_at(30.0)[0] - 10.0).abs() < 1e-12);
    // Pheromones below min_weight evaporate: 80 · 2^(−t/10) < 1 after 63.2 s.
    with_view(&[[1.0, 1.0]], 70 * 60, |v| ph.before_step(v)); // drops every 60 steps (1 s)
    assert_eq!(ph.weights_at(70.0), vec![80.0]);
}

#[test]
fn repulsive_agents_end_more_spread_out_than_random_walkers() {
    let edit = |c: &mut Config| c.episode.duration = 60.0;
    let repulsive = scenario(ControllerKind::Repulsive, edit);
    let random = scenario(ControllerKind::RandomWalk, edit);
    let seeds = 0..6;
    let spread = |scn: &Arc<Scenario>| -> f64 {
        seeds.clone().map(|s| mean_nearest_neighbour(&final_positions(scn, s))).sum::<f64>() / 6.0
    };
    let (r, w) = (spread(&repulsive), spread(&random));
    assert!(r > 1.2 * w, "repulsive {r:.2} m vs random walk {w:.2} m");
}

#[test]
fn static_field_ignores_the_genome() {
    let scn = scenario(ControllerKind::StaticField, |c| c.episode.duration = 5.0);
    let policy = scn.policy(&[0.5; 19]).unwrap();
    let with = run_episode(&scn, Some(&policy), 2, true).unwrap();
    let without = run_episode(&scn, None, 2, true).unwrap();
    assert_eq!(with, without);
    assert_eq!(with.recording.unwrap().field_times, vec![0.0]);
}

#[test]
fn pherphys_ignores_a_pheromone_just_beyond_its_sense_range() {
    let scn = |range: f64| {
        scenario(ControllerKind::Pherphys, |c| {
            c.agents.count = 1;
            c.agents.noise = 0.0;
            c.controller.pherphys.sense_range = range;
        })
    };
    let agent = [[10.0, 10.0]];
    let command = |scn: &Arc<Scenario>, pheromone: Option<[f64; 2]>| {
        let mut ph = Pherphys::new(scn);
        if let Some(at) = pheromone {
            with_view(&[at], 0, |v| ph.before_step(v)); // dropped by an agent standing there
        }
        let mut cmd = [[0.0; 2]];
        with_view(&agent, 0, |v| ph.command(v, &mut cmd, &mut ChaCha8Rng::seed_from_u64(0)));
        cmd[0]
    };
    let limited = scn(3.0);
    let beyond = Some([13.01, 10.0]);
    let within = Some([12.99, 10.0]);
    assert_eq!(command(&limited, beyond), command(&limited, None));
    assert_ne!(command(&limited, within), command(&limited, None));
    // Unlimited (0, the default) feels the same pheromone.
    let unlimited = scn(0.0);
    assert_ne!(command(&unlimited, beyond), command(&unlimited, None));
}

#[test]
fn correlated_walk_flies_at_full_speed_and_beats_the_noise_walk() {
    let edit = |c: &mut Config| c.episode.duration = 60.0;
    for levy in [false, true] {
        let walk = scenario(ControllerKind::CorrelatedWalk, |c| {
            edit(c);
            c.controller.correlated_walk.levy = levy;
        });
        let noise = scenario(ControllerKind::RandomWalk, edit);
        let (mut walked, mut noisy) = (0.0, 0.0);
        for seed in 0..5 {
            let ep = run_episode(&walk, None, seed, false).unwrap();
            let speed = ep.distance_flown / (60.0 * 5.0);
            // A Lévy walk's sharp turns cost more through the velocity lag (about 0.93 m/s).
            let floor = if levy { 0.9 } else { 0.95 };
            assert!(speed >= floor && speed <= 1.0 + 1e-9, "levy {levy}: mean speed {speed}");
            walked += ep.coverage_m2;
            noisy += run_episode(&noise, None, seed, false).unwrap().coverage_m2;
        }
        assert!(walked > 2.0 * noisy, "levy {levy}: {walked} vs random walk {noisy}");
    }
}

#[test]
fn lawnmower_with_a_vanishing_sensor_radius_still_runs() {
    // Found by fuzzing: lanes 2e-220 m apart asked for an endless route (capacity overflow).
    let scn = scenario(ControllerKind::Lawnmower, |c| {
        c.coverage.sensor_radius = 4.8e-221;
        c.episode.duration = 1.0;
    });
    assert!(run_episode(&scn, None, 0, false).is_ok());
}

#[test]
fn the_lawnmower_plans_around_obstacles_and_covers_random_maps() {
    // 5 agents, 1–4 boxes and circles of 1–6 m: with time enough for every lane (300 s),
    // the planned cells and paths leave under 3% of the coverable area unswept.
    let scn = scenario(ControllerKind::Lawnmower, |c| {
        c.area.random_obstacles = Some(Default::default());
        c.episode.duration = 300.0;
    });
    for seed in 0..20 {
        let ep = run_episode(&scn, None, seed, false).unwrap();
        assert!(!ep.obstacles.is_empty());
        assert!(ep.coverage_fraction >= 0.97, "seed {seed}: {}", ep.coverage_fraction);
    }
}

#[test]
fn frontier_goes_round_a_wall_to_the_nearest_uncovered_cell_by_path() {
    use physfield_core::Obstacle;
    // One agent in a 10 m × 6 m area split by a wall with a gap at its top; everything on
    // its own side is already known covered (a lone agent's grid only knows what it sensed,
    // so the side is swept first): it must cross through the gap, not press on the wall.
    let scn = scenario(ControllerKind::Frontier, |c| {
        (c.area.width, c.area.height) = (10.0, 6.0);
        c.area.obstacles = vec![Obstacle::Box { center: [5.0, 2.0], size: [0.4, 4.0] }];
        c.agents.count = 1;
        c.agents.start_positions = Some(vec![[1.0, 1.0]]);
        c.episode.duration = 60.0;
    });
    let ep = run_episode(&scn, None, 0, true).unwrap();
    // (The cells beside the wall, their centres nearer it than the agent's radius and a
    // slack, are never targets: with the paper's sensor they stay uncovered.)
    assert!(ep.coverage_fraction > 0.85, "{}", ep.coverage_fraction);
    let rec = ep.recording.unwrap();
    let crossed = rec.trajectory.chunks(2).position(|p| p[0] > 5.5).unwrap();
    // Over the wall's top end (y > 4), never through it.
    assert!(rec.trajectory.chunks(2).all(|p| !(p[0] > 4.75 && p[0] < 5.25 && p[1] < 3.9)));
    assert!(crossed > 0);
}

#[test]
fn frontier_agents_claim_targets_apart() {
    // On floor plans, claims keep teammates out of each other's way: a team with them
    // covers more in its first minute than one whose claims reach next to nothing.
    let covered = |radius: f64| {
        let scn = scenario(ControllerKind::Frontier, |c| {
            (c.area.width, c.area.height) = (24.0, 16.0);
            c.area.random_rooms = Some(Default::default());
            (c.coverage.cell, c.coverage.sensor_radius) = (0.2, 0.5);
            c.controller.frontier.claim_radius = radius;
            c.episode.duration = 60.0;
        });
        (0..4).map(|s| run_episode(&scn, None, s, false).unwrap().coverage_m2).sum::<f64>()
    };
    let (apart, together) = (covered(6.0), covered(1e-6));
    assert!(apart > together, "claims {apart} against none {together}");
}

#[test]
fn frontier_works_under_failures_and_on_local_beliefs() {
    use physfield_core::config::CommsMode;
    let run = |local: bool| {
        let scn = scenario(ControllerKind::Frontier, |c| {
            c.agents.failures = 2;
            c.agents.failure_window = [5.0, 10.0];
            c.episode.duration = 60.0;
            if local {
                c.comms.mode = CommsMode::Local;
            }
        });
        run_episode(&scn, None, 2, false).unwrap()
    };
    let (global, local) = (run(false), run(true));
    // Three survivors at 1 m/s cover most of 400 m² in a minute, whatever they know.
    assert!(global.coverage_m2 > 150.0, "{}", global.coverage_m2);
    assert!(local.coverage_m2 > 120.0, "{}", local.coverage_m2);
    assert!(local.comms.bytes > 0 && local.comms.messages > 0);
}

/// The patrol world: the default square, a place seen from within its cell, for `seconds`.
fn patrol(kind: ControllerKind, seconds: f64, edit: impl FnOnce(&mut Config)) -> Arc<Scenario> {
    scenario(kind, |c| {
        c.episode.duration = seconds;
        c.controller.lawnmower.repeat = true;
        edit(c);
    })
}

#[test]
fn cyclic_patrol_leaves_no_place_unseen_much_longer_than_its_tour_takes_the_team() {
    // 400 one-metre cells in a comb tour of 400 m, 5 agents at 1 m/s: L/(k·v) = 80 s, plus
    // the flight to the slots and the slow-downs at the turns.
    let worst = |kind: ControllerKind, seed: u64| {
        let scn = patrol(kind, 300.0, |_| {});
        run_episode(&scn, None, seed, false).unwrap().idleness_worst
    };
    for seed in 0..3 {
        let cyclic = worst(ControllerKind::CyclicPatrol, seed);
        assert!(cyclic > 80.0 && cyclic < 110.0, "seed {seed}: {cyclic}");
        // The repeating lawnmower's back-and-forth leaves its strips' ends twice as long.
        let lawnmower = worst(ControllerKind::Lawnmower, seed);
        assert!(lawnmower > 1.4 * cyclic, "seed {seed}: {lawnmower} against {cyclic}");
    }
}

#[test]
fn cyclic_patrol_spaces_the_survivors_out_again_after_failures() {
    // Two of five fail by 60 s; from 240 s on the three left are L/3 apart: no place waits
    // much more than 400/3 s ≈ 133 s (140 with the turns). Without re-spacing the gaps the
    // failed ones leave behind would stay two and three spacings long (160 and 240 s).
    let scn = patrol(ControllerKind::CyclicPatrol, 420.0, |c| {
        c.agents.failures = 2;
        c.agents.failure_window = [20.0, 60.0];
    });
    for seed in 0..3 {
        let ep = run_episode(&scn, None, seed, true).unwrap();
        let rec = ep.recording.unwrap();
        let (n, cells) = (scn.config.agents.count, 20usize);
        // Each cell's longest wait between visits from 240 s on, from the trajectory.
        let mut last = vec![240.0; cells * cells];
        let mut longest = vec![0.0f64; cells * cells];
        for (k, &t) in rec.times.iter().enumerate().filter(|(_, &t)| t >= 240.0) {
            for a in 0..n {
                let (x, y) = (rec.trajectory[(k * n + a) * 2], rec.trajectory[(k * n + a) * 2 + 1]);
                if x.is_nan() {
                    continue;
                }
                let c = (x as usize).min(cells - 1) * cells + (y as usize).min(cells - 1);
                longest[c] = longest[c].max(t - last[c]);
                last[c] = t;
            }
        }
        let worst = longest.iter().copied().fold(0.0, f64::max);
        assert!(worst < 155.0, "seed {seed}: {worst}");
    }
}

#[test]
fn the_field_read_sharpened_at_full_speed_keeps_covering_when_agents_fail() {
    use physfield_core::config::{FieldCombine, FieldSpeed};
    // The hand rule's weights (uncovered squares attract by how much is left, covered ones
    // not at all), 2 of 5 agents failing in [20, 60] s, 2 minutes.
    let world = |sharpened: bool| {
        scenario(ControllerKind::CoverageField, |c| {
            let f = &mut c.controller.coverage_field;
            (f.covered_weight, f.uncovered_weight, f.scale_uncovered) = (0.0, -100.0, true);
            c.agents.failures = 2;
            if sharpened {
                c.field.combine = FieldCombine::Sharpened;
                c.field.speed = FieldSpeed::Full;
                c.agents.noise = 0.2;
                c.policy.field_update_interval = 0.1;
            }
        })
    };
    let mean = |scn: &Arc<Scenario>| {
        (0..4).map(|s| run_episode(scn, None, s, false).unwrap().coverage_fraction).sum::<f64>()
            / 4.0
    };
    let (read_as_force, sharpened) = (mean(&world(false)), mean(&world(true)));
    assert!(sharpened > 0.97, "{sharpened}");
    assert!(read_as_force < 0.9, "{read_as_force}");
}
