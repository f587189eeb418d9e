//! `compare`: the optimized `f32` core against the independent `f64` reference, in lockstep on
//! the same minefield trials.
//!
//! # Lockstep design
//!
//! - **One environment.** A single [`Minefield`] is built with the field seed of run 0 of the
//!   experiment seed ([`crate::experiment::run_seeds`]), so `compare --seed S` plays the same
//!   trials as run 0 of `run --seed S`. Trial 1 is the layout of `Minefield::new`, later trials
//!   come from `reset(None)`. Both agents see every observation; the environment executes the
//!   **core's** action.
//! - **Two generators.** Core and reference each own a `Pcg32::seed_from_u64(agent seed)`. The
//!   random-number protocol (`falcon_core::policy`, mirrored by `reference::policy`) makes them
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
//!   competition and its action-template readout (the values Eq. 5 chooses by). The reference's
//!   margin between its two largest choice values tells a *near-tie* (margin below
//!   [`CHOICE_TOLERANCE`]: the `f32` rounding of the choice sums may legitimately order the two
//!   nodes the other way) from a real winner mismatch.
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
//!   [`learning_near_tie`] replays the reference's search on its network before learning and
//!   checks that the core's outcome is reachable by turning such knife-edge decisions only; if it
//!   is, the mismatch is a near-tie. A mismatch it cannot explain is *unexplained*: a discrepancy
//!   between the implementations.
//! - **Re-synchronization.** After a step with any near-tie (a winner, the action, the TD target
//!   or the learning search), the reference adopts the core's nodes (widened to `f64`, counted in
//!   `node_resyncs`), so that the comparison goes on from a common state and later differences
//!   measure rounding, not the consequences of one knife-edge decision. `--strict` turns this off.
//!   Nothing is re-synchronized after an unexplained mismatch.
//!
//! The first disagreement of any kind (winner, action, learning outcome, node count, weights) is
//! the *first divergence*, with the near-tie that explains it, if any; `first_unexplained` is the
//! first one without. The counters say how many of each kind there were. With `--strict`, a
//! near-tie leaves the networks different, and later differences are its consequences.
//!
//! # JSON
//!
//! `{"config": {...}, "steps": N, "action_agreement": 1.0, "max_q_diff": 3e-7,
//! "node_count_diff_max": 0, "first_divergence": null, ...}`: the keys of [`Comparison`].
//! `first_divergence` is `null` when the runs never disagreed, otherwise an object with the trial,
//! the step (the move number in the trial), both actions, both value vectors (`null` for invalid
//! actions), the reference's top-two choice margin and Q margin, and a description.

use std::fmt::Write as _;
use std::path::PathBuf;

use falcon_core::{
    CapacityPolicy, Category, Exploration, Feedback, InputPolicy, LearnOutcome, Next, Params,
    QReadout, RFalcon, SarsaMode, Scalar, TdFalcon, TdRule, Winner,
};
use minefield::{
    ACTIONS, Config as FieldConfig, Minefield, Observation, Outcome, RewardScheme, STATE_DIM, Step,
};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::agents::{AgentKind, CAPACITIES, DEFAULT_CAPACITY};
use crate::error::Error as CliError;
use crate::experiment::run_seeds;
use crate::falcon::valid;
use crate::options::{OptionArgs, Readout, Reward};
use crate::reference::{
    RefConfidenceParams, RefDecayOn, RefEpsilonSchedule, RefLearnOutcome, RefNetwork, RefNext,
    RefNode, RefOnCapacity, RefParams, RefPolicy, RefQReadout, RefReactiveAgent, RefSarsaMode,
    RefTdAgent, RefTdRule, RefTieBreak,
};
use crate::report;

/// Two choice values closer than this are a near-tie: `f32` and `f64` may order them differently.
///
/// A choice value is a sum of at most 25 products and quotients of values in `[0, 1]` divided by
/// α + |w| (Eq. 1); its `f32` relative rounding error is bounded by about 25 · 2⁻²⁴ ≈ 1.5e-6,
/// and T ≤ 1. The tolerance leaves a factor of about 7 over that bound.
pub const CHOICE_TOLERANCE: f64 = 1e-5;

/// A match value closer than this to the vigilance it is tested against is a near-tie.
///
/// m = |x ∧ w| / |x| (Eq. 3) is a quotient of two sums of at most 18 values; its `f32` error is
/// bounded by about 37 · 2⁻²⁴ ≈ 2.2e-6 (m ≤ 1), and the vigilance itself is the same `f32` value
/// on both sides. Factor of about 4 over the bound.
pub const MATCH_TOLERANCE: f64 = 1e-5;

/// Two confidences closer than this are a near-tie of the eviction order.
///
/// A confidence is decayed at every step (c ← c − δc) and reinforced or penalized on some: each
/// update rounds once or twice in `f32`, so after N steps the error grows like √N · 2⁻²⁴ (a few
/// 1e-6 after 10⁴ steps; worst case N · 6e-8). 1e-4 covers 1,600 steps of worst-case growth and
/// any realistic run.
pub const CONFIDENCE_TOLERANCE: f64 = 1e-4;

/// Tolerance on a state overlap |a ∧ b| of two templates (the closeness of the redundancy
/// capacity policy).
///
/// An overlap is a sum of at most 18 minima of values in `[0, 1]` that are exact on both sides
/// (fuzzy AND only selects values), so only the summation rounds in `f32`: at most 18 · 2⁻²⁴ ·
/// 18 ≈ 2e-5 for sums up to 18, and the values are mostly exact. 1e-4 leaves a factor of 5.
pub const OVERLAP_TOLERANCE: f64 = 1e-4;

/// Two Q values closer than this are a near-tie of the greedy choice.
///
/// Q is read from a reward template that holds a TD estimate Q_new (§6.4): about four roundings
/// per update (≈ 2.4e-7 relative), and each update starts from earlier estimates (the cached Q and
/// the next-state value M), so the errors propagate along the bootstrapping chains, damped by
/// α(1 − Q) and αγ. Measured over 300 minefield trials: at most 5e-7. Factor 20 over that.
pub const Q_TOLERANCE: f64 = 1e-5;

/// Arguments of `compare`.
#[derive(Debug, Clone, clap::Args)]
pub struct CompareArgs {
    /// The agent.
    #[arg(long, value_enum, default_value_t = AgentKind::Bq)]
    pub agent: AgentKind,
    /// The reward scheme.
    #[arg(long, value_enum, default_value_t = Reward::Delayed)]
    pub reward: Reward,
    /// Trials to run in lockstep.
    #[arg(long, default_value_t = 300)]
    pub trials: u32,
    /// Experiment seed (the trials of run 0 of `run --seed`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Maximum committed nodes, one of 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192.
    #[arg(long, default_value_t = DEFAULT_CAPACITY)]
    pub capacity: usize,
    /// Write the comparison as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Never re-synchronize the reference's nodes after a near-tie in learning.
    #[arg(long)]
    pub strict: bool,
    /// Spec options.
    #[command(flatten)]
    pub options: OptionArgs,
}

/// What to run in lockstep.
#[derive(Debug, Clone, Copy)]
pub struct LockstepSpec {
    /// The agent.
    pub kind: AgentKind,
    /// The core's parameters (the TD rule is taken from `kind`); the reference gets the same
    /// values through [`reference_params`].
    pub params: Params,
    /// The minefield.
    pub field: FieldConfig,
    /// Trials.
    pub trials: u32,
    /// Experiment seed; the field and agent seeds are those of run 0 ([`run_seeds`]).
    pub seed: u64,
    /// Capacity: one of [`CAPACITIES`] or 1, 2, 4, 8 (small ones for tests).
    pub capacity: usize,
    /// Never re-synchronize after a near-tie in learning (the networks then part for good).
    pub strict: bool,
}

/// A difference between core and reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergenceKind {
    /// A prediction picked different winners.
    Winner,
    /// The agents chose different actions.
    Action,
    /// A learning presentation had different outcomes (or R-FALCON judged the step differently).
    Learn,
    /// The node counts differ.
    NodeCount,
    /// A template value differs by more than [`Q_TOLERANCE`] or a confidence by more than
    /// [`CONFIDENCE_TOLERANCE`].
    Weights,
}

/// The first disagreement of a lockstep run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Divergence {
    /// What disagreed.
    pub kind: DivergenceKind,
    /// The trial (1-based).
    pub trial: u32,
    /// The move number within the trial (1-based).
    pub step: u32,
    /// The core's action at that step.
    pub core_action: Option<usize>,
    /// The reference's action at that step.
    pub reference_action: Option<usize>,
    /// The core's values per action (Q, or R-FALCON's action-template readout); `None` for
    /// invalid actions.
    pub core_values: Vec<Option<f64>>,
    /// The reference's values per action.
    pub reference_values: Vec<Option<f64>>,
    /// The reference's margin between its two largest choice values (the smallest over the
    /// queries of the step; infinite when only the uncommitted node competes).
    pub choice_margin: f64,
    /// The reference's margin between its two largest values among the valid actions.
    pub value_margin: Option<f64>,
    /// What differed, in words.
    pub detail: String,
    /// The near-tie that explains it (`None`: unexplained, a discrepancy).
    pub near_tie: Option<String>,
}

/// The result of a lockstep run; the JSON document of `compare` has these keys.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// The configuration.
    pub config: serde_json::Value,
    /// Moves made.
    pub steps: u64,
    /// Fraction of moves where both chose the same action.
    pub action_agreement: f64,
    /// Moves where the actions differed.
    pub action_disagreements: u64,
    /// Largest |Q_core − Q_ref| over the valid actions of every query whose winners agree
    /// (R-FALCON: the action-template readout). A near-tie winner mismatch reads another node's
    /// value; those queries are counted in `near_ties` instead.
    pub max_q_diff: f64,
    /// Largest |Q_new,core − Q_new,ref| over the learning steps without a near-tie (TD-FALCON):
    /// a near-tie of the cached Q(s, a) or of the next-state value M changes the TD target.
    pub max_q_new_diff: f64,
    /// Largest |T_core − T_ref| of the winner's choice value, over queries with the same winner.
    pub max_choice_diff: f64,
    /// Largest template difference over the nodes, while the node counts agree.
    pub max_weight_diff: f64,
    /// Largest confidence difference over the nodes, while the node counts agree.
    pub max_confidence_diff: f64,
    /// Largest |ε_core − ε_ref| at the start of a trial (before the reference takes the core's).
    pub max_epsilon_diff: f64,
    /// Largest |nodes_core − nodes_ref| after any step (after a near-tie re-synchronization).
    pub node_count_diff_max: usize,
    /// Committed nodes at the end: core.
    pub core_nodes: usize,
    /// Committed nodes at the end: reference.
    pub reference_nodes: usize,
    /// Winner queries compared.
    pub winner_queries: u64,
    /// Queries whose winners differed.
    pub winner_mismatches: u64,
    /// Of those, the near-ties (reference margin below [`CHOICE_TOLERANCE`]).
    pub near_ties: u64,
    /// Action disagreements explained by a near-tie (of Q values, or of a winner at that step).
    pub action_near_ties: u64,
    /// Learning presentations whose outcomes differed.
    pub learn_mismatches: u64,
    /// Of those, the near-ties ([`learning_near_tie`]).
    pub learn_near_ties: u64,
    /// Steps after which the reference adopted the core's nodes because the step had a near-tie
    /// (0 when strict).
    pub node_resyncs: u64,
    /// Steps after which a template value differed by more than [`Q_TOLERANCE`] or a confidence
    /// by more than [`CONFIDENCE_TOLERANCE`] (with equal node counts).
    pub weight_mismatches: u64,
    /// Disagreements of any kind that no near-tie explains: discrepancies.
    pub unexplained: u64,
    /// Times the reference's generator was re-synchronized to the core's.
    pub rng_resyncs: u64,
    /// The first disagreement, `None` (JSON `null`) if there was none.
    pub first_divergence: Option<Divergence>,
    /// The first disagreement that no near-tie explains, `None` if there was none.
    pub first_unexplained: Option<Divergence>,
}

/// A parameter the reference cannot mirror.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unsupported(pub &'static str);

impl std::fmt::Display for Unsupported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the reference cannot mirror {}", self.0)
    }
}

impl std::error::Error for Unsupported {}

/// The reference's parameters for the core's `params` and `capacity`, field by field (`f32`
/// values widened exactly to `f64`, so both sides use the same numbers). Options the core does
/// not have take the reference's defaults (decay per step, no pruning, Q-learning max over the
/// valid actions, no direct-access shortcut, no TD penalty).
///
/// Fails for greedy exploration, which the reference does not offer (its ε-greedy with ε = 0
/// would draw one more number than the core's greedy policy), and for clamped inputs.
pub fn reference_params(params: &Params, capacity: usize) -> Result<RefParams, Unsupported> {
    let w3 = |v: [f32; 3]| v.map(f64::from);
    let c = &params.confidence;
    let td = &params.td;
    let (policy, epsilon) = match params.exploration {
        Exploration::EpsilonGreedy { start, decay, min } => (
            RefPolicy::EpsilonGreedy,
            RefEpsilonSchedule {
                initial: f64::from(start),
                decay: f64::from(decay),
                min: f64::from(min),
            },
        ),
        Exploration::Softmax { temperature } => (
            RefPolicy::Softmax {
                tau: f64::from(temperature),
            },
            RefEpsilonSchedule {
                initial: 0.0,
                decay: 0.0,
                min: 0.0,
            },
        ),
        Exploration::Greedy => return Err(Unsupported("greedy exploration")),
    };
    if params.input_policy == InputPolicy::Clamp {
        return Err(Unsupported("clamped inputs"));
    }
    Ok(RefParams {
        alpha: w3(params.choice),
        beta: w3(params.learning_rate),
        gamma: w3(params.contribution),
        vigilance: w3(params.vigilance),
        prediction_vigilance: w3(params.prediction_vigilance),
        psi: f64::from(params.match_tracking),
        overwrite_on_perfect_state_match: params.overwrite_on_perfect_state_match,
        capacity,
        on_capacity: match params.on_capacity {
            CapacityPolicy::EvictLowestConfidence => RefOnCapacity::EvictLowestConfidence,
            CapacityPolicy::RefuseToLearn => RefOnCapacity::RefuseToLearn,
            CapacityPolicy::EvictRedundant => RefOnCapacity::EvictRedundant,
        },
        confidence: RefConfidenceParams {
            initial: f64::from(c.initial),
            reinforce: f64::from(c.reinforce),
            penalize: f64::from(c.penalize),
            decay: f64::from(c.decay),
            decay_on: RefDecayOn::Step,
            prune_threshold: f64::from(c.prune_threshold),
            prune_every_trials: None,
        },
        td_rule: match td.rule {
            TdRule::QLearning => RefTdRule::Q,
            TdRule::BoundedQLearning => RefTdRule::BQ,
            TdRule::Sarsa => RefTdRule::S,
            TdRule::BoundedSarsa => RefTdRule::BS,
        },
        td_alpha: f64::from(td.learning_rate),
        discount: f64::from(td.discount),
        q0: f64::from(td.initial_q),
        readout: match td.readout {
            QReadout::FirstComponent => RefQReadout::FirstComponent,
            QReadout::Ratio => RefQReadout::Ratio,
            QReadout::Centroid => RefQReadout::Centroid,
        },
        terminal_success_value: f64::from(td.success_value),
        terminal_failure_value: f64::from(td.failure_value),
        policy,
        epsilon,
        sarsa_mode: match td.sarsa {
            SarsaMode::OnPolicy => RefSarsaMode::OnPolicy,
            SarsaMode::Independent => RefSarsaMode::Independent,
        },
        q_max_over_all_actions: false,
        immediate_reward_as_q: td.immediate_reward_as_q,
        direct_access_terminal_q: false,
        td_penalize_threshold: None,
        rfalcon_gamma: w3(params.reactive.contribution),
        rfalcon_learn_on_terminal_only: params.reactive.learn_on_terminal_only,
        rfalcon_tie_break: if params.reactive.random_ties {
            RefTieBreak::Random
        } else {
            RefTieBreak::LowestIndex
        },
    })
}

/// The spec options of the command line applied to `params` (as `run` applies them).
pub fn apply_options(options: &OptionArgs, params: &mut Params) {
    if let Some(d) = options.discount {
        params.td.discount = d;
    }
    if let Some(r) = options.readout {
        params.td.readout = match r {
            Readout::First => QReadout::FirstComponent,
            Readout::Ratio => QReadout::Ratio,
            Readout::Centroid => QReadout::Centroid,
        };
    }
    if let Some(v) = options.success_value {
        params.td.success_value = v;
    }
    if options.independent_sarsa {
        params.td.sarsa = SarsaMode::Independent;
    }
    params.overwrite_on_perfect_state_match |= options.overwrite;
    params.reactive.learn_on_terminal_only |= options.terminal_only;
}

/// The paper's minefield with the reward scheme of `reward`.
pub fn field_config(reward: Reward) -> FieldConfig {
    FieldConfig {
        reward: match reward {
            Reward::Immediate => RewardScheme::Immediate,
            Reward::Delayed => RewardScheme::Delayed,
        },
        ..FieldConfig::PAPER
    }
}

/// `compare`: runs the lockstep comparison, prints it and writes the JSON.
pub fn compare(args: &CompareArgs) -> Result<(), CliError> {
    if !CAPACITIES.contains(&args.capacity) {
        return Err(CliError(format!(
            "capacity {} is not compiled in; choose one of {CAPACITIES:?}",
            args.capacity
        )));
    }
    if args.trials == 0 {
        return Err(CliError("trials must be at least 1".into()));
    }
    let mut params = args.reward.preset();
    apply_options(&args.options, &mut params);
    let spec = LockstepSpec {
        kind: args.agent,
        params,
        field: field_config(args.reward),
        trials: args.trials,
        seed: args.seed,
        capacity: args.capacity,
        strict: args.strict,
    };
    let result = lockstep(&spec)?;
    println!(
        "{}, {} reward, {} trials, seed {}, capacity {}: core (f32) against reference (f64)",
        args.agent.paper_name(),
        format!("{:?}", args.reward).to_lowercase(),
        args.trials,
        args.seed,
        args.capacity
    );
    print!("{}", summary_text(&result));
    if let Some(path) = &args.json {
        report::write_atomic(path, serde_json::to_string_pretty(&result)?.as_bytes())?;
    }
    Ok(())
}

/// The readable report of a comparison.
pub fn summary_text(c: &Comparison) -> String {
    let mut out = String::new();
    let mut line = |label: &str, value: String| {
        let _ = writeln!(out, "  {label:<24}{value}");
    };
    line(
        "moves",
        format!(
            "{}; identical actions {:.5} ({} differ, {} of them near-ties)",
            c.steps, c.action_agreement, c.action_disagreements, c.action_near_ties
        ),
    );
    line("max |Q diff|", format!("{:.3e}", c.max_q_diff));
    line("max |Q_new diff|", format!("{:.3e}", c.max_q_new_diff));
    line("max |choice diff|", format!("{:.3e}", c.max_choice_diff));
    line("max |weight diff|", format!("{:.3e}", c.max_weight_diff));
    line(
        "max |confidence diff|",
        format!("{:.3e}", c.max_confidence_diff),
    );
    line("max |epsilon diff|", format!("{:.3e}", c.max_epsilon_diff));
    line(
        "nodes",
        format!(
            "core {} / reference {}; largest difference {}",
            c.core_nodes, c.reference_nodes, c.node_count_diff_max
        ),
    );
    line(
        "winner queries",
        format!(
            "{}; {} differ ({} near-ties under {CHOICE_TOLERANCE:.0e})",
            c.winner_queries, c.winner_mismatches, c.near_ties
        ),
    );
    line(
        "learning mismatches",
        format!("{} ({} near-ties)", c.learn_mismatches, c.learn_near_ties),
    );
    line(
        "node re-syncs",
        format!("{} (steps with a near-tie)", c.node_resyncs),
    );
    line(
        "weight mismatches",
        format!("{} (steps beyond tolerance)", c.weight_mismatches),
    );
    line("unexplained", format!("{}", c.unexplained));
    line("generator re-syncs", format!("{}", c.rng_resyncs));
    for (label, d) in [
        ("first divergence", &c.first_divergence),
        ("first unexplained", &c.first_unexplained),
    ] {
        match d {
            None => line(label, "none".into()),
            Some(d) => {
                line(
                    label,
                    format!(
                        "trial {}, step {}: {:?}: {}",
                        d.trial, d.step, d.kind, d.detail
                    ),
                );
                if let Some(why) = &d.near_tie {
                    line("", format!("near-tie: {why}"));
                }
                line(
                    "",
                    format!(
                        "actions core {:?} / reference {:?}; choice margin {:.3e}; value margin {}",
                        d.core_action,
                        d.reference_action,
                        d.choice_margin,
                        d.value_margin
                            .map_or_else(|| "-".to_string(), |m| format!("{m:.3e}"))
                    ),
                );
                line(
                    "",
                    format!("core values      {}", values_text(&d.core_values)),
                );
                line(
                    "",
                    format!("reference values {}", values_text(&d.reference_values)),
                );
            }
        }
    }
    out
}

fn values_text(v: &[Option<f64>]) -> String {
    let items: Vec<String> = v
        .iter()
        .map(|x| x.map_or_else(|| "-".to_string(), |x| format!("{x:.9}")))
        .collect();
    format!("[{}]", items.join(", "))
}

/// Where a learning search ends (spec §4, and the capacity rule of §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchEnd {
    /// Committed node `j` resonated and learned.
    Resonated(usize),
    /// The perfect-state-match overwrite replaced node `j`.
    Overwritten(usize),
    /// The uncommitted node won and the pattern became a new node.
    Committed,
    /// The uncommitted node won at capacity and node `j` was evicted for the pattern.
    Evicted(usize),
    /// The uncommitted node won at capacity and the pattern was dropped.
    Dropped,
    /// The uncommitted node won at capacity and the pattern was merged into node `j`.
    Merged(usize),
}

impl SearchEnd {
    /// Where the core's search ended.
    pub fn of_core(outcome: &LearnOutcome) -> Self {
        match *outcome {
            LearnOutcome::Resonated { index } => Self::Resonated(index),
            LearnOutcome::Overwritten { index } => Self::Overwritten(index),
            LearnOutcome::Committed { .. } => Self::Committed,
            LearnOutcome::Evicted { index, .. } => Self::Evicted(index),
            LearnOutcome::Dropped => Self::Dropped,
            LearnOutcome::Merged { index } => Self::Merged(index),
        }
    }

    /// Where the reference's search ended.
    pub fn of_reference(outcome: &RefLearnOutcome) -> Self {
        match *outcome {
            RefLearnOutcome::Resonated(j) => Self::Resonated(j),
            RefLearnOutcome::Overwritten(j) => Self::Overwritten(j),
            RefLearnOutcome::Committed(_) => Self::Committed,
            RefLearnOutcome::Evicted { index, .. } => Self::Evicted(index),
            RefLearnOutcome::Dropped => Self::Dropped,
            RefLearnOutcome::Merged(j) => Self::Merged(j),
        }
    }
}

/// The most search states [`learning_near_tie`] explores before it gives up (unexplained).
const NEAR_TIE_SEARCH_LIMIT: usize = 100_000;

/// Whether the learning presentation of `x` to `net` (the reference network *before* learning,
/// at step `clock`) can end at `target` (where the core's search ended) when decisions that sit
/// within the tolerances go the other way: returns those decisions in words, or `None` when
/// `target` cannot be reached that way (a discrepancy).
///
/// It replays the reference's search (spec §4: candidates in decreasing choice value, ties by
/// index, the uncommitted node after committed nodes of equal value; template matching against
/// the current vigilance; match tracking; the perfect-state-match overwrite; the capacity rule
/// of §8) and branches at every decision that `f32` and `f64` may take differently:
///
/// - **the next candidate**: another remaining node whose choice value is within
///   [`CHOICE_TOLERANCE`] of the best one may come first (an exact tie counts too, unless the
///   two nodes have the same templates on the channels that take part, so that both
///   implementations compute the same value);
/// - **resonance**: a match value within [`MATCH_TOLERANCE`] of the vigilance it is tested
///   against (the baseline, or the state vigilance raised by match tracking) may pass or fail,
///   except an exact match of 1 against a vigilance of 1;
/// - **the overwrite option**: a state match within [`MATCH_TOLERANCE`] below 1 may count as 1;
/// - **eviction**: any evictable node whose confidence is within [`CONFIDENCE_TOLERANCE`] of the
///   lowest may be the victim.
///
/// The explanation with the fewest such decisions is returned.
pub fn learning_near_tie(
    net: &RefNetwork,
    x: [&[f64]; 3],
    gamma: [f64; 3],
    clock: u64,
    target: SearchEnd,
) -> Option<String> {
    let search = NearTieSearch {
        net,
        x,
        gamma,
        clock,
        target,
        t: net.choices(x, gamma),
        ones: [
            vec![1.0; x[0].len()],
            vec![1.0; x[1].len()],
            vec![1.0; x[2].len()],
        ],
        visited: std::cell::Cell::new(0),
    };
    let mut best: Option<Vec<String>> = None;
    search.explore(
        vec![false; net.len()],
        net.params().vigilance,
        Vec::new(),
        &mut best,
    );
    best.filter(|flips| !flips.is_empty())
        .map(|flips| flips.join("; "))
}

/// The state of [`learning_near_tie`]'s replay.
struct NearTieSearch<'a> {
    net: &'a RefNetwork,
    x: [&'a [f64]; 3],
    gamma: [f64; 3],
    clock: u64,
    target: SearchEnd,
    t: Vec<f64>,
    ones: [Vec<f64>; 3],
    visited: std::cell::Cell<usize>,
}

impl NearTieSearch<'_> {
    fn templates(&self, j: Option<usize>) -> [&[f64]; 3] {
        match j {
            Some(j) => self.net.weights(Some(j)),
            None => [&self.ones[0], &self.ones[1], &self.ones[2]],
        }
    }

    fn same_templates(&self, a: Option<usize>, b: Option<usize>) -> bool {
        let (wa, wb) = (self.templates(a), self.templates(b));
        (0..3).all(|k| self.gamma[k] <= 0.0 || wa[k] == wb[k])
    }

    fn value(&self, j: Option<usize>) -> f64 {
        j.map_or(self.t[self.net.len()], |j| self.t[j])
    }

    /// Records `flips` if the search ended at the target with fewer flips than the best so far.
    fn end(&self, end: SearchEnd, flips: Vec<String>, best: &mut Option<Vec<String>>) {
        if end == self.target && best.as_ref().is_none_or(|b| flips.len() < b.len()) {
            *best = Some(flips);
        }
    }

    fn explore(
        &self,
        excluded: Vec<bool>,
        rho: [f64; 3],
        flips: Vec<String>,
        best: &mut Option<Vec<String>>,
    ) {
        self.visited.set(self.visited.get() + 1);
        if self.visited.get() > NEAR_TIE_SEARCH_LIMIT
            || best.as_ref().is_some_and(|b| b.len() <= flips.len())
        {
            return;
        }
        let n = self.net.len();
        let t = &self.t;
        let mut order: Vec<usize> = (0..n).filter(|&i| !excluded[i]).collect();
        order.sort_by(|&a, &b| t[b].total_cmp(&t[a]).then(a.cmp(&b)));
        let split = order.iter().take_while(|&&i| t[i] >= t[n]).count();
        let sequence: Vec<Option<usize>> = order[..split]
            .iter()
            .map(|&i| Some(i))
            .chain([None])
            .chain(order[split..].iter().map(|&i| Some(i)))
            .collect();
        let name = |j: Option<usize>| {
            j.map_or_else(
                || "the uncommitted node".to_string(),
                |j| format!("node {j}"),
            )
        };
        let top = sequence[0];
        for (rank, &candidate) in sequence.iter().enumerate() {
            let gap = self.value(top) - self.value(candidate);
            let mut flips = flips.clone();
            if rank > 0 {
                if gap >= CHOICE_TOLERANCE {
                    break;
                }
                if gap == 0.0 && self.same_templates(top, candidate) {
                    continue;
                }
                flips.push(format!(
                    "{} before {} (choice values differ by {gap:.3e})",
                    name(candidate),
                    name(top)
                ));
            }
            match candidate {
                None => self.uncommitted(flips, best),
                Some(j) => self.candidate(j, excluded.clone(), rho, flips, best),
            }
        }
    }

    /// The uncommitted node won: commit, or the capacity rule.
    fn uncommitted(&self, flips: Vec<String>, best: &mut Option<Vec<String>>) {
        let p = self.net.params();
        if self.net.len() < p.capacity {
            return self.end(SearchEnd::Committed, flips, best);
        }
        if p.on_capacity == RefOnCapacity::RefuseToLearn {
            return self.end(SearchEnd::Dropped, flips, best);
        }
        if p.on_capacity == RefOnCapacity::EvictRedundant {
            return self.redundant(flips, best);
        }
        self.lowest_confidence_eviction(flips, best);
    }

    /// The lowest-confidence eviction (ties: least recently used, then lowest index; never a
    /// node used in this step), with its near-ties: every candidate whose confidence is within
    /// [`CONFIDENCE_TOLERANCE`] of the lowest.
    fn lowest_confidence_eviction(&self, flips: Vec<String>, best: &mut Option<Vec<String>>) {
        let mut victims: Vec<(usize, &RefNode)> = self
            .net
            .nodes()
            .iter()
            .enumerate()
            .filter(|(_, v)| v.last_used != self.clock)
            .collect();
        victims.sort_by(|(i, a), (j, b)| {
            a.confidence
                .total_cmp(&b.confidence)
                .then(a.last_used.cmp(&b.last_used))
                .then(i.cmp(j))
        });
        let Some(&(first, lowest)) = victims.first() else {
            return self.end(SearchEnd::Dropped, flips, best);
        };
        for &(v, node) in &victims {
            let gap = node.confidence - lowest.confidence;
            if gap >= CONFIDENCE_TOLERANCE {
                break;
            }
            let mut flips = flips.clone();
            if v != first {
                flips.push(format!(
                    "eviction of node {v} instead of node {first} (confidences differ by {gap:.3e})"
                ));
            }
            self.end(SearchEnd::Evicted(v), flips, best);
        }
    }

    /// `EvictRedundant` at capacity, with its near-ties: a candidate (node, input) or (node,
    /// node) pair whose state overlap is within [`OVERLAP_TOLERANCE`] of the closest may be
    /// taken, a compatibility or value test within [`MATCH_TOLERANCE`] of its threshold may go
    /// either way, and either node of a pair whose confidences are within
    /// [`CONFIDENCE_TOLERANCE`] may be the victim.
    fn redundant(&self, flips: Vec<String>, best: &mut Option<Vec<String>>) {
        let net = self.net;
        let rho = net.params().vigilance;
        let near = |v: f64, threshold: f64| (v - threshold).abs() < MATCH_TOLERANCE;
        let and_norm = crate::reference::network::and_norm;
        // (state overlap, whether it is certain, what it does)
        let mut options: Vec<(f64, bool, SearchEnd)> = Vec::new();
        let compat = |a: [&[f64]; 3], b: &RefNode| {
            let (o2, o3) = (and_norm(a[1], &b.action), and_norm(a[2], &b.reward));
            let sure = o2 >= rho[1] && o3 >= rho[2];
            let maybe = (o2 >= rho[1] || near(o2, rho[1])) && (o3 >= rho[2] || near(o3, rho[2]));
            maybe.then(|| (and_norm(a[0], &b.state), sure))
        };
        for (j, node) in net.nodes().iter().enumerate() {
            let value_ok = self.x[2][0] <= node.reward[0];
            if !(value_ok || near(self.x[2][0], node.reward[0])) {
                continue;
            }
            if let Some((o, sure)) = compat(self.x, node) {
                options.push((o, sure && value_ok, SearchEnd::Merged(j)));
            }
        }
        let nodes = net.nodes();
        for (a, na) in nodes.iter().enumerate() {
            let t = [&na.state[..], &na.action[..], &na.reward[..]];
            for (b, nb) in nodes.iter().enumerate().skip(a + 1) {
                let Some((o, sure)) = compat(t, nb) else {
                    continue;
                };
                let usable: Vec<usize> = [a, b]
                    .into_iter()
                    .filter(|&v| nodes[v].last_used != self.clock)
                    .collect();
                let Some(&first) = usable.iter().min_by(|&&i, &&j| {
                    let (x, y) = (&nodes[i], &nodes[j]);
                    x.confidence
                        .total_cmp(&y.confidence)
                        .then(x.last_used.cmp(&y.last_used))
                        .then(i.cmp(&j))
                }) else {
                    continue;
                };
                for &v in &usable {
                    let close = (nodes[v].confidence - nodes[first].confidence).abs()
                        < CONFIDENCE_TOLERANCE;
                    if v == first || close {
                        options.push((o, sure && v == first, SearchEnd::Evicted(v)));
                    }
                }
            }
        }
        // The closest option that is certain (or the fallback if there is none), then every
        // option within the tolerance of it or closer.
        let top = options
            .iter()
            .filter(|(_, sure, _)| *sure)
            .map(|(o, _, _)| *o)
            .fold(f64::NEG_INFINITY, f64::max);
        let mut chosen = false;
        let mut sorted = options.clone();
        sorted.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (o, sure, end) in sorted {
            if o < top - OVERLAP_TOLERANCE {
                break;
            }
            let mut flips = flips.clone();
            if !(sure && o == top) || chosen {
                flips.push(format!(
                    "redundancy choice {end:?} (state overlap {o:.6}, closest certain {top:.6})"
                ));
            }
            chosen |= sure && o == top;
            self.end(end, flips, best);
        }
        if top == f64::NEG_INFINITY {
            // No certain option: the fallback of the rule.
            self.lowest_confidence_eviction(flips, best);
        }
    }

    /// Committed node `j` is the candidate: template matching, resonance or reset.
    fn candidate(
        &self,
        j: usize,
        mut excluded: Vec<bool>,
        rho: [f64; 3],
        flips: Vec<String>,
        best: &mut Option<Vec<String>>,
    ) {
        let p = self.net.params();
        let m = self.net.match_values(Some(j), self.x);
        let near: Vec<usize> = (0..3)
            .filter(|&k| (m[k] - rho[k]).abs() < MATCH_TOLERANCE && !(m[k] == 1.0 && rho[k] == 1.0))
            .collect();
        excluded[j] = true;
        // Every combination of the near-tie channels going the other way.
        for mask in 0..(1u32 << near.len()) {
            let mut flips = flips.clone();
            let mut pass = [0, 1, 2].map(|k| m[k] >= rho[k]);
            for (bit, &k) in near.iter().enumerate() {
                if mask & (1 << bit) != 0 {
                    pass[k] = !pass[k];
                    flips.push(format!(
                        "node {j}: match {:.12} on channel {} {} vigilance {:.12}",
                        m[k],
                        k + 1,
                        if pass[k] { "passes" } else { "fails" },
                        rho[k]
                    ));
                }
            }
            if pass.iter().all(|&ok| ok) {
                self.end(SearchEnd::Resonated(j), flips, best);
                continue;
            }
            if p.overwrite_on_perfect_state_match {
                let near_one = m[0] != 1.0 && 1.0 - m[0] < MATCH_TOLERANCE;
                if m[0] == 1.0 || near_one {
                    let mut f = flips.clone();
                    if near_one {
                        f.push(format!("node {j}: state match {:.12} counts as 1", m[0]));
                    }
                    self.end(SearchEnd::Overwritten(j), f, best);
                    if !near_one {
                        continue;
                    }
                }
            }
            let mut rho = rho;
            if pass[0] {
                rho[0] = (m[0] + p.psi).min(1.0);
            }
            self.explore(excluded.clone(), rho, flips, best);
        }
    }
}

/// Runs core and reference in lockstep (see the module docs).
pub fn lockstep(spec: &LockstepSpec) -> Result<Comparison, CliError> {
    macro_rules! menu {
        ($($cap:literal),*) => {
            match spec.capacity {
                $($cap => run_with::<$cap>(spec),)*
                other => Err(CliError(format!("capacity {other} is not compiled in"))),
            }
        };
    }
    menu!(
        1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192
    )
}

fn run_with<const CAP: usize>(spec: &LockstepSpec) -> Result<Comparison, CliError> {
    let mut params = spec.params;
    if let Some(rule) = spec.kind.td_rule() {
        params.td.rule = rule;
    }
    let config = params.check()?;
    let reference = reference_params(&params, spec.capacity)?;
    let mut pair: Box<dyn Pair> = match spec.kind.td_rule() {
        Some(_) => {
            let reference = RefTdAgent::new(reference, STATE_DIM, ACTIONS);
            Box::new(TdPair::<CAP> {
                core: Box::new(TdFalcon::new(&config)),
                shadow: reference.network().clone(),
                reference,
                state: Vec::new(),
            })
        }
        None => {
            let reference = RefReactiveAgent::new(reference, STATE_DIM, ACTIONS);
            Box::new(ReactivePair::<CAP> {
                core: Box::new(RFalcon::new(&config)),
                shadow: reference.network().clone(),
                reference,
                state: Vec::new(),
            })
        }
    };
    spec.field.validate()?;
    let (field_seed, agent_seed) = run_seeds(spec.seed, 0);
    let mut env = Minefield::new(spec.field, field_seed)?;
    let mut rng_core = Pcg32::seed_from_u64(agent_seed);
    let mut rng_ref = Pcg32::seed_from_u64(agent_seed);
    let mut t = Tally::default();
    for trial in 1..=spec.trials {
        let mut observation = if trial == 1 {
            env.observation()
        } else {
            env.reset(None)
        };
        t.max_epsilon_diff = t
            .max_epsilon_diff
            .max(pair.begin_trial(env.current_reward()));
        let mut step_no = 0;
        loop {
            step_no += 1;
            let at = (trial, step_no);
            let query = pair.query(&observation, "");
            let mut step_tie = t.absorb_query(&query, at);
            let (a_core, a_ref) = pair.act(&observation, &mut rng_core, &mut rng_ref);
            t.steps += 1;
            let actions = (Some(a_core), Some(a_ref));
            if a_core != a_ref {
                t.action_disagreements += 1;
                let q_margin = top_two_margin(query.reference_values.iter().flatten().copied());
                let near = match (q_margin, &step_tie) {
                    (Some(m), _) if m < Q_TOLERANCE => {
                        Some(format!("the two largest values differ by {m:.3e}"))
                    }
                    (_, Some(why)) => Some(format!("a prediction at this step: {why}")),
                    _ => None,
                };
                if near.is_some() {
                    t.action_near_ties += 1;
                    step_tie = step_tie.or_else(|| near.clone());
                }
                let detail = format!("core moves {a_core}, reference {a_ref}");
                t.diverge(DivergenceKind::Action, at, &query, actions, detail, near);
                pair.follow(a_core);
            }
            t.resync(&rng_core, &mut rng_ref);
            let step = env.step(a_core).map_err(|e| CliError(format!("{e:?}")))?;
            if let Some(next) = pair.next_state_query(&step) {
                let tie = t.absorb_query(&next, at);
                step_tie = step_tie.or(tie);
            }
            let learned = pair.learn(&step, &mut rng_core, &mut rng_ref);
            t.resync(&rng_core, &mut rng_ref);
            if let (Some(d), None) = (learned.q_new_diff, &step_tie) {
                t.max_q_new_diff = t.max_q_new_diff.max(d);
            }
            if let Some((detail, near)) = learned.mismatch {
                // A near-tie earlier in the step (a winner of the value queries, hence the cached
                // Q(s, a) or the next-state value M) changes Q_new and so the presentation.
                let near = near.or_else(|| {
                    step_tie
                        .as_ref()
                        .map(|why| format!("Q_new differs after an earlier near-tie: {why}"))
                });
                t.learn_mismatches += 1;
                let (n_core, n_ref) = pair.nodes();
                let detail = format!("{detail}; nodes core {n_core}, reference {n_ref}");
                if near.is_some() {
                    t.learn_near_ties += 1;
                    step_tie = step_tie.or_else(|| near.clone());
                }
                t.diverge(DivergenceKind::Learn, at, &query, actions, detail, near);
            }
            if step_tie.is_some() && !spec.strict {
                pair.adopt_core_nodes();
                t.node_resyncs += 1;
            }
            let (n_core, n_ref) = pair.nodes();
            let diff = n_core.abs_diff(n_ref);
            t.node_count_diff_max = t.node_count_diff_max.max(diff);
            if diff > 0 {
                let detail = format!("core has {n_core} nodes, reference {n_ref}");
                t.diverge(DivergenceKind::NodeCount, at, &query, actions, detail, None);
            } else {
                let (w, c) = pair.weight_diff();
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
            observation = step.observation;
            if step.outcome.is_some() {
                break;
            }
        }
        pair.end_trial();
    }
    let (core_nodes, reference_nodes) = pair.nodes();
    Ok(Comparison {
        config: serde_json::json!({
            "agent": spec.kind,
            "trials": spec.trials,
            "seed": spec.seed,
            "field_seed": field_seed,
            "agent_seed": agent_seed,
            "capacity": spec.capacity,
            "size": spec.field.size,
            "mines": spec.field.mines,
            "max_steps": spec.field.max_steps,
            "reward": format!("{:?}", spec.field.reward).to_lowercase(),
            "discount": params.td.discount,
            "strict": spec.strict,
            "core_scalar": "f32",
            "reference_scalar": "f64",
            "choice_tolerance": CHOICE_TOLERANCE,
            "match_tolerance": MATCH_TOLERANCE,
            "confidence_tolerance": CONFIDENCE_TOLERANCE,
            "q_tolerance": Q_TOLERANCE,
        }),
        steps: t.steps,
        action_agreement: if t.steps == 0 {
            1.0
        } else {
            (t.steps - t.action_disagreements) as f64 / t.steps as f64
        },
        action_disagreements: t.action_disagreements,
        max_q_diff: t.max_q_diff,
        max_q_new_diff: t.max_q_new_diff,
        max_choice_diff: t.max_choice_diff,
        max_weight_diff: t.max_weight_diff,
        max_confidence_diff: t.max_confidence_diff,
        max_epsilon_diff: t.max_epsilon_diff,
        node_count_diff_max: t.node_count_diff_max,
        core_nodes,
        reference_nodes,
        winner_queries: t.winner_queries,
        winner_mismatches: t.winner_mismatches,
        near_ties: t.near_ties,
        action_near_ties: t.action_near_ties,
        learn_mismatches: t.learn_mismatches,
        learn_near_ties: t.learn_near_ties,
        node_resyncs: t.node_resyncs,
        weight_mismatches: t.weight_mismatches,
        unexplained: t.unexplained,
        rng_resyncs: t.rng_resyncs,
        first_divergence: t.first,
        first_unexplained: t.first_unexplained,
    })
}

/// The running counters of a lockstep run.
#[derive(Default)]
struct Tally {
    steps: u64,
    action_disagreements: u64,
    action_near_ties: u64,
    max_q_diff: f64,
    max_q_new_diff: f64,
    max_choice_diff: f64,
    max_weight_diff: f64,
    max_confidence_diff: f64,
    max_epsilon_diff: f64,
    node_count_diff_max: usize,
    winner_queries: u64,
    winner_mismatches: u64,
    near_ties: u64,
    learn_mismatches: u64,
    learn_near_ties: u64,
    node_resyncs: u64,
    weight_mismatches: u64,
    unexplained: u64,
    rng_resyncs: u64,
    first: Option<Divergence>,
    first_unexplained: Option<Divergence>,
}

impl Tally {
    /// Compares the winners and values of a query; returns the first near-tie winner mismatch.
    fn absorb_query(&mut self, q: &Query, at: (u32, u32)) -> Option<String> {
        let mut tie = None;
        for w in &q.winners {
            self.winner_queries += 1;
            if w.core == w.reference {
                self.max_choice_diff = self
                    .max_choice_diff
                    .max((w.core_choice - w.reference_choice).abs());
                for &a in &w.actions {
                    if let (Some(c), Some(r)) = (q.core_values[a], q.reference_values[a]) {
                        self.max_q_diff = self.max_q_diff.max((c - r).abs());
                    }
                }
                continue;
            }
            self.winner_mismatches += 1;
            let name = |n: Option<usize>| {
                n.map_or_else(|| "uncommitted".to_string(), |j| format!("node {j}"))
            };
            let detail = format!(
                "winner of {}: core {} (T = {:.9}), reference {} (T = {:.9})",
                w.label,
                name(w.core),
                w.core_choice,
                name(w.reference),
                w.reference_choice,
            );
            let near = (w.margin < CHOICE_TOLERANCE).then(|| {
                format!(
                    "the reference's two largest choice values differ by {:.3e}",
                    w.margin
                )
            });
            if near.is_some() {
                self.near_ties += 1;
                tie = tie.or_else(|| near.clone());
            }
            self.diverge(DivergenceKind::Winner, at, q, (None, None), detail, near);
        }
        tie
    }

    fn diverge(
        &mut self,
        kind: DivergenceKind,
        (trial, step): (u32, u32),
        q: &Query,
        (core_action, reference_action): (Option<usize>, Option<usize>),
        detail: String,
        near_tie: Option<String>,
    ) {
        let unexplained = near_tie.is_none();
        if unexplained {
            self.unexplained += 1;
        }
        if self.first.is_some() && (!unexplained || self.first_unexplained.is_some()) {
            return;
        }
        let d = Divergence {
            kind,
            trial,
            step,
            core_action,
            reference_action,
            core_values: q.core_values.clone(),
            reference_values: q.reference_values.clone(),
            choice_margin: q
                .winners
                .iter()
                .map(|w| w.margin)
                .fold(f64::INFINITY, f64::min),
            value_margin: top_two_margin(q.reference_values.iter().flatten().copied()),
            detail,
            near_tie,
        };
        if unexplained && self.first_unexplained.is_none() {
            self.first_unexplained = Some(d.clone());
        }
        if self.first.is_none() {
            self.first = Some(d);
        }
    }

    fn resync(&mut self, core: &Pcg32, reference: &mut Pcg32) {
        if core != reference {
            *reference = core.clone();
            self.rng_resyncs += 1;
        }
    }
}

/// The gap between the largest and the second largest value (`None` with fewer than two).
fn top_two_margin(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut best = f64::NEG_INFINITY;
    let mut second = f64::NEG_INFINITY;
    let mut n = 0;
    for v in values {
        n += 1;
        if v > best {
            second = best;
            best = v;
        } else if v > second {
            second = v;
        }
    }
    (n >= 2).then_some(best - second)
}

/// One prediction's winners on both sides.
struct WinnerPair {
    label: String,
    /// The actions whose values this prediction determines.
    actions: Vec<usize>,
    core: Option<usize>,
    reference: Option<usize>,
    core_choice: f64,
    reference_choice: f64,
    margin: f64,
}

/// The side-effect-free value query of a state on both sides.
struct Query {
    core_values: Vec<Option<f64>>,
    reference_values: Vec<Option<f64>>,
    winners: Vec<WinnerPair>,
}

/// What a learning step compared: the Q_new difference and a mismatch (in words) with the
/// near-tie that explains it.
struct Learned {
    q_new_diff: Option<f64>,
    mismatch: Option<(String, Option<String>)>,
}

/// A core agent and a reference agent of the same kind.
trait Pair {
    /// Starts a trial; returns the ε difference before the reference takes the core's ε.
    fn begin_trial(&mut self, start_reward: f32) -> f64;
    /// The value query of a state; `label` prefixes the names of its predictions.
    fn query(&self, observation: &Observation, label: &str) -> Query;
    /// The query the TD target's next-state value M makes at s' (before learning), if any.
    fn next_state_query(&self, step: &Step) -> Option<Query>;
    fn act(
        &mut self,
        observation: &Observation,
        core: &mut Pcg32,
        reference: &mut Pcg32,
    ) -> (usize, usize);
    /// Makes the reference take `action` instead of its own choice.
    fn follow(&mut self, action: usize);
    /// Learns the step on both sides; classifies a mismatch against the reference's network
    /// before learning (kept as a shadow copy, updated incrementally).
    fn learn(&mut self, step: &Step, core: &mut Pcg32, reference: &mut Pcg32) -> Learned;
    fn end_trial(&mut self);
    fn nodes(&self) -> (usize, usize);
    /// (largest template difference, largest confidence difference) over the common nodes.
    fn weight_diff(&self) -> (f64, f64);
    /// The reference's network takes the core's nodes (widened to `f64`).
    fn adopt_core_nodes(&mut self);
}

/// Brings `shadow` (a copy of `net` before its last learning step) up to date: the node that
/// learned is copied, the others only get their confidence and last-used step.
fn sync_shadow(shadow: &mut RefNetwork, net: &RefNetwork, changed: Option<usize>) {
    let dst = shadow.nodes_mut();
    let src = net.nodes();
    dst.truncate(src.len());
    for (i, s) in src.iter().enumerate() {
        match dst.get_mut(i) {
            None => dst.push(s.clone()),
            Some(d) if changed == Some(i) => d.clone_from(s),
            Some(d) => {
                d.confidence = s.confidence;
                d.last_used = s.last_used;
            }
        }
    }
}

fn widen(values: &[f32]) -> Vec<f64> {
    values.iter().map(|&v| f64::from(v)).collect()
}

fn one_hot(a: usize) -> Vec<f64> {
    let mut v = vec![0.0; ACTIONS];
    v[a] = 1.0;
    v
}

fn winner_index(w: Winner) -> Option<usize> {
    match w {
        Winner::Committed(j) => Some(j),
        Winner::Uncommitted => None,
    }
}

/// The reference's choice value of `winner` among `t` (the last entry is the uncommitted node).
fn choice_of(t: &[f64], winner: Option<usize>) -> f64 {
    winner.map_or(t[t.len() - 1], |j| t[j])
}

fn outcome_text(o: &LearnOutcome) -> String {
    match *o {
        LearnOutcome::Resonated { index } => format!("resonated with {index}"),
        LearnOutcome::Committed { index } => format!("committed {index}"),
        LearnOutcome::Evicted { index, .. } => format!("evicted {index}"),
        LearnOutcome::Overwritten { index } => format!("overwrote {index}"),
        LearnOutcome::Dropped => "dropped".into(),
        LearnOutcome::Merged { index } => format!("merged into {index}"),
    }
}

fn ref_outcome_text(o: &RefLearnOutcome) -> String {
    match *o {
        RefLearnOutcome::Resonated(j) => format!("resonated with {j}"),
        RefLearnOutcome::Committed(j) => format!("committed {j}"),
        RefLearnOutcome::Evicted { index, .. } => format!("evicted {index}"),
        RefLearnOutcome::Overwritten(j) => format!("overwrote {j}"),
        RefLearnOutcome::Dropped => "dropped".into(),
        RefLearnOutcome::Merged(j) => format!("merged into {j}"),
    }
}

fn max_abs_diff(a: &[f32], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - y).abs())
        .fold(0.0, f64::max)
}

type CoreNode = Category<f32, STATE_DIM, ACTIONS>;

/// The template and confidence differences of index-aligned nodes.
fn node_diffs(core: &[CoreNode], reference: &[RefNode]) -> (f64, f64) {
    let mut w = 0.0f64;
    let mut c = 0.0f64;
    for (n, r) in core.iter().zip(reference) {
        w = w
            .max(max_abs_diff(n.state_template(), &r.state))
            .max(max_abs_diff(n.action_template(), &r.action))
            .max(max_abs_diff(n.reward_template(), &r.reward));
        c = c.max((f64::from(n.confidence()) - r.confidence).abs());
    }
    (w, c)
}

/// The core's nodes as reference nodes, widened exactly to `f64` (both scalars are exact in
/// `f64`): how the reference adopts the core's network.
pub fn widen_nodes<T: Scalar, const S: usize, const A: usize>(
    core: &[Category<T, S, A>],
) -> Vec<RefNode> {
    let widen = |v: &[T]| v.iter().map(|&x| f64::from(x.to_f32())).collect();
    core.iter()
        .map(|n| RefNode {
            state: widen(n.state_template()),
            action: widen(n.action_template()),
            reward: widen(n.reward_template()),
            confidence: f64::from(n.confidence().to_f32()),
            last_used: u64::from(n.last_used()),
        })
        .collect()
}

/// Classifies a learning step: `None` when the outcomes agree, otherwise the mismatch in words
/// and the near-tie that explains it.
fn classify(
    before: &RefNetwork,
    x: [&[f64]; 3],
    gamma: [f64; 3],
    clock: u64,
    core: &LearnOutcome,
    reference: &RefLearnOutcome,
) -> Option<(String, Option<String>)> {
    let (co, ro) = (outcome_text(core), ref_outcome_text(reference));
    (co != ro).then(|| {
        let target = SearchEnd::of_core(core);
        (
            format!("learning: core {co}, reference {ro}"),
            learning_near_tie(before, x, gamma, clock, target),
        )
    })
}

struct TdPair<const CAP: usize> {
    core: Box<TdFalcon<f32, STATE_DIM, ACTIONS, CAP>>,
    reference: RefTdAgent,
    /// The reference network before the current learning step.
    shadow: RefNetwork,
    /// The state at the last `act`.
    state: Vec<f64>,
}

impl<const CAP: usize> Pair for TdPair<CAP> {
    fn begin_trial(&mut self, _start_reward: f32) -> f64 {
        let core = f64::from(self.core.epsilon());
        let diff = (core - self.reference.epsilon()).abs();
        self.reference.set_epsilon(core);
        diff
    }

    fn query(&self, observation: &Observation, label: &str) -> Query {
        let valid = valid(observation);
        let choices = self
            .core
            .winners(&observation.state, valid)
            .expect("the minefield gives valid input");
        let core_q = self
            .core
            .q_values(&observation.state, valid)
            .expect("the minefield gives valid input");
        let state = widen(&observation.state);
        let gamma = self.reference.params().gamma;
        let mut q = Query {
            core_values: core_q.iter().map(|v| v.map(f64::from)).collect(),
            reference_values: vec![None; ACTIONS],
            winners: Vec::new(),
        };
        for (a, value, winner) in self.reference.q_values(&state, observation.valid) {
            q.reference_values[a] = Some(value);
            let (_, t) = self
                .reference
                .network()
                .predict(&state, &one_hot(a), &[1.0, 1.0], gamma);
            let core = choices[a].expect("valid on both sides");
            q.winners.push(WinnerPair {
                label: format!("{label}action {a}"),
                actions: vec![a],
                core: winner_index(core.winner),
                reference: winner,
                core_choice: f64::from(core.value),
                reference_choice: choice_of(&t, winner),
                margin: top_two_margin(t.iter().copied()).unwrap_or(f64::INFINITY),
            });
        }
        q
    }

    fn act(
        &mut self,
        observation: &Observation,
        core: &mut Pcg32,
        reference: &mut Pcg32,
    ) -> (usize, usize) {
        let state = widen(&observation.state);
        let a = self
            .core
            .act(&observation.state, valid(observation), core)
            .expect("the minefield gives valid input");
        let b = self.reference.act(&state, observation.valid, reference);
        self.state = state;
        (a, b)
    }

    fn next_state_query(&self, step: &Step) -> Option<Query> {
        matches!(step.outcome, None | Some(Outcome::Timeout))
            .then(|| self.query(&step.observation, "next state, "))
    }

    fn follow(&mut self, action: usize) {
        self.reference.override_action(action);
    }

    fn learn(&mut self, step: &Step, core: &mut Pcg32, reference: &mut Pcg32) -> Learned {
        let obs = &step.observation;
        let valid = valid(obs);
        let state = widen(&obs.state);
        let (next, ref_next) = match step.outcome {
            Some(Outcome::Target) => (Next::Success, RefNext::Success),
            Some(Outcome::Mine) => (Next::Failure, RefNext::Failure),
            Some(Outcome::Timeout) => (
                Next::Truncated {
                    state: &obs.state,
                    valid,
                },
                RefNext::Truncated {
                    state: &state,
                    valid: obs.valid,
                },
            ),
            None => (
                Next::Continue {
                    state: &obs.state,
                    valid,
                },
                RefNext::Continue {
                    state: &state,
                    valid: obs.valid,
                },
            ),
        };
        let clock = self.reference.network().step_clock();
        let c = self
            .core
            .learn(step.reward, next, core)
            .expect("the minefield gives valid input");
        let r = self
            .reference
            .learn(f64::from(step.reward), ref_next, reference);
        let a = one_hot(c.action);
        let reward = [r.q_new, 1.0 - r.q_new];
        let gamma = self.reference.params().gamma;
        let x = [self.state.as_slice(), &a, &reward];
        let mismatch = classify(&self.shadow, x, gamma, clock, &c.outcome, &r.outcome).map(
            |(detail, near)| {
                let detail = format!(
                    "{detail} (Q_new core {:.9}, reference {:.9})",
                    c.q_new, r.q_new
                );
                (detail, near)
            },
        );
        sync_shadow(&mut self.shadow, self.reference.network(), r.outcome.node());
        Learned {
            q_new_diff: Some((f64::from(c.q_new) - r.q_new).abs()),
            mismatch,
        }
    }

    fn end_trial(&mut self) {
        self.core.end_trial();
        self.reference.end_trial();
    }

    fn nodes(&self) -> (usize, usize) {
        (self.core.network().len(), self.reference.network().len())
    }

    fn weight_diff(&self) -> (f64, f64) {
        node_diffs(
            self.core.network().categories(),
            self.reference.network().nodes(),
        )
    }

    fn adopt_core_nodes(&mut self) {
        *self.reference.network_mut().nodes_mut() = widen_nodes(self.core.network().categories());
        self.shadow = self.reference.network().clone();
    }
}

struct ReactivePair<const CAP: usize> {
    core: Box<RFalcon<f32, STATE_DIM, ACTIONS, CAP>>,
    reference: RefReactiveAgent,
    /// The reference network before the current learning step.
    shadow: RefNetwork,
    /// The state at the last `act`.
    state: Vec<f64>,
}

impl<const CAP: usize> Pair for ReactivePair<CAP> {
    fn begin_trial(&mut self, start_reward: f32) -> f64 {
        self.core
            .begin_trial(start_reward)
            .expect("rewards lie in [0, 1]");
        self.reference.begin_trial(f64::from(start_reward));
        0.0
    }

    fn query(&self, observation: &Observation, label: &str) -> Query {
        let net = self.core.network();
        let choice = self
            .core
            .winner(&observation.state)
            .expect("the minefield gives valid input");
        let core_template = match choice.winner {
            Winner::Committed(j) => *net.categories()[j].action_template(),
            Winner::Uncommitted => [1.0; ACTIONS],
        };
        let state = widen(&observation.state);
        let (winner, t) = self.reference.network().predict(
            &state,
            &[1.0; ACTIONS],
            &[1.0, 0.0],
            self.reference.params().rfalcon_gamma,
        );
        let template = self.reference.network().weights(winner)[1];
        let valid: Vec<usize> = observation.valid_actions().collect();
        Query {
            core_values: (0..ACTIONS)
                .map(|a| observation.is_valid(a).then(|| f64::from(core_template[a])))
                .collect(),
            reference_values: (0..ACTIONS)
                .map(|a| observation.is_valid(a).then(|| template[a]))
                .collect(),
            winners: vec![WinnerPair {
                label: format!("{label}the state"),
                actions: valid,
                core: winner_index(choice.winner),
                reference: winner,
                core_choice: f64::from(choice.value),
                reference_choice: choice_of(&t, winner),
                margin: top_two_margin(t.iter().copied()).unwrap_or(f64::INFINITY),
            }],
        }
    }

    fn act(
        &mut self,
        observation: &Observation,
        core: &mut Pcg32,
        reference: &mut Pcg32,
    ) -> (usize, usize) {
        let state = widen(&observation.state);
        let a = self
            .core
            .act(&observation.state, valid(observation), core)
            .expect("the minefield gives valid input");
        let b = self.reference.act(&state, observation.valid, reference);
        self.state = state;
        (a, b)
    }

    fn next_state_query(&self, _step: &Step) -> Option<Query> {
        None
    }

    fn follow(&mut self, action: usize) {
        self.reference.override_action(action);
    }

    fn learn(&mut self, step: &Step, _core: &mut Pcg32, _reference: &mut Pcg32) -> Learned {
        let clock = self.reference.network().step_clock();
        let c = self
            .core
            .learn(step.reward, step.terminated)
            .expect("rewards lie in [0, 1]");
        let r = self
            .reference
            .learn(f64::from(step.reward), step.terminated);
        let feedback = match r.rewarded {
            Some(true) => Feedback::Reward,
            Some(false) => Feedback::Penalty,
            None => Feedback::Skipped,
        };
        let mismatch = if c.feedback != feedback {
            Some((
                format!("feedback: core {:?}, reference {feedback:?}", c.feedback),
                None,
            ))
        } else {
            match (&c.outcome, &r.outcome) {
                (Some(co), Some(ro)) => {
                    let reward = f64::from(step.reward);
                    let (a, rv) = if feedback == Feedback::Reward {
                        (one_hot(c.action), [1.0, 0.0])
                    } else {
                        let a = one_hot(c.action).iter().map(|v| 1.0 - v).collect();
                        (a, [reward, 1.0 - reward])
                    };
                    let gamma = self.reference.params().rfalcon_gamma;
                    classify(&self.shadow, [&self.state, &a, &rv], gamma, clock, co, ro)
                }
                (None, None) => None,
                (co, ro) => Some((format!("learning: core {co:?}, reference {ro:?}"), None)),
            }
        };
        let changed = r.outcome.and_then(|o| o.node());
        sync_shadow(&mut self.shadow, self.reference.network(), changed);
        Learned {
            q_new_diff: None,
            mismatch,
        }
    }

    fn end_trial(&mut self) {
        self.reference.end_trial();
    }

    fn nodes(&self) -> (usize, usize) {
        (self.core.network().len(), self.reference.network().len())
    }

    fn weight_diff(&self) -> (f64, f64) {
        node_diffs(
            self.core.network().categories(),
            self.reference.network().nodes(),
        )
    }

    fn adopt_core_nodes(&mut self) {
        *self.reference.network_mut().nodes_mut() = widen_nodes(self.core.network().categories());
        self.shadow = self.reference.network().clone();
    }
}
