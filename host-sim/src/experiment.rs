//! The experiment protocol of the paper (§7.6), on any task: independent runs of online
//! episodes (trials), block statistics, means and spreads over runs, and an optional greedy
//! evaluation at the end of each run.
//!
//! Each run has a fresh learner and its own seeds, derived from the experiment seed and the run
//! index only ([`run_seeds`]), so a run's result does not depend on how many threads execute the
//! runs or in which order. Runs execute in parallel with rayon.
//!
//! Per block of episodes and per run the simulator records the success, failure and timeout
//! rates as the task defines them (`falcon_tasks::env::Env::is_success`; a failure is an episode
//! that terminated without success, a timeout one truncated without success), the mean return
//! (the sum of the task's own rewards, Gymnasium's), the normalized step of the successful
//! episodes where the task has a shortest path (the minefield: Σ steps / Σ shortest distance, the
//! reference code's ratio of sums; the mean of the per-episode ratios is kept too) and the
//! committed nodes at the end of the block. [`BlockSummary`] averages the runs and keeps their
//! minimum and maximum.
//!
//! The protocol of an episode: the learner senses the task's encoded state
//! (`Env::encode`), acts, and learns from `Env::falcon_reward` of the step (the task's reward
//! mapped into `[0, 1]`) and what followed: a success or a failure when the episode
//! terminated, a truncation (which bootstraps) when it was cut, else the next state.
//!
//! Each run's learner comes from [`build`]: a FALCON wrapper (`crate::falcon`) or a baseline
//! (`crate::baselines`), behind the [`Learner`] trait.

use std::time::Instant;

use rand_core::SeedableRng;
use rand_pcg::Pcg32;
use rayon::prelude::*;

use crate::agents::AgentSpec;
use crate::learner::{After, Learner, LearnerStats, View};
use crate::task::{Task, TaskKind, TaskSpec, WithTask, with_task};
use crate::{baselines, falcon};

/// Builds the learner of `spec` for `task`; `None` if the capacity is not on the task's menu
/// ([`crate::agents::capacities`]) or the agent does not run on the task (direct NDP runs on
/// the minefield only). The baselines ignore the capacity.
pub fn build(spec: &AgentSpec, task: TaskKind) -> Option<Box<dyn Learner>> {
    if !spec.kind.is_falcon() {
        return baselines::build(spec, task);
    }
    falcon::new(spec, task).map(|agent| -> Box<dyn Learner> { agent })
}

/// One experiment: an agent, a task, and the protocol.
#[derive(Debug, Clone, Copy)]
pub struct Experiment {
    /// The agent.
    pub agent: AgentSpec,
    /// The task.
    pub task: TaskSpec,
    /// Episodes (trials) per run.
    pub trials: u32,
    /// Independent runs.
    pub runs: u32,
    /// The experiment seed.
    pub seed: u64,
    /// Episodes per block.
    pub block: u32,
    /// Greedy evaluation episodes at the end of each run (0: none).
    pub eval_trials: u32,
}

/// Stack size of the worker threads (bytes).
const WORKER_STACK: usize = 64 << 20;

/// Mixed into evaluation seeds: greedy evaluation (`--eval-trials`, and `eval --seed S`) plays
/// the episodes of `seed ^ EVAL_SALT`, so that it does not replay the training episodes of
/// `seed`.
pub const EVAL_SALT: u64 = 0x5EED_E7A1_0000_0000;

/// The salt of the agent's seed from the task's: `agent = task ^ AGENT_SALT`.
const AGENT_SALT: u64 = 0xA5A5_A5A5_5A5A_5A5A;

/// The seeds of run `run`: (task seed, agent RNG seed).
///
/// The task draws its episodes from `reset(Some(task))` on (the minefield's trial 1 is the layout
/// of `Minefield::new(field, task)`, later trials continue the stream); the agent draws from its
/// own `Pcg32::seed_from_u64(agent)`.
pub fn run_seeds(seed: u64, run: u32) -> (u64, u64) {
    let base = seed.wrapping_add(u64::from(run).wrapping_mul(0x9E37_79B9_7F4A_7C15));
    (base, base ^ AGENT_SALT)
}

/// The statistics of one block of one run.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct BlockStats {
    /// First episode of the block (1-based).
    pub first_trial: u32,
    /// Last episode of the block.
    pub last_trial: u32,
    /// Fraction of episodes that ended in the task's success.
    pub success: f64,
    /// Fraction that terminated without success (on the minefield: hit a mine).
    pub failure: f64,
    /// Fraction that were truncated without success (ran out of steps).
    pub timeout: f64,
    /// Mean return: the sum of the task's rewards per episode, averaged over the block.
    pub mean_return: f64,
    /// Σ steps / Σ shortest distance over the successful episodes (`None` if none succeeded or
    /// the task has no shortest path).
    pub normalized_step: Option<f64>,
    /// Mean of steps / shortest distance over the successful episodes.
    pub normalized_step_mean: Option<f64>,
    /// Steps taken in the block.
    pub steps: u64,
    /// Learner counters at the end of the block.
    pub learner: LearnerStats,
}

/// What greedy play at the end of a run achieved.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct EvalStats {
    /// Episodes played.
    pub episodes: u32,
    /// Mean return.
    pub mean_return: f64,
    /// Fraction of episodes that ended in the task's success.
    pub success: f64,
}

/// The result of one run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunResult {
    /// Run index.
    pub run: u32,
    /// The task seed of the run ([`run_seeds`]).
    pub seed: u64,
    /// Its blocks in order.
    pub blocks: Vec<BlockStats>,
    /// Total training steps.
    pub steps: u64,
    /// Seconds of one thread spent in this run's training.
    pub seconds: f64,
    /// The greedy evaluation after training, if the experiment asks for one.
    pub eval: Option<EvalStats>,
}

#[derive(Default)]
struct BlockAccumulator {
    trials: u32,
    success: u32,
    failure: u32,
    timeout: u32,
    success_steps: u64,
    success_distance: u64,
    ratio_sum: f64,
    return_sum: f64,
    steps: u64,
}

impl BlockAccumulator {
    fn finish(self, first_trial: u32, last_trial: u32, learner: LearnerStats) -> BlockStats {
        let n = f64::from(self.trials.max(1));
        let has_success = self.success > 0 && self.success_distance > 0;
        BlockStats {
            first_trial,
            last_trial,
            success: f64::from(self.success) / n,
            failure: f64::from(self.failure) / n,
            timeout: f64::from(self.timeout) / n,
            mean_return: self.return_sum / n,
            normalized_step: has_success
                .then(|| self.success_steps as f64 / self.success_distance as f64),
            normalized_step_mean: has_success.then(|| self.ratio_sum / f64::from(self.success)),
            steps: self.steps,
            learner,
        }
    }
}

/// Runs one run of the experiment.
pub fn run_one(exp: &Experiment, run: u32) -> RunResult {
    run_one_keeping(exp, run, false).0
}

/// What a run leaves besides its result: the snapshot of the trained learner after its last
/// trial, when asked for (`Ok(None)` for learners without a snapshot format).
pub type RunSnapshot = Option<Result<Option<Vec<u8>>, falcon_core::SnapshotError>>;

/// Runs one run; with `keep`, also returns the snapshot of the learner after the last trial.
pub fn run_one_keeping(exp: &Experiment, run: u32, keep: bool) -> (RunResult, RunSnapshot) {
    let (task_seed, agent_seed) = run_seeds(exp.seed, run);
    with_task(
        &exp.task,
        task_seed,
        Play {
            exp,
            run,
            keep,
            task_seed,
            agent_seed,
        },
    )
}

/// One run on the task's type.
struct Play<'a> {
    exp: &'a Experiment,
    run: u32,
    keep: bool,
    task_seed: u64,
    agent_seed: u64,
}

/// How an episode ended.
#[derive(Debug, Clone, Copy)]
struct Episode {
    success: bool,
    terminated: bool,
    steps: u64,
    ret: f64,
}

/// Plays one episode on `env` from `reset(seed)`: learning with the learner's policy, or greedy
/// without learning.
fn episode<T: Task>(
    env: &mut T,
    learner: &mut dyn Learner,
    seed: Option<u64>,
    learn: bool,
    rng: &mut Pcg32,
    buffers: &mut (Vec<f32>, Vec<f32>),
) -> Episode {
    let (state, next_state) = buffers;
    let observation = env.reset(seed);
    env.encode(&observation, state);
    let mut valid = env.valid();
    learner.begin_trial(env.start_reward());
    let mut steps = 0;
    let mut ret = 0.0;
    loop {
        let view = View {
            state: &state[..],
            valid,
        };
        let action = if learn {
            learner.act(view, rng)
        } else {
            learner.act_greedy(view, rng)
        };
        let step = env.step(action).expect("agents choose valid actions");
        steps += 1;
        ret += step.reward;
        env.encode(&step.observation, next_state);
        let success = step.is_done() && env.is_success();
        if learn {
            let next = View {
                state: &next_state[..],
                valid: step.valid,
            };
            let after = match (step.terminated, step.truncated) {
                (true, _) if success => After::Success,
                (true, _) => After::Failure,
                (false, true) => After::Truncated(next),
                (false, false) => After::Continue(next),
            };
            learner.learn(env.falcon_reward(&step), after, rng);
        }
        std::mem::swap(state, next_state);
        valid = step.valid;
        if step.is_done() {
            if learn {
                learner.end_trial();
            }
            return Episode {
                success,
                terminated: step.terminated,
                steps,
                ret,
            };
        }
    }
}

impl WithTask for Play<'_> {
    type Output = (RunResult, RunSnapshot);

    fn run<T: Task, const D: usize, const A: usize>(self, mut env: T) -> Self::Output {
        let exp = self.exp;
        let start = Instant::now();
        let mut rng = Pcg32::seed_from_u64(self.agent_seed);
        let mut learner = build(&exp.agent, exp.task.kind()).expect("the agent was validated");
        let mut buffers = (vec![0.0; T::STATE_DIM], vec![0.0; T::STATE_DIM]);
        let block = exp.block.max(1);
        let mut blocks = Vec::new();
        let mut acc = BlockAccumulator::default();
        let mut total_steps = 0;
        for trial in 1..=exp.trials {
            let seed = (trial == 1).then_some(self.task_seed);
            let e = episode(
                &mut env,
                learner.as_mut(),
                seed,
                true,
                &mut rng,
                &mut buffers,
            );
            acc.trials += 1;
            acc.steps += e.steps;
            acc.return_sum += e.ret;
            total_steps += e.steps;
            if e.success {
                acc.success += 1;
                if let Some(sd) = env.shortest_distance() {
                    let sd = u64::from(sd);
                    acc.success_steps += e.steps;
                    acc.success_distance += sd;
                    acc.ratio_sum += e.steps as f64 / sd.max(1) as f64;
                }
            } else if e.terminated {
                acc.failure += 1;
            } else {
                acc.timeout += 1;
            }
            if trial % block == 0 || trial == exp.trials {
                let first = (trial - 1) / block * block + 1;
                blocks.push(std::mem::take(&mut acc).finish(first, trial, learner.stats()));
            }
        }
        let seconds = start.elapsed().as_secs_f64();
        let snapshot = self.keep.then(|| learner.snapshot());
        let eval = (exp.eval_trials > 0).then(|| {
            let eval_seed = self.task_seed ^ EVAL_SALT;
            let mut rng = Pcg32::seed_from_u64(eval_seed ^ AGENT_SALT);
            let (mut success, mut return_sum) = (0u32, 0.0);
            for k in 0..exp.eval_trials {
                let seed = (k == 0).then_some(eval_seed);
                let e = episode(
                    &mut env,
                    learner.as_mut(),
                    seed,
                    false,
                    &mut rng,
                    &mut buffers,
                );
                success += u32::from(e.success);
                return_sum += e.ret;
            }
            let n = f64::from(exp.eval_trials);
            EvalStats {
                episodes: exp.eval_trials,
                mean_return: return_sum / n,
                success: f64::from(success) / n,
            }
        });
        let result = RunResult {
            run: self.run,
            seed: self.task_seed,
            blocks,
            steps: total_steps,
            seconds,
            eval,
        };
        (result, snapshot)
    }
}

/// Runs every run in parallel; `progress` is called once per finished run.
pub fn run_all(exp: &Experiment, progress: &(dyn Fn() + Sync)) -> Vec<RunResult> {
    run_all_keeping(exp, progress, false).0
}

/// [`run_all`]; with `keep_first`, also returns the snapshot of run 1 (index 0) after its last
/// trial.
pub fn run_all_keeping(
    exp: &Experiment,
    progress: &(dyn Fn() + Sync),
    keep_first: bool,
) -> (Vec<RunResult>, RunSnapshot) {
    // Networks of the largest capacities are built on the worker's stack before they are boxed:
    // give the workers room. Fails harmlessly if the pool already exists.
    let _ = rayon::ThreadPoolBuilder::new()
        .stack_size(WORKER_STACK)
        .build_global();
    let mut outcomes: Vec<(RunResult, RunSnapshot)> = (0..exp.runs)
        .into_par_iter()
        .map(|run| {
            let r = run_one_keeping(exp, run, keep_first && run == 0);
            progress();
            r
        })
        .collect();
    outcomes.sort_by_key(|(r, _)| r.run);
    let snapshot = outcomes.iter_mut().find_map(|(_, s)| s.take());
    (outcomes.into_iter().map(|(r, _)| r).collect(), snapshot)
}

/// Mean, minimum and maximum over runs, and the 95% confidence interval of the mean.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Spread {
    /// Mean.
    pub mean: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
    /// Half-width of the 95% confidence interval of the mean over the runs: t · s / √n, with s
    /// the sample standard deviation and t the 97.5% quantile of Student's t with n − 1 degrees
    /// of freedom (2.262 for 10 runs). `None` with fewer than two runs.
    pub ci95: Option<f64>,
}

impl Spread {
    /// The spread of `values`; `None` when there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Self> {
        let v: Vec<f64> = values.into_iter().collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let ci95 = (v.len() >= 2).then(|| {
            let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
            t_975(v.len() as u32 - 1) * (var / n).sqrt()
        });
        Some(Self {
            mean,
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ci95,
        })
    }

    /// The 95% confidence interval of the mean, `(low, high)`, if there is one.
    pub fn interval(&self) -> Option<(f64, f64)> {
        self.ci95.map(|h| (self.mean - h, self.mean + h))
    }
}

/// The 95% Wilson score interval `(low, high)` of a rate of `successes` in `n` ≥ 1 independent
/// trials pooled together (a greedy evaluation's success, say): better than the normal
/// approximation near 0 and 1 and for small `n`.
pub fn wilson_95(successes: u32, n: u32) -> (f64, f64) {
    let z = 1.959_964f64;
    let n = f64::from(n.max(1));
    let p = f64::from(successes) / n;
    let z2 = z * z;
    let centre = (p + z2 / (2.0 * n)) / (1.0 + z2 / n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt() / (1.0 + z2 / n);
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// The 97.5% quantile of Student's t distribution with `df` ≥ 1 degrees of freedom: the factor
/// of a two-sided 95% interval. Exact to the three decimals of the usual tables for df ≤ 30
/// (table values); beyond, the Cornish-Fisher expansion around the normal quantile 1.959964,
/// within 2e-4 of the exact value.
pub fn t_975(df: u32) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => TABLE[df as usize - 1],
        _ => {
            let z = 1.959_964f64;
            let d = f64::from(df);
            z + (z.powi(3) + z) / (4.0 * d)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * d * d)
        }
    }
}

/// One block averaged over runs.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct BlockSummary {
    /// First trial of the block (1-based).
    pub first_trial: u32,
    /// Last trial.
    pub last_trial: u32,
    /// Success rate (mean over runs).
    pub success: f64,
    /// Failure rate (on the minefield: hit a mine).
    pub failure: f64,
    /// Timeout rate.
    pub timeout: f64,
    /// Mean return (mean over runs).
    pub mean_return: f64,
    /// Normalized step (mean over the runs that had a success in the block).
    pub normalized_step: Option<f64>,
    /// Committed nodes at the end of the block.
    pub nodes: f64,
    /// Spread of the success rate across runs.
    pub success_spread: Spread,
    /// Spread of the node count across runs.
    pub nodes_spread: Spread,
    /// Spread of the normalized step across runs.
    pub normalized_step_spread: Option<Spread>,
    /// Spread of the mean return across runs.
    pub return_spread: Spread,
    /// Evictions so far (mean over runs).
    pub evictions: f64,
    /// Bounded-rule clamp events so far (mean over runs).
    pub clamps: f64,
}

/// Block summaries over runs.
pub fn summarize(results: &[RunResult]) -> Vec<BlockSummary> {
    let n_blocks = results.iter().map(|r| r.blocks.len()).min().unwrap_or(0);
    (0..n_blocks)
        .map(|b| {
            let blocks: Vec<&BlockStats> = results.iter().map(|r| &r.blocks[b]).collect();
            let spread = |f: &dyn Fn(&BlockStats) -> f64| {
                Spread::of(blocks.iter().map(|s| f(s))).expect("at least one run")
            };
            let success = spread(&|s| s.success);
            let nodes = spread(&|s| s.learner.nodes as f64);
            let steps = Spread::of(blocks.iter().filter_map(|s| s.normalized_step));
            let returns = spread(&|s| s.mean_return);
            BlockSummary {
                first_trial: blocks[0].first_trial,
                last_trial: blocks[0].last_trial,
                success: success.mean,
                failure: spread(&|s| s.failure).mean,
                timeout: spread(&|s| s.timeout).mean,
                mean_return: returns.mean,
                normalized_step: steps.map(|s| s.mean),
                nodes: nodes.mean,
                success_spread: success,
                nodes_spread: nodes,
                normalized_step_spread: steps,
                return_spread: returns,
                evictions: spread(&|s| f64::from(s.learner.evictions)).mean,
                clamps: spread(&|s| f64::from(s.learner.clamps)).mean,
            }
        })
        .collect()
}

/// The last trial of the first block of one run whose success reaches `level` (e.g. 0.9).
pub fn first_block_reaching(blocks: &[BlockStats], level: f64) -> Option<u32> {
    blocks
        .iter()
        .find(|b| b.success >= level)
        .map(|b| b.last_trial)
}

/// Mean success over the trials `first..=last`, from block summaries whose blocks lie inside.
pub fn mean_success(blocks: &[BlockSummary], first: u32, last: u32) -> Option<f64> {
    let inside: Vec<&BlockSummary> = blocks
        .iter()
        .filter(|b| b.first_trial >= first && b.last_trial <= last)
        .collect();
    let trials: u32 = inside
        .iter()
        .map(|b| b.last_trial - b.first_trial + 1)
        .sum();
    (trials > 0).then(|| {
        inside
            .iter()
            .map(|b| b.success * f64::from(b.last_trial - b.first_trial + 1))
            .sum::<f64>()
            / f64::from(trials)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_use_students_t() {
        // Tables: t(0.975; 9) = 2.262; beyond 30, t(0.975; 31) = 2.03951, 40 → 2.02108, ...
        assert_eq!(t_975(9), 2.262);
        assert_eq!(t_975(1), 12.706);
        assert_eq!(t_975(30), 2.042);
        for (df, t) in [(31, 2.03951), (40, 2.02108), (60, 2.00030), (120, 1.97993)] {
            assert!((t_975(df) - t).abs() < 2e-4, "df {df}: {}", t_975(df));
        }
        assert!(t_975(0).is_infinite());
        // Two runs at 0.9 and 1.0: s = 0.0707, s / √2 = 0.05, times 12.706.
        let two = Spread::of([0.9, 1.0]).unwrap();
        assert!((two.ci95.unwrap() - 0.6353).abs() < 1e-4, "{two:?}");
        let (lo, hi) = two.interval().unwrap();
        assert!((lo - (0.95 - 0.6353)).abs() < 1e-4 && (hi - (0.95 + 0.6353)).abs() < 1e-4);
        // Ten runs, 0.80 .. 0.98 by 0.02: s = 0.060553, s / √10 = 0.019149, × 2.262 = 0.043315.
        let ten = Spread::of((0..10).map(|i| 0.8 + 0.02 * f64::from(i))).unwrap();
        assert!((ten.ci95.unwrap() - 0.043315).abs() < 1e-5, "{ten:?}");
        // Wilson: 45 of 50 gives (0.7864, 0.9565); 0 of 10 (0, 0.2775); 10 of 10 (0.7225, 1).
        let near =
            |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).abs() < 1e-4 && (a.1 - b.1).abs() < 1e-4;
        assert!(
            near(wilson_95(45, 50), (0.7864, 0.9565)),
            "{:?}",
            wilson_95(45, 50)
        );
        assert!(
            near(wilson_95(0, 10), (0.0, 0.2775)),
            "{:?}",
            wilson_95(0, 10)
        );
        assert!(
            near(wilson_95(10, 10), (0.7225, 1.0)),
            "{:?}",
            wilson_95(10, 10)
        );
        // One run has no interval; equal runs an interval of width 0.
        assert_eq!(Spread::of([0.5]).unwrap().ci95, None);
        assert_eq!(Spread::of([0.5; 4]).unwrap().ci95, Some(0.0));
    }
    use crate::agents::{AgentKind, CAPACITIES, ScalarKind};

    /// The FALCON agents save snapshots that load; the baselines have no format.
    #[test]
    fn only_the_falcon_agents_have_snapshots() {
        let config = falcon_core::Params::delayed_reward().check().unwrap();
        for kind in AgentKind::ALL.into_iter().chain(AgentKind::BASELINES) {
            let spec = AgentSpec {
                kind,
                config,
                capacity: 16,
                scalar: ScalarKind::F32,
            };
            let snapshot = build(&spec, TaskKind::Minefield)
                .unwrap()
                .snapshot()
                .unwrap();
            match snapshot {
                Some(bytes) => {
                    assert!(kind.is_falcon(), "{kind:?}");
                    let info = falcon_core::snapshot::inspect(&bytes).unwrap();
                    assert_eq!((info.capacity, info.nodes), (16, 0), "{kind:?}");
                }
                None => assert!(!kind.is_falcon(), "{kind:?}"),
            }
            let off_menu = AgentSpec {
                capacity: CAPACITIES[0] + 1,
                ..spec
            };
            assert_eq!(
                build(&off_menu, TaskKind::Minefield).is_some(),
                !kind.is_falcon(),
                "{kind:?}"
            );
        }
    }

    /// A learner that plays a fixed sequence of actions and records what it is told.
    struct Script {
        actions: Vec<usize>,
        next: usize,
        greedy_calls: usize,
        /// (reward, what followed: 'C'ontinue, 'T'runcated, 'S'uccess, 'F'ailure, the one-hot
        /// index of the next state).
        learned: Vec<(f32, char, Option<usize>)>,
        ended: usize,
    }

    impl Script {
        fn new(actions: &[usize]) -> Self {
            Self {
                actions: actions.to_vec(),
                next: 0,
                greedy_calls: 0,
                learned: Vec::new(),
                ended: 0,
            }
        }
    }

    impl Learner for Script {
        fn begin_trial(&mut self, _start_reward: f32) {}
        fn act(&mut self, view: View<'_>, _rng: &mut Pcg32) -> usize {
            assert_eq!(view.valid, 0b1111);
            let a = self.actions[self.next % self.actions.len()];
            self.next += 1;
            a
        }
        fn act_greedy(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize {
            self.greedy_calls += 1;
            self.act(view, rng)
        }
        fn learn(&mut self, reward: f32, after: After<'_>, _rng: &mut Pcg32) {
            let (kind, next) = match after {
                After::Continue(v) => ('C', Some(v)),
                After::Truncated(v) => ('T', Some(v)),
                After::Success => ('S', None),
                After::Failure => ('F', None),
            };
            let index = next.map(|v| v.state.iter().position(|&x| x == 1.0).unwrap());
            self.learned.push((reward, kind, index));
        }
        fn end_trial(&mut self) {
            self.ended += 1;
        }
        fn stats(&self) -> LearnerStats {
            LearnerStats::default()
        }
    }

    /// The protocol of an episode on a Gymnasium task, step by step: the FALCON reward of each
    /// step, what followed it, the encoded next state, the return in the task's own rewards,
    /// truncation, and greedy play without learning.
    #[test]
    fn an_episode_follows_the_protocol() {
        use falcon_tasks::cliff_walking::{CliffWalking, DOWN, LEFT, RIGHT, UP};
        let mut rng = Pcg32::seed_from_u64(1);
        let mut buffers = (vec![0.0; 48], vec![0.0; 48]);
        // The shortest safe path: up, eleven times right, down.
        let mut path = vec![UP];
        path.extend([RIGHT; 11]);
        path.push(DOWN);
        let mut env = CliffWalking::new();
        let mut learner = Script::new(&path);
        let e = episode(
            &mut env,
            &mut learner,
            Some(3),
            true,
            &mut rng,
            &mut buffers,
        );
        assert!(e.success && e.terminated);
        assert_eq!((e.steps, e.ret), (13, -13.0));
        assert_eq!(learner.learned.len(), 13);
        assert_eq!(learner.learned[0], (0.01, 'C', Some(24)));
        assert_eq!(learner.learned[11], (0.01, 'C', Some(35)));
        assert_eq!(learner.learned[12], (0.01, 'S', None));
        assert_eq!(learner.ended, 1);
        // Right from the start is the cliff: −100, FALCON reward 0, back on the start.
        let mut learner = Script::new(&[RIGHT]);
        let mut short = CliffWalking::with_step_limit(3);
        let e = episode(&mut short, &mut learner, None, true, &mut rng, &mut buffers);
        assert!(!e.success && !e.terminated, "truncated");
        assert_eq!((e.steps, e.ret), (3, -300.0));
        assert_eq!(
            learner.learned,
            [
                (0.0, 'C', Some(36)),
                (0.0, 'C', Some(36)),
                (0.0, 'T', Some(36))
            ]
        );
        // Against the wall: −1 per step, the state stays.
        let mut learner = Script::new(&[LEFT]);
        let e = episode(&mut short, &mut learner, None, true, &mut rng, &mut buffers);
        assert_eq!(e.ret, -3.0);
        assert_eq!(learner.learned[2], (0.01, 'T', Some(36)));
        // Greedy play learns nothing and ends no trial.
        let mut learner = Script::new(&path);
        let e = episode(&mut env, &mut learner, None, false, &mut rng, &mut buffers);
        assert!(e.success);
        assert_eq!(
            (learner.greedy_calls, learner.learned.len(), learner.ended),
            (13, 0, 0)
        );
    }

    #[test]
    fn first_block_reaching_finds_the_first() {
        let block = |last_trial, success| BlockStats {
            last_trial,
            success,
            ..BlockStats::default()
        };
        let blocks = [block(200, 0.5), block(400, 0.91), block(600, 0.95)];
        assert_eq!(first_block_reaching(&blocks, 0.9), Some(400));
        assert_eq!(first_block_reaching(&blocks, 0.99), None);
    }
}
