//! What the experiment runner drives: a minefield learner one step at a time, and the counters it
//! reports.
//!
//! Every agent the simulator runs, the FALCON wrappers (`crate::falcon`) and the baselines
//! (`crate::baselines`), implements [`Learner`]; the runner (`crate::experiment`) sees nothing
//! else. This module is the bottom of the crate: it imports none of the crate's modules.

use falcon_tasks::minefield::{Observation, Step};
use rand_pcg::Pcg32;

/// Counters a learner reports at the end of a block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct LearnerStats {
    /// Committed category nodes.
    pub nodes: usize,
    /// Nodes evicted so far.
    pub evictions: u32,
    /// Patterns dropped so far.
    pub drops: u32,
    /// Bounded-rule clamp events so far.
    pub clamps: u32,
    /// Patterns merged into a node by the capacity policy so far.
    pub merges: u32,
}

/// A minefield learner, one step at a time.
///
/// The runner calls, per trial, [`begin_trial`](Self::begin_trial), then [`act`](Self::act) and
/// [`learn`](Self::learn) once per move until the trial ends, then
/// [`end_trial`](Self::end_trial). All randomness comes from the `Pcg32` passed in, so a run is a
/// function of its seeds.
pub trait Learner: Send {
    /// A trial starts at the current position of `env_reward` value (R-FALCON's r_{t−1}).
    fn begin_trial(&mut self, start_reward: f32);
    /// Chooses a move in `observation`.
    fn act(&mut self, observation: &Observation, rng: &mut Pcg32) -> usize;
    /// Learns from the step the move produced.
    fn learn(&mut self, step: &Step, rng: &mut Pcg32);
    /// A trial ended.
    fn end_trial(&mut self);
    /// Node count and counters.
    fn stats(&self) -> LearnerStats;
    /// A snapshot of what the learner has learned (the format of `falcon_core::snapshot`), if it
    /// has a format.
    fn snapshot(&self) -> Result<Option<Vec<u8>>, falcon_core::SnapshotError> {
        Ok(None)
    }
}

/// Trial loops for the tests: the runner's protocol (`crate::experiment`) without its
/// statistics.
#[cfg(test)]
pub(crate) mod testing {
    use falcon_tasks::minefield::{Minefield, Observation, Step};
    use rand_pcg::Pcg32;

    use super::Learner;

    /// What the trial loop asks of an agent.
    pub(crate) enum Call<'a> {
        /// A trial starts at a position of this reward value.
        Begin(f32),
        /// Choose a move.
        Act(&'a Observation),
        /// Learn from the step the move produced.
        Learn(&'a Step),
        /// The trial ended.
        End,
    }

    /// Plays `trials` learning trials on `env` (the first from the field's current layout, the
    /// others after a reset), `agent` answering every call (with a move for `Act`); returns the
    /// moves.
    pub(crate) fn play_calls(
        env: &mut Minefield,
        rng: &mut Pcg32,
        trials: u32,
        mut agent: impl FnMut(Call<'_>, &mut Pcg32) -> usize,
    ) -> Vec<usize> {
        let mut moves = Vec::new();
        for t in 0..trials {
            let mut obs = if t == 0 {
                env.observation()
            } else {
                env.reset(None)
            };
            agent(Call::Begin(env.current_reward()), rng);
            loop {
                let a = agent(Call::Act(&obs), rng);
                moves.push(a);
                let step = env.step(a).expect("a valid move");
                agent(Call::Learn(&step), rng);
                obs = step.observation;
                if step.outcome.is_some() {
                    break;
                }
            }
            agent(Call::End, rng);
        }
        moves
    }

    /// [`play_calls`] with a [`Learner`]: the tests' determinism runs.
    pub(crate) fn play(
        agent: &mut dyn Learner,
        env: &mut Minefield,
        rng: &mut Pcg32,
        trials: u32,
    ) -> Vec<usize> {
        play_calls(env, rng, trials, |call, rng| {
            match call {
                Call::Begin(r) => agent.begin_trial(r),
                Call::Act(obs) => return agent.act(obs, rng),
                Call::Learn(step) => agent.learn(step, rng),
                Call::End => agent.end_trial(),
            }
            0
        })
    }
}
