//! The marks agents leave (PherPhys's pheromones, StiCo's trails) and who knows of them:
//! one list the whole team reads (global comms), or one per agent (local comms), holding
//! the marks it dropped and those it heard of. Every list is kept oldest first, by
//! (time dropped, owner), the order in which the team's one list receives them.

use crate::shared::{merge_one_hop, Delivery};

/// A mark's place in a list: (time dropped, owner), unique to the mark.
pub(crate) trait Mark: Clone {
    fn key(&self) -> (f64, usize);
}

/// PherPhys: (x, y, time dropped, owner).
impl Mark for (f64, f64, f64, usize) {
    fn key(&self) -> (f64, usize) {
        (self.2, self.3)
    }
}

/// StiCo: (x, y, owner, time dropped).
impl Mark for (f64, f64, usize, f64) {
    fn key(&self) -> (f64, usize) {
        (self.3, self.2)
    }
}

#[derive(Clone, Debug)]
pub(crate) struct Marks<M> {
    lists: Vec<Vec<M>>,
    /// The senders' lists before an exchange (one hop per exchange).
    sent: Vec<Vec<M>>,
    local: bool,
}

impl<M: Mark> Marks<M> {
    pub(crate) fn new(agents: usize, local: bool) -> Self {
        let lists = vec![Vec::new(); if local { agents } else { 1 }];
        Self { lists, sent: Vec::new(), local }
    }

    /// Which list agent `agent` reads.
    pub(crate) fn list_of(&self, agent: usize) -> usize {
        if self.local {
            agent
        } else {
            0
        }
    }

    pub(crate) fn lists(&self) -> &[Vec<M>] {
        &self.lists
    }

    /// The marks agent `agent` knows of, oldest first.
    pub(crate) fn of(&self, agent: usize) -> &[M] {
        &self.lists[self.list_of(agent)]
    }

    /// Drops, from every list, the marks before the first one still `alive`, then adds the
    /// `fresh` ones (each with its dropper) to the list their dropper reads.
    pub(crate) fn renew(
        &mut self,
        alive: impl Fn(&M) -> bool,
        fresh: impl IntoIterator<Item = (usize, M)>,
    ) {
        for list in &mut self.lists {
            let first_alive = list.iter().position(&alive).unwrap_or(list.len());
            list.drain(..first_alive);
        }
        for (agent, mark) in fresh {
            let list = self.list_of(agent);
            self.lists[list].push(mark);
        }
    }

    /// Marks alive anywhere: each agent's own (every list holds its reader's own marks).
    pub(crate) fn count(&self) -> usize {
        if !self.local {
            return self.lists[0].len();
        }
        let own = |(a, list): (usize, &Vec<M>)| list.iter().filter(|m| m.key().1 == a).count();
        self.lists.iter().enumerate().map(own).sum()
    }

    /// Each receiver takes in the marks its sender knew before the exchange.
    pub(crate) fn merge(&mut self, deliveries: &[Delivery]) {
        if !self.local || deliveries.is_empty() {
            return;
        }
        merge_one_hop(&mut self.lists, &mut self.sent, deliveries, |mine, theirs| {
            *mine = union(mine, theirs)
        });
    }
}

/// The union of two lists ordered by key, in that order, each mark once.
fn union<M: Mark>(a: &[M], b: &[M]) -> Vec<M> {
    let mut out = Vec::with_capacity(a.len().max(b.len()));
    let (mut i, mut j) = (0, 0);
    let before = |x: (f64, usize), y: (f64, usize)| x.0 < y.0 || (x.0 == y.0 && x.1 < y.1);
    while i < a.len() && j < b.len() {
        let (ka, kb) = (a[i].key(), b[j].key());
        if before(ka, kb) {
            out.push(a[i].clone());
            i += 1;
        } else if before(kb, ka) {
            out.push(b[j].clone());
            j += 1;
        } else {
            out.push(a[i].clone());
            i += 1;
            j += 1;
        }
    }
    out.extend_from_slice(&a[i..]);
    out.extend_from_slice(&b[j..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    type P = (f64, f64, f64, usize);

    fn list(keys: &[(u8, u8)]) -> Vec<P> {
        let mut v: Vec<P> = keys.iter().map(|&(t, o)| (0.0, 0.0, t as f64, o as usize)).collect();
        v.sort_by(|a, b| a.key().partial_cmp(&b.key()).unwrap());
        v.dedup_by(|a, b| a.key() == b.key());
        v
    }

    proptest! {
        #[test]
        fn the_union_of_mark_lists_is_commutative_idempotent_and_ordered(
            a in prop::collection::vec((0u8..30, 0u8..5), 0..40),
            b in prop::collection::vec((0u8..30, 0u8..5), 0..40),
        ) {
            let (a, b) = (list(&a), list(&b));
            let ab = union(&a, &b);
            prop_assert_eq!(&ab, &union(&b, &a));
            prop_assert_eq!(&union(&ab, &b), &ab);
            prop_assert_eq!(&union(&a, &a), &a);
            let mut all = a.clone();
            all.extend_from_slice(&b);
            prop_assert_eq!(ab, list(&all.iter().map(|m| (m.2 as u8, m.3 as u8)).collect::<Vec<_>>()));
        }
    }
}
