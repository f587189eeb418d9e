//! The `learn_sequence` drivers: an arbitrary sequence of calls on a TD-FALCON agent, an
//! R-FALCON agent or a bare network, with the invariants checked after every call.
//!
//! After every call: the structural invariants of [`crate::invariants`], Q values (of the
//! report and of a probe query) in `[0, 1]`, ε in `[0, 1]`. The error of every call is
//! predicted independently from the generated input (length first, then the first bad value,
//! then the action set; `NoPendingAction` from the tracked protocol state), and a call that
//! returns an error must have left the agent unchanged: the same `Debug` rendering (every
//! private field, the pending step and the overlap cache included) and the same snapshot bytes.

use arbitrary::Arbitrary;
use falcon_core::Snapshot;
use falcon_core::{
    ActionSet, Channel, Config, Error, Falcon, InputError, InputPolicy, LearnOutcome, Next,
    Pattern, RFalcon, Scalar, SnapshotError, TdFalcon,
};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::inputs::{Mask, Reward, Vector, expected_error, set_ok};
use crate::invariants::{check_network, check_outcome, check_unit};

/// The state width of the fuzzed agents.
pub const STATE: usize = 4;
/// Their number of actions.
pub const ACTION: usize = 3;

/// What follows a TD step.
#[derive(Debug, Clone, Arbitrary)]
pub enum NextOp {
    /// The trial goes on.
    Continue(Vector<STATE>, Mask<ACTION>),
    /// It was cut off.
    Truncated(Vector<STATE>, Mask<ACTION>),
    /// The target.
    Success,
    /// A mine.
    Failure,
}

/// A call on a TD-FALCON agent.
#[derive(Debug, Clone, Arbitrary)]
pub enum TdOp {
    /// `q_values`.
    Observe(Vector<STATE>, Mask<ACTION>),
    /// `act`.
    Act(Vector<STATE>, Mask<ACTION>),
    /// `act_greedy`.
    ActGreedy(Vector<STATE>, Mask<ACTION>),
    /// `learn`.
    Learn(Reward, NextOp),
    /// `act` then `learn`: the usual step, twice as likely.
    Step(Vector<STATE>, Mask<ACTION>, Reward, NextOp),
    /// `end_trial`.
    EndTrial,
    /// Save, load, and go on with the loaded agent (a power cycle).
    SaveLoad,
}

/// A call on an R-FALCON agent.
#[derive(Debug, Clone, Arbitrary)]
pub enum ReactiveOp {
    /// `begin_trial`.
    BeginTrial(Reward),
    /// `act`.
    Act(Vector<STATE>, Mask<ACTION>),
    /// `learn`.
    Learn(Reward, bool),
    /// `act` then `learn`.
    Step(Vector<STATE>, Mask<ACTION>, Reward, bool),
    /// Save, load, go on.
    SaveLoad,
}

/// A call on a bare network.
#[derive(Debug, Clone, Arbitrary)]
pub enum NetOp {
    /// `Pattern::new` then `predict`.
    Predict(Vector<STATE>, Vector<ACTION>, Vector<2>),
    /// `predict_actions`.
    PredictActions(Vector<STATE>, Mask<ACTION>),
    /// `Pattern::new` then `learn`.
    Learn(Vector<STATE>, Vector<ACTION>, Vector<2>),
    /// `end_step`.
    EndStep,
    /// `reinforce`.
    Reinforce(u8),
    /// `penalize`.
    Penalize(u8),
    /// `prune`.
    Prune,
    /// Save, load, go on.
    SaveLoad,
}

/// Snapshot bytes of an object, or the error that `save` returned.
pub type SnapshotBytes = Result<Vec<u8>, SnapshotError>;

/// `save` must succeed, except that a fixed-point object whose parameters round to invalid
/// values refuses (documented: [`SnapshotError::InvalidParams`]; such an object can be built
/// from a `Config` valid in `f32`, but not loaded).
#[track_caller]
pub fn check_save<S: Scalar>(result: &SnapshotBytes) {
    match result {
        Ok(_) => {}
        Err(SnapshotError::InvalidParams(_)) if S::NAME != "f32" => {}
        Err(e) => panic!("save failed: {e:?}"),
    }
}

fn save_td<S: Scalar, const CAP: usize>(a: &TdFalcon<S, STATE, ACTION, CAP>) -> SnapshotBytes {
    let mut buf = vec![0u8; TdFalcon::<S, STATE, ACTION, CAP>::MAX_SNAPSHOT_LEN];
    let n = a.save(&mut buf)?.len();
    assert_eq!(n, a.snapshot_len());
    buf.truncate(n);
    Ok(buf)
}

fn save_reactive<S: Scalar, const CAP: usize>(a: &RFalcon<S, STATE, ACTION, CAP>) -> SnapshotBytes {
    let mut buf = vec![0u8; RFalcon::<S, STATE, ACTION, CAP>::MAX_SNAPSHOT_LEN];
    let n = a.save(&mut buf)?.len();
    buf.truncate(n);
    Ok(buf)
}

fn save_net<S: Scalar, const CAP: usize>(n: &Falcon<S, STATE, ACTION, CAP>) -> SnapshotBytes {
    let mut buf = vec![0u8; Falcon::<S, STATE, ACTION, CAP>::MAX_SNAPSHOT_LEN];
    let len = n.save(&mut buf)?.len();
    buf.truncate(len);
    Ok(buf)
}

/// Checks that a rejected call changed nothing: `Debug` renderings and snapshot bytes.
#[track_caller]
fn unchanged<T: std::fmt::Debug>(
    before: &T,
    after: &T,
    save: impl Fn(&T) -> SnapshotBytes,
    err: &Error,
) {
    let (b, a) = (format!("{before:?}"), format!("{after:?}"));
    assert!(
        b == a,
        "a call that returned {err:?} changed the agent:\n{b}\n{a}"
    );
    assert_eq!(
        save(before),
        save(after),
        "snapshot bytes changed by {err:?}"
    );
}

/// The error `act` (or `q_values`) must return.
fn act_error(state: &[f32], valid: ActionSet, policy: InputPolicy) -> Option<Error> {
    expected_error(state, STATE, Channel::State, policy)
        .or_else(|| (!set_ok::<ACTION>(valid)).then_some(InputError::InvalidActionSet))
        .map(Error::Input)
}

fn reward_error(r: f32, policy: InputPolicy) -> Option<InputError> {
    expected_error(&[r], 1, Channel::Reward, policy)
}

/// Runs `ops` on a TD-FALCON agent.
pub fn run_td<S: Scalar, const CAP: usize>(config: &Config, seed: u64, ops: &[TdOp]) {
    let policy = config.params().input_policy;
    let mut agent = TdFalcon::<S, STATE, ACTION, CAP>::new(config);
    let mut rng = Pcg32::seed_from_u64(seed);
    let mut pending = false;
    let mut probe: Option<Vec<f32>> = None;
    for op in ops {
        let steps = agent.stats().steps;
        match op {
            TdOp::Observe(state, valid) => {
                let s = state.slice();
                let expected = act_error(&s, valid.0, policy);
                match agent.q_values(s.as_slice(), valid.0) {
                    Ok(q) => {
                        assert_eq!(expected, None);
                        for (a, q) in q.iter().enumerate() {
                            assert_eq!(q.is_some(), valid.0.contains(a));
                            if let Some(q) = q {
                                check_unit("Q", *q);
                            }
                        }
                    }
                    Err(e) => assert_eq!(Some(e), expected),
                }
            }
            TdOp::Act(state, valid) => {
                if let Some(s) = act_td(&mut agent, &mut rng, &mut pending, state, valid, policy) {
                    probe = Some(s);
                }
            }
            TdOp::ActGreedy(state, valid) => {
                let s = state.slice();
                let expected = act_error(&s, valid.0, policy);
                match agent.act_greedy(s.as_slice(), valid.0, &mut rng) {
                    Ok(a) => {
                        assert_eq!(expected, None);
                        assert!(valid.0.contains(a));
                    }
                    Err(e) => assert_eq!(Some(e), expected),
                }
            }
            TdOp::Learn(reward, next) => {
                learn_td(&mut agent, &mut rng, &mut pending, reward.0, next, policy);
            }
            TdOp::Step(state, valid, reward, next) => {
                if let Some(s) = act_td(&mut agent, &mut rng, &mut pending, state, valid, policy) {
                    probe = Some(s);
                    learn_td(&mut agent, &mut rng, &mut pending, reward.0, next, policy);
                }
            }
            TdOp::EndTrial => {
                agent.end_trial();
                pending = false;
                assert_eq!(agent.next_action(), None);
            }
            TdOp::SaveLoad => {
                let bytes = save_td(&agent);
                check_save::<S>(&bytes);
                if let Ok(bytes) = bytes {
                    let loaded = TdFalcon::<S, STATE, ACTION, CAP>::load(&bytes)
                        .unwrap_or_else(|e| panic!("a saved agent does not load: {e:?}"));
                    assert_eq!(save_td(&loaded).as_ref(), Ok(&bytes), "save-load-save");
                    if let Some(s) = &probe {
                        assert_eq!(
                            loaded.q_values(s.as_slice(), ActionSet::all(ACTION)),
                            agent.q_values(s.as_slice(), ActionSet::all(ACTION)),
                            "a loaded agent predicts differently"
                        );
                    }
                    assert_eq!(loaded.network().categories(), agent.network().categories());
                    agent = loaded;
                    pending = false;
                }
            }
        }
        check_network(agent.network());
        check_unit("epsilon", agent.epsilon());
        assert!(agent.stats().steps >= steps);
        if let Some(s) = &probe {
            for q in agent
                .q_values(s.as_slice(), ActionSet::all(ACTION))
                .unwrap()
                .iter()
                .flatten()
            {
                check_unit("Q", *q);
            }
        }
    }
}

/// `act`; returns the state on success.
fn act_td<S: Scalar, const CAP: usize>(
    agent: &mut TdFalcon<S, STATE, ACTION, CAP>,
    rng: &mut Pcg32,
    pending: &mut bool,
    state: &Vector<STATE>,
    valid: &Mask<ACTION>,
    policy: InputPolicy,
) -> Option<Vec<f32>> {
    let before = agent.clone();
    let s = state.slice();
    let expected = act_error(&s, valid.0, policy);
    match agent.act(s.as_slice(), valid.0, rng) {
        Ok(a) => {
            assert_eq!(expected, None, "act accepted a bad input");
            assert!(valid.0.contains(a), "act chose {a}, not in {:?}", valid.0);
            *pending = true;
            Some(s)
        }
        Err(e) => {
            assert_eq!(Some(e), expected);
            unchanged(&before, agent, save_td, &e);
            None
        }
    }
}

fn learn_td<S: Scalar, const CAP: usize>(
    agent: &mut TdFalcon<S, STATE, ACTION, CAP>,
    rng: &mut Pcg32,
    pending: &mut bool,
    reward: f32,
    next: &NextOp,
    policy: InputPolicy,
) {
    let before = agent.clone();
    let slice;
    let (next, expected_next) = match next {
        NextOp::Success => (Next::Success, None),
        NextOp::Failure => (Next::Failure, None),
        NextOp::Continue(state, valid) | NextOp::Truncated(state, valid) => {
            slice = state.slice();
            let e = act_error(&slice, valid.0, policy);
            let next = if matches!(next, NextOp::Continue(..)) {
                Next::Continue {
                    state: &slice,
                    valid: valid.0,
                }
            } else {
                Next::Truncated {
                    state: &slice,
                    valid: valid.0,
                }
            };
            (next, e)
        }
    };
    let expected = if *pending {
        reward_error(reward, policy)
            .map(Error::Input)
            .or(expected_next)
    } else {
        Some(Error::NoPendingAction)
    };
    let len = agent.network().len();
    match agent.learn(reward, next, rng) {
        Ok(report) => {
            assert_eq!(expected, None, "learn accepted a bad input");
            *pending = false;
            check_unit("Q", report.q);
            check_unit("Q_new", report.q_new);
            assert!(
                (-1.0..=2.0).contains(&report.td_error),
                "TD error {}",
                report.td_error
            );
            assert!(report.action < ACTION);
            check_outcome(&report.outcome, len, agent.network().len(), CAP);
            assert_eq!(agent.stats().steps, before.stats().steps.saturating_add(1));
            assert_eq!(
                agent.network().clock(),
                before.network().clock().wrapping_add(1)
            );
        }
        Err(e) => {
            assert_eq!(Some(e), expected);
            unchanged(&before, agent, save_td, &e);
        }
    }
}

/// Runs `ops` on an R-FALCON agent.
pub fn run_reactive<S: Scalar, const CAP: usize>(config: &Config, seed: u64, ops: &[ReactiveOp]) {
    let policy = config.params().input_policy;
    let mut agent = RFalcon::<S, STATE, ACTION, CAP>::new(config);
    let mut rng = Pcg32::seed_from_u64(seed);
    let mut pending = false;
    let act = |agent: &mut RFalcon<S, STATE, ACTION, CAP>,
               rng: &mut Pcg32,
               pending: &mut bool,
               state: &Vector<STATE>,
               valid: &Mask<ACTION>|
     -> bool {
        let before = agent.clone();
        let s = state.slice();
        let expected = act_error(&s, valid.0, policy);
        match agent.act(s.as_slice(), valid.0, rng) {
            Ok(a) => {
                assert_eq!(expected, None, "act accepted a bad input");
                assert!(valid.0.contains(a));
                *pending = true;
                true
            }
            Err(e) => {
                assert_eq!(Some(e), expected);
                unchanged(&before, agent, save_reactive, &e);
                false
            }
        }
    };
    let learn = |agent: &mut RFalcon<S, STATE, ACTION, CAP>,
                 pending: &mut bool,
                 reward: f32,
                 terminal: bool| {
        let before = agent.clone();
        let expected = if *pending {
            reward_error(reward, policy).map(Error::Input)
        } else {
            Some(Error::NoPendingAction)
        };
        let len = agent.network().len();
        match agent.learn(reward, terminal) {
            Ok(report) => {
                assert_eq!(expected, None, "learn accepted a bad input");
                *pending = false;
                if let Some(o) = report.outcome {
                    check_outcome(&o, len, agent.network().len(), CAP);
                }
                check_unit("previous reward", agent.previous_reward());
            }
            Err(e) => {
                assert_eq!(Some(e), expected);
                unchanged(&before, agent, save_reactive, &e);
            }
        }
    };
    for op in ops {
        match op {
            ReactiveOp::BeginTrial(r) => {
                let before = agent.clone();
                let expected = reward_error(r.0, policy).map(Error::Input);
                match agent.begin_trial(r.0) {
                    Ok(()) => {
                        assert_eq!(expected, None);
                        pending = false;
                    }
                    Err(e) => {
                        assert_eq!(Some(e), expected);
                        unchanged(&before, &agent, save_reactive, &e);
                    }
                }
            }
            ReactiveOp::Act(state, valid) => {
                act(&mut agent, &mut rng, &mut pending, state, valid);
            }
            ReactiveOp::Learn(r, terminal) => learn(&mut agent, &mut pending, r.0, *terminal),
            ReactiveOp::Step(state, valid, r, terminal) => {
                if act(&mut agent, &mut rng, &mut pending, state, valid) {
                    learn(&mut agent, &mut pending, r.0, *terminal);
                }
            }
            ReactiveOp::SaveLoad => {
                let bytes = save_reactive(&agent);
                check_save::<S>(&bytes);
                if let Ok(bytes) = bytes {
                    let loaded = RFalcon::<S, STATE, ACTION, CAP>::load(&bytes)
                        .unwrap_or_else(|e| panic!("a saved agent does not load: {e:?}"));
                    assert_eq!(save_reactive(&loaded).as_ref(), Ok(&bytes));
                    assert_eq!(loaded.network().categories(), agent.network().categories());
                    assert_eq!(loaded.previous_reward(), agent.previous_reward());
                    agent = loaded;
                    pending = false;
                }
            }
        }
        check_network(agent.network());
        check_unit("previous reward", agent.previous_reward());
    }
}

/// Runs `ops` on a bare network.
pub fn run_network<S: Scalar, const CAP: usize>(config: &Config, ops: &[NetOp]) {
    let policy = config.params().input_policy;
    let mut net = Falcon::<S, STATE, ACTION, CAP>::new(config);
    let gamma = net.contribution();
    let pattern = |s: &Vector<STATE>, a: &Vector<ACTION>, r: &Vector<2>| {
        let (s, a, r) = (s.slice(), a.slice(), r.slice());
        let expected = expected_error(&s, STATE, Channel::State, policy)
            .or_else(|| expected_error(&a, ACTION, Channel::Action, policy))
            .or_else(|| expected_error(&r, 2, Channel::Reward, policy));
        let p = Pattern::<S, STATE, ACTION>::new(s.as_slice(), a.as_slice(), r.as_slice(), policy);
        assert_eq!(p.as_ref().err(), expected.as_ref());
        p.ok()
    };
    for op in ops {
        let len = net.len();
        match op {
            NetOp::Predict(s, a, r) => {
                if let Some(p) = pattern(s, a, r) {
                    let c = net.predict(&p, &gamma);
                    if let falcon_core::Winner::Committed(j) = c.winner {
                        assert!(j < len);
                    }
                }
            }
            NetOp::PredictActions(s, valid) => {
                let s = s.slice();
                if let Ok(p) = Pattern::<S, STATE, ACTION>::new(
                    s.as_slice(),
                    &[0.0; ACTION],
                    &[0.0; 2],
                    policy,
                ) {
                    let out = net.predict_actions(p.state(), valid.0, &gamma);
                    for (a, c) in out.iter().enumerate() {
                        assert_eq!(c.is_some(), valid.0.contains(a));
                    }
                }
            }
            NetOp::Learn(s, a, r) => {
                if let Some(p) = pattern(s, a, r) {
                    let out = net.learn(&p, &gamma);
                    check_outcome(&out, len, net.len(), CAP);
                    // A node that holds the pattern matches it perfectly on every channel
                    // (|x ∧ w| = |x|, exactly), so the same pattern again resonates: whatever
                    // the search visits first, that node passes every vigilance ≤ 1.
                    if let LearnOutcome::Committed { .. } = out {
                        let mut again = net.clone();
                        let out = again.learn(&p, &gamma);
                        assert!(
                            matches!(
                                out,
                                LearnOutcome::Resonated { .. } | LearnOutcome::Overwritten { .. }
                            ),
                            "a just-committed pattern presented again gave {out:?}: {p:?}"
                        );
                    }
                }
            }
            NetOp::EndStep => net.end_step(),
            NetOp::Reinforce(j) => net.reinforce(usize::from(*j) % (CAP + 1)),
            NetOp::Penalize(j) => net.penalize(usize::from(*j) % (CAP + 1)),
            NetOp::Prune => {
                let removed = net.prune();
                assert_eq!(net.len() + removed, len);
            }
            NetOp::SaveLoad => {
                let bytes = save_net(&net);
                check_save::<S>(&bytes);
                if let Ok(bytes) = bytes {
                    let loaded = Falcon::<S, STATE, ACTION, CAP>::load(&bytes)
                        .unwrap_or_else(|e| panic!("a saved network does not load: {e:?}"));
                    assert_eq!(save_net(&loaded).as_ref(), Ok(&bytes));
                    assert_eq!(loaded.categories(), net.categories());
                    net = loaded;
                }
            }
        }
        check_network(&net);
    }
}
