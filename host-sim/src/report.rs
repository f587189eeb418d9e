//! Reporting: the block table on the terminal, JSON and CSV files, and learning-curve charts.
//!
//! The JSON document has the shape other tools read:
//! `{"config": {...}, "blocks": [{"first_trial": 1, "last_trial": 200, "success": 0.41,
//! "hit_mine": 0.3, "timeout": 0.29, "normalized_step": 1.8, "nodes": 57.2, ...}, ...],
//! "steps": 123456, "seconds": 1.23, "us_per_step": 2.5}`. Rates are fractions and every block
//! value is a mean over runs; the block objects also carry the spread across runs
//! (`success_min`, `success_max`, `nodes_min`, `nodes_max`), evictions and clamp events.
//! `seconds` is the wall time; `us_per_step` is thread time per sense-act-learn step (the sum of
//! the runs' times over the total steps), which does not depend on how many runs ran in parallel.
//! [`config_json`] is the `config` object of `run`'s document.
//!
//! [`write_curves`] writes the three learning curves of `run --plot`: the success curve at the
//! given path, the normalized-step and node curves beside it.

use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::error::Error;
use crate::experiment::{BlockSummary, Experiment, RunResult};
pub use crate::file::{is_special, write_atomic};
use crate::options::Reward;
use crate::plot::{Chart, Point, Series};
use crate::task::{Optimum, TaskKind};

/// Timing of an experiment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Total sense-act-learn steps over all runs.
    pub steps: u64,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Thread seconds per step, in microseconds.
    pub us_per_step: f64,
}

impl Timing {
    /// The timing of a set of runs that took `wall_seconds`.
    pub fn of(results: &[RunResult], wall_seconds: f64) -> Self {
        let steps: u64 = results.iter().map(|r| r.steps).sum();
        let thread_seconds: f64 = results.iter().map(|r| r.seconds).sum();
        Self {
            steps,
            seconds: wall_seconds,
            us_per_step: thread_seconds * 1e6 / steps.max(1) as f64,
        }
    }
}

/// The block table as text, one row per block, with the columns of `task`: the minefield's
/// failure is a hit mine and it has a normalized step; every task has a mean return.
pub fn table(blocks: &[BlockSummary], task: TaskKind) -> String {
    let minefield = task == TaskKind::Minefield;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>11}  {:>27}  {:>8}  {:>8}  {:>9}  {:>9}  {:>20}",
        "trials",
        "success ±95% CI [min-max]",
        if minefield { "hit-mine" } else { "failure" },
        "timeout",
        "return",
        "norm.step",
        "nodes [min-max]"
    );
    for b in blocks {
        let step = b
            .normalized_step
            .map_or_else(|| "-".to_string(), |s| format!("{s:.3}"));
        let ci = b
            .success_spread
            .ci95
            .map_or_else(|| "    -".to_string(), |h| format!("±{:>4.1}", 100.0 * h));
        let _ = writeln!(
            out,
            "{:>5}-{:<5}  {:>6.1}% {ci} [{:>5.1}-{:>5.1}]  {:>7.1}%  {:>7.1}%  {:>9.2}  {:>9}  {:>7.1} [{:>4.0}-{:>4.0}]",
            b.first_trial,
            b.last_trial,
            100.0 * b.success,
            100.0 * b.success_spread.min,
            100.0 * b.success_spread.max,
            100.0 * b.failure,
            100.0 * b.timeout,
            b.mean_return,
            step,
            b.nodes,
            b.nodes_spread.min,
            b.nodes_spread.max,
        );
    }
    out
}

/// The lines of the greedy evaluation under the table (empty without one): each run's mean
/// return and success, their mean, and the optimum of a discrete task beside them.
pub fn eval_text(results: &[RunResult], optimum: Option<Optimum>) -> String {
    let evals: Vec<_> = results
        .iter()
        .filter_map(|r| r.eval.map(|e| (r.run, e)))
        .collect();
    let mut out = String::new();
    let Some((_, first)) = evals.first() else {
        return out;
    };
    let _ = writeln!(
        out,
        "greedy evaluation, {} episodes per run:",
        first.episodes
    );
    for (run, e) in &evals {
        let _ = writeln!(
            out,
            "  run {:>2}: mean return {:>9.3}, success {:>6.1}%",
            run + 1,
            e.mean_return,
            100.0 * e.success
        );
    }
    let n = evals.len() as f64;
    let _ = writeln!(
        out,
        "  mean:   mean return {:>9.3}, success {:>6.1}%",
        evals.iter().map(|(_, e)| e.mean_return).sum::<f64>() / n,
        100.0 * evals.iter().map(|(_, e)| e.success).sum::<f64>() / n
    );
    if let Some(o) = optimum {
        let _ = writeln!(
            out,
            "  optimum (value iteration): mean return {:>9.3}, success {:>6.1}%",
            o.expected_return,
            100.0 * o.success
        );
    }
    out
}

/// The throughput line printed under the table.
pub fn throughput(t: &Timing) -> String {
    format!(
        "{} steps in {:.2} s wall time; {:.2} us per sense-act-learn step per thread ({:.0} steps/s)",
        t.steps,
        t.seconds,
        t.us_per_step,
        t.steps as f64 / t.seconds.max(1e-9)
    )
}

/// One block as a JSON object. The minefield's blocks also carry `hit_mine` (its failure) under
/// the name the paper's reports use.
fn block_json(b: &BlockSummary, task: TaskKind) -> Value {
    let mut block = json!({
        "first_trial": b.first_trial,
        "last_trial": b.last_trial,
        "success": b.success,
        "failure": b.failure,
        "timeout": b.timeout,
        "mean_return": b.mean_return,
        "normalized_step": b.normalized_step,
        "nodes": b.nodes,
        "success_min": b.success_spread.min,
        "success_max": b.success_spread.max,
        "success_ci95": b.success_spread.ci95,
        "success_ci95_low": b.success_spread.interval().map(|i| i.0),
        "success_ci95_high": b.success_spread.interval().map(|i| i.1),
        "nodes_min": b.nodes_spread.min,
        "nodes_max": b.nodes_spread.max,
        "evictions": b.evictions,
        "clamps": b.clamps,
    });
    if task == TaskKind::Minefield {
        block["hit_mine"] = json!(b.failure);
    }
    block
}

/// The whole JSON document of a run: the configuration, the blocks averaged over runs, each
/// run's own blocks (`runs`), the greedy evaluation of each run (`eval`, when the experiment
/// had one), the optimum of a discrete task (`optimal`, its `return` and `success`, from
/// value iteration) and the timing.
pub fn to_json(
    config: Value,
    task: TaskKind,
    results: &[RunResult],
    optimal: Option<Optimum>,
    timing: &Timing,
) -> Value {
    let blocks = crate::experiment::summarize(results);
    let mut doc = json!({
        "config": config,
        "blocks": blocks.iter().map(|b| block_json(b, task)).collect::<Vec<_>>(),
        "runs": results.iter().map(|r| json!({
            "run": r.run,
            "seed": r.seed,
            "blocks": r.blocks,
        })).collect::<Vec<_>>(),
        "steps": timing.steps,
        "seconds": timing.seconds,
        "us_per_step": timing.us_per_step,
    });
    if results.iter().any(|r| r.eval.is_some()) {
        doc["eval"] = results
            .iter()
            .filter_map(|r| {
                r.eval.map(|e| {
                    json!({
                        "run": r.run,
                        "episodes": e.episodes,
                        "mean_return": e.mean_return,
                        "success": e.success,
                    })
                })
            })
            .collect();
    }
    if let Some(o) = optimal {
        doc["optimal_return"] = json!(o.expected_return);
        doc["optimal_success"] = json!(o.success);
    }
    doc
}

/// The version of the JSON documents' layout: raised when a key changes meaning or goes away.
pub const SCHEMA_VERSION: u32 = 2;

/// The command line of this process, as it was given.
pub fn command_line() -> Vec<String> {
    std::env::args().collect()
}

/// The minefield's configuration as JSON.
pub fn field_json(field: &falcon_tasks::minefield::Config) -> Value {
    json!({
        "size": field.size,
        "mines": field.mines,
        "max_steps": field.max_steps,
        "reward": format!("{:?}", field.reward).to_lowercase(),
    })
}

/// The configuration object of the JSON document of `run`: the layout's version, the program's
/// version and command line, the protocol, the field and every effective parameter of the agent
/// (`params`, the core's `Params` by field name: two runs that differ in anything that changes a
/// result never record the same configuration).
pub fn config_json(exp: &Experiment, reward: Reward) -> Value {
    json!({
        "schema_version": SCHEMA_VERSION,
        "version": env!("CARGO_PKG_VERSION"),
        "command_line": command_line(),
        "agent": exp.agent.kind,
        "reward": reward,
        "trials": exp.trials,
        "runs": exp.runs,
        "seed": exp.seed,
        "block": exp.block,
        "capacity": exp.agent.capacity,
        "scalar": exp.agent.scalar,
        "task": exp.task.kind(),
        "field": exp.task.field().map(field_json),
        "eval_trials": exp.eval_trials,
        "params": exp.agent.config.params(),
    })
}

/// The blocks as CSV with a header line.
pub fn to_csv(blocks: &[BlockSummary], task: TaskKind) -> String {
    // The columns of the minefield's files stay where readers of them look (the failure is its
    // hit-mine rate); the mean return comes last.
    let failure = if task == TaskKind::Minefield {
        "hit_mine"
    } else {
        "failure"
    };
    let mut out = format!(
        "first_trial,last_trial,success,success_min,success_max,success_ci95,{failure},timeout,normalized_step,nodes,nodes_min,nodes_max,evictions,clamps,mean_return\n",
    );
    for b in blocks {
        let step = b
            .normalized_step
            .map_or_else(String::new, |s| s.to_string());
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            b.first_trial,
            b.last_trial,
            b.success,
            b.success_spread.min,
            b.success_spread.max,
            b.success_spread
                .ci95
                .map_or_else(String::new, |h| h.to_string()),
            b.failure,
            b.timeout,
            step,
            b.nodes,
            b.nodes_spread.min,
            b.nodes_spread.max,
            b.evictions,
            b.clamps,
            b.mean_return
        );
    }
    out
}

/// [`write_atomic`], failing with an error that names the file.
pub fn write_file(path: &Path, contents: &[u8]) -> Result<(), Error> {
    write_atomic(path, contents)
        .map_err(|e| Error::run(format!("cannot write {}: {e}", path.display())))
}

/// Checks that `path` can be written, before a long run produces what goes there: its folder
/// exists or can be made, and a file can be created in it (the probe, `path` with `.tmp`
/// added, is removed again; an existing `path` is left as it is).
pub fn check_writable(path: &Path) -> Result<(), Error> {
    let fail = |e: io::Error| Error::run(format!("cannot write {}: {e}", path.display()));
    // A device or a pipe is written in place; opening it to probe would consume a pipe's
    // reader, so it is left to the write, whose error names it.
    if is_special(path) {
        return Ok(());
    }
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        if let Some(file) = dir.ancestors().find(|a| a.is_file()) {
            return Err(Error::run(format!(
                "cannot write {}: {} is a file, not a folder",
                path.display(),
                file.display()
            )));
        }
        std::fs::create_dir_all(dir).map_err(fail)?;
    }
    if path.is_dir() {
        return Err(Error::run(format!(
            "cannot write {}: it is a folder",
            path.display()
        )));
    }
    let mut probe = path.as_os_str().to_owned();
    probe.push(".tmp");
    std::fs::write(&probe, b"").map_err(fail)?;
    std::fs::remove_file(&probe).map_err(fail)
}

/// Where a document goes: a file, or standard output (`-` on the command line).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Output {
    /// Standard output.
    Stdout,
    /// A file, written atomically ([`write_atomic`]).
    File(PathBuf),
}

impl std::str::FromStr for Output {
    type Err = std::convert::Infallible;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(if s == "-" {
            Self::Stdout
        } else {
            Self::File(PathBuf::from(s))
        })
    }
}

impl Output {
    /// Whether it is standard output.
    pub fn is_stdout(&self) -> bool {
        *self == Self::Stdout
    }

    /// Checks a file output before a long run ([`check_writable`]); standard output always works.
    pub fn check(&self) -> Result<(), Error> {
        match self {
            Self::Stdout => Ok(()),
            Self::File(path) => check_writable(path),
        }
    }

    /// Writes `contents`.
    pub fn write(&self, contents: &[u8]) -> Result<(), Error> {
        match self {
            Self::Stdout => {
                use std::io::Write as _;
                let mut out = io::stdout().lock();
                out.write_all(contents)
                    .and_then(|()| out.flush())
                    .map_err(|e| Error::run(format!("cannot write to standard output: {e}")))
            }
            Self::File(path) => write_file(path, contents),
        }
    }
}

/// Where the readable report of a command goes: standard output, unless a document does
/// (then standard error, so that the document can be piped).
pub fn human(outputs: &[Option<&Output>]) -> Box<dyn io::Write> {
    if outputs.iter().flatten().any(|o| o.is_stdout()) {
        Box::new(io::stderr())
    } else {
        Box::new(io::stdout())
    }
}

/// Which quantity a learning-curve chart shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Curve {
    /// Success rate in percent.
    Success,
    /// Normalized step.
    NormalizedStep,
    /// Mean return.
    Return,
    /// Committed nodes.
    Nodes,
}

impl Curve {
    /// The minefield's three, in the order of the paper's figures.
    pub const ALL: [Curve; 3] = [Self::Success, Self::NormalizedStep, Self::Nodes];

    /// The three curves of `task`: the minefield's [`Curve::ALL`]; on the other tasks, which
    /// have no shortest path, the mean return in place of the normalized step.
    pub fn of(task: TaskKind) -> [Curve; 3] {
        match task {
            TaskKind::Minefield => Self::ALL,
            _ => [Self::Success, Self::Return, Self::Nodes],
        }
    }

    /// The axis title.
    pub fn label(self) -> &'static str {
        match self {
            Self::Success => "success rate (%)",
            Self::NormalizedStep => "normalized step",
            Self::Return => "mean return",
            Self::Nodes => "committed category nodes",
        }
    }

    /// A short file-name stem.
    pub fn stem(self) -> &'static str {
        match self {
            Self::Success => "success",
            Self::NormalizedStep => "normalized-step",
            Self::Return => "return",
            Self::Nodes => "nodes",
        }
    }

    fn point(self, b: &BlockSummary) -> Option<Point> {
        let x = f64::from(b.last_trial);
        match self {
            // The band of the success curve is the 95% confidence interval of the mean over
            // the runs (the range of the runs when there is one run only).
            Self::Success => {
                let (lo, hi) = b
                    .success_spread
                    .interval()
                    .unwrap_or((b.success_spread.min, b.success_spread.max));
                Some(Point::with_spread(
                    x,
                    100.0 * b.success,
                    (100.0 * lo).max(0.0),
                    (100.0 * hi).min(100.0),
                ))
            }
            Self::NormalizedStep => b
                .normalized_step_spread
                .map(|s| Point::with_spread(x, s.mean, s.min, s.max)),
            Self::Return => Some(Point::with_spread(
                x,
                b.return_spread.mean,
                b.return_spread.min,
                b.return_spread.max,
            )),
            Self::Nodes => Some(Point::with_spread(
                x,
                b.nodes,
                b.nodes_spread.min,
                b.nodes_spread.max,
            )),
        }
    }
}

/// A learning-curve chart of several named experiments.
pub fn chart(title: &str, curve: Curve, series: &[(String, &[BlockSummary])]) -> Chart {
    let mut c = Chart::new(title, "trial", curve.label());
    if curve == Curve::Success {
        c.y_range = Some((0.0, 100.0));
    }
    c.series = series
        .iter()
        .map(|(name, blocks)| {
            Series::new(
                name.clone(),
                blocks.iter().filter_map(|b| curve.point(b)).collect(),
            )
        })
        .collect();
    c
}

/// Writes the three learning curves of `task` ([`Curve::of`]): the success curve at `path`, the
/// others beside it (`-` and the curve's [`Curve::stem`] added to the file name). Returns the
/// paths written.
pub fn write_curves(
    path: &Path,
    title: &str,
    series: &[(String, &[BlockSummary])],
    task: TaskKind,
) -> Result<Vec<PathBuf>, Error> {
    let mut written = Vec::new();
    for (curve, target) in Curve::of(task).into_iter().zip(curve_paths(path, task)) {
        chart(title, curve, series).write(&target)?;
        written.push(target);
    }
    Ok(written)
}

/// The files [`write_curves`] writes for `path` and `task`, in the order of [`Curve::of`]:
/// `path` itself for the success curve, the others beside it.
pub fn curve_paths(path: &Path, task: TaskKind) -> [PathBuf; 3] {
    Curve::of(task).map(|curve| {
        if curve == Curve::Success {
            path.to_path_buf()
        } else {
            sibling(path, curve.stem())
        }
    })
}

/// `dir/name.ext` becomes `dir/name-suffix.ext`.
fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}-{suffix}.{ext}"))
}

#[cfg(test)]
mod tests {
    use falcon_core::Params;
    use falcon_tasks::minefield::{Config as FieldConfig, RewardScheme};

    use super::*;
    use crate::agents::{AgentKind, AgentSpec, ScalarKind};
    use crate::experiment;
    use crate::task::TaskSpec;

    fn tiny() -> Experiment {
        let mut params = Params::immediate_reward();
        params.td.discount = 0.3;
        Experiment {
            agent: AgentSpec {
                kind: AgentKind::Q,
                config: params.check().unwrap(),
                capacity: 64,
                scalar: ScalarKind::Fixed,
            },
            task: TaskSpec::Minefield(FieldConfig {
                reward: RewardScheme::Immediate,
                ..FieldConfig::PAPER
            }),
            trials: 20,
            runs: 2,
            seed: 7,
            block: 10,
            eval_trials: 0,
        }
    }

    #[test]
    fn the_config_object_names_the_experiment() {
        let c = config_json(&tiny(), Reward::Immediate);
        for (key, value) in [
            ("schema_version", json!(SCHEMA_VERSION)),
            ("version", json!(env!("CARGO_PKG_VERSION"))),
            ("agent", json!("q")),
            ("reward", json!("immediate")),
            ("trials", json!(20)),
            ("runs", json!(2)),
            ("seed", json!(7)),
            ("block", json!(10)),
            ("capacity", json!(64)),
            ("scalar", json!("fixed")),
        ] {
            assert_eq!(c[key], value, "{key}");
        }
        assert_eq!(
            c["field"],
            json!({"size": 16, "mines": 10, "max_steps": 30, "reward": "immediate"})
        );
        assert!(c["command_line"].as_array().is_some_and(|a| !a.is_empty()));
        // Every parameter, by the names of `Params`.
        let p = &c["params"];
        assert_eq!(p["td"]["readout"], json!("FirstComponent"));
        assert_eq!(p["on_capacity"], json!("EvictRedundant"));
        assert!((p["td"]["discount"].as_f64().unwrap() - 0.3).abs() < 1e-7);
        let back: falcon_core::Params = serde_json::from_value(p.clone()).unwrap();
        assert_eq!(&back, tiny().agent.config.params());
    }

    /// The three curves: success at the path, the others beside it, each the chart of its curve.
    #[test]
    fn write_curves_writes_the_three_charts() {
        let exp = tiny();
        let blocks = experiment::summarize(&experiment::run_all(&exp, &|| ()));
        let series = [("Q".to_string(), blocks.as_slice())];
        let dir = std::env::temp_dir().join(format!("falcon-curves-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let written =
            write_curves(&dir.join("q.svg"), "title", &series, TaskKind::Minefield).unwrap();
        let names: Vec<_> = written
            .iter()
            .map(|p| p.strip_prefix(&dir).unwrap())
            .collect();
        assert_eq!(
            names,
            [
                Path::new("q.svg"),
                Path::new("q-normalized-step.svg"),
                Path::new("q-nodes.svg")
            ]
        );
        for (path, curve) in written.iter().zip(Curve::ALL) {
            let svg = std::fs::read_to_string(path).unwrap();
            assert_eq!(svg, chart("title", curve, &series).to_svg(), "{curve:?}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
