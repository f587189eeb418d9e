//! What the experiment runner drives: a learner one step at a time, on any task, and the
//! counters it reports.
//!
//! Every agent the simulator runs, the FALCON wrappers (`crate::falcon`) and the baselines
//! (`crate::baselines`), implements [`Learner`]; the runner (`crate::experiment`) sees nothing
//! else. A learner senses FALCON's encoded state of the task ([`View`]: values in `[0, 1]` and
//! the valid actions) and learns from a reward in `[0, 1]` and what followed ([`After`]); the
//! task (`crate::task`) turns its observations and rewards into these. This module is the bottom
//! of the crate: it imports none of the crate's modules.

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

/// What a learner senses: the encoded state and the valid actions (bit `a` for action `a`,
/// never 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View<'a> {
    /// The state, every value in `[0, 1]`.
    pub state: &'a [f32],
    /// The valid actions.
    pub valid: u32,
}

impl View<'_> {
    /// Whether action `a` is valid.
    pub fn is_valid(&self, a: usize) -> bool {
        a < 32 && self.valid & (1 << a) != 0
    }
}

/// What followed an action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum After<'a> {
    /// The episode goes on in this state.
    Continue(View<'a>),
    /// The episode was cut by its step limit in this state: not terminal, values bootstrap.
    Truncated(View<'a>),
    /// The episode ended in the task's success.
    Success,
    /// The episode ended in a failure.
    Failure,
}

impl<'a> After<'a> {
    /// The next state, unless the episode ended in a state of the task.
    pub fn next(&self) -> Option<View<'a>> {
        match *self {
            Self::Continue(v) | Self::Truncated(v) => Some(v),
            Self::Success | Self::Failure => None,
        }
    }

    /// Whether the episode ended in a state of the task (success or failure).
    pub fn is_terminal(&self) -> bool {
        self.next().is_none()
    }
}

/// A learner, one step at a time.
///
/// The runner calls, per episode, [`begin_trial`](Self::begin_trial), then [`act`](Self::act)
/// and [`learn`](Self::learn) once per step until the episode ends, then
/// [`end_trial`](Self::end_trial). Greedy evaluation calls [`act_greedy`](Self::act_greedy)
/// only. All randomness comes from the `Pcg32` passed in, so a run is a function of its seeds.
pub trait Learner: Send {
    /// An episode starts in a state of reward value `start_reward` (R-FALCON's r_{t−1}).
    fn begin_trial(&mut self, start_reward: f32);
    /// Chooses an action, exploring as the learner's policy says.
    fn act(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize;
    /// The learner's best action: no exploration, no learning (ties may still draw from `rng`).
    fn act_greedy(&mut self, view: View<'_>, rng: &mut Pcg32) -> usize;
    /// Learns from the reward (in `[0, 1]`) of the last action and what followed it.
    fn learn(&mut self, reward: f32, after: After<'_>, rng: &mut Pcg32);
    /// An episode ended.
    fn end_trial(&mut self);
    /// Node count and counters.
    fn stats(&self) -> LearnerStats;
    /// A snapshot of what the learner has learned (the format of `falcon_core::snapshot`), if it
    /// has a format.
    fn snapshot(&self) -> Result<Option<Vec<u8>>, falcon_core::SnapshotError> {
        Ok(None)
    }
}

/// Trial loops for the tests: the runner's protocol (`crate::experiment`) on the minefield,
/// without its statistics.
#[cfg(test)]
pub(crate) mod testing {
    use falcon_tasks::minefield::{Minefield, Observation, Outcome, Step};
    use rand_pcg::Pcg32;

    use super::{After, Learner, View};

    /// The view of a minefield observation.
    pub(crate) fn view(observation: &Observation) -> View<'_> {
        View {
            state: &observation.state,
            valid: u32::from(observation.valid),
        }
    }

    /// What followed a minefield step.
    pub(crate) fn after(step: &Step) -> After<'_> {
        match step.outcome {
            Some(Outcome::Target) => After::Success,
            Some(Outcome::Mine) => After::Failure,
            Some(Outcome::Timeout) => After::Truncated(view(&step.observation)),
            None => After::Continue(view(&step.observation)),
        }
    }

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
                Call::Act(obs) => return agent.act(view(obs), rng),
                Call::Learn(step) => agent.learn(step.reward, after(step), rng),
                Call::End => agent.end_trial(),
            }
            0
        })
    }
}
