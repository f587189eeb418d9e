//! Differential conformance: the optimized `f32` core against the independent `f64` reference.
//!
//! Both are fed the same scripted input streams and whole minefield episodes; at every
//! presentation they must pick the same winner node (except documented near-ties, when the
//! reference's top two choice values differ by less than the choice tolerance), learn with the
//! same outcome (except a documented near-tie found by the engine's replay,
//! `falcon_reference::lockstep::replay`),
//! hold the same number of nodes, and agree on Q values, templates and confidences within the
//! tolerances of the table in `common/mod.rs`. Near-ties are counted and must stay rare.

use crate::common::*;
use falcon_core::{ActionSet, Params, TdRule};
use falcon_reference::lockstep::minefield::{self, Agent, Comparison, Spec};
use falcon_reference::lockstep::{self, replay::SearchEnd};
use falcon_reference::{
    RefDecayOn, RefNetwork, RefOnCapacity, RefParams, RefPolicy, RefQReadout, RefSarsaMode,
    RefTdRule, RefTieBreak,
};

/// The reward settings of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Reward {
    Immediate,
    Delayed,
}

impl Reward {
    fn preset(self) -> Params {
        match self {
            Self::Immediate => Params::immediate_reward(),
            Self::Delayed => Params::delayed_reward(),
        }
    }

    fn field(self) -> falcon_tasks::minefield::Config {
        falcon_tasks::minefield::Config {
            reward: match self {
                Self::Immediate => falcon_tasks::minefield::RewardScheme::Immediate,
                Self::Delayed => falcon_tasks::minefield::RewardScheme::Delayed,
            },
            ..falcon_tasks::minefield::Config::PAPER
        }
    }
}

/// The FALCON agents of the paper: R-FALCON and TD-FALCON with each rule.
const AGENTS: [Option<TdRule>; 5] = [
    None,
    Some(TdRule::QLearning),
    Some(TdRule::BoundedQLearning),
    Some(TdRule::Sarsa),
    Some(TdRule::BoundedSarsa),
];

/// The reference's parameters for a core preset, against the reference's own preset.
fn assert_mirrors(core: &Params, reference: &RefParams) {
    let m = ref_params(core, reference.capacity);
    // f32 widened to f64 differs from the decimal f64 constant by at most half an f32 ulp.
    let close = |a: f64, b: f64| (a - b).abs() <= 6e-8 * b.abs().max(1e-30);
    let close3 = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| close(a[k], b[k]));
    assert!(close3(m.alpha, reference.alpha));
    assert!(close3(m.beta, reference.beta));
    assert!(close3(m.gamma, reference.gamma));
    assert!(close3(m.vigilance, reference.vigilance));
    assert!(close3(
        m.prediction_vigilance,
        reference.prediction_vigilance
    ));
    assert!(close(m.psi, reference.psi));
    assert!(close(m.td_alpha, reference.td_alpha));
    assert!(close(m.discount, reference.discount));
    assert!(close(m.q0, reference.q0));
    assert!(close(
        m.terminal_success_value,
        reference.terminal_success_value
    ));
    assert!(close(
        m.terminal_failure_value,
        reference.terminal_failure_value
    ));
    assert!(close(m.epsilon.initial, reference.epsilon.initial));
    assert!(close(m.epsilon.decay, reference.epsilon.decay));
    assert!(close(m.epsilon.min, reference.epsilon.min));
    let (c, rc) = (m.confidence, reference.confidence);
    assert!(close(c.initial, rc.initial) && close(c.reinforce, rc.reinforce));
    assert!(close(c.penalize, rc.penalize) && close(c.decay, rc.decay));
    assert!(close(c.prune_threshold, rc.prune_threshold));
    assert_eq!(c.decay_on, rc.decay_on);
    assert_eq!(c.prune_every_trials, rc.prune_every_trials);
    assert!(close3(m.rfalcon_gamma, reference.rfalcon_gamma));
    assert_eq!(
        m.overwrite_on_perfect_state_match,
        reference.overwrite_on_perfect_state_match
    );
    assert_eq!(
        m.overwrite_on_perfect_state_action_match,
        reference.overwrite_on_perfect_state_action_match
    );
    assert_eq!(m.on_capacity, reference.on_capacity);
    assert_eq!(m.td_rule, reference.td_rule);
    assert_eq!(m.readout, reference.readout);
    assert_eq!(m.policy, reference.policy);
    assert_eq!(m.sarsa_mode, reference.sarsa_mode);
    assert_eq!(m.q_max_over_all_actions, reference.q_max_over_all_actions);
    assert_eq!(m.immediate_reward_as_q, reference.immediate_reward_as_q);
    assert_eq!(
        m.direct_access_terminal_q,
        reference.direct_access_terminal_q
    );
    assert_eq!(m.td_penalize_threshold, reference.td_penalize_threshold);
    assert_eq!(
        m.rfalcon_learn_on_terminal_only,
        reference.rfalcon_learn_on_terminal_only
    );
    assert_eq!(m.rfalcon_tie_break, reference.rfalcon_tie_break);
}

#[test]
fn the_presets_of_both_implementations_agree() {
    assert_mirrors(&Params::delayed_reward(), &RefParams::delayed());
    assert_mirrors(&Params::immediate_reward(), &RefParams::immediate());
    // Every option maps to its counterpart.
    let mut p = Params::delayed_reward();
    p.td.rule = TdRule::Sarsa;
    p.td.readout = falcon_core::QReadout::Centroid;
    p.td.sarsa = falcon_core::SarsaMode::Independent;
    p.on_capacity = falcon_core::CapacityPolicy::RefuseToLearn;
    p.reactive.random_ties = false;
    p.exploration = falcon_core::Exploration::Softmax { temperature: 0.25 };
    let m = ref_params(&p, 64);
    assert_eq!(m.td_rule, RefTdRule::S);
    assert_eq!(m.readout, RefQReadout::Centroid);
    assert_eq!(m.sarsa_mode, RefSarsaMode::Independent);
    assert_eq!(m.on_capacity, RefOnCapacity::RefuseToLearn);
    assert_eq!(m.rfalcon_tie_break, RefTieBreak::LowestIndex);
    assert_eq!(m.policy, RefPolicy::Softmax { tau: 0.25 });
    assert_eq!(m.confidence.decay_on, RefDecayOn::Step);
    assert_eq!(m.capacity, 64);
    // Greedy exploration has no counterpart (the reference's ε = 0 still draws).
    p.exploration = falcon_core::Exploration::Greedy;
    assert!(lockstep::reference_params(&p, 64).is_err());
}

/// §3 sanity values, on both sides.
#[test]
fn choice_values_of_spec_section_3() {
    let td_gamma = [0.5, 0.5, 0.0];
    let mut pair = NetPair::<18, 5, 4>::new(&Params::delayed_reward(), td_gamma);
    let s = minefield_state(&[0.25, 1.0, 1.0, 1.0, 1.0 / 13.0], 8, 3);
    let query = |a| (one_hot(5, a), vec![1.0, 1.0]);
    let (a2, ones) = query(2);
    assert_eq!(pair.predict(&s, &a2, &ones), None);
    pair.learn(&s, &a2, &[0.5, 0.5]);
    assert_eq!(pair.predict(&s, &a2, &ones), Some(0));
    let (a4, _) = query(4);
    assert_eq!(pair.predict(&s, &a4, &ones), Some(0));
    for (action, expected) in [(2, 0.94635), (4, 0.49180)] {
        let (_, t) = pair.reference.predict(
            &widen(&s),
            &widen(&one_hot(5, action)),
            &[1.0, 1.0],
            td_gamma.map(f64::from),
        );
        assert!((t[0] - expected).abs() < 5e-6, "{}", t[0]);
        assert!((t[1] - 0.26379).abs() < 5e-6, "{}", t[1]);
    }
}

/// A scripted stream of TD-FALCON-shaped presentations: minefield-like states whose sonar
/// readings are 1/k (so exact ties of match and choice values occur), queries for every action,
/// and learning presentations with Q values on a coarse grid and from a TD-like recursion.
fn td_stream(seed: u64, presentations: usize) -> Tally {
    let gamma = [0.5, 0.5, 0.0];
    let mut pair = NetPair::<18, 5, 256>::new(&Params::delayed_reward(), gamma);
    let mut script = Script::new(seed);
    let mut q = 0.5f32;
    for i in 0..presentations {
        let sonar: Vec<f32> = (0..5).map(|_| script.sonar()).collect();
        let s = minefield_state(&sonar, 8, script.below(8));
        for a in 0..5 {
            pair.predict(&s, &one_hot(5, a), &[1.0, 1.0]);
        }
        let a = script.below(5);
        q = if i % 3 == 0 {
            script.below(9) as f32 / 8.0
        } else {
            q + 0.5 * (0.9 * script.unit() - q) * (1.0 - q)
        };
        let out = pair.learn(&s, &one_hot(5, a), &[q, 1.0 - q]);
        if let falcon_core::LearnOutcome::Resonated { index } = out {
            pair.core.reinforce(index);
            pair.reference.reinforce(index);
        }
        pair.end_step();
        pair.check_nodes();
    }
    pair.tally
}

#[test]
fn scripted_td_streams_agree() {
    let mut total = Tally::default();
    for seed in 1..=6 {
        let t = td_stream(seed, 400);
        total.predictions += t.predictions;
        total.prediction_near_ties += t.prediction_near_ties;
        total.presentations += t.presentations;
        total.learn_near_ties += t.learn_near_ties;
        total.max_choice_diff = total.max_choice_diff.max(t.max_choice_diff);
        total.max_reward_diff = total.max_reward_diff.max(t.max_reward_diff);
        total.max_confidence_diff = total.max_confidence_diff.max(t.max_confidence_diff);
    }
    // Near-ties are rare, even in a stream built to produce exact ties: a third of the Q values
    // lie on a grid of eighths, so a reward match of exactly 0.5 = ρ̄₃ in real arithmetic
    // (q − w₁ = 1/2) is common, and 1 − q rounded in `f32` puts it a few 1e-8 to either side.
    // (Measured: 28 in 2400 presentations, every one such a reward match.)
    assert!(
        total.prediction_near_ties * 200 <= total.predictions,
        "{total:?}"
    );
    assert!(
        total.learn_near_ties * 30 <= total.presentations,
        "{total:?}"
    );
    assert!(
        total.max_choice_diff > 0.0,
        "the comparison compares something"
    );
}

/// R-FALCON-shaped presentations: choice on the state only, rewards (1, 0) with one-hot actions
/// and penalties (r, 1 − r) with complemented actions.
#[test]
fn scripted_reactive_streams_agree() {
    let gamma = [1.0, 0.0, 0.0];
    for seed in 1..=4 {
        let mut pair = NetPair::<18, 5, 512>::new(&Params::immediate_reward(), gamma);
        let mut script = Script::new(100 + seed);
        for _ in 0..400 {
            let sonar: Vec<f32> = (0..5).map(|_| script.sonar()).collect();
            let s = minefield_state(&sonar, 8, script.below(8));
            pair.predict(&s, &[1.0; 5], &[1.0, 0.0]);
            let a = script.below(5);
            let reward = script.below(4) == 0;
            let out = if reward {
                pair.learn(&s, &one_hot(5, a), &[1.0, 0.0])
            } else {
                let r = 1.0 / (1 + script.below(15)) as f32;
                let penalty: Vec<f32> = one_hot(5, a).iter().map(|v| 1.0 - v).collect();
                pair.learn(&s, &penalty, &[r, 1.0 - r])
            };
            if let Some(index) = out.index() {
                if reward {
                    pair.core.reinforce(index);
                    pair.reference.reinforce(index);
                } else {
                    pair.core.penalize(index);
                    pair.reference.penalize(index);
                }
            }
            pair.end_step();
            pair.check_nodes();
        }
        let t = pair.tally;
        assert!(t.learn_near_ties * 100 <= t.presentations, "{t:?}");
        assert!(t.prediction_near_ties * 100 <= t.predictions, "{t:?}");
    }
}

/// A scripted corridor for the TD agents: positions 0..8 coded as minefield-like states; action
/// 2 moves forward, 1 and 3 stay, 0 and 4 hit a mine; the end of the corridor is the target and
/// the 20th move a timeout.
fn corridor(rule: TdRule, reward: Reward, seed: u64, trials: usize) -> lockstep::Record {
    let mut params = reward.preset();
    params.td.rule = rule;
    let mut pair = TdPair::<18, 5, 128>::new(&params, seed);
    let state = |pos: usize| {
        let d = 1.0 / (1 + 8 - pos) as f32;
        minefield_state(&[1.0, 0.5, d, 0.5, 1.0], 8, pos % 8)
    };
    let mut script = Script::new(seed);
    for _ in 0..trials {
        let mut pos = script.below(4);
        for step in 1..=20 {
            let valid = if pos == 0 { 0b11110 } else { 0b11111 };
            let s = state(pos);
            let a = pair.act(&s, valid);
            let utility = |p: usize| 1.0 / (1 + 8 - p) as f32;
            let immediate = reward == Reward::Immediate;
            match a {
                0 | 4 => {
                    pair.learn(0.0, Then::Failure);
                    break;
                }
                2 if pos + 1 == 8 => {
                    pair.learn(1.0, Then::Success);
                    break;
                }
                _ => {
                    if a == 2 {
                        pos += 1;
                    }
                    let r = if immediate { utility(pos) } else { 0.0 };
                    let next = state(pos);
                    let valid = if pos == 0 { 0b11110 } else { 0b11111 };
                    if step == 20 {
                        pair.learn(r, Then::Truncated(&next, valid));
                    } else {
                        pair.learn(r, Then::Continue(&next, valid));
                    }
                }
            }
        }
        pair.end_trial();
    }
    pair.record().clone()
}

#[test]
fn scripted_td_agents_agree_for_every_rule() {
    for rule in [
        TdRule::QLearning,
        TdRule::BoundedQLearning,
        TdRule::Sarsa,
        TdRule::BoundedSarsa,
    ] {
        for reward in [Reward::Delayed, Reward::Immediate] {
            let t = corridor(rule, reward, 7, 150);
            assert!(t.steps > 500, "{rule:?} {reward:?}: {t:?}");
            let ties = t.action_near_ties + t.near_ties + t.learn_near_ties;
            assert!(ties * 100 <= t.steps, "{rule:?} {reward:?}: {t:?}");
            assert!(t.max_q_diff <= Q_TOL && t.max_q_new_diff <= Q_TOL);
        }
    }
}

/// The TD query of every action of a state is the same as one prediction per action (§6.2),
/// on both sides: the core's shared pass and the reference's per-action presentation.
#[test]
fn value_queries_match_single_predictions() {
    let params = Params::delayed_reward();
    let mut pair = NetPair::<18, 5, 128>::new(&params, [0.5, 0.5, 0.0]);
    let mut script = Script::new(3);
    for _ in 0..120 {
        let sonar: Vec<f32> = (0..5).map(|_| script.sonar()).collect();
        let s = minefield_state(&sonar, 8, script.below(8));
        let q = script.unit();
        pair.learn(&s, &one_hot(5, script.below(5)), &[q, 1.0 - q]);
    }
    for _ in 0..60 {
        let sonar: Vec<f32> = (0..5).map(|_| script.sonar()).collect();
        let s = minefield_state(&sonar, 8, script.below(8));
        let gamma = pair.core.contribution();
        let fast =
            pair.core
                .predict_actions(s.as_slice().try_into().unwrap(), ActionSet::all(5), &gamma);
        for (a, fast) in fast.iter().enumerate() {
            let fast = fast.expect("every action is valid");
            let slow = pair.predict(&s, &one_hot(5, a), &[1.0, 1.0]);
            assert_eq!(winner(fast.winner), slow);
        }
    }
}

/// A minefield lockstep spec: field seed `seed`, an agent seed derived from it (`host-sim
/// compare` derives both from its experiment seed; any seeds make a valid comparison).
fn spec(agent: Option<TdRule>, reward: Reward, trials: u32, seed: u64) -> Spec {
    let mut params = reward.preset();
    if let Some(rule) = agent {
        params.td.rule = rule;
    }
    Spec {
        agent: if agent.is_some() {
            Agent::Td
        } else {
            Agent::Reactive
        },
        params,
        field: reward.field(),
        trials,
        field_seed: seed,
        agent_seed: seed.wrapping_mul(31).wrapping_add(7),
        strict: false,
    }
}

/// The lockstep result is clean: nothing unexplained, equal node counts, values within
/// tolerance, near-ties rare.
fn assert_conforms(comparison: &Comparison, label: &str) {
    let c = &comparison.record;
    assert_eq!(c.unexplained, 0, "{label}: {:#?}", c.first_unexplained);
    assert_eq!(c.node_count_diff_max, 0, "{label}");
    assert_eq!(comparison.core_nodes, comparison.reference_nodes, "{label}");
    assert!(
        comparison.action_agreement >= 0.999,
        "{label}: {}",
        comparison.action_agreement
    );
    assert!(c.max_q_diff <= Q_TOL, "{label}: {}", c.max_q_diff);
    assert!(c.max_q_new_diff <= Q_TOL, "{label}: {}", c.max_q_new_diff);
    assert!(
        c.max_choice_diff <= CHOICE_TOL,
        "{label}: {}",
        c.max_choice_diff
    );
    assert!(c.max_weight_diff <= Q_TOL, "{label}: {}", c.max_weight_diff);
    assert!(
        c.max_confidence_diff <= CONFIDENCE_TOL,
        "{label}: {}",
        c.max_confidence_diff
    );
    assert!(c.max_epsilon_diff <= EPSILON_TOL, "{label}");
    let ties = c.near_ties + c.action_near_ties + c.learn_near_ties;
    assert!(
        ties * 200 <= c.steps,
        "{label}: {ties} near-ties in {} moves",
        c.steps
    );
    assert_eq!(c.weight_mismatches, 0, "{label}");
}

#[test]
fn whole_minefield_episodes_agree_for_every_agent() {
    for kind in AGENTS {
        for reward in [Reward::Delayed, Reward::Immediate] {
            let c = minefield::run::<1024>(&spec(kind, reward, 150, 11)).unwrap();
            let label = format!("{kind:?} {reward:?}");
            assert_conforms(&c, &label);
            assert!(c.record.steps > 1000, "{label}");
            assert!(c.core_nodes > 10, "{label}: networks grow");
            assert!(c.record.winner_queries >= c.record.steps, "{label}");
        }
    }
}

#[test]
fn minefield_episodes_agree_under_eviction() {
    for kind in [None, Some(TdRule::BoundedQLearning), Some(TdRule::Sarsa)] {
        let c = minefield::run::<16>(&spec(kind, Reward::Immediate, 150, 5)).unwrap();
        assert_conforms(&c, &format!("{kind:?} at capacity 16"));
        assert_eq!(c.core_nodes, 16);
    }
}

/// With the overwrite on a perfect state and action match and a reward vigilance of 1 (a node's
/// Q follows its latest TD estimate, `docs/tasks.md`), both implementations overwrite the same
/// nodes at the same steps: whole minefield episodes agree, every divergence a documented
/// near-tie. The nodes that overwriting keeps at the same states tie more often than the
/// default network's (BQ, seed 12, 150 trials: 8 of 2700 actions, all near-ties), so the
/// actions agree at 0.99 here, not 0.999.
#[test]
fn minefield_episodes_agree_with_the_state_and_action_overwrite() {
    let mut s = spec(Some(TdRule::BoundedQLearning), Reward::Delayed, 80, 12);
    s.params.vigilance[2] = 1.0;
    s.params.overwrite_on_perfect_state_action_match = true;
    let c = minefield::run::<256>(&s).unwrap();
    let r = &c.record;
    assert_eq!(r.unexplained, 0, "{:#?}", r.first_unexplained);
    assert_eq!(r.node_count_diff_max, 0);
    assert_eq!(c.core_nodes, c.reference_nodes);
    assert!(c.action_agreement >= 0.99, "{}", c.action_agreement);
    assert!(r.max_q_diff <= Q_TOL && r.max_weight_diff <= Q_TOL, "{r:?}");
    assert_eq!(r.weight_mismatches, 0);
}

/// Near-ties of the minefield are documented, and re-synchronizing after them is what keeps the
/// comparison meaningful. Example (S-FALCON, immediate reward, seed 11, with the core as of this
/// suite's writing): at trial 136, step 21, a state match lands exactly on the vigilance
/// ρ̄₁ = 0.2 (1.2/6 in exact arithmetic); the `f64` reference sees 0.2000000052 ≥ 0.2000000030
/// (ρ̄₁ widened from `f32`) and resonates, the `f32` core rounds ρ̄₁·|x| up and resets the node.
/// Which run shows which near-tie depends on the core's rounding, so the test asserts the rules
/// rather than the instance: every divergence is explained, and without re-synchronization
/// (`strict`) a learning near-tie makes the networks part.
#[test]
fn minefield_near_ties_are_documented() {
    let mut s = spec(Some(TdRule::Sarsa), Reward::Immediate, 300, 11);
    let c = minefield::run::<1024>(&s).unwrap();
    assert_conforms(&c, "S immediate");
    if let Some(d) = &c.record.first_divergence {
        let why = d.near_tie.as_ref().expect("explained");
        assert!(!why.is_empty());
    }
    s.strict = true;
    let strict = minefield::run::<1024>(&s).unwrap().record;
    assert_eq!(strict.node_resyncs, 0);
    if c.record.learn_near_ties > 0 {
        assert!(
            strict.max_weight_diff > Q_TOL || strict.node_count_diff_max > 0,
            "without re-synchronization the networks part"
        );
    }
}

/// The reference network refuses nothing the core accepts on the minefield: a full episode's
/// observations are in range (the reference asserts it).
#[test]
fn reference_networks_take_minefield_inputs() {
    let mut net = RefNetwork::new([18, 5, 2], RefParams::delayed());
    let mut env =
        falcon_tasks::minefield::Minefield::new(falcon_tasks::minefield::Config::PAPER, 4).unwrap();
    let mut obs = env.observation();
    for _ in 0..30 {
        let s = widen(&obs.state);
        let a = obs.valid_actions().next().unwrap();
        net.learn(&s, &widen(&one_hot(5, a)), &[0.5, 0.5], [0.5, 0.5, 0.0]);
        let step = env.step(a).unwrap();
        if step.outcome.is_some() {
            break;
        }
        obs = step.observation;
    }
    assert!(!net.is_empty());
}

/// With the reference code's perfect-state-match overwrite (§4 step 5) both implementations
/// overwrite the node's templates and keep its confidence ("overwrites every weight of J").
#[test]
fn overwrite_keeps_the_confidence_in_both() {
    let mut p = Params::delayed_reward();
    p.overwrite_on_perfect_state_match = true;
    let gamma = [0.5, 0.5, 0.0];
    let mut pair = NetPair::<4, 5, 8>::new(&p, gamma);
    let s = [0.3, 0.7, 0.6, 0.4];
    pair.learn(&s, &one_hot(5, 0), &[0.9, 0.1]);
    for _ in 0..100 {
        pair.end_step();
    }
    // Same state, another action: node 0 wins, matches the state perfectly, fails the action.
    let x = falcon_core::Pattern::<f32, 4, 5>::new(
        &s,
        one_hot(5, 1).as_slice(),
        &[0.9, 0.1],
        falcon_core::InputPolicy::Reject,
    )
    .unwrap();
    let out = pair.core.learn(&x, &gamma);
    let ref_out = pair.reference.learn(
        &widen(&s),
        &widen(&one_hot(5, 1)),
        &[0.9f32, 0.1].map(f64::from),
        gamma.map(f64::from),
    );
    assert!(matches!(
        out,
        falcon_core::LearnOutcome::Overwritten { index: 0 }
    ));
    assert_eq!(SearchEnd::of_core(&out), SearchEnd::of_reference(&ref_out));
    let core = pair.core.categories()[0].confidence();
    let reference = pair.reference.node(0).confidence;
    assert!(
        (f64::from(core) - reference).abs() <= CONFIDENCE_TOL,
        "core {core} (reset to c0), reference {reference} (kept)"
    );
}
