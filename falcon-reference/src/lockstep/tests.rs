//! Tests of the lockstep engine: the replay on worked examples, the record, the translation, and
//! whole lockstep runs of both pairs.

use falcon_core::{Category, Exploration, InputPolicy, LearnOutcome, Params, TdRule};

use super::minefield::{self, Agent, Spec};
use super::replay::{Search, SearchEnd, near_tie, reach};
use super::*;
use crate::network::{RefNetwork, RefNode};
use crate::params::{RefOnCapacity, RefParams};

/// A network of 2-wide states, one action and the two reward values, with nodes `nodes` (state
/// template, confidence) that hold action 1 and reward (0.5, 0.5), last used at step 0.
fn network(params: RefParams, nodes: &[([f64; 2], f64)]) -> RefNetwork {
    let mut net = RefNetwork::new([2, 1, 2], params);
    *net.nodes_mut() = nodes
        .iter()
        .map(|&(state, confidence)| RefNode {
            state: state.to_vec(),
            action: vec![1.0],
            reward: vec![0.5, 0.5],
            confidence,
            last_used: 0,
        })
        .collect();
    net
}

/// Choice on the state only.
const STATE_ONLY: [f64; 3] = [1.0, 0.0, 0.0];
const TOL: Tolerances = Tolerances::F32_AGAINST_F64;

fn params(vigilance: [f64; 3]) -> RefParams {
    RefParams {
        vigilance,
        ..RefParams::delayed()
    }
}

fn learning(
    net: &RefNetwork,
    x1: [f64; 2],
    x2: [f64; 1],
    x3: [f64; 2],
    target: SearchEnd,
) -> Option<Vec<String>> {
    let search = Search::Learning { clock: 1 };
    reach(net, [&x1, &x2, &x3], STATE_ONLY, search, target, &TOL)
}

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
fn the_reference_mirrors_the_core_or_says_what_it_cannot() {
    let mut p = Params::delayed_reward();
    let r = reference_params(&p, 64).unwrap();
    assert_eq!(r.capacity, 64);
    assert_eq!(r.vigilance, p.vigilance.map(f64::from));
    p.exploration = Exploration::Greedy;
    assert_eq!(
        reference_params(&p, 64),
        Err(Unsupported("greedy exploration"))
    );
    p = Params::delayed_reward();
    p.input_policy = InputPolicy::Clamp;
    let e = reference_params(&p, 64).unwrap_err();
    assert_eq!(e.to_string(), "the reference cannot mirror clamped inputs");
}

#[test]
fn nodes_widen_exactly_and_their_differences_are_measured() {
    let config = Params::delayed_reward().check().unwrap();
    let mut net = falcon_core::Falcon::<f32, 2, 1, 4>::new(&config);
    let x = falcon_core::Pattern::<f32, 2, 1>::new(
        &[0.3, 0.7],
        &[1.0],
        &[0.1, 0.9],
        InputPolicy::Reject,
    )
    .unwrap();
    net.learn(&x, &[1.0, 0.0, 0.0]);
    let wide = widen_nodes(net.categories());
    assert_eq!(wide.len(), 1);
    assert_eq!(wide[0].state, vec![f64::from(0.3f32), f64::from(0.7f32)]);
    assert_eq!(wide[0].reward, vec![f64::from(0.1f32), f64::from(0.9f32)]);
    let cats: &[Category<f32, 2, 1>] = net.categories();
    assert_eq!(NodeDiffs::of(cats, &wide), NodeDiffs::default());
    let mut off = wide.clone();
    off[0].state[1] += 0.25;
    off[0].reward[0] -= 0.125;
    off[0].confidence -= 0.5;
    let d = NodeDiffs::of(cats, &off);
    assert_eq!(d.templates, 0.25);
    assert_eq!(d.rewards, 0.125);
    assert_eq!(d.confidences, 0.5);
    assert_eq!(d.weights(), 0.25);
}

#[test]
fn then_tells_the_end_of_a_trial() {
    let s = [0.5f32];
    assert!(Then::Success.terminated());
    assert!(Then::Failure.terminated());
    assert!(!Then::Truncated(&s, 1).terminated());
    assert!(!Then::Continue(&s, 1).terminated());
}

fn spec(agent: Agent, rule: TdRule, trials: u32) -> Spec {
    let mut params = Params::immediate_reward();
    params.td.rule = rule;
    Spec {
        agent,
        params,
        field: falcon_tasks::minefield::Config {
            reward: falcon_tasks::minefield::RewardScheme::Immediate,
            ..falcon_tasks::minefield::Config::PAPER
        },
        trials,
        field_seed: 3,
        agent_seed: 4,
        strict: false,
    }
}

#[test]
fn minefield_runs_compare_every_move() {
    for (agent, rule) in [
        (Agent::Td, TdRule::BoundedQLearning),
        (Agent::Td, TdRule::Sarsa),
        (Agent::Reactive, TdRule::QLearning),
    ] {
        let c = minefield::run::<32>(&spec(agent, rule, 40)).unwrap();
        let r = &c.record;
        assert_eq!(r.unexplained, 0, "{agent:?}: {:#?}", r.first_unexplained);
        assert!(r.steps > 100, "{agent:?}: {}", r.steps);
        assert_eq!(r.presentations, r.steps);
        assert!(r.winner_queries >= r.steps);
        assert_eq!(c.core_nodes, c.reference_nodes);
        assert!(c.core_nodes > 5 && c.core_nodes <= 32);
        assert_eq!(c.action_agreement, r.action_agreement());
        assert!(r.max_q_diff <= Q_TOLERANCE && r.max_weight_diff <= Q_TOLERANCE);
        assert!(r.max_choice_diff > 0.0, "{agent:?}: something is compared");
        if agent == Agent::Td {
            // ε is compared at the start of every trial, Q_new at every step.
            assert!(r.max_q_new_diff > 0.0 && r.max_q_new_diff <= Q_TOLERANCE);
        }
    }
}

#[test]
fn a_run_refuses_what_it_cannot_compare() {
    let mut s = spec(Agent::Td, TdRule::QLearning, 1);
    s.params.exploration = Exploration::Greedy;
    assert!(matches!(
        minefield::run::<16>(&s),
        Err(Error::Unsupported(_))
    ));
    let mut s = spec(Agent::Td, TdRule::QLearning, 1);
    s.params.vigilance[0] = 2.0;
    assert!(matches!(minefield::run::<16>(&s), Err(Error::Params(_))));
    let mut s = spec(Agent::Reactive, TdRule::QLearning, 1);
    s.field.size = 0;
    assert!(matches!(minefield::run::<16>(&s), Err(Error::Field(_))));
}

#[test]
fn the_record_keeps_the_first_divergence_and_the_first_unexplained() {
    let query = record::Query {
        core_values: vec![Some(0.5)],
        reference_values: vec![Some(0.25), Some(0.75)],
        winners: Vec::new(),
    };
    let mut r = Record::default();
    let explained = Some("a near-tie".to_string());
    r.diverge(
        DivergenceKind::Action,
        (1, 2),
        &query,
        (Some(0), Some(1)),
        "first".into(),
        explained.clone(),
    );
    assert_eq!(r.unexplained, 0);
    r.diverge(
        DivergenceKind::Learn,
        (1, 3),
        &query,
        (None, None),
        "second".into(),
        explained,
    );
    r.diverge(
        DivergenceKind::Weights,
        (2, 1),
        &query,
        (None, None),
        "third".into(),
        None,
    );
    r.diverge(
        DivergenceKind::NodeCount,
        (2, 2),
        &query,
        (None, None),
        "fourth".into(),
        None,
    );
    assert_eq!(r.unexplained, 2);
    let first = r.first_divergence.as_ref().unwrap();
    assert_eq!(
        (first.trial, first.step, &first.detail[..]),
        (1, 2, "first")
    );
    assert_eq!(first.value_margin, Some(0.5));
    assert_eq!(first.choice_margin, f64::INFINITY);
    let unexplained = r.first_unexplained.as_ref().unwrap();
    assert_eq!(unexplained.kind, DivergenceKind::Weights);
    assert_eq!(r.action_agreement(), 1.0);
    r.steps = 4;
    r.action_disagreements = 1;
    assert_eq!(r.action_agreement(), 0.75);
}
