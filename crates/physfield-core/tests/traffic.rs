//! Moving obstacles (`area.moving_obstacles`): their loops, the contacts Rapier counts
//! with them, the collision-avoidance layer every controller shares, and bad input.

use physfield_core::config::{ControllerKind, MovingObstacle, ObstacleKind};
use physfield_core::{run_episode, Config, Scenario};

fn crossing(speed: f64) -> MovingObstacle {
    MovingObstacle {
        kind: ObstacleKind::Box,
        size: [2.0, 1.0],
        waypoints: vec![[2.0, 10.0], [18.0, 10.0]],
        speed,
        ..MovingObstacle::default()
    }
}

/// One agent at (12, 10) that commands nothing (a noise-free random walk), in the path of
/// a box crossing at `speed`.
fn standing_in_the_way(speed: f64) -> Config {
    let mut cfg = Config::default();
    cfg.controller.kind = ControllerKind::RandomWalk;
    (cfg.agents.count, cfg.agents.noise) = (1, 0.0);
    cfg.agents.start_positions = Some(vec![[12.0, 10.0]]);
    cfg.area.moving_obstacles = vec![crossing(speed)];
    cfg.episode.duration = 30.0;
    cfg
}

#[test]
fn an_obstacle_loops_through_its_waypoints_at_its_speed() {
    let m = crossing(2.0);
    assert_eq!(m.center(0.0), [2.0, 10.0]);
    assert_eq!(m.center(4.0), [10.0, 10.0]);
    assert_eq!(m.center(8.0), [18.0, 10.0]);
    assert_eq!(m.center(12.0), [10.0, 10.0], "back along the loop's closing leg");
    assert_eq!(m.center(16.0), [2.0, 10.0]);
    let still = MovingObstacle { waypoints: vec![[5.0, 5.0]], ..crossing(1.0) };
    assert_eq!(still.center(7.0), [5.0, 5.0]);
}

#[test]
fn the_avoidance_layer_steps_an_agent_out_of_a_slow_obstacles_way() {
    let scn = Scenario::new(standing_in_the_way(0.6)).unwrap();
    let ep = run_episode(&scn, None, 1, true).unwrap();
    assert_eq!(ep.contacts.agent_moving, 0);
    let rec = ep.recording.unwrap();
    let moved = rec.trajectory.chunks(2).any(|p| (p[0] - 12.0).hypot(p[1] - 10.0) > 1.0);
    assert!(moved, "it got out of the way");
}

#[test]
fn a_fast_obstacle_hits_an_agent_that_cannot_outrun_it() {
    let scn = Scenario::new(standing_in_the_way(5.0)).unwrap();
    let ep = run_episode(&scn, None, 1, false).unwrap();
    assert!(ep.contacts.agent_moving >= 1, "{:?}", ep.contacts);
    assert_eq!(ep.contacts.agent_obstacle, 0, "moving contacts are counted apart");
}

#[test]
fn no_moving_obstacles_no_moving_contacts() {
    let mut cfg = standing_in_the_way(0.6);
    cfg.area.moving_obstacles.clear();
    let ep = run_episode(&Scenario::new(cfg).unwrap(), None, 1, false).unwrap();
    assert_eq!(ep.contacts.agent_moving, 0);
}

#[test]
fn random_starts_keep_clear_of_where_the_obstacles_start() {
    let mut cfg = Config::default();
    cfg.area.moving_obstacles = vec![MovingObstacle {
        kind: ObstacleKind::Circle,
        radius: 6.0,
        waypoints: vec![[10.0, 10.0]],
        ..MovingObstacle::default()
    }];
    let scn = Scenario::new(cfg).unwrap();
    for seed in 0..20 {
        for p in scn.start_positions(seed, &[]).unwrap() {
            assert!((p[0] - 10.0).hypot(p[1] - 10.0) >= 6.0 + 1.0 - 1e-9, "{p:?}");
        }
    }
}

#[test]
fn bad_moving_obstacles_are_refused_by_name() {
    let refused = |change: fn(&mut MovingObstacle)| {
        let mut cfg = standing_in_the_way(0.6);
        change(&mut cfg.area.moving_obstacles[0]);
        cfg.validate().unwrap_err().to_string()
    };
    let err = refused(|m| m.waypoints[1] = [19.5, 10.0]);
    assert!(
        err.starts_with(
            "config area.moving_obstacles[0].waypoints[1]: the obstacle leaves the area"
        ),
        "{err}"
    );
    let err = refused(|m| m.speed = -1.0);
    assert!(
        err.starts_with("config area.moving_obstacles[0].speed: must be in [0, 1000]"),
        "{err}"
    );
    let err = refused(|m| m.size = [0.0, 1.0]);
    assert!(err.starts_with("config area.moving_obstacles[0].size[0]:"), "{err}");
    let err = refused(|m| m.waypoints.clear());
    assert!(err.starts_with("config area.moving_obstacles[0].waypoints: must list"), "{err}");
    let err = refused(|m| m.waypoints[0] = [12.0, 10.0]);
    assert_eq!(
        err,
        "config area.moving_obstacles[0].waypoints[0]: the obstacle starts on agent 0 at (12, 10)"
    );
}

#[test]
fn the_rl_obstacle_channel_shows_where_traffic_is_now() {
    use physfield_core::controllers::Steered;
    use physfield_core::stepping::{AgentView, Episodes, FIELD_CHANNELS};
    let mut cfg = standing_in_the_way(1.0);
    cfg.agents.start_positions = Some(vec![[12.0, 15.0]]);
    cfg.area.moving_obstacles[0].waypoints = vec![[2.0, 10.5], [18.0, 10.5]];
    let scn = Scenario::new(cfg).unwrap();
    let view = AgentView { patch: 3, neighbours: 1 };
    let mut eps = Episodes::new(scn, Steered::Field, view, &[1], None).unwrap();
    let obstacles = |eps: &Episodes| eps.field_observation()[3 * 400..4 * 400].to_vec();
    let cell = |x: usize, y: usize| x * 20 + y;
    // The 2 m × 1 m box starts centred at (2, 10.5): over the centres of (1, 10) and (2, 10).
    let start = obstacles(&eps);
    assert_eq!((start[cell(1, 10)], start[cell(7, 10)]), (1.0, 0.0));
    let w = vec![0.0; eps.generators()];
    for _ in 0..3 {
        eps.advance_field(&w, 1.0, "weights").unwrap();
    }
    // 6 s later at 1 m/s it is centred at (8, 10.5), over (7, 10) and (8, 10).
    let now = obstacles(&eps);
    assert_eq!((now[cell(7, 10)], now[cell(8, 10)]), (1.0, 1.0));
    assert_eq!(now[cell(1, 10)], 0.0, "and it has left where it was");
    assert_eq!(FIELD_CHANNELS, 4);
}
