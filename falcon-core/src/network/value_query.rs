//! The value query of TD-FALCON (`docs/algorithm.md` §6.2): the winner of the competition for
//! one state and every action at once.
//!
//! For action a the query presents the state, the one-hot action a and the reward field
//! (1, 1). A node whose action template is one-hot on action c (every TD-FALCON node: it learns
//! one-hot actions with fuzzy AND) scores T(c) = (state + action) + reward terms, and for every
//! other action the action term is 0, so T(a) = state + reward terms. So one pass over the
//! nodes keeps, per action class c, the best node of that class with its own action (`own`)
//! and without it (`class_best`), and per action the best node whose action template is not
//! one-hot (`general`); [`ValueQuery::finish`] reads the winner of every valid action from
//! them. Sums are formed in the order of Eq. (1), so the values and winners are exactly those
//! of one prediction per action.

use super::choice::{PassValues, cached_overlap, choice_term, state_term};
use super::{Choice, Network, Winner, oracle};
use crate::category::Category;
use crate::field::{ActionSet, Pattern, one_hot};
use crate::scalar::Scalar;

/// The slots of the value query of one state, before the valid actions are known (see the
/// module docs). Slots hold (T, index); -1 marks an empty slot (choice values are never
/// negative), and ties go to the lowest index, whatever the order of insertion. 3 · ACTION · 8
/// bytes plus one scalar (124 bytes for the minefield).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ValueQuery<S, const ACTION: usize> {
    own: [(S, u16); ACTION],
    class_best: [(S, u16); ACTION],
    general: [(S, u16); ACTION],
    pub(super) uncommitted: S,
}

/// The index of an empty [`ValueQuery`] slot.
const EMPTY_SLOT: u16 = u16::MAX;

/// An empty [`ValueQuery`] slot: a value below every choice value (−1) and the largest index.
fn empty_slot<S: Scalar>() -> (S, u16) {
    (S::ZERO.sat_sub(S::ONE), EMPTY_SLOT)
}

/// Whether the node and value `y` take a slot from `x`: a larger value, or the same value and a
/// lower index. A node beats an empty slot ([`empty_slot`]): choice values are at least 0.
#[inline(always)]
fn beats<S: Scalar>(y: (S, u16), x: (S, u16)) -> bool {
    y.0 > x.0 || (y.0 == x.0 && y.1 < x.1)
}

impl<S: Scalar, const ACTION: usize> ValueQuery<S, ACTION> {
    /// An empty query whose uncommitted node has the value `uncommitted`.
    pub(crate) fn new(uncommitted: S) -> Self {
        let empty = empty_slot();
        Self {
            own: [empty; ACTION],
            class_best: [empty; ACTION],
            general: [empty; ACTION],
            uncommitted,
        }
    }

    /// Whether node `j` holds a slot.
    fn holds(&self, j: usize) -> bool {
        let j = j as u16;
        self.own
            .iter()
            .chain(&self.class_best)
            .chain(&self.general)
            .any(|&(_, i)| i == j)
    }

    /// Whether node `j`, which holds a slot, still holds exactly those of its slots with its
    /// new state term `base` when its values did not fall: then the slots take the new values
    /// and the query is up to date (every other node's value was at most the old one, and an
    /// equal one had a higher index). Only for a one-hot node with γ_3 = 0 whose slots are
    /// those of its own class; otherwise `false` (recompute).
    fn keeps<const STATE: usize>(
        &mut self,
        j: usize,
        base: S,
        node: &Category<S, STATE, ACTION>,
        gamma: &[S; 3],
    ) -> bool {
        let c = usize::from(node.one_hot);
        let ju = j as u16;
        if gamma[2] > S::ZERO || c >= ACTION || self.general.iter().any(|&(_, i)| i == ju) {
            return false;
        }
        let foreign =
            |slots: &[(S, u16)]| slots.iter().enumerate().any(|(k, s)| k != c && s.1 == ju);
        if foreign(&self.own) || foreign(&self.class_best) {
            return false; // the node changed its class
        }
        let own_t = if gamma[1] > S::ZERO {
            base.sat_add(node.action_term)
        } else {
            base
        };
        let (own, class) = (self.own[c], self.class_best[c]);
        let own_ok = own.1 != ju || own_t >= own.0;
        let class_ok = class.1 != ju || base >= class.0;
        if !(own_ok && class_ok) {
            return false;
        }
        // Enter the new values (a slot it did not hold: the usual rule).
        for (slot, t) in [(&mut self.own[c], own_t), (&mut self.class_best[c], base)] {
            if slot.1 == ju || beats((t, ju), *slot) {
                *slot = (t, ju);
            }
        }
        true
    }

    /// Enters node `j`, whose state term is `base`, into the slots it beats. The node's own
    /// action term is its cached one when `cached_action_term` (γ_2 is the configured one).
    ///
    /// `PLAIN` is the common case compiled on its own: γ_2 > 0, γ_3 = 0, the cached action
    /// term, and nodes entered in index order, where a node takes a slot exactly when its
    /// value is larger (the slot is empty or holds a lower index).
    #[inline(always)]
    fn add<const PLAIN: bool, const STATE: usize>(
        &mut self,
        j: usize,
        base: S,
        node: &Category<S, STATE, ACTION>,
        gamma: &[S; 3],
        cached_action_term: bool,
    ) {
        debug_assert!(base >= S::ZERO);
        let c = usize::from(node.one_hot);
        let (Some(own), Some(class)) = (self.own.get_mut(c), self.class_best.get_mut(c)) else {
            return self.add_general(j, base, node, gamma);
        };
        let (with_action, with_reward, cached_action_term) = if PLAIN {
            (true, false, true)
        } else {
            (gamma[1] > S::ZERO, gamma[2] > S::ZERO, cached_action_term)
        };
        let inv = &node.inverse_denominator;
        let t = if !with_action {
            base
        } else if cached_action_term {
            base.sat_add(node.action_term)
        } else {
            base.sat_add(choice_term(gamma[1], node.action[c], inv[1]))
        };
        let (own_t, class_t) = if with_reward {
            let r = choice_term(gamma[2], S::norm(&node.reward), inv[2]);
            (t.sat_add(r), base.sat_add(r))
        } else {
            (t, base)
        };
        let j = j as u16;
        for (slot, t) in [(own, own_t), (class, class_t)] {
            let takes = if PLAIN {
                t > slot.0
            } else {
                beats((t, j), *slot)
            };
            if takes {
                *slot = (t, j);
            }
        }
    }

    /// [`ValueQuery::add`] for a node whose action template is not one-hot: it is scored for
    /// every action. Out of line: TD-FALCON's nodes are all one-hot.
    #[inline(never)]
    fn add_general<const STATE: usize>(
        &mut self,
        j: usize,
        base: S,
        node: &Category<S, STATE, ACTION>,
        gamma: &[S; 3],
    ) {
        let inv = &node.inverse_denominator;
        let reward =
            (gamma[2] > S::ZERO).then(|| choice_term(gamma[2], S::norm(&node.reward), inv[2]));
        let j = j as u16;
        for (slot, &w) in self.general.iter_mut().zip(&node.action) {
            let t = if gamma[1] > S::ZERO {
                base.sat_add(choice_term(gamma[1], w, inv[1]))
            } else {
                base
            };
            let t = reward.map_or(t, |r| t.sat_add(r));
            if beats((t, j), *slot) {
                *slot = (t, j);
            }
        }
    }

    /// The winner and its choice value for every action in `valid` (`None` for the others).
    ///
    /// For action a the candidates are its own slot, its general slot and the class slots of
    /// the other classes. The class slot of a's own class may join them, as it never beats a's
    /// own slot: its node is of class a, and with its action term (at least 0) it is valued at
    /// least as much in a's own slot, which keeps the first node of the largest value. So the
    /// best class slot of all stands for those of the other classes.
    pub(crate) fn finish(&self, valid: ActionSet) -> [Option<Choice<S>>; ACTION] {
        let better = |x, y| if beats(y, x) { y } else { x };
        let class = self
            .class_best
            .iter()
            .fold(empty_slot(), |x, &y| better(x, y));
        let mut out = [None; ACTION];
        for (a, out) in out.iter_mut().enumerate() {
            if !valid.contains(a) {
                continue;
            }
            let best = better(better(self.own[a], self.general[a]), class);
            *out = Some(if best.1 != EMPTY_SLOT && best.0 >= self.uncommitted {
                Choice {
                    winner: Winner::Committed(usize::from(best.1)),
                    value: best.0,
                }
            } else {
                Choice {
                    winner: Winner::Uncommitted,
                    value: self.uncommitted,
                }
            });
        }
        out
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Network<S, STATE, ACTION, CAP>
{
    /// The uncommitted node's choice value in the value query for `state`.
    pub(crate) fn uncommitted_query_score(&self, state: &[S; STATE], gamma: &[S; 3]) -> S {
        let x_state = S::norm(state);
        self.uncommitted_score([x_state, S::ONE, S::ONE.sat_add(S::ONE)], gamma)
    }

    /// The value query for `state` with contribution `gamma` (see [`super::Falcon::predict_actions`]),
    /// with what a state pass knows of the state.
    pub(crate) fn predict_actions(
        &self,
        state: &[S; STATE],
        valid: ActionSet,
        gamma: &[S; 3],
        known: Option<PassValues<'_, S>>,
    ) -> [Option<Choice<S>>; ACTION] {
        if self.params.predict_with_vigilance {
            let mut out = [None; ACTION];
            for (a, slot) in out
                .iter_mut()
                .enumerate()
                .filter(|(a, _)| valid.contains(*a))
            {
                let pattern = Pattern {
                    state: *state,
                    action: one_hot(a),
                    reward: [S::ONE; 2],
                };
                *slot = Some(self.predict(&pattern, gamma, known));
            }
            return out;
        }
        match known {
            Some(k) if self.uses_contribution(gamma) => {
                self.query_by(state, valid, gamma, |j, _| {
                    k.terms.get(j).copied().unwrap_or(S::ZERO)
                })
            }
            _ => {
                let overlaps = known.map(|k| k.overlaps);
                self.query_by(state, valid, gamma, |j, node| {
                    let o = cached_overlap(overlaps, j, state, &node.state);
                    state_term(gamma[0], o, node)
                })
            }
        }
    }

    /// The value query without prediction vigilance, with node j's state term of Eq. (1)
    /// given by `state_term(j, node)`.
    fn query_by(
        &self,
        state: &[S; STATE],
        valid: ActionSet,
        gamma: &[S; 3],
        state_term: impl Fn(usize, &Category<S, STATE, ACTION>) -> S,
    ) -> [Option<Choice<S>>; ACTION] {
        let mut query = ValueQuery::new(self.uncommitted_query_score(state, gamma));
        let cached_action_term = gamma[1] == self.params.contribution[1];
        for (j, node) in self.nodes.iter().enumerate() {
            query.add::<false, STATE>(j, state_term(j, node), node, gamma, cached_action_term);
        }
        query.finish(valid)
    }

    /// The value query of the configured contribution vector from the state terms of every
    /// node (uncommitted value `uncommitted`), into `query` (in place: it is some 30 words).
    /// The common case (γ_1, γ_2 > 0, γ_3 = 0) has a loop of its own.
    pub(crate) fn query_from_terms(
        &self,
        uncommitted: S,
        terms: &[S],
        query: &mut ValueQuery<S, ACTION>,
    ) {
        #[inline(always)]
        fn fill<S: Scalar, const PLAIN: bool, const STATE: usize, const ACTION: usize>(
            nodes: &[Category<S, STATE, ACTION>],
            terms: &[S],
            gamma: &[S; 3],
            query: &mut ValueQuery<S, ACTION>,
        ) {
            for (j, (node, &t)) in nodes.iter().zip(terms).enumerate() {
                query.add::<PLAIN, STATE>(j, t, node, gamma, true);
            }
        }
        *query = ValueQuery::new(uncommitted);
        let gamma = &self.params.contribution;
        if gamma[0] > S::ZERO && gamma[1] > S::ZERO && gamma[2] == S::ZERO {
            fill::<S, true, STATE, ACTION>(&self.nodes, terms, gamma, query);
        } else {
            fill::<S, false, STATE, ACTION>(&self.nodes, terms, gamma, query);
        }
    }

    /// Brings `query` (for the state whose current terms are `terms`) up to date after the
    /// nodes `changed` changed: a changed node that held no slot enters the slots it now
    /// qualifies for; if it held one (its value may have fallen), the query is computed again
    /// from the terms (no template is read).
    pub(crate) fn refresh_query(
        &self,
        query: &mut ValueQuery<S, ACTION>,
        terms: &[S],
        changed: impl Iterator<Item = usize>,
    ) {
        let gamma = &self.params.contribution;
        for j in changed {
            match (self.nodes.get(j), terms.get(j)) {
                (Some(node), Some(&t)) if !query.holds(j) => {
                    query.add::<false, STATE>(j, t, node, gamma, true)
                }
                (Some(node), Some(&t)) if query.keeps(j, t, node, gamma) => {}
                _ => {
                    self.query_from_terms(query.uncommitted, terms, query);
                    return;
                }
            }
        }
        debug_assert!(oracle::query_is_fresh(self, query, terms));
    }
}
