//! Unit tests of the network.

use super::*;
use crate::field::{InputPolicy, one_hot};
use crate::params::Params;

/// A minefield-shaped state: 5 sonar values, their complements, a one-hot bearing; |S| = 6.
fn minefield_state(sonar: [f32; 5], bearing: usize) -> [f32; 18] {
    let mut s = [0.0; 18];
    for (i, v) in sonar.iter().enumerate() {
        s[i] = *v;
        s[5 + i] = 1.0 - v;
    }
    s[10 + bearing] = 1.0;
    s
}

fn pattern<const N: usize, const A: usize>(s: &[f32; N], a: usize, q: f32) -> Pattern<f32, N, A> {
    let mut action = [0.0; A];
    action[a] = 1.0;
    Pattern::new(s, &action, &[q, 1.0 - q], InputPolicy::Reject).unwrap()
}

fn config() -> Config {
    Params::delayed_reward().check().unwrap()
}

#[test]
fn choice_values_of_spec_section_3() {
    let mut net = Falcon::<f32, 18, 5, 4>::new(&config());
    let s = minefield_state([0.25, 1.0, 0.5, 1.0 / 3.0, 0.1], 2);
    let gamma = net.contribution();
    let learned = pattern::<18, 5>(&s, 1, 0.7);
    let query_same = Pattern {
        reward: [1.0; 2],
        ..learned
    };
    let t = net.predict(&query_same, &gamma);
    assert_eq!(t.winner, Winner::Uncommitted);
    assert!((t.value - 0.26379).abs() < 1e-5, "{}", t.value);
    net.learn(&learned, &gamma);
    let t = net.predict(&query_same, &gamma);
    assert_eq!(t.winner, Winner::Committed(0));
    assert!((t.value - 0.94635).abs() < 1e-5, "{}", t.value);
    let query_other = Pattern {
        action: one_hot(3),
        ..query_same
    };
    let t = net.predict(&query_other, &gamma);
    assert_eq!(t.winner, Winner::Committed(0));
    assert!((t.value - 0.49180).abs() < 1e-5, "{}", t.value);
    // An action input of 0.5 on the node's action (not one-hot: no shortcut applies) halves
    // the action channel's term γ₂·|x₂ ∧ w₂|/(α₂ + |w₂|), with |w₂| = 1.
    let mut half_action = query_same;
    half_action.action[1] = 0.5;
    let t = net.predict(&half_action, &gamma);
    let alpha = Params::delayed_reward().choice[1];
    let expected = 0.94635 - gamma[1] * 0.5 / (alpha + 1.0);
    assert_eq!(t.winner, Winner::Committed(0));
    assert!(
        (t.value - expected).abs() < 1e-5,
        "{} vs {expected}",
        t.value
    );
    // Learning it goes through the same competition: it resonates with node 0.
    let learned_half = Pattern {
        reward: [0.7, 0.3],
        ..half_action
    };
    assert_eq!(
        net.learn(&learned_half, &gamma),
        LearnOutcome::Resonated { index: 0 }
    );
    assert_eq!(net.categories()[0].action_template()[1], 0.5);
}

#[test]
fn fast_action_query_equals_one_prediction_per_action() {
    let mut net = Falcon::<f32, 18, 5, 64>::new(&config());
    let gamma = net.contribution();
    let mut seed = 12345u32;
    let mut next = || {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (seed >> 8) as f32 / 16_777_216.0
    };
    for i in 0..60 {
        let sonar = [next(), next(), next(), next(), next()];
        let s = minefield_state(sonar, i % 8);
        net.learn(&pattern::<18, 5>(&s, i % 5, next()), &gamma);
    }
    assert!(net.len() > 5);
    for i in 0..40 {
        let s = minefield_state([next(), next(), next(), next(), next()], i % 8);
        let state = Pattern::<f32, 18, 5>::new(&s, &[0.0; 5], &[0.0; 2], InputPolicy::Reject)
            .unwrap()
            .state;
        let valid = ActionSet::from_mask(0b11111 & !(1 << (i % 5)));
        let fast = net.predict_actions(&state, valid, &gamma);
        for (a, fast) in fast.iter().enumerate() {
            let slow = valid.contains(a).then(|| {
                net.predict(
                    &Pattern {
                        state,
                        action: one_hot(a),
                        reward: [1.0; 2],
                    },
                    &gamma,
                )
            });
            assert_eq!(*fast, slow, "action {a}");
        }
    }
}

#[test]
fn same_state_other_action_creates_a_node_by_match_tracking() {
    let mut net = Falcon::<f32, 18, 5, 8>::new(&config());
    let gamma = net.contribution();
    let s = minefield_state([0.5, 0.5, 0.25, 1.0, 0.2], 0);
    assert_eq!(
        net.learn(&pattern::<18, 5>(&s, 2, 0.8), &gamma),
        LearnOutcome::Committed { index: 0 }
    );
    // Node 0 wins on the state (T = 0.4918 > 0.2638) but its action template fails the
    // action vigilance (m = 0 < 0.2): reset, ρ1 ← 1 + ψ capped at 1, the uncommitted node wins.
    assert_eq!(
        net.learn(&pattern::<18, 5>(&s, 4, 0.8), &gamma),
        LearnOutcome::Committed { index: 1 }
    );
    // The same state and action again resonates with the node that codes it.
    assert_eq!(
        net.learn(&pattern::<18, 5>(&s, 4, 0.6), &gamma),
        LearnOutcome::Resonated { index: 1 }
    );
    // With β = 1 the reward template becomes (min Q, 1 − max Q) = (0.6, 0.2).
    let w = net.categories()[1].reward_template();
    assert!((w[0] - 0.6).abs() < 1e-6 && (w[1] - 0.2).abs() < 1e-6);
}

#[test]
fn reward_mismatch_raises_state_vigilance_past_a_generalized_node() {
    let mut net = Falcon::<f32, 2, 1, 8>::new(&config());
    let gamma = net.contribution();
    // A node generalized over a box of states.
    net.learn(&pattern::<2, 1>(&[0.5, 0.5], 0, 0.9), &gamma);
    assert_eq!(
        net.learn(&pattern::<2, 1>(&[0.4, 0.6], 0, 0.9), &gamma),
        LearnOutcome::Resonated { index: 0 }
    );
    // A low Q at the same kind of state fails the reward vigilance 0.5: match tracking sets
    // ρ1 = m1 + ψ, so the generalized node cannot take it and a new node is committed.
    let out = net.learn(&pattern::<2, 1>(&[0.4, 0.6], 0, 0.1), &gamma);
    assert_eq!(out, LearnOutcome::Committed { index: 1 });
    let w = net.categories()[0].reward_template();
    assert!((w[0] - 0.9).abs() < 1e-6 && (w[1] - 0.1).abs() < 1e-6);
}

#[test]
fn perfect_state_overwrite_option() {
    let mut p = Params::delayed_reward();
    p.overwrite_on_perfect_state_match = true;
    let mut net = Falcon::<f32, 4, 5, 8>::new(&p.check().unwrap());
    let gamma = net.contribution();
    let s = [0.3, 0.7, 0.6, 0.4];
    net.learn(&pattern::<4, 5>(&s, 0, 0.9), &gamma);
    // Node 0 wins (T = 0.5·2/2.1 = 0.476 against 0.5·2/4.1 + 0.5/5.1 = 0.342), matches the
    // state perfectly and fails on the action: the option overwrites it.
    let out = net.learn(&pattern::<4, 5>(&s, 1, 0.9), &gamma);
    assert_eq!(out, LearnOutcome::Overwritten { index: 0 });
    assert_eq!(net.len(), 1);
    assert_eq!(
        net.categories()[0].action_template(),
        &[0.0, 1.0, 0.0, 0.0, 0.0]
    );
    assert_eq!(net.stats().overwrites, 1);
    // Only the weights are overwritten: the node keeps its confidence
    // (c0 = 0.5 after one step of decay δ = 0.0005 is 0.49975, not reset to c0).
    let mut net = Falcon::<f32, 4, 5, 8>::new(&p.check().unwrap());
    net.learn(&pattern::<4, 5>(&s, 0, 0.9), &gamma);
    net.end_step();
    let before = net.categories()[0].confidence();
    assert!(before < 0.5, "{before}");
    net.learn(&pattern::<4, 5>(&s, 1, 0.9), &gamma);
    assert_eq!(net.categories()[0].confidence(), before);
}

/// The overwrite on a perfect state and action match: the node of the same state and action
/// takes a value that fails the reward vigilance, instead of a new node; another action's node
/// or a state outside the template's box still goes on to commit.
#[test]
fn perfect_state_and_action_overwrite_option() {
    let mut p = Params::delayed_reward();
    p.vigilance[2] = 1.0;
    let s = [0.3, 0.7, 0.6, 0.4];
    let run = |option: bool| {
        let mut p = p;
        p.overwrite_on_perfect_state_action_match = option;
        let mut net = Falcon::<f32, 4, 5, 8>::new(&p.check().unwrap());
        let gamma = net.contribution();
        net.learn(&pattern::<4, 5>(&s, 0, 0.2), &gamma);
        // The same state and action with a higher value: the reward channel fails (ρ̄₃ = 1).
        let same = net.learn(&pattern::<4, 5>(&s, 0, 0.6), &gamma);
        (net, same)
    };
    let (net, same) = run(false);
    assert_eq!(same, LearnOutcome::Committed { index: 1 });
    assert_eq!(net.stats().overwrites, 0);
    let (mut net, same) = run(true);
    assert_eq!(same, LearnOutcome::Overwritten { index: 0 });
    assert_eq!(net.len(), 1);
    let w = net.categories()[0].reward_template();
    assert!(
        (w[0] - 0.6).abs() < 1e-6 && (w[1] - 0.4).abs() < 1e-6,
        "{w:?}"
    );
    assert_eq!(net.stats().overwrites, 1);
    // Another action at the same state fails the action channel: no overwrite, a new node.
    let gamma = net.contribution();
    let other = net.learn(&pattern::<4, 5>(&s, 1, 0.6), &gamma);
    assert_eq!(other, LearnOutcome::Committed { index: 1 });
    assert_eq!(net.stats().overwrites, 1);
    // The first option alone overwrites on the state match whatever the action.
    p.overwrite_on_perfect_state_match = true;
    let mut net = Falcon::<f32, 4, 5, 8>::new(&p.check().unwrap());
    let gamma = net.contribution();
    net.learn(&pattern::<4, 5>(&s, 0, 0.2), &gamma);
    let out = net.learn(&pattern::<4, 5>(&s, 1, 0.2), &gamma);
    assert_eq!(out, LearnOutcome::Overwritten { index: 0 });
}

fn distinct_patterns() -> impl Iterator<Item = Pattern<f32, 2, 1>> {
    (0..10).map(|i| pattern::<2, 1>(&[i as f32 / 10.0, 1.0 - i as f32 / 10.0], 0, 0.5))
}

#[test]
fn capacity_one_and_two_are_never_exceeded() {
    let mut p = Params::delayed_reward();
    p.vigilance = [0.99, 0.2, 0.5];
    p.on_capacity = CapacityPolicy::EvictLowestConfidence;
    let config = p.check().unwrap();
    let mut one = Falcon::<f32, 2, 1, 1>::new(&config);
    let mut two = Falcon::<f32, 2, 1, 2>::new(&config);
    let gamma = one.contribution();
    for (i, x) in distinct_patterns().enumerate() {
        let a = one.learn(&x, &gamma);
        let b = two.learn(&x, &gamma);
        one.end_step();
        two.end_step();
        assert!(one.len() <= 1 && two.len() <= 2);
        if i >= 2 {
            assert!(matches!(a, LearnOutcome::Evicted { index: 0, .. }), "{a:?}");
            assert!(matches!(b, LearnOutcome::Evicted { .. }), "{b:?}");
        }
    }
    assert_eq!(one.stats().evictions, 9);
    assert_eq!(two.stats().evictions, 8);
}

#[test]
fn eviction_takes_lowest_confidence_then_least_recent() {
    let mut p = Params::delayed_reward();
    p.vigilance = [0.99, 0.2, 0.5];
    p.on_capacity = CapacityPolicy::EvictLowestConfidence;
    let mut net = Falcon::<f32, 2, 1, 3>::new(&p.check().unwrap());
    let gamma = net.contribution();
    let xs: std::vec::Vec<_> = distinct_patterns().collect();
    for x in &xs[..3] {
        net.learn(x, &gamma);
        net.end_step();
    }
    // All three have confidence 0.5 decayed by their age; node 0 is oldest and lowest.
    net.reinforce(0);
    // Now node 1 has the lowest confidence.
    assert!(matches!(
        net.learn(&xs[3], &gamma),
        LearnOutcome::Evicted { index: 1, .. }
    ));
    // Equal confidences: the least recently used goes. Make nodes 0 and 2 equal.
    let mut q = Params::delayed_reward();
    q.vigilance = [0.99, 0.2, 0.5];
    q.on_capacity = CapacityPolicy::EvictLowestConfidence;
    q.confidence.decay = 0.0;
    let mut net = Falcon::<f32, 2, 1, 2>::new(&q.check().unwrap());
    net.learn(&xs[0], &gamma);
    net.end_step();
    net.learn(&xs[1], &gamma);
    net.end_step();
    // Node 0 is used again and becomes more recent than node 1; both keep confidence 0.5.
    assert_eq!(
        net.learn(&xs[0], &gamma),
        LearnOutcome::Resonated { index: 0 }
    );
    net.end_step();
    assert!(matches!(
        net.learn(&xs[5], &gamma),
        LearnOutcome::Evicted { index: 1, .. }
    ));
}

#[test]
fn nodes_used_in_the_current_step_are_not_evicted() {
    let mut p = Params::delayed_reward();
    p.vigilance = [0.99, 0.2, 0.5];
    p.on_capacity = CapacityPolicy::EvictLowestConfidence;
    let mut net = Falcon::<f32, 2, 1, 1>::new(&p.check().unwrap());
    let gamma = net.contribution();
    let xs: std::vec::Vec<_> = distinct_patterns().collect();
    net.learn(&xs[0], &gamma);
    // Same step: the only node was just committed, so nothing can be evicted.
    assert_eq!(net.learn(&xs[5], &gamma), LearnOutcome::Dropped);
    assert_eq!(net.stats().drops, 1);
    net.end_step();
    assert!(matches!(
        net.learn(&xs[5], &gamma),
        LearnOutcome::Evicted { index: 0, .. }
    ));
}

/// A config whose learning search commits every new state (state vigilance 0.99).
fn redundant_config() -> Config {
    let mut p = Params::delayed_reward();
    p.vigilance = [0.99, 0.2, 0.5];
    assert_eq!(p.on_capacity, CapacityPolicy::EvictRedundant, "the default");
    p.check().unwrap()
}

#[test]
fn redundant_eviction_and_merge_on_a_small_example() {
    let mut net = Falcon::<f32, 2, 2, 3>::new(&redundant_config());
    let gamma = net.contribution();
    // Values that f32 holds exactly, so the templates can be compared exactly.
    let x = |s: f32, a: usize, q: f32| pattern::<2, 2>(&[s, 1.0 - s], a, q);
    for (s, q) in [(0.125, 0.875), (0.75, 0.875), (0.6875, 0.75)] {
        assert!(matches!(
            net.learn(&x(s, 0, q), &gamma),
            LearnOutcome::Committed { .. }
        ));
        net.end_step();
    }
    // State overlaps: nodes (1, 2) 0.9375, (0, 2) 0.4375, (0, 1) 0.375; all three are
    // compatible (action 0, reward overlaps ≥ 0.5). A pattern of value 0.9375 is above every
    // node's value, so it is merged into none: node 1, the less confident of the closest
    // pair (it is older, so its confidence has decayed more), makes room.
    let before = net.categories().to_vec();
    assert!(before[1].confidence() < before[2].confidence());
    let out = net.learn(&x(0.375, 0, 0.9375), &gamma);
    assert!(
        matches!(out, LearnOutcome::Evicted { index: 1, .. }),
        "{out:?}"
    );
    assert_eq!(net.categories()[1].state_template(), &[0.375, 0.625]);
    assert_eq!(net.categories()[0], before[0]);
    assert_eq!(net.categories()[2], before[2]);
    assert_eq!(net.stats().evictions, 1);
    net.end_step();
    // Now (0, 1) is the closest pair, at 0.125 + 0.625 = 0.75. A pattern of value 0.5 at
    // 0.75 is closer to node 2 (0.6875 + 0.25 = 0.9375), whose value 0.75 is above it:
    // merged by fuzzy AND, and node 2 now reads out 0.5.
    let out = net.learn(&x(0.75, 0, 0.5), &gamma);
    assert_eq!(out, LearnOutcome::Merged { index: 2 });
    let merged = &net.categories()[2];
    assert_eq!(merged.state_template(), &[0.6875, 0.25]);
    assert_eq!(merged.reward_template(), &[0.5, 0.25]);
    assert_eq!(net.len(), 3);
    assert_eq!(net.stats().evictions, 1);
    net.end_step();
    // Another action is compatible with no node: the closest pair is still (0, 1), and its
    // less confident node 0 (node 1 was rewritten later) goes.
    let out = net.learn(&x(0.25, 1, 0.25), &gamma);
    assert!(
        matches!(out, LearnOutcome::Evicted { index: 0, .. }),
        "{out:?}"
    );
    assert_eq!(net.categories()[0].action_template(), &[0.0, 1.0]);
    assert_eq!(net.stats().evictions, 2);
}

#[test]
fn redundant_policy_spares_nodes_used_in_the_current_step() {
    let mut net = Falcon::<f32, 2, 1, 2>::new(&redundant_config());
    let gamma = net.contribution();
    let x = |s: f32, q: f32| pattern::<2, 1>(&[s, 1.0 - s], 0, q);
    net.learn(&x(0.2, 0.5), &gamma);
    net.learn(&x(0.6, 0.5), &gamma);
    // Same step: both nodes were just committed and the pattern's value 0.9 is above theirs.
    assert_eq!(net.learn(&x(0.9, 0.9), &gamma), LearnOutcome::Dropped);
    // A pattern of lower value can still be merged into the closest node.
    assert_eq!(
        net.learn(&x(0.7, 0.3), &gamma),
        LearnOutcome::Merged { index: 1 }
    );
    net.end_step();
    assert!(matches!(
        net.learn(&x(0.9, 0.9), &gamma),
        LearnOutcome::Evicted { .. }
    ));
    assert_eq!(net.len(), 2);
}

/// Random minefield-shaped presentations through a full network: the capacity holds, the
/// nodes stay well formed, and the incrementally kept closest pair is always the one a
/// search over all pairs finds, also across prunes (which make the twins unknown).
fn redundant_policy_stress<S: Scalar>() {
    let mut p = Params::delayed_reward();
    p.confidence.prune_threshold = 0.3;
    p.confidence.decay = 0.01;
    let mut net = Falcon::<S, 18, 5, 16>::new(&p.check().unwrap());
    let gamma = net.contribution();
    let mut seed = 4242u32;
    let mut next = || {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (seed >> 8) as f32 / 16_777_216.0
    };
    let (mut merged, mut evicted) = (0, 0);
    for i in 0..3000 {
        let s = minefield_state([next(), next(), next(), next(), next()], i % 8);
        let a = (next() * 5.0) as usize % 5;
        let q = next();
        let mut action = [0.0; 5];
        action[a] = 1.0;
        let x = Pattern::<S, 18, 5>::new(&s, &action, &[q, 1.0 - q], InputPolicy::Reject).unwrap();
        match net.learn(&x, &gamma) {
            LearnOutcome::Merged { .. } => merged += 1,
            LearnOutcome::Evicted { .. } => evicted += 1,
            _ => {}
        }
        if net.len() == 16 {
            assert_eq!(
                net.net.closest_pair(),
                oracle::closest_pair_by_search(&net.net)
            );
        }
        assert!(net.len() <= 16);
        assert!(net.categories().iter().all(Category::is_well_formed));
        net.end_step();
        if i % 700 == 699 {
            net.prune();
        }
    }
    assert!(
        merged > 20 && evicted > 100,
        "{merged} merges, {evicted} evictions"
    );
    assert!(net.stats().pruned > 0);
}

#[test]
fn redundant_policy_keeps_capacity_and_its_twins_exact() {
    redundant_policy_stress::<f32>();
    #[cfg(feature = "fixed")]
    redundant_policy_stress::<fixed::types::I16F16>();
}

#[test]
fn policies_do_not_matter_before_the_network_is_full() {
    let policies = [
        CapacityPolicy::EvictRedundant,
        CapacityPolicy::EvictLowestConfidence,
        CapacityPolicy::RefuseToLearn,
    ];
    let nets: std::vec::Vec<_> = policies
        .iter()
        .map(|&policy| {
            let mut p = Params::delayed_reward();
            p.on_capacity = policy;
            let mut net = Falcon::<f32, 18, 5, 512>::new(&p.check().unwrap());
            let gamma = net.contribution();
            let mut seed = 7u32;
            let mut next = || {
                seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (seed >> 8) as f32 / 16_777_216.0
            };
            for i in 0..400 {
                let s = minefield_state([next(), next(), next(), next(), next()], i % 8);
                net.learn(&pattern::<18, 5>(&s, i % 5, next()), &gamma);
                net.end_step();
            }
            assert!(net.len() < 512);
            net
        })
        .collect();
    assert_eq!(nets[0].categories(), nets[1].categories());
    assert_eq!(nets[0].categories(), nets[2].categories());
}

#[test]
fn refuse_to_learn_drops_when_full() {
    let mut p = Params::delayed_reward();
    p.vigilance = [0.99, 0.2, 0.5];
    p.on_capacity = CapacityPolicy::RefuseToLearn;
    let mut net = Falcon::<f32, 2, 1, 2>::new(&p.check().unwrap());
    let gamma = net.contribution();
    let outcomes: std::vec::Vec<_> = distinct_patterns().map(|x| net.learn(&x, &gamma)).collect();
    assert_eq!(outcomes[2], LearnOutcome::Dropped);
    assert_eq!(net.len(), 2);
    assert_eq!(net.stats().drops, 8);
}

#[test]
fn confidence_updates_and_pruning() {
    let mut net = Falcon::<f32, 2, 1, 4>::new(&config());
    let gamma = net.contribution();
    net.learn(&pattern::<2, 1>(&[0.1, 0.9], 0, 0.5), &gamma);
    net.learn(&pattern::<2, 1>(&[0.9, 0.1], 0, 0.5), &gamma);
    assert_eq!(net.len(), 2);
    net.reinforce(0); // 0.5 + 0.5·0.5 = 0.75
    net.penalize(1); // 0.5 − 0.2·0.5 = 0.4
    net.end_step(); // × 0.9995
    let c: std::vec::Vec<f32> = net.categories().iter().map(|n| n.confidence()).collect();
    assert!((c[0] - 0.75 * 0.9995).abs() < 1e-6 && (c[1] - 0.4 * 0.9995).abs() < 1e-6);
    for _ in 0..5 {
        net.penalize(1);
    }
    // 0.4·0.9995·0.8^5 ≈ 0.131 ≥ τ: nothing pruned yet.
    assert_eq!(net.prune(), 0);
    for _ in 0..15 {
        net.penalize(1);
    }
    // 0.4·0.9995·0.8^20 ≈ 0.0046 < τ = 0.01.
    assert_eq!(net.prune(), 1);
    assert_eq!(net.len(), 1);
    assert_eq!(net.stats().pruned, 1);
    assert!((net.categories()[0].confidence() - 0.75 * 0.9995).abs() < 1e-6);
}

#[test]
fn learning_never_increases_weights_and_keeps_them_in_the_unit_range() {
    let mut net = Falcon::<f32, 18, 5, 32>::new(&config());
    let gamma = net.contribution();
    let mut seed = 99u32;
    let mut next = || {
        seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
        (seed >> 8) as f32 / 16_777_216.0
    };
    for i in 0..500 {
        let before = net.clone();
        let s = minefield_state([next(), next(), next(), next(), next()], i % 8);
        let out = net.learn(&pattern::<18, 5>(&s, i % 5, next()), &gamma);
        if let LearnOutcome::Resonated { index } = out {
            let (old, new) = (&before.categories()[index], &net.categories()[index]);
            assert!(old.state.iter().zip(&new.state).all(|(o, n)| n <= o));
            assert!(old.reward.iter().zip(&new.reward).all(|(o, n)| n <= o));
        }
        assert!(net.categories().iter().all(Category::is_well_formed));
        assert!(net.len() <= 32);
    }
}

#[test]
fn vigilance_one_and_zero() {
    // ρ = 1 on every channel: only identical patterns share a node.
    let mut p = Params::delayed_reward();
    p.vigilance = [1.0; 3];
    let mut strict = Falcon::<f32, 2, 1, 16>::new(&p.check().unwrap());
    // ρ = 0: no reset ever happens, the winner of the competition always learns.
    p.vigilance = [0.0; 3];
    let mut lax = Falcon::<f32, 2, 1, 16>::new(&p.check().unwrap());
    let gamma = strict.contribution();
    for x in distinct_patterns() {
        strict.learn(&x, &gamma);
        let winner = lax.predict(&Pattern { ..x }, &gamma).winner;
        match (winner, lax.learn(&x, &gamma)) {
            (Winner::Committed(j), LearnOutcome::Resonated { index }) => assert_eq!(j, index),
            (Winner::Uncommitted, LearnOutcome::Committed { .. }) => {}
            other => panic!("search went past the winner: {other:?}"),
        }
    }
    assert_eq!(strict.len(), 10);
    assert!(lax.len() < 10);
}

#[test]
fn memory_is_weights_plus_a_constant() {
    use core::mem::size_of;
    // One minefield node: 25 template values, 3 inverse choice denominators, the one-hot
    // action index (1 byte, padded to 4), its cached action term, a confidence and a
    // last-used step.
    assert_eq!(
        size_of::<Category<f32, 18, 5>>(),
        25 * 4 + 3 * 4 + 4 + 4 + 4 + 4
    );
    // Plus the twin of the capacity policy (an index, u16, and an overlap, one scalar) and the
    // state pass (a state overlap and a state term).
    let per_node = size_of::<Category<f32, 18, 5>>() + 2 + 4 + 2 * 4;
    let n64 = size_of::<Falcon<f32, 18, 5, 64>>();
    let n256 = size_of::<Falcon<f32, 18, 5, 256>>();
    assert_eq!(n256 - n64, 192 * per_node);
    // The constant: the parameters and counters (at most 128 bytes), the pass's state and its
    // value query (3 · 5 slots of 8 bytes and a scalar), a flag and padding.
    let overhead = n64 - 64 * per_node;
    let pass = 4 + 18 * 4 + (3 * 5 * 8 + 4) + 4;
    assert!(overhead <= 128 + pass, "constant part is {overhead} bytes");
    // A TD agent keeps a second pass: 8 bytes more per node.
    let td64 = size_of::<crate::TdFalcon<f32, 18, 5, 64>>();
    let td256 = size_of::<crate::TdFalcon<f32, 18, 5, 256>>();
    assert_eq!(td256 - td64, 192 * (per_node + 8));
}

#[cfg(feature = "fixed")]
#[test]
fn fixed_point_choice_values_are_within_the_precision_contract() {
    use fixed::types::I16F16;
    const CHOICE_TOL: f32 = 4e-4;
    let config = config();
    let mut net = Falcon::<I16F16, 18, 5, 4>::new(&config);
    let s = minefield_state([0.25, 1.0, 0.5, 1.0 / 3.0, 0.1], 2);
    let gamma = net.contribution();
    let action = |a: usize| {
        let mut v = [0.0f32; 5];
        v[a] = 1.0;
        v
    };
    let learned = Pattern::new(&s, &action(1), &[0.7, 0.3], InputPolicy::Reject).unwrap();
    let query = Pattern {
        reward: [I16F16::ONE; 2],
        ..learned
    };
    let t = net.predict(&query, &gamma).value.to_f32();
    assert!((t - 0.26379).abs() < CHOICE_TOL, "{t}");
    assert_eq!(
        net.learn(&learned, &gamma),
        LearnOutcome::Committed { index: 0 }
    );
    let t = net.predict(&query, &gamma);
    assert_eq!(t.winner, Winner::Committed(0));
    assert!((t.value.to_f32() - 0.94635).abs() < CHOICE_TOL, "{t:?}");
    let other = Pattern {
        action: one_hot(3),
        ..query
    };
    let t = net.predict(&other, &gamma).value.to_f32();
    assert!((t - 0.49180).abs() < CHOICE_TOL, "{t}");
    // Match tracking works the same: another action at the same state is a new node.
    let again = Pattern::new(&s, &action(4), &[0.7, 0.3], InputPolicy::Reject).unwrap();
    assert_eq!(
        net.learn(&again, &gamma),
        LearnOutcome::Committed { index: 1 }
    );
}

/// A state of 32,768 values or more is too long for `I16F16`'s unit kernel (a raw sum of up
/// to 2^16 per value in an `i32` would wrap): the state pass takes the saturating dense
/// overlap, and the choice value is the `f32` network's up to `I16F16`'s resolution and
/// saturation (|x ∧ w| and |w| both saturate at 32768 − 2^-16, their ratio stays ≈ 1).
#[cfg(feature = "fixed")]
#[test]
fn a_state_too_long_for_the_unit_kernel_sums_with_saturation() {
    use fixed::types::I16F16;
    fn choice<S: Scalar, const N: usize>() -> f32 {
        let ones = std::vec![1.0f32; N];
        let pattern = Pattern::<S, N, 1>::new(&ones[..], &[1.0], &[1.0, 0.0], InputPolicy::Reject);
        let pattern = pattern.unwrap();
        let mut net = Falcon::<S, N, 1, 1>::new(&config());
        let gamma = net.contribution();
        net.learn(&pattern, &gamma);
        let [c] = net.predict_actions(pattern.state(), ActionSet::all(1), &gamma);
        c.expect("one valid action").value.to_f32()
    }
    fn compare<const N: usize>() {
        let (float, fixed) = (choice::<f32, N>(), choice::<I16F16, N>());
        assert!(float > 0.5, "{N}: {float}");
        assert!(
            (float - fixed).abs() < 1e-3,
            "{N}: f32 {float}, I16F16 {fixed}"
        );
    }
    std::thread::Builder::new()
        .stack_size(16 << 20)
        .spawn(|| {
            compare::<32_768>();
            compare::<32_769>();
        })
        .unwrap()
        .join()
        .unwrap();
}
