//! One container for a belief that the team holds and, with local comms, each agent holds
//! on its own: the team's (what any agent has sensed: the measures and the RL channels
//! read it) and each agent's (only its own looks inform it), merged one hop at each
//! exchange. Map beliefs and target beliefs are held this way; a controller's marks and
//! claims merge by the same hop (`merge_one_hop`).

use crate::config::CommsMode;

/// One delivered message: from `.0` to `.1`.
pub type Delivery = (usize, usize);

/// What a `Shared` holds: a belief that takes in a sender's, and says what that costs.
pub trait Belief: Clone {
    /// Takes in what `other` (a sender's copy) holds.
    fn merge_from(&mut self, other: &Self);
    /// Bytes one message spends on it.
    fn message_bytes(&self) -> u64;
}

/// The team's belief and, with local comms, each agent's own.
#[derive(Clone, Debug)]
pub struct Shared<B> {
    team: B,
    /// Each agent's own, with local comms (empty with global comms).
    own: Vec<B>,
    /// The senders' copies at an exchange, reused from exchange to exchange.
    sent: Vec<B>,
}

impl<B: Belief> Shared<B> {
    /// `team` for the team, and with local comms a copy of it for each of `agents`.
    pub fn new(team: B, mode: CommsMode, agents: usize) -> Self {
        let own = match mode {
            CommsMode::Local => vec![team.clone(); agents],
            CommsMode::Global => Vec::new(),
        };
        Self { team, own, sent: Vec::new() }
    }

    /// What the team has sensed.
    pub fn team(&self) -> &B {
        &self.team
    }

    /// What `agent` believes (its own belief with local comms), or with `None` or global
    /// comms the team's.
    pub fn of(&self, agent: Option<usize>) -> &B {
        agent.and_then(|a| self.own.get(a)).unwrap_or(&self.team)
    }

    /// What agent `agent` senses, told to the team's belief and then to its own.
    pub fn learn(&mut self, agent: usize, mut sensed: impl FnMut(&mut B)) {
        sensed(&mut self.team);
        if let Some(own) = self.own.get_mut(agent) {
            sensed(own);
        }
    }

    /// `change` to every belief: the team's, then each agent's in order.
    pub fn each(&mut self, mut change: impl FnMut(&mut B)) {
        change(&mut self.team);
        self.own.iter_mut().for_each(change);
    }
}

/// A `Shared` belief as an episode's exchange sees it.
pub trait Exchanged {
    /// One exchange: each receiver of `deliveries` takes in its sender's belief as it was
    /// before any merge.
    fn exchange(&mut self, deliveries: &[Delivery]);
    /// Bytes one message spends on its sender's belief (0 with global comms, where no
    /// message carries it).
    fn message_bytes(&self) -> u64;
}

impl<B: Belief> Exchanged for Shared<B> {
    fn exchange(&mut self, deliveries: &[Delivery]) {
        merge_one_hop(&mut self.own, &mut self.sent, deliveries, B::merge_from);
    }

    fn message_bytes(&self) -> u64 {
        if self.own.is_empty() {
            0
        } else {
            self.team.message_bytes()
        }
    }
}

/// One hop of an exchange over `held` (one item per agent): each receiver of `deliveries`
/// (sender-major) merges what its sender held before any merge. `sent` keeps the senders'
/// copies, reused from exchange to exchange.
pub(crate) fn merge_one_hop<T: Clone>(
    held: &mut [T],
    sent: &mut Vec<T>,
    deliveries: &[Delivery],
    merge: impl Fn(&mut T, &T),
) {
    let Some(first) = held.first() else { return };
    if sent.len() < held.len() {
        sent.resize(held.len(), first.clone());
    }
    let mut last = None;
    for &(s, _) in deliveries {
        if last != Some(s) {
            sent[s].clone_from(&held[s]);
            last = Some(s);
        }
    }
    for &(s, r) in deliveries {
        merge(&mut held[r], &sent[s]);
    }
}
