//! The command line: the parser, the dispatch to one thin module per subcommand (`run`, `paper`,
//! `compare`, `eval`, `inspect`, `bench`, `capacity-sweep`, `tasks`, and with no subcommand the headline
//! experiment), and what they share: the argument groups and the experiment they describe
//! ([`args`]), and the progress bar ([`progress`]).
//!
//! Each subcommand's module holds its arguments and the glue that calls the work, which lives
//! below the command line (`crate::experiment`, `crate::report`, `crate::persist`,
//! `crate::paper`, `crate::sweep`, `crate::bench`, and the lockstep engine of
//! `falcon_reference`); nothing below imports this module.
//!
//! Every error prints one line on stderr (`error: <text>`, [`crate::error::Error`]) and exits with status 2
//! for a usage error (clap's own, and a value a command cannot take), 1 for a failure while
//! running (a file that cannot be read or written, a bad snapshot). Every document option
//! (`--json`, `--csv`) takes a path, or `-` for standard output (the readable report then goes
//! to standard error); outputs are checked before a long run starts.

pub mod args;
pub mod bench;
pub mod capacity_sweep;
pub mod compare;
pub mod eval;
pub mod headline;
pub mod inspect;
pub mod paper;
pub mod progress;
pub mod run;
pub mod tasks;

use clap::{Parser, Subcommand};

pub use args::{
    CapacityPolicyArg, FieldArgs, OptionArgs, ProtocolArgs, Readout, Reward, experiment,
};

/// FALCON / TD-FALCON on the minefield navigation task of Tan, Lu & Xiao (2008), and on
/// Gymnasium's CartPole, MountainCar, CliffWalking and FrozenLake.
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
    /// Run one agent on a task (the minefield by default) and print one row per block.
    Run(run::RunArgs),
    /// Every agent in both reward settings: a Markdown report and the paper's figures.
    Paper(paper::PaperArgs),
    /// Run the core and the f64 reference implementation in lockstep and compare them.
    Compare(compare::CompareArgs),
    /// Play greedy trials with a saved agent (no learning) and report its success rate.
    Eval(eval::EvalArgs),
    /// Describe a saved agent: parameters, nodes, a confidence histogram, its rules.
    Inspect(inspect::InspectArgs),
    /// Time the core's step against the reference implementation and a roofline.
    Bench(bench::BenchArgs),
    /// Success, nodes, evictions and drops at capacities 16 to 256 and unconstrained, both
    /// scalars: a Markdown table and JSON.
    CapacitySweep(capacity_sweep::SweepArgs),
    /// BQ-FALCON and the baselines on Gymnasium's four tasks, each on its protocol: a Markdown
    /// report against the targets, the run documents and the curves.
    Tasks(tasks::TasksArgs),
}

/// Runs the program; returns the process exit status.
pub fn main() -> i32 {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Run(args)) => run::run(&args),
        Some(Command::Paper(args)) => paper::paper(&args),
        Some(Command::Compare(args)) => compare::compare(&args),
        Some(Command::Eval(args)) => eval::eval(&args),
        Some(Command::Inspect(args)) => inspect::inspect(&args),
        Some(Command::Bench(args)) => bench::bench(&args),
        Some(Command::CapacitySweep(args)) => capacity_sweep::sweep(&args),
        Some(Command::Tasks(args)) => tasks::tasks(&args),
        None => headline::headline(),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {}", e.message);
            e.exit_status()
        }
    }
}
