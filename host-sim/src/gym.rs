//! The work of `tasks`: BQ-FALCON and the baselines on Gymnasium's four tasks, each with its own
//! protocol and target, and the Markdown report of the results.
//!
//! For every task of [`GYM_TASKS`] the command runs the [`Variant`]s (the task's TD-FALCON
//! unconstrained, at capacity 64 and with `I16F16` arithmetic, tabular Q-learning and BP-Q) on
//! the task's [`Protocol`]: online
//! ε-greedy episodes, then greedy evaluation episodes at the end of each run, with the agent
//! settings the protocol names. [`Target`] is the claim each task is measured against (the
//! issue's, with Gymnasium's thresholds); [`assess`] decides it from the runs. The settings and
//! the studies behind them are in `docs/tasks.md`.

use std::fmt::Write as _;

use crate::agents::{AgentKind, DEFAULT_CAPACITY, ScalarKind};
use crate::experiment::{RunResult, Spread, summarize};
use crate::options::OptionArgs;
use crate::task::{Optimum, TaskKind};

/// The tasks of the report, in its order.
pub const GYM_TASKS: [TaskKind; 5] = [
    TaskKind::CliffWalking,
    TaskKind::FrozenLake4,
    TaskKind::FrozenLake8,
    TaskKind::Cartpole,
    TaskKind::MountainCar,
];

/// What a task's runs are measured against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// Every run's greedy return equals the optimum.
    OptimalReturnInEveryRun,
    /// The greedy success rate, mean over runs, within this distance of the optimum.
    SuccessNearOptimum(f64),
    /// A block's mean return (blocks are 100 consecutive episodes) reaches `level` in at least
    /// `runs` runs.
    ReturnReached {
        /// The level (Gymnasium's threshold).
        level: f64,
        /// The runs that must reach it.
        runs: usize,
    },
    /// The last block's mean return, mean over runs, at least this.
    FinalReturn(f64),
}

/// A task's protocol: episodes, blocks, greedy evaluation, the agent settings, the target.
#[derive(Debug, Clone)]
pub struct Protocol {
    /// The task.
    pub task: TaskKind,
    /// Training episodes per run.
    pub episodes: u32,
    /// Episodes per block.
    pub block: u32,
    /// Greedy evaluation episodes at the end of each run.
    pub eval_episodes: u32,
    /// The TD-FALCON of the task (its rule).
    pub falcon: AgentKind,
    /// The settings every agent takes: the discount (the objective) and the ε decay (the
    /// exploration schedule).
    pub shared: OptionArgs,
    /// The FALCON agents' settings: the shared ones and the network's own.
    pub falcon_options: OptionArgs,
    /// The claim.
    pub target: Target,
}

impl Protocol {
    /// The protocol of `task` (one of [`GYM_TASKS`]; the minefield's is the paper's, `None`).
    ///
    /// The settings, and the studies behind them (`docs/tasks.md`):
    ///
    /// - **The discrete tasks** take Q-FALCON with the overwrite on a perfect state and action
    ///   match and reward vigilance 1 (`Params::overwrite_on_perfect_state_action_match`): with
    ///   the paper's fast learning a node's Q is the minimum of every value it was taught and
    ///   never rises, which on slippery FrozenLake leaves every value near 0 (greedy success
    ///   0.0 at the defaults); with the overwrite a node's Q is its latest TD estimate. TD rate
    ///   0.1 on FrozenLake (its returns are noisy), 1 on the deterministic cliff.
    /// - **FrozenLake's discount** is 0.99 (4 x 4) and 0.995 (8 x 8): value iteration shows that
    ///   the greedy-optimal policy of the preset's 0.9 succeeds only 0.730 and 0.739 of the time
    ///   within the step limits, so no learner could meet the target with it; 0.99 and 0.995 give
    ///   policies of 0.740 and 0.894.
    /// - **CartPole and MountainCar** take state vigilance 0.9 (the preset's 0.2 makes 6 nodes of
    ///   CartPole's whole state space) and ε decay 0.002 (ε reaches its floor in 250 episodes);
    ///   MountainCar discount 0.99.
    pub fn of(task: TaskKind) -> Option<Self> {
        let (episodes, block, eval_episodes, target) = match task {
            TaskKind::Minefield => return None,
            TaskKind::CliffWalking => (500, 50, 10, Target::OptimalReturnInEveryRun),
            TaskKind::FrozenLake4 => (5_000, 500, 1_000, Target::SuccessNearOptimum(0.05)),
            TaskKind::FrozenLake8 => (20_000, 1_000, 1_000, Target::SuccessNearOptimum(0.05)),
            TaskKind::Cartpole => (
                3_000,
                100,
                100,
                Target::ReturnReached {
                    level: 475.0,
                    runs: 5,
                },
            ),
            TaskKind::MountainCar => (3_000, 100, 100, Target::FinalReturn(-130.0)),
        };
        let (falcon, shared, own) = settings(task);
        let falcon_options = OptionArgs {
            discount: shared.discount,
            epsilon_decay: shared.epsilon_decay,
            ..own
        };
        Some(Self {
            task,
            episodes,
            block,
            eval_episodes,
            falcon,
            shared,
            falcon_options,
            target,
        })
    }

    /// The options of `variant` on this protocol.
    pub fn options(&self, variant: Variant) -> &OptionArgs {
        match variant {
            Variant::Falcon | Variant::Capacity64 | Variant::Fixed => &self.falcon_options,
            Variant::Tabular | Variant::Bpq => &self.shared,
        }
    }

    /// The agent of `variant` on this protocol, its number type and its capacity.
    pub fn agent(&self, variant: Variant) -> (AgentKind, ScalarKind, usize) {
        match variant {
            Variant::Falcon => (self.falcon, ScalarKind::F32, DEFAULT_CAPACITY),
            Variant::Capacity64 => (self.falcon, ScalarKind::F32, 64),
            Variant::Fixed => (self.falcon, ScalarKind::Fixed, DEFAULT_CAPACITY),
            Variant::Tabular => (AgentKind::Tabular, ScalarKind::F32, DEFAULT_CAPACITY),
            Variant::Bpq => (AgentKind::Bpq, ScalarKind::F32, DEFAULT_CAPACITY),
        }
    }

    /// The name of `variant` in the report.
    pub fn name(&self, variant: Variant) -> String {
        let falcon = self.falcon.paper_name();
        match variant {
            Variant::Falcon => falcon.to_string(),
            Variant::Capacity64 => format!("{falcon}, capacity 64"),
            Variant::Fixed => format!("{falcon}, I16F16"),
            Variant::Tabular => "Tabular Q".to_string(),
            Variant::Bpq => "BP-Q".to_string(),
        }
    }

    /// The target as a sentence.
    pub fn target_text(&self) -> String {
        match self.target {
            Target::OptimalReturnInEveryRun => format!(
                "the greedy return equals the optimum in every run within {} episodes",
                self.episodes
            ),
            Target::SuccessNearOptimum(d) => format!(
                "after {} episodes the greedy success rate ({} episodes, mean over runs) is \
                 within {d} of the optimum",
                self.episodes, self.eval_episodes
            ),
            Target::ReturnReached { level, runs } => format!(
                "the mean return of {} consecutive episodes reaches {level} within {} episodes \
                 in at least {runs} runs",
                self.block, self.episodes
            ),
            Target::FinalReturn(level) => format!(
                "the mean return of the last {} of {} episodes is {level} or better",
                self.block, self.episodes
            ),
        }
    }

    /// The settings as the command line spells them: every agent's, then FALCON's own.
    pub fn settings_text(&self) -> (String, String) {
        (
            flags(&self.shared),
            flags(&OptionArgs {
                discount: None,
                epsilon_decay: None,
                ..self.falcon_options.clone()
            }),
        )
    }
}

/// The options that are set, as command-line flags (`-` for none).
fn flags(o: &OptionArgs) -> String {
    let mut out = Vec::new();
    let mut value = |name: &str, v: Option<f32>| {
        if let Some(v) = v {
            out.push(format!("--{name} {v}"));
        }
    };
    value("discount", o.discount);
    value("epsilon-decay", o.epsilon_decay);
    value("vigilance", o.vigilance);
    value("reward-vigilance", o.reward_vigilance);
    value("td-rate", o.td_rate);
    if o.overwrite_state_action {
        out.push("--overwrite-state-action".to_string());
    }
    if out.is_empty() {
        "-".to_string()
    } else {
        out.join(" ")
    }
}

/// The TD-FALCON of each task, the settings every agent takes and FALCON's own (the reasons are
/// in [`Protocol::of`]).
fn settings(task: TaskKind) -> (AgentKind, OptionArgs, OptionArgs) {
    let tracking = |td_rate: f32| OptionArgs {
        overwrite_state_action: true,
        reward_vigilance: Some(1.0),
        td_rate: Some(td_rate),
        ..OptionArgs::default()
    };
    let discount = |d: f32| OptionArgs {
        discount: Some(d),
        ..OptionArgs::default()
    };
    let fine = OptionArgs {
        vigilance: Some(0.9),
        ..OptionArgs::default()
    };
    match task {
        TaskKind::Minefield => (AgentKind::Bq, OptionArgs::default(), OptionArgs::default()),
        TaskKind::CliffWalking => (AgentKind::Q, OptionArgs::default(), tracking(1.0)),
        TaskKind::FrozenLake4 => (AgentKind::Q, discount(0.99), tracking(0.1)),
        TaskKind::FrozenLake8 => (AgentKind::Q, discount(0.995), tracking(0.1)),
        TaskKind::Cartpole => (
            AgentKind::Bq,
            OptionArgs {
                epsilon_decay: Some(0.002),
                ..OptionArgs::default()
            },
            fine,
        ),
        TaskKind::MountainCar => (
            AgentKind::Bq,
            OptionArgs {
                epsilon_decay: Some(0.002),
                discount: Some(0.99),
                ..OptionArgs::default()
            },
            fine,
        ),
    }
}

/// One agent of the report.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variant {
    /// The task's TD-FALCON, `f32`, unconstrained ([`DEFAULT_CAPACITY`]).
    Falcon,
    /// The same at capacity 64.
    Capacity64,
    /// The same with `I16F16` arithmetic.
    Fixed,
    /// Tabular Q-learning (`crate::baselines::tabular`).
    Tabular,
    /// BP-Q (`crate::baselines::bpq`).
    Bpq,
}

impl Variant {
    /// Every variant, in the report's order.
    pub const ALL: [Variant; 5] = [
        Self::Falcon,
        Self::Capacity64,
        Self::Fixed,
        Self::Tabular,
        Self::Bpq,
    ];

    /// A short file-name stem.
    pub fn stem(self) -> &'static str {
        match self {
            Self::Falcon => "falcon",
            Self::Capacity64 => "falcon-cap64",
            Self::Fixed => "falcon-fixed",
            Self::Tabular => "tabular",
            Self::Bpq => "bpq",
        }
    }
}

/// The decision on a target.
#[derive(Debug, Clone, PartialEq)]
pub struct Assessment {
    /// Whether the target is met.
    pub met: bool,
    /// The numbers behind it.
    pub detail: String,
}

/// Decides `target` from the runs (each with its greedy evaluation) and the task's optimum.
pub fn assess(target: Target, results: &[RunResult], optimum: Option<Optimum>) -> Assessment {
    let evals: Vec<_> = results.iter().filter_map(|r| r.eval).collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    match target {
        Target::OptimalReturnInEveryRun => {
            let best = optimum.map_or(f64::NAN, |o| o.expected_return);
            let hits = evals.iter().filter(|e| e.mean_return == best).count();
            Assessment {
                met: !evals.is_empty() && hits == results.len(),
                detail: format!(
                    "{hits} of {} runs at the optimum {best}; greedy returns {}",
                    results.len(),
                    list(evals.iter().map(|e| e.mean_return))
                ),
            }
        }
        Target::SuccessNearOptimum(d) => {
            let best = optimum.map_or(f64::NAN, |o| o.success);
            let success = mean(&evals.iter().map(|e| e.success).collect::<Vec<_>>());
            Assessment {
                met: !evals.is_empty() && (success - best).abs() <= d,
                detail: format!(
                    "greedy success {success:.3} against the optimum {best:.3} (difference \
                     {:+.3}, allowed {d})",
                    success - best
                ),
            }
        }
        Target::ReturnReached { level, runs } => {
            let first: Vec<Option<u32>> = results
                .iter()
                .map(|r| {
                    r.blocks
                        .iter()
                        .find(|b| b.mean_return >= level)
                        .map(|b| b.last_trial)
                })
                .collect();
            let reached = first.iter().flatten().count();
            let episodes = first
                .iter()
                .map(|f| f.map_or_else(|| "-".to_string(), |t| t.to_string()))
                .collect::<Vec<_>>()
                .join(", ");
            Assessment {
                met: reached >= runs,
                detail: format!(
                    "{reached} of {} runs reach {level} (episode of the first such block per \
                     run: {episodes})",
                    results.len()
                ),
            }
        }
        Target::FinalReturn(level) => {
            let last: Vec<f64> = results
                .iter()
                .filter_map(|r| r.blocks.last().map(|b| b.mean_return))
                .collect();
            let m = mean(&last);
            Assessment {
                met: !last.is_empty() && m >= level,
                detail: format!(
                    "last-block mean return {m:.1} (runs: {})",
                    list(last.iter().copied())
                ),
            }
        }
    }
}

/// `values` with one decimal, comma-separated.
fn list(values: impl Iterator<Item = f64>) -> String {
    values
        .map(|v| format!("{v:.1}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// One variant's runs on a task, for the report.
#[derive(Debug, Clone)]
pub struct Entry {
    /// Which variant.
    pub variant: Variant,
    /// Its runs.
    pub results: Vec<RunResult>,
    /// Thread time per step, µs.
    pub us_per_step: f64,
}

/// The section of one task: the protocol, a row per variant, the assessments.
pub fn section(protocol: &Protocol, entries: &[Entry]) -> String {
    let task = protocol.task;
    let optimum = task.optimum();
    let mut s = String::new();
    let _ = writeln!(s, "## {}\n", task.name());
    let (shared, own) = protocol.settings_text();
    let _ = writeln!(
        s,
        "Settings: every agent `{shared}`; {} also `{own}`.\n",
        protocol.falcon.paper_name()
    );
    let _ = writeln!(
        s,
        "{} episodes per run, blocks of {}, then {} greedy episodes per run. Target: {}.{}\n",
        protocol.episodes,
        protocol.block,
        protocol.eval_episodes,
        protocol.target_text(),
        optimum.map_or_else(String::new, |o| format!(
            " Optimum within the step limit (value iteration): return {:.3}, success {:.3}.",
            o.expected_return, o.success
        ))
    );
    let _ = writeln!(
        s,
        "| agent | nodes at the end | last block: success | last block: return | greedy success | greedy return | µs/step | target |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for e in entries {
        let blocks = summarize(&e.results);
        let Some(last) = blocks.last() else {
            continue;
        };
        let evals: Vec<_> = e.results.iter().filter_map(|r| r.eval).collect();
        let success = Spread::of(evals.iter().map(|v| v.success));
        let ret = Spread::of(evals.iter().map(|v| v.mean_return));
        let verdict = assess(protocol.target, &e.results, optimum);
        let _ = writeln!(
            s,
            "| {} | {:.0} [{:.0}-{:.0}] | {:.3} | {:.1} | {} | {} | {:.2} | {}: {} |",
            protocol.name(e.variant),
            last.nodes,
            last.nodes_spread.min,
            last.nodes_spread.max,
            last.success,
            last.mean_return,
            spread_text(success, 3),
            spread_text(ret, 1),
            e.us_per_step,
            if verdict.met { "met" } else { "not met" },
            verdict.detail
        );
    }
    s
}

/// `mean [min-max]` with `digits` decimals, or `-`.
fn spread_text(s: Option<Spread>, digits: usize) -> String {
    s.map_or_else(
        || "-".to_string(),
        |s| {
            format!(
                "{:.digits$} [{:.digits$}-{:.digits$}]",
                s.mean, s.min, s.max
            )
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::{BlockStats, EvalStats};

    fn run(blocks: &[f64], eval: Option<(f64, f64)>) -> RunResult {
        RunResult {
            run: 0,
            seed: 0,
            blocks: blocks
                .iter()
                .enumerate()
                .map(|(i, &r)| BlockStats {
                    last_trial: 100 * (i as u32 + 1),
                    mean_return: r,
                    ..BlockStats::default()
                })
                .collect(),
            steps: 0,
            seconds: 0.0,
            eval: eval.map(|(mean_return, success)| EvalStats {
                episodes: 10,
                mean_return,
                success,
            }),
        }
    }

    #[test]
    fn targets_are_decided_from_the_runs() {
        let cliff = Some(Optimum {
            success: 1.0,
            expected_return: -13.0,
        });
        let optimal = [
            run(&[-50.0], Some((-13.0, 1.0))),
            run(&[-40.0], Some((-13.0, 1.0))),
        ];
        assert!(assess(Target::OptimalReturnInEveryRun, &optimal, cliff).met);
        let one_off = [
            run(&[-50.0], Some((-13.0, 1.0))),
            run(&[-40.0], Some((-15.0, 1.0))),
        ];
        let a = assess(Target::OptimalReturnInEveryRun, &one_off, cliff);
        assert!(!a.met);
        assert_eq!(
            a.detail,
            "1 of 2 runs at the optimum -13; greedy returns -13.0, -15.0"
        );
        assert!(!assess(Target::OptimalReturnInEveryRun, &[run(&[0.0], None)], cliff).met);

        let lake = Some(Optimum {
            success: 0.744,
            expected_return: 0.744,
        });
        let near = [
            run(&[0.0], Some((0.7, 0.70))),
            run(&[0.0], Some((0.74, 0.74))),
        ];
        assert!(assess(Target::SuccessNearOptimum(0.05), &near, lake).met);
        let far = [
            run(&[0.0], Some((0.6, 0.60))),
            run(&[0.0], Some((0.7, 0.70))),
        ];
        assert!(!assess(Target::SuccessNearOptimum(0.05), &far, lake).met);

        let target = Target::ReturnReached {
            level: 475.0,
            runs: 2,
        };
        let two = [
            run(&[100.0, 480.0, 300.0], None),
            run(&[475.0, 200.0, 200.0], None),
            run(&[100.0, 474.9, 300.0], None),
        ];
        let a = assess(target, &two, None);
        assert!(a.met);
        assert_eq!(
            a.detail,
            "2 of 3 runs reach 475 (episode of the first such block per run: 200, 100, -)"
        );
        assert!(!assess(target, &two[1..], None).met);

        let cars = [run(&[-200.0, -120.0], None), run(&[-130.0, -139.0], None)];
        let a = assess(Target::FinalReturn(-130.0), &cars, None);
        assert!(a.met, "{a:?}");
        assert_eq!(
            a.detail,
            "last-block mean return -129.5 (runs: -120.0, -139.0)"
        );
        let slow = [run(&[-200.0, -131.0], None)];
        assert!(!assess(Target::FinalReturn(-130.0), &slow, None).met);
    }

    #[test]
    fn every_gym_task_has_a_protocol() {
        for task in GYM_TASKS {
            let p = Protocol::of(task).unwrap();
            assert_eq!(p.episodes % p.block, 0, "{task:?}");
            assert!(p.eval_episodes > 0);
            assert!(!p.target_text().is_empty());
        }
        assert!(Protocol::of(TaskKind::Minefield).is_none());
        let lake = Protocol::of(TaskKind::FrozenLake8).unwrap();
        assert_eq!((lake.episodes, lake.eval_episodes), (20_000, 1_000));
        // Q-FALCON with the value-tracking overwrite; the discount for every agent.
        assert_eq!(
            lake.agent(Variant::Capacity64),
            (AgentKind::Q, ScalarKind::F32, 64)
        );
        assert_eq!(lake.agent(Variant::Fixed).1, ScalarKind::Fixed);
        assert_eq!(lake.agent(Variant::Bpq).0, AgentKind::Bpq);
        assert_eq!(lake.name(Variant::Capacity64), "Q-FALCON, capacity 64");
        assert_eq!(lake.name(Variant::Tabular), "Tabular Q");
        assert!(lake.options(Variant::Falcon).overwrite_state_action);
        assert!(!lake.options(Variant::Tabular).overwrite_state_action);
        assert_eq!(lake.options(Variant::Tabular).discount, Some(0.995));
        assert_eq!(lake.options(Variant::Falcon).discount, Some(0.995));
        assert_eq!(
            lake.settings_text(),
            (
                "--discount 0.995".to_string(),
                "--reward-vigilance 1 --td-rate 0.1 --overwrite-state-action".to_string()
            )
        );
        let cart = Protocol::of(TaskKind::Cartpole).unwrap();
        assert_eq!(
            cart.settings_text(),
            (
                "--epsilon-decay 0.002".to_string(),
                "--vigilance 0.9".to_string()
            )
        );
        assert_eq!(cart.options(Variant::Bpq).vigilance, None);
        assert_eq!(flags(&OptionArgs::default()), "-");
    }
}
