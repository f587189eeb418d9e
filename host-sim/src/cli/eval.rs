//! `eval`: greedy trials of a saved agent (`crate::persist::evaluate`).

use std::io::Write as _;
use std::path::PathBuf;

use falcon_tasks::minefield::RewardScheme;
use serde_json::json;

use super::args::FieldArgs;
use crate::error::Error;
use crate::persist::{self, agent_name};
use crate::report::{self, Output};

/// `eval`: greedy trials of a saved agent.
#[derive(Debug, Clone, clap::Args)]
pub struct EvalArgs {
    /// The snapshot to evaluate (written by `run --save`).
    #[arg(long)]
    pub load: PathBuf,
    /// Trials to play.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 500)]
    pub trials: u32,
    /// Seed of the trials' minefields and of the agent's tie-breaking.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The field.
    #[command(flatten)]
    pub field: FieldArgs,
    /// Write the result as one JSON object (keys `success`, `hit_mine`, `timeout`, ...) to this
    /// file (`-`: standard output).
    #[arg(long, value_name = "PATH")]
    pub json: Option<Output>,
}

/// The `eval` command.
pub fn eval(args: &EvalArgs) -> Result<(), Error> {
    if args.trials == 0 {
        return Err(Error::usage("trials must be at least 1"));
    }
    let field = args.field.config(RewardScheme::Delayed)?;
    if let Some(o) = &args.json {
        o.check()?;
    }
    let (info, result) = persist::with_agent_file(&args.load, |info, agent| {
        Ok((
            info,
            persist::evaluate(agent, field, args.trials, args.seed)?,
        ))
    })?;
    if let Some(o) = &args.json {
        let doc = json!({
            "schema_version": report::SCHEMA_VERSION,
            "version": env!("CARGO_PKG_VERSION"),
            "command_line": report::command_line(),
            "snapshot": args.load.display().to_string(),
            "agent": agent_name(&info),
            "scalar": info.scalar.name(),
            "capacity": info.capacity,
            "nodes": info.nodes,
            "params": info.params,
            "field": report::field_json(&field),
            "trials": result.trials,
            "seed": args.seed,
            "success": result.success,
            "success_wilson95": crate::experiment::wilson_95(
                (result.success * f64::from(result.trials)).round() as u32,
                result.trials
            ),
            "hit_mine": result.hit_mine,
            "timeout": result.timeout,
            "normalized_step": result.normalized_step,
        });
        o.write(format!("{}\n", serde_json::to_string_pretty(&doc)?).as_bytes())?;
    }
    let mut out = report::human(&[args.json.as_ref()]);
    writeln!(
        out,
        "{} ({}, capacity {}, {} nodes) from {}: {} greedy trials, seed {}",
        agent_name(&info),
        info.scalar,
        info.capacity,
        info.nodes,
        args.load.display(),
        result.trials,
        args.seed
    )?;
    let step = result
        .normalized_step
        .map_or_else(|| "-".to_string(), |s| format!("{s:.3}"));
    let (lo, hi) = crate::experiment::wilson_95(
        (result.success * f64::from(result.trials)).round() as u32,
        result.trials,
    );
    writeln!(
        out,
        "success {:.1}% (95% Wilson interval {:.1}-{:.1}), hit mine {:.1}%, timeout {:.1}%, \
         normalized step {step}",
        100.0 * result.success,
        100.0 * lo,
        100.0 * hi,
        100.0 * result.hit_mine,
        100.0 * result.timeout
    )?;
    Ok(())
}
