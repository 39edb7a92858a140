//! Maps not known in advance (`sensing.obstacles = "sensed"`, docs/maps.md#unknown-maps):
//! the team's belief of which coverage cells are free and which are occupied, learnt as a
//! 2-D lidar would. A cell becomes known when its centre lies within `sensing.range` of a
//! working agent and in its line of sight on the coverage grid: the straight line from the
//! agent to the centre crosses no occupied cell before it. An occupied cell it reaches is
//! seen (and stops the line); what lies behind stays unknown. Cells are occupied when the
//! true map puts an obstacle over their centre (the coverage grid's own test), and walls
//! are always known. Planning treats unknown cells as free.

use crate::config::{Config, Obstacle};
use crate::coverage::CoverageGrid;

/// What is believed of one cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Known {
    Unknown,
    Free,
    Occupied,
}

/// The team's map belief, one state per coverage cell (x-major).
#[derive(Clone, Debug)]
pub struct MapBelief {
    state: Vec<Known>,
    cells: (usize, usize),
    cell: f64,
    range: f64,
    known: usize,
    /// Bumped whenever a cell becomes known: what a controller's cache is checked by.
    version: u64,
    /// The occupied cells, in the order they became known.
    occupied: Vec<usize>,
    /// For a cell not yet seen, the occupied cell that last hid it from an agent
    /// (`NOT_HIDDEN`: none yet).
    hidden_by: Vec<u32>,
    /// Per column (x), a bit per cell (y) still unknown, `column_words` words a column: a
    /// look passes the known cells over a word at a time.
    unknown: Vec<u64>,
    column_words: usize,
}

const NOT_HIDDEN: u32 = u32::MAX;
/// Relative room the squared-distance test leaves to `hypot`: far more than the rounding
/// of either.
const RANGE_HAIR: f64 = 1e-9;

impl MapBelief {
    /// Nothing known yet, on the grid of `truth` (the episode's true map).
    pub fn new(cfg: &Config, truth: &CoverageGrid) -> Self {
        let n = truth.cells_x * truth.cells_y;
        let column_words = truth.cells_y.div_ceil(64);
        let mut column = vec![u64::MAX; column_words];
        if truth.cells_y % 64 != 0 {
            column[column_words - 1] = (1 << (truth.cells_y % 64)) - 1;
        }
        Self {
            state: vec![Known::Unknown; n],
            cells: (truth.cells_x, truth.cells_y),
            cell: truth.cell(),
            range: cfg.sensing.range,
            known: 0,
            version: 0,
            occupied: Vec::new(),
            hidden_by: vec![NOT_HIDDEN; n],
            unknown: column.repeat(truth.cells_x),
            column_words,
        }
    }

    /// An agent at `p` looks round: every cell within range and in sight becomes known.
    pub fn sense(&mut self, truth: &CoverageGrid, p: [f64; 2]) {
        let here = truth.index_at(p);
        self.learn(here, truth.is_coverable(here));
        // Known cells are passed over first: after the first looks most cells in range are
        // known, and the distance and the line of sight are the cost.
        let (nx, ny) = self.cells;
        let index = |v: f64, n: usize| ((v / self.cell).max(0.0) as usize).min(n - 1);
        let (x0, x1) = (index(p[0] - self.range, nx), index(p[0] + self.range, nx));
        let (y0, y1) = (index(p[1] - self.range, ny), index(p[1] + self.range, ny));
        for ix in x0..=x1 {
            for word in y0 / 64..=y1 / 64 {
                // The unknown cells of this word within y0..=y1, ascending.
                let (lo, hi) = (y0.max(64 * word) - 64 * word, y1.min(64 * word + 63) - 64 * word);
                let within = (u64::MAX >> (63 - hi)) & (u64::MAX << lo);
                let mut unknown = self.unknown[ix * self.column_words + word] & within;
                while unknown != 0 {
                    let iy = 64 * word + unknown.trailing_zeros() as usize;
                    unknown &= unknown - 1;
                    let i = ix * ny + iy;
                    let c = truth.cell_centre(ix, iy);
                    if self.within_range(p, c) && self.in_sight(truth, p, i, c) {
                        self.learn(i, truth.is_coverable(i));
                    }
                }
            }
        }
    }

    fn learn(&mut self, i: usize, free: bool) {
        if self.state[i] == Known::Unknown {
            self.state[i] = if free { Known::Free } else { Known::Occupied };
            let (ix, iy) = (i / self.cells.1, i % self.cells.1);
            self.unknown[ix * self.column_words + iy / 64] &= !(1 << (iy % 64));
            if !free {
                self.occupied.push(i);
            }
            self.known += 1;
            self.version += 1;
        }
    }

    /// Whether `c` lies within range of `p` (`hypot(c − p) <= range`): the squared distance
    /// settles all but the cases within a hair of the range, which `hypot` settles as
    /// before, so no cell's answer changes.
    fn within_range(&self, p: [f64; 2], c: [f64; 2]) -> bool {
        let (dx, dy) = (c[0] - p[0], c[1] - p[1]);
        let squared = dx * dx + dy * dy;
        let r2 = self.range * self.range;
        if squared > r2 * (1.0 + RANGE_HAIR) {
            false
        } else if squared < r2 * (1.0 - RANGE_HAIR) {
            true
        } else {
            libm::hypot(dx, dy) <= self.range
        }
    }

    /// Whether the line from `p` to cell `i`'s centre `c` crosses no occupied cell before it
    /// (sampled every quarter cell). The answer does not depend on the order the samples
    /// are looked at, so they are looked at outward from the one nearest the cell that last
    /// hid `i`: a cell hidden behind a wall stays unknown and is asked about again at every
    /// look, and the same wall nearly always hides it again.
    fn in_sight(&mut self, truth: &CoverageGrid, p: [f64; 2], i: usize, c: [f64; 2]) -> bool {
        let length = libm::hypot(c[0] - p[0], c[1] - p[1]);
        let samples = (length / (self.cell / 4.0)).ceil() as usize;
        let hides = |k: usize| {
            let f = k as f64 / samples as f64;
            let j = truth.index_at([p[0] + f * (c[0] - p[0]), p[1] + f * (c[1] - p[1])]);
            (j != i && !truth.is_coverable(j)).then_some(j)
        };
        if samples <= 1 {
            return true; // no sample between the agent and the centre
        }
        // Outward from the sample nearest the last hider (from the agent when none yet).
        let k = match self.hidden_by[i] {
            NOT_HIDDEN => 1,
            j => {
                let o = truth.centre_of(j as usize);
                let along = ((o[0] - p[0]) * (c[0] - p[0]) + (o[1] - p[1]) * (c[1] - p[1]))
                    / (length * length);
                (along * samples as f64).round().clamp(1.0, (samples - 1) as f64) as usize
            }
        };
        let outward = (0..samples).flat_map(|d| [k + d, k.wrapping_sub(d)]).skip(1);
        match outward.filter(|&m| (1..samples).contains(&m)).find_map(hides) {
            Some(j) => {
                self.hidden_by[i] = j as u32;
                false
            }
            None => true,
        }
    }

    /// Takes in what `other` (a teammate's belief of the same map) knows and this one does
    /// not, cell by cell in index order. Commutative and idempotent in what is known.
    pub fn merge_from(&mut self, other: &MapBelief) {
        for (i, &theirs) in other.state.iter().enumerate() {
            if theirs != Known::Unknown && self.state[i] == Known::Unknown {
                self.learn(i, theirs == Known::Free);
            }
        }
    }

    /// Bytes a message spends on this belief: two bits per cell (known, occupied).
    pub fn message_bytes(&self) -> u64 {
        self.state.len().div_ceil(4) as u64
    }

    /// The fraction of the map's cells the team knows.
    pub fn known_fraction(&self) -> f64 {
        self.known as f64 / self.state.len() as f64
    }

    /// Whether cell `i` is known to be occupied.
    pub fn is_occupied(&self, i: usize) -> bool {
        self.state[i] == Known::Occupied
    }

    /// Whether cell `i` is known (free or occupied).
    pub fn is_known(&self, i: usize) -> bool {
        self.state[i] != Known::Unknown
    }

    /// Changes whenever a cell becomes known.
    pub fn version(&self) -> u64 {
        self.version
    }

    /// The occupied cells found after the first `seen`, in the order found.
    pub fn occupied_since(&self, seen: usize) -> &[usize] {
        &self.occupied[seen.min(self.occupied.len())..]
    }

    /// Cell `i` as an obstacle: a box one cell across.
    pub fn cell_box(&self, i: usize) -> Obstacle {
        let ny = self.cells.1;
        let center = [((i / ny) as f64 + 0.5) * self.cell, ((i % ny) as f64 + 0.5) * self.cell];
        Obstacle::Box { center, size: [self.cell, self.cell] }
    }

    /// The distance from `p` to the nearest cell known occupied (a box one cell across), or
    /// `bound` when none lies nearer: a search ring by ring outward from `p`'s cell, which
    /// stops once a ring can hold nothing nearer.
    pub fn clearance(&self, p: [f64; 2], bound: f64) -> f64 {
        let (nx, ny) = (self.cells.0 as i64, self.cells.1 as i64);
        let h = self.cell / 2.0;
        let at = |v: f64, n: i64| ((v / self.cell).max(0.0) as i64).min(n - 1);
        let (px, py) = (at(p[0], nx), at(p[1], ny));
        let mut best = bound;
        let look = |ix: i64, iy: i64, best: &mut f64| {
            if ix < 0 || iy < 0 || ix >= nx || iy >= ny {
                return;
            }
            let i = (ix * ny + iy) as usize;
            if self.state[i] == Known::Occupied {
                let c = [(ix as f64 + 0.5) * self.cell, (iy as f64 + 0.5) * self.cell];
                let dx = ((p[0] - c[0]).abs() - h).max(0.0);
                let dy = ((p[1] - c[1]).abs() - h).max(0.0);
                *best = best.min(libm::hypot(dx, dy));
            }
        };
        let last = px.max(nx - 1 - px).max(py).max(ny - 1 - py);
        for r in 0..=last {
            // A cell r rings out lies at least (r − 1) cells from any point of the centre cell.
            if (r - 1) as f64 * self.cell >= best {
                break;
            }
            if r == 0 {
                look(px, py, &mut best);
                continue;
            }
            for d in -r..=r {
                look(px + d, py - r, &mut best);
                look(px + d, py + r, &mut best);
            }
            for d in (1 - r)..r {
                look(px - r, py + d, &mut best);
                look(px + r, py + d, &mut best);
            }
        }
        best
    }

    /// The number of cells known occupied: what a cache of the map's shape is checked by.
    pub fn occupied_count(&self) -> usize {
        self.occupied.len()
    }

    /// The known-occupied cells within `reach` of `p` (each axis), as boxes: the obstacles
    /// a reactive controller steers by.
    pub fn obstacles_near(&self, p: [f64; 2], reach: f64) -> Vec<Obstacle> {
        let (nx, ny) = self.cells;
        let index = |v: f64, n: usize| ((v / self.cell).max(0.0) as usize).min(n - 1);
        let (x0, x1) = (index(p[0] - reach, nx), index(p[0] + reach, nx));
        let (y0, y1) = (index(p[1] - reach, ny), index(p[1] + reach, ny));
        let mut out = Vec::new();
        for ix in x0..=x1 {
            for iy in y0..=y1 {
                let i = ix * ny + iy;
                if self.state[i] == Known::Occupied {
                    out.push(self.cell_box(i));
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SensedObstacles;

    /// The default area with a 1 m wall across x = 10.5 from y = 0 to 15, sensed at 3 m.
    fn walled() -> (Config, CoverageGrid) {
        let mut cfg = Config::default();
        cfg.sensing.obstacles = SensedObstacles::Sensed;
        cfg.area.obstacles = vec![Obstacle::Box { center: [10.5, 7.5], size: [1.0, 15.0] }];
        let grid = CoverageGrid::with_obstacles(&cfg, &cfg.area.obstacles);
        (cfg, grid)
    }

    #[test]
    fn an_agent_sees_within_range_and_not_through_walls() {
        let (cfg, grid) = walled();
        let mut belief = MapBelief::new(&cfg, &grid);
        belief.sense(&grid, [8.5, 5.5]);
        let cell = |x: usize, y: usize| x * 20 + y;
        assert!(belief.is_known(cell(8, 5)) && !belief.is_occupied(cell(8, 5)));
        assert!(belief.is_occupied(cell(10, 5)), "the wall in front is seen");
        assert!(!belief.is_known(cell(11, 5)), "what lies behind it is not");
        assert!(!belief.is_known(cell(8, 9)), "beyond the range");
        assert!(belief.is_known(cell(8, 8)), "3 m up, in the open");
        let known = belief.known_fraction();
        assert!(known > 0.05 && known < 0.1, "{known}");
        let near = belief.obstacles_near([8.5, 5.5], 2.0);
        assert!(!near.is_empty());
        assert!(near
            .iter()
            .all(|o| matches!(o, Obstacle::Box { center, .. } if center[0] == 10.5)));
        let v = belief.version();
        belief.sense(&grid, [8.5, 5.5]);
        assert_eq!(belief.version(), v, "nothing new seen: the same version");
    }
}
