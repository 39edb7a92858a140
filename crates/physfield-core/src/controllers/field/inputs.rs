//! The field controller's policy inputs: every interior generator's value of each input,
//! one input at a time over all generators (docs/model.md#inputs), gathered input-major
//! for one batched network pass.

use super::{distance, squared_distance, FieldController};
use crate::config::{PolicyInput, VISIT_AGE_SCALE, WEIGHT_LIMIT};
use crate::controllers::View;
use crate::controllers::NEIGHBOUR_GRID_FROM;
use crate::neighbours::NeighbourGrid;
use std::sync::Arc;

impl FieldController<'_> {
    /// Covered fraction of generator `i`'s own square (1 when it holds no coverable cell);
    /// on a sensed map, of its cells not known occupied.
    pub(super) fn covered(&self, i: usize, view: &View) -> f64 {
        let cells = view.map.inputs.own_cells.of(i);
        let visits = view.coverage.visits();
        let (done, all) = match view.map_belief {
            None => (cells.iter().filter(|&&c| visits[c] > 0).count(), cells.len()),
            Some(b) => cells
                .iter()
                .filter(|&&c| !b.is_occupied(c))
                .fold((0, 0), |(d, a), &c| (d + usize::from(visits[c] > 0), a + 1)),
        };
        if all == 0 {
            return 1.0;
        }
        done as f64 / all as f64
    }

    /// The target belief's mass in each interior generator's square over the largest
    /// square's, into `out` (zeros without targets, or where the belief holds nothing).
    pub(super) fn target_probability(view: &View, out: &mut [f64]) {
        let Some(belief) = view.target_belief(view.believer) else {
            out.fill(0.0);
            return;
        };
        for (i, o) in out.iter_mut().enumerate() {
            *o = view.map.inputs.own_cells.of(i).iter().map(|&c| belief.probability(c)).sum();
        }
        let max = out.iter().copied().fold(0.0, f64::max);
        if max > 0.0 {
            out.iter_mut().for_each(|o| *o /= max);
        }
    }

    /// The `target_nearby` input: each generator's belief mass within
    /// `policy.neighbourhood`, over the largest (0 without targets).
    fn target_nearby(view: &View, out: &mut [f64]) {
        let Some(belief) = view.target_belief(view.believer) else {
            out.fill(0.0);
            return;
        };
        // The mass before each cell, so a run's mass is one difference.
        let mut before = Vec::with_capacity(view.coverage.visits().len() + 1);
        let mut sum = 0.0;
        before.push(0.0);
        for p in belief.probabilities() {
            sum += p;
            before.push(sum);
        }
        for (i, o) in out.iter_mut().enumerate() {
            let (runs, _) = view.map.inputs.nearby_cells.of(i);
            *o = runs.iter().map(|&[a, b]| before[b as usize] - before[a as usize]).sum();
        }
        let max = out.iter().copied().fold(0.0, f64::max);
        if max > 0.0 {
            out.iter_mut().for_each(|o| *o /= max);
        }
    }

    /// One input of every interior generator, into `out` (one value per generator). Input
    /// by input over all generators, so the distance sums are plain loops the compiler
    /// vectorizes; each generator's sum still adds the agents in their order.
    fn input_column(&mut self, input: PolicyInput, view: &View, out: &mut [f64]) {
        let cfg = &self.scn.config;
        let g = out.len();
        let (xs, ys) = (&self.generators.xs[..g], &self.generators.ys[..g]);
        let working = || view.positions.iter().zip(view.working).filter(|(_, &ok)| ok);
        let n = working().count() as f64;
        // Each working agent's distance to every generator, combined into `out` in turn.
        let per_agent = |out: &mut [f64], combine: fn(f64, f64) -> f64| {
            for (p, _) in working() {
                for ((o, &x), &y) in out.iter_mut().zip(xs).zip(ys) {
                    *o = combine(*o, distance(*p, [x, y]));
                }
            }
        };
        match input {
            // No agent left working: as far as can be.
            PolicyInput::MeanDistance | PolicyInput::NearestDistance if n == 0.0 => out.fill(1.0),
            PolicyInput::MeanDistance => {
                out.fill(0.0);
                per_agent(out, |total, d| total + d);
                out.iter_mut().for_each(|o| *o = *o / n / self.diagonal);
            }
            PolicyInput::NearestDistance => {
                if let Some(grid) = &self.nearest {
                    grid.nearest_each(view.positions, (xs, ys), squared_distance, out);
                } else {
                    out.fill(f64::INFINITY);
                    per_agent(out, f64::min);
                }
                out.iter_mut().for_each(|o| *o /= self.diagonal);
            }
            PolicyInput::PreviousWeight => {
                for (o, &w) in out.iter_mut().zip(&self.generators.weights) {
                    *o = w / WEIGHT_LIMIT;
                }
            }
            PolicyInput::X => out.iter_mut().zip(xs).for_each(|(o, &x)| *o = x / cfg.area.width),
            PolicyInput::Y => out.iter_mut().zip(ys).for_each(|(o, &y)| *o = y / cfg.area.height),
            PolicyInput::Covered => {
                out.iter_mut().enumerate().for_each(|(i, o)| *o = self.covered(i, view))
            }
            PolicyInput::TimeSinceVisit | PolicyInput::VisitAge => {
                let scale = match input {
                    PolicyInput::VisitAge => VISIT_AGE_SCALE,
                    _ => cfg.episode.duration,
                };
                let seen = view.coverage.last_seen();
                for (i, o) in out.iter_mut().enumerate() {
                    let cells = view.map.inputs.own_cells.of(i);
                    let last = cells.iter().map(|&c| seen[c]).fold(f64::NEG_INFINITY, f64::max);
                    *o = ((view.t - last) / scale).min(1.0);
                }
            }
            PolicyInput::UncoveredNearby => {
                // Unsensed cells before each index, so a run's count is one difference; on a
                // sensed map, of the cells not known occupied, counted the same way.
                let visits = view.coverage.visits();
                let free = |c: usize| view.map_belief.is_none_or(|b| !b.is_occupied(c));
                let mut before = Vec::with_capacity(visits.len() + 1);
                let mut free_before = Vec::with_capacity(visits.len() + 1);
                before.push(0u32);
                free_before.push(0u32);
                let (mut open, mut free_so_far) = (0u32, 0u32);
                for (c, &v) in visits.iter().enumerate() {
                    let f = free(c);
                    open += u32::from(v == 0 && f);
                    free_so_far += u32::from(f);
                    before.push(open);
                    free_before.push(free_so_far);
                }
                let count = |prefix: &[u32], runs: &[[u32; 2]]| -> u32 {
                    runs.iter().map(|&[a, b]| prefix[b as usize] - prefix[a as usize]).sum()
                };
                for (i, o) in out.iter_mut().enumerate() {
                    let (runs, cells) = view.map.inputs.nearby_cells.of(i);
                    let open = count(&before, runs);
                    let cells = match view.map_belief {
                        Some(_) => count(&free_before, runs) as usize,
                        None => cells,
                    };
                    *o = if cells == 0 { 0.0 } else { open as f64 / cells as f64 };
                }
            }
            PolicyInput::TargetProbability => Self::target_probability(view, out),
            PolicyInput::TargetNearby => Self::target_nearby(view, out),
            PolicyInput::SecondNearestDistance if n < 2.0 => out.fill(1.0),
            PolicyInput::SecondNearestDistance => {
                // The two smallest distances of each generator, the agents in their order.
                let mut first = vec![f64::INFINITY; g];
                out.fill(f64::INFINITY);
                for (p, _) in working() {
                    for (((o, f), &x), &y) in out.iter_mut().zip(&mut first).zip(xs).zip(ys) {
                        let d = distance(*p, [x, y]);
                        (*f, *o) = if d < *f { (d, *f) } else { (*f, o.min(d)) };
                    }
                }
                out.iter_mut().for_each(|o| *o /= self.diagonal);
            }
            PolicyInput::Known => {
                for (i, o) in out.iter_mut().enumerate() {
                    let cells = view.map.inputs.square_cells.of(i);
                    *o = match view.map_belief {
                        Some(b) if !cells.is_empty() => {
                            cells.iter().filter(|&&c| b.is_known(c)).count() as f64
                                / cells.len() as f64
                        }
                        _ => 1.0,
                    };
                }
            }
            PolicyInput::ObstacleDistance => out.copy_from_slice(match view.map_belief {
                Some(_) => &self.believed[self.slot(view.believer)].obstacle_distance,
                None => &view.map.inputs.obstacle_distance,
            }),
            PolicyInput::Coverable => out.copy_from_slice(match view.map_belief {
                Some(_) => &self.believed[self.slot(view.believer)].coverable,
                None => &view.map.inputs.coverable,
            }),
            PolicyInput::PathNearestDistance => {
                let paths = self.paths(view.map, view.believer);
                out.fill(f64::INFINITY);
                let mut d = std::mem::take(&mut self.distances);
                d.resize(g, 0.0);
                for (p, _) in view.positions.iter().zip(view.working).filter(|(_, &ok)| ok) {
                    paths.distances(*p, &self.generators, &mut self.scratch, &mut d);
                    out.iter_mut().zip(&d).for_each(|(o, &d)| *o = o.min(d));
                }
                self.distances = d;
                out.iter_mut().for_each(|o| *o = (*o / self.diagonal).min(1.0));
            }
            PolicyInput::PathUncovered => {
                let paths = self.paths(view.map, view.believer);
                let grid = view.coverage;
                // Free as the paths know it: coverable, or not known occupied.
                let open = (0..grid.visits().len())
                    .filter(|&c| grid.visits()[c] == 0 && paths.cells.free[c]);
                self.search.run(&paths.cells, open);
                for (i, o) in out.iter_mut().enumerate() {
                    let d = paths
                        .generator_cell(i)
                        .map_or(f64::INFINITY, |c| self.search.metres(c, grid.cell()));
                    *o = (d / self.diagonal).min(1.0);
                }
            }
        }
    }

    /// Every interior generator's inputs into `batch`, input-major.
    pub(super) fn gather_inputs(&mut self, view: &View) {
        let cfg = &self.scn.config;
        let team = view.positions.len();
        if team >= NEIGHBOUR_GRID_FROM && cfg.policy.inputs.contains(&PolicyInput::NearestDistance)
        {
            // Cells about one agent each: a query looks at a few cells whatever the team.
            let cell = (cfg.area.width * cfg.area.height / team as f64)
                .sqrt()
                .max(cfg.field.generator_spacing);
            let grid = self.nearest.get_or_insert_with(NeighbourGrid::default);
            // Over the whole area too, so that every generator lies inside the grid.
            let area = [[0.0, 0.0], [cfg.area.width, cfg.area.height]];
            grid.rebuild_over(view.positions, |j| view.working[j], cell, Some(area));
        }
        let g = self.generators.interior;
        let mut batch = std::mem::take(&mut self.batch);
        // (`max(1)`: a chunk size must be positive; with no generator the batch is empty.)
        let columns = batch.chunks_exact_mut(g.max(1));
        let scn = Arc::clone(&self.scn);
        for (input, column) in scn.config.policy.inputs.iter().zip(columns) {
            self.input_column(*input, view, column);
        }
        self.batch = batch;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, PolicyInput::*};
    use crate::scenario::Scenario;

    /// One agent at (3.5, 4.5) on the default area, every new input asked for.
    fn setup() -> (Arc<Scenario>, [[f64; 2]; 1]) {
        let mut cfg = Config::default();
        cfg.agents.count = 1;
        cfg.policy.inputs = vec![Covered, TimeSinceVisit, NearestDistance, UncoveredNearby];
        cfg.policy.neighbourhood = 1.0;
        (Scenario::new(cfg).unwrap(), [[3.5, 4.5]])
    }

    #[test]
    fn coverage_inputs_match_a_direct_computation() {
        let (scn, at) = setup();
        let mut field = FieldController::new(&scn, None, 0);
        // Generator `i`'s inputs, in order, out of the input-major batch.
        let mut inputs_for = |i: usize, view: &View, out: &mut [f64]| {
            field.gather_inputs(view);
            let g = field.generators.interior;
            out.iter_mut().enumerate().for_each(|(k, o)| *o = field.batch[k * g + i]);
        };
        let mut grid = scn.fixed_map.grid.clone();
        grid.observe(at[0], None, 0.0); // the first step covers the cell under the agent
        let under = 3 * 20 + 4; // generator (and cell) x-major index of (3.5, 4.5)
        let neighbour = 3 * 20 + 5; // the generator just above, never sensed
        let mut out = [0.0; 4];
        for t in [0.0, 6.0, 30.0] {
            let view = View::of_team(0, t, &at, &[true], &grid, &scn.fixed_map);
            inputs_for(under, &view, &mut out);
            assert_eq!(out[0], 1.0, "covered");
            assert_eq!(out[1], t / 120.0, "time_since_visit grows with the elapsed time");
            assert_eq!(out[2], 0.0, "the agent sits on the generator");
            // Cells within 1 m: itself and its four neighbours, of which one is covered.
            assert_eq!(out[3], 4.0 / 5.0, "uncovered_nearby");
            inputs_for(neighbour, &view, &mut out);
            assert_eq!((out[0], out[1]), (0.0, 1.0), "never sensed: uncovered, time 1");
            assert_eq!(out[2], 1.0 / 20f64.hypot(20.0), "one metre from the agent");
        }
        // A failed agent is nobody's nearest.
        let view = View::of_team(0, 1.0, &at, &[false], &grid, &scn.fixed_map);
        inputs_for(under, &view, &mut out);
        assert_eq!(out[2], 1.0);
    }

    #[test]
    fn the_cornering_inputs_read_the_second_agent_and_the_belief_around() {
        let mut cfg = Config::default();
        cfg.agents.count = 3;
        cfg.policy.inputs = vec![SecondNearestDistance, TargetNearby];
        cfg.policy.neighbourhood = 1.0;
        cfg.targets.count = 1;
        let scn = Scenario::new(cfg.clone()).unwrap();
        let mut field = FieldController::new(&scn, None, 0);
        let grid = scn.fixed_map.grid.clone();
        let mut beliefs = crate::targets::TargetBeliefs::of_targets(&cfg, &grid);
        // Three sweeps of the agent at (3.5, 4.5) empty its cell of the belief.
        let miss = crate::targets::Targets::new(&cfg, &grid, 1).unwrap().unwrap().miss_per_step();
        for _ in 0..180 {
            beliefs.sense(&grid, &[[3.5, 4.5]], &[true], miss);
        }
        let at = [[3.5, 4.5], [6.5, 4.5], [3.5, 0.5]];
        let mut view = View::of_team(0, 0.0, &at, &[true, true, false], &grid, &scn.fixed_map);
        view.targets = Some(&beliefs);
        field.gather_inputs(&view);
        let g = field.generators.interior;
        let (under, corner) = (3 * 20 + 4, 19 * 20 + 19);
        let diagonal = 20f64.hypot(20.0);
        // Under agent 0 the second nearest is agent 1, 3 m off; the failed one counts not.
        assert_eq!(field.batch[under], 3.0 / diagonal);
        assert_eq!(field.batch[corner], 16f64.hypot(15.0) / diagonal, "agent 0, after 1");
        // Round the searched cell the belief is one cell short: 4 of 5, against 5 of 5
        // wherever nobody looked.
        let nearby = |i: usize| field.batch[g + i];
        assert_eq!(nearby(10 * 20 + 10), 1.0);
        assert!((nearby(under) - 0.8).abs() < 1e-3, "{}", nearby(under));
        // With one agent working there is no second.
        let view = View::of_team(0, 0.0, &at, &[true, false, false], &grid, &scn.fixed_map);
        field.gather_inputs(&view);
        assert_eq!(field.batch[under], 1.0);
        assert_eq!(field.batch[g + under], 0.0, "no targets in this view");
    }
}

#[cfg(test)]
mod path_tests {
    use super::*;
    use crate::config::{Config, Obstacle, PolicyInput::*};
    use crate::map::Map;
    use crate::scenario::Scenario;

    /// One agent at (3.5, 4.5) in the default area with a 1.2 m wall across x = 10 (y < 16;
    /// the generators at x = 9.5 and 10.5 inside it), the path inputs asked for, 0.5 m cells.
    fn walled() -> (Arc<Scenario>, Map) {
        let mut cfg = Config::default();
        cfg.coverage.cell = 0.5;
        cfg.area.obstacles = vec![Obstacle::Box { center: [10.0, 8.0], size: [1.2, 16.0] }];
        cfg.policy.inputs = vec![PathNearestDistance, PathUncovered, NearestDistance];
        let scn = Scenario::new(cfg.clone()).unwrap();
        let map = Map::new(&cfg, &scn.generators, cfg.area.obstacles.clone());
        (scn, map)
    }

    #[test]
    fn path_inputs_go_round_walls() {
        let (scn, map) = walled();
        let mut field = FieldController::new(&scn, None, 0);
        let mut grid = map.grid.clone();
        let at = [[3.5, 4.5]];
        // Everything left of the wall is covered: the nearest uncovered cell is across it.
        for i in 0..grid.visits().len() {
            if grid.centre_of(i)[0] < 10.0 {
                grid.observe(grid.centre_of(i), None, 0.0);
            }
        }
        let view = View::of_team(0, 0.0, &at, &[true], &grid, &map);
        field.gather_inputs(&view);
        let g = field.generators.interior;
        let input = |k: usize, i: usize| field.batch[k * g + i];
        let diagonal = 20f64.hypot(20.0);
        let index = |x: f64, y: f64| ((x - 0.5) * 20.0 + (y - 0.5)) as usize;
        // Across the wall at (12.5, 4.5): straight 9 m, by path over its top end near 25 m.
        let across = index(12.5, 4.5);
        assert!((input(2, across) * diagonal - 9.0).abs() < 1e-9);
        let path = input(0, across) * diagonal;
        assert!(path > 23.0 && path < 27.0, "{path}");
        // On the agent's side: the straight line.
        assert!((input(0, index(3.5, 9.5)) * diagonal - 5.0).abs() < 1e-9);
        // Uncovered cells: none on this side, so the way to them goes round the wall too.
        assert_eq!(input(1, across), 0.0, "its own cell is uncovered");
        // From the cell (3.75, 4.75) over the wall's end to (10.75, 16.25): about 14.3 m.
        let here = input(1, index(3.5, 4.5)) * diagonal;
        assert!(here > 13.5 && here < 1.09 * 14.2, "{here}");
        // A generator inside the wall has neither path: as far as can be.
        assert_eq!(input(0, index(10.5, 4.5)), 1.0);
        assert_eq!(input(1, index(10.5, 4.5)), 1.0);
    }
}

#[cfg(test)]
mod believed_tests {
    use super::*;
    use crate::config::{Config, Obstacle, PolicyInput::*, SensedObstacles};
    use crate::map::Map;
    use crate::scenario::Scenario;
    use crate::sensing::MapBelief;

    #[test]
    fn on_a_sensed_map_the_obstacle_and_path_inputs_read_the_belief() {
        // The default area, a 1.2 m wall across x = 10 (y < 16), 0.5 m cells, sensed at 3 m.
        let mut cfg = Config::default();
        cfg.coverage.cell = 0.5;
        cfg.area.obstacles = vec![Obstacle::Box { center: [10.0, 8.0], size: [1.2, 16.0] }];
        cfg.policy.inputs = vec![PathNearestDistance, ObstacleDistance, Coverable, Covered];
        cfg.sensing.obstacles = SensedObstacles::Sensed;
        let scn = Scenario::new(cfg.clone()).unwrap();
        let map = Map::new(&cfg, &scn.generators, cfg.area.obstacles.clone());
        let mut field = FieldController::new(&scn, None, 0);
        let mut belief = MapBelief::new(&cfg, &map.grid);
        // The two free cells of the square of the generator at (9.5, 4.5) are covered; its
        // other two lie in the wall.
        let mut grid = map.grid.clone();
        grid.observe([9.25, 4.25], None, 0.0);
        grid.observe([9.25, 4.75], None, 0.0);
        let at = [[3.5, 4.5]];
        let diagonal = 20f64.hypot(20.0);
        let index = |x: f64, y: f64| ((x - 0.5) * 20.0 + (y - 0.5)) as usize;
        let (across, beside, in_wall) = (index(12.5, 4.5), index(8.5, 4.5), index(9.5, 4.5));
        let mut inputs = |step: usize, belief: &MapBelief| {
            let mut view = View::of_team(step, 0.0, &at, &[true], &grid, &map);
            view.map_belief = Some(belief);
            field.renew_believed(&view, true);
            field.gather_inputs(&view);
            let g = field.generators.interior;
            let b = &field.batch;
            [across, beside, in_wall].map(|i| [b[i], b[g + i], b[2 * g + i], b[3 * g + i]])
        };
        // Nothing known: straight lines, the walls of the area, every cell free.
        let [a, b, w] = inputs(0, &belief);
        assert!((a[0] * diagonal - 9.0).abs() < 1e-9, "straight across: {}", a[0] * diagonal);
        assert!((b[1] * diagonal - 4.5).abs() < 1e-9, "to the area's wall");
        assert_eq!(w[2], 1.0, "nothing known occupied");
        assert_eq!(w[3], 0.5, "covered: 2 of the 4 cells not known occupied");
        // The wall's near face seen from along it; the inputs change at the next update.
        for y in 0..20 {
            belief.sense(&map.grid, [8.5, y as f64 + 0.5]);
        }
        let update = scn.steps_per_update;
        // The obstacle and path inputs wait for an update; `covered` reads the belief as is.
        let between = inputs(update - 1, &belief);
        let renewed = |v: [[f64; 4]; 3]| v.map(|x| [x[0], x[1], x[2]]);
        assert_eq!(renewed(between), renewed([a, b, w]), "not renewed between updates");
        assert_eq!(between[2][3], 1.0);
        let [a, b, w] = inputs(update, &belief);
        let path = a[0] * diagonal;
        assert!(path > 23.0 && path < 27.0, "round the wall's end: {path}");
        assert!((b[1] * diagonal - 1.0).abs() < 1e-9, "to the face's cells (the truth: 0.9)");
        assert_eq!(w[2], 0.5, "half its square known occupied");
        assert_eq!(w[3], 1.0, "covered: both cells not known occupied");
    }
}
