//! `paper`: every agent in both reward settings (and the baselines), then the report
//! (`crate::paper`).

use std::path::PathBuf;

use clap::Args;

use super::args::{OptionArgs, ProtocolArgs, Reward, experiment};
use super::progress::run_with_progress;
use crate::agents::AgentKind;
use crate::error::Error;
use crate::paper::{self, BaselineEntry, Entry};
use crate::task::TaskKind;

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
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 60_000)]
    pub baseline_trials: u32,
    /// Leave the baselines out of the report.
    #[arg(long)]
    pub no_baselines: bool,
}

/// The settings in the order of the report.
const REWARDS: [Reward; 2] = [Reward::Immediate, Reward::Delayed];

/// The `paper` command: runs everything and writes `report.md` and the figures into the output
/// folder.
pub fn paper(args: &PaperArgs) -> Result<(), Error> {
    if args.protocol.task != TaskKind::Minefield {
        return Err(Error::usage(format!(
            "paper reproduces the minefield experiments of the paper, not {}; `tasks` reports \
             the other tasks",
            args.protocol.task.name()
        )));
    }
    crate::report::check_writable(&args.out.join("report.md"))?;
    let mut entries = Vec::new();
    let mut protocol = None;
    for reward in REWARDS {
        for kind in AgentKind::ALL {
            let exp = experiment(kind, reward, &args.protocol, &args.options)?;
            let label = format!("{} {}", kind.paper_name(), reward.name());
            let (results, timing, _) = run_with_progress(&exp, args.protocol.quiet, &label, false);
            eprintln!("{label}: done in {:.1} s", timing.seconds);
            entries.push(Entry {
                kind,
                reward,
                blocks: crate::experiment::summarize(&results),
                timing,
            });
            protocol.get_or_insert(exp);
        }
    }
    let protocol = protocol.expect("there are FALCON agents");
    let baselines = if args.no_baselines {
        Vec::new()
    } else {
        run_baselines(args)?
    };
    let text = paper::write_report(
        &args.out,
        &protocol,
        args.baseline_trials,
        &entries,
        &baselines,
    )?;
    print!("{text}");
    println!("Report: {}", args.out.join("report.md").display());
    Ok(())
}

/// Runs every baseline in both reward settings for `--baseline-trials` trials.
fn run_baselines(args: &PaperArgs) -> Result<Vec<BaselineEntry>, Error> {
    let mut protocol = args.protocol.clone();
    protocol.trials = args.baseline_trials;
    let mut out = Vec::new();
    for reward in REWARDS {
        for kind in AgentKind::BASELINES {
            let exp = experiment(kind, reward, &protocol, &args.options)?;
            let label = format!("{} {}", kind.paper_name(), reward.name());
            let (results, timing, _) = run_with_progress(&exp, protocol.quiet, &label, false);
            eprintln!("{label}: done in {:.1} s", timing.seconds);
            out.push(BaselineEntry::new(
                kind,
                reward,
                &exp.agent.config,
                &results,
                timing,
            ));
        }
    }
    Ok(out)
}
