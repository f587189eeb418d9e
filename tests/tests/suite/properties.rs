//! Property tests (proptest) on random parameters and random input streams.
//!
//! After every call of the core: Q values in [0, 1], every weight and confidence in [0, 1], at
//! most `CAP` committed nodes, exactly one uncommitted node (a presentation commits at most one
//! node, at the next free index, and an uncommitted winner has the all-ones choice value), and
//! with β = 1 learning never increases a weight. The same seed gives the same run. And the
//! reference agrees with the core on every random stream (up to documented near-ties).
//!
//! Case counts are small so that the suite stays fast; the streams are short but the parameter
//! space (vigilance 0 and 1 included) is wide.

use crate::common::*;
use falcon_core::{
    ActionSet, CapacityPolicy, Exploration, Falcon, InputPolicy, LearnOutcome, Next, Params,
    Pattern, RFalcon, TdFalcon, TdRule, Winner,
};
use proptest::prelude::*;
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

const STATE: usize = 4;
const ACTION: usize = 3;
const CAP: usize = 6;

/// A value in [0, 1], often one that produces exact ties: 0, 1, 1/2, 1/k.
fn unit() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(0.0f32),
        Just(1.0f32),
        Just(0.5f32),
        (1u8..=8).prop_map(|k| 1.0 / f32::from(k)),
        0.0f32..=1.0,
    ]
}

/// A vigilance: often exactly 0 or 1.
fn vigilance() -> impl Strategy<Value = f32> {
    prop_oneof![Just(0.0f32), Just(1.0f32), 0.0f32..=1.0]
}

/// Random network parameters in range; `beta_one` forces fast learning.
///
/// The reference code's overwrite option stays off: the two implementations differ on the
/// confidence of an overwritten node (reported, see the ignored test
/// `conformance::overwrite_keeps_the_confidence_in_both`).
fn params(beta_one: bool) -> impl Strategy<Value = Params> {
    (
        prop::array::uniform3(0.001f32..=1.0),
        prop::array::uniform3(vigilance()),
        // Learning rates, slow ones included (β < 1 once tripped the core's debug assertion, see
        // `edge_cases::slow_learning_never_increases_a_weight`).
        prop::array::uniform3(prop_oneof![Just(1.0f32), 0.05f32..=1.0]),
        0.0f32..=0.01,
        any::<bool>(),
        prop::sample::select(vec![
            TdRule::QLearning,
            TdRule::BoundedQLearning,
            TdRule::Sarsa,
            TdRule::BoundedSarsa,
        ]),
        (0.0f32..=1.0, 0.0f32..=1.0, 0.0f32..=1.0),
        prop_oneof![
            (0.0f32..=1.0).prop_map(|e| Exploration::EpsilonGreedy {
                start: e,
                decay: 0.01,
                min: 0.0
            }),
            (0.01f32..=2.0).prop_map(|t| Exploration::Softmax { temperature: t }),
        ],
    )
        .prop_map(
            move |(choice, vig, beta, psi, refuse, rule, (lr, discount, q0), exploration)| {
                let mut p = Params::delayed_reward();
                p.choice = choice;
                p.vigilance = vig;
                p.learning_rate = if beta_one { [1.0; 3] } else { beta };
                p.match_tracking = psi;
                p.on_capacity = if refuse {
                    CapacityPolicy::RefuseToLearn
                } else {
                    CapacityPolicy::EvictLowestConfidence
                };
                p.td.rule = rule;
                p.td.learning_rate = lr;
                p.td.discount = discount;
                p.td.initial_q = q0;
                p.exploration = exploration;
                p.check().expect("in range");
                p
            },
        )
}

/// Contribution parameters with at least one channel taking part.
fn contribution() -> impl Strategy<Value = [f32; 3]> {
    prop::array::uniform3(prop_oneof![Just(0.0f32), 0.1f32..=1.0])
        .prop_filter("some channel takes part", |g| g.iter().any(|&v| v > 0.0))
}

/// One learning presentation of a random stream.
#[derive(Debug, Clone)]
struct Presentation {
    state: [f32; STATE],
    action: [f32; ACTION],
    reward: [f32; 2],
    end_step: bool,
}

fn presentation() -> impl Strategy<Value = Presentation> {
    (
        prop::array::uniform2(unit()),
        prop::array::uniform3(unit()),
        unit(),
        any::<bool>(),
        any::<bool>(),
    )
        .prop_map(|(s, action, q, complement, end_step)| Presentation {
            // Complement-coded state (the minefield's coding) or plain values.
            state: if complement {
                [s[0], s[1], 1.0 - s[0], 1.0 - s[1]]
            } else {
                [s[0], s[1], s[1], s[0]]
            },
            action,
            reward: [q, 1.0 - q],
            end_step,
        })
}

/// The choice value of the all-ones uncommitted node, Σ_k γ_k |x_k| / (α_k + n_k).
fn uncommitted_value(p: &Params, gamma: &[f32; 3], x: &Presentation) -> f64 {
    let norms = [
        x.state.iter().sum::<f32>(),
        x.action.iter().sum::<f32>(),
        x.reward.iter().sum::<f32>(),
    ];
    let widths = [STATE, ACTION, 2];
    (0..3)
        .filter(|&k| gamma[k] > 0.0)
        .map(|k| {
            f64::from(gamma[k]) * f64::from(norms[k]) / (f64::from(p.choice[k]) + widths[k] as f64)
        })
        .sum()
}

/// The invariants of a network after any call.
fn network_invariants(net: &Falcon<f32, STATE, ACTION, CAP>) -> Result<(), TestCaseError> {
    prop_assert!(net.len() <= CAP);
    prop_assert!(net.categories().iter().all(|n| n.is_well_formed()));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Network level: invariants after every call, one uncommitted node, and the reference's
    /// agreement, on random parameters and streams.
    #[test]
    fn networks_keep_their_invariants_and_agree(
        p in params(false),
        gamma in contribution(),
        stream in prop::collection::vec(presentation(), 1..40),
    ) {
        let mut pair = NetPair::<STATE, ACTION, CAP>::new(&p, gamma);
        for x in &stream {
            // A prediction with the presentation itself; its winner, if uncommitted, has the
            // all-ones choice value.
            let pattern = Pattern::<f32, STATE, ACTION>::new(
                &x.state, &x.action, &x.reward, InputPolicy::Reject,
            ).unwrap();
            let c = pair.core.predict(&pattern, &gamma);
            if c.winner == Winner::Uncommitted {
                let expected = uncommitted_value(&p, &gamma, x);
                prop_assert!((f64::from(c.value) - expected).abs() <= CHOICE_TOL);
            }
            pair.predict(&x.state, &x.action, &x.reward);
            let before = pair.core.len();
            let out = pair.learn(&x.state, &x.action, &x.reward);
            match out {
                LearnOutcome::Committed { index } => {
                    // The uncommitted node became node `before`; a fresh one takes its place.
                    prop_assert_eq!(index, before);
                    prop_assert_eq!(pair.core.len(), before + 1);
                }
                _ => prop_assert_eq!(pair.core.len(), before),
            }
            network_invariants(&pair.core)?;
            if x.end_step {
                pair.end_step();
                network_invariants(&pair.core)?;
            }
        }
        let t = pair.tally;
        prop_assert!(t.learn_near_ties * 4 <= t.presentations.max(4), "{:?}", t);
    }

    /// With β = 1 learning never increases a weight: a node that resonates ends at x ∧ w, every
    /// other surviving node keeps its templates.
    #[test]
    fn weights_never_increase_with_fast_learning(
        p in params(true),
        gamma in contribution(),
        stream in prop::collection::vec(presentation(), 1..40),
    ) {
        let config = p.check().unwrap();
        let mut net = Falcon::<f32, STATE, ACTION, CAP>::new(&config);
        for x in &stream {
            let before = net.clone();
            let pattern = Pattern::<f32, STATE, ACTION>::new(
                &x.state, &x.action, &x.reward, InputPolicy::Reject,
            ).unwrap();
            let out = net.learn(&pattern, &gamma);
            let replaced = match out {
                LearnOutcome::Resonated { .. } | LearnOutcome::Dropped => None,
                other => other.index(),
            };
            for (j, old) in before.categories().iter().enumerate() {
                if Some(j) == replaced {
                    continue;
                }
                let new = &net.categories()[j];
                let pairs = old.state_template().iter().zip(new.state_template())
                    .chain(old.action_template().iter().zip(new.action_template()))
                    .chain(old.reward_template().iter().zip(new.reward_template()));
                for (o, n) in pairs {
                    prop_assert!(n <= o, "node {} weight {} -> {}", j, o, n);
                }
            }
            if let LearnOutcome::Resonated { index } = out {
                let new = &net.categories()[index];
                let old = &before.categories()[index];
                for (i, (o, n)) in old.state_template().iter().zip(new.state_template()).enumerate() {
                    prop_assert_eq!(*n, o.min(x.state[i]));
                }
            }
            network_invariants(&net)?;
            if x.end_step {
                net.end_step();
            }
        }
    }

    /// TD-FALCON: Q in [0, 1] after every call, weights in [0, 1], at most CAP nodes, the
    /// reference agrees, and the same seed gives the same run.
    #[test]
    fn td_agents_keep_their_invariants_agree_and_repeat(
        p in params(false),
        seed in any::<u64>(),
        stream in prop::collection::vec((presentation(), 0u8..4, 1u32..8), 2..40),
    ) {
        let run = |check: bool| -> Result<(Vec<usize>, TdFalcon<f32, STATE, ACTION, CAP>), TestCaseError> {
            // The checked run goes through the lockstep engine; the plain one is the core alone.
            let mut pair = TdPair::<STATE, ACTION, CAP>::new(&p, seed);
            let mut plain = TdFalcon::<f32, STATE, ACTION, CAP>::new(&p.check().unwrap());
            let mut rng = Pcg32::seed_from_u64(seed);
            let mut actions = Vec::new();
            let mut iter = stream.iter().peekable();
            while let Some((x, kind, mask)) = iter.next() {
                let valid = *mask as u8;
                let a = if check {
                    pair.act(&x.state, valid)
                } else {
                    plain.act(&x.state, ActionSet::from_mask(*mask), &mut rng).unwrap()
                };
                prop_assert!(ActionSet::from_mask(*mask).contains(a));
                actions.push(a);
                let r = x.reward[0];
                let next = iter.peek().map(|(n, _, m)| (n.state, *m as u8));
                let then = match (kind, &next) {
                    (0, _) | (_, None) => Then::Success,
                    (1, _) => Then::Failure,
                    (2, Some((s, m))) => Then::Truncated(s, *m),
                    (_, Some((s, m))) => Then::Continue(s, *m),
                };
                if check {
                    let report = pair.learn(r, then);
                    prop_assert!((0.0..=1.0).contains(&report.q_new));
                } else {
                    let next = match then {
                        Then::Success => Next::Success,
                        Then::Failure => Next::Failure,
                        Then::Truncated(s, m) => Next::Truncated { state: s, valid: ActionSet::from_mask(u32::from(m)) },
                        Then::Continue(s, m) => Next::Continue { state: s, valid: ActionSet::from_mask(u32::from(m)) },
                    };
                    plain.learn(r, next, &mut rng).unwrap();
                }
                let core = if check { pair.core() } else { &plain };
                let q = core.q_values(&x.state, ActionSet::all(ACTION)).unwrap();
                prop_assert!(q.iter().flatten().all(|v| (0.0..=1.0).contains(v)));
                network_invariants(core.network())?;
                if !matches!(then, Then::Continue(..)) {
                    if check { pair.end_trial() } else { plain.end_trial() }
                }
            }
            Ok((actions, if check { pair.core().clone() } else { plain }))
        };
        let (a1, core1) = run(true)?;
        let (a2, core2) = run(false)?;
        prop_assert_eq!(a1, a2);
        prop_assert_eq!(core1.network().categories(), core2.network().categories());
        prop_assert_eq!(core1.stats(), core2.stats());
    }

    /// R-FALCON: invariants after every call, and the same seed gives the same run.
    #[test]
    fn reactive_agents_keep_their_invariants_and_repeat(
        p in params(false),
        seed in any::<u64>(),
        stream in prop::collection::vec((presentation(), any::<bool>(), 1u32..8), 1..40),
    ) {
        let config = p.check().unwrap();
        let run = || -> Result<(Vec<usize>, RFalcon<f32, STATE, ACTION, CAP>), TestCaseError> {
            let mut agent = RFalcon::<f32, STATE, ACTION, CAP>::new(&config);
            let mut rng = Pcg32::seed_from_u64(seed);
            agent.begin_trial(0.5).unwrap();
            let mut actions = Vec::new();
            for (x, terminal, mask) in &stream {
                let a = agent.act(&x.state, ActionSet::from_mask(*mask), &mut rng).unwrap();
                prop_assert!(ActionSet::from_mask(*mask).contains(a));
                actions.push(a);
                agent.learn(x.reward[0], *terminal).unwrap();
                network_invariants(agent.network())?;
                if *terminal {
                    agent.begin_trial(x.reward[1]).unwrap();
                }
            }
            Ok((actions, agent))
        };
        let (a1, r1) = run()?;
        let (a2, r2) = run()?;
        prop_assert_eq!(a1, a2);
        prop_assert_eq!(r1.network().categories(), r2.network().categories());
    }
}
