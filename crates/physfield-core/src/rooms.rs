//! Random floor plans (`[area.random_rooms]`, docs/maps.md#floor-plans): rooms by recursive
//! division of the area, a door on each wall of a random spanning tree of the rooms and on
//! a fraction (`loops`) of the other walls between two rooms, the walls as boxes.
//!
//! The room to divide next is the largest one that can be divided; it is cut across its
//! longer side at a uniform place that leaves both parts at least `min_side` across. Walls
//! run along cell centres of the coverage grid, so a wall as thin as a cell still blocks a
//! row of cells; door edges fall on cell edges.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::{Config, Obstacle, RandomRooms, DOOR_MARGIN};

/// Slack on "lies on the same line", metres.
const EPS: f64 = 1e-9;

/// A room, between the centre lines of its walls: [x0, y0, x1, y1].
type Room = [f64; 4];

/// A wall drawn by one division: along x = `at` (vertical) or y = `at`, over [from, to].
struct Wall {
    vertical: bool,
    at: f64,
    from: f64,
    to: f64,
}

/// Where two rooms meet: on which wall line, and where on it a door's centre may go (its
/// margins kept from the walls that end the stretch they share).
struct Meeting {
    rooms: [usize; 2],
    vertical: bool,
    at: f64,
    centres: [f64; 2],
}

/// A door: a gap in the wall along `at`, over [from, from + width].
struct Door {
    vertical: bool,
    at: f64,
    from: f64,
    to: f64,
}

/// One try at a plan of `cfg`'s area: its walls as boxes, or `None` when the draw left
/// rooms that cannot be divided further or met without a door's room.
pub fn draw_plan(cfg: &Config, r: &RandomRooms, rng: &mut ChaCha8Rng) -> Option<Vec<Obstacle>> {
    let (w, h, cell) = (cfg.area.width, cfg.area.height, cfg.coverage.cell);
    let s = r.min_side();
    let count = rng.random_range(r.rooms[0]..=r.rooms[1]);
    let mut rooms: Vec<Room> = vec![[0.0, 0.0, w, h]];
    let mut walls = Vec::new();
    let on_cell_centre = |v: f64| ((v / cell).floor() + 0.5) * cell;
    while rooms.len() < count {
        let divisible = |room: &Room| room[2] - room[0] >= 2.0 * s || room[3] - room[1] >= 2.0 * s;
        let area = |room: &Room| (room[2] - room[0]) * (room[3] - room[1]);
        let pick = (0..rooms.len())
            .filter(|&i| divisible(&rooms[i]))
            .max_by(|&a, &b| area(&rooms[a]).total_cmp(&area(&rooms[b])).then(b.cmp(&a)))?;
        let [x0, y0, x1, y1] = rooms[pick];
        let vertical = if x1 - x0 >= 2.0 * s && y1 - y0 >= 2.0 * s {
            x1 - x0 >= y1 - y0
        } else {
            x1 - x0 >= 2.0 * s
        };
        let (lo, hi) = if vertical { (x0, x1) } else { (y0, y1) };
        let at =
            on_cell_centre(rng.random_range(lo + s..=hi - s)).clamp(lo + s - cell, hi - s + cell);
        let (from, to) = if vertical { (y0, y1) } else { (x0, x1) };
        walls.push(Wall { vertical, at, from, to });
        let (first, second) = if vertical {
            ([x0, y0, at, y1], [at, y0, x1, y1])
        } else {
            ([x0, y0, x1, at], [x0, at, x1, y1])
        };
        rooms[pick] = first;
        rooms.push(second);
    }
    let meetings = meetings(&rooms, r);
    let doors = choose_doors(&meetings, rooms.len(), r, cell, rng)?;
    Some(wall_boxes(&walls, &doors, r.wall))
}

/// Every pair of rooms sharing a stretch of wall long enough for a door and its margins.
fn meetings(rooms: &[Room], r: &RandomRooms) -> Vec<Meeting> {
    let keep = r.wall / 2.0 + DOOR_MARGIN / 2.0 + r.door / 2.0;
    let mut found = Vec::new();
    for a in 0..rooms.len() {
        for b in 0..rooms.len() {
            let (p, q) = (rooms[a], rooms[b]);
            // `a` left of `b`, or below it: each pair once.
            let side = if (p[2] - q[0]).abs() < EPS {
                Some((true, p[2], p[1].max(q[1]), p[3].min(q[3])))
            } else if (p[3] - q[1]).abs() < EPS {
                Some((false, p[3], p[0].max(q[0]), p[2].min(q[2])))
            } else {
                None
            };
            if let Some((vertical, at, lo, hi)) = side {
                if hi - keep > lo + keep + EPS {
                    found.push(Meeting {
                        rooms: [a, b],
                        vertical,
                        at,
                        centres: [lo + keep, hi - keep],
                    });
                }
            }
        }
    }
    found
}

/// Doors on a random spanning tree of the meetings (Kruskal in a shuffled order), then on
/// `loops` of the rest; `None` when the meetings do not join every room.
fn choose_doors(
    meetings: &[Meeting],
    rooms: usize,
    r: &RandomRooms,
    cell: f64,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<Door>> {
    let mut order: Vec<usize> = (0..meetings.len()).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let mut parent: Vec<usize> = (0..rooms).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let (mut tree, mut rest) = (Vec::new(), Vec::new());
    for &m in &order {
        let [a, b] = meetings[m].rooms;
        let (ra, rb) = (root(&mut parent, a), root(&mut parent, b));
        if ra == rb {
            rest.push(m);
        } else {
            parent[ra] = rb;
            tree.push(m);
        }
    }
    if tree.len() + 1 != rooms {
        return None;
    }
    let extra = (r.loops * rest.len() as f64).round() as usize;
    let chosen = tree.into_iter().chain(rest.into_iter().take(extra));
    let mut doors: Vec<Door> = chosen
        .map(|m| {
            let m = &meetings[m];
            let centre = rng.random_range(m.centres[0]..=m.centres[1]);
            let from = ((centre - r.door / 2.0) / cell).round() * cell;
            Door { vertical: m.vertical, at: m.at, from, to: from + r.door }
        })
        .collect();
    doors.sort_by(|a, b| a.from.total_cmp(&b.from));
    Some(doors)
}

/// Each wall as boxes `thickness` thick, cut where its doors are.
fn wall_boxes(walls: &[Wall], doors: &[Door], thickness: f64) -> Vec<Obstacle> {
    let mut boxes = Vec::new();
    for wall in walls {
        let mut start = wall.from;
        let gaps = doors.iter().filter(|d| {
            d.vertical == wall.vertical
                && (d.at - wall.at).abs() < EPS
                && d.from >= wall.from - EPS
                && d.to <= wall.to + EPS
        });
        let mut piece = |a: f64, b: f64| {
            if b - a > EPS {
                let (mid, len) = ((a + b) / 2.0, b - a);
                boxes.push(if wall.vertical {
                    Obstacle::Box { center: [wall.at, mid], size: [thickness, len] }
                } else {
                    Obstacle::Box { center: [mid, wall.at], size: [len, thickness] }
                });
            }
        };
        for gap in gaps {
            piece(start, gap.from);
            start = gap.to;
        }
        piece(start, wall.to);
    }
    boxes
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coverage::CoverageGrid;
    use crate::streams::{stream, STREAM_ROOMS};

    fn config() -> Config {
        let mut cfg = Config::default();
        cfg.area.width = 24.0;
        cfg.area.height = 16.0;
        cfg.coverage.cell = 0.2;
        cfg
    }

    fn plans<'a>(cfg: &'a Config, r: &RandomRooms) -> impl Iterator<Item = Vec<Obstacle>> + 'a {
        let r = r.clone();
        (0..200u64).filter_map(move |seed| draw_plan(cfg, &r, &mut stream(seed, STREAM_ROOMS)))
    }

    #[test]
    fn most_draws_give_a_plan_whose_every_room_is_reachable() {
        let cfg = config();
        let r = RandomRooms::default();
        let drawn: Vec<_> = plans(&cfg, &r).collect();
        assert!(drawn.len() > 150, "{} of 200", drawn.len());
        for walls in &drawn {
            let mut with = cfg.clone();
            with.area.obstacles = walls.clone();
            let grid = CoverageGrid::new(&with);
            assert!(grid.coverable_connected());
            // Walls block cells: a tenth of a 0.2 m wall's length at least.
            assert!(grid.coverable_m2() < 24.0 * 16.0 - 5.0);
        }
    }

    #[test]
    fn a_tree_of_doors_joins_n_rooms_with_n_minus_1_doors_and_loops_add_more() {
        let cfg = config();
        let mut r = RandomRooms { rooms: [6, 6], ..Default::default() };
        let doors = |r: &RandomRooms, seed| {
            let mut rng = stream(seed, STREAM_ROOMS);
            let walls = draw_plan(&cfg, r, &mut rng)?;
            // Each door splits one wall's run into two pieces: pieces − divisions.
            Some(walls.len() - 5)
        };
        for seed in 0..20 {
            if let Some(n) = doors(&r, seed) {
                assert_eq!(n, 5, "seed {seed}");
            }
        }
        r.loops = 1.0;
        assert!((0..20).filter_map(|s| doors(&r, s)).any(|n| n > 5));
    }

    #[test]
    fn walls_keep_their_thickness_and_doors_their_width() {
        let cfg = config();
        let r = RandomRooms { door: 1.4, wall: 0.3, ..Default::default() };
        for walls in plans(&cfg, &r).take(20) {
            for o in &walls {
                let Obstacle::Box { size, center } = o else { unreachable!() };
                assert!(size[0] == 0.3 || size[1] == 0.3, "{size:?}");
                // On a cell centre.
                let across = if size[0] == 0.3 { center[0] } else { center[1] };
                assert!(((across / 0.2).fract() - 0.5).abs() < 1e-9, "{center:?}");
            }
        }
    }
}
