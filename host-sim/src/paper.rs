//! The work of the `paper` command: all five agents in both reward settings, the figures of the paper
//! (Figs. 2-7: success rate, normalized step and committed nodes against trials), the per-step
//! times (Tables IV-V), and a Markdown report that prints the paper's claims beside our numbers
//! and the numbers an independent implementation (numpy, 5 seeds) measured.
//!
//! Unless `--no-baselines` is given, it also runs the baselines of [`crate::baselines`] (BP-Q,
//! direct NDP, tabular Q-learning) for `--baseline-trials` trials (60 000 by default) and
//! compares learning speed: the trials until the 200-trial success first reaches 90%, the
//! final success, the model size and the time per step, for every agent.
//!
//! The command line runs the experiments (`crate::cli`); this module turns their results
//! ([`Entry`], [`BaselineEntry`]) into the figures and the report ([`write_report`]).

use std::fmt::Write as _;
use std::path::Path;

use falcon_core::Config;

use crate::agents::AgentKind;
use crate::baselines::{ModelSize, model_size};
use crate::error::Error;
use crate::experiment::{self, BlockSummary, Experiment, RunResult, mean_success};
use crate::options::Reward;
use crate::report::{self, Curve, Timing};
use crate::task::TaskKind;

/// The results of one agent in one setting.
#[derive(Debug, Clone)]
pub struct Entry {
    /// The agent.
    pub kind: AgentKind,
    /// The setting.
    pub reward: Reward,
    /// Its blocks, averaged over runs.
    pub blocks: Vec<BlockSummary>,
    /// Its timing.
    pub timing: Timing,
}

impl Entry {
    /// The end of the first block whose mean success reaches `level`.
    pub fn first_reaching(&self, level: f64) -> Option<u32> {
        self.blocks
            .iter()
            .find(|b| b.success >= level)
            .map(|b| b.last_trial)
    }

    /// Mean success over trials `first..=last`.
    pub fn success(&self, first: u32, last: u32) -> Option<f64> {
        mean_success(&self.blocks, first, last)
    }

    /// Nodes at the end of the block that ends at `trial` (or the last block before it).
    pub fn nodes_at(&self, trial: u32) -> Option<f64> {
        self.blocks
            .iter()
            .rev()
            .find(|b| b.last_trial <= trial)
            .map(|b| b.nodes)
    }

    /// Normalized step of the last block.
    pub fn last_step(&self) -> Option<f64> {
        self.blocks.last().and_then(|b| b.normalized_step)
    }

    /// Mean normalized step over the blocks after trial `after`.
    pub fn step_after(&self, after: u32) -> Option<f64> {
        let v: Vec<f64> = self
            .blocks
            .iter()
            .filter(|b| b.first_trial > after)
            .filter_map(|b| b.normalized_step)
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// Highest block success.
    pub fn best_block(&self) -> f64 {
        self.blocks.iter().map(|b| b.success).fold(0.0, f64::max)
    }
}

/// An independent numpy implementation of the same algorithm (5 seeds): success % at 801-1000,
/// 1001-1200, 2801-3000 and nodes at 1000 / 3000, for the default configurations.
const SPEC_12: [(AgentKind, Reward, [f64; 3], [f64; 2]); 8] = [
    (
        AgentKind::Bq,
        Reward::Delayed,
        [88.6, 89.0, 94.7],
        [220.0, 679.0],
    ),
    (
        AgentKind::Q,
        Reward::Delayed,
        [87.5, 93.6, 95.3],
        [298.0, 981.0],
    ),
    (
        AgentKind::S,
        Reward::Delayed,
        [89.5, 93.9, 96.1],
        [282.0, 961.0],
    ),
    (
        AgentKind::Bs,
        Reward::Delayed,
        [86.3, 91.7, 94.7],
        [208.0, 668.0],
    ),
    (
        AgentKind::Bq,
        Reward::Immediate,
        [91.3, 93.4, 95.9],
        [139.0, 322.0],
    ),
    (
        AgentKind::Bs,
        Reward::Immediate,
        [93.7, 96.4, 95.2],
        [151.0, 345.0],
    ),
    (
        AgentKind::Q,
        Reward::Immediate,
        [89.4, 92.4, 95.4],
        [258.0, 753.0],
    ),
    (
        AgentKind::S,
        Reward::Immediate,
        [88.4, 90.9, 95.6],
        [270.0, 776.0],
    ),
];

/// Writes the figures and `report.md` into `out` (created if missing) and returns the report's
/// text. `protocol` is one of the FALCON agents' experiments (they share the protocol the report
/// states); the baselines ran `baseline_trials` trials (the speed comparison is left out when
/// `baselines` is empty).
pub fn write_report(
    out: &Path,
    protocol: &Experiment,
    baseline_trials: u32,
    entries: &[Entry],
    baselines: &[BaselineEntry],
) -> Result<String, Error> {
    std::fs::create_dir_all(out)?;
    let figures = write_figures(out, entries)?;
    let mut text = markdown(protocol, entries, &figures);
    if !baselines.is_empty() {
        speed_comparison(
            &mut text,
            protocol.trials,
            baseline_trials,
            entries,
            baselines,
        );
    }
    report::write_file(&out.join("report.md"), text.as_bytes())?;
    Ok(text)
}

/// Figures 2-4 (immediate reward) and 5-7 (delayed), as SVG and PNG.
fn write_figures(out: &Path, entries: &[Entry]) -> Result<Vec<String>, Error> {
    let mut names = Vec::new();
    let mut figure = 2;
    for reward in [Reward::Immediate, Reward::Delayed] {
        let series: Vec<(String, &[BlockSummary])> = entries
            .iter()
            .filter(|e| e.reward == reward)
            .map(|e| (e.kind.paper_name().to_string(), e.blocks.as_slice()))
            .collect();
        for curve in Curve::ALL {
            let title = format!(
                "Fig. {figure}: {} ({} reward)",
                curve.label(),
                reward.name()
            );
            let chart = report::chart(&title, curve, &series);
            for ext in ["svg", "png"] {
                let name = format!("fig{figure}-{}-{}.{ext}", reward.name(), curve.stem());
                chart.write(&out.join(&name))?;
                names.push(name);
            }
            figure += 1;
        }
    }
    Ok(names)
}

fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{:.1}", 100.0 * v))
}

fn num(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |v| format!("{v:.digits$}"))
}

fn mark(ok: bool) -> &'static str {
    if ok { "yes" } else { "**no**" }
}

fn find(entries: &[Entry], kind: AgentKind, reward: Reward) -> Option<&Entry> {
    entries
        .iter()
        .find(|e| e.kind == kind && e.reward == reward)
}

fn markdown(p: &Experiment, entries: &[Entry], figures: &[String]) -> String {
    let field = p
        .task
        .field()
        .expect("the paper's experiments run on the minefield");
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# FALCON / TD-FALCON on the minefield: reproduction report\n"
    );
    let _ = writeln!(
        s,
        "Generated by `host-sim paper` ({} trials x {} runs, seed {}, {}-trial blocks, capacity {}, \
         {}x{} field, {} mines, {} steps). Rates are means over runs; ± gives the 95% confidence \
         interval of the mean (Student t over the runs), brackets the range over runs.\n",
        p.trials,
        p.runs,
        p.seed,
        p.block,
        p.agent.capacity,
        field.size,
        field.size,
        field.mines,
        field.max_steps
    );
    for reward in [Reward::Immediate, Reward::Delayed] {
        results_table(&mut s, entries, reward);
    }
    claims(&mut s, entries);
    spec_comparison(&mut s, entries);
    timing_table(&mut s, entries);
    let _ = writeln!(s, "## Figures\n");
    for f in figures.iter().filter(|f| f.ends_with(".svg")) {
        let _ = writeln!(s, "- [{f}]({f})");
    }
    s
}

fn results_table(s: &mut String, entries: &[Entry], reward: Reward) {
    let last = entries
        .iter()
        .filter_map(|e| e.blocks.last())
        .map(|b| b.last_trial)
        .max();
    let last = last.unwrap_or(0);
    let _ = writeln!(s, "## {} reward\n", capitalized(reward.name()));
    let _ = writeln!(
        s,
        "| agent | 401-600 | 801-1000 | 1001-1400 | last block | best block | first block >= 90% | \
         norm. step, last block | nodes at 1000 | nodes at end | clamp events |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
    for e in entries.iter().filter(|e| e.reward == reward) {
        let lb = e.blocks.last();
        let range = lb.map_or_else(String::new, |b| {
            format!(
                "{} [{:.0}-{:.0}]",
                ci_text(b),
                100.0 * b.success_spread.min,
                100.0 * b.success_spread.max
            )
        });
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {}{} | {:.1} | {} | {} | {} | {} | {} |",
            e.kind.paper_name(),
            pct(e.success(401, 600)),
            pct(e.success(801, 1000)),
            pct(e.success(1001, 1400)),
            pct(lb.map(|b| b.success)),
            range,
            100.0 * e.best_block(),
            e.first_reaching(0.9)
                .map_or_else(|| format!("not within {last}"), |t| t.to_string()),
            num(e.last_step(), 3),
            num(e.nodes_at(1000), 0),
            num(lb.map(|b| b.nodes), 0),
            num(lb.map(|b| b.clamps), 0),
        );
    }
    let _ = writeln!(s);
}

/// ` ± h` for the 95% confidence interval of a block's success over the runs (percentage
/// points), empty with one run.
fn ci_text(b: &crate::experiment::BlockSummary) -> String {
    b.success_spread
        .ci95
        .map_or_else(String::new, |h| format!(" ± {:.1}", 100.0 * h))
}

fn capitalized(word: &str) -> String {
    let mut c = word.chars();
    c.next()
        .map_or_else(String::new, |f| f.to_uppercase().chain(c).collect())
}

/// The paper's claims (§7.6), each checked against our numbers.
fn claims(s: &mut String, entries: &[Entry]) {
    let td = [AgentKind::Q, AgentKind::Bq, AgentKind::S, AgentKind::Bs];
    let _ = writeln!(s, "## The paper's claims beside ours\n");
    let _ = writeln!(s, "| setting | paper (TNN08) | ours | holds |");
    let _ = writeln!(s, "|---|---|---|---|");
    let get = |k, r| find(entries, k, r);
    let mut row = |setting: &str, claim: &str, ours: String, ok: bool| {
        let _ = writeln!(s, "| {setting} | {claim} | {ours} | {} |", mark(ok));
    };
    for reward in [Reward::Immediate, Reward::Delayed] {
        let name = reward.name();
        let after_1000: Vec<(AgentKind, Option<f64>)> = td
            .iter()
            .map(|&k| (k, get(k, reward).and_then(|e| e.success(1001, u32::MAX))))
            .collect();
        let ours = after_1000
            .iter()
            .map(|&(k, v)| {
                let last = get(k, reward)
                    .and_then(|e| e.blocks.last())
                    .map_or_else(String::new, |b| {
                        format!(" (last block {}%{})", pct(Some(b.success)), ci_text(b))
                    });
                format!("{} {}%{last}", k.paper_name(), pct(v))
            })
            .collect::<Vec<_>>()
            .join(", ");
        let ok = after_1000.iter().all(|(_, v)| v.is_some_and(|v| v > 0.9));
        let claim = match reward {
            Reward::Immediate => "all four TD-FALCONs exceed 90% beyond 1000 trials",
            Reward::Delayed => "all TD-FALCONs exceed 90% by 1000 trials (mean over trials > 1000)",
        };
        row(name, claim, ours, ok);
        let steps: Vec<(AgentKind, Option<f64>)> = td
            .iter()
            .map(|&k| (k, get(k, reward).and_then(|e| e.step_after(1200))))
            .collect();
        let ours = steps
            .iter()
            .map(|(k, v)| format!("{} {}", k.paper_name(), num(*v, 2)))
            .collect::<Vec<_>>()
            .join(", ");
        let ok = steps.iter().all(|(_, v)| v.is_some_and(|v| v < 1.2));
        row(
            name,
            "near-optimal paths (normalized step ~ 1) after about 1200 trials",
            ours,
            ok,
        );
        let nodes = |k| {
            get(k, reward)
                .and_then(|e| e.blocks.last())
                .map_or(0.0, |b| b.nodes)
        };
        let ok = nodes(AgentKind::Bq).max(nodes(AgentKind::Bs))
            < nodes(AgentKind::Q).min(nodes(AgentKind::S));
        let ours = format!(
            "Q {:.0}, BQ {:.0}, S {:.0}, BS {:.0}",
            nodes(AgentKind::Q),
            nodes(AgentKind::Bq),
            nodes(AgentKind::S),
            nodes(AgentKind::Bs)
        );
        row(name, "BQ and BS create fewer nodes than Q and S", ours, ok);
    }
    if let Some(r) = get(AgentKind::R, Reward::Immediate) {
        let first = r.first_reaching(0.9);
        let ok = first.is_some_and(|t| t <= 800);
        row(
            "immediate",
            "R-FALCON learns fastest: 90% success at about 600 trials",
            format!(
                "first block >= 90% ends at trial {}",
                num(first.map(f64::from), 0)
            ),
            ok,
        );
        let rn = r.blocks.last().map_or(0.0, |b| b.nodes);
        let max_td = td
            .iter()
            .filter_map(|&k| get(k, Reward::Immediate))
            .filter_map(|e| e.blocks.last())
            .map(|b| b.nodes)
            .fold(0.0, f64::max);
        row(
            "immediate",
            "R-FALCON creates the most nodes",
            format!("R-FALCON {rn:.0}, largest TD-FALCON {max_td:.0}"),
            rn > max_td,
        );
    }
    if let Some(r) = get(AgentKind::R, Reward::Delayed) {
        let best = r.best_block();
        row(
            "delayed",
            "R-FALCON stays near 0% success",
            format!(
                "best block {:.1}% (random moves reach about 8%)",
                100.0 * best
            ),
            best < 0.1,
        );
    }
    let _ = writeln!(s);
}

/// Our numbers beside the independent implementation's.
fn spec_comparison(s: &mut String, entries: &[Entry]) {
    let _ = writeln!(
        s,
        "## Beside an independent implementation (numpy, the same algorithm, 5 seeds)\n\n\
         | agent | setting | 801-1000 ours / independent | 1001-1200 ours / independent | 2801-3000 ours / independent | \
         nodes at 1000 ours / independent | nodes at 3000 ours / independent |\n|---|---|---|---|---|---|---|"
    );
    for (kind, reward, succ, nodes) in SPEC_12 {
        let Some(e) = find(entries, kind, reward) else {
            continue;
        };
        let _ = writeln!(
            s,
            "| {} | {} | {} / {:.1} | {} / {:.1} | {} / {:.1} | {} / {:.0} | {} / {:.0} |",
            kind.paper_name(),
            reward.name(),
            pct(e.success(801, 1000)),
            succ[0],
            pct(e.success(1001, 1200)),
            succ[1],
            pct(e.success(2801, 3000)),
            succ[2],
            num(e.nodes_at(1000), 0),
            nodes[0],
            num(e.nodes_at(3000), 0),
            nodes[1],
        );
    }
    let _ = writeln!(s);
}

/// Tables IV-V of the paper: time per sense-act-learn step.
fn timing_table(s: &mut String, entries: &[Entry]) {
    let _ = writeln!(
        s,
        "## Time per sense-act-learn step (Tables IV-V)\n\n\
         The paper reports \"a few ms\" per step for every FALCON on a 1.6 GHz Pentium M. Ours: \
         microseconds of one thread per step, averaged over all steps of all runs (the network \
         grows during a run, so later steps cost more).\n\n\
         | agent | immediate (us/step) | delayed (us/step) |\n|---|---|---|"
    );
    for kind in AgentKind::ALL {
        let t = |r| find(entries, kind, r).map(|e| e.timing.us_per_step);
        let _ = writeln!(
            s,
            "| {} | {} | {} |",
            kind.paper_name(),
            num(t(Reward::Immediate), 1),
            num(t(Reward::Delayed), 1)
        );
    }
    let _ = writeln!(s);
}

/// The level of the learning-speed comparison: 90% success in a 200-trial block.
const SPEED_LEVEL: f64 = 0.9;

/// The results of a baseline, with what the FALCON entries do not need.
#[derive(Debug, Clone)]
pub struct BaselineEntry {
    /// Blocks and timing, as for the FALCON agents.
    pub entry: Entry,
    /// Runs with some block at or above 90% success.
    pub runs_reaching: usize,
    /// Runs in all.
    pub runs: usize,
    /// The model's size.
    pub size: Option<ModelSize>,
}

impl BaselineEntry {
    /// The entry of baseline `kind` in setting `reward` (built from `config`), from its runs.
    pub fn new(
        kind: AgentKind,
        reward: Reward,
        config: &Config,
        results: &[RunResult],
        timing: Timing,
    ) -> Self {
        let runs_reaching = results
            .iter()
            .filter(|r| r.blocks.iter().any(|b| b.success >= SPEED_LEVEL))
            .count();
        Self {
            entry: Entry {
                kind,
                reward,
                blocks: experiment::summarize(results),
                timing,
            },
            runs_reaching,
            runs: results.len(),
            size: model_size(kind, config, TaskKind::Minefield),
        }
    }
}

fn trials_to_level(e: &Entry) -> String {
    match e.first_reaching(SPEED_LEVEL) {
        Some(t) => t.to_string(),
        None => format!("not within {}", e.blocks.last().map_or(0, |b| b.last_trial)),
    }
}

/// The learning-speed table of FALCON against the baselines, and the paper's claim about BP-Q.
fn speed_comparison(
    s: &mut String,
    falcon_trials: u32,
    baseline_trials: u32,
    entries: &[Entry],
    baselines: &[BaselineEntry],
) {
    let _ = writeln!(
        s,
        "\n## Learning speed against the baselines\n\n\
         The FALCON agents ran {} trials, the baselines {} (same seeds, field and protocol). \
         \"First 90%\" is the end of the first 200-trial block whose success, averaged over the \
         runs, reaches 90%; \"runs ≥ 90%\" counts the runs with some block at 90% or more. Model \
         size: committed nodes at the end (FALCON), hidden units or table entries (baselines).\n",
        falcon_trials, baseline_trials
    );
    for reward in [Reward::Immediate, Reward::Delayed] {
        let _ = writeln!(
            s,
            "### {} reward\n\n| agent | first 90% (trial) | runs ≥ 90% | last block success (%) | \
             model size | us/step |\n|---|---|---|---|---|---|",
            capitalized(reward.name())
        );
        for e in entries.iter().filter(|e| e.reward == reward) {
            let last = e.blocks.last();
            let _ = writeln!(
                s,
                "| {} | {} | | {} | {} nodes | {:.1} |",
                e.kind.paper_name(),
                trials_to_level(e),
                pct(last.map(|b| b.success)),
                num(last.map(|b| b.nodes), 0),
                e.timing.us_per_step
            );
        }
        for b in baselines.iter().filter(|b| b.entry.reward == reward) {
            let e = &b.entry;
            let size = b.size.as_ref().map_or_else(String::new, |m| {
                format!("{} {} ({})", m.units, m.unit, m.description)
            });
            let _ = writeln!(
                s,
                "| {} | {} | {}/{} | {} | {} | {:.1} |",
                e.kind.paper_name(),
                trials_to_level(e),
                b.runs_reaching,
                b.runs,
                pct(e.blocks.last().map(|b| b.success)),
                size,
                e.timing.us_per_step
            );
        }
        let _ = writeln!(s);
    }
    let _ = writeln!(
        s,
        "The paper: TD-FALCON passes 90% within about 1000 trials, BP-Q needs about 40 times more; \
         direct NDP converges only in some runs.\n"
    );
    for reward in [Reward::Immediate, Reward::Delayed] {
        let bq = find(entries, AgentKind::Bq, reward).and_then(|e| e.first_reaching(SPEED_LEVEL));
        let bpq = baselines
            .iter()
            .find(|b| b.entry.kind == AgentKind::Bpq && b.entry.reward == reward)
            .and_then(|b| b.entry.first_reaching(SPEED_LEVEL));
        let text = match (bq, bpq) {
            (Some(f), Some(b)) => {
                let ok = u64::from(f) * 10 <= u64::from(b);
                format!(
                    "{} BQ-FALCON first reaches 90% at trial {f}, BP-Q at trial {b}: {:.0}x fewer \
                     trials (claim: at least 10x)",
                    mark(ok),
                    f64::from(b) / f64::from(f)
                )
            }
            (Some(f), None) => format!(
                "BQ-FALCON first reaches 90% at trial {f}; BP-Q does not within {} trials",
                baseline_trials
            ),
            (None, _) => "BQ-FALCON does not reach 90% (mean over runs)".to_string(),
        };
        let _ = writeln!(s, "- {} reward: {text}.", capitalized(reward.name()));
    }
}

#[cfg(test)]
mod tests {
    use falcon_tasks::minefield::Config as FieldConfig;

    use super::*;
    use crate::agents::{AgentSpec, ScalarKind};
    use crate::task::TaskSpec;

    fn exp(kind: AgentKind, reward: Reward, trials: u32) -> Experiment {
        Experiment {
            agent: AgentSpec {
                kind,
                config: reward.preset().check().unwrap(),
                capacity: 256,
                scalar: ScalarKind::F32,
            },
            task: TaskSpec::Minefield(FieldConfig {
                reward: reward.scheme(),
                ..FieldConfig::PAPER
            }),
            trials,
            runs: 2,
            seed: 3,
            block: 10,
            eval_trials: 0,
        }
    }

    fn timing(results: &[RunResult]) -> Timing {
        Timing::of(results, 1.0)
    }

    /// The report of a tiny run: the protocol it states, a section per setting, the six figures
    /// in both formats, and the speed comparison only with baselines.
    #[test]
    fn write_report_writes_the_report_and_the_figures() {
        let mut entries = Vec::new();
        let mut baselines = Vec::new();
        for reward in [Reward::Immediate, Reward::Delayed] {
            for kind in AgentKind::ALL {
                let results = experiment::run_all(&exp(kind, reward, 20), &|| ());
                entries.push(Entry {
                    kind,
                    reward,
                    blocks: experiment::summarize(&results),
                    timing: timing(&results),
                });
            }
            let e = exp(AgentKind::Tabular, reward, 40);
            let results = experiment::run_all(&e, &|| ());
            let baseline = BaselineEntry::new(
                AgentKind::Tabular,
                reward,
                &e.agent.config,
                &results,
                timing(&results),
            );
            assert_eq!((baseline.runs, baseline.entry.blocks.len()), (2, 4));
            assert_eq!(
                baseline.size,
                model_size(AgentKind::Tabular, &e.agent.config, TaskKind::Minefield)
            );
            baselines.push(baseline);
        }
        let dir = std::env::temp_dir().join(format!("falcon-paper-{}", std::process::id()));
        let protocol = exp(AgentKind::Bq, Reward::Delayed, 20);
        let text = write_report(&dir, &protocol, 40, &entries, &[]).unwrap();
        assert_eq!(
            std::fs::read_to_string(dir.join("report.md")).unwrap(),
            text
        );
        assert!(text.starts_with("# FALCON / TD-FALCON on the minefield: reproduction report\n"));
        assert!(
            text.contains(
                "(20 trials x 2 runs, seed 3, 10-trial blocks, capacity 256, 16x16 field, 10 \
                 mines, 30 steps)"
            ),
            "{text}"
        );
        assert!(text.contains("## Immediate reward") && text.contains("## Delayed reward"));
        assert!(!text.contains("Learning speed"));
        for (n, name) in [
            (2, "immediate-success"),
            (3, "immediate-normalized-step"),
            (4, "immediate-nodes"),
            (5, "delayed-success"),
            (6, "delayed-normalized-step"),
            (7, "delayed-nodes"),
        ] {
            let svg = format!("fig{n}-{name}.svg");
            assert!(text.contains(&format!("- [{svg}]({svg})")), "{svg}");
            assert!(dir.join(&svg).is_file() && dir.join(format!("fig{n}-{name}.png")).is_file());
        }
        let with = write_report(&dir, &protocol, 40, &entries, &baselines).unwrap();
        assert!(with.starts_with(&text), "the speed comparison comes last");
        assert!(with.contains("The FALCON agents ran 20 trials, the baselines 40"));
        assert!(
            with.contains("| Tabular Q | not within 40 | 0/2 |"),
            "{with}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
