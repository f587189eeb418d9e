//! Edge cases, on both implementations: capacity 1, vigilance 0 and 1, all-zero and all-one
//! inputs.

use crate::common::*;
use falcon_core::{
    ActionSet, Falcon, InputPolicy, LearnOutcome, Params, Pattern, TdFalcon, TdRule,
};
use falcon_reference::lockstep::minefield::{self, Agent, Comparison, Spec};

/// Minefield trials in lockstep at capacity `C` (small capacities, off `host-sim`'s menu), with
/// immediate reward when `immediate`; nothing unexplained, equal node counts, values within
/// tolerance.
fn lockstep<const C: usize>(
    rule: Option<TdRule>,
    immediate: bool,
    mut params: Params,
    trials: u32,
) -> Comparison {
    let agent = match rule {
        Some(rule) => {
            params.td.rule = rule;
            Agent::Td
        }
        None => Agent::Reactive,
    };
    let field = falcon_tasks::minefield::Config {
        reward: if immediate {
            falcon_tasks::minefield::RewardScheme::Immediate
        } else {
            falcon_tasks::minefield::RewardScheme::Delayed
        },
        ..falcon_tasks::minefield::Config::PAPER
    };
    let spec = Spec {
        agent,
        params,
        field,
        trials,
        field_seed: 9,
        agent_seed: 10,
        strict: false,
    };
    let c = minefield::run::<C>(&spec).unwrap();
    let label = format!("{rule:?} immediate {immediate} capacity {C}");
    let r = &c.record;
    assert_eq!(r.unexplained, 0, "{label}: {:#?}", r.first_unexplained);
    assert_eq!(r.node_count_diff_max, 0, "{label}");
    assert!(r.max_q_diff <= Q_TOL, "{label}");
    assert!(r.max_weight_diff <= Q_TOL, "{label}");
    assert!(
        c.action_agreement >= 0.99,
        "{label}: {}",
        c.action_agreement
    );
    c
}

/// A stream of distinct two-feature presentations with one action.
fn distinct(i: usize) -> ([f32; 2], [f32; 1], [f32; 2]) {
    let v = (i % 10) as f32 / 10.0;
    let q = (i % 7) as f32 / 7.0;
    ([v, 1.0 - v], [1.0], [q, 1.0 - q])
}

#[test]
fn capacity_one_networks_agree_and_stay_within_it() {
    for on_capacity in [
        falcon_core::CapacityPolicy::EvictLowestConfidence,
        falcon_core::CapacityPolicy::RefuseToLearn,
        falcon_core::CapacityPolicy::EvictRedundant,
    ] {
        let mut p = Params::delayed_reward();
        p.vigilance = [0.95, 0.2, 0.5];
        p.on_capacity = on_capacity;
        let mut pair = NetPair::<2, 1, 1>::new(&p, [1.0, 0.0, 0.0]);
        let (mut evicted, mut dropped) = (0, 0);
        for i in 0..60 {
            let (s, a, r) = distinct(i);
            pair.predict(&s, &a, &[1.0, 1.0]);
            match pair.learn(&s, &a, &r) {
                LearnOutcome::Evicted { index, .. } => {
                    assert_eq!(index, 0);
                    evicted += 1;
                }
                LearnOutcome::Dropped => dropped += 1,
                _ => {}
            }
            assert!(pair.core.len() <= 1);
            // Two presentations per step: the second of a step cannot evict the node the first
            // one used.
            if i % 2 == 1 {
                pair.end_step();
            }
        }
        assert!(dropped > 0, "{on_capacity:?}");
        match on_capacity {
            falcon_core::CapacityPolicy::EvictLowestConfidence => assert!(evicted > 0),
            falcon_core::CapacityPolicy::RefuseToLearn => assert_eq!(evicted, 0),
            // One node has no pair: it merges what it can and otherwise evicts its only node.
            falcon_core::CapacityPolicy::EvictRedundant => assert!(evicted > 0),
            other => unreachable!("a policy this test does not know: {other:?}"),
        }
    }
}

#[test]
fn capacity_one_agents_agree_on_the_minefield() {
    for rule in [
        None,
        Some(TdRule::BoundedQLearning),
        Some(TdRule::BoundedSarsa),
    ] {
        let c = lockstep::<1>(rule, false, Params::delayed_reward(), 80);
        assert_eq!((c.core_nodes, c.reference_nodes), (1, 1));
    }
}

#[test]
fn vigilance_zero_resonates_with_the_first_candidate() {
    let mut p = Params::delayed_reward();
    p.vigilance = [0.0; 3];
    let gamma = [0.5, 0.5, 0.0];
    let mut pair = NetPair::<4, 3, 16>::new(&p, gamma);
    let mut script = Script::new(21);
    for _ in 0..200 {
        let (u, v) = (script.sonar(), script.unit());
        let s = [u, v, 1.0 - u, 1.0 - v];
        let a = one_hot(3, script.below(3));
        let q = script.unit();
        // No reset can happen: the search stops at the winner of the competition.
        let w = pair.predict(&s, &a, &[q, 1.0 - q]);
        match (w, pair.learn(&s, &a, &[q, 1.0 - q])) {
            (Some(j), LearnOutcome::Resonated { index }) => assert_eq!(j, index),
            (None, LearnOutcome::Committed { .. }) => {}
            other => panic!("the search went past the winner: {other:?}"),
        }
        pair.end_step();
    }
    // Everything generalizes into very few nodes.
    assert!(pair.core.len() <= 10, "{}", pair.core.len());
    for rule in [Some(TdRule::BoundedQLearning), None] {
        lockstep::<64>(rule, true, p, 80);
    }
}

#[test]
fn vigilance_one_shares_nodes_only_between_identical_patterns() {
    let mut p = Params::delayed_reward();
    p.vigilance = [1.0; 3];
    let mut pair = NetPair::<2, 1, 32>::new(&p, [1.0, 0.0, 0.0]);
    for round in 0..3 {
        for i in 0..10 {
            let (s, a, r) = distinct(i);
            let out = pair.learn(&s, &a, &r);
            if round > 0 {
                // The same pattern again: it resonates with its own node.
                assert_eq!(out, LearnOutcome::Resonated { index: i }, "pattern {i}");
            }
        }
    }
    assert_eq!(pair.core.len(), 10);
    for rule in [Some(TdRule::QLearning), None] {
        // Every new state makes a node: few trials keep it fast.
        lockstep::<1024>(rule, false, p, 25);
    }
}

#[test]
fn all_zero_and_all_one_inputs() {
    let p = Params::delayed_reward();
    for gamma in [[0.5, 0.5, 0.0], [1.0, 0.0, 0.0], [0.3, 0.3, 0.4]] {
        let mut pair = NetPair::<4, 3, 8>::new(&p, gamma);
        let zeros = [0.0; 4];
        let ones = [1.0; 4];
        let inputs: [(&[f32], &[f32], &[f32]); 6] = [
            (&zeros, &[0.0; 3], &[0.0, 0.0]),
            (&ones, &[1.0; 3], &[1.0, 1.0]),
            (&zeros, &[1.0, 0.0, 0.0], &[0.5, 0.5]),
            (&ones, &[0.0, 1.0, 0.0], &[0.0, 1.0]),
            (&zeros, &[0.0; 3], &[1.0, 0.0]),
            (&ones, &[1.0; 3], &[0.0, 0.0]),
        ];
        for round in 0..3 {
            for (s, a, r) in inputs {
                pair.predict(s, a, r);
                pair.predict(s, a, &[1.0, 1.0]);
                pair.learn(s, a, r);
                pair.end_step();
                assert!(pair.core.categories().iter().all(|n| n.is_well_formed()));
            }
            assert!(pair.core.len() <= 8, "round {round}");
        }
        // An all-zero field matches every node perfectly (|x| = 0 gives m = 1).
        let x =
            Pattern::<f32, 4, 3>::new(&zeros, &[0.0; 3], &[0.0, 0.0], InputPolicy::Reject).unwrap();
        let mut net = Falcon::<f32, 4, 3, 8>::new(&p.check().unwrap());
        net.learn(&x, &gamma);
        assert_eq!(net.learn(&x, &gamma), LearnOutcome::Resonated { index: 0 });
    }

    // TD-FALCON with all-zero and all-one states: Q stays in [0, 1] and both sides agree.
    for state in [[0.0f32; 4], [1.0; 4]] {
        let mut pair = TdPair::<4, 3, 8>::new(&p, 3);
        for _ in 0..10 {
            pair.act(&state, 0b111);
            pair.learn(0.0, Then::Continue(&state, 0b111));
            pair.act(&state, 0b111);
            pair.learn(1.0, Then::Success);
            pair.end_trial();
        }
        let q = pair.core().q_values(&state, ActionSet::all(3)).unwrap();
        assert!(q.iter().flatten().all(|v| (0.0..=1.0).contains(v)), "{q:?}");
    }
    // And the uncommitted network predicts Q_0 for them.
    let agent = TdFalcon::<f32, 4, 3, 8>::new(&p.check().unwrap());
    for state in [[0.0f32; 4], [1.0; 4]] {
        assert_eq!(
            agent.q_values(&state, ActionSet::all(3)).unwrap(),
            [Some(0.5); 3]
        );
    }
}

/// Regression: the overlap |x ∧ w| and the norm |x| were once summed in different orders
/// (`Scalar::overlap` in four interleaved lanes, `Scalar::norm` left to right), so for a node
/// that contains the input (w ≥ x, hence x ∧ w = x) the core computed a state match below 1:
/// here 1.4 against |x| = 1.4000001. With the state vigilance at 1 (set, or raised to 1 by
/// match tracking) the very pattern a node holds then failed to resonate with it, and a
/// duplicate node was committed. The reference (and `docs/algorithm.md`) give m = 1 exactly; both sums
/// now share one order (`Scalar::lane_sum`).
#[test]
fn the_same_pattern_twice_resonates_at_vigilance_one() {
    let mut p = Params::delayed_reward();
    p.vigilance = [1.0, 0.2, 0.5];
    let mut net = Falcon::<f32, 4, 3, 4>::new(&p.check().unwrap());
    let gamma = net.contribution();
    let x = Pattern::<f32, 4, 3>::new(
        &[0.2, 0.5, 0.5, 0.2],
        &[0.0, 1.0, 0.0],
        &[0.5, 0.5],
        InputPolicy::Reject,
    )
    .unwrap();
    assert_eq!(net.learn(&x, &gamma), LearnOutcome::Committed { index: 0 });
    assert_eq!(net.learn(&x, &gamma), LearnOutcome::Resonated { index: 0 });
}

/// The same regression at the default vigilance, through match tracking, in the way R-FALCON
/// learns: a state first penalized for action 2 (node 0), then rewarded for action 2 (node 1,
/// committed after node 0 fails on the action and match tracking raises ρ₁ to 1). Rewarded
/// again, the search visits node 0 first (equal choice values, lower index), which fails on the
/// action and raises ρ₁ to 1 again; node 1, which holds exactly this state, must then resonate.
/// The old core computed its state match as 1.4/1.4000001 < 1 and committed a duplicate node 2.
#[test]
fn match_tracking_to_one_still_resonates_with_the_node_of_the_state() {
    let p = Params::immediate_reward();
    let gamma = [1.0, 0.0, 0.0];
    let mut pair = NetPair::<4, 3, 8>::new(&p, gamma);
    let s = [0.2, 0.5, 0.5, 0.2];
    assert!(matches!(
        pair.learn(&s, &[1.0, 1.0, 0.0], &[0.0, 1.0]),
        LearnOutcome::Committed { index: 0 }
    ));
    assert!(matches!(
        pair.learn(&s, &[0.0, 0.0, 1.0], &[1.0, 0.0]),
        LearnOutcome::Committed { index: 1 }
    ));
    // The pair checks the core against the reference, which resonates with node 1.
    let core = pair.learn(&s, &[0.0, 0.0, 1.0], &[1.0, 0.0]);
    assert_eq!(core, LearnOutcome::Resonated { index: 1 });
}

/// Regression: with a learning rate β < 1, Eq. (4) computed in `f32` as (1 − β)·w + β·(x ∧ w)
/// can round above w when x ≥ w (β = 0.01, w = 0.13 gives 0.13000001). The core used to let the
/// weight grow by one ulp, and debug builds panicked on its "never increases a weight"
/// assertion; it now caps the result at w.
#[test]
fn slow_learning_never_increases_a_weight() {
    let mut p = Params::delayed_reward();
    p.learning_rate = [0.01, 1.0, 1.0];
    let mut net = Falcon::<f32, 2, 1, 4>::new(&p.check().unwrap());
    let gamma = net.contribution();
    let x =
        Pattern::<f32, 2, 1>::new(&[0.13, 0.87], &[1.0], &[0.5, 0.5], InputPolicy::Reject).unwrap();
    assert_eq!(net.learn(&x, &gamma), LearnOutcome::Committed { index: 0 });
    // The same pattern again resonates; x ∧ w = w, so w must stay 0.13.
    assert_eq!(net.learn(&x, &gamma), LearnOutcome::Resonated { index: 0 });
    let w = net.categories()[0].state_template()[0];
    assert!(w <= 0.13, "the weight grew to {w}");
}
