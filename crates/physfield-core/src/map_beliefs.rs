//! Map beliefs with local comms (`sensing.obstacles = "sensed"` with `comms.mode =
//! "local"`, docs/maps.md#unknown-maps). Besides the team's belief (what any agent has
//! seen: the measures and the RL channels read it), each agent holds its own, which only
//! its own looks inform. At every exchange a receiver takes in what its sender knows that
//! it does not; a message carries two bits per cell. With global comms there is only the
//! team's.

use crate::comms::{merge_one_hop, Delivery};
use crate::config::{CommsMode, Config};
use crate::coverage::CoverageGrid;
use crate::sensing::MapBelief;

#[derive(Clone, Debug)]
pub struct MapBeliefs {
    team: MapBelief,
    /// Each agent's own, with local comms (empty with global comms).
    own: Vec<MapBelief>,
    /// The senders' copies at an exchange, reused from exchange to exchange.
    sent: Vec<MapBelief>,
}

impl MapBeliefs {
    /// Nothing known yet, on the grid of `truth` (the episode's true map).
    pub fn new(cfg: &Config, truth: &CoverageGrid) -> Self {
        let team = MapBelief::new(cfg, truth);
        let own = match cfg.comms.mode {
            CommsMode::Local => vec![team.clone(); cfg.agents.count],
            CommsMode::Global => Vec::new(),
        };
        Self { team, own, sent: Vec::new() }
    }

    /// What the team has seen.
    pub fn team(&self) -> &MapBelief {
        &self.team
    }

    /// What `agent` believes (its own belief with local comms), or with `None` or global
    /// comms the team's.
    pub fn of(&self, agent: Option<usize>) -> &MapBelief {
        agent.and_then(|a| self.own.get(a)).unwrap_or(&self.team)
    }

    /// Every working agent looks round from where it is, in agent order.
    pub fn sense(&mut self, truth: &CoverageGrid, positions: &[[f64; 2]], working: &[bool]) {
        for (a, p) in positions.iter().enumerate().filter(|&(a, _)| working[a]) {
            self.team.sense(truth, *p);
            if let Some(own) = self.own.get_mut(a) {
                own.sense(truth, *p);
            }
        }
    }

    /// One exchange: each receiver of `deliveries` takes in its sender's belief as it was
    /// before any merge.
    pub fn exchange(&mut self, deliveries: &[Delivery]) {
        merge_one_hop(&mut self.own, &mut self.sent, deliveries, MapBelief::merge_from);
    }

    /// Bytes one message spends on its sender's map belief (0 with global comms).
    pub fn message_bytes(&self) -> u64 {
        if self.own.is_empty() {
            0
        } else {
            self.team.message_bytes()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Obstacle, SensedObstacles};

    #[test]
    fn an_agent_knows_what_it_saw_and_what_it_was_told() {
        let mut cfg = Config::default();
        (cfg.sensing.obstacles, cfg.comms.mode, cfg.agents.count) =
            (SensedObstacles::Sensed, CommsMode::Local, 3);
        cfg.area.obstacles = vec![Obstacle::Box { center: [10.5, 10.5], size: [1.0, 1.0] }];
        let truth = CoverageGrid::with_obstacles(&cfg, &cfg.area.obstacles);
        let mut beliefs = MapBeliefs::new(&cfg, &truth);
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
