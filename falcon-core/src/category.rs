//! Category nodes of the F2 field (§1, §3, §8).
//!
//! A committed category node `j` holds one *template* (weight vector) per channel, w_j^c1 (state),
//! w_j^c2 (action) and w_j^c3 (reward), plus the bookkeeping of §8: its confidence c_j and
//! the step at which a learning presentation last selected it.
//!
//! The uncommitted node is not stored: its templates are all ones by definition (§3), so
//! the network computes its choice and match values in closed form. This is what keeps "exactly
//! one uncommitted node at all times" true by construction, and the RAM at what the committed
//! templates need.

use crate::field::sole_nonzero;
use crate::scalar::Scalar;

/// 1 / (α + |w|): the inverse choice denominator of a template.
fn inverse<S: Scalar>(alpha: S, template: &[S]) -> S {
    S::ONE.sat_div(alpha.sat_add(S::norm(template)))
}

/// A committed category node: its three templates and its confidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Category<S: Scalar, const STATE: usize, const ACTION: usize> {
    pub(crate) state: [S; STATE],
    pub(crate) action: [S; ACTION],
    pub(crate) reward: [S; 2],
    /// 1 / (α_k + |w_k|) per channel: the denominators of the choice function, inverted once
    /// when the node learns (see [`crate::scalar`] on division-free kernels).
    pub(crate) inverse_denominator: [S; 3],
    /// The action c if the action template is one-hot on c (1 at c or any value > 0, 0
    /// elsewhere), `u8::MAX` otherwise: lets the value query read one action weight per node.
    pub(crate) one_hot: u8,
    /// For a one-hot node, the action channel's term of the choice function for an input of
    /// its own action, γ_2·(w_c·(1 / (α_2 + |w_2|))) with the network's configured γ_2 (0 for
    /// other nodes): the value query adds it to the state term instead of multiplying twice
    /// per node and query.
    pub(crate) action_term: S,
    pub(crate) confidence: S,
    pub(crate) last_used: u32,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize> Category<S, STATE, ACTION> {
    /// A node holding the given templates, with confidence `confidence`, last used at `step`,
    /// for choice parameters `alpha` and the action channel's contribution `gamma_action`.
    pub(crate) fn new(
        templates: ([S; STATE], [S; ACTION], [S; 2]),
        alpha: &[S; 3],
        gamma_action: S,
        confidence: S,
        step: u32,
    ) -> Self {
        let (state, action, reward) = templates;
        let mut node = Self {
            state,
            action,
            reward,
            inverse_denominator: [S::ZERO; 3],
            one_hot: u8::MAX,
            action_term: S::ZERO,
            confidence,
            last_used: step,
        };
        node.refresh(alpha, gamma_action, [true; 3]);
        node
    }

    /// Recomputes the inverse denominators of the channels whose templates changed (the others
    /// keep theirs: the same norm gives the same inverse) and the cached action term.
    pub(crate) fn refresh(&mut self, alpha: &[S; 3], gamma_action: S, changed: [bool; 3]) {
        if changed[0] {
            self.inverse_denominator[0] = inverse(alpha[0], &self.state);
        }
        if changed[1] {
            self.inverse_denominator[1] = inverse(alpha[1], &self.action);
        }
        if changed[2] {
            self.inverse_denominator[2] = inverse(alpha[2], &self.reward);
        }
        self.one_hot = sole_nonzero(&self.action).map_or(u8::MAX, |c| c as u8);
        self.action_term = match self.one_hot_action() {
            Some(c) => gamma_action.sat_mul(self.action[c].sat_mul(self.inverse_denominator[1])),
            None => S::ZERO,
        };
    }

    /// The action on which the action template is one-hot (its only nonzero weight), if any.
    pub fn one_hot_action(&self) -> Option<usize> {
        let c = usize::from(self.one_hot);
        (c < ACTION).then_some(c)
    }

    /// The inverse choice denominators 1 / (α_k + |w_k|), per channel.
    pub fn inverse_denominators(&self) -> &[S; 3] {
        &self.inverse_denominator
    }

    /// The state template w^c1.
    pub fn state_template(&self) -> &[S; STATE] {
        &self.state
    }

    /// The action template w^c2.
    pub fn action_template(&self) -> &[S; ACTION] {
        &self.action
    }

    /// The reward template w^c3. With β = 1 it is (min Q, 1 − max Q) of the Q values the node
    /// has learned (§4 step 6).
    pub fn reward_template(&self) -> &[S; 2] {
        &self.reward
    }

    /// The confidence c_j in `[0, 1]` (§8).
    pub fn confidence(&self) -> S {
        self.confidence
    }

    /// The value of the network's step clock when a learning presentation last resonated with or
    /// committed this node.
    pub fn last_used(&self) -> u32 {
        self.last_used
    }

    /// Whether every template value lies in `[0, 1]` and the confidence too.
    pub fn is_well_formed(&self) -> bool {
        let unit = |v: &S| *v >= S::ZERO && *v <= S::ONE;
        self.state.iter().all(unit)
            && self.action.iter().all(unit)
            && self.reward.iter().all(unit)
            && unit(&self.confidence)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn node<const ACTION: usize>(
        state: [f32; 2],
        action: [f32; ACTION],
        reward: [f32; 2],
        confidence: f32,
    ) -> Category<f32, 2, ACTION> {
        Category::new((state, action, reward), &[0.1; 3], 1.0, confidence, 0)
    }

    #[test]
    fn well_formed_means_every_value_in_the_unit_interval() {
        assert!(node([0.0, 1.0], [0.0, 1.0], [0.5, 0.5], 1.0).is_well_formed());
        assert!(!node([1.5, 1.0], [0.0, 1.0], [0.5, 0.5], 1.0).is_well_formed());
        assert!(!node([0.0, 1.0], [-0.5, 1.0], [0.5, 0.5], 1.0).is_well_formed());
        assert!(!node([0.0, 1.0], [0.0, 1.0], [0.5, 1.5], 1.0).is_well_formed());
        assert!(!node([0.0, 1.0], [0.0, 1.0], [0.5, 0.5], 1.5).is_well_formed());
        assert!(!node([0.0, 1.0], [0.0, 1.0], [0.5, 0.5], f32::NAN).is_well_formed());
    }

    #[test]
    fn the_one_hot_sentinel_is_no_action_even_for_255_actions() {
        assert_eq!(
            node([0.5; 2], [0.0, 0.3], [1.0, 0.0], 1.0).one_hot_action(),
            Some(1)
        );
        assert_eq!(
            node([0.5; 2], [0.2, 0.3], [1.0, 0.0], 1.0).one_hot_action(),
            None
        );
        // The sentinel u8::MAX is a valid index only of a 256-action template.
        assert_eq!(
            node([0.5; 2], [0.5; 255], [1.0, 0.0], 1.0).one_hot_action(),
            None
        );
    }
}
