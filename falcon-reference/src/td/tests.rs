//! Tests of the reference TD-FALCON agent.

use super::*;
use crate::policy::tests::Script;
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

fn state(sonar: [f64; 5], bearing: usize) -> Vec<f64> {
    let mut s: Vec<f64> = sonar.to_vec();
    s.extend(sonar.iter().map(|v| 1.0 - v));
    let mut b = vec![0.0; 8];
    b[bearing] = 1.0;
    s.extend(b);
    s
}

#[test]
fn worked_example_of_6_4() {
    // Q = 0.5, r = 0.2, γ = 0.1, M = 0.6: TD = −0.24, threshold 0.38, bounded 0.44.
    for rule in [RefTdRule::Q, RefTdRule::S] {
        let (td, q, c) = td_update(rule, 0.5, 0.2, 0.1, 0.6, 0.5);
        assert!((td + 0.24).abs() < 1e-12);
        assert!((q - 0.38).abs() < 1e-12);
        assert!(!c);
    }
    for rule in [RefTdRule::BQ, RefTdRule::BS] {
        let (_, q, c) = td_update(rule, 0.5, 0.2, 0.1, 0.6, 0.5);
        assert!((q - 0.44).abs() < 1e-12);
        assert!(!c);
    }
}

#[test]
fn worked_example_through_the_agent() {
    // An empty network predicts Q_0 = 0.5; a terminal value of 0.6 plays the role of M.
    for (rule, expected) in [(RefTdRule::Q, 0.38), (RefTdRule::BQ, 0.44)] {
        let params = RefParams {
            discount: 0.1,
            terminal_success_value: 0.6,
            ..RefParams::delayed().with_rule(rule)
        };
        let mut agent = RefTdAgent::new(params, 18, 5);
        let s = state([0.5, 0.5, 0.5, 0.5, 0.5], 0);
        let mut rng = Pcg32::seed_from_u64(1);
        let a = agent.act(&s, 0b11111, &mut rng);
        let info = agent.learn(0.2, RefNext::Success, &mut rng);
        assert_eq!(info.q, 0.5);
        assert_eq!(info.next_value, 0.6);
        assert!((info.q_new - expected).abs() < 1e-12);
        assert_eq!(info.outcome, RefLearnOutcome::Committed(0));
        let node = agent.network().node(0);
        assert_eq!(node.reward, vec![info.q_new, 1.0 - info.q_new]);
        let (q, w) = agent.q_value(&s, a);
        assert_eq!((q, w), (info.q_new, Some(0)));
    }
}

#[test]
fn bounded_rule_clamp_is_counted() {
    // α = 1, γ = 1, r = M = 1, Q = 0 gives 2 without the clamp (§6.4 counterexample).
    let (_, q, c) = td_update(RefTdRule::BQ, 0.0, 1.0, 1.0, 1.0, 1.0);
    assert_eq!((q, c), (1.0, true));
    let (_, q, c) = td_update(RefTdRule::Q, 0.0, 1.0, 1.0, 1.0, 1.0);
    assert_eq!((q, c), (1.0, false));
}

#[test]
fn uncommitted_q_is_q0_and_readouts() {
    let agent = RefTdAgent::new(RefParams::delayed(), 18, 5);
    let s = state([1.0, 0.5, 0.25, 0.5, 1.0], 4);
    let qs = agent.q_values(&s, 0b10101);
    assert_eq!(qs, vec![(0, 0.5, None), (2, 0.5, None), (4, 0.5, None)]);
    // Reward template (min Q, 1 − max Q) = (0.2, 0.4) after Q values 0.2 and 0.6.
    let w = [0.2, 0.4];
    assert_eq!(q_readout(RefQReadout::FirstComponent, 0.5, Some(&w)), 0.2);
    assert!((q_readout(RefQReadout::Centroid, 0.5, Some(&w)) - 0.4).abs() < 1e-15);
    assert!((q_readout(RefQReadout::Ratio, 0.5, Some(&w)) - 0.2 / 0.6).abs() < 1e-15);
    // (1, 1) would read 0.5 under ratio and centroid too; the uncommitted node reads Q_0.
    assert_eq!(q_readout(RefQReadout::Ratio, 0.5, Some(&[1.0, 1.0])), 0.5);
    assert_eq!(
        q_readout(RefQReadout::Centroid, 0.5, Some(&[1.0, 1.0])),
        0.5
    );
    assert_eq!(q_readout(RefQReadout::Ratio, 0.7, None), 0.7);
}

#[test]
fn epsilon_schedule() {
    let mut agent = RefTdAgent::new(RefParams::delayed(), 2, 2);
    assert_eq!(agent.epsilon(), 0.5);
    agent.end_trial();
    assert!((agent.epsilon() - 0.4995).abs() < 1e-12);
    for _ in 1..500 {
        agent.end_trial();
    }
    assert!((agent.epsilon() - 0.25).abs() < 1e-9);
    for _ in 500..989 {
        agent.end_trial();
    }
    // After 989 trials: 0.5 − 989 · 0.0005 = 0.0055, still above the floor.
    assert!((agent.epsilon() - 0.0055).abs() < 1e-9);
    for _ in 989..1000 {
        agent.end_trial();
    }
    assert_eq!(agent.epsilon(), 0.005);
    agent.end_trial();
    assert_eq!(agent.epsilon(), 0.005);
    assert_eq!(agent.trials(), 1001);
}

#[test]
fn act_consumes_the_generator_as_specified() {
    // Empty network: every Q = 0.5, all tie.
    let mut agent = RefTdAgent::new(RefParams::delayed(), 2, 5);
    let s = [0.5, 0.5];
    // u = 0.75 ≥ ε = 0.5: greedy with a 3-way tie, below(3) of 2^31 = 1 → action 2.
    let mut r = Script::new(&[0xC000_0000, 0x8000_0000]);
    assert_eq!(agent.act(&s, 0b10101, &mut r), 2);
    assert_eq!(r.used, 2);
    // u = 0.25 < 0.5: explore, below(3) of 0 → first valid action 0.
    let mut r = Script::new(&[0x4000_0000, 0]);
    assert_eq!(agent.act(&s, 0b10101, &mut r), 0);
    assert_eq!(r.used, 2);
}

#[test]
fn resonance_reinforces_and_steps_decay() {
    let mut agent = RefTdAgent::new(RefParams::delayed().with_rule(RefTdRule::Q), 2, 2);
    let s = [0.5, 0.5];
    let mut rng = Pcg32::seed_from_u64(3);
    let a = agent.act(&s, 0b01, &mut rng);
    assert_eq!(a, 0);
    // Failure: M = 0, Q = 0.5, r = 0: TD = −0.5, Q_new = 0.25.
    let info = agent.learn(0.0, RefNext::Failure, &mut rng);
    assert_eq!(info.q_new, 0.25);
    assert_eq!(info.outcome, RefLearnOutcome::Committed(0));
    assert!((agent.network().node(0).confidence - 0.5 * 0.9995).abs() < 1e-15);
    // Again: Q = 0.25, Q_new = 0.25 − 0.125 = 0.125; reward match 0.125 + 0.75 ≥ 0.5.
    agent.act(&s, 0b01, &mut rng);
    let info = agent.learn(0.0, RefNext::Failure, &mut rng);
    assert_eq!(info.q, 0.25);
    assert_eq!(info.q_new, 0.125);
    assert_eq!(info.outcome, RefLearnOutcome::Resonated(0));
    let c1 = 0.5 * 0.9995;
    let expected = (c1 + 0.5 * (1.0 - c1)) * 0.9995;
    assert!((agent.network().node(0).confidence - expected).abs() < 1e-15);
    assert_eq!(agent.network().step_clock(), 2);
}

#[test]
fn q_learning_uses_max_over_valid_next_actions() {
    let params = RefParams::delayed().with_rule(RefTdRule::Q);
    let mut agent = RefTdAgent::new(params, 2, 2);
    let mut rng = Pcg32::seed_from_u64(5);
    let s1 = [1.0, 0.0];
    let s2 = [0.0, 1.0];
    // Teach Q(s2, 0) = 0.25 (failure from 0.5), leave Q(s2, 1) uncommitted-ish.
    agent.act(&s2, 0b01, &mut rng);
    agent.learn(0.0, RefNext::Failure, &mut rng);
    // Q(s2, 0): node 0 has T = 0.5·1/1.1 + 0.5·1/1.1 = 0.909 and reads 0.25.
    assert_eq!(agent.q_value(&s2, 0), (0.25, Some(0)));
    // Q(s2, 1): node 0 has T = 0.5·1/1.1 = 0.4545 < uncommitted 0.5·1/2.1 + 0.5·1/2.1 =
    // 0.4762, so Q(s2, 1) = Q_0 = 0.5.
    assert_eq!(agent.q_value(&s2, 1), (0.5, None));
    // From s1 (an unseen state), move to s2 where only action 0 is valid: M = 0.25.
    agent.act(&s1, 0b01, &mut rng);
    let info = agent.learn(
        0.0,
        RefNext::Continue {
            state: &s2,
            valid: 0b01,
        },
        &mut rng,
    );
    // Q(s1, 0): node 0 has T = 0.5·0/1.1 + 0.5·1/1.1 = 0.4545 > 0.4762? No: uncommitted
    // has 0.5·1/2.1 + 0.5·1/2.1 = 0.4762, so Q(s1, 0) = Q_0 = 0.5.
    assert_eq!(info.q, 0.5);
    assert_eq!(info.next_value, 0.25);
    // TD = 0 + 0.9·0.25 − 0.5 = −0.275; Q_new = 0.5 − 0.1375 = 0.3625.
    assert!((info.q_new - 0.3625).abs() < 1e-12);
    assert_eq!(info.next_action, None);
    // With the lab code's option the max runs over all actions: M = max(0.25, 0.5) = 0.5.
    let params = RefParams {
        q_max_over_all_actions: true,
        ..params
    };
    let mut agent = RefTdAgent::new(params, 2, 2);
    agent.act(&s2, 0b01, &mut rng);
    agent.learn(0.0, RefNext::Failure, &mut rng);
    agent.act(&s1, 0b01, &mut rng);
    let info = agent.learn(
        0.0,
        RefNext::Continue {
            state: &s2,
            valid: 0b01,
        },
        &mut rng,
    );
    assert_eq!(info.next_value, 0.5);
}

#[test]
fn on_policy_sarsa_executes_the_kept_action() {
    let params = RefParams {
        epsilon: crate::params::RefEpsilonSchedule {
            initial: 1.0,
            decay: 0.0,
            min: 1.0,
        },
        ..RefParams::delayed().with_rule(RefTdRule::S)
    };
    let mut agent = RefTdAgent::new(params, 2, 3);
    let s1 = [1.0, 0.0];
    let s2 = [0.0, 1.0];
    // act: u = 0 < 1 explore, below(3) of 0 → action 0.
    let mut r = Script::new(&[0, 0, 0, 0xFFFF_FFFF]);
    assert_eq!(agent.act(&s1, 0b111, &mut r), 0);
    // learn: a' at s2 by the policy: u = 0, below(3) of 0xFFFF_FFFF → action 2.
    let info = agent.learn(
        0.0,
        RefNext::Continue {
            state: &s2,
            valid: 0b111,
        },
        &mut r,
    );
    assert_eq!(info.next_action, Some(2));
    assert_eq!(agent.pending_next_action(), Some(2));
    assert_eq!(r.used, 4);
    // The next act returns a' = 2 without any draw.
    let mut none = Script::new(&[]);
    assert_eq!(agent.act(&s2, 0b111, &mut none), 2);
    assert_eq!(none.used, 0);
    // If a' is invalid at the next act, the policy selects afresh.
    let mut r = Script::new(&[0, 0xFFFF_FFFF]);
    agent.learn(
        0.0,
        RefNext::Continue {
            state: &s1,
            valid: 0b111,
        },
        &mut r,
    );
    assert_eq!(agent.pending_next_action(), Some(2));
    let mut r2 = Script::new(&[0, 0]);
    assert_eq!(agent.act(&s1, 0b011, &mut r2), 0);
    assert_eq!(r2.used, 2);
    // Independent mode never keeps a'.
    let params = RefParams {
        sarsa_mode: RefSarsaMode::Independent,
        ..params
    };
    let mut agent = RefTdAgent::new(params, 2, 3);
    let mut r = Script::new(&[0, 0, 0, 0]);
    agent.act(&s1, 0b111, &mut r);
    let info = agent.learn(
        0.0,
        RefNext::Continue {
            state: &s2,
            valid: 0b111,
        },
        &mut r,
    );
    assert_eq!(info.next_action, Some(0));
    assert_eq!(agent.pending_next_action(), None);
}

#[test]
fn truncation_bootstraps_without_keeping_a_prime() {
    let mut agent = RefTdAgent::new(RefParams::delayed().with_rule(RefTdRule::BS), 2, 2);
    let mut rng = Pcg32::seed_from_u64(9);
    agent.act(&[1.0, 0.0], 0b11, &mut rng);
    let info = agent.learn(
        0.0,
        RefNext::Truncated {
            state: &[0.0, 1.0],
            valid: 0b11,
        },
        &mut rng,
    );
    // Empty network before learning: Q = M = 0.5. TD = 0.9·0.5 − 0.5 = −0.05;
    // bounded: 0.5 − 0.5·0.05·0.5 = 0.4875.
    assert_eq!(info.next_value, 0.5);
    assert!((info.q_new - 0.4875).abs() < 1e-12);
    assert!(info.next_action.is_some());
    assert_eq!(agent.pending_next_action(), None);
}

#[test]
fn shortcut_options() {
    let params = RefParams {
        immediate_reward_as_q: true,
        direct_access_terminal_q: true,
        ..RefParams::immediate()
    };
    let mut agent = RefTdAgent::new(params, 2, 2);
    let mut rng = Pcg32::seed_from_u64(2);
    agent.act(&[1.0, 0.0], 0b11, &mut rng);
    let info = agent.learn(
        0.3,
        RefNext::Continue {
            state: &[0.0, 1.0],
            valid: 0b11,
        },
        &mut rng,
    );
    assert_eq!(info.q_new, 0.3);
    agent.act(&[1.0, 0.0], 0b11, &mut rng);
    let info = agent.learn(0.3, RefNext::Success, &mut rng);
    assert_eq!(info.q_new, 1.0);
}

#[test]
fn td_penalty_option() {
    let params = RefParams {
        td_penalize_threshold: Some(0.1),
        ..RefParams::delayed().with_rule(RefTdRule::Q)
    };
    let mut agent = RefTdAgent::new(params, 2, 1);
    let mut rng = Pcg32::seed_from_u64(2);
    let s = [1.0, 0.0];
    agent.act(&s, 0b1, &mut rng);
    let info = agent.learn(0.0, RefNext::Failure, &mut rng); // uncommitted winner
    assert_eq!(info.penalized, None);
    agent.act(&s, 0b1, &mut rng);
    // Q = 0.25, TD = −0.25, |TD| > 0.1: node 0 penalized, then it resonates and is
    // reinforced: ((0.5·0.9995)·0.8 + 0.5·(1 − 0.5·0.9995·0.8))·0.9995.
    let info = agent.learn(0.0, RefNext::Failure, &mut rng);
    assert_eq!(info.penalized, Some(0));
    assert_eq!(info.outcome, RefLearnOutcome::Resonated(0));
    let c = 0.5 * 0.9995 * 0.8;
    let expected = (c + 0.5 * (1.0 - c)) * 0.9995;
    assert!((agent.network().node(0).confidence - expected).abs() < 1e-15);
}

/// A corridor of 6 cells; start in the middle cells, target at cell 5 (success), mine at
/// cell 0 (failure); actions 0 = left, 1 = right; 10 moves at most; delayed reward.
fn corridor_run(seed: u64, rule: RefTdRule, trials: usize) -> (RefTdAgent, Vec<usize>) {
    let mut rng = Pcg32::seed_from_u64(seed);
    let params = RefParams::delayed().with_rule(rule);
    let mut agent = RefTdAgent::new(params, 12, 2);
    // Complement-coded one-hot position: (e_p, 1 − e_p).
    let code = |p: usize| -> Vec<f64> {
        let mut v = vec![0.0; 12];
        for i in 0..6 {
            v[i] = if i == p { 1.0 } else { 0.0 };
            v[6 + i] = 1.0 - v[i];
        }
        v
    };
    let mut actions = Vec::new();
    for _ in 0..trials {
        let mut p = 1 + crate::policy::below(&mut rng, 4);
        for step in 1..=10 {
            let a = agent.act(&code(p), 0b11, &mut rng);
            actions.push(a);
            p = if a == 0 { p - 1 } else { p + 1 };
            let next_state = code(p);
            let (r, next) = match p {
                5 => (1.0, RefNext::Success),
                0 => (0.0, RefNext::Failure),
                _ if step == 10 => (
                    0.0,
                    RefNext::Truncated {
                        state: &next_state,
                        valid: 0b11,
                    },
                ),
                _ => (
                    0.0,
                    RefNext::Continue {
                        state: &next_state,
                        valid: 0b11,
                    },
                ),
            };
            let done = !matches!(next, RefNext::Continue { .. });
            agent.learn(r, next, &mut rng);
            if done {
                break;
            }
        }
        agent.end_trial();
    }
    (agent, actions)
}

#[test]
fn determinism_with_a_seed() {
    for rule in [RefTdRule::Q, RefTdRule::BQ, RefTdRule::S, RefTdRule::BS] {
        let (a1, acts1) = corridor_run(42, rule, 200);
        let (a2, acts2) = corridor_run(42, rule, 200);
        assert_eq!(acts1, acts2);
        assert_eq!(a1.network().nodes(), a2.network().nodes());
        let (_, acts3) = corridor_run(43, rule, 200);
        assert_ne!(acts1, acts3);
    }
}

#[test]
fn pruning_runs_every_k_trials() {
    let mut params = RefParams::delayed();
    params.confidence.prune_every_trials = Some(2);
    params.confidence.prune_threshold = 0.6;
    let mut agent = RefTdAgent::new(params, 2, 1);
    let mut rng = Pcg32::seed_from_u64(4);
    agent.act(&[1.0, 0.0], 0b1, &mut rng);
    agent.learn(0.0, RefNext::Failure, &mut rng);
    // c = 0.5 · 0.9995 < 0.6, but pruning is due only after the second trial.
    agent.end_trial();
    assert_eq!(agent.network().len(), 1);
    agent.end_trial();
    assert_eq!(agent.network().len(), 0);
    assert_eq!(agent.network().prunes(), 1);
}
