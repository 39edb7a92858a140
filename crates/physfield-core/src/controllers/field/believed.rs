//! The map as the field's believer believes it, with sensed obstacles: the obstacle
//! inputs and path field of the map as believed, renewed at field updates.

/// The map as the team believes it, with sensed obstacles (docs/maps.md#unknown-maps):
/// what the obstacle inputs and the path distances read, renewed at a field update when
/// cells were found occupied since the last renewal (unknown cells count as free).
use std::sync::Arc;

use super::{path_field, FieldController, PathsRef};
use crate::controllers::View;
use crate::map::Map;
use crate::paths::{silent_generators, Cells, PathField};
use crate::sensing::MapBelief;

#[derive(Default)]
pub(super) struct BelievedMap {
    /// The cells known occupied at the last renewal (`None`: never renewed).
    pub(super) occupied: Option<usize>,
    pub(super) paths: Option<Arc<PathField>>,
    pub(super) obstacle_distance: Vec<f64>,
    pub(super) coverable: Vec<f64>,
}

impl FieldController<'_> {
    /// Which believed map a view's believer reads: its own with local comms, else the
    /// team's.
    pub(super) fn slot(&self, believer: Option<usize>) -> usize {
        // (Not `self.own`, which a reshape takes out while it runs.)
        match (self.believed.len() > 1, believer) {
            (true, Some(a)) => a,
            _ => self.believed.len() - 1,
        }
    }

    /// Renews the believed maps the field steers by (with local comms each agent's, and
    /// the team's when `team`) whose belief found cells occupied since their last renewal:
    /// at a field update, or the first time one is asked for. Nothing without sensed
    /// obstacles.
    pub(super) fn renew_believed(&mut self, view: &View, team: bool) {
        if view.map_beliefs.is_none() && view.map_belief.is_none() {
            return;
        }
        if self.believed.len() > 1 {
            for a in 0..view.positions.len() {
                self.renew_one(a, view.map_belief_of(a), view);
            }
            if !team {
                return;
            }
        }
        let team = self.believed.len() - 1;
        let belief = view.map_beliefs.map(|m| m.team()).or(view.map_belief);
        self.renew_one(team, belief, view);
    }

    /// Renews believed map `slot` from `belief` when it is due.
    pub(super) fn renew_one(&mut self, slot: usize, belief: Option<&MapBelief>, view: &View) {
        let Some(belief) = belief else { return };
        let occupied = belief.occupied_count();
        let due = view.step % self.scn.steps_per_update == 0;
        if self.believed[slot].occupied.is_some_and(|seen| seen == occupied || !due) {
            return;
        }
        let (cfg, gens) = (&self.scn.config, &self.scn.generators);
        let b = &mut self.believed[slot];
        b.occupied = Some(occupied);
        view.map.inputs.believed_obstacle_inputs(
            cfg,
            gens,
            belief,
            &mut b.obstacle_distance,
            &mut b.coverable,
        );
        if cfg.uses_paths() {
            let grid = view.map.grid();
            let free = (0..grid.visits().len()).map(|i| !belief.is_occupied(i)).collect();
            let cells = Cells::new(grid.cells_x, grid.cells_y, grid.cell(), free);
            // No obstacle is known in advance: a generator in a cell known occupied is
            // blocked by the cells themselves.
            let silent = silent_generators(gens, &[]);
            b.paths = Some(Arc::new(PathField::believed(grid, cells, gens, &silent)));
        }
    }

    /// The path field `believer`'s field steers by: the map's, or the believed map's.
    pub(super) fn paths<'m>(&self, map: &'m Map, believer: Option<usize>) -> PathsRef<'m> {
        match &self.believed[self.slot(believer)].paths {
            Some(paths) => PathsRef::Believed(Arc::clone(paths)),
            None => PathsRef::Map(path_field(map, &self.scn.generators)),
        }
    }
}
