//! An episode's obstacles drawn from its seed: the config's fixed ones, a floor plan's walls
//! (`rooms.rs`) under `area.random_rooms`, and random obstacles under
//! `area.random_obstacles`, the whole map drawn again until every coverable cell connects.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::{ring_segments, Config, Obstacle, ObstacleKind, RandomObstacles, RandomRooms};
use crate::coverage::CoverageGrid;
use crate::error::{Error, Result};
use crate::rooms;
use crate::streams::{stream, STREAM_MAP, STREAM_ROOMS};

/// Whole maps drawn before a config's random obstacles are declared impossible.
pub const MAP_ATTEMPTS: usize = 100;
/// Places tried for one obstacle before its map is drawn again.
const PLACE_ATTEMPTS: usize = 100;

/// The obstacles of episode `seed`: the config's fixed ones; then, under
/// `area.random_rooms`, the walls of a floor plan drawn from the seed's own stream; then,
/// under `area.random_obstacles`, obstacles drawn from another, until every coverable cell
/// connects to every other (a flood fill on the coverage grid).
pub fn draw_obstacles(cfg: &Config, seed: u64) -> Result<Vec<Obstacle>> {
    let mut fixed = cfg.area.obstacles.clone();
    if let Some(r) = &cfg.area.random_rooms {
        fixed.extend(draw_rooms(cfg, r, seed)?);
    }
    let Some(r) = &cfg.area.random_obstacles else {
        return Ok(fixed);
    };
    let mut rng = stream(seed, STREAM_MAP);
    for _ in 0..MAP_ATTEMPTS {
        if let Some(obstacles) = try_map(cfg, &fixed, r, &mut rng) {
            if CoverageGrid::with_obstacles(cfg, &obstacles).coverable_connected() {
                return Ok(obstacles);
            }
        }
    }
    let ([lo, hi], [s0, s1]) = (r.count, r.size);
    Err(Error::config(
        "area.random_obstacles",
        format!(
            "no map of {lo} to {hi} obstacles of {s0} to {s1} m, {} m apart, with every free \
             cell reachable, in {MAP_ATTEMPTS} tries",
            r.clearance
        ),
    ))
}

/// A floor plan's walls for episode `seed`, drawn until every room is reachable with the
/// config's fixed obstacles in place.
fn draw_rooms(cfg: &Config, r: &RandomRooms, seed: u64) -> Result<Vec<Obstacle>> {
    let mut rng = stream(seed, STREAM_ROOMS);
    for _ in 0..MAP_ATTEMPTS {
        if let Some(walls) = rooms::draw_plan(cfg, r, &mut rng) {
            let all: Vec<Obstacle> = cfg.area.obstacles.iter().chain(&walls).cloned().collect();
            if CoverageGrid::with_obstacles(cfg, &all).coverable_connected() {
                return Ok(walls);
            }
        }
    }
    Err(Error::config(
        "area.random_rooms",
        format!(
            "no plan of {} to {} rooms with {} m doors and every room reachable in \
             {MAP_ATTEMPTS} tries",
            r.rooms[0], r.rooms[1], r.door
        ),
    ))
}

/// One try at a map: the `fixed` obstacles and a drawn count of random ones, each placed
/// within `PLACE_ATTEMPTS` tries or the map is given up.
fn try_map(
    cfg: &Config,
    fixed: &[Obstacle],
    r: &RandomObstacles,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<Obstacle>> {
    let mut obstacles = fixed.to_vec();
    let count = rng.random_range(r.count[0]..=r.count[1]);
    for _ in 0..count {
        let placed = (0..PLACE_ATTEMPTS).find_map(|_| {
            let o = draw_one(cfg, r, rng)?;
            let starts = cfg.agents.start_positions.as_deref().unwrap_or_default();
            let clear_of_starts =
                starts.iter().all(|p| o.distance(*p) >= cfg.agents.radius + r.clearance);
            let apart = obstacles.iter().all(|q| gap(&o, q) >= r.clearance);
            (apart && clear_of_starts).then_some(o)
        })?;
        obstacles.push(placed);
    }
    Some(obstacles)
}

/// One obstacle of a drawn kind and size, at a uniform place at least `clearance` from
/// the walls; `None` when that size leaves no such place.
fn draw_one(cfg: &Config, r: &RandomObstacles, rng: &mut ChaCha8Rng) -> Option<Obstacle> {
    let kind = r.kinds[rng.random_range(0..r.kinds.len())];
    let mut size = || rng.random_range(r.size[0]..=r.size[1]);
    let half = match kind {
        ObstacleKind::Box => [size() / 2.0, size() / 2.0],
        ObstacleKind::Circle => [size() / 2.0; 2],
    };
    let (w, h, c) = (cfg.area.width, cfg.area.height, r.clearance);
    let (x0, x1, y0, y1) = (c + half[0], w - c - half[0], c + half[1], h - c - half[1]);
    if x0 > x1 || y0 > y1 {
        return None;
    }
    let center = [rng.random_range(x0..=x1), rng.random_range(y0..=y1)];
    Some(match kind {
        ObstacleKind::Box => Obstacle::Box { center, size: [2.0 * half[0], 2.0 * half[1]] },
        ObstacleKind::Circle => Obstacle::Circle { center, radius: half[0] },
    })
}

/// The free gap between two obstacles (negative when they overlap).
pub fn gap(a: &Obstacle, b: &Obstacle) -> f64 {
    match (a, b) {
        (Obstacle::Circle { center, radius }, other)
        | (other, Obstacle::Circle { center, radius }) => other.distance(*center) - radius,
        (Obstacle::Box { center: ca, size: sa }, Obstacle::Box { center: cb, size: sb }) => {
            let gx = (ca[0] - cb[0]).abs() - (sa[0] + sb[0]) / 2.0;
            let gy = (ca[1] - cb[1]).abs() - (sa[1] + sb[1]) / 2.0;
            if gx < 0.0 && gy < 0.0 {
                gx.max(gy)
            } else {
                libm::hypot(gx.max(0.0), gy.max(0.0))
            }
        }
        // A polygon and a box or polygon: apart, the nearest points of two rings are a
        // vertex of one and a point of the other; crossing rings overlap.
        (a, b) => {
            let (ra, rb) = (a.ring(), b.ring());
            if rings_cross(&ra, &rb) {
                return -f64::MIN_POSITIVE;
            }
            let from_a = ra.iter().map(|&v| b.distance(v)).fold(f64::INFINITY, f64::min);
            let from_b = rb.iter().map(|&v| a.distance(v)).fold(f64::INFINITY, f64::min);
            from_a.min(from_b)
        }
    }
}

/// Whether a segment of one ring crosses a segment of the other.
fn rings_cross(a: &[[f64; 2]], b: &[[f64; 2]]) -> bool {
    let side = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    ring_segments(a).any(|(p, q)| {
        ring_segments(b).any(|(r, s)| {
            side(p, q, r) * side(p, q, s) < 0.0 && side(r, s, p) * side(r, s, q) < 0.0
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::clearance_at;

    fn random_config() -> Config {
        let mut cfg = Config::default();
        cfg.area.random_obstacles = Some(RandomObstacles::default());
        cfg
    }

    #[test]
    fn the_same_seed_gives_the_same_map_and_another_seed_another() {
        let cfg = random_config();
        let a = draw_obstacles(&cfg, 3).unwrap();
        assert_eq!(a, draw_obstacles(&cfg, 3).unwrap());
        assert_ne!(a, draw_obstacles(&cfg, 4).unwrap());
    }

    #[test]
    fn maps_keep_their_count_kinds_sizes_and_clearance() {
        let mut cfg = random_config();
        cfg.area.obstacles.push(Obstacle::Box { center: [10.0, 10.0], size: [2.0, 2.0] });
        let r = cfg.area.random_obstacles.clone().unwrap();
        for seed in 0..200 {
            let map = draw_obstacles(&cfg, seed).unwrap();
            assert_eq!(map[0], cfg.area.obstacles[0], "fixed obstacles come first");
            let drawn = &map[1..];
            assert!((1..=4).contains(&drawn.len()), "seed {seed}: {} obstacles", drawn.len());
            for (i, o) in map.iter().enumerate() {
                for q in &map[..i] {
                    assert!(gap(o, q) >= r.clearance - 1e-12, "seed {seed}: {o:?} {q:?}");
                }
                let inside = |p: [f64; 2]| clearance_at(&cfg, &[], p) >= r.clearance - 1e-12;
                assert!(
                    inside(o.nearest_point([0.0, 0.0])) && inside(o.nearest_point([20.0, 20.0]))
                );
            }
            for o in drawn {
                let sides = match o {
                    Obstacle::Box { size, .. } => *size,
                    Obstacle::Circle { radius, .. } => [2.0 * radius; 2],
                    Obstacle::Polygon { .. } => {
                        unreachable!("random obstacles are boxes and circles")
                    }
                };
                assert!(sides.iter().all(|s| (1.0..=6.0).contains(s)), "seed {seed}: {o:?}");
            }
            let grid = CoverageGrid::with_obstacles(&cfg, &map);
            assert!(grid.coverable_connected(), "seed {seed}");
        }
    }

    #[test]
    fn only_the_kinds_asked_for_are_drawn() {
        let mut cfg = random_config();
        cfg.area.random_obstacles.as_mut().unwrap().kinds = vec![ObstacleKind::Circle];
        for seed in 0..20 {
            let map = draw_obstacles(&cfg, seed).unwrap();
            assert!(map.iter().all(|o| matches!(o, Obstacle::Circle { .. })));
        }
    }

    #[test]
    fn a_map_that_cannot_be_drawn_is_named() {
        let mut cfg = random_config();
        let r = cfg.area.random_obstacles.as_mut().unwrap();
        // At most 16 such obstacles fit; 20 pass the quick check of their total area.
        r.count = [20, 20];
        r.size = [3.0, 3.0];
        cfg.validate().unwrap();
        let err = draw_obstacles(&cfg, 0).unwrap_err().to_string();
        assert!(err.starts_with("config area.random_obstacles: no map of 20 to 20"), "{err}");
    }

    #[test]
    fn a_walled_off_region_fails_the_flood_fill() {
        let mut cfg = Config::default();
        // A wall across the area, from edge to edge: two regions.
        cfg.area.obstacles.push(Obstacle::Box { center: [10.0, 10.0], size: [20.0, 2.0] });
        assert!(!CoverageGrid::new(&cfg).coverable_connected());
        cfg.area.obstacles[0] = Obstacle::Box { center: [9.0, 10.0], size: [18.0, 2.0] };
        assert!(CoverageGrid::new(&cfg).coverable_connected());
    }

    #[test]
    fn the_gap_between_obstacles_is_their_free_distance() {
        let b = |x: f64, y: f64| Obstacle::Box { center: [x, y], size: [2.0, 2.0] };
        let c = |x: f64, y: f64| Obstacle::Circle { center: [x, y], radius: 1.0 };
        assert!((gap(&b(0.0, 0.0), &b(5.0, 0.0)) - 3.0).abs() < 1e-12);
        assert!((gap(&b(0.0, 0.0), &b(5.0, 6.0)) - 5.0).abs() < 1e-12);
        assert!(gap(&b(0.0, 0.0), &b(1.0, 0.5)) < 0.0);
        assert!((gap(&c(0.0, 0.0), &c(0.0, 5.0)) - 3.0).abs() < 1e-12);
        assert!((gap(&b(0.0, 0.0), &c(4.0, 0.0)) - 2.0).abs() < 1e-12);
        assert!((gap(&c(4.0, 0.0), &b(0.0, 0.0)) - 2.0).abs() < 1e-12);
    }
}
