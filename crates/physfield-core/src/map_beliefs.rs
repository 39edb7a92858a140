//! Map beliefs with local comms (`sensing.obstacles = "sensed"` with `comms.mode =
//! "local"`, docs/maps.md#unknown-maps). Besides the team's belief (what any agent has
//! seen: the measures and the RL channels read it), each agent holds its own, which only
//! its own looks inform. At every exchange a receiver takes in what its sender knows that
//! it does not; a message carries two bits per cell. With global comms there is only the
//! team's.

use crate::config::Config;
use crate::coverage::CoverageGrid;
use crate::sensing::MapBelief;
use crate::shared::{Belief, Shared};

/// The team's map belief, and with local comms each agent's own.
pub type MapBeliefs = Shared<MapBelief>;

impl Shared<MapBelief> {
    /// Nothing known yet, on the grid of `truth` (the episode's true map).
    pub fn of_map(cfg: &Config, truth: &CoverageGrid) -> Self {
        Shared::new(MapBelief::new(cfg, truth), cfg.comms.mode, cfg.agents.count)
    }

    /// Every working agent looks round from where it is, in agent order.
    pub fn sense(&mut self, truth: &CoverageGrid, positions: &[[f64; 2]], working: &[bool]) {
        for (a, p) in positions.iter().enumerate().filter(|&(a, _)| working[a]) {
            self.learn(a, |belief| belief.sense(truth, *p));
        }
    }
}

impl Belief for MapBelief {
    fn merge_from(&mut self, other: &Self) {
        MapBelief::merge_from(self, other);
    }

    fn message_bytes(&self) -> u64 {
        MapBelief::message_bytes(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::CommsMode;
    use crate::config::{Obstacle, SensedObstacles};
    use crate::shared::Exchanged;

    #[test]
    fn an_agent_knows_what_it_saw_and_what_it_was_told() {
        let mut cfg = Config::default();
        (cfg.sensing.obstacles, cfg.comms.mode, cfg.agents.count) =
            (SensedObstacles::Sensed, CommsMode::Local, 3);
        cfg.area.obstacles = vec![Obstacle::Box { center: [10.5, 10.5], size: [1.0, 1.0] }];
        let truth = CoverageGrid::with_obstacles(&cfg, &cfg.area.obstacles);
        let mut beliefs = MapBeliefs::of_map(&cfg, &truth);
        let at = [[8.5, 10.5], [2.5, 2.5], [17.5, 17.5]];
        beliefs.sense(&truth, &at, &[true, true, true]);
        let box_cell = 10 * 20 + 10;
        assert!(beliefs.team().is_occupied(box_cell));
        assert!(beliefs.of(Some(0)).is_occupied(box_cell), "agent 0 saw it");
        assert!(!beliefs.of(Some(1)).is_known(box_cell), "agent 1 did not");
        // Agent 0 tells agent 1; agent 2 hears nothing.
        beliefs.exchange(&[(0, 1)]);
        assert!(beliefs.of(Some(1)).is_occupied(box_cell));
        assert!(!beliefs.of(Some(2)).is_known(box_cell));
        let team = beliefs.team().known_fraction();
        assert!(beliefs.of(Some(1)).known_fraction() <= team);
        assert!(beliefs.of(Some(1)).known_fraction() > beliefs.of(Some(2)).known_fraction());
        assert_eq!(beliefs.message_bytes(), 100, "two bits for each of 400 cells");
        // Told again: nothing changes.
        let before = beliefs.of(Some(1)).version();
        beliefs.exchange(&[(0, 1)]);
        assert_eq!(beliefs.of(Some(1)).version(), before);
    }
}
