//! The command line: `run`, `paper`, `compare`, `eval`, `inspect`, and with no subcommand the
//! headline experiment.
//!
//! Every error prints one line on stderr and exits with status 2.

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};
use falcon_core::{CapacityPolicy, Params, QReadout, SarsaMode};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use minefield::{Config as FieldConfig, RewardScheme};
use serde_json::json;

use crate::agents::{AgentKind, AgentSpec, CAPACITIES, DEFAULT_CAPACITY, ScalarKind};
use crate::experiment::{self, BlockSummary, Experiment};
use crate::report::{self, Curve, Timing};

/// FALCON / TD-FALCON on the minefield navigation task of Tan, Lu & Xiao (2008).
#[derive(Debug, Parser)]
#[command(version, about, long_about = None)]
pub struct Cli {
    /// What to do; with none, the headline experiment (BQ-FALCON, delayed reward, 3000 trials x
    /// 10 runs).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one agent on the minefield and print one row per block.
    Run(RunArgs),
    /// Every agent in both reward settings: a Markdown report and the paper's figures.
    Paper(PaperArgs),
    /// Run the core and the f64 reference implementation in lockstep and compare them.
    Compare(crate::compare::CompareArgs),
    /// Play greedy trials with a saved agent (no learning) and report its success rate.
    Eval(crate::persist::EvalArgs),
    /// Describe a saved agent: parameters, nodes, a confidence histogram, its rules.
    Inspect(crate::persist::InspectArgs),
    /// Time the core's step against the reference implementation and a roofline.
    Bench(crate::bench::BenchArgs),
    /// Success, nodes, evictions and drops at capacities 16 to 256 and unconstrained, both
    /// scalars: a Markdown table and JSON.
    CapacitySweep(crate::sweep::SweepArgs),
}

/// The reward scheme of the task (spec §7.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Reward {
    /// Utility 1/(1 + distance) at every step.
    Immediate,
    /// 1 at the target, 0 otherwise.
    Delayed,
}

impl Reward {
    fn scheme(self) -> RewardScheme {
        match self {
            Self::Immediate => RewardScheme::Immediate,
            Self::Delayed => RewardScheme::Delayed,
        }
    }

    /// The parameter preset of the setting (spec §2, §11 item 8).
    pub fn preset(self) -> Params {
        match self {
            Self::Immediate => Params::immediate_reward(),
            Self::Delayed => Params::delayed_reward(),
        }
    }
}

/// How a reward template is read as Q (spec §11 item 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Readout {
    /// The first component (default).
    First,
    /// w1 / (w1 + w2).
    Ratio,
    /// (w1 + 1 − w2) / 2.
    Centroid,
}

/// What a full network does with a new category (spec §8; `falcon_core::CapacityPolicy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CapacityPolicyArg {
    /// Evict the redundant node of the closest compatible pair, or merge the pattern into its
    /// closest compatible node (default).
    Redundant,
    /// Evict the node of lowest confidence (spec §8 item 3).
    Confidence,
    /// Drop the pattern (the reference code).
    Refuse,
}

impl CapacityPolicyArg {
    /// The core's policy.
    pub fn policy(self) -> CapacityPolicy {
        match self {
            Self::Redundant => CapacityPolicy::EvictRedundant,
            Self::Confidence => CapacityPolicy::EvictLowestConfidence,
            Self::Refuse => CapacityPolicy::RefuseToLearn,
        }
    }
}

/// The task and protocol options shared by the commands.
#[derive(Debug, Clone, Args)]
pub struct ProtocolArgs {
    /// Trials per run.
    #[arg(long, default_value_t = 3000)]
    pub trials: u32,
    /// Independent runs.
    #[arg(long, default_value_t = 10)]
    pub runs: u32,
    /// Experiment seed; run k uses seeds derived from it and k only.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Trials per block.
    #[arg(long, default_value_t = 200)]
    pub block: u32,
    /// The number type of the network.
    #[arg(long, value_enum, default_value_t = ScalarKind::F32)]
    pub scalar: ScalarKind,
    /// Maximum committed nodes, one of 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192.
    #[arg(long, default_value_t = DEFAULT_CAPACITY)]
    pub capacity: usize,
    /// The field.
    #[command(flatten)]
    pub field: FieldArgs,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The minefield's geometry (spec §7), shared by the commands that play it.
#[derive(Debug, Clone, Args)]
pub struct FieldArgs {
    /// Side of the square field.
    #[arg(long, default_value_t = 16)]
    pub size: u8,
    /// Mines per trial.
    #[arg(long, default_value_t = 10)]
    pub mines: u16,
    /// Moves before a timeout.
    #[arg(long, default_value_t = 30)]
    pub max_steps: u16,
}

impl Default for FieldArgs {
    /// The paper's field: 16 x 16, 10 mines, 30 moves.
    fn default() -> Self {
        Self {
            size: 16,
            mines: 10,
            max_steps: 30,
        }
    }
}

impl FieldArgs {
    /// The task with reward scheme `reward`, validated.
    pub fn config(&self, reward: minefield::RewardScheme) -> Result<FieldConfig, CliError> {
        let field = FieldConfig {
            size: self.size,
            mines: self.mines,
            max_steps: self.max_steps,
            reward,
        };
        field.validate()?;
        Ok(field)
    }
}

/// Options of the spec's open ambiguities (§11), to measure them. The default is the presets'
/// choice for every one.
#[derive(Debug, Clone, Default, Args)]
pub struct OptionArgs {
    /// Discount factor γ (default: 0.9 delayed, 0.5 immediate; the paper prints 0.1 for immediate).
    #[arg(long)]
    pub discount: Option<f32>,
    /// Q readout of a reward template.
    #[arg(long, value_enum)]
    pub readout: Option<Readout>,
    /// Next-state value M after reaching the target (default 1; the textbook value is 0).
    #[arg(long)]
    pub success_value: Option<f32>,
    /// SARSA draws a' for the target only and re-selects at the next step (the reference code).
    #[arg(long)]
    pub independent_sarsa: bool,
    /// Overwrite a node on a perfect state match that fails another channel (the reference code).
    #[arg(long)]
    pub overwrite: bool,
    /// R-FALCON learns only on terminal steps (the paper's reading of the delayed setting).
    #[arg(long)]
    pub terminal_only: bool,
    /// What a full network does with a new category (default: redundant).
    #[arg(long, value_enum)]
    pub capacity_policy: Option<CapacityPolicyArg>,
}

impl OptionArgs {
    fn apply(&self, p: &mut Params) {
        if let Some(d) = self.discount {
            p.td.discount = d;
        }
        if let Some(r) = self.readout {
            p.td.readout = match r {
                Readout::First => QReadout::FirstComponent,
                Readout::Ratio => QReadout::Ratio,
                Readout::Centroid => QReadout::Centroid,
            };
        }
        if let Some(v) = self.success_value {
            p.td.success_value = v;
        }
        if self.independent_sarsa {
            p.td.sarsa = SarsaMode::Independent;
        }
        p.overwrite_on_perfect_state_match |= self.overwrite;
        p.reactive.learn_on_terminal_only |= self.terminal_only;
        if let Some(c) = self.capacity_policy {
            p.on_capacity = c.policy();
        }
    }
}

/// `run`: one agent, one reward setting.
#[derive(Debug, Clone, Args)]
pub struct RunArgs {
    /// The agent.
    #[arg(long, value_enum, default_value_t = AgentKind::Bq)]
    pub agent: AgentKind,
    /// The reward scheme.
    #[arg(long, value_enum, default_value_t = Reward::Delayed)]
    pub reward: Reward,
    /// Task and protocol.
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    /// Spec options.
    #[command(flatten)]
    pub options: OptionArgs,
    /// Write the results as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write the blocks as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Write the success curve (SVG or PNG by extension); the normalized-step and node curves go
    /// beside it with `-normalized-step` and `-nodes` added to the name.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Save the agent of run 1 after its last trial as a snapshot (for `eval` and `inspect`).
    #[arg(long)]
    pub save: Option<PathBuf>,
}

/// `paper`: the full comparison.
#[derive(Debug, Clone, Args)]
pub struct PaperArgs {
    /// Output folder for the report and the figures.
    #[arg(long, default_value = "out/paper")]
    pub out: PathBuf,
    /// Task and protocol.
    #[command(flatten)]
    pub protocol: ProtocolArgs,
    /// Spec options.
    #[command(flatten)]
    pub options: OptionArgs,
    /// Trials per run of the baselines (BP-Q, direct NDP, tabular Q-learning), which learn
    /// far more slowly than FALCON.
    #[arg(long, default_value_t = 60_000)]
    pub baseline_trials: u32,
    /// Leave the baselines out of the report.
    #[arg(long)]
    pub no_baselines: bool,
}

/// A failure of a command, printed as one line.
#[derive(Debug)]
pub struct CliError(pub String);

impl<E: std::fmt::Display> From<E> for CliError {
    fn from(e: E) -> Self {
        Self(e.to_string())
    }
}

/// Runs the program; returns the process exit status.
pub fn main() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Run(args)) => run(&args),
        Some(Command::Paper(args)) => crate::paper::paper(&args),
        Some(Command::Compare(args)) => crate::compare::compare(&args),
        Some(Command::Eval(args)) => crate::persist::eval(&args),
        Some(Command::Inspect(args)) => crate::persist::inspect(&args),
        Some(Command::Bench(args)) => crate::bench::bench(&args),
        Some(Command::CapacitySweep(args)) => crate::sweep::sweep(&args),
        None => headline(),
    };
    match result {
        Ok(()) => 0,
        Err(CliError(msg)) => {
            eprintln!("error: {msg}");
            2
        }
    }
}

/// Builds and validates the experiment of one agent in one reward setting.
pub fn experiment(
    kind: AgentKind,
    reward: Reward,
    protocol: &ProtocolArgs,
    options: &OptionArgs,
) -> Result<Experiment, CliError> {
    let mut params = reward.preset();
    options.apply(&mut params);
    let config = params.check()?;
    if !CAPACITIES.contains(&protocol.capacity) {
        return Err(CliError(format!(
            "capacity {} is not compiled in; choose one of {CAPACITIES:?}",
            protocol.capacity
        )));
    }
    let field = protocol.field.config(reward.scheme())?;
    if protocol.trials == 0 || protocol.runs == 0 || protocol.block == 0 {
        return Err(CliError("trials, runs and block must be at least 1".into()));
    }
    Ok(Experiment {
        agent: AgentSpec {
            kind,
            config,
            capacity: protocol.capacity,
            scalar: protocol.scalar,
        },
        field,
        trials: protocol.trials,
        runs: protocol.runs,
        seed: protocol.seed,
        block: protocol.block,
    })
}

/// The configuration object of the JSON document.
pub fn config_json(exp: &Experiment, reward: Reward) -> serde_json::Value {
    let p = exp.agent.config.params();
    json!({
        "agent": exp.agent.kind,
        "reward": reward,
        "trials": exp.trials,
        "runs": exp.runs,
        "seed": exp.seed,
        "block": exp.block,
        "capacity": exp.agent.capacity,
        "size": exp.field.size,
        "mines": exp.field.mines,
        "max_steps": exp.field.max_steps,
        "scalar": exp.agent.scalar,
        "discount": p.td.discount,
        "td_learning_rate": p.td.learning_rate,
        "readout": format!("{:?}", p.td.readout),
        "success_value": p.td.success_value,
        "vigilance": p.vigilance,
        "choice": p.choice,
        "contribution": p.contribution,
        "capacity_policy": format!("{:?}", p.on_capacity),
    })
}

/// A progress bar over `len` runs on stderr, hidden when quiet or not a terminal.
pub fn progress(len: u64, quiet: bool, label: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if quiet || !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} runs {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(label.to_string());
    bar
}

/// Runs an experiment with a progress bar; returns the block summaries and the timing.
pub fn execute(exp: &Experiment, quiet: bool, label: &str) -> (Vec<BlockSummary>, Timing) {
    let (blocks, timing, _) = execute_keeping(exp, quiet, label, false);
    (blocks, timing)
}

/// [`execute`]; with `keep_first`, also returns the snapshot of run 1 after its last trial.
pub fn execute_keeping(
    exp: &Experiment,
    quiet: bool,
    label: &str,
    keep_first: bool,
) -> (Vec<BlockSummary>, Timing, experiment::RunSnapshot) {
    let bar = progress(u64::from(exp.runs), quiet, label);
    let start = Instant::now();
    let (results, snapshot) = experiment::run_all_keeping(exp, &|| bar.inc(1), keep_first);
    bar.finish_and_clear();
    let timing = Timing::of(&results, start.elapsed().as_secs_f64());
    (experiment::summarize(&results), timing, snapshot)
}

fn run(args: &RunArgs) -> Result<(), CliError> {
    let exp = experiment(args.agent, args.reward, &args.protocol, &args.options)?;
    if args.save.is_some() && !args.agent.is_falcon() {
        return Err(CliError(format!(
            "{} has no snapshot format; --save works with the FALCON agents",
            args.agent.paper_name()
        )));
    }
    let label = format!("{} {:?}", args.agent.paper_name(), args.reward);
    let (blocks, timing, snapshot) =
        execute_keeping(&exp, args.protocol.quiet, &label, args.save.is_some());
    println!(
        "{}, {} reward, {} trials x {} runs, seed {}, capacity {}",
        args.agent.paper_name(),
        format!("{:?}", args.reward).to_lowercase(),
        exp.trials,
        exp.runs,
        exp.seed,
        exp.agent.capacity
    );
    print!("{}", report::table(&blocks));
    println!("{}", report::throughput(&timing));
    if let Some(path) = &args.save {
        let bytes = snapshot
            .transpose()?
            .flatten()
            .ok_or_else(|| CliError("the agent left no snapshot".into()))?;
        let info = crate::persist::save_file(path, &bytes)?;
        println!(
            "saved run 1 ({} nodes, {} bytes) to {}",
            info.nodes,
            info.len,
            path.display()
        );
    }
    if let Some(path) = &args.json {
        let doc = report::to_json(config_json(&exp, args.reward), &blocks, &timing);
        report::write_atomic(path, serde_json::to_string_pretty(&doc)?.as_bytes())?;
    }
    if let Some(path) = &args.csv {
        report::write_atomic(path, report::to_csv(&blocks).as_bytes())?;
    }
    if let Some(path) = &args.plot {
        write_curves(path, &label, &[(label.clone(), &blocks)])?;
    }
    Ok(())
}

/// Writes the three learning curves: the success curve at `path`, the others beside it.
pub fn write_curves(
    path: &Path,
    title: &str,
    series: &[(String, &[BlockSummary])],
) -> Result<Vec<PathBuf>, CliError> {
    let mut written = Vec::new();
    for curve in Curve::ALL {
        let target = if curve == Curve::Success {
            path.to_path_buf()
        } else {
            sibling(path, curve.stem())
        };
        report::chart(title, curve, series).write(&target)?;
        written.push(target);
    }
    Ok(written)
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

/// The default job: BQ-FALCON, delayed reward, 3000 trials x 10 runs.
fn headline() -> Result<(), CliError> {
    let args = RunArgs {
        agent: AgentKind::Bq,
        reward: Reward::Delayed,
        protocol: ProtocolArgs {
            trials: 3000,
            runs: 10,
            seed: 1,
            block: 200,
            capacity: DEFAULT_CAPACITY,
            scalar: ScalarKind::F32,
            field: FieldArgs::default(),
            quiet: false,
        },
        options: OptionArgs::default(),
        json: Some(PathBuf::from("out/headline.json")),
        csv: None,
        plot: Some(PathBuf::from("out/headline-success.svg")),
        save: None,
    };
    println!("Headline experiment of the paper (run `host-sim --help` for the others).");
    run(&args)?;
    println!(
        "Curves: out/headline-success.svg, out/headline-success-normalized-step.svg, \
         out/headline-success-nodes.svg; data: out/headline.json"
    );
    Ok(())
}
