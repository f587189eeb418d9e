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
//! - **The move.** Both agents `act`. If their actions differ, the divergence is recorded and the
//!   reference is made to follow the core (`override_action`, which recomputes its cached
//!   Q(s, a)), so both keep learning the same experience.
//! - **Learning.** Both agents `learn` the step; their learning outcomes (resonance with node j,
//!   commit, eviction, overwrite, drop; for R-FALCON also reward or penalty) and Q_new are
//!   compared, then the node counts, every template value and every confidence.
//!
//! The first disagreement of any kind (winner, action, learning outcome or node count) is the
//! *first divergence*; the counters say how many of each kind followed. A learning outcome that
//! differs means the networks no longer hold the same nodes; later value differences are a
//! consequence of it.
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
    ActionSet, CapacityPolicy, Exploration, Feedback, InputPolicy, LearnOutcome, Next, Params,
    Pattern, QReadout, RFalcon, SarsaMode, TdFalcon, TdRule, Winner,
};
use minefield::{ACTIONS, Config as FieldConfig, Minefield, Observation, Outcome, RewardScheme,
    STATE_DIM, Step};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::agents::{AgentKind, CAPACITIES, DEFAULT_CAPACITY};
use crate::cli::{CliError, OptionArgs, Readout, Reward};
use crate::experiment::run_seeds;
use crate::reference::{
    RefConfidenceParams, RefDecayOn, RefEpsilonSchedule, RefLearnOutcome, RefNext, RefOnCapacity,
    RefParams, RefPolicy, RefQReadout, RefReactiveAgent, RefSarsaMode, RefTdAgent, RefTdRule,
    RefTieBreak,
};
use crate::report;

/// Two choice values closer than this are a near-tie: `f32` and `f64` may order them differently.
///
/// A choice value is a sum of at most 25 products and quotients of values in `[0, 1]` divided by
/// α + |w| (Eq. 1); its `f32` relative rounding error is bounded by about 25 · 2⁻²⁴ ≈ 1.5e-6,
/// and T ≤ 1. The tolerance leaves a factor of about 7 over that bound.
pub const CHOICE_TOLERANCE: f64 = 1e-5;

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
    /// Largest |Q_core − Q_ref| over every valid action of every query (R-FALCON: the
    /// action-template readout).
    pub max_q_diff: f64,
    /// Largest |Q_new,core − Q_new,ref| over the learning steps (TD-FALCON).
    pub max_q_new_diff: f64,
    /// Largest |T_core − T_ref| of the winner's choice value, over queries with the same winner.
    pub max_choice_diff: f64,
    /// Largest template difference over the nodes, while the node counts agree.
    pub max_weight_diff: f64,
    /// Largest confidence difference over the nodes, while the node counts agree.
    pub max_confidence_diff: f64,
    /// Largest |ε_core − ε_ref| at the start of a trial (before the reference takes the core's).
    pub max_epsilon_diff: f64,
    /// Largest |nodes_core − nodes_ref| after any step.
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
    /// Learning presentations whose outcomes differed.
    pub learn_mismatches: u64,
    /// Times the reference's generator was re-synchronized to the core's.
    pub rng_resyncs: u64,
    /// The first disagreement, `None` (JSON `null`) if there was none.
    pub first_divergence: Option<Divergence>,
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
    let _ = writeln!(
        out,
        "  moves                {:>10}   identical actions {:.5} ({} differ)",
        c.steps, c.action_agreement, c.action_disagreements
    );
    let _ = writeln!(out, "  max |Q diff|         {:>10.3e}", c.max_q_diff);
    let _ = writeln!(out, "  max |Q_new diff|     {:>10.3e}", c.max_q_new_diff);
    let _ = writeln!(out, "  max |choice diff|    {:>10.3e}", c.max_choice_diff);
    let _ = writeln!(out, "  max |weight diff|    {:>10.3e}", c.max_weight_diff);
    let _ = writeln!(out, "  max |confidence diff|{:>10.3e}", c.max_confidence_diff);
    let _ = writeln!(out, "  max |epsilon diff|   {:>10.3e}", c.max_epsilon_diff);
    let _ = writeln!(
        out,
        "  nodes                {:>10}   core {} / reference {}, largest difference {}",
        "", c.core_nodes, c.reference_nodes, c.node_count_diff_max
    );
    let _ = writeln!(
        out,
        "  winner queries       {:>10}   {} differ ({} near-ties under {:.0e})",
        c.winner_queries, c.winner_mismatches, c.near_ties, CHOICE_TOLERANCE
    );
    let _ = writeln!(
        out,
        "  learning mismatches  {:>10}   generator re-syncs {}",
        c.learn_mismatches, c.rng_resyncs
    );
    match &c.first_divergence {
        None => {
            let _ = writeln!(out, "  first divergence     none");
        }
        Some(d) => {
            let _ = writeln!(
                out,
                "  first divergence     trial {}, step {}: {:?}, {}",
                d.trial, d.step, d.kind, d.detail
            );
            let _ = writeln!(
                out,
                "    actions core {:?} / reference {:?}; choice margin {:.3e}; value margin {}",
                d.core_action,
                d.reference_action,
                d.choice_margin,
                d.value_margin
                    .map_or_else(|| "-".to_string(), |m| format!("{m:.3e}"))
            );
            let _ = writeln!(out, "    core values      {}", values_text(&d.core_values));
            let _ = writeln!(out, "    reference values {}", values_text(&d.reference_values));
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
    menu!(1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192)
}

fn run_with<const CAP: usize>(spec: &LockstepSpec) -> Result<Comparison, CliError> {
    let mut params = spec.params;
    if let Some(rule) = spec.kind.td_rule() {
        params.td.rule = rule;
    }
    let config = params.check()?;
    let reference = reference_params(&params, spec.capacity)?;
    let mut pair: Box<dyn Pair> = match spec.kind.td_rule() {
        Some(_) => Box::new(TdPair::<CAP> {
            core: Box::new(TdFalcon::new(&config)),
            reference: RefTdAgent::new(reference, STATE_DIM, ACTIONS),
        }),
        None => Box::new(ReactivePair::<CAP> {
            core: Box::new(RFalcon::new(&config)),
            reference: RefReactiveAgent::new(reference, STATE_DIM, ACTIONS),
            gamma: params.reactive.contribution,
        }),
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
            let query = pair.query(&observation);
            t.absorb_query(&query, at);
            let (a_core, a_ref) = pair.act(&observation, &mut rng_core, &mut rng_ref);
            t.steps += 1;
            if a_core != a_ref {
                t.action_disagreements += 1;
                t.diverge(
                    DivergenceKind::Action,
                    at,
                    &query,
                    (Some(a_core), Some(a_ref)),
                    format!("core moves {a_core}, reference {a_ref}"),
                );
                pair.follow(a_core);
            }
            t.resync(&rng_core, &mut rng_ref);
            let step = env
                .step(a_core)
                .map_err(|e| CliError(format!("{e:?}")))?;
            let learned = pair.learn(&step, &mut rng_core, &mut rng_ref);
            t.resync(&rng_core, &mut rng_ref);
            if let Some(d) = learned.q_new_diff {
                t.max_q_new_diff = t.max_q_new_diff.max(d);
            }
            if let Some(detail) = learned.mismatch {
                t.learn_mismatches += 1;
                t.diverge(
                    DivergenceKind::Learn,
                    at,
                    &query,
                    (Some(a_core), Some(a_ref)),
                    detail,
                );
            }
            let (n_core, n_ref) = pair.nodes();
            let diff = n_core.abs_diff(n_ref);
            t.node_count_diff_max = t.node_count_diff_max.max(diff);
            if diff > 0 {
                t.diverge(
                    DivergenceKind::NodeCount,
                    at,
                    &query,
                    (Some(a_core), Some(a_ref)),
                    format!("core has {n_core} nodes, reference {n_ref}"),
                );
            } else {
                let (w, c) = pair.weight_diff();
                t.max_weight_diff = t.max_weight_diff.max(w);
                t.max_confidence_diff = t.max_confidence_diff.max(c);
            }
            observation = step.observation;
            if step.outcome.is_some() {
                break;
            }
        }
        pair.end_trial();
    }
    let (core_nodes, reference_nodes) = pair.nodes();
    let (field_seed, agent_seed) = run_seeds(spec.seed, 0);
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
            "core_scalar": "f32",
            "reference_scalar": "f64",
            "choice_tolerance": CHOICE_TOLERANCE,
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
        learn_mismatches: t.learn_mismatches,
        rng_resyncs: t.rng_resyncs,
        first_divergence: t.first,
    })
}

/// The running counters of a lockstep run.
#[derive(Default)]
struct Tally {
    steps: u64,
    action_disagreements: u64,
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
    rng_resyncs: u64,
    first: Option<Divergence>,
}

impl Tally {
    fn absorb_query(&mut self, q: &Query, at: (u32, u32)) {
        for (c, r) in q.core_values.iter().zip(&q.reference_values) {
            if let (Some(c), Some(r)) = (c, r) {
                self.max_q_diff = self.max_q_diff.max((c - r).abs());
            }
        }
        for w in &q.winners {
            self.winner_queries += 1;
            if w.core == w.reference {
                self.max_choice_diff = self
                    .max_choice_diff
                    .max((w.core_choice - w.reference_choice).abs());
                continue;
            }
            self.winner_mismatches += 1;
            let near = w.margin < CHOICE_TOLERANCE;
            if near {
                self.near_ties += 1;
            }
            let name = |n: Option<usize>| n.map_or_else(|| "uncommitted".to_string(), |j| j.to_string());
            let detail = format!(
                "{}winner of {}: core node {} (T = {:.9}), reference node {} (T = {:.9}, margin {:.3e})",
                if near { "near-tie: " } else { "" },
                w.label,
                name(w.core),
                w.core_choice,
                name(w.reference),
                w.reference_choice,
                w.margin
            );
            self.diverge(DivergenceKind::Winner, at, q, (None, None), detail);
        }
    }

    fn diverge(
        &mut self,
        kind: DivergenceKind,
        (trial, step): (u32, u32),
        q: &Query,
        (core_action, reference_action): (Option<usize>, Option<usize>),
        detail: String,
    ) {
        if self.first.is_some() {
            return;
        }
        self.first = Some(Divergence {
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
        });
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

/// What a learning step compared.
struct Learned {
    q_new_diff: Option<f64>,
    mismatch: Option<String>,
}

/// A core agent and a reference agent of the same kind.
trait Pair {
    /// Starts a trial; returns the ε difference before the reference takes the core's ε.
    fn begin_trial(&mut self, start_reward: f32) -> f64;
    fn query(&self, observation: &Observation) -> Query;
    fn act(&mut self, observation: &Observation, core: &mut Pcg32, reference: &mut Pcg32)
    -> (usize, usize);
    /// Makes the reference take `action` instead of its own choice.
    fn follow(&mut self, action: usize);
    fn learn(&mut self, step: &Step, core: &mut Pcg32, reference: &mut Pcg32) -> Learned;
    fn end_trial(&mut self);
    fn nodes(&self) -> (usize, usize);
    /// (largest template difference, largest confidence difference) over the common nodes.
    fn weight_diff(&self) -> (f64, f64);
}

fn widen(state: &[f32]) -> Vec<f64> {
    state.iter().map(|&v| f64::from(v)).collect()
}

fn valid_set(observation: &Observation) -> ActionSet {
    ActionSet::from_mask(u32::from(observation.valid))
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
        LearnOutcome::Resonated { index } => format!("resonated {index}"),
        LearnOutcome::Committed { index } => format!("committed {index}"),
        LearnOutcome::Evicted { index, .. } => format!("evicted {index}"),
        LearnOutcome::Overwritten { index } => format!("overwritten {index}"),
        LearnOutcome::Dropped => "dropped".into(),
    }
}

fn ref_outcome_text(o: &RefLearnOutcome) -> String {
    match *o {
        RefLearnOutcome::Resonated(j) => format!("resonated {j}"),
        RefLearnOutcome::Committed(j) => format!("committed {j}"),
        RefLearnOutcome::Evicted { index, .. } => format!("evicted {index}"),
        RefLearnOutcome::Overwritten(j) => format!("overwritten {j}"),
        RefLearnOutcome::Dropped => "dropped".into(),
    }
}

fn max_abs_diff(a: &[f32], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (f64::from(x) - y).abs())
        .fold(0.0, f64::max)
}

/// The template and confidence differences of index-aligned nodes.
fn node_diffs<'a>(
    core: &[falcon_core::Category<f32, STATE_DIM, ACTIONS>],
    reference: impl Iterator<Item = &'a crate::reference::RefNode>,
) -> (f64, f64) {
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

struct TdPair<const CAP: usize> {
    core: Box<TdFalcon<f32, STATE_DIM, ACTIONS, CAP>>,
    reference: RefTdAgent,
}

impl<const CAP: usize> Pair for TdPair<CAP> {
    fn begin_trial(&mut self, _start_reward: f32) -> f64 {
        let core = f64::from(self.core.epsilon());
        let diff = (core - self.reference.epsilon()).abs();
        self.reference.set_epsilon(core);
        diff
    }

    fn query(&self, observation: &Observation) -> Query {
        let valid = valid_set(observation);
        let net = self.core.network();
        let choices = net.predict_actions(&observation.state, valid, &net.contribution());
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
                label: format!("action {a}"),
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
        let a = self
            .core
            .act(&observation.state, valid_set(observation), core)
            .expect("the minefield gives valid input");
        let b = self
            .reference
            .act(&widen(&observation.state), observation.valid, reference);
        (a, b)
    }

    fn follow(&mut self, action: usize) {
        self.reference.override_action(action);
    }

    fn learn(&mut self, step: &Step, core: &mut Pcg32, reference: &mut Pcg32) -> Learned {
        let obs = &step.observation;
        let valid = valid_set(obs);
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
        let c = self
            .core
            .learn(step.reward, next, core)
            .expect("the minefield gives valid input");
        let r = self
            .reference
            .learn(f64::from(step.reward), ref_next, reference);
        let (co, ro) = (outcome_text(&c.outcome), ref_outcome_text(&r.outcome));
        Learned {
            q_new_diff: Some((f64::from(c.q_new) - r.q_new).abs()),
            mismatch: (co != ro).then(|| {
                format!(
                    "learning: core {co} (Q_new {:.9}), reference {ro} (Q_new {:.9})",
                    c.q_new, r.q_new
                )
            }),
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
            self.reference.network().nodes().iter(),
        )
    }
}

struct ReactivePair<const CAP: usize> {
    core: Box<RFalcon<f32, STATE_DIM, ACTIONS, CAP>>,
    reference: RefReactiveAgent,
    gamma: [f32; 3],
}

impl<const CAP: usize> Pair for ReactivePair<CAP> {
    fn begin_trial(&mut self, start_reward: f32) -> f64 {
        self.core
            .begin_trial(start_reward)
            .expect("rewards lie in [0, 1]");
        self.reference.begin_trial(f64::from(start_reward));
        0.0
    }

    fn query(&self, observation: &Observation) -> Query {
        let net = self.core.network();
        let pattern = Pattern::<f32, STATE_DIM, ACTIONS>::new(
            &observation.state,
            &[1.0; ACTIONS],
            &[1.0, 0.0],
            InputPolicy::Reject,
        )
        .expect("the minefield gives valid input");
        let choice = net.predict(&pattern, &self.gamma);
        let core_template = match choice.winner {
            Winner::Committed(j) => *net.categories()[j].action_template(),
            Winner::Uncommitted => [1.0; ACTIONS],
        };
        let state = widen(&observation.state);
        let (winner, template) = self.reference.predict(&state);
        let (_, t) = self.reference.network().predict(
            &state,
            &[1.0; ACTIONS],
            &[1.0, 0.0],
            self.reference.params().rfalcon_gamma,
        );
        let valid = |a: usize| observation.is_valid(a);
        Query {
            core_values: (0..ACTIONS)
                .map(|a| valid(a).then(|| f64::from(core_template[a])))
                .collect(),
            reference_values: (0..ACTIONS)
                .map(|a| valid(a).then(|| template[a]))
                .collect(),
            winners: vec![WinnerPair {
                label: "the state".into(),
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
        let a = self
            .core
            .act(&observation.state, valid_set(observation), core)
            .expect("the minefield gives valid input");
        let b = self
            .reference
            .act(&widen(&observation.state), observation.valid, reference);
        (a, b)
    }

    fn follow(&mut self, action: usize) {
        self.reference.override_action(action);
    }

    fn learn(&mut self, step: &Step, _core: &mut Pcg32, _reference: &mut Pcg32) -> Learned {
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
        let co = c.outcome.as_ref().map(outcome_text);
        let ro = r.outcome.as_ref().map(ref_outcome_text);
        let same = c.feedback == feedback && co == ro;
        Learned {
            q_new_diff: None,
            mismatch: (!same).then(|| {
                format!(
                    "learning: core {:?} {:?}, reference {:?} {:?}",
                    c.feedback, co, feedback, ro
                )
            }),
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
            self.reference.network().nodes().iter(),
        )
    }
}
