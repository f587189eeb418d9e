//! The bad-input contract: every class of bad input (NaN, ±inf, below 0, above 1, wrong length,
//! an invalid action set, an out-of-range reward, bad parameters) gets a typed error, and the
//! call that returned it left the agent exactly as it was: the same snapshot bytes and the same
//! `Debug` rendering (which also shows the pending step and the cached overlaps), and the agent
//! carries on as if the call had not happened. For both scalars and both agents.
//!
//! Also the regressions found by the fuzz targets (`fuzz/`).

use falcon_core::Snapshot;
use falcon_core::{
    ActionSet, Channel, Error, Exploration, Falcon, InputError, InputPolicy, Next, ParamError,
    Params, Pattern, RFalcon, Scalar, TdFalcon, TdRule,
};
use fixed::types::I16F16;
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

const STATE: usize = 4;
const ACTION: usize = 3;
const CAP: usize = 4;

type Td<S> = TdFalcon<S, STATE, ACTION, CAP>;
type Reactive<S> = RFalcon<S, STATE, ACTION, CAP>;

const S1: [f32; STATE] = [0.2, 0.8, 1.0, 0.0];
const S2: [f32; STATE] = [0.9, 0.1, 0.0, 1.0];

/// A bad value and the error it must give at index 1 of a channel.
fn bad_values(channel: Channel, policy: InputPolicy) -> Vec<(f32, Option<InputError>)> {
    let non_finite = Some(InputError::NonFinite { channel, index: 1 });
    let out = match policy {
        InputPolicy::Reject => Some(InputError::OutOfRange { channel, index: 1 }),
        InputPolicy::Clamp => None,
        other => unreachable!("a policy this test does not know: {other:?}"),
    };
    vec![
        (f32::NAN, non_finite),
        (-f32::NAN, non_finite),
        (f32::INFINITY, non_finite),
        (f32::NEG_INFINITY, non_finite),
        (-1e-30, out),
        (-0.5, out),
        (f32::MIN, out),
        (1.0 + f32::EPSILON, out),
        (2.0, out),
        (f32::MAX, out),
    ]
}

/// A state with `v` at index 1.
fn state_with(v: f32) -> [f32; STATE] {
    let mut s = S1;
    s[1] = v;
    s
}

fn wrong_lengths() -> Vec<Vec<f32>> {
    vec![
        vec![],
        S1[..3].to_vec(),
        [&S1[..], &[0.5]].concat(),
        vec![0.5; 64],
    ]
}

fn length_error(found: usize) -> InputError {
    InputError::WrongLength {
        channel: Channel::State,
        expected: STATE,
        found,
    }
}

fn bad_sets() -> Vec<ActionSet> {
    vec![
        ActionSet::from_mask(0),
        ActionSet::from_mask(1 << ACTION),
        ActionSet::from_mask(0b1 | 1 << 31),
        ActionSet::from_mask(u32::MAX),
    ]
}

/// The snapshot bytes and the `Debug` rendering of an agent: everything it holds.
fn td_fingerprint<S: Scalar>(agent: &Td<S>) -> (Vec<u8>, String) {
    let mut buf = vec![0u8; Td::<S>::MAX_SNAPSHOT_LEN];
    let bytes = agent.save(&mut buf).expect("save").to_vec();
    (bytes, format!("{agent:?}"))
}

fn reactive_fingerprint<S: Scalar>(agent: &Reactive<S>) -> (Vec<u8>, String) {
    let mut buf = vec![0u8; Reactive::<S>::MAX_SNAPSHOT_LEN];
    let bytes = agent.save(&mut buf).expect("save").to_vec();
    (bytes, format!("{agent:?}"))
}

/// A TD agent that has learned a few steps and has `act` pending.
fn trained_td<S: Scalar>(policy: InputPolicy, rule: TdRule) -> (Td<S>, Pcg32) {
    let mut p = Params::delayed_reward();
    p.input_policy = policy;
    p.td.rule = rule;
    let mut agent = Td::<S>::new(&p.check().unwrap());
    let mut rng = Pcg32::seed_from_u64(4);
    for i in 0..12 {
        let (s, s2) = if i % 2 == 0 { (S1, S2) } else { (S2, S1) };
        agent.act(&s, ActionSet::all(ACTION), &mut rng).unwrap();
        let next = if i % 3 == 2 {
            Next::Failure
        } else {
            Next::Continue {
                state: &s2,
                valid: ActionSet::all(ACTION),
            }
        };
        agent.learn(0.25, next, &mut rng).unwrap();
    }
    assert!(agent.network().len() > 1);
    agent.act(&S1, ActionSet::all(ACTION), &mut rng).unwrap();
    (agent, rng)
}

/// Checks a rejected TD call: the expected error, and nothing changed.
#[track_caller]
fn td_rejects<S: Scalar>(
    agent: &mut Td<S>,
    expected: Error,
    call: impl FnOnce(&mut Td<S>) -> Result<(), Error>,
) {
    let before = td_fingerprint(agent);
    assert_eq!(call(agent), Err(expected));
    assert_eq!(
        td_fingerprint(agent),
        before,
        "{expected:?} changed the agent"
    );
}

fn td_contract<S: Scalar>(policy: InputPolicy, rule: TdRule) {
    let (mut agent, mut rng) = trained_td::<S>(policy, rule);
    let all = ActionSet::all(ACTION);
    let twin = agent.clone();
    let mut twin_rng = rng.clone();

    // Bad state values, in act, act_greedy, q_values and as the next state of learn.
    for (v, expected) in bad_values(Channel::State, policy) {
        let s = state_with(v);
        let Some(e) = expected else {
            // Clamped: accepted by the pure queries.
            assert!(agent.q_values(&s, all).is_ok());
            continue;
        };
        let e = Error::Input(e);
        td_rejects(&mut agent, e, |a| a.act(&s, all, &mut rng).map(|_| ()));
        td_rejects(&mut agent, e, |a| {
            a.act_greedy(&s, all, &mut rng).map(|_| ())
        });
        td_rejects(&mut agent, e, |a| a.q_values(&s, all).map(|_| ()));
        let next = Next::Continue {
            state: &s,
            valid: all,
        };
        td_rejects(&mut agent, e, |a| a.learn(0.5, next, &mut rng).map(|_| ()));
        let next = Next::Truncated {
            state: &s,
            valid: all,
        };
        td_rejects(&mut agent, e, |a| a.learn(0.5, next, &mut rng).map(|_| ()));
    }
    // Wrong lengths.
    for s in wrong_lengths() {
        let e = Error::Input(length_error(s.len()));
        td_rejects(&mut agent, e, |a| {
            a.act(s.as_slice(), all, &mut rng).map(|_| ())
        });
        td_rejects(&mut agent, e, |a| a.q_values(s.as_slice(), all).map(|_| ()));
        let next = Next::Continue {
            state: &s,
            valid: all,
        };
        td_rejects(&mut agent, e, |a| a.learn(0.5, next, &mut rng).map(|_| ()));
    }
    // Invalid action sets, now and at the next state.
    for valid in bad_sets() {
        let e = Error::Input(InputError::InvalidActionSet);
        td_rejects(&mut agent, e, |a| a.act(&S1, valid, &mut rng).map(|_| ()));
        td_rejects(&mut agent, e, |a| {
            a.act_greedy(&S1, valid, &mut rng).map(|_| ())
        });
        td_rejects(&mut agent, e, |a| a.q_values(&S1, valid).map(|_| ()));
        let next = Next::Continue { state: &S2, valid };
        td_rejects(&mut agent, e, |a| a.learn(0.5, next, &mut rng).map(|_| ()));
    }
    // Out-of-range rewards (the reward is checked before the next state).
    for (r, expected) in bad_values(Channel::Reward, policy) {
        let Some(InputError::NonFinite { .. } | InputError::OutOfRange { .. }) = expected else {
            continue;
        };
        let e = Error::Input(match expected {
            Some(InputError::NonFinite { channel, .. }) => {
                InputError::NonFinite { channel, index: 0 }
            }
            _ => InputError::OutOfRange {
                channel: Channel::Reward,
                index: 0,
            },
        });
        td_rejects(&mut agent, e, |a| {
            a.learn(r, Next::Success, &mut rng).map(|_| ())
        });
        let bad_next = Next::Continue {
            state: &[f32::NAN; STATE],
            valid: all,
        };
        td_rejects(&mut agent, e, |a| {
            a.learn(r, bad_next, &mut rng).map(|_| ())
        });
    }
    // None of it happened: the agent and a twin that never saw the bad calls go on alike (the
    // rejected calls drew no random numbers either).
    assert_eq!(rng, twin_rng, "a rejected call drew random numbers");
    let mut twin = twin;
    for (a, r) in [(&mut agent, &mut rng), (&mut twin, &mut twin_rng)] {
        let next = Next::Continue {
            state: &S2,
            valid: all,
        };
        a.learn(0.75, next, r).expect("the pending step survived");
        a.act(&S2, all, r).unwrap();
        a.learn(1.0, Next::Success, r).unwrap();
        a.end_trial();
    }
    assert_eq!(td_fingerprint(&agent), td_fingerprint(&twin));

    // Without a pending action.
    let e = Error::NoPendingAction;
    td_rejects(&mut agent, e, |a| {
        a.learn(0.5, Next::Success, &mut rng).map(|_| ())
    });
    td_rejects(&mut agent, e, |a| {
        a.learn(f32::NAN, Next::Success, &mut rng).map(|_| ())
    });
}

#[test]
fn td_falcon_rejects_bad_inputs_and_changes_nothing() {
    for policy in [InputPolicy::Reject, InputPolicy::Clamp] {
        for rule in [TdRule::BoundedQLearning, TdRule::Sarsa] {
            td_contract::<f32>(policy, rule);
            td_contract::<I16F16>(policy, rule);
        }
    }
}

#[test]
fn clamped_inputs_are_used_clamped() {
    let mut p = Params::delayed_reward();
    p.input_policy = InputPolicy::Clamp;
    p.exploration = Exploration::Greedy;
    let config = p.check().unwrap();
    let agent = Td::<f32>::new(&config);
    let wild = [-3.0, 0.8, 7.0, 0.0];
    let clamped = [0.0, 0.8, 1.0, 0.0];
    assert_eq!(
        agent.q_values(&wild, ActionSet::all(ACTION)),
        agent.q_values(&clamped, ActionSet::all(ACTION))
    );
    let mut a = Td::<f32>::new(&config);
    let mut b = Td::<f32>::new(&config);
    let (mut ra, mut rb) = (Pcg32::seed_from_u64(1), Pcg32::seed_from_u64(1));
    a.act(&wild, ActionSet::all(ACTION), &mut ra).unwrap();
    b.act(&clamped, ActionSet::all(ACTION), &mut rb).unwrap();
    a.learn(1.5, Next::Success, &mut ra).unwrap();
    b.learn(1.0, Next::Success, &mut rb).unwrap();
    assert_eq!(td_fingerprint(&a), td_fingerprint(&b));
}

/// An R-FALCON agent that has learned a few steps and has `act` pending.
fn trained_reactive<S: Scalar>(policy: InputPolicy) -> (Reactive<S>, Pcg32) {
    let mut p = Params::immediate_reward();
    p.input_policy = policy;
    let mut agent = Reactive::<S>::new(&p.check().unwrap());
    let mut rng = Pcg32::seed_from_u64(6);
    agent.begin_trial(0.3).unwrap();
    for i in 0..10 {
        let s = if i % 2 == 0 { S1 } else { S2 };
        agent.act(&s, ActionSet::all(ACTION), &mut rng).unwrap();
        agent
            .learn(if i % 3 == 0 { 0.9 } else { 0.1 }, i % 4 == 3)
            .unwrap();
    }
    assert!(agent.network().len() > 1);
    agent.act(&S1, ActionSet::all(ACTION), &mut rng).unwrap();
    (agent, rng)
}

#[track_caller]
fn reactive_rejects<S: Scalar>(
    agent: &mut Reactive<S>,
    expected: Error,
    call: impl FnOnce(&mut Reactive<S>) -> Result<(), Error>,
) {
    let before = reactive_fingerprint(agent);
    assert_eq!(call(agent), Err(expected));
    assert_eq!(
        reactive_fingerprint(agent),
        before,
        "{expected:?} changed the agent"
    );
}

fn reactive_contract<S: Scalar>(policy: InputPolicy) {
    let (mut agent, mut rng) = trained_reactive::<S>(policy);
    let all = ActionSet::all(ACTION);
    let mut twin = agent.clone();
    let mut twin_rng = rng.clone();
    for (v, expected) in bad_values(Channel::State, policy) {
        let Some(e) = expected else { continue };
        let s = state_with(v);
        reactive_rejects(&mut agent, Error::Input(e), |a| {
            a.act(&s, all, &mut rng).map(|_| ())
        });
    }
    for s in wrong_lengths() {
        let e = Error::Input(length_error(s.len()));
        reactive_rejects(&mut agent, e, |a| {
            a.act(s.as_slice(), all, &mut rng).map(|_| ())
        });
    }
    for valid in bad_sets() {
        let e = Error::Input(InputError::InvalidActionSet);
        reactive_rejects(&mut agent, e, |a| a.act(&S1, valid, &mut rng).map(|_| ()));
    }
    for (r, expected) in bad_values(Channel::Reward, policy) {
        let Some(e) = expected else { continue };
        let e = Error::Input(match e {
            InputError::NonFinite { channel, .. } => InputError::NonFinite { channel, index: 0 },
            InputError::OutOfRange { channel, .. } => InputError::OutOfRange { channel, index: 0 },
            other => other,
        });
        reactive_rejects(&mut agent, e, |a| a.learn(r, false).map(|_| ()));
        reactive_rejects(&mut agent, e, |a| a.learn(r, true).map(|_| ()));
        reactive_rejects(&mut agent, e, |a| a.begin_trial(r));
    }
    assert_eq!(rng, twin_rng, "a rejected call drew random numbers");
    for (a, r) in [(&mut agent, &mut rng), (&mut twin, &mut twin_rng)] {
        a.learn(0.6, false).expect("the pending step survived");
        a.act(&S2, all, r).unwrap();
        a.learn(1.0, true).unwrap();
    }
    assert_eq!(reactive_fingerprint(&agent), reactive_fingerprint(&twin));
    let e = Error::NoPendingAction;
    reactive_rejects(&mut agent, e, |a| a.learn(0.5, false).map(|_| ()));
}

#[test]
fn r_falcon_rejects_bad_inputs_and_changes_nothing() {
    for policy in [InputPolicy::Reject, InputPolicy::Clamp] {
        reactive_contract::<f32>(policy);
        reactive_contract::<I16F16>(policy);
    }
}

#[test]
fn patterns_reject_bad_values_on_every_channel() {
    let ok_s = [0.5; STATE];
    let ok_a = [1.0, 0.0, 0.0];
    let ok_r = [0.5, 0.5];
    let new = |s: &[f32], a: &[f32], r: &[f32], policy| {
        Pattern::<f32, STATE, ACTION>::new(s, a, r, policy).map(|_| ())
    };
    for policy in [InputPolicy::Reject, InputPolicy::Clamp] {
        for channel in [Channel::State, Channel::Action, Channel::Reward] {
            for (v, expected) in bad_values(channel, policy) {
                let (mut s, mut a, mut r) = (ok_s.to_vec(), ok_a.to_vec(), ok_r.to_vec());
                match channel {
                    Channel::State => s[1] = v,
                    Channel::Action => a[1] = v,
                    Channel::Reward => r[1] = v,
                }
                assert_eq!(new(&s, &a, &r, policy).err(), expected, "{channel} {v}");
            }
            let (mut s, mut a, mut r) = (ok_s.to_vec(), ok_a.to_vec(), ok_r.to_vec());
            let (width, slot) = match channel {
                Channel::State => (STATE, &mut s),
                Channel::Action => (ACTION, &mut a),
                Channel::Reward => (2, &mut r),
            };
            slot.push(0.5);
            assert_eq!(
                new(&s, &a, &r, policy),
                Err(InputError::WrongLength {
                    channel,
                    expected: width,
                    found: width + 1
                })
            );
        }
    }
    // A network is only ever handed validated patterns; its bytes are untouched by a pattern
    // that failed to build.
    let net = Falcon::<f32, STATE, ACTION, CAP>::new(&Params::delayed_reward().check().unwrap());
    let mut buf = [0u8; 2048];
    let before = net.save(&mut buf).unwrap().to_vec();
    assert!(new(&[f32::NAN; STATE], &ok_a, &ok_r, InputPolicy::Reject).is_err());
    assert_eq!(net.save(&mut buf).unwrap(), &before[..]);
}

#[test]
fn every_bad_parameter_class_gets_a_typed_error() {
    type Edit = fn(&mut Params, f32);
    let unit_fields: [(&str, Edit); 11] = [
        ("match tracking", |p, v| p.match_tracking = v),
        ("initial confidence", |p, v| p.confidence.initial = v),
        ("confidence reinforcement", |p, v| {
            p.confidence.reinforce = v
        }),
        ("confidence penalty", |p, v| p.confidence.penalize = v),
        ("confidence decay", |p, v| p.confidence.decay = v),
        ("prune threshold", |p, v| p.confidence.prune_threshold = v),
        ("TD learning rate", |p, v| p.td.learning_rate = v),
        ("discount", |p, v| p.td.discount = v),
        ("initial Q", |p, v| p.td.initial_q = v),
        ("success value", |p, v| p.td.success_value = v),
        ("failure value", |p, v| p.td.failure_value = v),
    ];
    let bad_unit = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, -0.25, 1.5];
    for (name, edit) in unit_fields {
        for v in bad_unit {
            let mut p = Params::delayed_reward();
            edit(&mut p, v);
            match p.check() {
                Err(ParamError::OutOfUnitRange { name: n, value }) => {
                    assert_eq!(n, name);
                    assert_eq!(value.to_bits(), v.to_bits());
                }
                other => panic!("{name} = {v}: {other:?}"),
            }
        }
    }
    for k in 0..3 {
        for v in bad_unit {
            for edit in [
                (|p: &mut Params, k: usize, v| p.vigilance[k] = v) as fn(&mut Params, usize, f32),
                |p, k, v| p.prediction_vigilance[k] = v,
                |p, k, v| p.contribution[k] = v,
                |p, k, v| p.reactive.contribution[k] = v,
            ] {
                let mut p = Params::delayed_reward();
                edit(&mut p, k, v);
                assert!(
                    matches!(p.check(), Err(ParamError::OutOfUnitRange { .. })),
                    "channel {k} = {v}"
                );
            }
        }
        for v in [0.0, -1.0, f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let mut p = Params::delayed_reward();
            p.choice[k] = v;
            assert!(
                matches!(p.check(), Err(ParamError::ChoiceNotPositive { channel, .. }) if usize::from(channel) == k)
            );
        }
        for v in [0.0, -0.5, 1.5, f32::NAN, f32::INFINITY] {
            let mut p = Params::delayed_reward();
            p.learning_rate[k] = v;
            assert!(
                matches!(p.check(), Err(ParamError::LearningRateNotPositive { channel, .. }) if usize::from(channel) == k)
            );
        }
    }
    let mut p = Params::delayed_reward();
    p.contribution = [0.0; 3];
    assert_eq!(p.check(), Err(ParamError::NoContributingChannel));
    let mut p = Params::delayed_reward();
    p.reactive.contribution = [0.0; 3];
    assert_eq!(p.check(), Err(ParamError::NoContributingChannel));
    for temperature in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        let mut p = Params::delayed_reward();
        p.exploration = Exploration::Softmax { temperature };
        assert!(matches!(
            p.check(),
            Err(ParamError::TemperatureNotPositive { .. })
        ));
    }
    for (start, decay, min) in [(1.5, 0.0, 0.0), (0.5, -0.1, 0.0), (0.5, 0.0, f32::NAN)] {
        let mut p = Params::delayed_reward();
        p.exploration = Exploration::EpsilonGreedy { start, decay, min };
        assert!(matches!(p.check(), Err(ParamError::OutOfUnitRange { .. })));
    }
    // Every error displays.
    let mut p = Params::delayed_reward();
    p.choice[0] = f32::NAN;
    assert!(p.check().unwrap_err().to_string().contains("NaN"));
}

// ---------------------------------------------------------------------------------------------
// Regressions found by the fuzz targets
// ---------------------------------------------------------------------------------------------

/// Found by `params` (and `learn_sequence`): with a learning rate β < 1 whose last fixed-point
/// bit is set, (1 − β)·w and β·(x ∧ w) can both round up, so template learning *raised* a weight
/// by one unit (and tripped the `debug_assert!` that it never does). Minimal input: an `I16F16`
/// network with β₃ = 0.43529412, the same pattern with reward (0.5, 0.5) learned twice.
#[test]
fn slow_learning_never_raises_a_weight_through_rounding() {
    let mut p = Params::delayed_reward();
    p.learning_rate = [1.0, 1.0, 0.435_294_12];
    let config = p.check().unwrap();
    let mut net = Falcon::<I16F16, 2, 1, 2>::new(&config);
    let gamma = net.contribution();
    let x = Pattern::new(&[0.25, 0.75], &[1.0], &[0.5, 0.5], InputPolicy::Reject).unwrap();
    net.learn(&x, &gamma);
    assert_eq!(
        net.learn(&x, &gamma),
        falcon_core::LearnOutcome::Resonated { index: 0 }
    );
    let half = I16F16::from_num(0.5);
    assert_eq!(net.categories()[0].reward_template(), &[half, half]);

    // Every weight and every β on a grid, both scalars: never above the old weight.
    fn sweep<S: Scalar>() {
        for b in 1..=64u16 {
            let beta = f32::from(b) / 64.0 - f32::from(b % 3) * 1e-4;
            for w in 1..=32u16 {
                let w = f32::from(w) / 32.0 - f32::from(w % 5) * 3e-5;
                let mut p = Params::delayed_reward();
                p.learning_rate = [beta; 3];
                p.vigilance = [0.0; 3];
                let mut net = Falcon::<S, 1, 1, 1>::new(&p.check().unwrap());
                let gamma = net.contribution();
                let first = Pattern::new(&[w], &[w], &[w, w], InputPolicy::Reject).unwrap();
                net.learn(&first, &gamma);
                let old = *net.categories()[0].state_template();
                let again = Pattern::new(&[1.0], &[1.0], &[1.0, 1.0], InputPolicy::Reject).unwrap();
                net.learn(&again, &gamma);
                let node = &net.categories()[0];
                assert!(node.state_template() <= &old, "β {beta}, w {w}: {node:?}");
                assert!(node.action_template() <= &old, "β {beta}, w {w}: {node:?}");
                assert!(node.reward_template().iter().all(|r| *r <= old[0]));
            }
        }
    }
    sweep::<f32>();
    sweep::<I16F16>();
}

/// CRC-32/ISO-HDLC, bitwise, for resealing hand-made snapshots.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// Found by `snapshot_decode`: parameters are checked as the `f32` values stored, but an
/// `I16F16` network computes with them rounded, and a learning rate of 10⁻⁶ rounds to 0, which
/// `Params::check` forbids. Such a (hand-made) snapshot loaded, ran with β = 0 and could not be
/// saved again (`save` refuses unrepresentable parameters). Now `load` refuses it too; the same
/// bytes as `f32` load.
#[test]
fn a_snapshot_whose_parameters_round_to_invalid_ones_is_refused() {
    fn crafted<S: Scalar>() -> Vec<u8> {
        let (agent, _) = trained_td::<S>(InputPolicy::Reject, TdRule::BoundedQLearning);
        let mut buf = vec![0u8; Td::<S>::MAX_SNAPSHOT_LEN];
        let bytes = agent.save(&mut buf).unwrap().to_vec();
        // Magic (4), version (1), body length (a varint), then kind, scalar, widths and capacity
        // (1 byte each here), the choice parameters (3 × f32), the learning rates.
        let mut header = 5;
        while bytes[header] & 0x80 != 0 {
            header += 1;
        }
        header += 1;
        let at = header + 5 + 12 + 8;
        assert_eq!(bytes[at..at + 4], 1.0f32.to_le_bytes(), "β₃ is at {at}");
        let mut b = bytes[..bytes.len() - 4].to_vec();
        b[at..at + 4].copy_from_slice(&1e-6f32.to_le_bytes());
        let crc = crc32(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        b
    }
    let fixed = crafted::<I16F16>();
    assert!(matches!(
        Td::<I16F16>::load(&fixed),
        Err(falcon_core::SnapshotError::InvalidParams(
            ParamError::LearningRateNotPositive { channel: 2, .. }
        ))
    ));
    let float = crafted::<f32>();
    let loaded = Td::<f32>::load(&float).expect("valid as f32");
    assert_eq!(
        loaded.network().len(),
        trained_td::<f32>(InputPolicy::Reject, TdRule::BoundedQLearning)
            .0
            .network()
            .len()
    );
}

/// Found by `snapshot_decode`: a TD agent loaded from a (valid, resealed) snapshot whose state
/// choice parameter α is subnormal (1.8e-40, which `Params::check` accepts: α > 0). When a
/// node's state template shrank to zero, 1/(α + |w|) overflowed to infinity in `f32`, its
/// choice value became 0 · ∞ = NaN, and the value query and the learning search disagreed on
/// the winner (a `debug_assert!` fired; a release build learned on a node that was not the best).
/// `f32`'s `sat_div` now saturates at `f32::MAX` as `I16F16`'s always did.
#[test]
fn a_loaded_agent_learns_as_it_predicts() {
    let bytes =
        include_bytes!("../../../fuzz/seeds/snapshot_decode/regression-hint-after-load.bin");
    let mut agent = TdFalcon::<f32, 4, 3, 8>::load(bytes).expect("a valid snapshot");
    let probes: [[f32; 4]; 3] = [[0.0; 4], [1.0; 4], [0.25, 0.75, 0.5, 0.5]];
    let mut rng = Pcg32::seed_from_u64(1);
    for (i, s) in probes.iter().enumerate() {
        let a = agent.act(s, ActionSet::all(3), &mut rng).unwrap();
        assert!(a < 3);
        let next = Next::Continue {
            state: &probes[(i + 1) % 3],
            valid: ActionSet::all(3),
        };
        let report = agent.learn(0.5, next, &mut rng).unwrap();
        assert!((0.0..=1.0).contains(&report.q_new), "{report:?}");
        for probe in &probes {
            for c in agent
                .winners(probe, ActionSet::all(3))
                .unwrap()
                .iter()
                .flatten()
            {
                assert!(!c.value.is_nan(), "{c:?}");
            }
        }
    }
}
