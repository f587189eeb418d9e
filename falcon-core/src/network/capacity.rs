//! What a full network does (`docs/algorithm.md` §8): the capacity policies.
//!
//! When the uncommitted node wins and `CAP` nodes are committed, [`CapacityPolicy`] decides;
//! the committed count never exceeds `CAP`, and [`LearnOutcome`] reports what happened.
//!
//! - [`CapacityPolicy::EvictRedundant`] (the default) gives up the most redundant piece of
//!   knowledge. Two nodes, or a node and the pattern, are *compatible* when they code the same
//!   kind of knowledge: their action templates overlap by at least ρ̄_2 and their reward
//!   templates by at least ρ̄_3 (the baseline vigilance tests of Eq. 3 for inputs of norm 1, a
//!   one-hot action and a complement-coded reward (Q, 1 − Q)). Their closeness is the overlap of
//!   their state templates |w_1 ∧ v_1|. The policy takes the closest compatible pair among the
//!   committed nodes and the pattern (ties: the lowest index, then the lowest twin index):
//!   - if the pattern and a node form it, and the node's value w_3,1 (the Q it reads out) is at
//!     least the pattern's, the pattern is merged into the node by template learning (Eq. 4),
//!     and the node then reads out exactly the pattern's value ([`LearnOutcome::Merged`]); a
//!     pattern of higher value is never merged this way, as the first-component readout
//!     (min Q) would lose it;
//!   - otherwise two committed nodes form it: the less confident of them (ties: less recently
//!     used, then lower index; never a node used in the current step) is evicted, its twin
//!     keeps coding nearly the same states, action and value, and the pattern takes its slot
//!     ([`LearnOutcome::Evicted`]);
//!   - with no compatible pair at all it falls back to the lowest-confidence eviction.
//! - [`CapacityPolicy::EvictLowestConfidence`] evicts the node of lowest confidence (ties:
//!   least recently used, then lowest index; never a node used in the current step) and reuses
//!   its slot.
//! - [`CapacityPolicy::RefuseToLearn`] drops the pattern ([`LearnOutcome::Dropped`]).
//!
//! An evicted node's slot takes the pattern, so every other index stays put. The closest pair
//! is kept up to date incrementally by the `twins` index. A network that never fills behaves
//! the same under every policy.

use super::{LearnOutcome, Network, oracle};
use crate::category::Category;
use crate::field::{Pattern, sole_nonzero};
use crate::params::CapacityPolicy;
use crate::scalar::Scalar;

/// The state overlap |a_1 ∧ b_1| of two sets of templates if they are compatible (see the
/// module docs): their action and reward templates overlap by at least the baseline vigilance
/// ρ̄_2 and ρ̄_3.
///
/// `a_class` is the action whose weight is a's only nonzero action weight, if there is one,
/// and `state_overlap` computes the state overlap (called only for a compatible pair). When
/// both action templates have a single nonzero weight their overlap is the smaller of the two
/// weights of a common action, or 0: the comparison with ρ̄_2 needs no sum.
#[inline]
pub(super) fn twin_overlap<S: Scalar, const STATE: usize, const ACTION: usize>(
    rho: &[S; 3],
    a: (&[S; STATE], &[S; ACTION], &[S; 2]),
    a_class: Option<usize>,
    b: &Category<S, STATE, ACTION>,
    state_overlap: impl FnOnce() -> S,
) -> Option<S> {
    let action = match (a_class, b.one_hot_action()) {
        (Some(c), Some(d)) if c == d => a.1[c].fuzzy_and(b.action[c]),
        (Some(_), Some(_)) => S::ZERO,
        _ => S::overlap(a.1, &b.action),
    };
    let compatible = action >= rho[1] && S::overlap(a.2, &b.reward) >= rho[2];
    compatible.then(state_overlap)
}

/// Keeps the first (lowest-index) maximum: replaces `slot` only by a strictly larger value.
#[inline]
pub(super) fn keep_first_max<S: Scalar>(slot: &mut Option<(S, usize)>, t: S, j: usize) {
    if slot.is_none_or(|(best, _)| t > best) {
        *slot = Some((t, j));
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Network<S, STATE, ACTION, CAP>
{
    /// The uncommitted node won a full network: the capacity policy decides. `overlaps`, if
    /// given, holds the pattern's state overlaps with every node.
    pub(super) fn when_full(
        &mut self,
        pattern: &Pattern<S, STATE, ACTION>,
        overlaps: Option<&[S]>,
    ) -> LearnOutcome {
        let victim = match self.params.on_capacity {
            CapacityPolicy::RefuseToLearn => None,
            CapacityPolicy::EvictLowestConfidence => self.eviction_victim(),
            CapacityPolicy::EvictRedundant => return self.evict_redundant(pattern, overlaps),
        };
        self.evict(victim, pattern, None)
    }

    /// Writes `pattern` over node `victim`, or drops it if there is none.
    fn evict(
        &mut self,
        victim: Option<usize>,
        pattern: &Pattern<S, STATE, ACTION>,
        overlaps: Option<&[S]>,
    ) -> LearnOutcome {
        let Some(index) = victim else {
            self.stats.drops = self.stats.drops.saturating_add(1);
            return LearnOutcome::Dropped;
        };
        let confidence = self.nodes.get(index).map_or(0.0, |n| n.confidence.to_f32());
        self.write_node(index, pattern);
        self.stats.evictions = self.stats.evictions.saturating_add(1);
        if self.params.on_capacity == CapacityPolicy::EvictRedundant {
            self.twins_insert(index, overlaps);
        }
        LearnOutcome::Evicted { index, confidence }
    }

    /// [`CapacityPolicy::EvictRedundant`] (see the module docs).
    fn evict_redundant(
        &mut self,
        pattern: &Pattern<S, STATE, ACTION>,
        overlaps: Option<&[S]>,
    ) -> LearnOutcome {
        let absorber = self.closest_absorber(pattern, overlaps);
        let pair = self.closest_pair();
        if CAP <= 256 {
            debug_assert_eq!(
                pair,
                oracle::closest_pair_by_search(self),
                "twins out of date"
            );
        }
        if let Some((j, o)) = absorber
            && pair.is_none_or(|(_, _, po)| o >= po)
        {
            self.learn_template(j, pattern);
            return LearnOutcome::Merged { index: j };
        }
        let victim = pair.and_then(|(a, b, _)| self.pair_victim(a, b));
        match (victim, absorber) {
            (Some(v), _) => self.evict(Some(v), pattern, overlaps),
            // Both nodes of the pair were used in this step.
            (None, Some((j, _))) => {
                self.learn_template(j, pattern);
                LearnOutcome::Merged { index: j }
            }
            (None, None) => {
                let victim = self.eviction_victim();
                self.evict(victim, pattern, overlaps)
            }
        }
    }

    /// The closest node compatible with `pattern` whose value w_3,1 is at least the pattern's
    /// (ties: the lowest index), and their overlap; `overlaps` holds the pattern's state
    /// overlaps.
    fn closest_absorber(
        &self,
        pattern: &Pattern<S, STATE, ACTION>,
        overlaps: Option<&[S]>,
    ) -> Option<(usize, S)> {
        let x = (&pattern.state, &pattern.action, &pattern.reward);
        let class = sole_nonzero(&pattern.action);
        let mut best: Option<(S, usize)> = None;
        for (j, node) in self.nodes.iter().enumerate() {
            if pattern.reward[0] > node.reward[0] {
                continue;
            }
            let state_overlap =
                || super::choice::cached_overlap(overlaps, j, &pattern.state, &node.state);
            if let Some(o) = twin_overlap(&self.params.vigilance, x, class, node, state_overlap) {
                keep_first_max(&mut best, o, j);
            }
        }
        best.map(|(o, j)| (j, o))
    }

    /// The node of the pair (`a`, `b`) to evict: the less confident, then the less recently
    /// used, then the lower index; never a node used in the current step.
    fn pair_victim(&self, a: usize, b: usize) -> Option<usize> {
        let clock = self.clock;
        let rank = |j: usize| {
            self.nodes
                .get(j)
                .filter(|n| n.last_used != clock)
                .map(|n| (n.confidence, n.last_used, j))
        };
        match (rank(a), rank(b)) {
            (Some(x), Some(y)) => {
                let x_first = x.0 < y.0 || (x.0 == y.0 && (x.1, x.2) < (y.1, y.2));
                Some(if x_first { x.2 } else { y.2 })
            }
            (Some(x), None) | (None, Some(x)) => Some(x.2),
            (None, None) => None,
        }
    }

    /// The node to evict: lowest confidence, then least recently used, then lowest index; never
    /// a node used in the current step.
    fn eviction_victim(&self) -> Option<usize> {
        let clock = self.clock;
        let mut victim: Option<(usize, S, u32)> = None;
        for (j, node) in self.nodes.iter().enumerate() {
            if node.last_used == clock {
                continue;
            }
            let better = match victim {
                None => true,
                Some((_, c, used)) => {
                    node.confidence < c || (node.confidence == c && node.last_used < used)
                }
            };
            if better {
                victim = Some((j, node.confidence, node.last_used));
            }
        }
        victim.map(|(j, _, _)| j)
    }
}
