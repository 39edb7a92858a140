//! Decentralized coverage (`comms.mode = "local"`, docs/comms.md): what each agent believes,
//! and the exchanges that spread it. An agent's belief is the coverage cells it sensed or
//! heard of, with their last-visit times, and where and when it last heard of each
//! teammate. Every `comms.interval` each working agent broadcasts its belief; a working
//! teammate within `comms.range` receives it unless the message is lost (the episode's
//! comms stream, one draw per sender and receiver in range). One hop per exchange: a
//! receiver merges what its senders held before the exchange, so news crosses the team
//! one neighbour at a time.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::config::Config;
use crate::coverage::CoverageGrid;
use crate::shared::merge_one_hop;
pub use crate::shared::Delivery;
use crate::streams::{stream, STREAM_COMMS};

/// Bytes a message spends on one known cell (index u32, time f32), one teammate entry
/// (id u16, x, y, time f32) and one mark (x, y, time f32, owner u16).
pub const CELL_BYTES: u64 = 8;
pub const TEAMMATE_BYTES: u64 = 14;
pub const MARK_BYTES: u64 = 14;

/// Where and when an agent last heard of a teammate (t = −∞: never).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heard {
    pub at: [f64; 2],
    pub t: f64,
}

/// What an episode's comms cost and how well its beliefs kept up.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CommsStats {
    /// Broadcasts sent (one per working agent per exchange), and their bytes.
    pub messages: u64,
    pub bytes: u64,
    /// Messages received (a broadcast reaches every teammate in range it is not lost to).
    pub delivered: u64,
    /// Mean age, seconds, of what agents believe of the cells the team has covered: the
    /// true last visit minus the believed one, over the cells an agent knows of.
    pub staleness: f64,
    /// Mean fraction of the team's covered cells an agent knows of.
    pub known: f64,
    /// Area agents covered again believing it uncovered, m² (each agent's first sensing of
    /// a cell the team had already covered).
    pub redundant_m2: f64,
}

/// Every agent's belief in one local-comms episode.
pub struct Beliefs {
    grids: Vec<CoverageGrid>,
    /// heard[a][j]: what agent `a` last heard of teammate `j`.
    heard: Vec<Vec<Heard>>,
    /// The senders' beliefs as they were before this exchange (one hop per exchange).
    sent_grids: Vec<CoverageGrid>,
    sent_heard: Vec<Vec<Heard>>,
    deliveries: Vec<Delivery>,
    rng: ChaCha8Rng,
    range2: f64,
    loss: f64,
    timeout: f64,
    stats: CommsStats,
    /// Sums behind the means of `stats`: agent-cell ages and counts, agent samples.
    age_sum: f64,
    aged: f64,
    known_sum: f64,
    samples: f64,
}

impl Beliefs {
    /// Beliefs at the start: each agent has sensed its own start cell, and knows where
    /// every teammate starts (the team shares its plan before take-off).
    pub fn new(cfg: &Config, grid: &CoverageGrid, starts: &[[f64; 2]], seed: u64) -> Self {
        let n = starts.len();
        let mut grids = vec![grid.clone(); n];
        for (g, p) in grids.iter_mut().zip(starts) {
            g.observe(*p, None, 0.0);
        }
        let heard = vec![starts.iter().map(|&at| Heard { at, t: 0.0 }).collect(); n];
        let c = &cfg.comms;
        Self {
            sent_grids: Vec::new(),
            sent_heard: Vec::new(),
            deliveries: Vec::new(),
            rng: stream(seed, STREAM_COMMS),
            range2: c.range * c.range,
            loss: c.loss,
            timeout: c.failure_timeout,
            stats: CommsStats::default(),
            age_sum: 0.0,
            aged: 0.0,
            known_sum: 0.0,
            samples: 0.0,
            grids,
            heard,
        }
    }

    pub fn len(&self) -> usize {
        self.grids.len()
    }

    pub fn is_empty(&self) -> bool {
        self.grids.is_empty()
    }

    /// Agent `a`'s coverage belief.
    pub fn grid(&self, a: usize) -> &CoverageGrid {
        &self.grids[a]
    }

    /// What agent `a` last heard of teammate `j`.
    pub fn heard(&self, a: usize, j: usize) -> Heard {
        self.heard[a][j]
    }

    /// The team as agent `a` believes it at `t`: its own true place, each teammate where
    /// it was last heard of, working unless unheard for longer than `failure_timeout`.
    pub fn team_of(
        &self,
        a: usize,
        t: f64,
        own: [f64; 2],
        positions: &mut Vec<[f64; 2]>,
        working: &mut Vec<bool>,
    ) {
        positions.clear();
        working.clear();
        for (j, h) in self.heard[a].iter().enumerate() {
            positions.push(if j == a { own } else { h.at });
            working.push(j == a || t - h.t <= self.timeout);
        }
    }

    /// Whether agent `a` believes teammate `j` has failed at `t`.
    pub fn believes_failed(&self, a: usize, j: usize, t: f64) -> bool {
        a != j && t - self.heard[a][j].t > self.timeout
    }

    /// Agent `a` senses from `p` (its previous place `prev`) at `t`. `team` is the team's
    /// true grid before this step: a cell the agent covers that the team had is redundant.
    pub fn observe(&mut self, a: usize, p: [f64; 2], prev: [f64; 2], t: f64, team: &CoverageGrid) {
        let mut redundant = 0.0;
        self.grids[a].observe_noting(p, Some(prev), t, |i| {
            if team.visits()[i] > 0 {
                redundant += team.cell_area(i);
            }
        });
        self.stats.redundant_m2 += redundant;
    }

    /// One exchange at `t`: every working agent broadcasts where it is `reported` to be
    /// (its fix), heard by the teammates within range of where it truly is (`positions`),
    /// and the deliveries are merged. `deliveries` then lists them, sender-major, for the
    /// controller to merge its part.
    pub fn exchange(
        &mut self,
        t: f64,
        (positions, reported): (&[[f64; 2]], &[[f64; 2]]),
        working: &[bool],
    ) {
        let n = self.grids.len();
        for (a, heard) in self.heard.iter_mut().enumerate() {
            if working[a] {
                heard[a] = Heard { at: reported[a], t };
            }
        }
        self.deliveries.clear();
        for s in (0..n).filter(|&s| working[s]) {
            let teammates = self.heard[s].iter().filter(|h| h.t > f64::NEG_INFINITY).count();
            self.stats.messages += 1;
            self.stats.bytes += CELL_BYTES * self.grids[s].covered_cells() as u64
                + TEAMMATE_BYTES * teammates as u64;
            for r in (0..n).filter(|&r| r != s && working[r]) {
                let (dx, dy) =
                    (positions[r][0] - positions[s][0], positions[r][1] - positions[s][1]);
                if dx * dx + dy * dy > self.range2 {
                    continue;
                }
                // Drawn whatever the loss, so a higher loss drops a superset of messages.
                let lost = self.rng.random::<f64>() < self.loss;
                if !lost {
                    self.deliveries.push((s, r));
                }
            }
        }
        self.stats.delivered += self.deliveries.len() as u64;
        let deliveries = &self.deliveries;
        merge_one_hop(&mut self.grids, &mut self.sent_grids, deliveries, CoverageGrid::merge_from);
        merge_one_hop(&mut self.heard, &mut self.sent_heard, deliveries, |mine, theirs| {
            merge_heard(mine, theirs)
        });
    }

    /// The messages the last exchange delivered: (sender, receiver), sender-major.
    pub fn deliveries(&self) -> &[Delivery] {
        &self.deliveries
    }

    /// Adds what the controller's part of the messages cost (the marks they carry).
    pub fn count_bytes(&mut self, bytes: u64) {
        self.stats.bytes += bytes;
    }

    /// Samples how well the working agents' beliefs match the team's true grid.
    pub fn sample(&mut self, team: &CoverageGrid, working: &[bool]) {
        let truth = team.last_seen();
        let covered = team.covered_cells();
        if covered == 0 {
            return;
        }
        for (a, grid) in self.grids.iter().enumerate() {
            if !working[a] {
                continue;
            }
            let (mut known, mut age) = (0usize, 0.0);
            for ((&v, &seen), &believed) in team.visits().iter().zip(truth).zip(grid.last_seen()) {
                if v > 0 && believed > f64::NEG_INFINITY {
                    known += 1;
                    age += seen - believed;
                }
            }
            self.age_sum += age;
            self.aged += known as f64;
            self.known_sum += known as f64 / covered as f64;
            self.samples += 1.0;
        }
    }

    pub fn stats(&self) -> CommsStats {
        let mean = |sum: f64, n: f64| if n > 0.0 { sum / n } else { 0.0 };
        CommsStats {
            staleness: mean(self.age_sum, self.aged),
            known: mean(self.known_sum, self.samples),
            ..self.stats
        }
    }
}

/// Keeps, per teammate, the later of two reports. Commutative and idempotent.
pub fn merge_heard(mine: &mut [Heard], theirs: &[Heard]) {
    for (m, t) in mine.iter_mut().zip(theirs) {
        if t.t > m.t {
            *m = *t;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A grid of the default config with `samples` (x, y, t) observed.
    fn grid_of(samples: &[(f64, f64, f64)]) -> CoverageGrid {
        let mut g = CoverageGrid::new(&Config::default());
        for &(x, y, t) in samples {
            g.observe([x, y], None, t);
        }
        g
    }

    fn state(g: &CoverageGrid) -> (Vec<u32>, Vec<u64>) {
        (g.visits().to_vec(), g.last_seen().iter().map(|t| t.to_bits()).collect())
    }

    fn samples() -> impl Strategy<Value = Vec<(f64, f64, f64)>> {
        prop::collection::vec((0.0..20.0f64, 0.0..20.0f64, 0.0..100.0f64), 0..60)
    }

    proptest! {
        #[test]
        fn merging_is_commutative_idempotent_and_keeps_the_latest_visit(
            a in samples(), b in samples(), c in samples(),
        ) {
            let (ga, gb, gc) = (grid_of(&a), grid_of(&b), grid_of(&c));
            let merged = |x: &CoverageGrid, y: &CoverageGrid| {
                let mut m = x.clone();
                m.merge_from(y);
                m
            };
            let ab = merged(&ga, &gb);
            prop_assert_eq!(state(&ab), state(&merged(&gb, &ga)));
            prop_assert_eq!(state(&merged(&ab, &gb)), state(&ab));
            prop_assert_eq!(state(&merged(&ga, &ga)), state(&ga));
            prop_assert_eq!(state(&merged(&ab, &gc)), state(&merged(&ga, &merged(&gb, &gc))));
            prop_assert_eq!(ab.covered_cells(), ab.visits().iter().filter(|&&v| v > 0).count());
            for i in 0..ab.visits().len() {
                let (sa, sb) = (ga.last_seen()[i], gb.last_seen()[i]);
                // Never invents a visit; keeps the latest.
                prop_assert_eq!(ab.visits()[i] > 0, ga.visits()[i] > 0 || gb.visits()[i] > 0);
                prop_assert_eq!(ab.last_seen()[i], sa.max(sb));
            }
        }

        #[test]
        fn heard_reports_merge_to_the_latest(
            a in prop::collection::vec((0.0..20.0f64, -1.0..50.0f64), 5),
            b in prop::collection::vec((0.0..20.0f64, -1.0..50.0f64), 5),
        ) {
            let to_heard = |v: &[(f64, f64)]| -> Vec<Heard> {
                v.iter().map(|&(x, t)| Heard { at: [x, x], t: if t < 0.0 { f64::NEG_INFINITY } else { t } }).collect()
            };
            let (ha, hb) = (to_heard(&a), to_heard(&b));
            let (mut ab, mut ba) = (ha.clone(), hb.clone());
            merge_heard(&mut ab, &hb);
            merge_heard(&mut ba, &ha);
            for ((x, y), (p, q)) in ab.iter().zip(&ba).zip(ha.iter().zip(&hb)) {
                prop_assert_eq!(x.t, p.t.max(q.t));
                prop_assert_eq!(x.t, y.t);
            }
            let again = ab.clone();
            merge_heard(&mut ab, &again);
            prop_assert_eq!(ab, again);
        }
    }

    #[test]
    fn news_crosses_the_team_one_hop_per_exchange() {
        // A chain 0 — 1 — 2, 4 m apart, range 5 m, no loss: 2 hears of 0's cell after two
        // exchanges, not one.
        let mut cfg = Config::default();
        cfg.agents.count = 3;
        cfg.comms.loss = 0.0;
        let starts = [[2.5, 10.5], [6.5, 10.5], [10.5, 10.5]];
        let team = CoverageGrid::new(&cfg);
        let mut beliefs = Beliefs::new(&cfg, &team, &starts, 0);
        let cell_of_0 = 2 * 20 + 10;
        let working = [true; 3];
        beliefs.exchange(1.0, (&starts, &starts), &working);
        assert!(beliefs.grid(1).visits()[cell_of_0] > 0);
        assert_eq!(beliefs.grid(2).visits()[cell_of_0], 0);
        beliefs.exchange(2.0, (&starts, &starts), &working);
        assert!(beliefs.grid(2).visits()[cell_of_0] > 0);
        // 2 learns where 0 was at the first exchange, through 1.
        assert_eq!(beliefs.heard(2, 0).t, 1.0);
        assert_eq!(beliefs.stats().messages, 6);
    }

    #[test]
    fn a_failed_agent_stops_sending_and_is_believed_failed_after_the_timeout() {
        let mut cfg = Config::default();
        cfg.agents.count = 2;
        cfg.comms.loss = 0.0;
        let starts = [[2.5, 2.5], [4.5, 2.5]];
        let team = CoverageGrid::new(&cfg);
        let mut beliefs = Beliefs::new(&cfg, &team, &starts, 0);
        beliefs.exchange(1.0, (&starts, &starts), &[true, false]);
        assert_eq!(beliefs.heard(0, 1).t, 0.0);
        assert!(!beliefs.believes_failed(0, 1, 5.0));
        assert!(beliefs.believes_failed(0, 1, 5.5));
    }
}
