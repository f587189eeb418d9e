//! `run`: one agent in one reward setting; the block table, and the files asked for.

use std::path::PathBuf;

use clap::Args;

use super::args::{OptionArgs, ProtocolArgs, Reward, experiment};
use super::progress::run_with_progress;
use crate::agents::AgentKind;
use crate::error::Error;
use crate::{experiment, persist, report};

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

/// The `run` command.
pub fn run(args: &RunArgs) -> Result<(), Error> {
    let exp = experiment(args.agent, args.reward, &args.protocol, &args.options)?;
    if args.save.is_some() && !args.agent.is_falcon() {
        return Err(Error(format!(
            "{} has no snapshot format; --save works with the FALCON agents",
            args.agent.paper_name()
        )));
    }
    let label = format!("{} {:?}", args.agent.paper_name(), args.reward);
    let (results, timing, snapshot) =
        run_with_progress(&exp, args.protocol.quiet, &label, args.save.is_some());
    let blocks = experiment::summarize(&results);
    println!(
        "{}, {} reward, {} trials x {} runs, seed {}, capacity {}",
        args.agent.paper_name(),
        args.reward.name(),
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
            .ok_or_else(|| Error("the agent left no snapshot".into()))?;
        let info = persist::save_file(path, &bytes)?;
        println!(
            "saved run 1 ({} nodes, {} bytes) to {}",
            info.nodes,
            info.len,
            path.display()
        );
    }
    if let Some(path) = &args.json {
        let doc = report::to_json(report::config_json(&exp, args.reward), &blocks, &timing);
        report::write_atomic(path, serde_json::to_string_pretty(&doc)?.as_bytes())?;
    }
    if let Some(path) = &args.csv {
        report::write_atomic(path, report::to_csv(&blocks).as_bytes())?;
    }
    if let Some(path) = &args.plot {
        report::write_curves(path, &label, &[(label.clone(), &blocks)])?;
    }
    Ok(())
}
