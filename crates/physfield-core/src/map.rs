//! One episode's map: its obstacles (drawn from the episode's seed by `drawing.rs`) and
//! what follows from them: the coverage grid's coverable cells, what each generator's
//! inputs read of it (`inputs.rs`), and its path field. A config without random obstacles
//! has one map for every episode.

use std::sync::OnceLock;

use crate::config::{Config, Obstacle};
use crate::coverage::CoverageGrid;
use crate::field::Generators;
use crate::inputs::InputCells;
use crate::paths::{silent_generators, PathField};

/// An episode's obstacles and everything derived from them that its run reads.
#[derive(Clone, Debug)]
pub struct Map {
    /// Every obstacle: the fixed ones first, then the random ones.
    pub obstacles: Vec<Obstacle>,
    /// The empty coverage grid of this map.
    pub(crate) grid: CoverageGrid,
    /// What the policy inputs and the controller read of it, per interior generator.
    pub(crate) inputs: InputCells,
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
        let inputs = InputCells::new(cfg, generators, &grid, &obstacles);
        Self { obstacles, grid, inputs, uses_paths: cfg.uses_paths(), paths: OnceLock::new() }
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
                let silent = silent_generators(generators, &self.obstacles);
                PathField::new(&self.grid, generators, &silent)
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
        assert_eq!(map.inputs.obstacle_distance[index(4.5, 4.5)], 0.0);
        assert_eq!(map.inputs.coverable[index(4.5, 4.5)], 0.0);
        // (7.5, 5.5): 1.5 m right of the box; its wall is 7.5 m away.
        assert!((map.inputs.obstacle_distance[index(7.5, 5.5)] - 1.5 / diagonal).abs() < 1e-15);
        assert_eq!(map.inputs.coverable[index(7.5, 5.5)], 1.0);
        // (0.5, 10.5): half a metre from the left wall, nearest of all.
        assert!((map.inputs.obstacle_distance[index(0.5, 10.5)] - 0.5 / diagonal).abs() < 1e-15);
        // (15.5, 12.5): its centre lies inside the circle.
        assert_eq!(map.inputs.coverable[index(15.5, 12.5)], 0.0);
        assert_eq!(map.inputs.obstacle_distance[index(15.5, 12.5)], 0.0);
        // (17.5, 12.5): the circle's surface is 2.5 − 1.2 m away.
        let expected = (2.5f64.hypot(0.5) - 1.2) / diagonal;
        assert!((map.inputs.obstacle_distance[index(17.5, 12.5)] - expected).abs() < 1e-15);
    }
}
