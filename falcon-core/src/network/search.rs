//! The learning search (`docs/algorithm.md` §4): resonance, reset and match tracking.
//!
//! The search visits nodes in decreasing order of T (ties by index). For each candidate J it
//! computes the match m_k = |x_k ∧ w_Jk| / |x_k| (1 for an empty field) on all three channels.
//! If every m_k ≥ ρ_k the node resonates and learns (`template`). Otherwise it is reset for the
//! rest of the presentation, and if the state channel passed while the action or reward channel
//! failed, match tracking raises ρ_1 ← min(m_1 + ψ, 1). The uncommitted node always resonates,
//! so the search ends; when it wins, the pattern becomes a new node (or the capacity policy
//! decides, `capacity`).
//!
//! T does not depend on the vigilance, so the order of the search is fixed once the choice
//! values are known: the next candidate is the best node *after* the last one reset. A node
//! that fails the state test at the current ρ_1 is reset without effect (match tracking needs
//! the state channel to pass), and ρ_1 only rises during a presentation, so such a node can be
//! dropped for good. When the first candidate is reset, the search lists only the nodes that
//! pass the state test and rank above the uncommitted node ([`Candidates`], a stack buffer of
//! 6 bytes per node), drops those that fail whenever match tracking raises ρ_1, and picks the
//! next candidate among the rest. The visits that matter are exactly those of the full search,
//! in the same order.

use super::choice::{PassValues, Presentation, after, input_norms, passes};
use super::{Choice, Network, Winner, oracle};
use crate::field::Pattern;
use crate::scalar::Scalar;

/// What a learning presentation did.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum LearnOutcome {
    /// Node `index` resonated and learned the pattern.
    Resonated {
        /// The node.
        index: usize,
    },
    /// The uncommitted node won; the pattern is now committed node `index`.
    Committed {
        /// The new node.
        index: usize,
    },
    /// The network was full: node `index` was evicted and its slot now holds the pattern.
    Evicted {
        /// The reused slot.
        index: usize,
        /// The confidence the evicted node had.
        confidence: f32,
    },
    /// A perfect state match failed on another channel and the authors' lab code's overwrite option
    /// replaced node `index` with the pattern (§4).
    Overwritten {
        /// The node.
        index: usize,
    },
    /// The network was full and the pattern was not learned.
    Dropped,
    /// The network was full and [`crate::CapacityPolicy::EvictRedundant`] merged the pattern
    /// into node `index`, its closest compatible node (template learning, Eq. 4, without the
    /// vigilance test). The node now reads out the pattern's value.
    Merged {
        /// The node.
        index: usize,
    },
}

impl LearnOutcome {
    /// The node that now codes the pattern, if any.
    pub fn index(&self) -> Option<usize> {
        match *self {
            Self::Resonated { index }
            | Self::Committed { index }
            | Self::Evicted { index, .. }
            | Self::Overwritten { index }
            | Self::Merged { index } => Some(index),
            Self::Dropped => None,
        }
    }

    /// Every node whose templates this presentation changed. Caches of per-node values (such
    /// as the state pass) refresh exactly these. A capacity policy that changes several nodes
    /// in one presentation must report all of them here.
    pub fn changed_nodes(&self) -> impl Iterator<Item = usize> + Clone {
        self.index().into_iter()
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Network<S, STATE, ACTION, CAP>
{
    /// A learning presentation of `pattern` with contribution `gamma` (see the module docs).
    ///
    /// `known`, if given, is what a state pass knows of the pattern's state. `first`, if given,
    /// is the winner of the value query for the pattern's state and one-hot action: with the
    /// reward channel out of the competition (γ_3 = 0) and no prediction vigilance it is the
    /// search's first candidate (the choice values are those of the learning pattern), so the
    /// search starts there and computes the other nodes' choice values only if that node is
    /// reset. Debug builds check both against the definitions.
    pub(crate) fn learn(
        &mut self,
        pattern: &Pattern<S, STATE, ACTION>,
        gamma: &[S; 3],
        known: Option<PassValues<'_, S>>,
        first: Option<Choice<S>>,
    ) -> LearnOutcome {
        let mut first =
            first.filter(|_| gamma[2] == S::ZERO && !self.params.predict_with_vigilance);
        let p = self.presentation(pattern, gamma, known);
        debug_assert!(known.is_none_or(|k| oracle::values_are_current(self, &pattern.state, k)));
        debug_assert!(first.is_none_or(|w| oracle::is_first_candidate(self, &p, w)));
        let input_norms = input_norms(pattern);
        let mut vigilance = self.params.vigilance;
        let mut threshold = vigilance[0].sat_mul(input_norms[0]);
        let mut candidates: Option<Candidates<S, CAP>> = None;
        let mut previous = None;
        loop {
            let choice = match first.take() {
                Some(known) => known,
                None => {
                    let list = match &mut candidates {
                        Some(list) => list,
                        None => candidates.insert(self.candidates(&p, threshold, previous)),
                    };
                    list.take_best()
                }
            };
            let Winner::Committed(j) = choice.winner else {
                return self.commit(pattern, p.overlaps());
            };
            let o = self.match_overlaps(j, &p);
            if passes(&o, &input_norms, &vigilance) {
                self.learn_template(j, pattern);
                return LearnOutcome::Resonated { index: j };
            }
            // A perfect state match, |x1 ∧ w1| = |x1| (and with the second option a perfect
            // action match too: then only the reward channel failed).
            let perfect_state = o[0] >= input_norms[0];
            if perfect_state
                && (self.params.overwrite
                    || (self.params.overwrite_state_action && o[1] >= input_norms[1]))
            {
                return self.overwrite(j, pattern);
            }
            // Not every channel passed: if the state channel did, the failure came from the
            // action or reward channel, and match tracking raises the state vigilance to the
            // node's state match plus ψ (the only division of the search, once per reset).
            if o[0] >= threshold {
                let m1 = S::match_ratio(o[0], input_norms[0]);
                vigilance[0] = m1.sat_add(self.params.match_tracking).fuzzy_and(S::ONE);
                threshold = vigilance[0].sat_mul(input_norms[0]);
                if let Some(list) = &mut candidates {
                    list.retain(|k| {
                        self.nodes
                            .get(k)
                            .is_some_and(|n| p.state_overlap(k, n) >= threshold)
                    });
                }
            }
            previous = Some((choice.value, j));
        }
    }

    /// The nodes the search may still visit after `previous`: those whose state overlap is at
    /// least `threshold` (ρ_1·|x_1|) and whose choice value is at least the uncommitted node's.
    fn candidates(
        &self,
        p: &Presentation<'_, S, STATE, ACTION>,
        threshold: S,
        previous: Option<(S, usize)>,
    ) -> Candidates<S, CAP> {
        let uncommitted = self.uncommitted_score(input_norms(p.pattern), p.gamma);
        let mut list = Candidates::new(uncommitted);
        for (j, node) in self.nodes.iter().enumerate() {
            let o_state = p.state_overlap(j, node);
            if o_state < threshold {
                continue;
            }
            let t = self.choice_value(j, node, p, || o_state);
            if t >= uncommitted && after(previous, t, j) {
                list.push(t, j);
            }
        }
        list
    }
}

/// The nodes a learning search may still visit: their choice values and indices, in no
/// particular order. A stack buffer of 6 bytes per node for `f32` and `I16F16`.
struct Candidates<S, const CAP: usize> {
    value: heapless::Vec<S, CAP, u16>,
    index: heapless::Vec<u16, CAP, u16>,
    uncommitted: S,
}

impl<S: Scalar, const CAP: usize> Candidates<S, CAP> {
    fn new(uncommitted: S) -> Self {
        Self {
            value: heapless::Vec::new(),
            index: heapless::Vec::new(),
            uncommitted,
        }
    }

    fn push(&mut self, t: S, j: usize) {
        // Cannot fail: there are at most CAP nodes.
        let _ = self.value.push(t);
        let _ = self.index.push(j as u16);
    }

    /// Removes and returns the first candidate in search order (the largest T, ties by the
    /// lowest index), or the uncommitted node when none is left.
    fn take_best(&mut self) -> Choice<S> {
        let mut best: Option<(S, u16, usize)> = None;
        for (p, (&t, &j)) in self.value.iter().zip(&self.index).enumerate() {
            if best.is_none_or(|(bt, bj, _)| t > bt || (t == bt && j < bj)) {
                best = Some((t, j, p));
            }
        }
        let Some((t, j, p)) = best else {
            return Choice {
                winner: Winner::Uncommitted,
                value: self.uncommitted,
            };
        };
        self.value.swap_remove(p);
        self.index.swap_remove(p);
        Choice {
            winner: Winner::Committed(usize::from(j)),
            value: t,
        }
    }

    /// Keeps the candidates j for which `keep(j)`.
    fn retain(&mut self, keep: impl Fn(usize) -> bool) {
        let mut p = 0;
        while p < self.index.len() {
            if keep(usize::from(self.index[p])) {
                p += 1;
            } else {
                self.value.swap_remove(p);
                self.index.swap_remove(p);
            }
        }
    }
}
