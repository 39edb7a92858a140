//! One episode's map: its obstacles (the config's fixed ones, plus the walls of a floor
//! plan under `area.random_rooms` and the obstacles under `area.random_obstacles`, drawn
//! from the episode's seed) and what follows from them: the coverage
//! grid's coverable cells, which cells each generator's inputs read, and the generators'
//! obstacle-aware inputs. A config without random obstacles has one map for every episode.

use std::sync::OnceLock;

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::{
    ring_segments, Config, Obstacle, ObstacleKind,
    PolicyInput::{
        self, Coverable, Covered, Known, ObstacleDistance, TargetNearby, TargetProbability,
        TimeSinceVisit, UncoveredNearby, VisitAge,
    },
    RandomObstacles, RandomRooms,
};
use crate::coverage::CoverageGrid;
use crate::error::{Error, Result};
use crate::field::Generators;
use crate::paths::PathField;
use crate::rooms;
use crate::sensing::MapBelief;
use crate::streams::{stream, STREAM_MAP, STREAM_ROOMS};

/// Whole maps drawn before a config's random obstacles are declared impossible.
pub const MAP_ATTEMPTS: usize = 100;
/// Places tried for one obstacle before its map is drawn again.
const PLACE_ATTEMPTS: usize = 100;
/// Slack on "inside the generator's square", metres, for centres on its edge.
const EDGE_SLACK: f64 = 1e-9;

/// One list of cell indices per generator, stored flat: list `i` is
/// `cells[offsets[i]..offsets[i + 1]]`.
#[derive(Clone, Debug, Default)]
pub(crate) struct CellLists {
    offsets: Vec<usize>,
    cells: Vec<usize>,
}

impl CellLists {
    fn build(count: usize, mut cells_of: impl FnMut(usize) -> Vec<usize>) -> Self {
        let mut lists = Self { offsets: vec![0], cells: Vec::new() };
        for i in 0..count {
            lists.cells.extend(cells_of(i));
            lists.offsets.push(lists.cells.len());
        }
        lists
    }

    pub(crate) fn of(&self, i: usize) -> &[usize] {
        &self.cells[self.offsets[i]..self.offsets[i + 1]]
    }
}

/// `CellLists` kept as runs of consecutive cell indices, `[first, end)`: a count over a
/// list is a few differences of a prefix sum, not a look at every cell.
#[derive(Clone, Debug, Default)]
pub(crate) struct CellRuns {
    offsets: Vec<usize>,
    runs: Vec<[u32; 2]>,
    /// Cells in each list.
    counts: Vec<usize>,
}

impl CellRuns {
    fn of_lists(lists: &CellLists) -> Self {
        let mut out = Self { offsets: vec![0], runs: Vec::new(), counts: Vec::new() };
        for i in 0..lists.offsets.len() - 1 {
            let cells = lists.of(i);
            let first_run = out.runs.len();
            for &c in cells {
                let c = c as u32;
                let own = out.runs.len() > first_run;
                match out.runs.last_mut() {
                    Some(run) if own && run[1] == c => run[1] += 1,
                    _ => out.runs.push([c, c + 1]),
                }
            }
            out.offsets.push(out.runs.len());
            out.counts.push(cells.len());
        }
        out
    }

    /// List `i`'s runs and its number of cells.
    pub(crate) fn of(&self, i: usize) -> (&[[u32; 2]], usize) {
        (&self.runs[self.offsets[i]..self.offsets[i + 1]], self.counts[i])
    }
}

/// An episode's obstacles and everything derived from them that its run reads.
#[derive(Clone, Debug)]
pub struct Map {
    /// Every obstacle: the fixed ones first, then the random ones.
    pub obstacles: Vec<Obstacle>,
    /// The empty coverage grid of this map.
    pub(crate) grid: CoverageGrid,
    /// Per interior generator: the coverable cells of its own square (`covered`,
    /// `time_since_visit`, the coverage field); every cell of it on a sensed map.
    pub(crate) own_cells: CellLists,
    /// Per interior generator: every cell of its own square, coverable or not (`known`;
    /// `coverable` on a sensed map).
    pub(crate) square_cells: CellLists,
    /// Per interior generator: the coverable cells within `policy.neighbourhood` (every
    /// cell on a sensed map).
    pub(crate) nearby_cells: CellRuns,
    /// Per interior generator, the `obstacle_distance` input (empty unless asked for, and
    /// on a sensed map).
    pub(crate) obstacle_distance: Vec<f64>,
    /// Per interior generator, the `coverable` input (empty unless asked for, and on a
    /// sensed map).
    pub(crate) coverable: Vec<f64>,
    /// Whether the config reads path distances, and the path field, built on first use
    /// (a config that draws maps never uses the one of its fixed obstacles alone).
    uses_paths: bool,
    paths: OnceLock<PathField>,
}

impl Map {
    /// The map of an area holding `obstacles`, with what the config's inputs and
    /// controller need of it.
    pub fn new(cfg: &Config, generators: &Generators, obstacles: Vec<Obstacle>) -> Self {
        let grid = CoverageGrid::with_obstacles(cfg, &obstacles);
        let uses = |name: PolicyInput| cfg.policy.inputs.contains(&name);
        let field_kind = matches!(
            cfg.controller.kind,
            crate::config::ControllerKind::CoverageField
                | crate::config::ControllerKind::ProbabilityField
        );
        let g = generators.interior;
        let half = cfg.field.generator_spacing / 2.0;
        let at = |i: usize| [generators.xs[i], generators.ys[i]];
        let in_square = |[x, y]: [f64; 2], c: [f64; 2]| {
            (c[0] - x).abs() <= half + EDGE_SLACK && (c[1] - y).abs() <= half + EDGE_SLACK
        };
        // On a sensed map nobody knows which cells are coverable: the lists hold every cell,
        // and the inputs count those not known occupied.
        let truth = !cfg.senses_obstacles();
        let own_cells = if uses(Covered)
            || uses(TimeSinceVisit)
            || uses(VisitAge)
            || uses(TargetProbability)
            || field_kind
            || cfg.field.endgame > 0.0
        {
            CellLists::build(g, |i| {
                let keep = |c| in_square(at(i), c);
                match truth {
                    true => grid.coverable_cells_near(at(i), half + EDGE_SLACK, keep),
                    false => grid.cells_near(at(i), half + EDGE_SLACK, keep),
                }
            })
        } else {
            CellLists::default()
        };
        let square_cells = if uses(Known) || (uses(Coverable) && cfg.senses_obstacles()) {
            CellLists::build(g, |i| {
                grid.cells_near(at(i), half + EDGE_SLACK, |c| in_square(at(i), c))
            })
        } else {
            CellLists::default()
        };
        let r = cfg.policy.neighbourhood;
        let nearby_cells = if uses(UncoveredNearby) || uses(TargetNearby) {
            let lists = CellLists::build(g, |i| {
                let [x, y] = at(i);
                let keep = |c: [f64; 2]| (c[0] - x).powi(2) + (c[1] - y).powi(2) <= r * r;
                match truth {
                    true => grid.coverable_cells_near(at(i), r + EDGE_SLACK, keep),
                    false => grid.cells_near(at(i), r + EDGE_SLACK, keep),
                }
            });
            CellRuns::of_lists(&lists)
        } else {
            CellRuns::default()
        };
        let diagonal = libm::hypot(cfg.area.width, cfg.area.height);
        // On a sensed map the controller computes these from the belief instead.
        let obstacle_distance = if uses(ObstacleDistance) && truth {
            (0..g).map(|i| clearance_at(cfg, &obstacles, at(i)) / diagonal).collect()
        } else {
            Vec::new()
        };
        let coverable = if uses(Coverable) && truth {
            (0..g)
                .map(|i| {
                    let cells = grid.cells_near(at(i), half + EDGE_SLACK, |c| in_square(at(i), c));
                    let open = cells.iter().filter(|&&c| grid.is_coverable(c)).count();
                    if cells.is_empty() {
                        0.0
                    } else {
                        open as f64 / cells.len() as f64
                    }
                })
                .collect()
        } else {
            Vec::new()
        };
        Self {
            obstacles,
            grid,
            own_cells,
            square_cells,
            nearby_cells,
            obstacle_distance,
            coverable,
            uses_paths: cfg.uses_paths(),
            paths: OnceLock::new(),
        }
    }

    /// The `obstacle_distance` and `coverable` inputs of the map as the team believes it
    /// (sensed obstacles, docs/maps.md#unknown-maps) into `distance` and `coverable`, each
    /// left empty unless the config asks for it: the area's walls and the cells known
    /// occupied, each a box one cell across; unknown cells count as free.
    pub(crate) fn believed_obstacle_inputs(
        &self,
        cfg: &Config,
        generators: &Generators,
        belief: &MapBelief,
        distance: &mut Vec<f64>,
        coverable: &mut Vec<f64>,
    ) {
        let g = generators.interior;
        let inputs = &cfg.policy.inputs;
        distance.clear();
        if inputs.contains(&ObstacleDistance) {
            let diagonal = libm::hypot(cfg.area.width, cfg.area.height);
            distance.extend((0..g).map(|i| {
                let at = [generators.xs[i], generators.ys[i]];
                belief.clearance(at, clearance_at(cfg, &[], at)) / diagonal
            }));
        }
        coverable.clear();
        if inputs.contains(&Coverable) {
            coverable.extend((0..g).map(|i| {
                let cells = self.square_cells.of(i);
                let open = cells.iter().filter(|&&c| !belief.is_occupied(c)).count();
                if cells.is_empty() {
                    0.0
                } else {
                    open as f64 / cells.len() as f64
                }
            }));
        }
    }

    /// The coverage grid of this map, nothing sensed yet.
    pub fn grid(&self) -> &CoverageGrid {
        &self.grid
    }

    /// The map's path field to `generators` (the scenario's layout), if its config reads
    /// path distances: built the first time it is asked for.
    pub fn paths(&self, generators: &Generators) -> Option<&PathField> {
        self.uses_paths.then(|| {
            self.paths.get_or_init(|| {
                // Without influence: a generator inside an obstacle, and one of the fixed
                // rings at weight 0 (whose sweep would be spent for nothing).
                let silent: Vec<bool> = (0..generators.len())
                    .map(|i| {
                        let at = [generators.xs[i], generators.ys[i]];
                        let fixed_zero = i >= generators.interior && generators.weights[i] == 0.0;
                        fixed_zero || self.obstacles.iter().any(|o| o.distance(at) < 0.0)
                    })
                    .collect();
                PathField::new(&self.grid, generators, &silent)
            })
        })
    }
}

/// Distance from `p` to the nearest wall or obstacle surface (0 inside an obstacle).
pub fn clearance_at(cfg: &Config, obstacles: &[Obstacle], p: [f64; 2]) -> f64 {
    signed_clearance([cfg.area.width, cfg.area.height], obstacles, p).max(0.0)
}

/// Distance from `p` to the nearest wall of a `[width, height]` area or obstacle surface,
/// negative outside the area or inside an obstacle.
pub fn signed_clearance([w, h]: [f64; 2], obstacles: &[Obstacle], p: [f64; 2]) -> f64 {
    let walls = p[0].min(w - p[0]).min(p[1]).min(h - p[1]);
    obstacles.iter().fold(walls, |d, o| d.min(o.distance(p)))
}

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

    #[test]
    fn obstacle_inputs_match_a_direct_computation() {
        use crate::config::PolicyInput::{Coverable, ObstacleDistance};
        let mut cfg = Config::default();
        cfg.policy.inputs = vec![ObstacleDistance, Coverable];
        let obstacles = vec![
            Obstacle::Box { center: [5.0, 5.0], size: [2.0, 2.0] },
            Obstacle::Circle { center: [15.0, 12.0], radius: 1.2 },
        ];
        let gens = Generators::layout(&cfg);
        let map = Map::new(&cfg, &gens, obstacles);
        let diagonal = 20f64.hypot(20.0);
        let index = |x: f64, y: f64| ((x - 0.5) as usize) * 20 + (y - 0.5) as usize;
        // Inside the box: no distance, no coverable cell.
        assert_eq!(map.obstacle_distance[index(4.5, 4.5)], 0.0);
        assert_eq!(map.coverable[index(4.5, 4.5)], 0.0);
        // (7.5, 5.5): 1.5 m right of the box; its wall is 7.5 m away.
        assert!((map.obstacle_distance[index(7.5, 5.5)] - 1.5 / diagonal).abs() < 1e-15);
        assert_eq!(map.coverable[index(7.5, 5.5)], 1.0);
        // (0.5, 10.5): half a metre from the left wall, nearest of all.
        assert!((map.obstacle_distance[index(0.5, 10.5)] - 0.5 / diagonal).abs() < 1e-15);
        // (15.5, 12.5): its centre lies inside the circle.
        assert_eq!(map.coverable[index(15.5, 12.5)], 0.0);
        assert_eq!(map.obstacle_distance[index(15.5, 12.5)], 0.0);
        // (17.5, 12.5): the circle's surface is 2.5 − 1.2 m away.
        let expected = (2.5f64.hypot(0.5) - 1.2) / diagonal;
        assert!((map.obstacle_distance[index(17.5, 12.5)] - expected).abs() < 1e-15);
    }
}
