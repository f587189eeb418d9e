//! The `fixed_vs_float` model: the same stream through an `f32` and an `I16F16` network (or
//! TD-FALCON agent), compared against the precision contract of `falcon_core::scalar`.
//!
//! Inputs and parameters lie on the 2⁻¹⁶ grid, so both scalars start from the same numbers
//! (the contract's "inputs ≤ Δ/2" term is then 0), and learning is fast (β = 1), so templates
//! are minima of inputs and stay exact in both: while the two runs make the same decisions,
//! their state and action templates (and, for the bare network, reward templates) must be
//! bit-identical. The compared quantities and their tolerances (Δ = 2⁻¹⁶):
//!
//! | quantity | tolerance |
//! |---|---|
//! | choice value T of a winner | (Σ_k γ_k·\|x_k\| + Σ_{k: γ_k > 0} (1 + γ_k))·Δ/2, the contract's bound ([`choice_tol`]), + `F32_SLACK` |
//! | Q read from a node | the measured reward-template difference + Δ (readout rounding) |
//! | Q_new of one TD update | 3·(that) + 2Δ: the contract's 2Δ for the update's own rounding, plus the propagated Q and M errors (the bounded rule's derivative is at most 2 in Q and 1 in M) |
//! | confidence | (number of confidence updates + 1)·Δ: the contract's Δ/2 per update, doubled |
//!
//! Decisions may differ only at a near-tie: when a search (a prediction or a learning
//! presentation) ends differently, the fixed-point run's end must be reachable by the lockstep
//! engine's replay (`falcon_reference::lockstep::replay`) on the exact (`f64`) path through the
//! `f32` network's templates, turning only decisions that lie within the contract's tolerances
//! of their boundaries ([`contract`]): two choice values within twice the choice tolerance, a
//! match within ((|x| + 1)·Δ + slack)/|x| of its vigilance, two eviction candidates'
//! confidences within the confidence tolerance. Outside a search, two Q values within twice the
//! Q tolerance, or a confidence within the confidence tolerance of the prune threshold, are
//! near-ties. After a near-tie the runs are allowed to diverge and the comparison stops. A
//! difference at any other point is a bug, in the code or in the contract.

use arbitrary::Arbitrary;
use falcon_core::{
    ActionSet, Choice, Config, Exploration, Falcon, InputPolicy, LearnOutcome, Next, Params,
    Pattern, Scalar, TdFalcon,
};
use falcon_reference::RefNetwork;
use falcon_reference::lockstep::replay::{self, Search, SearchEnd};
use falcon_reference::lockstep::{Tolerances, reference_params, widen_nodes, winner_index};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::Fixed;
use crate::inputs::{GridUnit, Mask, set_ok};

/// Δ = 2⁻¹⁶, the resolution of `I16F16`.
pub const DELTA: f64 = 1.0 / 65_536.0;
/// The `f32` network's own rounding against exact arithmetic (a generous bound; the
/// conformance suite measures it at < 1e-6).
pub const F32_SLACK: f64 = 2e-6;

/// The state width.
pub const STATE: usize = 4;
/// The number of actions.
pub const ACTION: usize = 3;
/// The capacity (small: eviction is reached).
pub const CAP: usize = 4;

/// `N` values on the grid.
#[derive(Debug, Clone, Copy)]
pub struct GridVec<const N: usize>(pub [f32; N]);

impl<'a, const N: usize> Arbitrary<'a> for GridVec<N> {
    fn arbitrary(u: &mut arbitrary::Unstructured<'a>) -> arbitrary::Result<Self> {
        let mut v = [0.0; N];
        for x in &mut v {
            *x = u.arbitrary::<GridUnit>()?.0;
        }
        Ok(Self(v))
    }
}

/// An operation of the network-level stream.
#[derive(Debug, Clone, Arbitrary)]
pub enum NetOp {
    /// `learn`.
    Learn(GridVec<STATE>, GridVec<ACTION>, GridVec<2>),
    /// `predict`.
    Predict(GridVec<STATE>, GridVec<ACTION>, GridVec<2>),
    /// `predict_actions`.
    PredictActions(GridVec<STATE>, Mask<ACTION>),
    /// `end_step`.
    EndStep,
    /// `reinforce`.
    Reinforce(u8),
    /// `penalize`.
    Penalize(u8),
    /// `prune`.
    Prune,
}

/// What follows a TD step.
#[derive(Debug, Clone, Arbitrary)]
pub enum NextOp {
    /// The trial goes on.
    Continue(GridVec<STATE>, Mask<ACTION>),
    /// It was cut off.
    Truncated(GridVec<STATE>, Mask<ACTION>),
    /// Success.
    Success,
    /// Failure.
    Failure,
}

/// An operation of the agent-level stream.
#[derive(Debug, Clone, Arbitrary)]
pub enum TdOp {
    /// `act` then `learn`.
    Step(GridVec<STATE>, Mask<ACTION>, GridUnit, NextOp),
    /// `end_trial`.
    EndTrial,
}

/// The contract's choice-value tolerance for an input of channel norms `norms`:
/// (Σ_k γ_k·|x_k| + Σ_{k: γ_k > 0} (1 + γ_k))·Δ/2. Per channel the term is γ·(o·(1/d)): the
/// inverse 1/d rounds (Δ/2, times the overlap o ≤ |x| and γ), and so do both products (Δ/2
/// each, the inner one times γ). An earlier statement of the contract, (1 + Σ_k γ_k·|x_k|)·Δ/2,
/// missed the product roundings; this target found a value query 1.4Δ off with a bound of 0.75Δ.
pub fn choice_tol(gamma: [f64; 3], norms: [f64; 3]) -> f64 {
    let bound: f64 = (0..3)
        .filter(|&k| gamma[k] > 0.0)
        .map(|k| gamma[k] * norms[k] + 1.0 + gamma[k])
        .sum();
    bound * DELTA / 2.0 + F32_SLACK
}

fn f64s(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| f64::from(x)).collect()
}

/// The exact pattern: its three channels in `f64`.
pub struct Exact {
    /// State, action, reward.
    pub x: [Vec<f64>; 3],
    /// Their norms.
    pub norms: [f64; 3],
}

impl Exact {
    /// From the `f32` pattern.
    pub fn new<const ST: usize, const AC: usize>(p: &Pattern<f32, ST, AC>) -> Self {
        let x = [f64s(p.state()), f64s(p.action()), f64s(p.reward())];
        let norms = [x[0].iter().sum(), x[1].iter().sum(), x[2].iter().sum()];
        Self { x, norms }
    }
}

/// The replay's tolerances for the fixed-point run against the exact path, for pattern `x`:
/// twice the contract's choice tolerance; per channel, a match within ((|x_k| + 1)·Δ +
/// `extra_match[k]` + slack)/|x_k| of its vigilance (the overlap ρ·|x| test rounds by (|x| + 1)·Δ);
/// confidences within `confidence`; state overlaps (sums of grid values, exact in both) within Δ.
pub fn contract(gamma: [f64; 3], x: &Exact, extra_match: [f64; 3], confidence: f64) -> Tolerances {
    let matching = [0, 1, 2].map(|k| {
        let n = x.norms[k];
        if n > 0.0 {
            ((n + 1.0) * DELTA + extra_match[k] + F32_SLACK) / n
        } else {
            0.0
        }
    });
    Tolerances {
        choice: 2.0 * choice_tol(gamma, x.norms),
        matching,
        confidence,
        overlap: DELTA,
        exact_inputs: [true; 3],
    }
}

/// The `f32` network as a reference network (widened exactly), for the replay.
fn exact_network<const ST: usize, const AC: usize, const C: usize>(
    net: &Falcon<f32, ST, AC, C>,
    params: &Params,
) -> RefNetwork {
    // The replay only reads the network's parameters: exploration and input policy do not
    // matter, and the reference mirrors every other parameter.
    let mut p = *params;
    p.exploration = Exploration::EpsilonGreedy {
        start: 0.5,
        decay: 0.0,
        min: 0.0,
    };
    p.input_policy = InputPolicy::Reject;
    let ref_params = reference_params(&p, C).expect("the reference mirrors the network");
    let mut r = RefNetwork::new([ST, AC, 2], ref_params);
    *r.nodes_mut() = widen_nodes(net.categories());
    r
}

/// Whether the replay of `search` for `x` on the `f32` network `net` reaches `target` within the
/// tolerances `tol` (see the module docs).
fn reaches<const ST: usize, const AC: usize, const C: usize>(
    net: &Falcon<f32, ST, AC, C>,
    params: &Params,
    x: &Exact,
    search: Search,
    target: SearchEnd,
    tol: &Tolerances,
) -> bool {
    let r = exact_network(net, params);
    let gamma = net.contribution().map(f64::from);
    let xs = [x.x[0].as_slice(), &x.x[1], &x.x[2]];
    replay::reach(&r, xs, gamma, search, target, tol).is_some()
}

/// Whether a prune may remove different nodes: two eligible candidates (not used in the current
/// step) have confidences within `tol`, or a confidence lies within `tol` of the prune
/// threshold.
fn confidence_near_tie<const ST: usize, const AC: usize, const C: usize>(
    net: &Falcon<f32, ST, AC, C>,
    params: &Params,
    tol: f64,
) -> bool {
    let c: Vec<f64> = net
        .categories()
        .iter()
        .filter(|n| n.last_used() != net.clock())
        .map(|n| f64::from(n.confidence()))
        .collect();
    let tau = f64::from(params.confidence.prune_threshold);
    c.iter()
        .enumerate()
        .any(|(i, a)| (a - tau).abs() <= tol || c[i + 1..].iter().any(|b| (a - b).abs() <= tol))
        || net
            .categories()
            .iter()
            .any(|n| (f64::from(n.confidence()) - tau).abs() <= tol)
}

/// Converts a fixed-point template to `f32` (exact).
fn wide<const N: usize>(v: &[Fixed; N]) -> [f32; N] {
    v.map(|x| x.to_f32())
}

/// Compares the networks while they are in sync: the same node count, bit-identical state and
/// action templates (and reward templates unless `reward_tol` is given), confidences within
/// `conf_tol`. Returns the largest reward-template difference.
fn compare_nets<const ST: usize, const AC: usize, const C: usize>(
    f: &Falcon<f32, ST, AC, C>,
    x: &Falcon<Fixed, ST, AC, C>,
    conf_tol: f64,
    exact_reward: bool,
) -> f64 {
    assert_eq!(f.len(), x.len(), "node counts differ in sync");
    assert_eq!(f.clock(), x.clock());
    assert_eq!(f.stats(), x.stats());
    let mut reward_diff = 0.0f64;
    for (j, (a, b)) in f.categories().iter().zip(x.categories()).enumerate() {
        assert_eq!(
            a.state_template(),
            &wide(b.state_template()),
            "node {j} state"
        );
        assert_eq!(
            a.action_template(),
            &wide(b.action_template()),
            "node {j} action"
        );
        let (ra, rb) = (a.reward_template(), wide(b.reward_template()));
        if exact_reward {
            assert_eq!(ra, &rb, "node {j} reward");
        }
        for (p, q) in ra.iter().zip(&rb) {
            reward_diff = reward_diff.max((f64::from(*p) - f64::from(*q)).abs());
        }
        let dc = (f64::from(a.confidence()) - f64::from(b.confidence().to_f32())).abs();
        assert!(
            dc <= conf_tol,
            "node {j}: confidences differ by {dc} > {conf_tol}"
        );
        assert_eq!(a.last_used(), b.last_used());
        assert_eq!(a.one_hot_action(), b.one_hot_action());
    }
    reward_diff
}

fn grid_pattern<S: Scalar, const ST: usize, const AC: usize>(
    s: &[f32],
    a: &[f32],
    r: &[f32],
) -> Pattern<S, ST, AC> {
    Pattern::new(s, a, r, falcon_core::InputPolicy::Reject).expect("grid values are valid")
}

fn one_hot(a: usize) -> [f32; ACTION] {
    let mut v = [0.0; ACTION];
    v[a] = 1.0;
    v
}

/// The value-query winners of both networks for one state.
type Winners = (
    [Option<Choice<f32>>; ACTION],
    [Option<Choice<Fixed>>; ACTION],
);

/// The value-query winners of two networks for `state`.
fn network_winners<const C: usize>(
    f: &mut Falcon<f32, STATE, ACTION, C>,
    x: &mut Falcon<Fixed, STATE, ACTION, C>,
    state: &[f32; STATE],
    valid: ActionSet,
) -> Winners {
    let pf = grid_pattern::<f32, STATE, ACTION>(state, &[0.0; ACTION], &[1.0, 1.0]);
    let px = grid_pattern::<Fixed, STATE, ACTION>(state, &[0.0; ACTION], &[1.0, 1.0]);
    let (gf, gx) = (f.contribution(), x.contribution());
    (
        f.predict_actions(pf.state(), valid, &gf),
        x.predict_actions(px.state(), valid, &gx),
    )
}

/// Checks the value-query winners of both networks for `state`; `false` at an explained
/// near-tie (stop comparing), a panic at an unexplained difference.
fn value_query_in_sync<const C: usize>(
    f: &Falcon<f32, STATE, ACTION, C>,
    (wf, wx): Winners,
    params: &Params,
    state: &[f32; STATE],
    valid: ActionSet,
) -> bool {
    for a in valid.iter() {
        let (Some(cf), Some(cx)) = (wf[a], wx[a]) else {
            panic!("no winner for a valid action");
        };
        let query = grid_pattern::<f32, STATE, ACTION>(state, &one_hot(a), &[1.0, 1.0]);
        let exact = Exact::new(&query);
        if cf.winner == cx.winner {
            let gamma = f.contribution().map(f64::from);
            let tol = choice_tol(gamma, exact.norms);
            let d = (f64::from(cf.value) - f64::from(cx.value.to_f32())).abs();
            assert!(
                d <= tol,
                "value query, action {a}: T differs by {d} > {tol}"
            );
            continue;
        }
        let gamma = f.contribution().map(f64::from);
        let tol = contract(gamma, &exact, [0.0; 3], 0.0);
        let target = SearchEnd::Predicted(winner_index(cx.winner));
        assert!(
            reaches(f, params, &exact, Search::Prediction, target, &tol),
            "value query, action {a}: winners {:?} (f32) and {:?} (I16F16) differ beyond a near-tie",
            cf.winner,
            cx.winner
        );
        return false;
    }
    true
}

/// The network-level stream.
pub fn run_network(config: &Config, ops: &[NetOp]) {
    let params = config.params();
    let mut f = Falcon::<f32, STATE, ACTION, CAP>::new(config);
    let mut x = Falcon::<Fixed, STATE, ACTION, CAP>::new(config);
    let (gf, gx) = (f.contribution(), x.contribution());
    assert_eq!(
        gf,
        gx.map(|g| g.to_f32()),
        "grid parameters convert exactly"
    );
    let gamma = gf.map(f64::from);
    let mut confidence_updates = 0u32;
    for op in ops {
        let conf_tol = f64::from(confidence_updates + 1) * DELTA;
        match op {
            NetOp::Learn(s, a, r) | NetOp::Predict(s, a, r) => {
                let pf = grid_pattern::<f32, STATE, ACTION>(&s.0, &a.0, &r.0);
                let px = grid_pattern::<Fixed, STATE, ACTION>(&s.0, &a.0, &r.0);
                let exact = Exact::new(&pf);
                if let NetOp::Predict(..) = op {
                    let (cf, cx) = (f.predict(&pf, &gf), x.predict(&px, &gx));
                    if cf.winner == cx.winner {
                        let tol = choice_tol(gamma, exact.norms);
                        let d = (f64::from(cf.value) - f64::from(cx.value.to_f32())).abs();
                        assert!(d <= tol, "predict: T differs by {d} > {tol}");
                    } else {
                        let tol = contract(gamma, &exact, [0.0; 3], 0.0);
                        let target = SearchEnd::Predicted(winner_index(cx.winner));
                        assert!(
                            reaches(&f, params, &exact, Search::Prediction, target, &tol),
                            "predict: {cf:?} vs {cx:?} beyond a near-tie"
                        );
                        return;
                    }
                } else {
                    let before = f.clone();
                    let (of, ox) = (f.learn(&pf, &gf), x.learn(&px, &gx));
                    if !same_outcome(&of, &ox, conf_tol) {
                        let tol = contract(gamma, &exact, [0.0; 3], conf_tol);
                        let search = Search::Learning {
                            clock: u64::from(before.clock()),
                        };
                        let target = SearchEnd::of_core(&ox);
                        assert!(
                            reaches(&before, params, &exact, search, target, &tol),
                            "learn: {of:?} (f32) vs {ox:?} (I16F16) beyond a near-tie"
                        );
                        return;
                    }
                }
            }
            NetOp::PredictActions(s, valid) => {
                let valid = if set_ok::<ACTION>(valid.0) {
                    valid.0
                } else {
                    ActionSet::all(ACTION)
                };
                let w = network_winners(&mut f, &mut x, &s.0, valid);
                if !value_query_in_sync(&f, w, params, &s.0, valid) {
                    return;
                }
            }
            NetOp::EndStep => {
                f.end_step();
                x.end_step();
                confidence_updates += 1;
            }
            NetOp::Reinforce(j) => {
                f.reinforce(usize::from(*j) % CAP);
                x.reinforce(usize::from(*j) % CAP);
                confidence_updates += 1;
            }
            NetOp::Penalize(j) => {
                f.penalize(usize::from(*j) % CAP);
                x.penalize(usize::from(*j) % CAP);
                confidence_updates += 1;
            }
            NetOp::Prune => {
                let before = f.clone();
                if f.prune() != x.prune() {
                    assert!(
                        confidence_near_tie(&before, params, conf_tol),
                        "prune removed different nodes without a near-tie"
                    );
                    return;
                }
            }
        }
        let conf_tol = f64::from(confidence_updates + 1) * DELTA;
        compare_nets(&f, &x, conf_tol, true);
    }
}

/// Same outcome, the evicted confidence within `tol`.
fn same_outcome(a: &LearnOutcome, b: &LearnOutcome, tol: f64) -> bool {
    match (a, b) {
        (
            LearnOutcome::Evicted {
                index: i,
                confidence: c,
            },
            LearnOutcome::Evicted {
                index: j,
                confidence: d,
            },
        ) => i == j && (f64::from(*c) - f64::from(*d)).abs() <= tol,
        _ => a == b,
    }
}

fn next_of<'a>(op: &NextOp, state: Option<&'a [f32; STATE]>, valid: ActionSet) -> Next<'a> {
    match (op, state) {
        (NextOp::Continue(..), Some(state)) => Next::Continue { state, valid },
        (NextOp::Truncated(..), Some(state)) => Next::Truncated { state, valid },
        (NextOp::Failure, _) => Next::Failure,
        _ => Next::Success,
    }
}

/// The agent-level stream: TD-FALCON steps through both scalars.
pub fn run_td(config: &Config, seed: u64, ops: &[TdOp]) {
    let params = config.params();
    let mut f = TdFalcon::<f32, STATE, ACTION, CAP>::new(config);
    let mut x = TdFalcon::<Fixed, STATE, ACTION, CAP>::new(config);
    let mut rf = Pcg32::seed_from_u64(seed);
    let mut rx = rf.clone();
    let mut confidence_updates = 0u32;
    let mut reward_diff = 0.0f64;
    for op in ops {
        let TdOp::Step(s, valid, reward, next) = op else {
            f.end_trial();
            x.end_trial();
            assert_eq!(f.epsilon(), x.epsilon());
            continue;
        };
        let valid = if set_ok::<ACTION>(valid.0) {
            valid.0
        } else {
            ActionSet::all(ACTION)
        };
        let q_tol = reward_diff + DELTA + F32_SLACK;
        // The value query: same winners (or a near-tie), Q within tolerance.
        let w = (
            f.winners(&s.0, valid).expect("valid input"),
            x.winners(&s.0, valid).expect("valid input"),
        );
        if !value_query_in_sync(f.network(), w, params, &s.0, valid) {
            return;
        }
        let qf = f.q_values(&s.0, valid).unwrap();
        let qx = x.q_values(&s.0, valid).unwrap();
        for (a, (p, q)) in qf.iter().zip(&qx).enumerate() {
            if let (Some(p), Some(q)) = (p, q) {
                let d = (f64::from(*p) - f64::from(*q)).abs();
                assert!(d <= q_tol, "Q({a}) differs by {d} > {q_tol}");
            }
        }
        let q_near_tie = || {
            let v: Vec<f64> = qf.iter().flatten().map(|&q| f64::from(q)).collect();
            v.iter()
                .enumerate()
                .any(|(i, a)| v[i + 1..].iter().any(|b| (a - b).abs() <= 2.0 * q_tol))
        };
        let af = f.act(&s.0, valid, &mut rf).unwrap();
        let ax = x.act(&s.0, valid, &mut rx).unwrap();
        if af != ax || rf != rx {
            assert!(
                q_near_tie(),
                "act: {af} (f32) vs {ax} (I16F16) without a near-tie of Q"
            );
            return;
        }
        // The next state's value query.
        let (next_state, next_valid) = match next {
            NextOp::Continue(s2, v) | NextOp::Truncated(s2, v) => {
                let v = if set_ok::<ACTION>(v.0) {
                    v.0
                } else {
                    ActionSet::all(ACTION)
                };
                let w = (
                    f.winners(&s2.0, v).expect("valid input"),
                    x.winners(&s2.0, v).expect("valid input"),
                );
                if !value_query_in_sync(f.network(), w, params, &s2.0, v) {
                    return;
                }
                (Some(s2.0), v)
            }
            _ => (None, ActionSet::all(ACTION)),
        };
        let nf = next_of(next, next_state.as_ref(), next_valid);
        let nx = next_of(next, next_state.as_ref(), next_valid);
        let before_agent = f.clone();
        let before = before_agent.network();
        let repf = f.learn(reward.0, nf, &mut rf).unwrap();
        let repx = x.learn(reward.0, nx, &mut rx).unwrap();
        let dq = (f64::from(repf.q) - f64::from(repx.q)).abs();
        assert!(dq <= q_tol, "report Q differs by {dq} > {q_tol}");
        let q_new_tol = 3.0 * q_tol + 2.0 * DELTA;
        let dq_new = (f64::from(repf.q_new) - f64::from(repx.q_new)).abs();
        assert!(
            dq_new <= q_new_tol,
            "Q_new differs by {dq_new} > {q_new_tol}: {repf:?} vs {repx:?}"
        );
        let conf_tol = f64::from(confidence_updates + 1) * DELTA;
        if !same_outcome(&repf.outcome, &repx.outcome, conf_tol) {
            let pattern = grid_pattern::<f32, STATE, ACTION>(
                &s.0,
                &one_hot(af),
                &[repf.q_new, 1.0 - repf.q_new],
            );
            // The fixed run's Q_new (and so its reward channel) differs by up to dq_new, its
            // reward templates by up to reward_diff: the reward match and the redundancy
            // policy's value test on channel 3 get that much more room.
            let extra = 2.0 * (dq_new + reward_diff + DELTA);
            let exact = Exact::new(&pattern);
            let gamma = before.contribution().map(f64::from);
            let mut tol = contract(gamma, &exact, [0.0, 0.0, extra], conf_tol);
            // Each side presents its own Q_new: a perfect reward match on one side is none on
            // the other.
            tol.exact_inputs[2] = false;
            let search = Search::Learning {
                clock: u64::from(before.clock()),
            };
            let target = SearchEnd::of_core(&repx.outcome);
            let explained = reaches(before, params, &exact, search, target, &tol);
            if std::env::var_os("DIFF_DEBUG").is_some() {
                eprintln!(
                    "near-tie: {:?} vs {:?}, explained {explained}, q_new {} vs {}, nodes {:?}",
                    repf.outcome,
                    repx.outcome,
                    repf.q_new,
                    repx.q_new,
                    before.categories()
                );
            }
            assert!(
                explained,
                "TD learn: {:?} (f32) vs {:?} (I16F16) beyond a near-tie",
                repf.outcome, repx.outcome
            );
            return;
        }
        // A resonance reinforces, and every step decays.
        confidence_updates += 2;
        let conf_tol = f64::from(confidence_updates + 1) * DELTA;
        reward_diff = compare_nets(f.network(), x.network(), conf_tol, false);
        if f.next_action() != x.next_action() || rf != rx {
            // SARSA chose a' at s' from nearly tied Q values.
            let q2 = next_state.map(|s2| before_agent.q_values(&s2, next_valid).unwrap());
            let near = q2.is_some_and(|q| {
                let v: Vec<f64> = q.iter().flatten().map(|&q| f64::from(q)).collect();
                v.iter()
                    .enumerate()
                    .any(|(i, a)| v[i + 1..].iter().any(|b| (a - b).abs() <= 2.0 * q_tol))
            });
            assert!(near, "SARSA's a' differs without a near-tie");
            return;
        }
    }
}
