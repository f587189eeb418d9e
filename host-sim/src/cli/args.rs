//! The argument groups the subcommands share, and the experiment they describe.
//!
//! [`ProtocolArgs`] (the protocol, the number type and the capacity) and [`FieldArgs`] (the
//! minefield) are defined here; the reward setting and the options of the open
//! questions of `docs/algorithm.md` §9 are defined below the command line (`crate::options`), because the work modules use
//! them too, and re-exported here with the others. [`experiment`] checks them all and builds the
//! [`Experiment`] the runner executes.

use clap::Args;
use falcon_tasks::minefield::Config as FieldConfig;

pub use crate::options::{CapacityPolicyArg, OptionArgs, Readout, Reward};

use crate::agents::{AgentKind, AgentSpec, DEFAULT_CAPACITY, ScalarKind, capacities};
use crate::error::Error;
use crate::experiment::Experiment;
use crate::task::{TaskKind, TaskSpec};

/// The task and protocol options shared by the commands.
#[derive(Debug, Clone, Args)]
pub struct ProtocolArgs {
    /// The task.
    #[arg(long, value_enum, default_value_t = TaskKind::Minefield)]
    pub task: TaskKind,
    /// Trials (episodes) per run.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 3000)]
    pub trials: u32,
    /// Independent runs.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 10)]
    pub runs: u32,
    /// Experiment seed; run k uses seeds derived from it and k only.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Trials per block.
    #[arg(long, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..), default_value_t = 200)]
    pub block: u32,
    /// Greedy evaluation episodes at the end of each run (no learning, no exploration).
    #[arg(long, default_value_t = 0)]
    pub eval_trials: u32,
    /// The number type of the network.
    #[arg(long, value_enum, default_value_t = ScalarKind::F32)]
    pub scalar: ScalarKind,
    /// Maximum committed nodes: on the minefield one of 16, 32, 64, 128, 256, 512, 1024, 2048,
    /// 4096, 8192; on the other tasks 64 or 8192.
    #[arg(long, default_value_t = DEFAULT_CAPACITY)]
    pub capacity: usize,
    /// The field (the minefield only).
    #[command(flatten)]
    pub field: FieldArgs,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// The minefield's geometry (§7), shared by the commands that play it.
#[derive(Debug, Clone, Args)]
pub struct FieldArgs {
    /// Side of the square field.
    #[arg(long, default_value_t = 16)]
    pub size: u8,
    /// Mines per trial.
    #[arg(long, default_value_t = 10)]
    pub mines: u16,
    /// Moves before a timeout.
    #[arg(long, default_value_t = 30)]
    pub max_steps: u16,
}

impl Default for FieldArgs {
    /// The paper's field: 16 x 16, 10 mines, 30 moves.
    fn default() -> Self {
        Self {
            size: 16,
            mines: 10,
            max_steps: 30,
        }
    }
}

impl FieldArgs {
    /// The task with reward scheme `reward`, validated.
    pub fn config(
        &self,
        reward: falcon_tasks::minefield::RewardScheme,
    ) -> Result<FieldConfig, Error> {
        let field = FieldConfig {
            size: self.size,
            mines: self.mines,
            max_steps: self.max_steps,
            reward,
        };
        field
            .validate()
            .map_err(|e| Error::usage(format!("field: {e}")))?;
        Ok(field)
    }
}

/// Builds and validates the experiment of one agent in one reward setting.
pub fn experiment(
    kind: AgentKind,
    reward: Reward,
    protocol: &ProtocolArgs,
    options: &OptionArgs,
) -> Result<Experiment, Error> {
    let mut params = reward.preset();
    options.apply(&mut params);
    let config = params
        .check()
        .map_err(|e| Error::usage(format!("parameters: {e}")))?;
    let task = protocol.task;
    let menu = capacities(task);
    if !menu.contains(&protocol.capacity) {
        return Err(Error::usage(if task == TaskKind::Minefield {
            format!(
                "capacity {} is not compiled in; choose one of {menu:?}",
                protocol.capacity
            )
        } else {
            format!(
                "capacity {} is not compiled in for {}; choose one of {menu:?}",
                protocol.capacity,
                task.name()
            )
        }));
    }
    if task != TaskKind::Minefield && matches!(kind, AgentKind::R | AgentKind::Ndp) {
        return Err(Error::usage(format!(
            "{} runs on the minefield only (R-FALCON learns from the utility of every position, \
             direct NDP has the minefield's networks), not on {}",
            kind.paper_name(),
            task.name()
        )));
    }
    let spec = match task {
        TaskKind::Minefield => TaskSpec::Minefield(protocol.field.config(reward.scheme())?),
        other => TaskSpec::of(other, reward.scheme()),
    };
    for (name, value) in [
        ("trials", protocol.trials),
        ("runs", protocol.runs),
        ("block", protocol.block),
    ] {
        if value == 0 {
            return Err(Error::usage(format!("--{name} must be at least 1, not 0")));
        }
    }
    Ok(Experiment {
        agent: AgentSpec {
            kind,
            config,
            capacity: protocol.capacity,
            scalar: protocol.scalar,
        },
        task: spec,
        trials: protocol.trials,
        runs: protocol.runs,
        seed: protocol.seed,
        block: protocol.block,
        eval_trials: protocol.eval_trials,
    })
}

#[cfg(test)]
mod tests {
    use falcon_core::Params;

    use super::*;

    fn protocol() -> ProtocolArgs {
        ProtocolArgs {
            task: TaskKind::Minefield,
            eval_trials: 0,
            trials: 20,
            runs: 2,
            seed: 4,
            block: 10,
            scalar: ScalarKind::Fixed,
            capacity: 64,
            field: FieldArgs {
                size: 12,
                mines: 5,
                max_steps: 40,
            },
            quiet: true,
        }
    }

    /// The experiment is the preset of the setting with the options applied, the protocol and
    /// the field as given.
    #[test]
    fn the_experiment_is_what_the_groups_say() {
        let options = OptionArgs {
            discount: Some(0.7),
            ..OptionArgs::default()
        };
        let exp = experiment(AgentKind::S, Reward::Immediate, &protocol(), &options).unwrap();
        let mut params = Params::immediate_reward();
        params.td.discount = 0.7;
        assert_eq!(*exp.agent.config.params(), params);
        assert_eq!(exp.agent.kind, AgentKind::S);
        assert_eq!(
            (exp.agent.capacity, exp.agent.scalar),
            (64, ScalarKind::Fixed)
        );
        let field = FieldConfig {
            size: 12,
            mines: 5,
            max_steps: 40,
            reward: falcon_tasks::minefield::RewardScheme::Immediate,
        };
        assert_eq!(exp.task, TaskSpec::Minefield(field));
        assert_eq!((exp.trials, exp.runs, exp.seed, exp.block), (20, 2, 4, 10));
    }

    #[test]
    fn the_experiment_refuses_what_cannot_run() {
        let refused = |protocol: ProtocolArgs, options: OptionArgs| {
            experiment(AgentKind::Bq, Reward::Delayed, &protocol, &options)
                .err()
                .map(|e| e.message)
        };
        let ok = OptionArgs::default();
        assert_eq!(refused(protocol(), ok.clone()), None);
        let capacity = ProtocolArgs {
            capacity: 65,
            ..protocol()
        };
        assert_eq!(
            refused(capacity, ok.clone()).as_deref(),
            Some(
                "capacity 65 is not compiled in; choose one of [16, 32, 64, 128, 256, 512, 1024, \
                 2048, 4096, 8192]"
            )
        );
        for (zero, name) in [
            (
                ProtocolArgs {
                    trials: 0,
                    ..protocol()
                },
                "trials",
            ),
            (
                ProtocolArgs {
                    runs: 0,
                    ..protocol()
                },
                "runs",
            ),
            (
                ProtocolArgs {
                    block: 0,
                    ..protocol()
                },
                "block",
            ),
        ] {
            assert_eq!(
                refused(zero, ok.clone()),
                Some(format!("--{name} must be at least 1, not 0"))
            );
        }
        let crowded = ProtocolArgs {
            field: FieldArgs {
                mines: 1000,
                ..FieldArgs::default()
            },
            ..protocol()
        };
        assert!(refused(crowded, ok.clone()).is_some());
        let discount = OptionArgs {
            discount: Some(1.5),
            ..OptionArgs::default()
        };
        assert!(refused(protocol(), discount).is_some());
    }
}
