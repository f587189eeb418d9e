//! The episode rules shared by the tasks given by a transition table (Gymnasium's toy-text
//! tasks: [`crate::cliff_walking`] and [`crate::frozen_lake`]), and the error of starting one
//! outside its states.
//!
//! # The episode
//!
//! The task is its [`Model`](crate::optimal::Model): Gymnasium's `P` table. An episode starts on
//! the model's start state (the reset draws nothing; Gymnasium's one start state has
//! probability 1), or on any state of the table with `reset_to` (for tests and evaluation). A
//! step of action `a` in state `s`:
//!
//! 1. is refused with [`StepError::EpisodeOver`] after the end of the episode, then with
//!    [`StepError::InvalidAction`] for an action outside the table (`a ≥ 4`), changing nothing;
//! 2. takes one of the `n` outcomes listed in `P[s][a]`: for `n > 1`, the one at index
//!    `below(n)`, one draw of the environment's own `Pcg32`
//!    (`below(n) = (next_u32() as u64 · n) >> 32`), which gives each listed outcome
//!    probability `1/n` (to within `n / 2³²`), Gymnasium's probabilities when they are all
//!    `1/n` (the tasks here); for `n = 1`, that outcome, with no draw;
//! 3. moves to its next state, with its reward and its `terminated` flag; a terminated step into
//!    a goal state is the success ([`Env::is_success`](crate::env::Env::is_success)), any other
//!    terminated step a failure;
//! 4. is truncated (`truncated = true`, never with `terminated`) when it is the task's step
//!    limit's step and did not terminate.
//!
//! Every action is valid in every state (valid set `0b1111`), as in Gymnasium.

use core::fmt;

use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::draw::below;
use crate::env::{Step, StepError};
use crate::optimal::Outcomes;

/// A `reset_to` was given a state outside the task's table.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NotAState(pub usize);

impl fmt::Display for NotAState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "state {} is outside the task's states", self.0)
    }
}

impl core::error::Error for NotAState {}

/// The valid set of the four-action grid tasks: all four.
pub(crate) const FOUR_ACTIONS: u32 = 0b1111;

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum End {
    /// A terminated step into a goal.
    Success,
    /// Any other terminated step.
    Failure,
    /// The step limit.
    Truncated,
}

/// The episode of a tabular task: its state, steps and end, and its random stream (module
/// docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct Walk {
    rng: Pcg32,
    state: usize,
    steps: u32,
    limit: Option<u32>,
    end: Option<End>,
}

impl Walk {
    /// An episode on `start`, the generator seeded with `seed_from_u64(seed)`, truncated after
    /// `limit` steps (never for `None`).
    pub(crate) fn new(seed: u64, start: usize, limit: Option<u32>) -> Self {
        Self {
            rng: Pcg32::seed_from_u64(seed),
            state: start,
            steps: 0,
            limit,
            end: None,
        }
    }

    /// A new episode on `start`; `Some(seed)` reseeds the generator first.
    pub(crate) fn reset(&mut self, seed: Option<u64>, start: usize) -> usize {
        if let Some(seed) = seed {
            self.rng = Pcg32::seed_from_u64(seed);
        }
        self.start_at(start)
    }

    /// A new episode on `state` (the caller checked it), drawing nothing.
    pub(crate) fn start_at(&mut self, state: usize) -> usize {
        self.state = state;
        self.steps = 0;
        self.end = None;
        state
    }

    /// One step (module docs): `transitions(state, action)` lists the outcomes, `is_goal` tells
    /// a success.
    pub(crate) fn step(
        &mut self,
        action: usize,
        transitions: impl FnOnce(usize, usize) -> Outcomes,
        is_goal: impl FnOnce(usize) -> bool,
    ) -> Result<Step<usize>, StepError> {
        if self.end.is_some() {
            return Err(StepError::EpisodeOver);
        }
        let outcomes = transitions(self.state, action);
        let list = outcomes.as_slice();
        let pick = match list.len() {
            0 | 1 => 0,
            // n ≤ MAX_OUTCOMES = 3: the cast keeps it.
            n => below(&mut self.rng, n as u32),
        };
        let Some(&outcome) = list.get(pick) else {
            return Err(StepError::InvalidAction);
        };
        self.state = outcome.next;
        self.steps = self.steps.saturating_add(1);
        let truncated = !outcome.terminated && self.limit.is_some_and(|limit| self.steps >= limit);
        self.end = match (outcome.terminated, truncated) {
            (true, _) if is_goal(outcome.next) => Some(End::Success),
            (true, _) => Some(End::Failure),
            (false, true) => Some(End::Truncated),
            (false, false) => None,
        };
        Ok(Step {
            observation: outcome.next,
            reward: outcome.reward,
            terminated: outcome.terminated,
            truncated,
            valid: FOUR_ACTIONS,
        })
    }

    /// The current state.
    pub(crate) fn state(&self) -> usize {
        self.state
    }

    /// Steps taken in this episode.
    pub(crate) fn steps(&self) -> u32 {
        self.steps
    }

    /// The step limit.
    pub(crate) fn limit(&self) -> Option<u32> {
        self.limit
    }

    /// Whether the episode has ended.
    pub(crate) fn is_done(&self) -> bool {
        self.end.is_some()
    }

    /// Whether it ended in a success.
    pub(crate) fn is_success(&self) -> bool {
        self.end == Some(End::Success)
    }
}
