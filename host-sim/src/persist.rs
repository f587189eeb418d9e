//! Snapshots on the host: the files of `run --save`, `eval` and `inspect`, and the work of the
//! two commands.
//!
//! The bytes are the format of `falcon_core::snapshot` (postcard, CRC-32 guarded, checked on
//! load), the same a device writes to flash. This module adds files and what the commands do:
//!
//! - [`save_file`] writes a snapshot through a temporary file and a rename
//!   ([`crate::file::write_atomic`]), so a failed save never destroys an existing snapshot;
//! - [`load_agent`] reads a snapshot of any scalar and capacity of the simulator's menu
//!   ([`crate::agents::CAPACITIES`]): it dispatches on what the file records, and gives the
//!   agent as the wrapper `run` trains ([`FalconAgent`]);
//! - [`with_agent_file`] reads a file and runs code on the agent it holds, on a large stack;
//! - [`evaluate`] (`eval`) plays fresh minefield trials greedily, without learning, and reports
//!   the success rate;
//! - [`describe`] (`inspect`) prints the parameters, the node count, a confidence histogram and
//!   the categories read as rules: a box of sonar readings and a target bearing, an action, and
//!   the range of Q values the node has learned. It reads the snapshot without loading an
//!   agent (`falcon_core::snapshot::contents`), so it describes a network of any shape; `eval`
//!   plays the minefield and needs an agent of its shape.
//!
//! Files are untrusted input: every failure (unreadable file, corrupted or truncated bytes, a
//! snapshot of another shape) is an [`Error`] with one clear line, which the command line
//! prints before exiting with status 1 (a run-time failure).

use std::fmt::Write as _;
use std::path::Path;

use falcon_core::snapshot::{self, AgentState, Contents, SavedNode, SnapshotInfo, SnapshotKind};
use falcon_core::{Exploration, Params, TdRule};
use falcon_tasks::minefield::{ACTIONS, BEARINGS, Config as FieldConfig, Minefield, Outcome};
use falcon_tasks::minefield::{SONARS, STATE_DIM};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::agents::{CAPACITIES, ScalarKind};
use crate::error::Error;
use crate::experiment::EVAL_SALT;
use crate::falcon::{self, FalconAgent};
use crate::learner::View;
use crate::report;

/// The largest file `load_agent` reads: a snapshot of the largest capacity of the menu.
pub const MAX_FILE_LEN: usize =
    snapshot::max_len(STATE_DIM, ACTIONS, CAPACITIES[CAPACITIES.len() - 1]);

/// Stack of the thread that loads and runs a snapshot: a network of the largest capacity is
/// built on the stack before it is boxed.
const LOAD_STACK: usize = 64 << 20;

/// Writes snapshot `bytes` to `path` atomically, after checking that they load.
pub fn save_file(path: &Path, bytes: &[u8]) -> Result<SnapshotInfo, Error> {
    let info = snapshot::inspect(bytes)
        .map_err(|e| Error::run(format!("refusing to save a bad snapshot: {e}")))?;
    report::write_atomic(path, bytes).map_err(|e| {
        let mut tmp = path.as_os_str().to_owned();
        tmp.push(".tmp");
        let _ = std::fs::remove_file(tmp);
        Error::run(format!("cannot write {}: {e}", path.display()))
    })?;
    Ok(info)
}

/// Reads a snapshot file (at most [`MAX_FILE_LEN`] bytes).
pub fn read_file(path: &Path) -> Result<Vec<u8>, Error> {
    let at = |e: std::io::Error| Error::run(format!("cannot read {}: {e}", path.display()));
    let len = std::fs::metadata(path).map_err(at)?.len();
    if len > MAX_FILE_LEN as u64 {
        return Err(Error::run(format!(
            "{}: {len} bytes is larger than any snapshot host-sim reads ({MAX_FILE_LEN})",
            path.display()
        )));
    }
    std::fs::read(path).map_err(at)
}

/// Checks a snapshot and loads the agent it holds, at the capacity it records if that is in
/// the menu, else at the smallest capacity of the menu that holds its nodes (the decisions are
/// the same). Needs a stack of a few MiB for the largest capacities (see [`with_large_stack`]).
pub fn load_agent(bytes: &[u8]) -> Result<(SnapshotInfo, Box<dyn FalconAgent>), Error> {
    let info = snapshot::inspect(bytes)?;
    if info.kind == SnapshotKind::Network {
        return Err(Error::run(
            "the snapshot holds a bare network without a policy; eval needs an agent",
        ));
    }
    if [info.state, info.action] != [STATE_DIM, ACTIONS] {
        return Err(Error::run(format!(
            "the snapshot's network has {} state values and {} actions, and eval plays the \
             minefield ({STATE_DIM} and {ACTIONS}); inspect describes a snapshot of any shape",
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
                Error::run(format!(
                    "the snapshot has {} nodes, more than host-sim's largest capacity",
                    info.nodes
                ))
            })?
    };
    let scalar = match info.scalar {
        snapshot::ScalarKind::F32 => Some(ScalarKind::F32),
        snapshot::ScalarKind::I16F16 => Some(ScalarKind::Fixed),
        _ => None,
    };
    let agent = scalar
        .and_then(|scalar| falcon::load(scalar, capacity, info.kind, bytes))
        .ok_or_else(|| Error::run(format!("capacity {capacity} is not compiled in")))??;
    Ok((info, agent))
}

/// Runs `f` on a thread with a large stack (for the largest networks) and returns its result.
/// A panic of `f` is passed on, not hidden.
pub fn with_large_stack<T: Send>(f: impl FnOnce() -> T + Send) -> Result<T, Error> {
    std::thread::scope(|scope| {
        let handle = std::thread::Builder::new()
            .stack_size(LOAD_STACK)
            .spawn_scoped(scope, f)
            .map_err(|e| Error::run(format!("cannot start a thread: {e}")))?;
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
            _ => "TD-FALCON",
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
    agent: &mut dyn FalconAgent,
    field: FieldConfig,
    trials: u32,
    seed: u64,
) -> Result<EvalResult, Error> {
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
        agent.start_trial(env.current_reward())?;
        let outcome = loop {
            let view = View {
                state: &observation.state,
                valid: u32::from(observation.valid),
            };
            let action = agent.act_greedy(view, &mut rng);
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

/// Reads the snapshot file at `path` ([`read_file`]), loads the agent it holds ([`load_agent`];
/// its errors name the file) and runs `f` on it, on a thread with a large stack
/// ([`with_large_stack`]).
pub fn with_agent_file<T: Send>(
    path: &Path,
    f: impl FnOnce(SnapshotInfo, &mut dyn FalconAgent) -> Result<T, Error> + Send,
) -> Result<T, Error> {
    let bytes = read_file(path)?;
    with_large_stack(|| {
        let (info, mut agent) = load_agent(&bytes)
            .map_err(|e| Error::run(format!("{}: {}", path.display(), e.message)))?;
        f(info, agent.as_mut())
    })?
}

/// Reads the snapshot file at `path` and describes it ([`describe`]): a snapshot of any shape,
/// since a description needs no agent of its type.
pub fn inspect_file(path: &Path, max_rules: Option<usize>) -> Result<String, Error> {
    let bytes = read_file(path)?;
    let contents =
        snapshot::contents(&bytes).map_err(|e| Error::run(format!("{}: {e}", path.display())))?;
    Ok(describe(path, &contents, max_rules))
}

/// The report of `inspect`: the snapshot's shape, counters, parameters, a confidence histogram
/// and the nodes read as rules. A network of the minefield's shape reads as sonar ranges, a
/// target bearing and a move; any other shape as its template values.
pub fn describe(path: &Path, contents: &Contents<'_>, max_rules: Option<usize>) -> String {
    let info = &contents.info;
    let mut out = String::new();
    let stats = contents.stats;
    let _ = writeln!(
        out,
        "{}: {} ({}), snapshot format {}, {} bytes",
        path.display(),
        info.kind,
        agent_name(info),
        info.version,
        info.len
    );
    let minefield = [info.state, info.action] == [STATE_DIM, ACTIONS];
    let _ = writeln!(
        out,
        "network: {}, {} state values, {} actions{}, capacity {}, {} committed nodes (+1 \
         uncommitted), step clock {}",
        info.scalar,
        info.state,
        info.action,
        if minefield {
            " (the minefield's shape)"
        } else {
            ""
        },
        info.capacity,
        info.nodes,
        info.clock
    );
    let _ = writeln!(
        out,
        "counters: {} evictions, {} drops, {} pruned, {} overwrites",
        stats.evictions, stats.drops, stats.pruned, stats.overwrites
    );
    if let AgentState::Td {
        epsilon, stats: td, ..
    } = contents.agent
    {
        let _ = writeln!(
            out,
            "agent: {} trials, {} learning steps, {} clamp events, epsilon {epsilon}",
            td.trials, td.steps, td.clamps
        );
    }
    out.push_str(&describe_params(&info.params, info.kind));
    out.push_str(&histogram(contents.nodes().map(|n| n.confidence)));
    let shown = max_rules.unwrap_or(info.nodes).min(info.nodes);
    // A TD node's reward template holds the Q values it learned; R-FALCON's the rewards.
    let value = if info.kind == SnapshotKind::RFalcon {
        "reward"
    } else {
        "Q"
    };
    let legend = if minefield {
        "IF sonar in [min, max] (left, front-left, front, front-right, right; 1 = adjacent \
         obstacle) AND target bearing THEN action"
    } else {
        "IF state template THEN action"
    };
    let _ = writeln!(
        out,
        "rules ({shown} of {}): {legend}, {value} in [lo, hi]",
        info.nodes
    );
    for (j, node) in contents.nodes().take(shown).enumerate() {
        let _ = writeln!(out, "  {}", rule(j, &node, minefield, value));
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
        "  match tracking {}, overwrite on perfect state match {} (and action {}), when full {:?}, inputs \
         outside [0, 1] {:?}",
        p.match_tracking,
        p.overwrite_on_perfect_state_match,
        p.overwrite_on_perfect_state_action_match,
        p.on_capacity,
        p.input_policy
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
                other => format!("{other:?}"),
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
fn histogram(confidences: impl Iterator<Item = f32>) -> String {
    let mut bins = [0usize; 10];
    for c in confidences {
        let b = ((c * 10.0) as usize).min(9);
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

/// One node as a rule; `value` names what the reward template holds. A node of the
/// minefield's shape reads as sonar ranges and a bearing (`minefield`), any other as its state
/// template.
fn rule(j: usize, node: &SavedNode<'_>, minefield: bool, value: &str) -> String {
    let state: Vec<f32> = node.state().collect();
    let action: Vec<f32> = node.action().collect();
    let mut s = format!("#{j:<4} IF ");
    if minefield {
        s.push_str("sonar");
        for i in 0..SONARS {
            let lo = state.get(i).copied().unwrap_or(0.0);
            let hi = 1.0 - state.get(SONARS + i).copied().unwrap_or(0.0);
            let _ = write!(s, " [{lo:.2},{hi:.2}]");
        }
        let bearing = state.get(2 * SONARS..).unwrap_or(&[]);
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
        let _ = write!(s, " AND target {target}");
    } else {
        let values: Vec<String> = state.iter().map(|v| format!("{v:.2}")).collect();
        let _ = write!(s, "state [{}]", values.join(" "));
    }
    let names = if minefield { &MOVES[..] } else { &[] };
    let _ = write!(s, " THEN {}", action_text(&action, names));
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
/// "not NAME"; anything else is the vector. Actions without a name in `names` are numbered
/// ("action 1").
fn action_text(action: &[f32], names: &[&str]) -> String {
    let ones: Vec<usize> = (0..action.len()).filter(|&a| action[a] == 1.0).collect();
    let zeros: Vec<usize> = (0..action.len()).filter(|&a| action[a] == 0.0).collect();
    let name = |a: usize| {
        names
            .get(a)
            .map_or_else(|| format!("action {a}"), |n| (*n).to_string())
    };
    if ones.len() == 1 && zeros.len() + 1 == action.len() {
        let a = ones[0];
        if a < names.len() {
            format!("move {}", name(a))
        } else {
            name(a)
        }
    } else if zeros.len() == 1 && ones.len() + 1 == action.len() {
        format!("not {}", name(zeros[0]))
    } else {
        let values: Vec<String> = action.iter().map(|v| format!("{v:.2}")).collect();
        format!("action [{}]", values.join(" "))
    }
}

#[cfg(test)]
mod tests {
    use falcon_core::TdFalcon;

    use super::*;

    /// A one-hot action is a move, all ones but one a "not", anything else the vector; actions
    /// without names are numbered.
    #[test]
    fn action_templates_read_as_moves() {
        assert_eq!(
            action_text(&[0.0, 0.0, 1.0, 0.0, 0.0], &MOVES),
            "move front"
        );
        assert_eq!(action_text(&[1.0, 1.0, 0.0, 1.0, 1.0], &MOVES), "not front");
        assert_eq!(action_text(&[0.0, 1.0], &[]), "action 1");
        // An action past the named ones is numbered.
        assert_eq!(
            action_text(&[0.0, 0.0, 0.0, 0.0, 0.0, 1.0], &MOVES),
            "action 5"
        );
        assert_eq!(action_text(&[0.0, 1.0, 1.0], &[]), "not action 0");
        assert_eq!(
            action_text(&[1.0, 1.0, 0.0, 0.5, 1.0], &MOVES),
            "action [1.00 1.00 0.00 0.50 1.00]"
        );
        assert_eq!(
            action_text(&[1.0, 0.5, 0.0, 0.0, 0.0], &MOVES),
            "action [1.00 0.50 0.00 0.00 0.00]"
        );
        assert_eq!(
            action_text(&[1.0, 0.0, 0.0, 0.0, 0.0, 1.0], &MOVES),
            "action [1.00 0.00 0.00 0.00 0.00 1.00]"
        );
    }
    use falcon_core::Snapshot;

    use crate::learner::testing::{after, view};

    /// A snapshot whose capacity is not on the menu loads at the smallest capacity of the menu
    /// that holds its nodes, and decides as the saved agent.
    #[test]
    fn an_off_menu_capacity_loads_at_the_next_one() {
        let config = Params::delayed_reward().check().unwrap();
        let mut agent = Box::new(TdFalcon::<f32, STATE_DIM, ACTIONS, 100>::new(&config));
        let mut env = Minefield::new(FieldConfig::default(), 4).unwrap();
        let mut rng = Pcg32::seed_from_u64(5);
        let mut obs = env.observation();
        while agent.network().len() <= CAPACITIES[0] {
            let a = agent
                .act(&obs.state, falcon::valid(view(&obs)), &mut rng)
                .unwrap();
            let step = env.step(a).unwrap();
            agent
                .learn(step.reward, falcon::next_of(after(&step)), &mut rng)
                .unwrap();
            obs = if step.outcome.is_some() {
                agent.end_trial();
                env.reset(None)
            } else {
                step.observation
            };
        }
        let mut buf = vec![0; agent.snapshot_len()];
        let bytes = agent.save(&mut buf).unwrap().to_vec();
        let (info, mut loaded) = load_agent(&bytes).unwrap();
        assert_eq!((info.capacity, info.nodes), (100, agent.network().len()));
        let mut env = Minefield::new(FieldConfig::default(), 9).unwrap();
        let (mut a, mut b) = (Pcg32::seed_from_u64(1), Pcg32::seed_from_u64(1));
        for _ in 0..200 {
            let obs = env.observation();
            let greedy = agent.act_greedy(&obs.state, falcon::valid(view(&obs)), &mut a);
            let move_ = loaded.act_greedy(view(&obs), &mut b);
            assert_eq!(move_, greedy.unwrap());
            if env.step(move_).unwrap().outcome.is_some() {
                env.reset(None);
            }
        }
    }
}
