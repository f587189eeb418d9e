//! Debug-build checks of the network's caches against the definitions they stand for.
//!
//! Each function recomputes a cached value the slow way and says whether the cache holds it;
//! the callers assert them with `debug_assert!`, so release builds compile them but never run
//! them. The test suites and the fuzz targets run in debug builds, so every shortcut of the
//! network is checked on every input they make.

use super::choice::{PassValues, Presentation, best_after, state_term};
use super::value_query::ValueQuery;
use super::{Choice, Network};
use crate::scalar::Scalar;

/// Whether `known` holds the state overlaps and state terms of `state` for every node.
pub(super) fn values_are_current<
    S: Scalar,
    const STATE: usize,
    const ACTION: usize,
    const CAP: usize,
>(
    net: &Network<S, STATE, ACTION, CAP>,
    state: &[S; STATE],
    known: PassValues<'_, S>,
) -> bool {
    let gamma = net.params.contribution[0];
    known.overlaps.len() >= net.nodes.len()
        && known.terms.len() >= net.nodes.len()
        && net.nodes.iter().enumerate().all(|(j, node)| {
            let o = S::overlap(state, &node.state);
            known.overlaps[j] == o && known.terms[j] == state_term(gamma, o, node)
        })
}

/// Whether `first` is the winner of the competition of presentation `p` (the learning
/// search's first candidate).
pub(super) fn is_first_candidate<
    S: Scalar,
    const STATE: usize,
    const ACTION: usize,
    const CAP: usize,
>(
    net: &Network<S, STATE, ACTION, CAP>,
    p: &Presentation<'_, S, STATE, ACTION>,
    first: Choice<S>,
) -> bool {
    let mut scores = heapless::Vec::new();
    let uncommitted = net.score_all(p, &mut scores);
    best_after(&scores, uncommitted, None) == first
}

/// The closest compatible pair by a search over all pairs (what the twins index must find).
pub(super) fn closest_pair_by_search<
    S: Scalar,
    const STATE: usize,
    const ACTION: usize,
    const CAP: usize,
>(
    net: &Network<S, STATE, ACTION, CAP>,
) -> Option<(usize, usize, S)> {
    let mut best: Option<(usize, usize, S)> = None;
    for a in 0..net.nodes.len() {
        for b in 0..net.nodes.len() {
            if a == b {
                continue;
            }
            if let Some(o) = net.node_overlap(a, b)
                && best.is_none_or(|(_, _, bo)| o > bo)
            {
                best = Some((a, b, o));
            }
        }
    }
    best
}

/// Whether `query` is the value query a fresh computation from `terms` gives.
pub(super) fn query_is_fresh<
    S: Scalar,
    const STATE: usize,
    const ACTION: usize,
    const CAP: usize,
>(
    net: &Network<S, STATE, ACTION, CAP>,
    query: &ValueQuery<S, ACTION>,
    terms: &[S],
) -> bool {
    let mut fresh = ValueQuery::new(query.uncommitted);
    net.query_from_terms(query.uncommitted, terms, &mut fresh);
    fresh == *query
}
