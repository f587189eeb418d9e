//! Node confidence (`docs/algorithm.md` §8): reinforcement, penalty, decay and pruning.
//!
//! Every committed node has a confidence c_j in `[0, 1]`, starting at the initial confidence.
//! A node the agent's learning step rewards is reinforced, c ← c + η(1 − c); one it punishes
//! is penalized, c ← c − ζc; at the end of every step every confidence decays, c ← c − δc.
//! Pruning removes the nodes whose confidence fell below τ. Confidences only order nodes for
//! the capacity policy and pruning; they never enter the choice function.

use super::Network;
use crate::scalar::Scalar;

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Network<S, STATE, ACTION, CAP>
{
    /// c ← c + η(1 − c) on node `index` (nothing for an unknown index).
    pub(super) fn reinforce(&mut self, index: usize) {
        let eta = self.params.reinforce;
        if let Some(node) = self.nodes.get_mut(index) {
            let c = node.confidence;
            node.confidence = c.sat_add(eta.sat_mul(S::ONE.sat_sub(c))).clamp01();
        }
    }

    /// c ← c − ζc on node `index` (nothing for an unknown index).
    pub(super) fn penalize(&mut self, index: usize) {
        let zeta = self.params.penalize;
        if let Some(node) = self.nodes.get_mut(index) {
            let c = node.confidence;
            node.confidence = c.sat_sub(zeta.sat_mul(c)).clamp01();
        }
    }

    /// c ← c − δc on every node, and the step clock advances.
    pub(super) fn end_step(&mut self) {
        let delta = self.params.decay;
        // δ and c lie in [0, 1], so δ·c ≤ c (rounded too: c is representable) and
        // c − δ·c lies in [0, c]: no clamp is needed.
        for node in self.nodes.iter_mut() {
            let c = node.confidence;
            node.confidence = c.sat_sub(delta.sat_mul(c));
            debug_assert!(node.confidence >= S::ZERO && node.confidence <= c);
        }
        self.clock = self.clock.wrapping_add(1);
    }

    /// Removes every node whose confidence is below τ, keeping the order of the others;
    /// returns how many were removed.
    pub(super) fn prune(&mut self) -> usize {
        let tau = self.params.prune_threshold;
        let before = self.nodes.len();
        self.nodes.retain(|n| n.confidence >= tau);
        let removed = before - self.nodes.len();
        if removed > 0 {
            self.twins.forget();
        }
        self.stats.pruned = self.stats.pruned.saturating_add(removed as u32);
        removed
    }
}
