//! Gymnasium's `CliffWalking-v1` (Gymnasium 1.4.0, `toy_text/cliffwalking.py`, the default
//! `is_slippery=False`): Sutton & Barto's Example 6.6, `no_std`, allocation-free and
//! panic-free.
//!
//! # The task
//!
//! A 4 × 12 grid; state `s = row · 12 + col`, row 0 at the top. The agent starts on
//! [`START`] = 36 (row 3, col 0) and must reach the **goal** [`GOAL`] = 47 (row 3, col 11).
//! Between them, cells 37..=46 (row 3, cols 1..=10) are the **cliff**.
//!
//! Four actions, Gymnasium's numbers: [`UP`] = 0, [`RIGHT`] = 1, [`DOWN`] = 2, [`LEFT`] = 3. A
//! move goes one cell, a move off the grid leaves the agent where it is. Then, as Gymnasium's
//! `P` table lists it ([`transitions`], deterministic: one outcome of probability 1):
//!
//! - into the cliff: reward [`CLIFF_REWARD`] = −100 and the agent is **back on the start**, the
//!   episode goes on (not terminated);
//! - onto the goal: reward [`STEP_REWARD`] = −1, **terminated** (the success);
//! - anywhere else: reward −1.
//!
//! The table has a row for every one of the 48 states, the cliff and the goal included (from
//! the goal, a move is an ordinary move: the episode would have ended before it), and
//! [`CliffWalking::reset_to`] starts on any of them, as setting Gymnasium's `env.unwrapped.s`
//! does. The best return is −13: along the edge of the cliff, up, eleven times right, down
//! ([`CliffWalking::optimum`]). The episode rules shared with FrozenLake are
//! [`crate::tabular`]'s; nothing here is random, so the seed of a reset changes nothing.
//!
//! **Versions.** Gymnasium 1.4 registers `CliffWalking-v1` and `CliffWalkingSlippery-v1`
//! (Gymnasium PR #1334 renamed the registration from v0 to the version its documentation
//! gave). The source's version history says "v1: Add slippery version of cliffwalking": the
//! option is off by default, so the default dynamics are those of v0. The slippery variant is
//! not implemented here.
//!
//! # Step limit
//!
//! Gymnasium registers `CliffWalking-v1` **without** a `TimeLimit`: an episode ends only at the
//! goal. [`CliffWalking::new`] is that: no truncation, ever (a uniformly random policy needs
//! thousands of steps, which is what Gymnasium gives it too). A learner that explores needs a
//! cut: [`CliffWalking::with_step_limit`]`(n)` truncates after `n` steps, and the optimum under
//! that limit is what [`CliffWalking::optimum`] reports (−13 for every `n ≥ 13`).
//!
//! # Observation and FALCON's state
//!
//! The observation is the state index (`usize`, Gymnasium's `int`); [`Env::encode`] writes it
//! one-hot into [`STATE_DIM`] = 48 values ([`crate::env::one_hot`]).
//!
//! # Reward for FALCON
//!
//! [`Env::falcon_reward`] maps a step's −1 to [`FALCON_STEP_REWARD`] = 0.01 and the cliff's
//! −100 to 0: the affine map of the reward range `[−100, −1]` onto `[0, 0.01]`, so the order of
//! the two rewards is kept. Why not onto `[0, 1]`: with −1 ↦ 1, every step would pay the most a
//! reward can, a bounded TD value (`Q ≤ 1`, `γ = 0.9`) would saturate at 1 everywhere, and the
//! longest walk would be as good as the shortest. With a small per-step reward `ε`, a walk that
//! never ends is worth `ε / (1 − γ)` = 0.1, below the goal's terminal value (1, `Next::Success`),
//! so the goal stays the aim and the fewer steps to it the better: the FALCON values order the
//! policies as Gymnasium's return does on this deterministic grid, and their greedy policy is the
//! −13 path (a test checks this by value iteration). The cliff costs its step's `ε` and,
//! mostly, the walk back from the start. The episode's return is still Gymnasium's.

use crate::env::{Env, Step, StepError, one_hot};
use crate::optimal::{self, Model, Optimum, Outcome, Outcomes};
use crate::tabular::{FOUR_ACTIONS, NotAState, Walk};

/// Rows of the grid.
pub const ROWS: usize = 4;

/// Columns of the grid.
pub const COLS: usize = 12;

/// Number of states, `ROWS · COLS`.
pub const STATES: usize = ROWS * COLS;

/// The start state (row 3, col 0).
pub const START: usize = 36;

/// The goal (row 3, col 11).
pub const GOAL: usize = 47;

/// Length of FALCON's state: one-hot over the states.
pub const STATE_DIM: usize = STATES;

/// Number of actions.
pub const ACTIONS: usize = 4;

/// Move one row up.
pub const UP: usize = 0;

/// Move one column right.
pub const RIGHT: usize = 1;

/// Move one row down.
pub const DOWN: usize = 2;

/// Move one column left.
pub const LEFT: usize = 3;

/// The reward of a step that does not fall.
pub const STEP_REWARD: f64 = -1.0;

/// The reward of a step into the cliff.
pub const CLIFF_REWARD: f64 = -100.0;

/// The FALCON reward of a step that does not fall (module docs).
pub const FALCON_STEP_REWARD: f32 = 0.01;

/// Whether `state` is a cliff cell (37..=46).
pub const fn is_cliff(state: usize) -> bool {
    state > START && state < GOAL
}

/// Gymnasium's `P[state][action]`: the one outcome of `action` in `state`, probability 1;
/// [`Outcomes::NONE`] for `state ≥ 48` or `action ≥ 4`.
///
/// ```
/// use falcon_tasks::cliff_walking::{self, RIGHT, START, UP};
///
/// let fall = cliff_walking::transitions(START, RIGHT).as_slice()[0];
/// assert_eq!((fall.next, fall.reward, fall.terminated), (START, -100.0, false));
/// let up = cliff_walking::transitions(START, UP).as_slice()[0];
/// assert_eq!((up.next, up.reward), (24, -1.0));
/// ```
pub fn transitions(state: usize, action: usize) -> Outcomes {
    if state >= STATES {
        return Outcomes::NONE;
    }
    let (row, col) = (state / COLS, state % COLS);
    let (row, col) = match action {
        UP => (row.saturating_sub(1), col),
        RIGHT => (row, (col + 1).min(COLS - 1)),
        DOWN => ((row + 1).min(ROWS - 1), col),
        LEFT => (row, col.saturating_sub(1)),
        _ => return Outcomes::NONE,
    };
    let next = row * COLS + col;
    Outcomes::new([if is_cliff(next) {
        Outcome {
            probability: 1.0,
            next: START,
            reward: CLIFF_REWARD,
            terminated: false,
        }
    } else {
        Outcome {
            probability: 1.0,
            next,
            reward: STEP_REWARD,
            terminated: next == GOAL,
        }
    }])
}

/// The cliff-walking environment (module docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CliffWalking {
    walk: Walk,
}

impl CliffWalking {
    /// Gymnasium's `CliffWalking-v1`: no step limit; the episode starts on [`START`].
    pub fn new() -> Self {
        Self {
            walk: Walk::new(0, START, None),
        }
    }

    /// The task with episodes truncated after `limit` steps.
    pub fn with_step_limit(limit: u32) -> Self {
        Self {
            walk: Walk::new(0, START, Some(limit)),
        }
    }

    /// The step limit, `None` for Gymnasium's (none).
    pub fn step_limit(&self) -> Option<u32> {
        self.walk.limit()
    }

    /// Starts an episode on `state` (any of the 48, as setting Gymnasium's `env.unwrapped.s`),
    /// for tests and evaluation.
    ///
    /// # Errors
    ///
    /// [`NotAState`] for `state ≥ 48`; the environment is unchanged.
    pub fn reset_to(&mut self, state: usize) -> Result<usize, NotAState> {
        if state >= STATES {
            return Err(NotAState(state));
        }
        Ok(self.walk.start_at(state))
    }

    /// The current state.
    pub fn state(&self) -> usize {
        self.walk.state()
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> u32 {
        self.walk.steps()
    }

    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.walk.is_done()
    }

    /// The optimal success probability and return from the start within this task's step
    /// limit ([`optimal::optimum`]): 1 and −13 without a limit or with one of 13 or more.
    pub fn optimum(&self) -> Optimum {
        optimal::optimum(self, self.step_limit())
    }
}

impl Default for CliffWalking {
    /// [`CliffWalking::new`].
    fn default() -> Self {
        Self::new()
    }
}

impl Model<STATES, ACTIONS> for CliffWalking {
    fn start(&self) -> usize {
        START
    }

    fn transitions(&self, state: usize, action: usize) -> Outcomes {
        transitions(state, action)
    }

    fn is_goal(&self, state: usize) -> bool {
        state == GOAL
    }
}

/// The cliff walk as an [`Env`]: the observation is the state index, encoded one-hot; the
/// success is reaching the goal; the FALCON reward is the module docs' map.
impl Env for CliffWalking {
    type Observation = usize;
    const STATE_DIM: usize = STATE_DIM;
    const ACTIONS: usize = ACTIONS;

    /// Starts an episode on [`START`]; a seed changes nothing (nothing is drawn).
    fn reset(&mut self, seed: Option<u64>) -> usize {
        self.walk.reset(seed, START)
    }

    fn step(&mut self, action: usize) -> Result<Step<usize>, StepError> {
        self.walk.step(action, transitions, |state| state == GOAL)
    }

    fn valid(&self) -> u32 {
        FOUR_ACTIONS
    }

    fn encode(&self, observation: &usize, state: &mut [f32]) {
        one_hot(*observation, STATE_DIM, state);
    }

    fn is_success(&self) -> bool {
        self.walk.is_success()
    }

    /// −1 ↦ [`FALCON_STEP_REWARD`], −100 ↦ 0.
    fn falcon_reward(&self, step: &Step<usize>) -> f32 {
        if step.reward < STEP_REWARD {
            0.0
        } else {
            FALCON_STEP_REWARD
        }
    }
}

#[cfg(test)]
mod tests;
