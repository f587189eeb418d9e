//! The lockstep engine: the optimized `f32` core against the `f64` reference, step by step on
//! the same stream, every difference classified as rounding (a near-tie) or a discrepancy.
//!
//! - [`tolerance`]: how far apart the compared values may be.
//! - [`translate`]: the core's parameters as the reference's, the core's nodes as reference nodes.
//! - [`replay`]: the near-tie replay of a prediction or a learning search.
//! - [`Lockstep`]: the engine, over a [`Pair`] of agents: [`TdPair`] or [`ReactivePair`].
//! - [`Record`]: what a run compared and found.
//! - [`minefield`]: whole minefield trials in lockstep (what `host-sim compare` runs).
//!
//! The conformance tests drive [`Lockstep`] with scripted streams and assert that nothing is
//! unexplained; the fuzz target that compares the fixed-point core with the `f32` core uses
//! [`replay`] with its own [`Tolerances`].
//!
//! # Lockstep design
//!
//! - **One world.** Both agents see every state; the world executes the **core's** action.
//!   [`minefield::run`] plays minefield trials this way; a test drives a [`Lockstep`] with any
//!   stream of states it likes.
//! - **Two generators.** Core and reference each own a `Pcg32::seed_from_u64(agent seed)`. The
//!   random-number protocol (`falcon_core::policy`, mirrored by [`crate::policy`]) makes them
//!   draw identically while their decisions agree. After every `act` and every `learn` the two
//!   generator states are compared; if they differ (the two sides drew a different number of
//!   values, e.g. one saw an exact Q tie and the other did not) the reference's generator is
//!   replaced by a copy of the core's and the event is counted (`rng_resyncs`).
//! - **ε.** The ε schedule is computed by both sides (`f32` and `f64`); at the start of every
//!   trial their difference is recorded (`max_epsilon_diff`) and the reference is then given the
//!   core's ε, so that the ε-greedy test `u < ε` compares the same threshold on both sides (a
//!   24-bit draw landing between the two roundings of ε is not a difference of the network).
//! - **Before every move** the value query of the state is made on both sides without side
//!   effects: for TD-FALCON, per valid action, the prediction winner (core
//!   `Falcon::predict_actions`, reference `RefNetwork::predict`), its choice value and Q
//!   (`TdFalcon::q_values`, `RefTdAgent::q_values`); for R-FALCON, the winner of the state-only
//!   competition and its action-template readout (the values Eq. 5 chooses by). A different
//!   winner is a *near-tie* when the prediction replay ([`replay`]) reaches the core's winner by
//!   turning decisions within the tolerances only (choice values within [`CHOICE_TOLERANCE`]:
//!   the `f32` rounding of the choice sums may legitimately order two nodes the other way);
//!   otherwise it is a real winner mismatch.
//! - **The move.** Both agents `act`. If their actions differ, the divergence is recorded (a
//!   near-tie when the reference's two largest Q values differ by less than [`Q_TOLERANCE`] or a
//!   winner of the step was a near-tie) and the reference is made to follow the core
//!   (`override_action`, which recomputes its cached Q(s, a)), so both keep learning the same
//!   experience.
//! - **The TD target.** Before learning, the value query of the next state (what the next-state
//!   value M reads) is compared the same way.
//! - **Learning.** Both agents `learn` the step; their learning outcomes (resonance with node j,
//!   commit, eviction, overwrite, drop; for R-FALCON also reward or penalty) and Q_new are
//!   compared, then the node counts, every template value and every confidence (beyond
//!   [`Q_TOLERANCE`] or [`CONFIDENCE_TOLERANCE`]: a `Weights` divergence).
//! - **Near-ties in learning.** A learning search can legitimately end differently when one of
//!   its decisions sits on a knife edge: two choice values within [`CHOICE_TOLERANCE`], a match
//!   value within [`MATCH_TOLERANCE`] of a vigilance (baseline or raised by match tracking), or
//!   two eviction candidates whose confidences are within [`CONFIDENCE_TOLERANCE`]. The minefield
//!   makes such exact ties common: sonar readings are 1/k, so a state match of exactly 1.2/6 =
//!   0.2 = ρ̄ happens, and which side of ρ̄ it falls on is decided by rounding alone.
//!   The learning replay ([`replay`]) follows the reference's search on its network before
//!   learning and checks that the core's outcome is reachable by turning such knife-edge
//!   decisions only; if it is, the mismatch is a near-tie. A mismatch it cannot explain is *unexplained*: a discrepancy
//!   between the implementations.
//! - **Re-synchronization.** After a step with any near-tie (a winner, the action, the TD target
//!   or the learning search), the reference adopts the core's nodes (widened to `f64`, counted in
//!   `node_resyncs`), so that the comparison goes on from a common state and later differences
//!   measure rounding, not the consequences of one knife-edge decision. `strict` turns this off.
//!   Nothing is re-synchronized after an unexplained mismatch.
//!
//! The first disagreement of any kind (winner, action, learning outcome, node count, weights) is
//! the *first divergence*, with the near-tie that explains it, if any; `first_unexplained` is the
//! first one without. The counters say how many of each kind there were. With `strict`, a
//! near-tie leaves the networks different, and later differences are its consequences.
//!
//!
//! Tolerances and the replay are documented in [`tolerance`] and [`replay`].

pub mod minefield;
mod pair;
mod reactive;
mod record;
pub mod replay;
mod td;
pub mod tolerance;
pub mod translate;

use rand_core::SeedableRng;
use rand_pcg::Pcg32;

pub use pair::{Agents, Pair, Then, winner_index};
pub use reactive::ReactivePair;
pub use record::{Divergence, DivergenceKind, Record};
pub use td::TdPair;
pub use tolerance::{
    CHOICE_TOLERANCE, CONFIDENCE_TOLERANCE, MATCH_TOLERANCE, OVERLAP_TOLERANCE, Q_TOLERANCE,
    Tolerances,
};
pub use translate::{NodeDiffs, Unsupported, reference_params, widen_nodes};

use record::{Query, top_two_margin};

/// Why a lockstep run could not start or go on.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// The core refuses the parameters.
    Params(falcon_core::ParamError),
    /// The reference cannot mirror a parameter.
    Unsupported(Unsupported),
    /// The minefield refuses its configuration.
    Field(falcon_tasks::minefield::ConfigError),
    /// The minefield refused a move.
    Step(falcon_tasks::minefield::StepError),
}

impl core::fmt::Display for Error {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Params(e) => write!(f, "parameters: {e}"),
            Self::Unsupported(e) => write!(f, "{e}"),
            Self::Field(e) => write!(f, "minefield: {e}"),
            Self::Step(e) => write!(f, "minefield step: {e:?}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<Unsupported> for Error {
    fn from(e: Unsupported) -> Self {
        Self::Unsupported(e)
    }
}

/// The step in progress: what [`Lockstep::act`] found, for [`Lockstep::learn`].
#[derive(Debug)]
struct Move {
    query: Query,
    /// The first near-tie of the step (a winner, the action, the TD target or the search).
    tie: Option<String>,
    actions: (Option<usize>, Option<usize>),
}

/// The engine: a [`Pair`] of agents, one generator per side seeded alike, and the [`Record`]
/// of what was compared (see the module docs for the protocol).
///
/// A run is `begin_trial`, then `act` and `learn` per move, then `end_trial`, as for the agents
/// themselves; the caller plays the world with the core's actions.
#[derive(Debug)]
pub struct Lockstep<P> {
    pair: P,
    rng_core: Pcg32,
    rng_ref: Pcg32,
    record: Record,
    strict: bool,
    trial: u32,
    step: u32,
    current: Option<Move>,
}

impl<P: Pair> Lockstep<P> {
    /// The engine over `pair`, both generators `Pcg32::seed_from_u64(seed)`; `strict` never
    /// re-synchronizes the reference after a near-tie.
    pub fn new(pair: P, seed: u64, strict: bool) -> Self {
        Self {
            pair,
            rng_core: Pcg32::seed_from_u64(seed),
            rng_ref: Pcg32::seed_from_u64(seed),
            record: Record::default(),
            strict,
            trial: 0,
            step: 0,
            current: None,
        }
    }

    /// The pair of agents.
    pub fn pair(&self) -> &P {
        &self.pair
    }

    /// What was compared so far.
    pub fn record(&self) -> &Record {
        &self.record
    }

    /// Starts a trial (R-FALCON remembers `start_reward`); records the ε difference and gives
    /// the reference the core's ε.
    pub fn begin_trial(&mut self, start_reward: f32) {
        self.trial += 1;
        self.step = 0;
        let d = self.pair.begin_trial(start_reward);
        self.record.max_epsilon_diff = self.record.max_epsilon_diff.max(d);
    }

    /// Both agents act in `state` with the valid actions `valid` (a bit mask), after the value
    /// query of the state is compared; returns the core's action, which the reference follows.
    pub fn act(&mut self, state: &[f32], valid: u8) -> usize {
        self.step += 1;
        let at = (self.trial, self.step);
        let query = self.pair.query(state, valid, "");
        let t = &mut self.record;
        let mut tie = t.absorb_query(&query, at);
        let (a_core, a_ref) = self
            .pair
            .act(state, valid, &mut self.rng_core, &mut self.rng_ref);
        t.steps += 1;
        let actions = (Some(a_core), Some(a_ref));
        if a_core != a_ref {
            t.action_disagreements += 1;
            let q_margin = top_two_margin(query.reference_values.iter().flatten().copied());
            let near = match (q_margin, &tie) {
                (Some(m), _) if m < Q_TOLERANCE => {
                    Some(format!("the two largest values differ by {m:.3e}"))
                }
                (_, Some(why)) => Some(format!("a prediction at this step: {why}")),
                _ => None,
            };
            if near.is_some() {
                t.action_near_ties += 1;
                tie = tie.or_else(|| near.clone());
            }
            let detail = format!("core moves {a_core}, reference {a_ref}");
            t.diverge(DivergenceKind::Action, at, &query, actions, detail, near);
            self.pair.follow(a_core);
        }
        t.resync(&self.rng_core, &mut self.rng_ref);
        self.current = Some(Move {
            query,
            tie,
            actions,
        });
        a_core
    }

    /// Both agents learn the move of the last [`act`](Self::act) from `reward` and what followed
    /// it; returns the core's report.
    ///
    /// # Panics
    /// Without a preceding `act`.
    pub fn learn(&mut self, reward: f32, then: Then<'_>) -> P::Report {
        let Move {
            query,
            mut tie,
            actions,
        } = self.current.take().expect("learn follows act");
        let at = (self.trial, self.step);
        let t = &mut self.record;
        if let Some(next) = self.pair.next_state_query(then) {
            let next_tie = t.absorb_query(&next, at);
            tie = tie.or(next_tie);
        }
        let (report, learned) =
            self.pair
                .learn(reward, then, &mut self.rng_core, &mut self.rng_ref);
        t.presentations += 1;
        t.resync(&self.rng_core, &mut self.rng_ref);
        if let (Some(d), None) = (learned.q_new_diff, &tie) {
            t.max_q_new_diff = t.max_q_new_diff.max(d);
        }
        if let Some((detail, near)) = learned.mismatch {
            // A near-tie earlier in the step (a winner of the value queries, hence the cached
            // Q(s, a) or the next-state value M) changes Q_new and so the presentation.
            let near = near.or_else(|| {
                tie.as_ref()
                    .map(|why| format!("Q_new differs after an earlier near-tie: {why}"))
            });
            t.learn_mismatches += 1;
            let (n_core, n_ref) = self.pair.nodes();
            let detail = format!("{detail}; nodes core {n_core}, reference {n_ref}");
            if near.is_some() {
                t.learn_near_ties += 1;
                tie = tie.or_else(|| near.clone());
            }
            t.diverge(DivergenceKind::Learn, at, &query, actions, detail, near);
        }
        if tie.is_some() && !self.strict {
            self.pair.adopt_core_nodes();
            t.node_resyncs += 1;
        }
        let (n_core, n_ref) = self.pair.nodes();
        let diff = n_core.abs_diff(n_ref);
        t.node_count_diff_max = t.node_count_diff_max.max(diff);
        if diff > 0 {
            let detail = format!("core has {n_core} nodes, reference {n_ref}");
            t.diverge(DivergenceKind::NodeCount, at, &query, actions, detail, None);
        } else {
            let (w, c) = self.pair.weight_diff();
            t.max_weight_diff = t.max_weight_diff.max(w);
            t.max_confidence_diff = t.max_confidence_diff.max(c);
            if w > Q_TOLERANCE || c > CONFIDENCE_TOLERANCE {
                t.weight_mismatches += 1;
                let detail = format!(
                    "largest template difference {w:.3e}, largest confidence difference {c:.3e}"
                );
                t.diverge(DivergenceKind::Weights, at, &query, actions, detail, None);
            }
        }
        report
    }

    /// Ends the trial on both sides.
    pub fn end_trial(&mut self) {
        self.pair.end_trial();
    }
}

#[cfg(test)]
mod tests;
