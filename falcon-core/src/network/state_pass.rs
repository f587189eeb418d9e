//! The state pass (`docs/algorithm.md` §3): what one pass over the state templates computes
//! for a state, kept for the calls that present the same state again.
//!
//! For a state x and every committed node j the pass holds the state overlap |x ∧ w_j1| and the
//! *state term* γ_1·(|x ∧ w_j1|·1/(α_1 + |w_j1|)) of Eq. (1) with the configured γ_1 (0 if it is
//! 0), and on demand the value query of the state ([`ValueQuery`]). The value query, the
//! learning search and a capacity event of the same state then read no state template and
//! multiply nothing per node.
//!
//! Contract: while a pass holds a state, its values are the definitions' for the network's
//! current nodes. Whoever changes a node's templates refreshes the pass for the nodes it
//! changed ([`StatePass::refresh`]) or forgets the pass ([`StatePass::invalidate`]); debug
//! builds check the values whenever they are used.
//!
//! The pass reads only the values of the state up to its binary tail (`kernel`), with
//! the kernel chosen once per pass, and computes the terms in a loop of its own (a loop that
//! does more keeps fewer registers for the kernel). Every value equals the definition's, bit
//! for bit. Size: 8 bytes per node for `f32` and `I16F16`, plus the state and the query.

use super::choice::{PassValues, halves, state_term};
use super::value_query::ValueQuery;
use super::{Choice, Network};
use crate::category::Category;
use crate::field::ActionSet;
use crate::kernel::{BinaryTail, OverlapPass, in_unit_range, with_tail_kernel};
use crate::scalar::Scalar;

/// The state overlaps, state terms and value query of one state (see the module docs).
#[derive(Debug, Clone)]
pub(crate) struct StatePass<S, const STATE: usize, const ACTION: usize, const CAP: usize> {
    /// The state whose values these are; `None`: the pass holds nothing.
    state: Option<[S; STATE]>,
    overlaps: [S; CAP],
    terms: [S; CAP],
    /// The value query of the state, valid when `query_current`.
    query: ValueQuery<S, ACTION>,
    query_current: bool,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    StatePass<S, STATE, ACTION, CAP>
{
    #[inline(always)]
    pub(crate) fn new() -> Self {
        Self {
            state: None,
            overlaps: [S::ZERO; CAP],
            terms: [S::ZERO; CAP],
            query: ValueQuery::new(S::ZERO),
            query_current: false,
        }
    }

    /// Whether the pass holds `state`.
    #[inline]
    pub(crate) fn is_for(&self, state: &[S; STATE]) -> bool {
        self.state.as_ref() == Some(state)
    }

    /// The values of `state`, if the pass holds it.
    #[inline]
    pub(crate) fn values_for(&self, state: &[S; STATE]) -> Option<PassValues<'_, S>> {
        self.is_for(state).then(|| self.values())
    }

    fn values(&self) -> PassValues<'_, S> {
        PassValues {
            overlaps: &self.overlaps,
            terms: &self.terms,
        }
    }

    /// Computes the state overlaps and terms of `state` (the query is computed on demand).
    pub(crate) fn fill(&mut self, net: &Network<S, STATE, ACTION, CAP>, state: &[S; STATE]) {
        overlaps_into(&net.nodes, state, &mut self.overlaps);
        terms_from_overlaps(
            net.params.contribution[0],
            &self.overlaps,
            &net.nodes,
            &mut self.terms,
        );
        self.state = Some(*state);
        self.query_current = false;
    }

    /// The values of `state`, computed unless the pass holds them.
    pub(crate) fn ensure(
        &mut self,
        net: &Network<S, STATE, ACTION, CAP>,
        state: &[S; STATE],
    ) -> PassValues<'_, S> {
        if !self.is_for(state) {
            self.fill(net, state);
        }
        self.values()
    }

    /// The value query of the held state for the configured contribution vector, computed from
    /// the terms unless it is current; `None` when the pass holds nothing or the network's
    /// query is not a pure competition (prediction vigilance).
    pub(crate) fn query(
        &mut self,
        net: &Network<S, STATE, ACTION, CAP>,
    ) -> Option<&ValueQuery<S, ACTION>> {
        let state = self.state.as_ref()?;
        if !net.caches_queries() {
            return None;
        }
        if !self.query_current {
            let uncommitted = net.uncommitted_query_score(state, &net.params.contribution);
            net.query_from_terms(uncommitted, &self.terms, &mut self.query);
            self.query_current = true;
        }
        Some(&self.query)
    }

    /// The value query of the held state if it is current (none is computed).
    pub(crate) fn kept_query(&self) -> Option<&ValueQuery<S, ACTION>> {
        (self.query_current && self.state.is_some()).then_some(&self.query)
    }

    /// The winner of action `a` in the kept value query, if it is current.
    pub(crate) fn kept_winner(&self, a: usize) -> Option<Choice<S>> {
        let only = ActionSet::from_mask(1u32.checked_shl(a as u32)?);
        self.kept_query()?.finish(only).get(a).copied().flatten()
    }

    /// After the nodes `changed` changed: recomputes their values for the held state, and
    /// brings the value query up to date if `keep_query` (else it is recomputed on demand).
    pub(crate) fn refresh(
        &mut self,
        net: &Network<S, STATE, ACTION, CAP>,
        changed: impl Iterator<Item = usize> + Clone,
        keep_query: bool,
    ) {
        let Some(state) = &self.state else {
            return;
        };
        let gamma = net.params.contribution[0];
        for j in changed.clone() {
            if let (Some(node), Some(o), Some(t)) = (
                net.nodes.get(j),
                self.overlaps.get_mut(j),
                self.terms.get_mut(j),
            ) {
                *o = S::overlap(state, &node.state);
                *t = state_term(gamma, *o, node);
            }
        }
        if keep_query && self.query_current {
            net.refresh_query(&mut self.query, &self.terms, changed);
        } else {
            self.query_current = false;
        }
    }

    /// Forgets the held state.
    pub(crate) fn invalidate(&mut self) {
        self.state = None;
        self.query_current = false;
    }
}

/// The state overlaps of `state` with every node into `overlaps`, with the kernel of the
/// state's binary tail if it lies in `[0, 1]` (the same values). Out of line: inlined into its
/// callers, its loops spilled registers on a Cortex-M0.
#[inline(never)]
fn overlaps_into<S: Scalar, const STATE: usize, const ACTION: usize>(
    nodes: &[Category<S, STATE, ACTION>],
    state: &[S; STATE],
    overlaps: &mut [S],
) {
    let tail = in_unit_range(state).then(|| BinaryTail::of(state));
    with_tail_kernel(
        tail,
        state,
        OverlapsPass {
            nodes,
            state,
            overlaps,
        },
    );
}

/// The state overlaps of every node, for one overlap kernel.
struct OverlapsPass<'a, S: Scalar, const STATE: usize, const ACTION: usize> {
    nodes: &'a [Category<S, STATE, ACTION>],
    state: &'a [S; STATE],
    overlaps: &'a mut [S],
}

impl<S: Scalar, const STATE: usize, const ACTION: usize> OverlapPass<S, STATE>
    for OverlapsPass<'_, S, STATE, ACTION>
{
    type Output = ();

    #[inline(always)]
    fn run(self, overlap: impl Fn(&[S; STATE], &[S; STATE]) -> S) {
        for (o, node) in self.overlaps.iter_mut().zip(self.nodes) {
            *o = overlap(self.state, &node.state);
        }
    }
}

/// The state terms of `nodes` from their state overlaps, into `terms`: what [`state_term`]
/// gives for each, with the test of γ_1 made once for the loop (each case of the choice term
/// has a loop of its own). Out of line, so that its loop has the registers to itself.
#[inline(never)]
fn terms_from_overlaps<S: Scalar, const STATE: usize, const ACTION: usize>(
    gamma: S,
    overlaps: &[S],
    nodes: &[Category<S, STATE, ACTION>],
    terms: &mut [S],
) {
    #[inline(always)]
    fn fill<S: Scalar, const STATE: usize, const ACTION: usize>(
        overlaps: &[S],
        nodes: &[Category<S, STATE, ACTION>],
        terms: &mut [S],
        weigh: impl Fn(S) -> S,
    ) {
        for ((&o, node), t) in overlaps.iter().zip(nodes).zip(terms.iter_mut()) {
            *t = weigh(o.sat_mul(node.inverse_denominator[0]));
        }
    }
    match (gamma > S::ZERO, halves(gamma)) {
        (false, _) => fill(overlaps, nodes, terms, |_| S::ZERO),
        (true, true) => fill(overlaps, nodes, terms, S::halve),
        (true, false) => fill(overlaps, nodes, terms, |y| gamma.sat_mul(y)),
    }
}
