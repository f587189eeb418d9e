//! `capacity-sweep`: one experiment per capacity and scalar, then the table and the JSON
//! (`crate::sweep`).

use std::path::{Path, PathBuf};

use clap::Args;
use serde_json::json;

use super::args::{FieldArgs, OptionArgs, ProtocolArgs, Reward, experiment};
use super::progress::run_with_progress;
use crate::agents::{AgentKind, CAPACITIES, ScalarKind};
use crate::error::Error;
use crate::report;
use crate::sweep::{SWEEP_CAPACITIES, SweepRow, table};
use crate::task::TaskKind;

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
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 3000)]
    pub trials: u32,
    /// Independent runs per capacity and scalar.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 10)]
    pub runs: u32,
    /// Experiment seed (as for `run`).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Trials per block; the table reports the last block.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 200)]
    pub block: u32,
    /// The capacities, separated by commas or spaces (each one of the compiled capacities of
    /// `run`).
    #[arg(long, default_value_t = Capacities(SWEEP_CAPACITIES.to_vec()))]
    pub capacities: Capacities,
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
    if args.scalars.is_empty() {
        return Err(Error::usage("give at least one scalar"));
    }
    if !args.agent.is_falcon() {
        return Err(Error::usage(format!(
            "{} has no capacity to sweep; capacity-sweep runs the FALCON agents",
            args.agent.paper_name()
        )));
    }
    crate::report::check_writable(&args.out)?;
    crate::report::check_writable(&json_beside(&args.out))?;
    let mut rows = Vec::new();
    let mut policy = None;
    for &scalar in &args.scalars {
        for &capacity in &args.capacities.0 {
            let protocol = ProtocolArgs {
                task: TaskKind::Minefield,
                eval_trials: 0,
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

/// The capacities of a sweep: at least one, each compiled in ([`CAPACITIES`]). On the command
/// line they are separated by commas, spaces or both (`16,32`, `"16 32"`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Capacities(pub Vec<usize>);

impl std::str::FromStr for Capacities {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let list = s
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|t| !t.is_empty())
            .map(|t| match t.parse::<usize>() {
                Ok(c) if CAPACITIES.contains(&c) => Ok(c),
                _ => Err(format!(
                    "capacity {t:?} is not compiled in; choose from {CAPACITIES:?}"
                )),
            })
            .collect::<Result<Vec<_>, _>>()?;
        if list.is_empty() {
            return Err("give at least one capacity".into());
        }
        Ok(Self(list))
    }
}

impl std::fmt::Display for Capacities {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let text: Vec<String> = self.0.iter().map(usize::to_string).collect();
        f.write_str(&text.join(","))
    }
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
            capacities: Capacities(vec![16, 8192]),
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
            agent: AgentKind::Tabular,
            ..args
        };
        let err = sweep(&bad).unwrap_err();
        assert!(
            err.usage && err.message.contains("no capacity"),
            "{}",
            err.message
        );
    }

    /// Commas, spaces or both; every capacity compiled in; at least one; the default prints as
    /// it parses.
    #[test]
    fn capacities_parse_from_commas_or_spaces() {
        let parse = |s: &str| s.parse::<Capacities>().map(|c| c.0);
        assert_eq!(parse("16,32"), Ok(vec![16, 32]));
        assert_eq!(parse("16 32"), Ok(vec![16, 32]));
        assert_eq!(parse(" 16, 32 ,64"), Ok(vec![16, 32, 64]));
        assert!(
            parse("17")
                .unwrap_err()
                .contains("\"17\" is not compiled in")
        );
        assert!(parse("16 x").is_err());
        assert!(parse(" , ").is_err());
        let default = Capacities(SWEEP_CAPACITIES.to_vec());
        assert_eq!(parse(&default.to_string()), Ok(SWEEP_CAPACITIES.to_vec()));
    }
}
