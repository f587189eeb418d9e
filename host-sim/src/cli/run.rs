//! `run`: one agent in one reward setting; the block table, and the files asked for.

use std::io::Write as _;
use std::path::PathBuf;

use clap::Args;

use super::args::{OptionArgs, ProtocolArgs, Reward, experiment};
use super::progress::run_with_progress;
use crate::agents::AgentKind;
use crate::error::Error;
use crate::report::{Output, check_writable};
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
    /// Write the results as JSON to this file (`-`: standard output).
    #[arg(long, value_name = "PATH")]
    pub json: Option<Output>,
    /// Write the blocks as CSV to this file (`-`: standard output).
    #[arg(long, value_name = "PATH")]
    pub csv: Option<Output>,
    /// Write the success curve (SVG or PNG by extension); the normalized-step and node curves go
    /// beside it with `-normalized-step` and `-nodes` added to the name.
    #[arg(long, value_parser = chart_path)]
    pub plot: Option<PathBuf>,
    /// Save the agent of run 1 after its last trial as a snapshot (for `eval` and `inspect`).
    #[arg(long)]
    pub save: Option<PathBuf>,
}

/// A chart path of `--plot`: its extension must name a format the charts are written in.
fn chart_path(s: &str) -> Result<PathBuf, String> {
    let path = PathBuf::from(s);
    crate::plot::check_path(&path).map_err(|e| e.to_string())?;
    Ok(path)
}

/// The `run` command.
pub fn run(args: &RunArgs) -> Result<(), Error> {
    let exp = experiment(args.agent, args.reward, &args.protocol, &args.options)?;
    if args.save.is_some() && !args.agent.is_falcon() {
        return Err(Error::usage(format!(
            "{} has no snapshot format; --save works with the FALCON agents",
            args.agent.paper_name()
        )));
    }
    // Every output is checked before the run, which may take minutes.
    for o in [&args.json, &args.csv].into_iter().flatten() {
        o.check()?;
    }
    let task = exp.task.kind();
    let plots = args.plot.as_deref().map(|p| report::curve_paths(p, task));
    for path in plots.iter().flatten().chain(&args.save) {
        check_writable(path)?;
    }
    let label = format!("{} {:?}", args.agent.paper_name(), args.reward);
    let (results, timing, snapshot) =
        run_with_progress(&exp, args.protocol.quiet, &label, args.save.is_some());
    let blocks = experiment::summarize(&results);
    let optimum = task.optimum();
    let mut out = report::human(&[args.json.as_ref(), args.csv.as_ref()]);
    writeln!(
        out,
        "{} on {}, {} reward, {} trials x {} runs, seed {}, capacity {}",
        args.agent.paper_name(),
        task.name(),
        args.reward.name(),
        exp.trials,
        exp.runs,
        exp.seed,
        exp.agent.capacity
    )?;
    write!(out, "{}", report::table(&blocks, task))?;
    writeln!(out, "{}", report::throughput(&timing))?;
    write!(out, "{}", report::eval_text(&results, optimum))?;
    if let Some(path) = &args.save {
        let bytes = snapshot
            .transpose()?
            .flatten()
            .ok_or_else(|| Error::run("the agent left no snapshot"))?;
        let info = persist::save_file(path, &bytes)?;
        writeln!(
            out,
            "saved run 1 ({} nodes, {} bytes) to {}",
            info.nodes,
            info.len,
            path.display()
        )?;
    }
    if let Some(o) = &args.json {
        let config = report::config_json(&exp, args.reward);
        let doc = report::to_json(config, task, &results, optimum, &timing);
        o.write(format!("{}\n", serde_json::to_string_pretty(&doc)?).as_bytes())?;
    }
    if let Some(o) = &args.csv {
        o.write(report::to_csv(&blocks, task).as_bytes())?;
    }
    if let Some(path) = &args.plot {
        report::write_curves(path, &label, &[(label.clone(), &blocks)], task)?;
    }
    Ok(())
}
