//! Code activation and competition (`docs/algorithm.md` §3).
//!
//! Every committed node j gets the choice value T_j = Σ_k γ_k |x_k ∧ w_jk| / (α_k + |w_jk|)
//! (Eq. 1) over the channels with γ_k > 0, computed without a division from the node's inverse
//! denominators; the uncommitted node gets Σ_k γ_k |x_k| / (α_k + n_k). The largest T wins; ties
//! go to the lowest index, and the uncommitted node counts as the last index, so ties go to
//! committed nodes. With a prediction vigilance above 0, a winner that fails template matching
//! is passed over for the next one (no match tracking).
//!
//! Every way of computing T_j here gives the same value, bit for bit: the sums are formed term
//! by term in the order of Eq. (1), and a state pass's cached state overlaps and state terms
//! are the values the definition computes.

use super::Network;
use crate::category::Category;
use crate::field::{Pattern, one_hot_index};
use crate::scalar::Scalar;

/// Template matching on every channel: |x_k ∧ w_k| ≥ ρ_k·|x_k| (Eq. 3 without a division), the
/// test of a prediction with vigilance (here) and of the learning search (`search`).
pub(super) fn passes<S: Scalar>(overlap: &[S; 3], x_norms: &[S; 3], rho: &[S; 3]) -> bool {
    (0..3).all(|k| S::ratio_at_least(overlap[k], x_norms[k], rho[k]))
}

/// The winner of a code competition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Winner {
    /// Committed node `index`.
    Committed(usize),
    /// The uncommitted node.
    Uncommitted,
}

/// The winner of a prediction and its choice value T_J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice<S> {
    /// The winning node.
    pub winner: Winner,
    /// Its choice value T_J (Eq. 1), for diagnostics.
    pub value: S,
}

/// What a state pass knows of a state: per committed node, the state overlap |x_1 ∧ w_j1| and,
/// for the configured contribution vector, the state term γ_1·|x_1 ∧ w_j1|/(α_1 + |w_j1|).
#[derive(Debug, Clone, Copy)]
pub(crate) struct PassValues<'a, S> {
    pub(crate) overlaps: &'a [S],
    pub(crate) terms: &'a [S],
}

/// A pattern as the competition sees it: the contribution vector, the pattern's one-hot action
/// (if it has one) and what a state pass knows of its state.
pub(super) struct Presentation<'a, S: Scalar, const STATE: usize, const ACTION: usize> {
    pub(super) pattern: &'a Pattern<S, STATE, ACTION>,
    pub(super) gamma: &'a [S; 3],
    /// The action of a one-hot action field.
    action: Option<usize>,
    /// The state overlaps of a state pass.
    overlaps: Option<&'a [S]>,
    /// Its state terms, when `gamma` is the configured contribution vector.
    terms: Option<&'a [S]>,
}

impl<'a, S: Scalar, const STATE: usize, const ACTION: usize> Presentation<'a, S, STATE, ACTION> {
    /// The state overlap of node `j`, cached or computed.
    #[inline]
    pub(super) fn state_overlap(&self, j: usize, node: &Category<S, STATE, ACTION>) -> S {
        cached_overlap(self.overlaps, j, &self.pattern.state, &node.state)
    }

    /// The cached state overlaps, if any.
    #[inline]
    pub(super) fn overlaps(&self) -> Option<&'a [S]> {
        self.overlaps
    }
}

/// Entry `j` of an optional cache of state overlaps, or the overlap of `x` and `w` computed.
#[inline]
pub(super) fn cached_overlap<S: Scalar>(cache: Option<&[S]>, j: usize, x: &[S], w: &[S]) -> S {
    cache
        .and_then(|c| c.get(j).copied())
        .unwrap_or_else(|| S::overlap(x, w))
}

/// Whether [`choice_term`] takes γ = 1/2 as a halving (a shift for fixed point; the same
/// value).
#[inline]
pub(crate) fn halves<S: Scalar>(gamma: S) -> bool {
    S::HALVE_IS_A_SHIFT && gamma == S::from_f32(0.5)
}

/// γ · overlap · 1/(α + norm): one channel's term of Eq. (1), without a division.
#[inline]
pub(crate) fn choice_term<S: Scalar>(gamma: S, overlap: S, inverse_denominator: S) -> S {
    let y = overlap.sat_mul(inverse_denominator);
    if halves(gamma) {
        y.halve()
    } else {
        gamma.sat_mul(y)
    }
}

/// The state channel's term of Eq. (1) for `node` with state overlap `overlap` (0 if γ_1 = 0).
#[inline]
pub(crate) fn state_term<S: Scalar, const STATE: usize, const ACTION: usize>(
    gamma: S,
    overlap: S,
    node: &Category<S, STATE, ACTION>,
) -> S {
    if gamma > S::ZERO {
        choice_term(gamma, overlap, node.inverse_denominator[0])
    } else {
        S::ZERO
    }
}

/// A field width as a scalar (the norm of an all-ones template).
pub(crate) fn width<S: Scalar>(n: usize) -> S {
    (0..n).fold(S::ZERO, |acc, _| acc.sat_add(S::ONE))
}

/// |x_k| for the three channels.
pub(super) fn input_norms<S: Scalar, const STATE: usize, const ACTION: usize>(
    pattern: &Pattern<S, STATE, ACTION>,
) -> [S; 3] {
    [
        S::norm(&pattern.state),
        S::norm(&pattern.action),
        S::norm(&pattern.reward),
    ]
}

/// Overlaps |x_k ∧ w_k| of `node` with `pattern`, on the channels with `gamma_k > 0` (0 on the
/// others); the state overlap is `state_overlap()` when it is needed.
#[inline]
pub(super) fn overlaps<S: Scalar, const STATE: usize, const ACTION: usize>(
    node: &Category<S, STATE, ACTION>,
    pattern: &Pattern<S, STATE, ACTION>,
    gamma: &[S; 3],
    state_overlap: impl FnOnce() -> S,
) -> [S; 3] {
    let mut o = [S::ZERO; 3];
    if gamma[0] > S::ZERO {
        o[0] = state_overlap();
    }
    if gamma[1] > S::ZERO {
        o[1] = S::overlap(&pattern.action, &node.action);
    }
    if gamma[2] > S::ZERO {
        o[2] = S::overlap(&pattern.reward, &node.reward);
    }
    o
}

/// Whether (t, j) comes strictly after `previous` in search order (decreasing T, then
/// increasing index).
#[inline]
pub(super) fn after<S: Scalar>(previous: Option<(S, usize)>, t: S, j: usize) -> bool {
    match previous {
        None => true,
        Some((tp, jp)) => t < tp || (t == tp && j > jp),
    }
}

/// The best node in search order strictly after `previous` = (T, index): the largest T, ties by
/// lowest index, the uncommitted node ranking after every committed node of equal T.
pub(super) fn best_after<S: Scalar>(
    scores: &[S],
    uncommitted: S,
    previous: Option<(S, usize)>,
) -> Choice<S> {
    let mut best_committed: Option<(S, usize)> = None;
    for (j, &t) in scores.iter().enumerate() {
        if after(previous, t, j) && best_committed.is_none_or(|(bt, _)| t > bt) {
            best_committed = Some((t, j));
        }
    }
    match best_committed {
        Some((t, j)) if t >= uncommitted => Choice {
            winner: Winner::Committed(j),
            value: t,
        },
        _ => Choice {
            winner: Winner::Uncommitted,
            value: uncommitted,
        },
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Network<S, STATE, ACTION, CAP>
{
    /// `pattern` with `gamma` as the competition sees it, with what a state pass knows of its
    /// state (its terms only apply to the configured contribution vector).
    pub(super) fn presentation<'a>(
        &self,
        pattern: &'a Pattern<S, STATE, ACTION>,
        gamma: &'a [S; 3],
        known: Option<PassValues<'a, S>>,
    ) -> Presentation<'a, S, STATE, ACTION> {
        Presentation {
            pattern,
            gamma,
            action: one_hot_index(&pattern.action),
            overlaps: known.map(|k| k.overlaps),
            terms: known
                .filter(|_| self.uses_contribution(gamma))
                .map(|k| k.terms),
        }
    }

    /// The choice value T_j (Eq. 1) of node `j`, whose state overlap is `state_overlap()`.
    ///
    /// With the state terms known and a one-hot action on action a, a one-hot node's value is
    /// its state term plus, if it codes action a, its cached action term (the action overlap
    /// is w_a), plus the reward term: the terms that Eq. (1) adds, in its order, without a
    /// multiplication (for another action the action term is exactly 0).
    #[inline(always)]
    pub(super) fn choice_value(
        &self,
        j: usize,
        node: &Category<S, STATE, ACTION>,
        p: &Presentation<'_, S, STATE, ACTION>,
        state_overlap: impl FnOnce() -> S,
    ) -> S {
        let gamma = p.gamma;
        let inv = &node.inverse_denominator;
        let base = p.terms.and_then(|t| t.get(j).copied());
        match (base, p.action, node.one_hot_action()) {
            (Some(base), Some(a), Some(c)) => {
                let t = if gamma[1] > S::ZERO && a == c {
                    base.sat_add(node.action_term)
                } else {
                    base
                };
                if gamma[2] > S::ZERO {
                    let o = S::overlap(&p.pattern.reward, &node.reward);
                    t.sat_add(choice_term(gamma[2], o, inv[2]))
                } else {
                    t
                }
            }
            _ => {
                let o = overlaps(node, p.pattern, gamma, state_overlap);
                (0..3)
                    .filter(|&k| gamma[k] > S::ZERO)
                    .fold(S::ZERO, |t, k| {
                        t.sat_add(choice_term(gamma[k], o[k], inv[k]))
                    })
            }
        }
    }

    /// The choice value of the all-ones uncommitted node for inputs of norms `x_norms`.
    pub(crate) fn uncommitted_score(&self, x_norms: [S; 3], gamma: &[S; 3]) -> S {
        let inv = &self.params.uncommitted_inverse;
        (0..3)
            .filter(|&k| gamma[k] > S::ZERO)
            .fold(S::ZERO, |t, k| {
                t.sat_add(choice_term(gamma[k], x_norms[k], inv[k]))
            })
    }

    /// The choice values of every committed node into `scores` (a stack buffer that needs no
    /// initialisation; passed in, as returning it would copy all of it); returns the
    /// uncommitted node's.
    pub(super) fn score_all(
        &self,
        p: &Presentation<'_, S, STATE, ACTION>,
        scores: &mut heapless::Vec<S, CAP, u16>,
    ) -> S {
        for (j, node) in self.nodes.iter().enumerate() {
            let t = self.choice_value(j, node, p, || p.state_overlap(j, node));
            // Cannot fail: there are at most CAP nodes.
            let _ = scores.push(t);
        }
        self.uncommitted_score(input_norms(p.pattern), p.gamma)
    }

    /// The overlaps |x_k ∧ w_k| of node `j` with the pattern on all three channels, the
    /// numerators of the match values m_k of Eq. (3) (an unknown node: the input norms).
    pub(super) fn match_overlaps(
        &self,
        j: usize,
        p: &Presentation<'_, S, STATE, ACTION>,
    ) -> [S; 3] {
        match self.nodes.get(j) {
            Some(node) => overlaps(node, p.pattern, &[S::ONE; 3], || p.state_overlap(j, node)),
            None => input_norms(p.pattern),
        }
    }

    /// The competition of §3 for `pattern` (see [`super::Falcon::predict`]), with what a state
    /// pass knows of its state.
    pub(crate) fn predict(
        &self,
        pattern: &Pattern<S, STATE, ACTION>,
        gamma: &[S; 3],
        known: Option<PassValues<'_, S>>,
    ) -> Choice<S> {
        let p = self.presentation(pattern, gamma, known);
        let mut scores = heapless::Vec::new();
        let uncommitted = self.score_all(&p, &mut scores);
        if !self.params.predict_with_vigilance {
            return best_after(&scores, uncommitted, None);
        }
        let input_norms = input_norms(pattern);
        let mut previous = None;
        loop {
            let choice = best_after(&scores, uncommitted, previous);
            let Winner::Committed(j) = choice.winner else {
                return choice;
            };
            let o = self.match_overlaps(j, &p);
            if passes(&o, &input_norms, &self.params.prediction_vigilance) {
                return choice;
            }
            previous = Some((choice.value, j));
        }
    }
}
