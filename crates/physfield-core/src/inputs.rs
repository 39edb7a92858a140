//! What the policy inputs read of a map, precomputed once per map. Each input declares
//! what it needs (`Needs::of_input`, one arm per input: the compiler asks for a new
//! input's), and so does a controller that reads each generator's square (the registry's
//! `reads_squares`); `InputCells` builds just that: per interior generator, the cells of
//! its square and of its neighbourhood, and its obstacle inputs on the map as known.

use crate::config::{clearance_at, Config, Obstacle, PolicyInput};
use crate::coverage::CoverageGrid;
use crate::field::Generators;
use crate::sensing::MapBelief;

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

/// What a config's inputs and controller read precomputed of each map.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Needs {
    /// The coverable cells of each generator's own square (every cell, on a sensed map).
    pub(crate) own_cells: bool,
    /// Every cell of each generator's own square, coverable or not.
    pub(crate) square_cells: bool,
    /// The coverable cells within `policy.neighbourhood` (every cell, on a sensed map).
    pub(crate) nearby_cells: bool,
    /// The `obstacle_distance` input on the map as known.
    pub(crate) obstacle_distance: bool,
    /// The `coverable` input on the map as known.
    pub(crate) coverable: bool,
}

impl Needs {
    /// What `input` reads precomputed, on a map known in advance or (`sensed`) one sensed
    /// in flight, where the obstacle inputs come from the belief instead.
    pub(crate) fn of_input(input: PolicyInput, sensed: bool) -> Self {
        use PolicyInput::*;
        let none = Self::default();
        match input {
            Covered | TimeSinceVisit | VisitAge | TargetProbability => {
                Self { own_cells: true, ..none }
            }
            Known => Self { square_cells: true, ..none },
            UncoveredNearby | TargetNearby => Self { nearby_cells: true, ..none },
            ObstacleDistance => Self { obstacle_distance: !sensed, ..none },
            Coverable => Self { coverable: !sensed, square_cells: sensed, ..none },
            MeanDistance
            | NearestDistance
            | SecondNearestDistance
            | PreviousWeight
            | X
            | Y
            | PathNearestDistance
            | PathUncovered => none,
        }
    }

    /// A config's: its inputs', its controller's and the end game's (which reads each
    /// square's coverage).
    pub(crate) fn of(cfg: &Config) -> Self {
        let sensed = cfg.senses_obstacles();
        let squares = cfg.controller.kind.info().reads_squares || cfg.field.endgame > 0.0;
        let start = Self { own_cells: squares, ..Self::default() };
        cfg.policy.inputs.iter().map(|&i| Self::of_input(i, sensed)).fold(start, |a, b| Self {
            own_cells: a.own_cells || b.own_cells,
            square_cells: a.square_cells || b.square_cells,
            nearby_cells: a.nearby_cells || b.nearby_cells,
            obstacle_distance: a.obstacle_distance || b.obstacle_distance,
            coverable: a.coverable || b.coverable,
        })
    }
}

/// Per interior generator, what its inputs read of one map (each empty unless `Needs`
/// asks for it).
#[derive(Clone, Debug, Default)]
pub(crate) struct InputCells {
    /// The coverable cells of its own square (`covered`, `time_since_visit`, the coverage
    /// field); every cell of it on a sensed map.
    pub(crate) own_cells: CellLists,
    /// Every cell of its own square, coverable or not (`known`; `coverable` on a sensed
    /// map).
    pub(crate) square_cells: CellLists,
    /// The coverable cells within `policy.neighbourhood` (every cell on a sensed map).
    pub(crate) nearby_cells: CellRuns,
    /// The `obstacle_distance` input (not on a sensed map).
    pub(crate) obstacle_distance: Vec<f64>,
    /// The `coverable` input (not on a sensed map).
    pub(crate) coverable: Vec<f64>,
}

impl InputCells {
    /// What `cfg`'s inputs and controller read of the map of `grid` and `obstacles`.
    pub(crate) fn new(
        cfg: &Config,
        generators: &Generators,
        grid: &CoverageGrid,
        obstacles: &[Obstacle],
    ) -> Self {
        let needs = Needs::of(cfg);
        let g = generators.interior;
        let half = cfg.field.generator_spacing / 2.0;
        let at = |i: usize| [generators.xs[i], generators.ys[i]];
        let in_square = |[x, y]: [f64; 2], c: [f64; 2]| {
            (c[0] - x).abs() <= half + EDGE_SLACK && (c[1] - y).abs() <= half + EDGE_SLACK
        };
        // On a sensed map nobody knows which cells are coverable: the lists hold every cell,
        // and the inputs count those not known occupied.
        let truth = !cfg.senses_obstacles();
        let own_cells = if needs.own_cells {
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
        let square_cells = if needs.square_cells {
            CellLists::build(g, |i| {
                grid.cells_near(at(i), half + EDGE_SLACK, |c| in_square(at(i), c))
            })
        } else {
            CellLists::default()
        };
        let r = cfg.policy.neighbourhood;
        let nearby_cells = if needs.nearby_cells {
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
        // On a sensed map the controller computes these from the belief instead (`needs`).
        let obstacle_distance = if needs.obstacle_distance {
            (0..g).map(|i| clearance_at(cfg, obstacles, at(i)) / diagonal).collect()
        } else {
            Vec::new()
        };
        let coverable = if needs.coverable {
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
        Self { own_cells, square_cells, nearby_cells, obstacle_distance, coverable }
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
        if inputs.contains(&PolicyInput::ObstacleDistance) {
            let diagonal = libm::hypot(cfg.area.width, cfg.area.height);
            distance.extend((0..g).map(|i| {
                let at = [generators.xs[i], generators.ys[i]];
                belief.clearance(at, clearance_at(cfg, &[], at)) / diagonal
            }));
        }
        coverable.clear();
        if inputs.contains(&PolicyInput::Coverable) {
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
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ControllerKind, SensedObstacles};

    #[test]
    fn a_map_keeps_only_what_the_inputs_and_the_controller_read() {
        let mut cfg = Config::default();
        assert_eq!(Needs::of(&cfg), Needs::default(), "the paper's inputs read no cell list");
        cfg.controller.kind = ControllerKind::CoverageField;
        assert_eq!(Needs::of(&cfg), Needs { own_cells: true, ..Needs::default() });
        cfg.controller.kind = ControllerKind::Physfield;
        cfg.policy.inputs = vec![PolicyInput::Coverable, PolicyInput::ObstacleDistance];
        assert_eq!(
            Needs::of(&cfg),
            Needs { obstacle_distance: true, coverable: true, ..Needs::default() }
        );
        // Sensed: the obstacle inputs come from the belief, over each square's cells.
        cfg.sensing.obstacles = SensedObstacles::Sensed;
        assert_eq!(Needs::of(&cfg), Needs { square_cells: true, ..Needs::default() });
        let grid = CoverageGrid::new(&cfg);
        let cells = InputCells::new(&cfg, &Generators::layout(&cfg), &grid, &[]);
        assert!(cells.own_cells.offsets.is_empty() && cells.obstacle_distance.is_empty());
        assert_eq!(cells.square_cells.offsets.len(), Generators::layout(&cfg).interior + 1);
    }
}
