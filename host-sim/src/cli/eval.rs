//! `eval`: greedy trials of a saved agent (`crate::persist::evaluate`).

use std::path::PathBuf;

use minefield::RewardScheme;
use serde_json::json;

use super::args::FieldArgs;
use crate::error::Error;
use crate::persist::{self, agent_name};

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

/// The `eval` command.
pub fn eval(args: &EvalArgs) -> Result<(), Error> {
    if args.trials == 0 {
        return Err(Error("trials must be at least 1".into()));
    }
    let field = args.field.config(RewardScheme::Delayed)?;
    let (info, result) = persist::with_agent_file(&args.load, |info, agent| {
        Ok((
            info,
            persist::evaluate(agent, field, args.trials, args.seed)?,
        ))
    })?;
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
