//! `capacity-sweep`: how a capped network learns, from 16 committed nodes to unconstrained.
//!
//! For every capacity of [`SWEEP_CAPACITIES`] (16, 32, 64, 128, 256 and 8192, which the
//! paper's protocol never fills) and both scalars, the sweep runs the experiment of `run`
//! (BQ-FALCON with delayed reward by default) and reports the success of the final block (mean
//! over runs and range), the committed nodes at the end, and the mean number of evictions,
//! merges and dropped patterns per run. It writes a Markdown table (`--out`, default
//! `out/capacity-sweep.md`) and the same numbers as JSON beside it (`.json`), and prints the
//! table.
//!
//! ```text
//! host-sim capacity-sweep                                 # BQ, delayed reward, 3000 x 10
//! host-sim capacity-sweep --capacity-policy confidence    # the spec's eviction
//! host-sim capacity-sweep --agent q --capacities 64,128 --scalars f32
//! ```
//!
//! # Why the capacity policy is what it is
//!
//! An unconstrained TD-FALCON network keeps growing with delayed reward (660-980 nodes at trial
//! 3000, spec §12). The lowest-confidence eviction of spec §8 does not let a capped network keep
//! learning: BQ-FALCON ends at 65% success at capacity 64 and 81% at 128, against 96%
//! unconstrained. The capacity policy acts only when the network is full, so none of the
//! variants below changes an unconstrained run.
//!
//! What goes wrong, traced on single runs at capacity 64: about 50 of the 64 nodes hold values
//! below 0.2 and only 2 to 6 hold values above 0.8, although every block creates 40 to 50 new
//! nodes of value about 0.91 (the target step). Those are what gets evicted: a new node starts
//! at confidence 0.5, below the nodes that many resonances have reinforced, and a new point node
//! rarely wins the competition against the general boxes around it, so it is not reinforced
//! before the next eviction takes it (70% of the evicted nodes never resonated). Evicting by
//! recency is worse (a fresh node is the most recent), and so are other decays. Dropping the
//! pattern (the reference code) keeps what the network knew at trial 300 and reaches 82%.
//!
//! Merging instead of evicting keeps knowledge but generalizes it, and the first-component
//! readout (min Q) makes every merge pessimistic. Merging the closest pair of compatible nodes
//! by fuzzy AND, or the pattern into its first compatible node in search order, reaches 82-84% at
//! capacity 64 on average but collapses in some runs (13% in the last block): high-value nodes
//! merge with lower ones until no node holds a value above 0.6, nodes lose their bearing (the
//! one-hot part of the state goes to zero under fuzzy AND of two bearings), and the agent times
//! out. Merging a pattern into a node of lower value loses the pattern's value entirely.
//!
//! What works is to give up the knowledge that is coded twice: evict one node of the closest
//! compatible pair, whose twin still covers nearly the same states with the same action and a
//! value within the reward vigilance, and merge the pattern into its closest compatible node
//! only when that loses nothing (the node's value is at least the pattern's). That is
//! `falcon_core::CapacityPolicy::EvictRedundant`, the default (see `falcon_core::network` for
//! the algorithm and its cost).
//!
//! The measurements (BQ-FALCON, delayed reward, 3000 trials x 10 runs for each of the seeds 1,
//! 2 and 3 unless noted, success in trials 2801-3000: mean of the three seeds, and the worst
//! single run of the 30; evictions, merges per run; `f32`):
//!
//! | variant | capacity 64 | worst run | capacity 128 | worst run |
//! |---|---|---|---|---|
//! | lowest confidence, ties least recently used (spec §8, `EvictLowestConfidence`) | 64.9% | 31.5% | 77.4% | 53.5% |
//! | least recently used | 56.7% | 34.5% | 69.8% | 39.5% |
//! | lowest confidence, confidence decay 0.005 per step | 52.3% | 23.0% | 69.3% | 48.0% |
//! | lowest confidence, confidence decay 0.00005 per step | 75.8% | 51.5% | 84.6% | 67.5% |
//! | lowest confidence, sparing nodes used in the last 200 steps | 55.3% | 23.5% | 73.0% | 52.0% |
//! | lowest confidence, sparing nodes used in the last 1000 steps | 63.2% | 23.0% | 72.7% | 47.0% |
//! | drop the pattern (`RefuseToLearn`, the reference code) | 81.6% | 57.0% | 87.3% | 69.0% |
//! | merge the pattern into its first compatible node in search order | 75.8% | 7.5% | 80.9% | 63.0% |
//! | merge the closest compatible pair by fuzzy AND; the pattern takes the freed slot | 83.9% | 13.0% | 93.7% | 82.5% |
//! | merge the closest of: a compatible pair, or the pattern and a node | 87.5% | 40.5% | 95.1% | 79.5% |
//! | the same, the pattern merged only into a node of value ≥ its own | 86.3% | 52.0% | 94.2% | 83.5% |
//! | evict the less confident node of the closest compatible pair | 89.3% | 43.0% | 95.4% | 90.0% |
//! | that, or merge the pattern into its closest compatible node if closer | 91.1% | 76.5% | 94.5% | 81.0% |
//! | that, merging only into a node of value ≥ the pattern's: **`EvictRedundant`** | 93.0% | 83.0% | 94.7% | 82.5% |
//!
//! Unconstrained, the same protocol gives 96%. These were measured on 2026-12-14; the next day
//! the state norm was made to sum in the same order as the overlap (`falcon_core::Scalar`), which
//! changes trajectories slightly. Remeasured after it with seed 1 (10 runs), `EvictRedundant`
//! gives 89.2% at capacity 64 and 94.0% at 128 with `f32`, 92.4% and 95.9% with `fixed`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Args;
use serde_json::json;

use crate::agents::{AgentKind, ScalarKind};
use crate::cli::{self, CliError, OptionArgs, ProtocolArgs, Reward};
use crate::experiment::{self, RunResult, Spread};
use crate::report;

/// The capacities of the sweep: 16 to 256, and 8192, which the paper's protocol never fills.
pub const SWEEP_CAPACITIES: [usize; 6] = [16, 32, 64, 128, 256, 8192];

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

/// One cell of the sweep: a capacity and a scalar.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SweepRow {
    /// The number type.
    pub scalar: ScalarKind,
    /// The capacity.
    pub capacity: usize,
    /// Whether no run filled the network (the capacity policy never acted).
    pub never_full: bool,
    /// First trial of the final block.
    pub first_trial: u32,
    /// Last trial of the final block.
    pub last_trial: u32,
    /// Success rate of the final block across runs.
    pub success: Spread,
    /// Committed nodes at the end, across runs.
    pub nodes: Spread,
    /// Evictions per run (mean).
    pub evictions: f64,
    /// Patterns merged into a node per run (mean).
    pub merges: f64,
    /// Patterns dropped per run (mean).
    pub drops: f64,
    /// Thread time per sense-act-learn step, in microseconds.
    pub us_per_step: f64,
}

impl SweepRow {
    /// The row of one experiment's runs.
    pub fn of(
        scalar: ScalarKind,
        capacity: usize,
        results: &[RunResult],
        us_per_step: f64,
    ) -> Option<Self> {
        let last: Vec<_> = results.iter().filter_map(|r| r.blocks.last()).collect();
        let first = last.first()?;
        let mean = |f: &dyn Fn(&experiment::BlockStats) -> f64| {
            last.iter().map(|b| f(b)).sum::<f64>() / last.len() as f64
        };
        Some(Self {
            scalar,
            capacity,
            never_full: results
                .iter()
                .flat_map(|r| &r.blocks)
                .all(|b| b.learner.nodes < capacity),
            first_trial: first.first_trial,
            last_trial: first.last_trial,
            success: Spread::of(last.iter().map(|b| b.success))?,
            nodes: Spread::of(last.iter().map(|b| b.learner.nodes as f64))?,
            evictions: mean(&|b| f64::from(b.learner.evictions)),
            merges: mean(&|b| f64::from(b.learner.merges)),
            drops: mean(&|b| f64::from(b.learner.drops)),
            us_per_step,
        })
    }

    fn capacity_label(&self) -> String {
        if self.never_full {
            format!("unconstrained ({})", self.capacity)
        } else {
            self.capacity.to_string()
        }
    }
}

/// The Markdown table of the rows.
pub fn table(rows: &[SweepRow]) -> String {
    let mut out = String::new();
    let trials = rows.first().map_or_else(String::new, |r| {
        format!(" {}-{}", r.first_trial, r.last_trial)
    });
    let _ = writeln!(
        out,
        "| scalar | capacity | success{trials} | range | nodes [min-max] | evictions | merges | drops | µs/step |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        let _ = writeln!(
            out,
            "| {} | {} | {:.1}% | {:.1}-{:.1} | {:.1} [{:.0}-{:.0}] | {:.0} | {:.0} | {:.0} | {:.1} |",
            match r.scalar {
                ScalarKind::F32 => "f32",
                ScalarKind::Fixed => "fixed",
            },
            r.capacity_label(),
            100.0 * r.success.mean,
            100.0 * r.success.min,
            100.0 * r.success.max,
            r.nodes.mean,
            r.nodes.min,
            r.nodes.max,
            r.evictions,
            r.merges,
            r.drops,
            r.us_per_step,
        );
    }
    out
}

/// Runs the sweep.
pub fn sweep(args: &SweepArgs) -> Result<(), CliError> {
    if args.capacities.is_empty() || args.scalars.is_empty() {
        return Err(CliError("give at least one capacity and one scalar".into()));
    }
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
                field: cli::FieldArgs::default(),
                quiet: args.quiet,
            };
            let exp = cli::experiment(args.agent, args.reward, &protocol, &args.options)?;
            policy.get_or_insert(exp.agent.config.params().on_capacity);
            let label = format!("{:?} capacity {capacity}", scalar);
            let bar = cli::progress(u64::from(exp.runs), args.quiet, &label);
            let start = std::time::Instant::now();
            let results = experiment::run_all(&exp, &|| bar.inc(1));
            bar.finish_and_clear();
            let timing = report::Timing::of(&results, start.elapsed().as_secs_f64());
            let row = SweepRow::of(scalar, capacity, &results, timing.us_per_step)
                .ok_or_else(|| CliError("an experiment produced no block".into()))?;
            rows.push(row);
        }
    }
    let policy = policy.map_or_else(String::new, |p| format!("{p:?}"));
    let title = format!(
        "{}, {} reward, {} trials x {} runs, seed {}, capacity policy {policy}",
        args.agent.paper_name(),
        format!("{:?}", args.reward).to_lowercase(),
        args.trials,
        args.runs,
        args.seed,
    );
    let markdown = format!("# Capacity sweep\n\n{title}.\n\n{}", table(&rows));
    print!("{markdown}");
    report::write_atomic(&args.out, markdown.as_bytes())?;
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
    report::write_atomic(&json_path, serde_json::to_string_pretty(&doc)?.as_bytes())?;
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
    use crate::experiment::BlockStats;

    fn run(success: f64, nodes: usize, evictions: u32) -> RunResult {
        let mut b = BlockStats {
            first_trial: 1,
            last_trial: 10,
            success,
            ..BlockStats::default()
        };
        b.learner.nodes = nodes;
        b.learner.evictions = evictions;
        RunResult {
            run: 0,
            blocks: vec![b],
            steps: 100,
            seconds: 0.1,
        }
    }

    #[test]
    fn rows_and_table() {
        let results = [run(0.5, 16, 10), run(1.0, 16, 30)];
        let row = SweepRow::of(ScalarKind::F32, 16, &results, 1.0).unwrap();
        assert_eq!(row.success.mean, 0.75);
        assert_eq!((row.success.min, row.success.max), (0.5, 1.0));
        assert_eq!(row.evictions, 20.0);
        assert!(!row.never_full);
        let free = SweepRow::of(ScalarKind::Fixed, 8192, &results, 1.0).unwrap();
        assert!(free.never_full);
        let t = table(&[row, free]);
        assert!(t.contains("| f32 | 16 | 75.0% | 50.0-100.0 |"), "{t}");
        assert!(t.contains("| fixed | unconstrained (8192) |"), "{t}");
        assert!(SweepRow::of(ScalarKind::F32, 16, &[], 1.0).is_none());
    }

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
