//! Shared pieces of the conformance suite: the tolerance table and small helpers to run the
//! `f32` core (`falcon-core`) and the `f64` reference (`host_sim::reference`) side by side.
//!
//! # Tolerance table
//!
//! Core and reference get the same inputs (minefield values are `f32`, widened exactly to `f64`)
//! and the same parameters (the core's `f32` values widened exactly,
//! [`host_sim::compare::reference_params`]). Every difference between them is therefore the
//! core's `f32` rounding, and each compared quantity has a tolerance sized from its computation.
//! u = 2⁻²⁴ ≈ 6e-8 is the unit roundoff of `f32`.
//!
//! | quantity | tolerance | why this size |
//! |---|---|---|
//! | choice value T_j (Eq. 1) | [`CHOICE_TOL`] = 1e-5 | a sum of at most 25 terms times a cached inverse denominator 1/(α + \|w\|): relative error ≲ 27u ≈ 1.6e-6, and T ≤ 1. About 6× the bound. Also the near-tie margin: when the reference's two largest choice values are closer than this, a different winner is a documented near-tie. |
//! | match value m_k (Eq. 3) | [`MATCH_TOL`] = 1e-5 | the core tests \|x ∧ w\| ≥ ρ·\|x\| on sums of at most 18 values: error ≲ 37u ≈ 2.2e-6 relative to \|x\|. A match this close to its vigilance is a near-tie. |
//! | Q value, Q_new, reward template | [`Q_TOL`] = 1e-5 | about four roundings per TD update (≈ 2.4e-7), propagated along bootstrapping chains (the cached Q and M are earlier estimates) but damped by α(1 − Q) and αγ; β = 1 learning only copies or takes minima. Measured at most 5e-7 over 3000 minefield trials (all agents, both rewards). 20× that. Two Q values closer than this are a near-tie of the greedy choice. |
//! | state and action templates | [`TEMPLATE_TOL`] = 0 with β = 1, else [`Q_TOL`] | with fast learning (β = 1) they are minima of inputs and copies of one-hot vectors: exact. With β < 1 every update (1 − β)w + β(x ∧ w) rounds about three times, and the errors add up over the updates of a node. R-FALCON's penalty reward template (r, 1 − r) has 1 − r rounded in `f32` (≤ u): it is a reward template, so [`Q_TOL`] applies. |
//! | confidence c_j (§8) | [`CONFIDENCE_TOL`] = 1e-4 | one or two roundings per step (decay c − δc every step, reinforce or penalize on some): the error grows like √N·u, worst case N·u. Measured at most 1.7e-6 after 50,000 steps. 1e-4 covers 1,600 steps of worst-case growth. Two eviction candidates this close are a near-tie. |
//! | ε (§6.3) | [`EPSILON_TOL`] = 1e-6 | one rounding per trial of ε − Δε: ≤ 3000·u·0.5 ≈ 1e-4 worst case; measured 6.5e-9 after 3000 trials. |
//!
//! Near-ties are real: the minefield's sonar readings are 1/k, so a state match of exactly
//! 1.2/6 = 0.2 = ρ̄₁ happens, and which side of ρ̄ it lands on is decided by rounding alone (in
//! either implementation). [`host_sim::compare::learning_near_tie`] follows the reference's
//! learning search and names the first decision within these tolerances; a mismatch it cannot
//! explain is a discrepancy and fails the suite.

#![allow(dead_code)]

use falcon_core::{Category, Falcon, LearnOutcome, Params, Scalar, Winner};
use host_sim::compare;
use host_sim::reference::{RefLearnOutcome, RefNetwork, RefNode, RefParams};

/// Choice values; the near-tie margin of code competition.
pub const CHOICE_TOL: f64 = 1e-5;
/// Match values against vigilances.
pub const MATCH_TOL: f64 = 1e-5;
/// Q values, Q_new and reward templates.
pub const Q_TOL: f64 = 1e-5;
/// State and action templates (exact).
pub const TEMPLATE_TOL: f64 = 0.0;
/// Confidences.
pub const CONFIDENCE_TOL: f64 = 1e-4;
/// ε after up to 3000 trials.
pub const EPSILON_TOL: f64 = 1e-6;

/// `f32` values widened to `f64`.
pub fn widen(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| f64::from(x)).collect()
}

/// The one-hot vector of `a` among `n`.
pub fn one_hot(n: usize, a: usize) -> Vec<f32> {
    let mut v = vec![0.0; n];
    v[a] = 1.0;
    v
}

/// The reference's parameters for the core's (panics on what it cannot mirror).
pub fn ref_params(p: &Params, capacity: usize) -> RefParams {
    compare::reference_params(p, capacity).expect("the reference mirrors these parameters")
}

/// A minefield-shaped state of `2 * sonar.len() + bearings` values: sonar readings, their
/// complements (computed in `f32`, as the task does) and a one-hot bearing.
pub fn minefield_state(sonar: &[f32], bearings: usize, bearing: usize) -> Vec<f32> {
    let mut s: Vec<f32> = sonar.to_vec();
    s.extend(sonar.iter().map(|v| 1.0 - v));
    s.extend(one_hot(bearings, bearing));
    s
}

/// The node index a core outcome names, with its kind, comparable with [`ref_outcome`].
pub fn core_outcome(o: &LearnOutcome) -> (&'static str, Option<usize>) {
    match *o {
        LearnOutcome::Resonated { index } => ("resonated", Some(index)),
        LearnOutcome::Committed { index } => ("committed", Some(index)),
        LearnOutcome::Evicted { index, .. } => ("evicted", Some(index)),
        LearnOutcome::Overwritten { index } => ("overwritten", Some(index)),
        LearnOutcome::Dropped => ("dropped", None),
        LearnOutcome::Merged { index } => ("merged", Some(index)),
    }
}

/// The reference's outcome in the form of [`core_outcome`].
pub fn ref_outcome(o: &RefLearnOutcome) -> (&'static str, Option<usize>) {
    match *o {
        RefLearnOutcome::Resonated(j) => ("resonated", Some(j)),
        RefLearnOutcome::Committed(j) => ("committed", Some(j)),
        RefLearnOutcome::Evicted { index, .. } => ("evicted", Some(index)),
        RefLearnOutcome::Overwritten(j) => ("overwritten", Some(j)),
        RefLearnOutcome::Dropped => ("dropped", None),
        RefLearnOutcome::Merged(j) => ("merged", Some(j)),
    }
}

/// A winner as `Option<usize>` (`None` = uncommitted).
pub fn winner(w: Winner) -> Option<usize> {
    match w {
        Winner::Committed(j) => Some(j),
        Winner::Uncommitted => None,
    }
}

/// Scalars (`f32` or `I16F16`, both exact in `f64`) widened to `f64`.
pub fn widen_scalars<T: Scalar>(v: &[T]) -> Vec<f64> {
    v.iter().map(|&x| f64::from(x.to_f32())).collect()
}

pub use compare::widen_nodes;

/// The reference adopts the core's nodes (after a documented near-tie).
pub fn adopt<const S: usize, const A: usize, const C: usize>(
    core: &Falcon<f32, S, A, C>,
    reference: &mut RefNetwork,
) {
    *reference.nodes_mut() = widen_nodes(core.categories());
}

/// Largest differences between index-aligned nodes: (state and action templates, reward
/// templates, confidences). Panics if the node counts differ.
pub fn node_diffs<const S: usize, const A: usize>(
    core: &[Category<f32, S, A>],
    reference: &[RefNode],
) -> (f64, f64, f64) {
    assert_eq!(core.len(), reference.len(), "node counts differ");
    let d = |a: &[f32], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(&x, &y)| (f64::from(x) - y).abs())
            .fold(0.0, f64::max)
    };
    let mut out = (0.0f64, 0.0f64, 0.0f64);
    for (n, r) in core.iter().zip(reference) {
        out.0 = out
            .0
            .max(d(n.state_template(), &r.state))
            .max(d(n.action_template(), &r.action));
        out.1 = out.1.max(d(n.reward_template(), &r.reward));
        out.2 = out.2.max((f64::from(n.confidence()) - r.confidence).abs());
    }
    out
}

/// Equal node counts; templates and confidences of index-aligned nodes within the tolerance
/// table (templates exact with fast learning, β = 1). Returns the largest differences, as
/// [`node_diffs`].
pub fn check_nodes<const S: usize, const A: usize>(
    core: &[Category<f32, S, A>],
    reference: &RefNetwork,
) -> (f64, f64, f64) {
    assert_eq!(core.len(), reference.len(), "node counts differ");
    let (t, r, c) = node_diffs(core, reference.nodes());
    let template_tol = if reference.params().beta.iter().all(|&b| b == 1.0) {
        TEMPLATE_TOL
    } else {
        Q_TOL
    };
    assert!(t <= template_tol, "state/action templates differ by {t:e}");
    assert!(r <= Q_TOL, "reward templates differ by {r:e}");
    assert!(c <= CONFIDENCE_TOL, "confidences differ by {c:e}");
    (t, r, c)
}

/// The gap between the two largest values (infinite with fewer than two).
pub fn top_two_margin(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(|a, b| b.total_cmp(a));
    if v.len() < 2 {
        f64::INFINITY
    } else {
        v[0] - v[1]
    }
}

/// Counters of a side-by-side network run.
#[derive(Debug, Default, Clone, Copy)]
pub struct Tally {
    /// Predictions compared.
    pub predictions: u64,
    /// Predictions whose winners differed at a near-tie.
    pub prediction_near_ties: u64,
    /// Learning presentations compared.
    pub presentations: u64,
    /// Presentations whose outcomes differed at a near-tie (the reference then adopted the
    /// core's nodes).
    pub learn_near_ties: u64,
    /// Largest choice-value difference with the same winner.
    pub max_choice_diff: f64,
    /// Largest reward-template difference.
    pub max_reward_diff: f64,
    /// Largest state/action template difference.
    pub max_template_diff: f64,
    /// Largest confidence difference.
    pub max_confidence_diff: f64,
}

/// A core network and a reference network fed the same presentations.
#[derive(Debug, Clone)]
pub struct NetPair<const S: usize, const A: usize, const C: usize> {
    /// The core.
    pub core: Falcon<f32, S, A, C>,
    /// The reference.
    pub reference: RefNetwork,
    /// Contribution parameters of the presentations.
    pub gamma: [f32; 3],
    /// What was compared so far.
    pub tally: Tally,
}

impl<const S: usize, const A: usize, const C: usize> NetPair<S, A, C> {
    /// Both networks, empty, with the parameters `params` and the choice channels `gamma`.
    pub fn new(params: &Params, gamma: [f32; 3]) -> Self {
        let config = params.check().expect("valid parameters");
        Self {
            core: Falcon::new(&config),
            reference: RefNetwork::new([S, A, 2], ref_params(params, C)),
            gamma,
            tally: Tally::default(),
        }
    }

    /// Predicts on both sides and checks the winners (equal unless near-tie) and the choice
    /// values (within [`CHOICE_TOL`] when the winners agree). Returns the core's winner.
    pub fn predict(&mut self, state: &[f32], action: &[f32], reward: &[f32]) -> Option<usize> {
        let p = falcon_core::Pattern::<f32, S, A>::new(
            state,
            action,
            reward,
            falcon_core::InputPolicy::Reject,
        )
        .expect("valid inputs");
        let c = self.core.predict(&p, &self.gamma);
        let (w, t) = self.reference.predict(
            &widen(state),
            &widen(action),
            &widen(reward),
            self.gamma.map(f64::from),
        );
        self.tally.predictions += 1;
        let core_winner = winner(c.winner);
        if core_winner == w {
            let rt = w.map_or(t[t.len() - 1], |j| t[j]);
            let diff = (f64::from(c.value) - rt).abs();
            assert!(
                diff <= CHOICE_TOL,
                "choice value {} against {rt}: {diff:e}",
                c.value
            );
            self.tally.max_choice_diff = self.tally.max_choice_diff.max(diff);
        } else {
            let margin = top_two_margin(&t);
            assert!(
                margin < CHOICE_TOL,
                "winners differ without a near-tie: core {core_winner:?}, reference {w:?}, \
                 reference choice values {t:?}"
            );
            self.tally.prediction_near_ties += 1;
        }
        core_winner
    }

    /// Learns on both sides and checks the outcomes (equal unless a documented near-tie, after
    /// which the reference adopts the core's nodes), the node counts and the templates.
    pub fn learn(&mut self, state: &[f32], action: &[f32], reward: &[f32]) -> LearnOutcome {
        let p = falcon_core::Pattern::<f32, S, A>::new(
            state,
            action,
            reward,
            falcon_core::InputPolicy::Reject,
        )
        .expect("valid inputs");
        let before = self.reference.clone();
        let clock = self.reference.step_clock();
        let c = self.core.learn(&p, &self.gamma);
        let x = [widen(state), widen(action), widen(reward)];
        let gamma = self.gamma.map(f64::from);
        let r = self.reference.learn(&x[0], &x[1], &x[2], gamma);
        self.tally.presentations += 1;
        if core_outcome(&c) != ref_outcome(&r) {
            let target = compare::SearchEnd::of_core(&c);
            let x = [x[0].as_slice(), &x[1], &x[2]];
            let why = compare::learning_near_tie(&before, x, gamma, clock, target);
            assert!(
                why.is_some(),
                "learning outcomes differ without a near-tie: core {c:?}, reference {r:?}, \
                 pattern {x:?}"
            );
            self.tally.learn_near_ties += 1;
            adopt(&self.core, &mut self.reference);
        }
        self.check_nodes();
        c
    }

    /// Ends a step on both sides.
    pub fn end_step(&mut self) {
        self.core.end_step();
        self.reference.end_step();
    }

    /// Node counts equal; templates and confidences within tolerance.
    pub fn check_nodes(&mut self) {
        let (t, r, c) = check_nodes(self.core.categories(), &self.reference);
        let tally = &mut self.tally;
        tally.max_template_diff = tally.max_template_diff.max(t);
        tally.max_reward_diff = tally.max_reward_diff.max(r);
        tally.max_confidence_diff = tally.max_confidence_diff.max(c);
    }
}

/// A tiny deterministic generator for scripted streams (not the agents' protocol generator).
#[derive(Debug, Clone)]
pub struct Script(u64);

impl Script {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// The next 32 random bits (xorshift64*).
    pub fn next_u32(&mut self) -> u32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 32) as u32
    }

    /// A value in `[0, 1)`.
    pub fn unit(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 / 16_777_216.0
    }

    /// An index below `n`.
    pub fn below(&mut self, n: usize) -> usize {
        ((u64::from(self.next_u32()) * n as u64) >> 32) as usize
    }

    /// A sonar-like reading 1/k, k in 1..=16, the values the minefield produces.
    pub fn sonar(&mut self) -> f32 {
        1.0 / (1 + self.below(16)) as f32
    }
}

/// What followed a TD step, for [`TdPair::learn`].
#[derive(Debug, Clone, Copy)]
pub enum Then<'a> {
    /// The trial goes on in this state with these valid actions (bit mask).
    Continue(&'a [f32], u8),
    /// The trial was cut off in this state.
    Truncated(&'a [f32], u8),
    /// The target.
    Success,
    /// A mine.
    Failure,
}

/// Counters of a side-by-side TD agent run.
#[derive(Debug, Default, Clone, Copy)]
pub struct TdTally {
    /// Moves.
    pub steps: u64,
    /// Moves whose actions differed at a near-tie (the reference then followed the core).
    pub action_near_ties: u64,
    /// Value queries whose winners differed at a near-tie.
    pub winner_near_ties: u64,
    /// Learning presentations whose outcomes differed at a near-tie.
    pub learn_near_ties: u64,
    /// Largest Q difference (same winner).
    pub max_q_diff: f64,
    /// Largest Q_new difference (steps without a near-tie).
    pub max_q_new_diff: f64,
}

/// A core TD-FALCON agent and the reference agent, each with its own generator of the same seed.
#[derive(Debug, Clone)]
pub struct TdPair<const S: usize, const A: usize, const C: usize> {
    /// The core agent.
    pub core: falcon_core::TdFalcon<f32, S, A, C>,
    /// The reference agent.
    pub reference: host_sim::reference::RefTdAgent,
    /// The core's generator.
    pub rng_core: rand_pcg::Pcg32,
    /// The reference's generator.
    pub rng_ref: rand_pcg::Pcg32,
    /// What was compared so far.
    pub tally: TdTally,
    state: Vec<f32>,
    tie: bool,
}

impl<const S: usize, const A: usize, const C: usize> TdPair<S, A, C> {
    /// Both agents, fresh, with generators seeded by `seed`.
    pub fn new(params: &Params, seed: u64) -> Self {
        use rand_core::SeedableRng;
        let config = params.check().expect("valid parameters");
        Self {
            core: falcon_core::TdFalcon::new(&config),
            reference: host_sim::reference::RefTdAgent::new(ref_params(params, C), S, A),
            rng_core: rand_pcg::Pcg32::seed_from_u64(seed),
            rng_ref: rand_pcg::Pcg32::seed_from_u64(seed),
            tally: TdTally::default(),
            state: Vec::new(),
            tie: false,
        }
    }

    /// Compares the value query of `state` on both sides; returns whether it had a near-tie.
    pub fn check_values(&mut self, state: &[f32], valid: u8) -> bool {
        let set = falcon_core::ActionSet::from_mask(u32::from(valid));
        let choices = self.core.winners(state, set).expect("valid input");
        let q = self.core.q_values(state, set).expect("valid input");
        let s = widen(state);
        let gamma = self.reference.params().gamma;
        let mut tie = false;
        for (a, rq, rw) in self.reference.q_values(&s, valid) {
            let cq = q[a].expect("valid on both sides");
            assert!((0.0..=1.0).contains(&cq), "Q = {cq} outside [0, 1]");
            let c = choices[a].expect("valid on both sides");
            if winner(c.winner) == rw {
                let d = (f64::from(cq) - rq).abs();
                assert!(d <= Q_TOL, "Q({a}) = {cq} against {rq}");
                self.tally.max_q_diff = self.tally.max_q_diff.max(d);
            } else {
                let mut x2 = vec![0.0; A];
                x2[a] = 1.0;
                let (_, t) = self
                    .reference
                    .network()
                    .predict(&s, &x2, &[1.0, 1.0], gamma);
                let margin = top_two_margin(&t);
                assert!(
                    margin < CHOICE_TOL,
                    "value winners of action {a} differ without a near-tie: core {:?}, \
                     reference {rw:?}, choice values {t:?}",
                    c.winner
                );
                self.tally.winner_near_ties += 1;
                tie = true;
            }
        }
        tie
    }

    /// Both agents act in `state`; returns the core's action (which the reference follows).
    pub fn act(&mut self, state: &[f32], valid: u8) -> usize {
        self.tie = self.check_values(state, valid);
        let set = falcon_core::ActionSet::from_mask(u32::from(valid));
        let a = self
            .core
            .act(state, set, &mut self.rng_core)
            .expect("valid input");
        let b = self.reference.act(&widen(state), valid, &mut self.rng_ref);
        self.tally.steps += 1;
        if a != b {
            let values: Vec<f64> = self
                .reference
                .q_values(&widen(state), valid)
                .iter()
                .map(|e| e.1)
                .collect();
            let margin = top_two_margin(&values);
            assert!(
                self.tie || margin < Q_TOL,
                "actions differ without a near-tie: core {a}, reference {b}, values {values:?}"
            );
            self.tally.action_near_ties += 1;
            self.tie = true;
            self.reference.override_action(a);
        }
        if self.rng_core != self.rng_ref {
            self.rng_ref = self.rng_core.clone();
        }
        self.state = state.to_vec();
        a
    }

    /// Both agents learn the outcome of the last move.
    pub fn learn(&mut self, reward: f32, then: Then<'_>) -> falcon_core::StepReport {
        use falcon_core::{ActionSet, Next};
        use host_sim::reference::RefNext;
        let set = |v: u8| ActionSet::from_mask(u32::from(v));
        let next_state = match then {
            Then::Continue(s, v) | Then::Truncated(s, v) => Some((widen(s), s, v)),
            _ => None,
        };
        if let Some((_, s, v)) = &next_state {
            self.tie |= self.check_values(s, *v);
        }
        let (next, ref_next) = match (then, &next_state) {
            (Then::Continue(s, v), Some((w, _, _))) => (
                Next::Continue {
                    state: s,
                    valid: set(v),
                },
                RefNext::Continue { state: w, valid: v },
            ),
            (Then::Truncated(s, v), Some((w, _, _))) => (
                Next::Truncated {
                    state: s,
                    valid: set(v),
                },
                RefNext::Truncated { state: w, valid: v },
            ),
            (Then::Success, _) => (Next::Success, RefNext::Success),
            _ => (Next::Failure, RefNext::Failure),
        };
        let before = self.reference.network().clone();
        let clock = before.step_clock();
        let c = self
            .core
            .learn(reward, next, &mut self.rng_core)
            .expect("valid input");
        let r = self
            .reference
            .learn(f64::from(reward), ref_next, &mut self.rng_ref);
        assert!((0.0..=1.0).contains(&c.q_new), "Q_new = {}", c.q_new);
        if !self.tie {
            let d = (f64::from(c.q_new) - r.q_new).abs();
            assert!(d <= Q_TOL, "Q_new {} against {}", c.q_new, r.q_new);
            self.tally.max_q_new_diff = self.tally.max_q_new_diff.max(d);
        }
        let x1 = widen(&self.state);
        let mut x2 = vec![0.0; A];
        x2[c.action] = 1.0;
        let x3 = [r.q_new, 1.0 - r.q_new];
        let gamma = self.reference.params().gamma;
        if core_outcome(&c.outcome) != ref_outcome(&r.outcome) {
            let target = compare::SearchEnd::of_core(&c.outcome);
            let why = compare::learning_near_tie(&before, [&x1, &x2, &x3], gamma, clock, target);
            assert!(
                why.is_some() || self.tie,
                "learning outcomes differ without a near-tie: core {:?}, reference {:?}",
                c.outcome,
                r.outcome
            );
            self.tally.learn_near_ties += 1;
            self.tie = true;
        }
        if self.tie {
            *self.reference.network_mut().nodes_mut() =
                widen_nodes(self.core.network().categories());
        }
        if self.rng_core != self.rng_ref {
            self.rng_ref = self.rng_core.clone();
        }
        let net = self.core.network();
        assert!(net.len() <= C);
        assert!(net.categories().iter().all(Category::is_well_formed));
        check_nodes(net.categories(), self.reference.network());
        self.tie = false;
        c
    }

    /// Both agents end the trial; ε must agree within [`EPSILON_TOL`].
    pub fn end_trial(&mut self) {
        self.core.end_trial();
        self.reference.end_trial();
        let d = (f64::from(self.core.epsilon()) - self.reference.epsilon()).abs();
        assert!(d <= EPSILON_TOL, "epsilon differs by {d:e}");
        self.reference.set_epsilon(f64::from(self.core.epsilon()));
    }
}
