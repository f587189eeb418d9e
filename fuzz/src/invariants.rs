//! The invariants every network and agent must satisfy after every call.
//!
//! - every template value and confidence is in `[0, 1]`, the inverse choice denominators are
//!   positive, the one-hot action cache agrees with the action template;
//! - at most `CAP` committed nodes;
//! - exactly one uncommitted node: it is implicit in the core (never stored), so this holds by
//!   construction; what can be checked is its footprint: a presentation commits at most one node,
//!   at the next free index ([`check_outcome`]);
//! - Q values in `[0, 1]`.

use falcon_core::{Falcon, LearnOutcome, Scalar};

/// The structural invariants of a network.
pub fn check_network<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>(
    net: &Falcon<S, STATE, ACTION, CAP>,
) {
    assert!(
        net.len() <= CAP,
        "{} nodes in a network of capacity {CAP}",
        net.len()
    );
    assert_eq!(net.categories().len(), net.len());
    for (j, node) in net.categories().iter().enumerate() {
        assert!(
            node.is_well_formed(),
            "node {j} is not well formed: {node:?}"
        );
        for (k, inv) in node.inverse_denominators().iter().enumerate() {
            assert!(
                *inv > S::ZERO,
                "node {j}: inverse denominator {k} is {inv:?}: {node:?}"
            );
        }
        let nonzero: Vec<usize> = node
            .action_template()
            .iter()
            .enumerate()
            .filter(|(_, w)| **w != S::ZERO)
            .map(|(a, _)| a)
            .collect();
        let expected = (nonzero.len() == 1).then(|| nonzero[0]);
        assert_eq!(node.one_hot_action(), expected, "node {j}: {node:?}");
    }
}

/// A value that must be a Q value (or a confidence, ε, ...): finite, in `[0, 1]`.
#[track_caller]
pub fn check_unit(what: &str, v: f32) {
    assert!((0.0..=1.0).contains(&v), "{what} = {v} is outside [0, 1]");
}

/// What a learning presentation reports agrees with the node count before (`before`) and
/// after (`after`) it.
#[track_caller]
pub fn check_outcome(outcome: &LearnOutcome, before: usize, after: usize, cap: usize) {
    match *outcome {
        LearnOutcome::Resonated { index } | LearnOutcome::Overwritten { index } => {
            assert!(
                index < before && after == before,
                "{outcome:?}: {before} -> {after}"
            );
        }
        LearnOutcome::Merged { index } => {
            assert!(
                before == cap && after == cap && index < cap,
                "{outcome:?}: {before} -> {after}"
            );
        }
        LearnOutcome::Committed { index } => {
            assert!(
                index == before && after == before + 1 && after <= cap,
                "{outcome:?}: {before} -> {after}"
            );
        }
        LearnOutcome::Evicted { index, confidence } => {
            assert!(
                before == cap && after == cap && index < cap,
                "{outcome:?}: {before} -> {after}"
            );
            check_unit("evicted confidence", confidence);
        }
        LearnOutcome::Dropped => {
            assert!(
                before == cap && after == cap,
                "{outcome:?}: {before} -> {after}"
            );
        }
    }
}
