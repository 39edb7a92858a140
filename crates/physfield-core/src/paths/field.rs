//! A map's path field: what each cell sees (every view swept up front, or each on first
//! use for a map being learnt), the corners, and every corner's path to every generator.

use std::sync::OnceLock;

use rayon::prelude::*;

use super::grid::{distance, BestFirst, Cells, Graph};
use super::visibility::{sweep_generators, CellMarks, Light, VIEW_LIGHT};
use crate::config::Obstacle;
use crate::coverage::CoverageGrid;
use crate::field::Generators;

/// "Blocked": the sentinel of a generator's cell.
const NONE: u32 = u32::MAX;
/// "More than one generator": a believed field's cell (`LazyViews::sole_generator`).
const SEVERAL: u32 = u32::MAX - 1;

/// One map's path distances to every generator (interior, border ring and polygon rings,
/// in the layout's order).
#[derive(Clone, Debug)]
pub struct PathField {
    pub(crate) cells: Cells,
    pub(super) centres: Vec<[f64; 2]>,
    pub(super) generators: usize,
    /// The cell each generator is seen from (`NONE`: blocked, no influence).
    generator_cells: Vec<u32>,
    /// Words of one cell's bitset over the generators.
    words: usize,
    pub(super) corners: Vec<[f64; 2]>,
    /// What each cell sees: generators and corners.
    views: Views,
    /// Corner-major: the path distance from each corner to each generator (∞: none).
    pub(super) corner_paths: Vec<f64>,
    /// Per cell, once an agent has stood in it: for each generator the cell does not
    /// see, the place in the cell's corner list of the corner its shortest path leaves
    /// the cell's centre by (`NO_SLOT`: no path).
    pub(super) first_corners: Vec<OnceLock<Box<[u8]>>>,
}

/// What each cell of a path field sees.
#[derive(Clone, Debug)]
enum Views {
    /// Every cell's view swept when the field is built (a known map).
    Eager {
        /// Cell-major: bit `g` of cell `c`'s words is set when `c` sees generator `g`.
        sees: Vec<u64>,
        /// Per cell, the corners it sees:
        /// `seen_corners[seen_offsets[c]..seen_offsets[c + 1]]`.
        seen_offsets: Vec<u32>,
        seen_corners: Vec<u32>,
    },
    /// Each cell's view swept the first time it is asked for (`PathField::believed`).
    Lazy(LazyViews),
}

/// The views of a path field whose cells are swept the first time they are asked about.
#[derive(Clone, Debug)]
struct LazyViews {
    /// Per cell, the generators seen from it:
    /// `generators_in[generator_offsets[c]..generator_offsets[c + 1]]`.
    generator_offsets: Vec<u32>,
    generators_in: Vec<u32>,
    /// Per cell, the one generator seen from it (`NONE`: none, `SEVERAL`: look them up):
    /// nearly every generator's cell holds only it.
    sole_generator: Vec<u32>,
    /// Per cell, the index of its corner (`NONE`: not a corner).
    corner_at: Vec<u32>,
    /// The cells any generator is seen from, and the corners: most cells are neither, and
    /// a view's sweep passes them by.
    marks: CellMarks,
    views: Vec<OnceLock<CellView>>,
}

impl LazyViews {
    /// Sets the bits in `sees` of the generators seen from cell `c`.
    fn light_up_generators(&self, c: usize, sees: &mut [u64]) {
        match self.sole_generator[c] {
            NONE => {}
            SEVERAL => {
                let (from, to) = (self.generator_offsets[c], self.generator_offsets[c + 1]);
                for &j in &self.generators_in[from as usize..to as usize] {
                    sees[j as usize / 64] |= 1 << (j % 64);
                }
            }
            j => sees[j as usize / 64] |= 1 << (j % 64),
        }
    }
}

/// What one cell sees, from a sweep from its centre.
#[derive(Clone, Debug)]
struct CellView {
    /// Bit `g` set when the cell sees generator `g`.
    sees: Box<[u64]>,
    /// The corners it sees, ascending.
    corners: Box<[u32]>,
}

impl PathField {
    /// The path field of `grid`'s free cells for `generators` (each seen from the cell
    /// holding it, clamped into the grid: the border ring from the edge cells), those
    /// marked `silent` (inside an obstacle, say) without influence.
    pub fn new(grid: &CoverageGrid, generators: &Generators, silent: &[bool]) -> Self {
        Self::build(grid, Cells::of(grid), generators, silent, false)
    }

    /// The path field of `cells` (the free cells of a map as it is believed: sensed
    /// obstacles), on `grid`'s geometry, for a map that changes as it is learnt: built
    /// without a sweep from every generator. A cell sees a generator when the generator's
    /// cell is seen from the cell's centre, by a sweep from the cell the first time an
    /// agent stands in it; a corner's generators come from its own sweep.
    pub(crate) fn believed(
        grid: &CoverageGrid,
        cells: Cells,
        generators: &Generators,
        silent: &[bool],
    ) -> Self {
        Self::build(grid, cells, generators, silent, true)
    }

    fn build(
        grid: &CoverageGrid,
        cells: Cells,
        generators: &Generators,
        silent: &[bool],
        lazy: bool,
    ) -> Self {
        let centres: Vec<[f64; 2]> = (0..cells.free.len()).map(|i| grid.centre_of(i)).collect();
        let corner_cells = cells.corners();
        let g = generators.len();
        let sources: Vec<usize> = (0..g)
            .map(|i| match silent[i] {
                true => usize::MAX,
                false => cells.index_of([generators.xs[i], generators.ys[i]]),
            })
            .chain(corner_cells.iter().copied())
            .collect();
        let n = cells.free.len();
        let words = g.div_ceil(64);
        // One sweep per source, in parallel (each gives the same cells on any thread): a
        // block of 64 generators is one word of every cell's bitset; a corner keeps its list.
        let sees = if lazy { Vec::new() } else { sweep_generators(&cells, &sources[..g], words) };
        let seen: Vec<Vec<u32>> = corner_cells
            .par_iter()
            .map_init(Light::default, |light, &s| {
                let mut list = Vec::new();
                cells.sweep(s, light, None, |c| list.push(c as u32));
                list
            })
            .collect();
        let corners: Vec<[f64; 2]> = corner_cells.iter().map(|&c| centres[c]).collect();
        let mut corner_at = vec![NONE; n];
        for (i, &c) in corner_cells.iter().enumerate() {
            corner_at[c] = i as u32;
        }
        let between = corner_distances(&corners, &corner_at, &seen);
        let k = corners.len();
        let valid = |c: usize| c != usize::MAX && cells.free[c];
        // Per corner, the generators it sees (`k` rows of `words`).
        let (corner_sees, views) = if lazy {
            let at: Vec<Vec<u32>> = sources[..g]
                .iter()
                .map(|&c| if valid(c) { vec![c as u32] } else { vec![] })
                .collect();
            let (generator_offsets, generators_in) = transpose(n, &at);
            let sole_generator: Vec<u32> = (0..n)
                .map(|c| match generator_offsets[c + 1] - generator_offsets[c] {
                    0 => NONE,
                    1 => generators_in[generator_offsets[c] as usize],
                    _ => SEVERAL,
                })
                .collect();
            let marks = CellMarks::new(cells.nx, cells.ny, |c| {
                sole_generator[c] != NONE || corner_at[c] != NONE
            });
            let lazy = LazyViews {
                generator_offsets,
                generators_in,
                sole_generator,
                corner_at,
                marks,
                views: (0..n).map(|_| OnceLock::new()).collect(),
            };
            let mut corner_sees = vec![0u64; k * words];
            for (first, list) in seen.iter().enumerate() {
                let sees = &mut corner_sees[first * words..(first + 1) * words];
                for &c in list {
                    lazy.light_up_generators(c as usize, sees);
                }
            }
            (corner_sees, Views::Lazy(lazy))
        } else {
            let corner_sees = corner_cells
                .iter()
                .flat_map(|&c| &sees[c * words..(c + 1) * words])
                .copied()
                .collect();
            let (seen_offsets, seen_corners) = transpose(n, &seen);
            (corner_sees, Views::Eager { sees, seen_offsets, seen_corners })
        };
        // Per generator: through each corner it sees, on to every corner.
        let rows: Vec<Vec<f64>> = (0..g)
            .into_par_iter()
            .map(|j| {
                let at = [generators.xs[j], generators.ys[j]];
                let mut row = vec![f64::INFINITY; k];
                for first in 0..k {
                    if corner_sees[first * words + j / 64] >> (j % 64) & 1 == 0 {
                        continue;
                    }
                    let leg = distance(at, corners[first]);
                    for (r, &d) in row.iter_mut().zip(&between[first * k..(first + 1) * k]) {
                        // (No NaN here: a plain comparison, which vectorises.)
                        let through = leg + d;
                        *r = if through < *r { through } else { *r };
                    }
                }
                row
            })
            .collect();
        let mut corner_paths = vec![f64::INFINITY; k * g];
        for (j, row) in rows.iter().enumerate() {
            for (c, &d) in row.iter().enumerate() {
                corner_paths[c * g + j] = d;
            }
        }
        let generator_cells =
            sources[..g].iter().map(|&c| if valid(c) { c as u32 } else { NONE }).collect();
        Self {
            cells,
            centres,
            generators: g,
            generator_cells,
            words,
            corners,
            views,
            corner_paths,
            first_corners: (0..n).map(|_| OnceLock::new()).collect(),
        }
    }

    /// Corners found in the map.
    pub fn corners(&self) -> usize {
        self.corners.len()
    }

    /// Bytes held once an agent has stood in every free cell (each free cell's row of
    /// first corners found, and its view when found on first use): what the field can
    /// grow to.
    pub fn memory_at_most(&self) -> usize {
        let found: usize = self.first_corners.iter().filter_map(|r| r.get()).map(|r| r.len()).sum();
        let free = self.cells.free.iter().filter(|&&f| f).count();
        let unswept = match &self.views {
            Views::Eager { .. } => 0,
            Views::Lazy(lazy) => {
                let most = 8 * self.words + 4 * self.corners.len();
                lazy.views.iter().filter(|v| v.get().is_none()).count() * most
            }
        };
        self.memory() - found + free * self.generators + unswept
    }

    /// Bytes held, the rows of first corners (and views) found so far included.
    pub fn memory(&self) -> usize {
        let rows: usize = self.first_corners.iter().filter_map(|r| r.get()).map(|r| r.len()).sum();
        let views = match &self.views {
            Views::Eager { sees, seen_offsets, seen_corners } => {
                8 * sees.len() + 4 * (seen_offsets.len() + seen_corners.len())
            }
            Views::Lazy(lazy) => Self::views_memory(lazy),
        };
        8 * (self.corner_paths.len() + 2 * self.centres.len())
            + self.cells.free.len()
            + std::mem::size_of::<OnceLock<Box<[u8]>>>() * self.first_corners.len()
            + rows
            + views
    }

    /// Bytes of the views found on first use, and of what they are found from.
    fn views_memory(lazy: &LazyViews) -> usize {
        let found: usize = lazy
            .views
            .iter()
            .filter_map(|v| v.get())
            .map(|v| 8 * v.sees.len() + 4 * v.corners.len())
            .sum();
        4 * (lazy.generator_offsets.len() + lazy.generators_in.len() + lazy.corner_at.len())
            + 4 * lazy.sole_generator.len()
            + lazy.marks.bytes()
            + std::mem::size_of::<OnceLock<CellView>>() * lazy.views.len()
            + found
    }

    /// The free cell generator `g` is seen from (`None`: it has no influence).
    pub(crate) fn generator_cell(&self, g: usize) -> Option<usize> {
        let c = self.generator_cells[g];
        (c != NONE).then_some(c as usize)
    }

    pub(super) fn seen(&self, cell: usize, g: usize) -> bool {
        self.sees_of(cell)[g / 64] >> (g % 64) & 1 == 1
    }

    /// Cell `cell`'s bitset of the generators it sees.
    pub(super) fn sees_of(&self, cell: usize) -> &[u64] {
        match &self.views {
            Views::Eager { sees, .. } => &sees[cell * self.words..(cell + 1) * self.words],
            Views::Lazy(lazy) => &self.view(lazy, cell).sees,
        }
    }

    /// What `cell` sees, swept the first time it is asked for.
    fn view<'v>(&self, lazy: &'v LazyViews, cell: usize) -> &'v CellView {
        lazy.views[cell].get_or_init(|| self.sweep_view(lazy, cell))
    }

    /// What `cell` sees, by a sweep from its centre.
    fn sweep_view(&self, lazy: &LazyViews, cell: usize) -> CellView {
        let mut sees = vec![0u64; self.words];
        let mut corners = Vec::new();
        VIEW_LIGHT.with_borrow_mut(|(light, marked)| {
            // The sweep only notes the few seen cells that matter; they are read after.
            marked.clear();
            self.cells.sweep(cell, light, Some(&lazy.marks), |c| marked.push(c as u32));
            for &c in marked.iter() {
                let c = c as usize;
                lazy.light_up_generators(c, &mut sees);
                if lazy.corner_at[c] != NONE {
                    corners.push(lazy.corner_at[c]);
                }
            }
        });
        corners.sort_unstable();
        CellView { sees: sees.into_boxed_slice(), corners: corners.into_boxed_slice() }
    }

    /// The free cell of an agent at `p` (see `Cells::free_at`).
    pub(super) fn cell_at(&self, p: [f64; 2]) -> Option<usize> {
        self.cells.free_at(p, |i| self.centres[i])
    }

    /// The corners cell `cell` sees, by place in its list.
    pub(super) fn corners_of(&self, cell: usize) -> &[u32] {
        match &self.views {
            Views::Eager { seen_offsets, seen_corners, .. } => {
                let (from, to) = (seen_offsets[cell] as usize, seen_offsets[cell + 1] as usize);
                &seen_corners[from..to]
            }
            Views::Lazy(lazy) => &self.view(lazy, cell).corners,
        }
    }
}

/// The generators without influence on a path field: one of the fixed rings at weight 0
/// (whose sweep would be spent for nothing), and one inside any of `obstacles` (the map's;
/// none for a map believed, where a generator in a cell known occupied is blocked anyway).
pub(crate) fn silent_generators(generators: &Generators, obstacles: &[Obstacle]) -> Vec<bool> {
    (0..generators.len())
        .map(|i| {
            let at = [generators.xs[i], generators.ys[i]];
            let fixed_zero = i >= generators.interior && generators.weights[i] == 0.0;
            fixed_zero || obstacles.iter().any(|o| o.distance(at) < 0.0)
        })
        .collect()
}

/// Per cell, the sources (by index) whose lists hold it, ascending: flat, with offsets.
fn transpose(cells: usize, lists: &[Vec<u32>]) -> (Vec<u32>, Vec<u32>) {
    let mut counts = vec![0u32; cells + 1];
    for list in lists {
        for &c in list {
            counts[c as usize + 1] += 1;
        }
    }
    for i in 0..cells {
        counts[i + 1] += counts[i];
    }
    let offsets = counts.clone();
    let mut next = counts;
    let mut flat = vec![0u32; *offsets.last().unwrap_or(&0) as usize];
    for (k, list) in lists.iter().enumerate() {
        for &c in list {
            flat[next[c as usize] as usize] = k as u32;
            next[c as usize] += 1;
        }
    }
    (offsets, flat)
}

/// All-pairs path distances between the corners (corner-major, ∞: none), over the
/// straight legs between corners that see each other both ways (`corner_at`: each cell's
/// corner, `NONE` where it is none).
fn corner_distances(corners: &[[f64; 2]], corner_at: &[u32], seen: &[Vec<u32>]) -> Vec<f64> {
    let k = corners.len();
    let mut sees = vec![false; k * k];
    for (a, list) in seen.iter().enumerate() {
        for &c in list {
            let b = corner_at[c as usize];
            if b != NONE {
                sees[a * k + b as usize] = true;
            }
        }
    }
    let legs: Vec<Vec<(usize, f64)>> = (0..k)
        .map(|a| {
            (0..k)
                .filter(|&b| b != a && sees[a * k + b] && sees[b * k + a])
                .map(|b| (b, distance(corners[a], corners[b])))
                .collect()
        })
        .collect();
    let graph = CornerLegs(legs);
    let rows: Vec<Vec<f64>> = (0..k)
        .into_par_iter()
        .map_init(BestFirst::default, |search, from| {
            search.run(&graph, from, |_| 0.0, |_, _| false);
            (0..k).map(|b| search.cost(b)).collect()
        })
        .collect();
    rows.concat()
}

/// The corners, each with its straight legs to the corners it sees both ways.
struct CornerLegs(Vec<Vec<(usize, f64)>>);

impl Graph for CornerLegs {
    fn nodes(&self) -> usize {
        self.0.len()
    }

    fn moves_from(&self, i: usize, mut step: impl FnMut(usize, f64)) {
        for &(j, leg) in &self.0[i] {
            step(j, leg);
        }
    }
}
