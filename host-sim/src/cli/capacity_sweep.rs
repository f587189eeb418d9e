//! `capacity-sweep`: one experiment per capacity and scalar, then the table and the JSON
//! (`crate::sweep`).

use std::path::{Path, PathBuf};

use clap::Args;
use serde_json::json;

use super::args::{FieldArgs, OptionArgs, ProtocolArgs, Reward, experiment};
use super::progress::run_with_progress;
use crate::agents::{AgentKind, ScalarKind};
use crate::error::Error;
use crate::report;
use crate::sweep::{SWEEP_CAPACITIES, SweepRow, table};

/// `capacity-sweep`: one experiment per capacity and scalar.
#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    /// The agent.
    #[arg(long, value_enum, default_value_t = AgentKind::Bq)]
    pub agent: AgentKind,
    /// The reward scheme.
    #[arg(long, value_enum, default_value_t = Reward::Delayed)]
    pub reward: Reward,
    /// Trials per run.
    #[arg(long, default_value_t = 3000)]
    pub trials: u32,
    /// Independent runs per capacity and scalar.
    #[arg(long, default_value_t = 10)]
    pub runs: u32,
    /// Experiment seed (as for `run`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Trials per block; the table reports the last block.
    #[arg(long, default_value_t = 200)]
    pub block: u32,
    /// The capacities, comma-separated (each one of the compiled capacities of `run`).
    #[arg(long, value_delimiter = ',', default_values_t = SWEEP_CAPACITIES)]
    pub capacities: Vec<usize>,
    /// The scalars, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [ScalarKind::F32, ScalarKind::Fixed])]
    pub scalars: Vec<ScalarKind>,
    /// Spec options, and the capacity policy.
    #[command(flatten)]
    pub options: OptionArgs,
    /// The Markdown table; the JSON goes beside it with the extension `.json`.
    #[arg(long, default_value = "out/capacity-sweep.md")]
    pub out: PathBuf,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// The `capacity-sweep` command: runs the sweep, prints the table and writes both files.
pub fn sweep(args: &SweepArgs) -> Result<(), Error> {
    if args.capacities.is_empty() || args.scalars.is_empty() {
        return Err(Error::usage("give at least one capacity and one scalar"));
    }
    crate::report::check_writable(&args.out)?;
    crate::report::check_writable(&json_beside(&args.out))?;
    let mut rows = Vec::new();
    let mut policy = None;
    for &scalar in &args.scalars {
        for &capacity in &args.capacities {
            let protocol = ProtocolArgs {
                trials: args.trials,
                runs: args.runs,
                seed: args.seed,
                block: args.block,
                scalar,
                capacity,
                field: FieldArgs::default(),
                quiet: args.quiet,
            };
            let exp = experiment(args.agent, args.reward, &protocol, &args.options)?;
            policy.get_or_insert(exp.agent.config.params().on_capacity);
            let label = format!("{:?} capacity {capacity}", scalar);
            let (results, timing, _) = run_with_progress(&exp, args.quiet, &label, false);
            let row = SweepRow::of(scalar, capacity, &results, timing.us_per_step)
                .ok_or_else(|| Error::run("an experiment produced no block"))?;
            rows.push(row);
        }
    }
    let policy = policy.map_or_else(String::new, |p| format!("{p:?}"));
    let title = format!(
        "{}, {} reward, {} trials x {} runs, seed {}, capacity policy {policy}",
        args.agent.paper_name(),
        args.reward.name(),
        args.trials,
        args.runs,
        args.seed,
    );
    let markdown = format!("# Capacity sweep\n\n{title}.\n\n{}", table(&rows));
    print!("{markdown}");
    report::write_file(&args.out, markdown.as_bytes())?;
    let doc = json!({
        "config": {
            "agent": args.agent,
            "reward": args.reward,
            "trials": args.trials,
            "runs": args.runs,
            "seed": args.seed,
            "block": args.block,
            "capacity_policy": policy,
        },
        "rows": rows,
    });
    let json_path = json_beside(&args.out);
    report::write_file(&json_path, serde_json::to_string_pretty(&doc)?.as_bytes())?;
    println!("\nWrote {} and {}", args.out.display(), json_path.display());
    Ok(())
}

/// `dir/name.md` becomes `dir/name.json`.
fn json_beside(path: &Path) -> PathBuf {
    path.with_extension("json")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_sweep_writes_both_files() {
        let dir = std::env::temp_dir().join(format!("falcon-sweep-{}", std::process::id()));
        let out = dir.join("sweep.md");
        let args = SweepArgs {
            agent: AgentKind::Bq,
            reward: Reward::Delayed,
            trials: 20,
            runs: 2,
            seed: 3,
            block: 10,
            capacities: vec![16, 8192],
            scalars: vec![ScalarKind::F32],
            options: OptionArgs::default(),
            out: out.clone(),
            quiet: true,
        };
        sweep(&args).unwrap();
        let md = std::fs::read_to_string(&out).unwrap();
        assert!(
            md.contains("| f32 | 16 |") && md.contains("EvictRedundant"),
            "{md}"
        );
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.with_extension("json")).unwrap())
                .unwrap();
        assert_eq!(json["rows"].as_array().map(Vec::len), Some(2));
        let _ = std::fs::remove_dir_all(dir);
        let bad = SweepArgs {
            capacities: vec![17],
            ..args
        };
        assert!(sweep(&bad).is_err());
    }
}
