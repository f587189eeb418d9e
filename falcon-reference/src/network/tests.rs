//! Tests of the reference network.

use super::*;
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::policy::{below, uniform01};

/// A minefield-like state with |S| = 6: five sonar values, their complements and a bearing
/// one-hot of 8.
fn minefield_state(sonar: [f64; 5], bearing: usize) -> Vec<f64> {
    let mut s: Vec<f64> = sonar.to_vec();
    s.extend(sonar.iter().map(|v| 1.0 - v));
    let mut b = vec![0.0; 8];
    b[bearing] = 1.0;
    s.extend(b);
    s
}

fn one_hot(n: usize, a: usize) -> Vec<f64> {
    let mut v = vec![0.0; n];
    v[a] = 1.0;
    v
}

const TD_GAMMA: [f64; 3] = [0.5, 0.5, 0.0];

#[test]
fn choice_values_of_section_3() {
    let mut net = RefNetwork::new([18, 5, 2], RefParams::delayed());
    let s = minefield_state([0.25, 1.0, 1.0, 1.0, 1.0 / 13.0], 3);
    assert!((norm(&s) - 6.0).abs() < 1e-12);
    let ones = [1.0; 2];
    // Empty network: only the uncommitted node, 0.5·6/18.1 + 0.5·1/5.1 = 0.26379.
    let (w, t) = net.predict(&s, &one_hot(5, 2), &ones, TD_GAMMA);
    assert_eq!(w, None);
    assert_eq!(t.len(), 1);
    assert!((t[0] - 0.26379).abs() < 5e-6);
    assert!((t[0] - (0.5 * 6.0 / 18.1 + 0.5 * 1.0 / 5.1)).abs() < 1e-12);

    assert_eq!(
        net.learn(&s, &one_hot(5, 2), &[0.5, 0.5], TD_GAMMA),
        RefLearnOutcome::Committed(0)
    );
    // Same state, same action: 0.5·6/6.1 + 0.5·1/1.1 = 0.94635.
    let (w, t) = net.predict(&s, &one_hot(5, 2), &ones, TD_GAMMA);
    assert_eq!(w, Some(0));
    assert!((t[0] - 0.94635).abs() < 5e-6);
    assert!((t[1] - 0.26379).abs() < 5e-6);
    // Same state, different action: 0.5·6/6.1 = 0.49180.
    let (w, t) = net.predict(&s, &one_hot(5, 4), &ones, TD_GAMMA);
    assert_eq!(w, Some(0));
    assert!((t[0] - 0.49180).abs() < 5e-6);
}

#[test]
fn match_tracking_creates_a_node_for_a_new_action() {
    let mut net = RefNetwork::new([18, 5, 2], RefParams::delayed());
    let s = minefield_state([0.5, 0.25, 1.0, 0.125, 0.0625], 0);
    assert_eq!(
        net.learn(&s, &one_hot(5, 1), &[0.3, 0.7], TD_GAMMA),
        RefLearnOutcome::Committed(0)
    );
    // Node 0 wins (0.4918 > 0.2638) but its action match is 0 < 0.2: reset, state match 1
    // raises ρ1 to min(1.001, 1) = 1; the uncommitted node is next and commits.
    assert_eq!(
        net.learn(&s, &one_hot(5, 3), &[0.3, 0.7], TD_GAMMA),
        RefLearnOutcome::Committed(1)
    );
    assert_eq!(net.len(), 2);
    assert_eq!(net.node(0).action, one_hot(5, 1));
    assert_eq!(net.node(1).action, one_hot(5, 3));
    // Presenting the first pair again resonates with node 0.
    assert_eq!(
        net.learn(&s, &one_hot(5, 1), &[0.3, 0.7], TD_GAMMA),
        RefLearnOutcome::Resonated(0)
    );
    assert_eq!(net.len(), 2);
}

#[test]
fn perfect_state_match_overwrite_option() {
    let params = RefParams {
        overwrite_on_perfect_state_match: true,
        ..RefParams::delayed()
    };
    let mut net = RefNetwork::new([18, 5, 2], params);
    let s = minefield_state([0.5, 0.25, 1.0, 0.125, 0.0625], 0);
    net.learn(&s, &one_hot(5, 1), &[0.3, 0.7], TD_GAMMA);
    assert_eq!(
        net.learn(&s, &one_hot(5, 3), &[0.9, 0.1], TD_GAMMA),
        RefLearnOutcome::Overwritten(0)
    );
    assert_eq!(net.len(), 1);
    assert_eq!(net.overwrites(), 1);
    assert_eq!(net.node(0).state, s);
    assert_eq!(net.node(0).action, one_hot(5, 3));
    assert_eq!(net.node(0).reward, vec![0.9, 0.1]);
}

#[test]
fn match_tracking_rejects_a_weaker_state_match() {
    // One complement-coded feature, two actions, state-only choice γ = (1, 0, 0).
    let g = [1.0, 0.0, 0.0];
    let mut net = RefNetwork::new([2, 2, 2], RefParams::delayed());
    net.learn(&[0.5, 0.5], &[1.0, 0.0], &[1.0, 0.0], g);
    net.learn(&[0.3, 0.7], &[0.0, 1.0], &[1.0, 0.0], g);
    assert_eq!(net.len(), 2);
    // x = (0.45, 0.55), action 1:
    //   T0 = (0.45 + 0.5)/1.1 = 0.8636, T1 = (0.3 + 0.55)/1.1 = 0.7727, T_u = 1/2.1 = 0.476.
    //   Node 0: m = (0.95, 0, 1) fails on the action, ρ1 ← 0.951.
    //   Node 1: m = (0.85, 1, 1) would resonate at baseline, but 0.85 < 0.951: reset.
    //   The uncommitted node commits node 2.
    let (w, t) = net.predict(&[0.45, 0.55], &[1.0, 1.0], &[1.0, 0.0], g);
    assert_eq!(w, Some(0));
    assert!((t[0] - 0.95 / 1.1).abs() < 1e-12);
    assert!((t[1] - 0.85 / 1.1).abs() < 1e-12);
    assert_eq!(
        net.learn(&[0.45, 0.55], &[0.0, 1.0], &[1.0, 0.0], g),
        RefLearnOutcome::Committed(2)
    );
    // x = (0.35, 0.65), action 1: T1 = (0.3 + 0.65)/1.1 beats T0 = (0.35 + 0.5)/1.1, and the
    // new node 2 = (0.45, 0.55): T2 = (0.35 + 0.55)/1.1. Node 1 resonates directly.
    assert_eq!(
        net.learn(&[0.35, 0.65], &[0.0, 1.0], &[1.0, 0.0], g),
        RefLearnOutcome::Resonated(1)
    );
    // Learning with β = 1: w ← x ∧ w = (0.3, 0.65).
    assert_eq!(net.node(1).state, vec![0.3, 0.65]);
}

#[test]
fn reward_vigilance_and_template_min() {
    // Reward template after learning Q values {0.3, 0.6}: (min Q, 1 − max Q) = (0.3, 0.4).
    let mut net = RefNetwork::new([18, 5, 2], RefParams::delayed());
    let s = minefield_state([1.0, 1.0, 1.0, 1.0, 1.0], 2);
    net.learn(&s, &one_hot(5, 0), &[0.3, 0.7], TD_GAMMA);
    // Reward match of (0.6, 0.4) against (0.3, 0.7): 0.3 + 0.4 = 0.7 ≥ 0.5, resonates.
    assert_eq!(
        net.learn(&s, &one_hot(5, 0), &[0.6, 0.4], TD_GAMMA),
        RefLearnOutcome::Resonated(0)
    );
    assert!((net.node(0).reward[0] - 0.3).abs() < 1e-15);
    assert!((net.node(0).reward[1] - 0.4).abs() < 1e-15);
    // Reward match of (0.95, 0.05): 0.3 + 0.05 = 0.35 < 0.5: reset with the state channel
    // passed (m1 = 1 → ρ1 = 1), the uncommitted node commits.
    assert_eq!(
        net.learn(&s, &one_hot(5, 0), &[0.95, 0.05], TD_GAMMA),
        RefLearnOutcome::Committed(1)
    );
}

#[test]
fn tie_goes_to_the_lowest_index() {
    let mut net = RefNetwork::new([2, 1, 2], RefParams::delayed());
    let g = [1.0, 0.0, 0.0];
    // Two nodes with the same state template but different rewards (made by match tracking).
    net.learn(&[0.5, 0.5], &[1.0], &[1.0, 0.0], g);
    net.learn(&[0.5, 0.5], &[1.0], &[0.0, 1.0], g);
    assert_eq!(net.len(), 2);
    let (w, t) = net.predict(&[0.5, 0.5], &[1.0], &[1.0, 1.0], g);
    assert_eq!(t[0], t[1]);
    assert_eq!(w, Some(0));
}

#[test]
fn empty_input_matches_fully() {
    let net = RefNetwork::new([2, 2, 2], RefParams::delayed());
    assert_eq!(
        net.match_values(None, [&[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0]]),
        [1.0; 3]
    );
}

#[test]
fn prediction_vigilance_resets_poor_winners() {
    let g = [1.0, 0.0, 0.0];
    let params = RefParams {
        prediction_vigilance: [0.9, 0.0, 0.0],
        ..RefParams::delayed()
    };
    let mut net = RefNetwork::new([2, 1, 2], params);
    net.learn(&[0.5, 0.5], &[1.0], &[1.0, 0.0], g);
    // x = (0.1, 0.9): T0 = (0.1 + 0.5)/1.1 = 0.545 > T_u = 1/2.1; m1 = 0.6 < 0.9: reset.
    let (w, _) = net.predict(&[0.1, 0.9], &[1.0], &[1.0, 1.0], g);
    assert_eq!(w, None);
    // x = (0.45, 0.55): m1 = 0.95 ≥ 0.9.
    let (w, _) = net.predict(&[0.45, 0.55], &[1.0], &[1.0, 1.0], g);
    assert_eq!(w, Some(0));
    // Default (zero) prediction vigilance: node 0 wins the first query too.
    let mut plain = RefNetwork::new([2, 1, 2], RefParams::delayed());
    plain.learn(&[0.5, 0.5], &[1.0], &[1.0, 0.0], g);
    assert_eq!(
        plain.predict(&[0.1, 0.9], &[1.0], &[1.0, 1.0], g).0,
        Some(0)
    );
}

/// A random complement-coded presentation for [2 features, 3 actions, reward].
fn random_pattern(rng: &mut Pcg32) -> [Vec<f64>; 3] {
    let f1 = (below(rng, 5) as f64) / 4.0;
    let f2 = (below(rng, 5) as f64) / 4.0;
    let a = below(rng, 3);
    let q = uniform01(rng);
    [
        vec![f1, f2, 1.0 - f1, 1.0 - f2],
        one_hot(3, a),
        vec![q, 1.0 - q],
    ]
}

#[test]
fn weights_never_increase_with_beta_one() {
    let mut rng = Pcg32::seed_from_u64(7);
    let mut net = RefNetwork::new([4, 3, 2], RefParams::delayed());
    for _ in 0..2000 {
        let before: Vec<RefNode> = net.nodes().to_vec();
        let [x1, x2, x3] = random_pattern(&mut rng);
        let out = net.learn(&x1, &x2, &x3, TD_GAMMA);
        for (j, old) in before.iter().enumerate() {
            let new = net.node(j);
            for k in 0..3 {
                for (o, n) in old.channel(k).iter().zip(new.channel(k)) {
                    assert!(
                        n <= o,
                        "weight increased at node {j} channel {k}: {o} -> {n}"
                    );
                }
            }
        }
        if let RefLearnOutcome::Resonated(j) = out {
            // With β = 1 the template becomes exactly x ∧ w_old.
            for k in 0..3 {
                let x = [&x1, &x2, &x3][k];
                for ((o, n), xi) in before[j]
                    .channel(k)
                    .iter()
                    .zip(net.node(j).channel(k))
                    .zip(x)
                {
                    assert_eq!(*n, o.min(*xi));
                }
            }
        }
        net.end_step();
    }
    assert!(net.len() > 10);
}

fn run_capacity(capacity: usize, seed: u64) -> RefNetwork {
    let params = RefParams {
        capacity,
        on_capacity: RefOnCapacity::EvictLowestConfidence,
        ..RefParams::delayed()
    };
    let mut rng = Pcg32::seed_from_u64(seed);
    let mut net = RefNetwork::new([4, 3, 2], params);
    for i in 0..3000 {
        let [x1, x2, x3] = random_pattern(&mut rng);
        let out = net.learn(&x1, &x2, &x3, TD_GAMMA);
        assert!(net.len() <= capacity);
        if let RefLearnOutcome::Evicted { index, .. } = out {
            assert_eq!(net.node(index).state, x1);
            assert_eq!(net.node(index).confidence, 0.5);
        }
        // Three presentations per step, so with capacity 2 every node can be in use in the
        // current step and drops happen too.
        if i % 3 == 2 {
            net.end_step();
        }
    }
    net
}

#[test]
fn capacity_one_and_two_are_never_exceeded() {
    for capacity in [1, 2] {
        let net = run_capacity(capacity, 11 + capacity as u64);
        assert_eq!(net.len(), capacity);
        assert!(net.evictions() > 0);
        assert!(net.drops() > 0);
    }
}

#[test]
fn redundant_eviction_and_merge_on_a_small_example() {
    // The same example as the core's test of `EvictRedundant`.
    let params = RefParams {
        capacity: 3,
        vigilance: [0.99, 0.2, 0.5],
        ..RefParams::delayed()
    };
    assert_eq!(params.on_capacity, RefOnCapacity::EvictRedundant);
    let g = [0.5, 0.5, 0.0];
    let mut net = RefNetwork::new([2, 2, 2], params);
    let learn = |net: &mut RefNetwork, s: f64, a: usize, q: f64| {
        let mut action = [0.0; 2];
        action[a] = 1.0;
        net.learn(&[s, 1.0 - s], &action, &[q, 1.0 - q], g)
    };
    for (j, (s, q)) in [(0.125, 0.875), (0.75, 0.875), (0.6875, 0.75)]
        .into_iter()
        .enumerate()
    {
        assert_eq!(learn(&mut net, s, 0, q), RefLearnOutcome::Committed(j));
        net.end_step();
    }
    assert_eq!(net.compatible_pairs()[2], (1, 2, 0.9375));
    let out = learn(&mut net, 0.375, 0, 0.9375);
    assert!(
        matches!(out, RefLearnOutcome::Evicted { index: 1, .. }),
        "{out:?}"
    );
    net.end_step();
    assert_eq!(learn(&mut net, 0.75, 0, 0.5), RefLearnOutcome::Merged(2));
    assert_eq!(net.node(2).state, vec![0.6875, 0.25]);
    assert_eq!(net.node(2).reward, vec![0.5, 0.25]);
    net.end_step();
    let out = learn(&mut net, 0.25, 1, 0.25);
    assert!(
        matches!(out, RefLearnOutcome::Evicted { index: 0, .. }),
        "{out:?}"
    );
    assert_eq!(net.evictions(), 2);
}

#[test]
fn eviction_order() {
    let params = RefParams {
        capacity: 2,
        on_capacity: RefOnCapacity::EvictLowestConfidence,
        ..RefParams::delayed()
    };
    let g = [1.0, 0.0, 0.0];
    let mut net = RefNetwork::new([2, 1, 2], params);
    let (a, b, c) = ([1.0, 0.0], [0.0, 1.0], [0.5, 0.5]);
    // Capacity 1 in a single step: the only node was used now, so a new pattern is dropped.
    assert_eq!(
        net.learn(&a, &[1.0], &[1.0, 0.0], g),
        RefLearnOutcome::Committed(0)
    );
    net.end_step(); // node 0: 0.5 · 0.9995 = 0.49975
    assert_eq!(
        net.learn(&b, &[1.0], &[1.0, 0.0], g),
        RefLearnOutcome::Committed(1)
    );
    net.end_step(); // node 0: 0.49975 · 0.9995, node 1: 0.49975
    assert!((net.node(0).confidence - 0.5 * 0.9995 * 0.9995).abs() < 1e-15);
    assert!((net.node(1).confidence - 0.49975).abs() < 1e-15);
    // c = (0.5, 0.5) matches node 0 with 0.5 / 1 ≥ 0.2 on the state channel... so use a
    // reward that fails: (0, 1) against (1, 0) has reward match 0.
    let out = net.learn(&c, &[1.0], &[0.0, 1.0], g);
    assert_eq!(
        out,
        RefLearnOutcome::Evicted {
            index: 0,
            old_confidence: 0.5 * 0.9995 * 0.9995,
            old_last_used: 0
        }
    );
    assert_eq!(net.node(0).state, c.to_vec());
    assert_eq!(net.node(0).last_used, 2);
    // Same step: node 0 is protected, node 1 is evictable.
    let out = net.learn(&a, &[1.0], &[0.5, 0.5], g);
    assert!(matches!(out, RefLearnOutcome::Evicted { index: 1, .. }));
    // Same step again: both nodes used now, so the pattern is dropped.
    let out = net.learn(&b, &[1.0], &[0.0, 1.0], g);
    assert_eq!(out, RefLearnOutcome::Dropped);
    assert_eq!((net.evictions(), net.drops()), (2, 1));
}

#[test]
fn eviction_ties_by_last_used_then_index() {
    // c0 = 0: every confidence stays exactly 0, so only last-used and index decide.
    let mut params = RefParams {
        capacity: 2,
        on_capacity: RefOnCapacity::EvictLowestConfidence,
        ..RefParams::delayed()
    };
    params.confidence.initial = 0.0;
    let g = [1.0, 0.0, 0.0];
    let mut net = RefNetwork::new([2, 1, 2], params);
    net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g); // node 0, step 0
    net.end_step();
    net.learn(&[0.0, 1.0], &[1.0], &[1.0, 0.0], g); // node 1, step 1
    net.end_step();
    assert_eq!(
        net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g),
        RefLearnOutcome::Resonated(0)
    ); // node 0 used at step 2
    net.end_step();
    // Step 3: both have c = 0; node 1 was used least recently.
    let out = net.learn(&[0.5, 0.5], &[1.0], &[0.0, 1.0], g);
    assert!(matches!(
        out,
        RefLearnOutcome::Evicted {
            index: 1,
            old_last_used: 1,
            ..
        }
    ));
    // Two nodes committed in the same step with equal confidence: lowest index goes.
    let mut net = RefNetwork::new([2, 1, 2], params);
    net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g);
    net.learn(&[0.0, 1.0], &[1.0], &[1.0, 0.0], g);
    net.end_step();
    let out = net.learn(&[0.5, 0.5], &[1.0], &[0.0, 1.0], g);
    assert!(matches!(out, RefLearnOutcome::Evicted { index: 0, .. }));
}

#[test]
fn refuse_to_learn_drops() {
    let params = RefParams {
        capacity: 1,
        on_capacity: RefOnCapacity::RefuseToLearn,
        ..RefParams::delayed()
    };
    let g = [1.0, 0.0, 0.0];
    let mut net = RefNetwork::new([2, 1, 2], params);
    net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g);
    net.end_step();
    assert_eq!(
        net.learn(&[0.0, 1.0], &[1.0], &[1.0, 0.0], g),
        RefLearnOutcome::Dropped
    );
    assert_eq!((net.len(), net.drops(), net.evictions()), (1, 1, 0));
    assert_eq!(net.node(0).state, vec![1.0, 0.0]);
}

#[test]
fn confidence_updates_and_pruning() {
    let g = [1.0, 0.0, 0.0];
    let mut net = RefNetwork::new([2, 1, 2], RefParams::delayed());
    net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g);
    net.learn(&[0.0, 1.0], &[1.0], &[1.0, 0.0], g);
    assert_eq!(net.confidences(), vec![0.5, 0.5]);
    net.reinforce(0); // 0.5 + 0.5 · 0.5 = 0.75
    net.penalize(1); // 0.5 − 0.2 · 0.5 = 0.4
    assert_eq!(net.confidences(), vec![0.75, 0.4]);
    net.end_step();
    assert!((net.node(0).confidence - 0.75 * 0.9995).abs() < 1e-15);
    assert!((net.node(1).confidence - 0.4 * 0.9995).abs() < 1e-15);
    assert_eq!(net.step_clock(), 1);
    // Penalize node 1 down to below 0.01: 0.4 · 0.9995 · 0.8^n < 0.01 needs n = 17.
    for _ in 0..16 {
        net.penalize(1);
    }
    assert!(net.node(1).confidence > 0.01);
    assert_eq!(net.prune(), 0);
    net.penalize(1);
    assert!(net.node(1).confidence < 0.01);
    assert_eq!(net.prune(), 1);
    assert_eq!((net.len(), net.prunes()), (1, 1));
    assert_eq!(net.node(0).state, vec![1.0, 0.0]);
}

#[test]
#[should_panic(expected = "not in [0, 1]")]
fn rejects_out_of_range_input() {
    let net = RefNetwork::new([2, 1, 2], RefParams::delayed());
    net.predict(&[1.5, 0.0], &[1.0], &[1.0, 1.0], [1.0, 0.0, 0.0]);
}
