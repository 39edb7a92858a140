use super::field::PathField;
use super::grid::{distance, Cells, GridSearch};
use super::kernel::PathScratch;
use super::visibility::{CellMarks, Light, Span, DARK, SEEN};
use crate::config::{Config, Obstacle};
use crate::coverage::CoverageGrid;
use crate::field::Generators;

/// A 20 m square of 0.2 m cells with a wall across x = 10 from y = 0 to y = 16, whose
/// only way round is the 4 m gap at the top.
fn walled() -> (Config, CoverageGrid, Generators) {
    let mut cfg = Config::default();
    cfg.coverage.cell = 0.2;
    cfg.area.obstacles = vec![Obstacle::Box { center: [10.0, 8.0], size: [0.4, 16.0] }];
    let grid = CoverageGrid::new(&cfg);
    (cfg.clone(), grid, Generators::layout(&cfg))
}

/// Which generators lie in one of `cfg`'s obstacles.
fn inside(cfg: &Config, g: &Generators) -> Vec<bool> {
    (0..g.len())
        .map(|i| cfg.area.obstacles.iter().any(|o| o.distance([g.xs[i], g.ys[i]]) < 0.0))
        .collect()
}

fn generator(g: &Generators, at: [f64; 2]) -> usize {
    (0..g.len()).find(|&i| g.xs[i] == at[0] && g.ys[i] == at[1]).unwrap()
}

#[test]
fn an_empty_area_is_straight_lines_everywhere() {
    let mut cfg = Config::default();
    cfg.coverage.cell = 0.5;
    let grid = CoverageGrid::new(&cfg);
    let gens = Generators::layout(&cfg);
    let field = PathField::new(&grid, &gens, &inside(&cfg, &gens));
    assert_eq!(field.corners(), 0);
    let mut s = PathScratch::default();
    let mut out = vec![0.0; gens.len()];
    for p in [[0.3, 0.3], [7.7, 12.1], [19.9, 0.1]] {
        field.distances(p, &gens, &mut s, &mut out);
        for (j, &d) in out.iter().enumerate() {
            assert_eq!(d, distance(p, [gens.xs[j], gens.ys[j]]), "{p:?} to {j}");
        }
        let f = field.force(p, &gens, 1.0, &mut s);
        assert_eq!(f, gens.force(p, 1.0), "the straight kernel, bit for bit");
    }
}

#[test]
fn a_wall_makes_the_path_go_round_it() {
    let (cfg, grid, gens) = walled();
    let field = PathField::new(&grid, &gens, &inside(&cfg, &gens));
    assert!(field.corners() >= 2, "{}", field.corners());
    let mut s = PathScratch::default();
    let mut out = vec![0.0; gens.interior];
    let p = [8.0, 4.0];
    field.distances(p, &gens, &mut s, &mut out);
    // Straight on this side of the wall.
    let same = generator(&gens, [6.5, 10.5]);
    assert_eq!(out[same], distance(p, [6.5, 10.5]));
    // Across the wall: up to its top end (10, 16), then down.
    let across = generator(&gens, [12.5, 4.5]);
    let round = distance(p, [9.8, 16.0]) + distance([10.2, 16.0], [12.5, 4.5]) + 0.4;
    assert!((out[across] - round).abs() < 0.5, "{} against {round}", out[across]);
    assert!(out[across] > distance(p, [12.5, 4.5]) + 10.0);
    // The force of that generator alone points along the first leg: up, toward the gap.
    let mut only = gens.clone();
    only.weights.iter_mut().for_each(|w| *w = 0.0);
    only.weights[across] = -100.0;
    let f = field.force(p, &only, 1.0, &mut s);
    assert!(f[1] > 0.0 && f[1] > 3.0 * f[0].abs(), "{f:?}");
}

#[test]
fn a_believed_field_of_the_whole_map_measures_what_the_known_one_does() {
    let (cfg, grid, gens) = walled();
    let silent = inside(&cfg, &gens);
    let known = PathField::new(&grid, &gens, &silent);
    let believed = PathField::believed(&grid, Cells::of(&grid), &gens, &silent);
    assert_eq!(believed.corners(), known.corners());
    let before = believed.memory();
    let mut s = PathScratch::default();
    let (mut a, mut b) = (vec![0.0; gens.interior], vec![0.0; gens.interior]);
    let mut worst = 0.0f64;
    for p in [[3.1, 3.3], [8.0, 4.0], [9.5, 17.0], [15.0, 2.0], [10.0, 19.0]] {
        known.distances(p, &gens, &mut s, &mut a);
        believed.distances(p, &gens, &mut s, &mut b);
        for (j, (&a, &b)) in a.iter().zip(&b).enumerate() {
            assert_eq!(a.is_finite(), b.is_finite(), "{p:?} to {j}");
            if a.is_finite() {
                worst = worst.max((a - b).abs());
            }
        }
    }
    // The views are swept from the cell, not from the generator: the same to a cell.
    assert!(worst <= grid.cell(), "{worst}");
    assert!(believed.memory() > before, "each cell's view is kept once found");
    assert!(believed.memory_at_most() >= believed.memory());
}

#[test]
fn paths_never_shorter_than_straight_and_within_a_cell_where_seen() {
    let (cfg, grid, gens) = walled();
    let field = PathField::new(&grid, &gens, &inside(&cfg, &gens));
    let mut s = PathScratch::default();
    let mut out = vec![0.0; gens.interior];
    for p in [[3.1, 3.3], [9.5, 17.0], [15.0, 2.0], [10.0, 19.0]] {
        field.distances(p, &gens, &mut s, &mut out);
        for (j, &d) in out.iter().enumerate() {
            let straight = distance(p, [gens.xs[j], gens.ys[j]]);
            assert!(d >= straight - 1e-9, "{p:?} to {j}: {d} < {straight}");
            let blocked = (p[0] - 10.0) * (gens.xs[j] - 10.0) < 0.0 && gens.ys[j] < 16.0;
            if !blocked && p[1] > 16.5 && gens.ys[j] > 16.5 {
                assert!(d - straight <= 0.2, "{p:?} to {j}: {d} against {straight}");
            }
        }
    }
}

#[test]
fn the_grid_search_goes_round_walls_within_8_percent() {
    let (_, grid, _) = walled();
    let cells = Cells::of(&grid);
    let mut search = GridSearch::default();
    let from = cells.index_of([8.0, 4.0]);
    search.run(&cells, [from]);
    // Straight, in the open.
    let open = search.metres(cells.index_of([3.0, 12.0]), 0.2);
    let straight = distance(grid.centre_of(from), grid.centre_of(cells.index_of([3.0, 12.0])));
    assert!(open >= straight - 1e-9 && open <= 1.09 * straight, "{open} against {straight}");
    // Round the wall's top end.
    let across = search.metres(cells.index_of([12.0, 4.0]), 0.2);
    assert!(across > 24.0 && across < 1.09 * 24.3, "{across}");
    // A cell inside the wall is never reached.
    assert_eq!(search.metres(cells.index_of([10.0, 4.0]), 0.2), f64::INFINITY);
}

#[test]
fn a_generator_in_a_wall_has_no_influence() {
    let mut cfg = Config::default();
    cfg.area.obstacles = vec![Obstacle::Box { center: [10.5, 10.5], size: [3.0, 3.0] }];
    let grid = CoverageGrid::new(&cfg);
    let gens = Generators::layout(&cfg);
    let field = PathField::new(&grid, &gens, &inside(&cfg, &gens));
    let inside = generator(&gens, [10.5, 10.5]);
    let mut s = PathScratch::default();
    let mut out = vec![0.0; gens.interior];
    field.distances([2.0, 2.0], &gens, &mut s, &mut out);
    assert_eq!(out[inside], f64::INFINITY);
    let mut only = gens.clone();
    only.weights.iter_mut().for_each(|w| *w = 0.0);
    only.weights[inside] = 100.0;
    assert_eq!(field.force([2.0, 2.0], &only, 1.0, &mut s), [0.0, 0.0]);
}

/// Whether the segment from `a` to `b` keeps `margin` from every obstacle (sampled every
/// 2 cm; a negative margin lets it cut that deep into them).
fn clear(obstacles: &[Obstacle], a: [f64; 2], b: [f64; 2], margin: f64) -> bool {
    let n = (distance(a, b) / 0.02).ceil().max(1.0) as usize;
    (0..=n).all(|i| {
        let t = i as f64 / n as f64;
        let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
        obstacles.iter().all(|o| o.distance(p) >= margin)
    })
}

#[test]
fn sweeps_agree_with_segment_tests_away_from_shadow_edges() {
    let (cfg, grid, _) = walled();
    let cells = Cells::of(&grid);
    let mut light = Light::default();
    for at in [[6.1, 6.1], [11.3, 15.5], [9.5, 18.3]] {
        let source = cells.index_of(at);
        let mut seen = Vec::new();
        cells.sweep(source, &mut light, None, |c| seen.push(c as u32));
        let lit: std::collections::HashSet<u32> = seen.iter().copied().collect();
        let from = grid.centre_of(source);
        let obstacles = &cfg.area.obstacles;
        let mut wrong = 0;
        for c in (0..cells.free.len()).filter(|&c| cells.free[c]) {
            let to = grid.centre_of(c);
            let sight = clear(obstacles, from, to, 0.0);
            // A ray that grazes the wall's end within a cell may go either way.
            let grazes = clear(obstacles, from, to, -0.2) != sight
                || clear(obstacles, from, to, 0.2) != sight;
            if !grazes && sight != lit.contains(&(c as u32)) {
                wrong += 1;
            }
        }
        assert_eq!(wrong, 0, "from {at:?}");
    }
}

/// The sweep as first written, its light kept over the whole map (darkened after): the
/// two-ring sweep must see what it sees, cell for cell and in the same order.
fn map_sized_sweep(
    cells: &Cells,
    source: usize,
    light: &mut Vec<f32>,
    mut seen: impl FnMut(usize),
) {
    let (nx, ny) = (cells.nx as i64, cells.ny as i64);
    light.resize(cells.free.len(), 0.0);
    if source == usize::MAX || !cells.free[source] {
        return; // a generator in an obstacle, or in a blocked cell
    }
    light[source] = 1.0;
    seen(source);
    let (si, sj) = ((source / cells.ny) as i64, (source % cells.ny) as i64);
    let last = si.max(nx - 1 - si).max(sj).max(ny - 1 - sj);
    // Cell `i` lit from `a` (its neighbour one step back along the ray's major axis)
    // and `b` (one step back diagonally), `t` the ray's slope toward `b`; whether lit.
    let mut light_up = |i: i64, a: i64, b: i64, t: f32, brightest: &mut f32| {
        let v = (1.0 - t) * light[a as usize] + t * light[b as usize];
        if v < DARK {
            return false;
        }
        light[i as usize] = v;
        *brightest = brightest.max(v);
        if v >= SEEN {
            seen(i as usize);
        }
        true
    };
    // The lit part of each side of the ring before: rows (bottom, top) by x, corners
    // included; columns (left, right) by y, corners excluded.
    let mut rows = [Span::at(si); 2];
    let mut columns = [Span::EMPTY; 2];
    // [row][column side]: whether the ring before's corner there is lit (the source is
    // every corner of ring 0).
    let mut corners = [[true; 2]; 2];
    let mut reached = 0;
    for r in 1..=last {
        reached = r;
        let inv = 1.0 / r as f32;
        let mut brightest = 0.0f32;
        let before = std::mem::take(&mut corners);
        for (side, (iy, sy)) in [(sj - r, -1), (sj + r, 1)].into_iter().enumerate() {
            let wide = rows[side].widened();
            rows[side] = Span::EMPTY;
            if iy < 0 || iy >= ny {
                continue;
            }
            for ix in wide.lo.max(si - r).max(0)..=wide.hi.min(si + r).min(nx - 1) {
                let i = ix * ny + iy;
                if !cells.free[i as usize] {
                    continue;
                }
                let (sx, ax) = ((ix - si).signum(), (ix - si).abs());
                // A diagonal ray does not squeeze between two blocked cells.
                if ax == r && !cells.is_free(ix - sx, iy) && !cells.is_free(ix, iy - sy) {
                    continue;
                }
                if light_up(i, i - sy, i - sx * ny - sy, ax as f32 * inv, &mut brightest) {
                    rows[side].include(ix);
                    if ax == r {
                        corners[side][usize::from(sx > 0)] = true;
                    }
                }
            }
        }
        for (side, (ix, sx)) in [(si - r, -1), (si + r, 1)].into_iter().enumerate() {
            let mut wide = columns[side].widened();
            // Fed by the ring before's corners on this side, too.
            if before[0][side] {
                wide.include(sj - (r - 1));
            }
            if before[1][side] {
                wide.include(sj + (r - 1));
            }
            columns[side] = Span::EMPTY;
            if ix < 0 || ix >= nx {
                continue;
            }
            for iy in wide.lo.max(sj - r + 1).max(0)..=wide.hi.min(sj + r - 1).min(ny - 1) {
                let i = ix * ny + iy;
                if !cells.free[i as usize] {
                    continue;
                }
                let (sy, ay) = ((iy - sj).signum(), (iy - sj).abs());
                if light_up(i, i - sx * ny, i - sx * ny - sy, ay as f32 * inv, &mut brightest) {
                    columns[side].include(iy);
                }
            }
        }
        if brightest < SEEN {
            break;
        }
    }
    // Dark again: every cell lit lies within the last ring reached (a row at a time).
    let (y0, y1) = ((sj - reached).max(0), (sj + reached).min(ny - 1));
    for ix in (si - reached).max(0)..=(si + reached).min(nx - 1) {
        light[(ix * ny + y0) as usize..=(ix * ny + y1) as usize].fill(0.0);
    }
}

/// Walls of a floor plan of rooms with doors, on 24 × 16 m.
fn rooms() -> Config {
    let mut cfg = Config::default();
    (cfg.area.width, cfg.area.height, cfg.coverage.cell) = (24.0, 16.0, 0.2);
    let wall = |center: [f64; 2], size: [f64; 2]| Obstacle::Box { center, size };
    cfg.area.obstacles = vec![
        wall([6.5, 2.5], [0.2, 5.0]),
        wall([6.5, 11.1], [0.2, 9.8]),
        wall([12.5, 0.8], [0.2, 1.6]),
        wall([12.5, 9.4], [0.2, 13.2]),
        wall([14.95, 6.5], [4.9, 0.2]),
        wall([21.3, 6.5], [5.4, 0.2]),
        Obstacle::Circle { center: [3.0, 13.0], radius: 0.7 },
        Obstacle::Box { center: [18.0, 12.0], size: [1.0, 0.6] },
    ];
    cfg
}

#[test]
fn the_two_ring_sweep_sees_what_a_map_sized_one_does() {
    for cfg in [walled().0, rooms()] {
        let cells = Cells::of(&CoverageGrid::new(&cfg));
        let marked = |c: usize| c % 7 == 0 || c % 11 == 3;
        let marks = CellMarks::new(cells.nx, cells.ny, marked);
        let (mut light, mut map_light) = (Light::default(), Vec::new());
        for source in (0..cells.free.len()).step_by(5) {
            let (mut two_rings, mut map_sized, mut only) = (vec![], vec![], vec![]);
            cells.sweep(source, &mut light, None, |c| two_rings.push(c));
            map_sized_sweep(&cells, source, &mut map_light, |c| map_sized.push(c));
            assert_eq!(two_rings, map_sized, "from {source}");
            cells.sweep(source, &mut light, Some(&marks), |c| only.push(c));
            // The marked cells among those seen (the source is always called first).
            let expected: Vec<usize> = map_sized
                .iter()
                .enumerate()
                .filter(|&(k, &c)| k == 0 || marked(c))
                .map(|(_, &c)| c)
                .collect();
            assert_eq!(only, expected, "from {source}, marked only");
        }
        assert!(light.rings.iter().flatten().all(|&v| v == 0.0), "dark again after");
    }
}
