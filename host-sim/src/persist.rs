//! Snapshots on the host: `run --save`, `eval` and `inspect`.
//!
//! The bytes are the format of `falcon_core::snapshot` (postcard, CRC-32 guarded, checked on
//! load), the same a device writes to flash. This module adds files and the two commands:
//!
//! - [`save_file`] writes a snapshot through a temporary file and a rename
//!   ([`crate::report::write_atomic`]), so a failed save never destroys an existing snapshot;
//! - [`load_agent`] reads a snapshot of any scalar and capacity of the simulator's menu
//!   ([`crate::agents::CAPACITIES`]): it dispatches on what the file records;
//! - `eval` ([`eval`]) plays fresh minefield trials greedily, without learning, and reports the
//!   success rate;
//! - `inspect` ([`inspect`]) prints the parameters, the node count, a confidence histogram and
//!   the categories read as rules: a box of sonar readings and a target bearing, an action, and
//!   the range of Q values the node has learned.
//!
//! Files are untrusted input: every failure (unreadable file, corrupted or truncated bytes, a
//! snapshot of another shape) is a [`CliError`] with one clear line, which the command line
//! prints before exiting with status 2.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use falcon_core::Snapshot;
use falcon_core::snapshot::{self, ScalarKind, SnapshotInfo, SnapshotKind};
use falcon_core::{Exploration, Params, RFalcon, Scalar, TdFalcon, TdRule, TdStats};
use fixed::types::I16F16;
use minefield::{ACTIONS, BEARINGS, Config as FieldConfig, Minefield, Observation, Outcome};
use minefield::{RewardScheme, SONARS, STATE_DIM};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;
use serde_json::json;

use crate::agents::CAPACITIES;
use crate::agents::valid;
use crate::cli::{CliError, FieldArgs};
use crate::report;

/// The largest file `load_agent` reads: a snapshot of the largest capacity of the menu.
pub const MAX_FILE_LEN: usize = snapshot::max_len(STATE_DIM, ACTIONS, 8192);

/// Stack of the thread that loads and runs a snapshot: a network of the largest capacity is
/// built on the stack before it is boxed.
const LOAD_STACK: usize = 64 << 20;

/// Mixed into the `eval` seed, so that `eval --seed S` does not replay the minefields of a
/// training run with `--seed S`.
const EVAL_SALT: u64 = 0x5EED_E7A1_0000_0000;

/// `eval`: greedy trials of a saved agent.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// The snapshot to evaluate (written by `run --save`).
    #[arg(long)]
    pub load: PathBuf,
    /// Trials to play.
    #[arg(long, default_value_t = 500)]
    pub trials: u32,
    /// Seed of the trials' minefields and of the agent's tie-breaking.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The field.
    #[command(flatten)]
    pub field: FieldArgs,
    /// Print the result as one JSON object (keys `success`, `hit_mine`, `timeout`, ...).
    #[arg(long)]
    pub json: bool,
}

/// `inspect`: what a snapshot holds.
#[derive(Debug, Clone, clap::Args)]
pub struct InspectArgs {
    /// The snapshot file.
    pub path: PathBuf,
    /// Print at most this many rules (all by default).
    #[arg(long)]
    pub max_rules: Option<usize>,
}

/// Writes snapshot `bytes` to `path` atomically, after checking that they load.
pub fn save_file(path: &Path, bytes: &[u8]) -> Result<SnapshotInfo, CliError> {
    let info = snapshot::inspect(bytes)
        .map_err(|e| CliError(format!("refusing to save a bad snapshot: {e}")))?;
    report::write_atomic(path, bytes).map_err(|e| {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let _ = std::fs::remove_file(tmp);
        CliError(format!("cannot write {}: {e}", path.display()))
    })?;
    Ok(info)
}

/// Reads a snapshot file (at most [`MAX_FILE_LEN`] bytes).
pub fn read_file(path: &Path) -> Result<Vec<u8>, CliError> {
    let at = |e: std::io::Error| CliError(format!("cannot read {}: {e}", path.display()));
    let len = std::fs::metadata(path).map_err(at)?.len();
    if len > MAX_FILE_LEN as u64 {
        return Err(CliError(format!(
            "{}: {len} bytes is larger than any snapshot host-sim reads ({MAX_FILE_LEN})",
            path.display()
        )));
    }
    std::fs::read(path).map_err(at)
}

/// One committed category node, as `f32`.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeView {
    /// The state template (sonar readings, their complements, the one-hot bearing).
    pub state: Vec<f32>,
    /// The action template.
    pub action: Vec<f32>,
    /// The reward template (w1, w2): the node has learned Q values in [w1, 1 − w2].
    pub reward: [f32; 2],
    /// The confidence.
    pub confidence: f32,
    /// The step at which it last learned.
    pub last_used: u32,
}

/// A loaded minefield agent of any scalar and capacity.
pub trait LoadedAgent: Send {
    /// Starts a trial (R-FALCON's r_{t−1}).
    fn begin_trial(&mut self, start_reward: f32) -> Result<(), falcon_core::Error>;
    /// The agent's greedy move: no exploration, no learning.
    fn act(
        &mut self,
        observation: &Observation,
        rng: &mut Pcg32,
    ) -> Result<usize, falcon_core::Error>;
    /// The committed nodes.
    fn nodes(&self) -> Vec<NodeView>;
    /// The network's counters.
    fn network_stats(&self) -> falcon_core::Stats;
    /// A TD agent's counters and ε.
    fn td_state(&self) -> Option<(TdStats, f32)>;
}

fn views<S: Scalar, const CAP: usize>(
    net: &falcon_core::Falcon<S, STATE_DIM, ACTIONS, CAP>,
) -> Vec<NodeView> {
    net.categories()
        .iter()
        .map(|n| NodeView {
            state: n.state_template().iter().map(|v| v.to_f32()).collect(),
            action: n.action_template().iter().map(|v| v.to_f32()).collect(),
            reward: n.reward_template().map(S::to_f32),
            confidence: n.confidence().to_f32(),
            last_used: n.last_used(),
        })
        .collect()
}

struct Td<S: Scalar, const CAP: usize>(Box<TdFalcon<S, STATE_DIM, ACTIONS, CAP>>);

impl<S: Scalar + Send, const CAP: usize> LoadedAgent for Td<S, CAP> {
    fn begin_trial(&mut self, _start_reward: f32) -> Result<(), falcon_core::Error> {
        Ok(())
    }

    fn act(
        &mut self,
        observation: &Observation,
        rng: &mut Pcg32,
    ) -> Result<usize, falcon_core::Error> {
        self.0
            .act_greedy(&observation.state, valid(observation), rng)
    }

    fn nodes(&self) -> Vec<NodeView> {
        views(self.0.network())
    }

    fn network_stats(&self) -> falcon_core::Stats {
        self.0.network().stats()
    }

    fn td_state(&self) -> Option<(TdStats, f32)> {
        Some((self.0.stats(), self.0.epsilon()))
    }
}

struct Reactive<S: Scalar, const CAP: usize>(Box<RFalcon<S, STATE_DIM, ACTIONS, CAP>>);

impl<S: Scalar + Send, const CAP: usize> LoadedAgent for Reactive<S, CAP> {
    fn begin_trial(&mut self, start_reward: f32) -> Result<(), falcon_core::Error> {
        self.0.begin_trial(start_reward)
    }

    fn act(
        &mut self,
        observation: &Observation,
        rng: &mut Pcg32,
    ) -> Result<usize, falcon_core::Error> {
        // R-FALCON's choice is its policy: the best action of the winning node (spec §5).
        self.0.act(&observation.state, valid(observation), rng)
    }

    fn nodes(&self) -> Vec<NodeView> {
        views(self.0.network())
    }

    fn network_stats(&self) -> falcon_core::Stats {
        self.0.network().stats()
    }

    fn td_state(&self) -> Option<(TdStats, f32)> {
        None
    }
}

fn load_with<S: Scalar + Send + 'static, const CAP: usize>(
    kind: SnapshotKind,
    bytes: &[u8],
) -> Result<Box<dyn LoadedAgent>, falcon_core::SnapshotError> {
    Ok(match kind {
        SnapshotKind::TdFalcon => Box::new(Td(Box::new(
            TdFalcon::<S, STATE_DIM, ACTIONS, CAP>::load(bytes)?,
        ))),
        _ => Box::new(Reactive(Box::new(
            RFalcon::<S, STATE_DIM, ACTIONS, CAP>::load(bytes)?,
        ))),
    })
}

/// Checks a snapshot and loads the agent it holds, at the capacity it records if that is in
/// the menu, else at the smallest capacity of the menu that holds its nodes (the decisions are
/// the same). Needs a stack of a few MiB for the largest capacities (see [`with_large_stack`]).
pub fn load_agent(bytes: &[u8]) -> Result<(SnapshotInfo, Box<dyn LoadedAgent>), CliError> {
    let info = snapshot::inspect(bytes)?;
    if info.kind == SnapshotKind::Network {
        return Err(CliError(
            "the snapshot holds a bare network without a policy; eval needs an agent".into(),
        ));
    }
    if [info.state, info.action] != [STATE_DIM, ACTIONS] {
        return Err(CliError(format!(
            "the snapshot's network has {} state values and {} actions; host-sim reads \
             minefield agents ({STATE_DIM} and {ACTIONS})",
            info.state, info.action
        )));
    }
    let capacity = if CAPACITIES.contains(&info.capacity) {
        info.capacity
    } else {
        *CAPACITIES
            .iter()
            .find(|&&c| c >= info.nodes)
            .ok_or_else(|| {
                CliError(format!(
                    "the snapshot has {} nodes, more than host-sim's largest capacity",
                    info.nodes
                ))
            })?
    };
    macro_rules! menu {
        ($($cap:literal),*) => {
            match (info.scalar, capacity) {
                $((ScalarKind::F32, $cap) => load_with::<f32, $cap>(info.kind, bytes),)*
                $((ScalarKind::I16F16, $cap) => load_with::<I16F16, $cap>(info.kind, bytes),)*
                _ => return Err(CliError(format!("capacity {capacity} is not compiled in"))),
            }
        };
    }
    let agent = menu!(16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192)?;
    Ok((info, agent))
}

/// Runs `f` on a thread with a large stack (for the largest networks) and returns its result.
/// A panic of `f` is passed on, not hidden.
pub fn with_large_stack<T: Send>(f: impl FnOnce() -> T + Send) -> Result<T, CliError> {
    std::thread::scope(|scope| {
        let handle = std::thread::Builder::new()
            .stack_size(LOAD_STACK)
            .spawn_scoped(scope, f)
            .map_err(|e| CliError(format!("cannot start a thread: {e}")))?;
        match handle.join() {
            Ok(v) => Ok(v),
            Err(panic) => std::panic::resume_unwind(panic),
        }
    })
}

/// The paper's name of the agent a snapshot holds.
pub fn agent_name(info: &SnapshotInfo) -> &'static str {
    match info.kind {
        SnapshotKind::Network => "FALCON network",
        SnapshotKind::RFalcon => "R-FALCON",
        SnapshotKind::TdFalcon => match info.params.td.rule {
            TdRule::QLearning => "Q-FALCON",
            TdRule::BoundedQLearning => "BQ-FALCON",
            TdRule::Sarsa => "S-FALCON",
            TdRule::BoundedSarsa => "BS-FALCON",
        },
    }
}

/// What greedy play of a loaded agent achieved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalResult {
    /// Trials played.
    pub trials: u32,
    /// Fraction that reached the target.
    pub success: f64,
    /// Fraction that hit a mine.
    pub hit_mine: f64,
    /// Fraction that ran out of moves.
    pub timeout: f64,
    /// Σ steps / Σ shortest distance over the successful trials.
    pub normalized_step: Option<f64>,
}

/// Plays `trials` fresh minefield trials with `agent`'s greedy moves (no learning). Trial 1 is
/// the layout of `Minefield::new(field, seed ^ salt)`; later trials continue that stream; the
/// agent's ties are broken by its own `Pcg32`.
pub fn evaluate(
    agent: &mut dyn LoadedAgent,
    field: FieldConfig,
    trials: u32,
    seed: u64,
) -> Result<EvalResult, CliError> {
    let field_seed = seed ^ EVAL_SALT;
    let mut env = Minefield::new(field, field_seed)?;
    let mut rng = Pcg32::seed_from_u64(field_seed ^ 0xA5A5_A5A5_5A5A_5A5A);
    let (mut success, mut mine, mut timeout) = (0u32, 0u32, 0u32);
    let (mut steps, mut distance) = (0u64, 0u64);
    for trial in 0..trials {
        let mut observation = if trial == 0 {
            env.observation()
        } else {
            env.reset(None)
        };
        agent.begin_trial(env.current_reward())?;
        let outcome = loop {
            let action = agent.act(&observation, &mut rng)?;
            let step = env.step(action)?;
            observation = step.observation;
            if let Some(outcome) = step.outcome {
                break outcome;
            }
        };
        match outcome {
            Outcome::Target => {
                success += 1;
                steps += u64::from(env.steps());
                distance += u64::from(env.shortest_distance());
            }
            Outcome::Mine => mine += 1,
            Outcome::Timeout => timeout += 1,
        }
    }
    let n = f64::from(trials.max(1));
    Ok(EvalResult {
        trials,
        success: f64::from(success) / n,
        hit_mine: f64::from(mine) / n,
        timeout: f64::from(timeout) / n,
        normalized_step: (distance > 0).then(|| steps as f64 / distance as f64),
    })
}

/// The `eval` command.
pub fn eval(args: &EvalArgs) -> Result<(), CliError> {
    if args.trials == 0 {
        return Err(CliError("trials must be at least 1".into()));
    }
    let field = args.field.config(RewardScheme::Delayed)?;
    let bytes = read_file(&args.load)?;
    let (info, result) = with_large_stack(|| -> Result<_, CliError> {
        let (info, mut agent) = load_agent(&bytes).map_err(|e| at(&args.load, e))?;
        let result = evaluate(agent.as_mut(), field, args.trials, args.seed)?;
        Ok((info, result))
    })??;
    if args.json {
        let doc = json!({
            "snapshot": args.load.display().to_string(),
            "agent": agent_name(&info),
            "scalar": info.scalar.name(),
            "capacity": info.capacity,
            "nodes": info.nodes,
            "trials": result.trials,
            "seed": args.seed,
            "success": result.success,
            "hit_mine": result.hit_mine,
            "timeout": result.timeout,
            "normalized_step": result.normalized_step,
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        println!(
            "{} ({}, capacity {}, {} nodes) from {}: {} greedy trials, seed {}",
            agent_name(&info),
            info.scalar,
            info.capacity,
            info.nodes,
            args.load.display(),
            result.trials,
            args.seed
        );
        let step = result
            .normalized_step
            .map_or_else(|| "-".to_string(), |s| format!("{s:.3}"));
        println!(
            "success {:.1}%, hit mine {:.1}%, timeout {:.1}%, normalized step {step}",
            100.0 * result.success,
            100.0 * result.hit_mine,
            100.0 * result.timeout
        );
    }
    Ok(())
}

/// Prefixes an error with the file it came from.
fn at(path: &Path, e: CliError) -> CliError {
    CliError(format!("{}: {}", path.display(), e.0))
}

/// The `inspect` command.
pub fn inspect(args: &InspectArgs) -> Result<(), CliError> {
    let bytes = read_file(&args.path)?;
    let text = with_large_stack(|| -> Result<String, CliError> {
        let (info, agent) = load_agent(&bytes).map_err(|e| at(&args.path, e))?;
        Ok(describe(&args.path, &info, agent.as_ref(), args.max_rules))
    })??;
    print!("{text}");
    Ok(())
}

/// The report of `inspect`.
pub fn describe(
    path: &Path,
    info: &SnapshotInfo,
    agent: &dyn LoadedAgent,
    max_rules: Option<usize>,
) -> String {
    let mut out = String::new();
    let nodes = agent.nodes();
    let stats = agent.network_stats();
    let _ = writeln!(
        out,
        "{}: {} ({}), snapshot format {}, {} bytes",
        path.display(),
        info.kind,
        agent_name(info),
        info.version,
        info.len
    );
    let _ = writeln!(
        out,
        "network: {}, {} state values, {} actions, capacity {}, {} committed nodes (+1 \
         uncommitted), step clock {}",
        info.scalar, info.state, info.action, info.capacity, info.nodes, info.clock
    );
    let _ = writeln!(
        out,
        "counters: {} evictions, {} drops, {} pruned, {} overwrites",
        stats.evictions, stats.drops, stats.pruned, stats.overwrites
    );
    if let Some((td, epsilon)) = agent.td_state() {
        let _ = writeln!(
            out,
            "agent: {} trials, {} learning steps, {} clamp events, epsilon {epsilon}",
            td.trials, td.steps, td.clamps
        );
    }
    out.push_str(&describe_params(&info.params, info.kind));
    out.push_str(&histogram(&nodes));
    let shown = max_rules.unwrap_or(nodes.len()).min(nodes.len());
    // A TD node's reward template holds the Q values it learned; R-FALCON's the rewards.
    let value = if info.kind == SnapshotKind::RFalcon {
        "reward"
    } else {
        "Q"
    };
    let _ = writeln!(
        out,
        "rules ({shown} of {}): IF sonar in [min, max] (left, front-left, front, front-right, \
         right; 1 = adjacent obstacle) AND target bearing THEN action, {value} in [lo, hi]",
        nodes.len()
    );
    for (j, node) in nodes.iter().take(shown).enumerate() {
        let _ = writeln!(out, "  {}", rule(j, node, value));
    }
    out
}

fn describe_params(p: &Params, kind: SnapshotKind) -> String {
    let mut out = String::from("parameters:\n");
    let three = |v: [f32; 3]| format!("{} {} {}", v[0], v[1], v[2]);
    let c = &p.confidence;
    let _ = writeln!(out, "  choice alpha          {}", three(p.choice));
    let _ = writeln!(out, "  learning rate beta    {}", three(p.learning_rate));
    let _ = writeln!(out, "  contribution gamma    {}", three(p.contribution));
    let _ = writeln!(out, "  vigilance rho         {}", three(p.vigilance));
    let _ = writeln!(
        out,
        "  prediction vigilance  {}",
        three(p.prediction_vigilance)
    );
    let _ = writeln!(
        out,
        "  match tracking {}, overwrite on perfect state match {}, when full {:?}, inputs \
         outside [0, 1] {:?}",
        p.match_tracking, p.overwrite_on_perfect_state_match, p.on_capacity, p.input_policy
    );
    let _ = writeln!(
        out,
        "  confidence: initial {}, reinforce {}, penalize {}, decay {}, prune below {}",
        c.initial, c.reinforce, c.penalize, c.decay, c.prune_threshold
    );
    match kind {
        SnapshotKind::TdFalcon => {
            let t = &p.td;
            let _ = writeln!(
                out,
                "  TD: {:?}, learning rate {}, discount {}, initial Q {}, readout {:?}, success \
                 value {}, failure value {}, SARSA {:?}{}",
                t.rule,
                t.learning_rate,
                t.discount,
                t.initial_q,
                t.readout,
                t.success_value,
                t.failure_value,
                t.sarsa,
                if t.immediate_reward_as_q {
                    ", Q_new = r"
                } else {
                    ""
                }
            );
            let e = match p.exploration {
                Exploration::EpsilonGreedy { start, decay, min } => {
                    format!("epsilon-greedy, start {start}, decay {decay} per trial, min {min}")
                }
                Exploration::Greedy => "greedy".to_string(),
                Exploration::Softmax { temperature } => {
                    format!("softmax, temperature {temperature}")
                }
            };
            let _ = writeln!(out, "  exploration: {e}");
        }
        SnapshotKind::RFalcon => {
            let r = &p.reactive;
            let _ = writeln!(
                out,
                "  R-FALCON: contribution {}, learn on terminal steps only {}, random ties {}",
                three(r.contribution),
                r.learn_on_terminal_only,
                r.random_ties
            );
        }
        SnapshotKind::Network => {}
    }
    out
}

/// Ten bins of width 0.1; the last one holds 1.0.
fn histogram(nodes: &[NodeView]) -> String {
    let mut bins = [0usize; 10];
    for n in nodes {
        let b = ((n.confidence * 10.0) as usize).min(9);
        bins[b] += 1;
    }
    let most = bins.iter().copied().max().unwrap_or(0).max(1);
    let mut out = String::from("confidence histogram:\n");
    for (b, &count) in bins.iter().enumerate() {
        let bar = "#".repeat((count * 40).div_ceil(most));
        let close = if b == 9 { ']' } else { ')' };
        let _ = writeln!(
            out,
            "  [{:.1}, {:.1}{close} {count:>6} {bar}",
            b as f32 / 10.0,
            (b + 1) as f32 / 10.0
        );
    }
    out
}

/// The five moves (and sonar directions), left to right.
const MOVES: [&str; ACTIONS] = ["left", "front-left", "front", "front-right", "right"];

/// Relative bearings of the target, clockwise from the heading.
const BEARING_NAMES: [&str; BEARINGS] = [
    "front",
    "front-right",
    "right",
    "back-right",
    "back",
    "back-left",
    "left",
    "front-left",
];

/// One node as a rule; `value` names what the reward template holds.
fn rule(j: usize, node: &NodeView, value: &str) -> String {
    let mut s = format!("#{j:<4} IF sonar");
    for i in 0..SONARS {
        let lo = node.state.get(i).copied().unwrap_or(0.0);
        let hi = 1.0 - node.state.get(SONARS + i).copied().unwrap_or(0.0);
        let _ = write!(s, " [{lo:.2},{hi:.2}]");
    }
    let bearing = node.state.get(2 * SONARS..).unwrap_or(&[]);
    let set: Vec<&str> = bearing
        .iter()
        .zip(BEARING_NAMES)
        .filter(|&(&v, _)| v >= 0.5)
        .map(|(_, name)| name)
        .collect();
    let target = if set.is_empty() {
        "any".to_string()
    } else {
        set.join("|")
    };
    let _ = write!(s, " AND target {target} THEN {}", action_text(&node.action));
    let _ = write!(
        s,
        ", {value} in [{:.3}, {:.3}]  (confidence {:.3}, last used at step {})",
        node.reward[0],
        1.0 - node.reward[1],
        node.confidence,
        node.last_used
    );
    s
}

/// A one-hot action template is "move NAME"; R-FALCON's penalty template (all ones but one) is
/// "not NAME"; anything else is the vector.
fn action_text(action: &[f32]) -> String {
    let ones: Vec<usize> = (0..action.len()).filter(|&a| action[a] == 1.0).collect();
    let zeros: Vec<usize> = (0..action.len()).filter(|&a| action[a] == 0.0).collect();
    let name = |a: usize| MOVES.get(a).copied().unwrap_or("?");
    if ones.len() == 1 && zeros.len() + 1 == action.len() {
        format!("move {}", name(ones[0]))
    } else if zeros.len() == 1 && ones.len() + 1 == action.len() {
        format!("not {}", name(zeros[0]))
    } else {
        let values: Vec<String> = action.iter().map(|v| format!("{v:.2}")).collect();
        format!("action [{}]", values.join(" "))
    }
}
