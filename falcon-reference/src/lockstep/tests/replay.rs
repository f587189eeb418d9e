//! The near-tie replay on worked examples: which ends a search can reach, and by which
//! decisions.

use falcon_core::LearnOutcome;

use super::super::replay::{Search, SearchEnd, near_tie, reach};
use super::{STATE_ONLY, TOL, Tolerances, learning, network, params};
use crate::network::{RefLearnOutcome, RefNetwork};
use crate::params::RefOnCapacity;

#[test]
fn a_match_on_the_vigilance_may_pass_or_fail() {
    // m₁ = |(1, 0) ∧ (0.5, 0)| / |(1, 0)| = 0.5 = ρ₁: the reference resonates, a rounding below
    // fails the node and the uncommitted node takes the pattern.
    let net = network(params([0.5, 0.2, 0.5]), &[([0.5, 0.0], 1.0)]);
    let (x1, x2, x3) = ([1.0, 0.0], [1.0], [0.5, 0.5]);
    assert_eq!(
        learning(&net, x1, x2, x3, SearchEnd::Resonated(0)),
        Some(vec![])
    );
    let flips = learning(&net, x1, x2, x3, SearchEnd::Committed).expect("a near-tie");
    assert_eq!(flips.len(), 1);
    assert!(flips[0].contains("channel 1 fails"), "{flips:?}");
    let x = [&x1[..], &x2, &x3];
    let search = Search::Learning { clock: 1 };
    assert!(near_tie(&net, x, STATE_ONLY, search, SearchEnd::Resonated(0), &TOL).is_none());
    assert!(near_tie(&net, x, STATE_ONLY, search, SearchEnd::Committed, &TOL).is_some());
    // Well above the vigilance (m₁ = 0.8), the other outcome is a discrepancy.
    let net = network(params([0.5, 0.2, 0.5]), &[([0.8, 0.0], 1.0)]);
    assert_eq!(learning(&net, x1, x2, x3, SearchEnd::Committed), None);
    assert!(near_tie(&net, x, STATE_ONLY, search, SearchEnd::Committed, &TOL).is_none());
}

#[test]
fn a_vigilance_of_zero_is_never_a_knife_edge() {
    // The action channel matches 0 against ρ₂ = 0: it passes on both sides, always.
    let mut net = network(params([0.2, 0.0, 0.5]), &[([1.0, 0.0], 1.0)]);
    net.nodes_mut()[0].action = vec![0.0];
    let (x1, x2, x3) = ([1.0, 0.0], [1.0], [0.5, 0.5]);
    assert_eq!(
        learning(&net, x1, x2, x3, SearchEnd::Resonated(0)),
        Some(vec![])
    );
    assert_eq!(learning(&net, x1, x2, x3, SearchEnd::Committed), None);
}

#[test]
fn a_perfect_match_at_vigilance_one_is_exact_only_with_fast_learning() {
    let (x1, x2, x3) = ([1.0, 0.0], [1.0], [0.5, 0.5]);
    // β₃ = 1: the reward template is a minimum of inputs, m₃ = 1 on both sides.
    let fast = network(params([0.2, 0.2, 1.0]), &[([1.0, 0.0], 1.0)]);
    assert_eq!(learning(&fast, x1, x2, x3, SearchEnd::Committed), None);
    // β₃ < 1: the template rounds, so the other side's m₃ may be one ulp below 1.
    let mut p = params([0.2, 0.2, 1.0]);
    p.beta[2] = 0.37;
    let slow = network(p, &[([1.0, 0.0], 1.0)]);
    let flips = learning(&slow, x1, x2, x3, SearchEnd::Committed).expect("a near-tie");
    assert!(flips[0].contains("channel 3 fails"), "{flips:?}");
    // Found by the `fixed_vs_float` fuzz target: with β₃ = 1 but a reward input each side
    // computes (TD-FALCON's Q_new), the other side's m₃ may fall below 1.
    let computed = Tolerances {
        exact_inputs: [true, true, false],
        ..TOL
    };
    let search = Search::Learning { clock: 1 };
    let flips = reach(
        &fast,
        [&x1, &x2, &x3],
        STATE_ONLY,
        search,
        SearchEnd::Committed,
        &computed,
    )
    .expect("a near-tie");
    assert!(flips[0].contains("channel 3 fails"), "{flips:?}");
}

#[test]
fn close_choice_values_may_come_in_either_order() {
    // T₀ = 0.6 / 0.7 and T₁ = 0.6000001 / 0.7000001 differ by about 2e-8: either node may win.
    let p = params([0.2, 0.2, 0.5]);
    let net = network(p, &[([0.6, 0.0], 1.0), ([0.6, 1e-7], 1.0)]);
    let (x1, x2, x3) = ([0.6, 0.4], [1.0], [1.0, 1.0]);
    let x = [&x1[..], &x2, &x3];
    let predict = |target| reach(&net, x, STATE_ONLY, Search::Prediction, target, &TOL);
    assert_eq!(predict(SearchEnd::Predicted(Some(1))), Some(vec![]));
    let flips = predict(SearchEnd::Predicted(Some(0))).expect("a near-tie");
    assert!(flips[0].contains("node 0 before node 1"), "{flips:?}");
    // The uncommitted node (T = 1 / 2.1) is far below both.
    assert_eq!(predict(SearchEnd::Predicted(None)), None);
    // Two nodes far apart: only the winner.
    let net = network(p, &[([0.6, 0.0], 1.0), ([0.1, 0.0], 1.0)]);
    let predict = |target| reach(&net, x, STATE_ONLY, Search::Prediction, target, &TOL);
    assert_eq!(predict(SearchEnd::Predicted(Some(0))), Some(vec![]));
    assert_eq!(predict(SearchEnd::Predicted(Some(1))), None);
}

#[test]
fn a_prediction_vigilance_passes_over_nodes_that_fail_it() {
    let mut p = params([0.2, 0.2, 0.5]);
    p.prediction_vigilance = [0.9, 0.0, 0.0];
    // Node 0 wins the competition (T = 0.6 / 0.7) but matches the state at 0.6 < 0.9; node 1
    // (T = 1 / 1.9, above the uncommitted node's 1 / 2.1) matches it at 1.
    let net = network(p, &[([0.6, 0.0], 1.0), ([0.9, 0.9], 1.0)]);
    let (x1, x2, x3) = ([0.6, 0.4], [1.0], [1.0, 1.0]);
    let x = [&x1[..], &x2, &x3];
    let predict = |target| reach(&net, x, STATE_ONLY, Search::Prediction, target, &TOL);
    assert_eq!(predict(SearchEnd::Predicted(Some(1))), Some(vec![]));
    assert_eq!(predict(SearchEnd::Predicted(Some(0))), None);
    // The same with a vigilance on every channel.
    let mut p = *net.params();
    p.prediction_vigilance = [0.9, 0.1, 0.1];
    let mut every = RefNetwork::new([2, 1, 2], p);
    *every.nodes_mut() = net.nodes().to_vec();
    let predict = |target| reach(&every, x, STATE_ONLY, Search::Prediction, target, &TOL);
    assert_eq!(predict(SearchEnd::Predicted(Some(1))), Some(vec![]));
    assert_eq!(predict(SearchEnd::Predicted(Some(0))), None);
}

#[test]
fn close_confidences_may_be_evicted_either_way() {
    let mut p = params([0.9, 0.2, 0.5]);
    p.capacity = 2;
    p.on_capacity = RefOnCapacity::EvictLowestConfidence;
    // The pattern matches neither node: the uncommitted node wins at capacity.
    let (x1, x2, x3) = ([0.0, 1.0], [1.0], [0.5, 0.5]);
    let close = network(p, &[([1.0, 0.0], 0.5), ([0.9, 0.0], 0.500_000_01)]);
    assert_eq!(
        learning(&close, x1, x2, x3, SearchEnd::Evicted(0)),
        Some(vec![])
    );
    let flips = learning(&close, x1, x2, x3, SearchEnd::Evicted(1)).expect("a near-tie");
    assert!(flips[0].contains("eviction of node 1"), "{flips:?}");
    let apart = network(p, &[([1.0, 0.0], 0.5), ([0.9, 0.0], 0.7)]);
    assert_eq!(learning(&apart, x1, x2, x3, SearchEnd::Evicted(1)), None);
    // A node used in this step is never the victim.
    let mut used = apart.clone();
    used.nodes_mut()[0].last_used = 1;
    assert_eq!(
        learning(&used, x1, x2, x3, SearchEnd::Evicted(1)),
        Some(vec![])
    );
    assert_eq!(learning(&used, x1, x2, x3, SearchEnd::Evicted(0)), None);
}

#[test]
fn search_ends_name_the_same_node_on_both_sides() {
    use crate::network::RefLearnOutcome;
    let pairs = [
        (
            LearnOutcome::Resonated { index: 2 },
            RefLearnOutcome::Resonated(2),
            SearchEnd::Resonated(2),
        ),
        (
            LearnOutcome::Overwritten { index: 1 },
            RefLearnOutcome::Overwritten(1),
            SearchEnd::Overwritten(1),
        ),
        (
            LearnOutcome::Committed { index: 4 },
            RefLearnOutcome::Committed(4),
            SearchEnd::Committed,
        ),
        (
            LearnOutcome::Evicted {
                index: 3,
                confidence: 0.25,
            },
            RefLearnOutcome::Evicted {
                index: 3,
                old_confidence: 0.25,
                old_last_used: 0,
            },
            SearchEnd::Evicted(3),
        ),
        (
            LearnOutcome::Dropped,
            RefLearnOutcome::Dropped,
            SearchEnd::Dropped,
        ),
        (
            LearnOutcome::Merged { index: 5 },
            RefLearnOutcome::Merged(5),
            SearchEnd::Merged(5),
        ),
    ];
    for (core, reference, end) in pairs {
        assert_eq!(SearchEnd::of_core(&core), end);
        assert_eq!(SearchEnd::of_reference(&reference), end);
    }
}

#[test]
fn an_exact_tie_of_equal_templates_is_no_near_tie() {
    // Two nodes with the same state template: equal choice values on both sides, so the lower
    // index always comes first.
    let p = params([0.2, 0.2, 0.5]);
    let mut same = network(p, &[([0.6, 0.0], 1.0), ([0.6, 0.0], 1.0)]);
    let (x1, x2, x3) = ([0.6, 0.4], [1.0], [1.0, 1.0]);
    let x = [&x1[..], &x2, &x3];
    let predict =
        |net: &RefNetwork, target| reach(net, x, STATE_ONLY, Search::Prediction, target, &TOL);
    assert_eq!(predict(&same, SearchEnd::Predicted(Some(0))), Some(vec![]));
    assert_eq!(predict(&same, SearchEnd::Predicted(Some(1))), None);
    // Templates that differ only on a channel out of the competition (γ₂ = 0) tie exactly too.
    same.nodes_mut()[1].action = vec![0.5];
    assert_eq!(predict(&same, SearchEnd::Predicted(Some(1))), None);
    // Different templates that happen to give the same value may round apart.
    let mut other = same.clone();
    other.nodes_mut()[1].state = vec![0.6, 0.0];
    other.nodes_mut()[1].action = vec![1.0];
    let wide = [1.0, 1.0, 0.0];
    let both = |net: &RefNetwork, target| reach(net, x, wide, Search::Prediction, target, &TOL);
    other.nodes_mut()[1].action = vec![0.9];
    // T₀ = 0.6/0.7 + 1/1.1, T₁ = 0.6/0.7 + 0.9/1.0: 0.0091 apart, no near-tie.
    assert_eq!(both(&other, SearchEnd::Predicted(Some(1))), None);
}

/// A network full at capacity 2 under the redundancy policy: two nodes with the same action
/// and reward whose states overlap by `overlap`, and a pattern far from both.
fn redundant(overlap_gap: f64) -> (RefNetwork, [f64; 2]) {
    let mut p = params([0.9, 0.2, 0.5]);
    p.capacity = 2;
    p.on_capacity = RefOnCapacity::EvictRedundant;
    let mut net = network(p, &[([1.0, 0.0], 0.5), ([1.0 - overlap_gap, 0.0], 0.5)]);
    net.nodes_mut()[1].confidence = 0.6;
    (net, [0.0, 1.0])
}

#[test]
fn the_redundancy_policy_evicts_from_the_closest_compatible_pair() {
    let (net, x1) = redundant(0.25);
    let (x2, x3) = ([1.0], [0.5, 0.5]);
    // The pair (0, 1) is the only candidate: the less confident node 0 goes.
    assert_eq!(
        learning(&net, x1, x2, x3, SearchEnd::Evicted(0)),
        Some(vec![])
    );
    assert_eq!(learning(&net, x1, x2, x3, SearchEnd::Evicted(1)), None);
    assert_eq!(learning(&net, x1, x2, x3, SearchEnd::Committed), None);
    // Confidences within the tolerance: either node of the pair.
    let mut close = net.clone();
    close.nodes_mut()[1].confidence = 0.5 + 1e-6;
    let flips = learning(&close, x1, x2, x3, SearchEnd::Evicted(1)).expect("a near-tie");
    assert_eq!(flips.len(), 1, "{flips:?}");
    // A pattern with the same action and a value not above a node's merges into it.
    let (x1m, x3m) = ([1.0, 0.0], [0.5, 0.5]);
    let mut merge = net.clone();
    merge.nodes_mut()[0].state = vec![0.0, 1.0];
    merge.nodes_mut()[1].state = vec![0.0, 0.5];
    assert_eq!(learning(&merge, x1m, x2, x3m, SearchEnd::Merged(0)), None);
    // An incompatible pair (reward overlap 0 < ρ₃) is no candidate: the pattern of value 0.25
    // merges into its compatible node 0 (state overlap 0, but certain).
    let x3low = [0.25, 0.75];
    let mut apart = net.clone();
    apart.nodes_mut()[1].reward = vec![0.0, 0.0];
    assert_eq!(
        learning(&apart, x1, x2, x3low, SearchEnd::Merged(0)),
        Some(vec![])
    );
    assert_eq!(learning(&apart, x1, x2, x3low, SearchEnd::Evicted(0)), None);
    // A pattern whose value equals the node's (0.5) passes the value test x₃,₁ ≤ w₃,₁ on its
    // threshold, where the other side's rounding may fail it: the merge is not certain, and
    // the fallback eviction is reachable too.
    let flips = learning(&apart, x1, x2, x3, SearchEnd::Merged(0)).expect("a near-tie");
    assert!(flips[0].contains("redundancy choice"), "{flips:?}");
    assert!(learning(&apart, x1, x2, x3, SearchEnd::Evicted(0)).is_some());
    // The pair's reward overlap 0.5 − 2e-7 against ρ₃ = 0.5 may pass: evicting from the pair
    // (state overlap 0.75) is then reachable by that one decision; merging into node 0 without.
    let mut knife = net;
    knife.nodes_mut()[1].reward = vec![0.25, 0.25 - 2e-7];
    assert_eq!(
        learning(&knife, x1, x2, x3low, SearchEnd::Merged(0)),
        Some(vec![])
    );
    let flips = learning(&knife, x1, x2, x3low, SearchEnd::Evicted(0)).expect("a near-tie");
    assert_eq!(flips.len(), 1, "{flips:?}");
    assert!(flips[0].contains("redundancy choice"), "{flips:?}");
    assert_eq!(learning(&knife, x1, x2, x3low, SearchEnd::Dropped), None);
    // The same overlap 2e-7 above ρ₃ passes here but may fail on the other side: the pair is
    // not certain either, and merging into node 0 stays reachable without a decision.
    knife.nodes_mut()[1].reward = vec![0.25, 0.25 + 2e-7];
    assert_eq!(
        learning(&knife, x1, x2, x3low, SearchEnd::Merged(0)),
        Some(vec![])
    );
    let flips = learning(&knife, x1, x2, x3low, SearchEnd::Evicted(0)).expect("a near-tie");
    assert_eq!(flips.len(), 1, "{flips:?}");
}

/// The redundancy policy's overlap tolerance is closed: an option exactly the tolerance below
/// the closest certain one may still be taken.
#[test]
fn an_option_on_the_overlap_tolerance_is_reachable() {
    let (net, _) = redundant(0.25);
    // The pair (0, 1) at overlap 0.75; the pattern [0.5, 0.5] matches neither node (0.5 < 0.9)
    // and may merge into either at overlap 0.5, exactly 0.25 below.
    let (x1, x2, x3) = ([0.5, 0.5], [1.0], [0.25, 0.75]);
    let wide = Tolerances {
        overlap: 0.25,
        ..TOL
    };
    let search = Search::Learning { clock: 1 };
    let reach_with = |tol: &Tolerances| {
        reach(
            &net,
            [&x1, &x2, &x3],
            STATE_ONLY,
            search,
            SearchEnd::Merged(0),
            tol,
        )
    };
    assert_eq!(reach_with(&wide).map(|f| f.len()), Some(1));
    assert_eq!(reach_with(&TOL), None);
}

/// Found by the `fixed_vs_float` fuzz target: when both nodes of the closest pair were used in
/// this step, neither can go, and the pattern merges into its closest compatible node, even
/// though a farther pair has a node that could be evicted. The replay had passed over the
/// blocked pair and evicted from the farther one.
#[test]
fn a_pair_used_in_this_step_blocks_and_the_pattern_merges() {
    let mut p = params([0.9, 0.2, 0.5]);
    p.capacity = 3;
    p.on_capacity = RefOnCapacity::EvictRedundant;
    // Pairs (0, 1) at state overlap 0.9 and (0, 2), (1, 2) at 0.6; nodes 0 and 1 used in step 1.
    let mut net = network(
        p,
        &[([1.0, 0.0], 0.5), ([0.9, 0.0], 0.5), ([0.6, 0.0], 0.5)],
    );
    net.end_step();
    net.nodes_mut()[0].last_used = 1;
    net.nodes_mut()[1].last_used = 1;
    // The pattern (of value 0.25, below the nodes' 0.5) matches no node (state match 0 < 0.9)
    // and is compatible with all three at overlap 0: the closest it may merge into is node 0.
    let (x1, x2, x3) = ([0.0, 1.0], [1.0], [0.25, 0.75]);
    let mut learned = net.clone();
    assert_eq!(
        learned.learn(&x1, &x2, &x3, STATE_ONLY),
        RefLearnOutcome::Merged(0)
    );
    assert_eq!(
        learning(&net, x1, x2, x3, SearchEnd::Merged(0)),
        Some(vec![])
    );
    assert_eq!(learning(&net, x1, x2, x3, SearchEnd::Evicted(2)), None);
    // Node 1 is as close as node 0 (overlap 0, both certain): the first in index order is
    // taken, the other is one decision away.
    let flips = learning(&net, x1, x2, x3, SearchEnd::Merged(1)).expect("an exact tie");
    assert_eq!(flips.len(), 1, "{flips:?}");
    // Without a node to merge into (every value below the pattern's), the blocked pair falls
    // back to the lowest confidence among the nodes not used in this step: node 2.
    let x3 = [0.5, 0.5];
    let mut alone = net.clone();
    for node in alone.nodes_mut() {
        node.reward = vec![0.25, 0.5];
    }
    let mut learned = alone.clone();
    assert!(matches!(
        learned.learn(&x1, &x2, &x3, STATE_ONLY),
        RefLearnOutcome::Evicted { index: 2, .. }
    ));
    assert_eq!(
        learning(&alone, x1, x2, x3, SearchEnd::Evicted(2)),
        Some(vec![])
    );
}

#[test]
fn near_ties_on_two_channels_combine() {
    // m₁ = 0.5 = ρ₁ (state) and m₂ = 0.5 = ρ₂ (an action template of 0.5 against the action
    // 1): two knife edges in one candidate.
    let mut net = network(params([0.5, 0.5, 0.5]), &[([0.5, 0.0], 1.0)]);
    net.nodes_mut()[0].action = vec![0.5];
    let (x1, x2, x3) = ([1.0, 0.0], [1.0], [0.5, 0.5]);
    // Both pass: resonance, without a flip.
    assert_eq!(
        learning(&net, x1, x2, x3, SearchEnd::Resonated(0)),
        Some(vec![])
    );
    // Either failing resets the node; the uncommitted node then takes the pattern: one flip
    // suffices, on channel 1 (no match tracking) or on channel 2 (match tracking to 0.501).
    let flips = learning(&net, x1, x2, x3, SearchEnd::Committed).expect("a near-tie");
    assert_eq!(flips.len(), 1, "{flips:?}");
    // Channel 1 on its vigilance and channel 2 one rounding below it: the node is reset, and
    // resonance needs the second channel's decision turned.
    let mut below = net.clone();
    below.nodes_mut()[0].action = vec![0.5 - 1e-7];
    let flips = learning(&below, x1, x2, x3, SearchEnd::Resonated(0)).expect("a near-tie");
    assert_eq!(flips.len(), 1, "{flips:?}");
    assert!(flips[0].contains("channel 2 passes"), "{flips:?}");
    // Only channel 2 near its vigilance (m₁ = 1): the flip is on channel 2.
    let mut second = net.clone();
    second.nodes_mut()[0].state = vec![1.0, 0.0];
    let flips = learning(&second, x1, x2, x3, SearchEnd::Committed).expect("a near-tie");
    assert!(flips[0].contains("channel 2 fails"), "{flips:?}");
}

#[test]
fn the_overwrite_option_takes_a_perfect_state_match_or_one_within_the_tolerance() {
    let mut p = params([0.2, 0.9, 0.5]);
    p.overwrite_on_perfect_state_match = true;
    // The state matches perfectly, the action does not (0 < ρ₂): the node is overwritten.
    let mut net = network(p, &[([1.0, 0.0], 1.0)]);
    net.nodes_mut()[0].action = vec![0.0];
    let (x1, x2, x3) = ([1.0, 0.0], [1.0], [0.5, 0.5]);
    assert_eq!(
        learning(&net, x1, x2, x3, SearchEnd::Overwritten(0)),
        Some(vec![])
    );
    // A perfect match ends the search: nothing else is reachable.
    assert_eq!(learning(&net, x1, x2, x3, SearchEnd::Committed), None);
    // A state match one rounding below 1 may count as 1, or the search goes on to commit.
    let mut near = net.clone();
    near.nodes_mut()[0].state = vec![1.0 - 1e-7, 0.0];
    let flips = learning(&near, x1, x2, x3, SearchEnd::Overwritten(0)).expect("a near-tie");
    assert!(flips[0].contains("counts as 1"), "{flips:?}");
    assert_eq!(
        learning(&near, x1, x2, x3, SearchEnd::Committed),
        Some(vec![])
    );
    // Well below 1: no overwrite.
    let mut far = net;
    far.nodes_mut()[0].state = vec![0.5, 0.0];
    assert_eq!(learning(&far, x1, x2, x3, SearchEnd::Overwritten(0)), None);
}

#[test]
fn without_vigilance_learning_resonates_with_the_first_candidate() {
    let net = network(params([0.0; 3]), &[([0.25, 0.0], 1.0)]);
    let (x1, x2, x3) = ([1.0, 0.0], [1.0], [0.5, 0.5]);
    assert_eq!(
        learning(&net, x1, x2, x3, SearchEnd::Resonated(0)),
        Some(vec![])
    );
    assert_eq!(learning(&net, x1, x2, x3, SearchEnd::Committed), None);
}
