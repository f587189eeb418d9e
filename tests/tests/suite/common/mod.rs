//! Shared pieces of the conformance suite: the tolerance table and small helpers to run the
//! `f32` core (`falcon-core`) and the `f64` reference (`falcon-reference`) side by side, over the
//! engine of `falcon_reference::lockstep`.
//!
//! # Tolerance table
//!
//! Core and reference get the same inputs (minefield values are `f32`, widened exactly to `f64`)
//! and the same parameters (the core's `f32` values widened exactly,
//! [`falcon_reference::lockstep::reference_params`]). Every difference between them is therefore the
//! core's `f32` rounding, and each compared quantity has a tolerance sized from its computation.
//! u = 2⁻²⁴ ≈ 6e-8 is the unit roundoff of `f32`.
//!
//! | quantity | tolerance | why this size |
//! |---|---|---|
//! | choice value T_j (Eq. 1) | [`CHOICE_TOL`] = 1e-5 (the engine's `CHOICE_TOLERANCE`) | a sum of at most 25 terms times a cached inverse denominator 1/(α + \|w\|): relative error ≲ 27u ≈ 1.6e-6, and T ≤ 1. About 6× the bound. Also the near-tie margin: when the reference's two largest choice values are closer than this, a different winner is a documented near-tie. |
//! | match value m_k (Eq. 3) | `lockstep::MATCH_TOLERANCE` = 1e-5 (the engine applies it) | the core tests \|x ∧ w\| ≥ ρ·\|x\| on sums of at most 18 values: error ≲ 37u ≈ 2.2e-6 relative to \|x\|. A match this close to its vigilance is a near-tie. |
//! | Q value, Q_new, reward template | [`Q_TOL`] = 1e-5 | about four roundings per TD update (≈ 2.4e-7), propagated along bootstrapping chains (the cached Q and M are earlier estimates) but damped by α(1 − Q) and αγ; β = 1 learning only copies or takes minima. Measured at most 5e-7 over 3000 minefield trials (all agents, both rewards). 20× that. Two Q values closer than this are a near-tie of the greedy choice. |
//! | state and action templates | [`TEMPLATE_TOL`] = 0 with β = 1, else [`Q_TOL`] | with fast learning (β = 1) they are minima of inputs and copies of one-hot vectors: exact. With β < 1 every update (1 − β)w + β(x ∧ w) rounds about three times, and the errors add up over the updates of a node. R-FALCON's penalty reward template (r, 1 − r) has 1 − r rounded in `f32` (≤ u): it is a reward template, so [`Q_TOL`] applies. |
//! | confidence c_j (§8) | [`CONFIDENCE_TOL`] = 1e-4 | one or two roundings per step (decay c − δc every step, reinforce or penalize on some): the error grows like √N·u, worst case N·u. Measured at most 1.7e-6 after 50,000 steps. 1e-4 covers 1,600 steps of worst-case growth. Two eviction candidates this close are a near-tie. |
//! | ε (§6.3) | [`EPSILON_TOL`] = 1e-6 | one rounding per trial of ε − Δε: ≤ 3000·u·0.5 ≈ 1e-4 worst case; measured 6.5e-9 after 3000 trials. |
//!
//! Near-ties are real: the minefield's sonar readings are 1/k, so a state match of exactly
//! 1.2/6 = 0.2 = ρ̄₁ happens, and which side of ρ̄ it lands on is decided by rounding alone (in
//! either implementation). The engine's replay (`falcon_reference::lockstep::replay`) follows
//! the reference's search and names the decisions within these tolerances that lead to the
//! core's outcome; a mismatch it cannot explain is a discrepancy and fails the suite.

use falcon_core::{Category, Falcon, LearnOutcome, Params, Scalar, StepReport, TdFalcon};
use falcon_reference::RefNetwork;
use falcon_reference::lockstep::replay::{self, Search, SearchEnd};
use falcon_reference::lockstep::{self, Lockstep, NodeDiffs, Record, Tolerances};
use falcon_reference::{RefParams, RefTdAgent};

pub use falcon_reference::lockstep::{Then, widen_nodes, winner_index as winner};

/// Choice values; the near-tie margin of code competition.
pub const CHOICE_TOL: f64 = lockstep::CHOICE_TOLERANCE;
/// Q values, Q_new and reward templates.
pub const Q_TOL: f64 = lockstep::Q_TOLERANCE;
/// State and action templates (exact).
pub const TEMPLATE_TOL: f64 = 0.0;
/// Confidences.
pub const CONFIDENCE_TOL: f64 = lockstep::CONFIDENCE_TOLERANCE;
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
    lockstep::reference_params(p, capacity).expect("the reference mirrors these parameters")
}

/// A minefield-shaped state of `2 * sonar.len() + bearings` values: sonar readings, their
/// complements (computed in `f32`, as the task does) and a one-hot bearing.
pub fn minefield_state(sonar: &[f32], bearings: usize, bearing: usize) -> Vec<f32> {
    let mut s: Vec<f32> = sonar.to_vec();
    s.extend(sonar.iter().map(|v| 1.0 - v));
    s.extend(one_hot(bearings, bearing));
    s
}

/// Scalars (`f32` or `I16F16`, both exact in `f64`) widened to `f64`.
pub fn widen_scalars<T: Scalar>(v: &[T]) -> Vec<f64> {
    v.iter().map(|&x| f64::from(x.to_f32())).collect()
}

/// The reference adopts the core's nodes (after a documented near-tie).
pub fn adopt<const S: usize, const A: usize, const C: usize>(
    core: &Falcon<f32, S, A, C>,
    reference: &mut RefNetwork,
) {
    *reference.nodes_mut() = widen_nodes(core.categories());
}

/// Equal node counts; templates and confidences of index-aligned nodes within the tolerance
/// table (templates exact with fast learning, β = 1). Returns the largest differences.
pub fn check_nodes<const S: usize, const A: usize>(
    core: &[Category<f32, S, A>],
    reference: &RefNetwork,
) -> NodeDiffs {
    assert_eq!(core.len(), reference.len(), "node counts differ");
    let d = NodeDiffs::of(core, reference.nodes());
    let template_tol = if reference.params().beta.iter().all(|&b| b == 1.0) {
        TEMPLATE_TOL
    } else {
        Q_TOL
    };
    assert!(
        d.templates <= template_tol,
        "state/action templates differ by {:e}",
        d.templates
    );
    assert!(
        d.rewards <= Q_TOL,
        "reward templates differ by {:e}",
        d.rewards
    );
    assert!(
        d.confidences <= CONFIDENCE_TOL,
        "confidences differ by {:e}",
        d.confidences
    );
    d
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

/// A bare core network and a reference network fed the same presentations, with the
/// contribution parameters of the caller's choice (the agents' pairs are the engine's).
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

    /// Predicts on both sides and checks the winners (equal unless the engine's prediction
    /// replay explains the core's by a near-tie) and the choice values (within [`CHOICE_TOL`]
    /// when the winners agree). Returns the core's winner.
    pub fn predict(&mut self, state: &[f32], action: &[f32], reward: &[f32]) -> Option<usize> {
        let p = falcon_core::Pattern::<f32, S, A>::new(
            state,
            action,
            reward,
            falcon_core::InputPolicy::Reject,
        )
        .expect("valid inputs");
        let c = self.core.predict(&p, &self.gamma);
        let x = [widen(state), widen(action), widen(reward)];
        let x = [x[0].as_slice(), &x[1], &x[2]];
        let gamma = self.gamma.map(f64::from);
        let (w, t) = self.reference.predict(x[0], x[1], x[2], gamma);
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
            let why = replay::near_tie(
                &self.reference,
                x,
                gamma,
                Search::Prediction,
                SearchEnd::Predicted(core_winner),
                &Tolerances::F32_AGAINST_F64,
            );
            assert!(
                why.is_some(),
                "winners differ without a near-tie: core {core_winner:?}, reference {w:?}, \
                 reference choice values {t:?}"
            );
            self.tally.prediction_near_ties += 1;
        }
        core_winner
    }

    /// Learns on both sides and checks the outcomes (equal unless the engine's learning replay
    /// explains the core's by a near-tie, after which the reference adopts the core's nodes),
    /// the node counts and the templates.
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
        if SearchEnd::of_core(&c) != SearchEnd::of_reference(&r) {
            let x = [x[0].as_slice(), &x[1], &x[2]];
            let why = replay::near_tie(
                &before,
                x,
                gamma,
                Search::Learning { clock },
                SearchEnd::of_core(&c),
                &Tolerances::F32_AGAINST_F64,
            );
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
        let d = check_nodes(self.core.categories(), &self.reference);
        let tally = &mut self.tally;
        tally.max_template_diff = tally.max_template_diff.max(d.templates);
        tally.max_reward_diff = tally.max_reward_diff.max(d.rewards);
        tally.max_confidence_diff = tally.max_confidence_diff.max(d.confidences);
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

/// A core TD-FALCON agent and the reference agent in the engine's lockstep, checked after every
/// call: nothing unexplained, Q in [0, 1], at most `C` well-formed nodes, templates within the
/// tolerance table, ε within [`EPSILON_TOL`].
#[derive(Debug)]
pub struct TdPair<const S: usize, const A: usize, const C: usize> {
    lock: Lockstep<lockstep::TdPair<S, A, C>>,
}

impl<const S: usize, const A: usize, const C: usize> TdPair<S, A, C> {
    /// Both agents, fresh, with generators seeded by `seed`.
    pub fn new(params: &Params, seed: u64) -> Self {
        let pair = lockstep::TdPair::new(params).expect("the reference mirrors these parameters");
        let mut lock = Lockstep::new(pair, seed, false);
        lock.begin_trial(0.0);
        Self { lock }
    }

    /// The core agent.
    pub fn core(&self) -> &TdFalcon<f32, S, A, C> {
        self.lock.pair().core()
    }

    /// The reference agent.
    pub fn reference(&self) -> &RefTdAgent {
        self.lock.pair().reference()
    }

    /// What was compared so far.
    pub fn record(&self) -> &Record {
        self.lock.record()
    }

    fn check(&self, what: &str) {
        let r = self.lock.record();
        assert_eq!(r.unexplained, 0, "{what}: {:#?}", r.first_unexplained);
    }

    /// Both agents act in `state`; returns the core's action (which the reference follows).
    pub fn act(&mut self, state: &[f32], valid: u8) -> usize {
        let a = self.lock.act(state, valid);
        self.check("act");
        a
    }

    /// Both agents learn the outcome of the last move.
    pub fn learn(&mut self, reward: f32, then: Then<'_>) -> StepReport {
        let report = self.lock.learn(reward, then);
        self.check("learn");
        assert!(
            (0.0..=1.0).contains(&report.q_new),
            "Q_new = {}",
            report.q_new
        );
        let net = self.core().network();
        assert!(net.len() <= C);
        assert!(net.categories().iter().all(Category::is_well_formed));
        check_nodes(net.categories(), self.reference().network());
        report
    }

    /// Both agents end the trial; ε must agree within [`EPSILON_TOL`].
    pub fn end_trial(&mut self) {
        self.lock.end_trial();
        let d = (f64::from(self.core().epsilon()) - self.reference().epsilon()).abs();
        assert!(d <= EPSILON_TOL, "epsilon differs by {d:e}");
        self.lock.begin_trial(0.0);
    }
}
