//! Template learning and node creation (`docs/algorithm.md` §4).
//!
//! A resonating node learns w ← (1 − β)w + β(x ∧ w) on every channel (Eq. 4) and recomputes
//! the inverse denominators of the channels whose template changed; fuzzy-ART learning never
//! increases a weight. When the uncommitted node wins, its templates become the input: the
//! pattern is committed as a new node with the initial confidence, unless the network is full,
//! when the capacity policy decides (`capacity`).

use super::{LearnOutcome, Network};
use crate::category::Category;
use crate::field::Pattern;
use crate::scalar::Scalar;

/// w ← (1 − β)w + β(x ∧ w), Eq. (4). Returns whether any weight changed.
///
/// With β = 1 (fast learning, the default) this is w ← x ∧ w: 0·w + 1·m is exactly m for both
/// scalars (the sum's sign of zero aside, which the final clamp makes +0 either way), so no
/// product is computed.
fn learn_channel<S: Scalar>(w: &mut [S], x: &[S], beta: S) -> bool {
    let mut changed = false;
    if beta == S::ONE {
        for (wi, &xi) in w.iter_mut().zip(x) {
            let old = *wi;
            *wi = xi.fuzzy_and(old).clamp01();
            changed |= *wi != old;
        }
        return changed;
    }
    let keep = S::ONE.sat_sub(beta);
    for (wi, &xi) in w.iter_mut().zip(x) {
        let old = *wi;
        // Exactly, (1 − β)w + β(x ∧ w) ≤ w; the two rounded products can sum to one unit
        // above w (I16F16: (1 − β)·0.5 and β·0.5 both rounding up when β's last bit is set),
        // so the result is capped at w.
        *wi = keep
            .sat_mul(old)
            .sat_add(beta.sat_mul(xi.fuzzy_and(old)))
            .fuzzy_and(old)
            .clamp01();
        debug_assert!(*wi <= old, "fuzzy-ART learning never increases a weight");
        changed |= *wi != old;
    }
    changed
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Network<S, STATE, ACTION, CAP>
{
    /// Template learning, Eq. (4), on node `j`.
    pub(super) fn learn_template(&mut self, j: usize, pattern: &Pattern<S, STATE, ACTION>) {
        let beta = self.params.learning_rate;
        let clock = self.clock;
        let Some(node) = self.nodes.get_mut(j) else {
            return;
        };
        let changed = [
            learn_channel(&mut node.state, &pattern.state, beta[0]),
            learn_channel(&mut node.action, &pattern.action, beta[1]),
            learn_channel(&mut node.reward, &pattern.reward, beta[2]),
        ];
        node.refresh(&self.params.choice, self.params.contribution[1], changed);
        node.last_used = clock;
        debug_assert!(node.is_well_formed());
    }

    /// A fresh node holding `pattern`, with the initial confidence, used now.
    fn fresh_node(&self, pattern: &Pattern<S, STATE, ACTION>) -> Category<S, STATE, ACTION> {
        Category::new(
            (pattern.state, pattern.action, pattern.reward),
            &self.params.choice,
            self.params.contribution[1],
            self.params.initial_confidence,
            self.clock,
        )
    }

    /// Replaces node `j` by a fresh node holding `pattern`.
    pub(super) fn write_node(&mut self, j: usize, pattern: &Pattern<S, STATE, ACTION>) {
        let fresh = self.fresh_node(pattern);
        if let Some(node) = self.nodes.get_mut(j) {
            *node = fresh;
        }
    }

    /// The authors' lab code's overwrite on a perfect state match (§4): every *weight* of node `j`
    /// becomes the input; the node keeps its confidence, as the authors' lab code does.
    pub(super) fn overwrite(
        &mut self,
        j: usize,
        pattern: &Pattern<S, STATE, ACTION>,
    ) -> LearnOutcome {
        let confidence = self.nodes.get(j).map(|n| n.confidence);
        self.write_node(j, pattern);
        if let (Some(c), Some(node)) = (confidence, self.nodes.get_mut(j)) {
            node.confidence = c;
        }
        self.twins.forget();
        self.stats.overwrites = self.stats.overwrites.saturating_add(1);
        LearnOutcome::Overwritten { index: j }
    }

    /// The uncommitted node won: commit the pattern, or apply the capacity policy when the
    /// network is full. `overlaps`, if given, holds the pattern's state overlaps with every
    /// node (as the search used them).
    pub(super) fn commit(
        &mut self,
        pattern: &Pattern<S, STATE, ACTION>,
        overlaps: Option<&[S]>,
    ) -> LearnOutcome {
        let fresh = self.fresh_node(pattern);
        let index = self.nodes.len();
        if self.nodes.push(fresh).is_ok() {
            self.twins.forget();
            return LearnOutcome::Committed { index };
        }
        self.when_full(pattern, overlaps)
    }
}
