//! A ten-cell corridor: the smallest delayed-reward task worth learning, `no_std`,
//! allocation-free and panic-free.
//!
//! # The task
//!
//! The agent stands on one of [`CELLS`] = 10 cells `0..=9` in a row. The **goal** is cell
//! [`GOAL`] = 9, at the right end. Each trial starts on a non-goal cell drawn uniformly (cells
//! `0..=8`, nine of them), and the agent moves one cell per step, left or right, until it
//! reaches the goal or has made [`MAX_STEPS`] = 20 moves. The shortest path is `9 − start`
//! moves (at most 9), so the limit leaves room for more than one wasted move in every trial.
//!
//! It was written to tell the arithmetic of a learner apart on a task small enough to trace by
//! hand: a handful of category nodes covers it, and with delayed reward and a node per cell the
//! values along the path are a geometric chain of TD estimates ending at the one reward (with
//! coarser nodes they are not: the repository's `docs/fixed-point.md`).
//!
//! The API has the shape of [`crate::minefield`]'s (and of a Gymnasium environment):
//! [`Corridor::reset`] starts a trial and returns the first [`Observation`]; [`Corridor::step`]
//! takes an action index and returns a [`Step`] with the next observation, the reward and the
//! `terminated` / `truncated` flags.
//!
//! ```
//! use falcon_tasks::corridor::{Corridor, RIGHT};
//!
//! let mut env = Corridor::new(7);
//! let start = env.cell();
//! loop {
//!     let step = env.step(RIGHT).unwrap();
//!     if step.terminated || step.truncated {
//!         assert!(step.terminated && step.reward == 1.0);
//!         break;
//!     }
//! }
//! assert_eq!(env.steps(), u16::from(9 - start));
//! let _first = env.reset(None); // the next trial continues the same random stream
//! ```
//!
//! # Start (reset)
//!
//! [`Corridor::reset`] draws the start cell as `below(9)` with the environment's own
//! [`rand_pcg::Pcg32`], where `below(n) = (next_u32() as u64 · n) >> 32` (the multiply-shift
//! map of the minefield, one `next_u32` per reset, no rejection). `Some(seed)` first reseeds the
//! generator with `Pcg32::seed_from_u64(seed)`; [`Corridor::new`]`(seed)` is that generator
//! followed by `reset(None)`. [`Corridor::reset_to`] starts a trial on a chosen cell instead
//! (for greedy evaluation from every cell) and draws nothing.
//!
//! # State
//!
//! The position is complement coded into [`STATE_DIM`] = 2 values: `(x, 1 − x)` with
//! `x = cell / 9`, both computed in `f32` (so `x` is the `f32` nearest to `cell / 9`, and
//! `1 − x` its `f32` complement). Cell 0 is `(0, 1)` and the goal `(1, 0)`, both exact.
//!
//! # Actions
//!
//! Two actions ([`ACTIONS`]): [`LEFT`] = 0 moves to `cell − 1`, [`RIGHT`] = 1 to `cell + 1`.
//! **Left at cell 0 is not valid**: it would leave the corridor, and in the minefield an
//! action that would leave the grid is not valid either (`docs/algorithm.md` §7.4), so both
//! tasks follow one convention. [`Observation::valid`] is `0b10` at cell 0 and `0b11` on every
//! other cell (the goal's included), so a Q-learner's max over the valid next actions at cell 0
//! is the value of moving right. (The alternative, a move into the wall that leaves the agent
//! in place, is a different MDP; the issue that asked for this task used the convention here.)
//! An index ≥ [`ACTIONS`], and left at cell 0, are [`StepError::InvalidAction`].
//!
//! # End of a trial and reward
//!
//! After each move, in this order:
//!
//! 1. on the goal → [`Outcome::Goal`], reward 1, `terminated = true`;
//! 2. the move was move number [`MAX_STEPS`] → [`Outcome::Timeout`], reward 0,
//!    `truncated = true`, `terminated = false` (a timeout is not a state of the task: a TD
//!    learner bootstraps from the observation it returns);
//! 3. otherwise reward 0 and the trial goes on.
//!
//! Reaching the goal on the last allowed move is a success. After either outcome
//! [`Corridor::step`] returns [`StepError::EpisodeOver`] until the next reset; a refused step
//! changes nothing.

use core::fmt;

use rand_core::{Rng, SeedableRng};

use crate::env::{Env, Step as EnvStep};
use rand_pcg::Pcg32;

/// Number of cells, `0..CELLS`.
pub const CELLS: u8 = 10;

/// The goal cell, the right end.
pub const GOAL: u8 = CELLS - 1;

/// Number of moves after which a trial is truncated.
pub const MAX_STEPS: u16 = 20;

/// Length of the state vector: the position and its complement.
pub const STATE_DIM: usize = 2;

/// Number of actions: left, right.
pub const ACTIONS: usize = 2;

/// Move one cell left (at cell 0: stay).
pub const LEFT: usize = 0;

/// Move one cell right.
pub const RIGHT: usize = 1;

/// What the agent senses, plus the set of valid actions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// The state vector `(x, 1 − x)`, `x = cell / 9`: values in `[0, 1]`.
    pub state: [f32; STATE_DIM],
    /// Valid actions as a bit set (bit `a` for action `a`): `0b10` at cell 0 (only right),
    /// `0b11` elsewhere. Never 0.
    pub valid: u8,
}

impl Observation {
    /// Whether action `a` is valid; `false` for `a ≥ ACTIONS`.
    pub const fn is_valid(&self, action: usize) -> bool {
        action < ACTIONS && self.valid & (1 << action) != 0
    }

    /// The valid actions, in increasing order.
    pub fn valid_actions(&self) -> impl Iterator<Item = usize> + use<> {
        let valid = self.valid;
        (0..ACTIONS).filter(move |&a| valid & (1 << a) != 0)
    }
}

/// How a trial ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// The agent reached the goal: success.
    Goal,
    /// [`MAX_STEPS`] moves were made without reaching it.
    Timeout,
}

/// The result of one [`Corridor::step`], shaped like a Gymnasium step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// What the agent senses after the move.
    pub observation: Observation,
    /// 1 on reaching the goal, 0 otherwise.
    pub reward: f32,
    /// The trial ended on the goal.
    pub terminated: bool,
    /// The trial ended by the step limit; never together with `terminated`.
    pub truncated: bool,
    /// How the trial ended, if it did with this move.
    pub outcome: Option<Outcome>,
}

pub use crate::env::StepError;

/// [`Corridor::reset_to`] was given a cell a trial cannot start on (the goal, or past it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct NotAStartCell(pub u8);

impl fmt::Display for NotAStartCell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cell {} is not a start cell (0..={})", self.0, GOAL - 1)
    }
}

impl core::error::Error for NotAStartCell {}

/// The corridor environment. See the module docs for the rules.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Corridor {
    rng: Pcg32,
    cell: u8,
    steps: u16,
    /// `Some` once the trial has ended.
    outcome: Option<Outcome>,
}

impl Corridor {
    /// Seeds the environment's `Pcg32` with `seed_from_u64(seed)` and starts the first trial as
    /// [`Corridor::reset`]`(None)` does.
    ///
    /// ```
    /// use falcon_tasks::corridor::Corridor;
    /// let a = Corridor::new(3);
    /// let mut b = Corridor::new(99);
    /// b.reset(Some(3));
    /// assert_eq!(a, b);
    /// ```
    pub fn new(seed: u64) -> Self {
        let mut env = Self {
            rng: Pcg32::seed_from_u64(seed),
            cell: 0,
            steps: 0,
            outcome: None,
        };
        env.reset(None);
        env
    }

    /// Starts a new trial on a uniformly drawn non-goal cell and returns its first observation.
    /// `Some(seed)` first reseeds the generator; `None` continues its stream.
    pub fn reset(&mut self, seed: Option<u64>) -> Observation {
        if let Some(seed) = seed {
            self.rng = Pcg32::seed_from_u64(seed);
        }
        let n = u64::from(GOAL);
        // < 9, so the cast keeps the value.
        let cell = ((u64::from(self.rng.next_u32()) * n) >> 32) as u8;
        self.start(cell)
    }

    /// Starts a new trial on `cell` (`0..GOAL`) and returns its first observation; draws no
    /// random number.
    ///
    /// # Errors
    ///
    /// [`NotAStartCell`] for the goal or a cell past it; the environment is unchanged.
    pub fn reset_to(&mut self, cell: u8) -> Result<Observation, NotAStartCell> {
        if cell >= GOAL {
            return Err(NotAStartCell(cell));
        }
        Ok(self.start(cell))
    }

    /// Takes action `a`: [`LEFT`] or [`RIGHT`], one cell, counts the move and classifies the
    /// outcome and the reward.
    ///
    /// # Errors
    ///
    /// [`StepError::EpisodeOver`] once the trial has ended (checked first), and
    /// [`StepError::InvalidAction`] for `a ≥ ACTIONS` and for [`LEFT`] at cell 0. The
    /// environment is unchanged in both cases.
    pub fn step(&mut self, action: usize) -> Result<Step, StepError> {
        if self.outcome.is_some() {
            return Err(StepError::EpisodeOver);
        }
        self.cell = match action {
            LEFT if self.cell > 0 => self.cell - 1,
            RIGHT => (self.cell + 1).min(GOAL),
            _ => return Err(StepError::InvalidAction),
        };
        self.steps = self.steps.saturating_add(1);
        let outcome = if self.cell == GOAL {
            Some(Outcome::Goal)
        } else if self.steps >= MAX_STEPS {
            Some(Outcome::Timeout)
        } else {
            None
        };
        self.outcome = outcome;
        Ok(Step {
            observation: self.observation(),
            reward: if outcome == Some(Outcome::Goal) {
                1.0
            } else {
                0.0
            },
            terminated: outcome == Some(Outcome::Goal),
            truncated: outcome == Some(Outcome::Timeout),
            outcome,
        })
    }

    /// The observation of the current cell.
    pub fn observation(&self) -> Observation {
        Observation {
            state: state_of(self.cell),
            valid: valid_of(self.cell),
        }
    }

    /// The current cell, `0..CELLS`.
    pub fn cell(&self) -> u8 {
        self.cell
    }

    /// Moves made in this trial.
    pub fn steps(&self) -> u16 {
        self.steps
    }

    /// How the trial ended, or `None` while it runs.
    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    /// Whether the trial has ended (further steps return [`StepError::EpisodeOver`]).
    pub fn is_done(&self) -> bool {
        self.outcome.is_some()
    }

    fn start(&mut self, cell: u8) -> Observation {
        self.cell = cell;
        self.steps = 0;
        self.outcome = None;
        self.observation()
    }
}

/// The corridor as an [`Env`]: the observation is the [`Observation`] itself (its state is
/// already FALCON's, so [`Env::encode`] copies it), the reward is the task's (0 or 1, already
/// in `[0, 1]`), and reaching the goal is the success.
impl Env for Corridor {
    type Observation = Observation;
    const STATE_DIM: usize = STATE_DIM;
    const ACTIONS: usize = ACTIONS;

    fn reset(&mut self, seed: Option<u64>) -> Observation {
        Corridor::reset(self, seed)
    }

    fn step(&mut self, action: usize) -> Result<EnvStep<Observation>, StepError> {
        let step = Corridor::step(self, action)?;
        Ok(EnvStep {
            observation: step.observation,
            reward: f64::from(step.reward),
            terminated: step.terminated,
            truncated: step.truncated,
            valid: u32::from(step.observation.valid),
        })
    }

    fn valid(&self) -> u32 {
        u32::from(valid_of(self.cell))
    }

    fn encode(&self, observation: &Observation, state: &mut [f32]) {
        state[..STATE_DIM].copy_from_slice(&observation.state);
    }

    fn is_success(&self) -> bool {
        self.outcome == Some(Outcome::Goal)
    }

    fn falcon_reward(&self, step: &EnvStep<Observation>) -> f32 {
        step.reward as f32
    }
}

/// The valid actions at `cell` as a bit set: only [`RIGHT`] at cell 0, both elsewhere.
pub fn valid_of(cell: u8) -> u8 {
    if cell == 0 {
        1 << RIGHT
    } else {
        (1 << LEFT) | (1 << RIGHT)
    }
}

/// The state vector of `cell`: `(x, 1 − x)` with `x = cell / 9` in `f32`.
pub fn state_of(cell: u8) -> [f32; STATE_DIM] {
    let x = f32::from(cell.min(GOAL)) / f32::from(GOAL);
    [x, 1.0 - x]
}

#[cfg(test)]
mod tests {
    use std::string::ToString;

    use super::*;

    #[test]
    fn starts_are_uniform_over_the_non_goal_cells() {
        let mut env = Corridor::new(1);
        let mut counts = [0u32; CELLS as usize];
        for _ in 0..9000 {
            env.reset(None);
            counts[usize::from(env.cell())] += 1;
            assert_eq!((env.steps(), env.outcome()), (0, None));
        }
        assert_eq!(counts[usize::from(GOAL)], 0);
        for (cell, &n) in counts[..usize::from(GOAL)].iter().enumerate() {
            // 1000 expected; 5 standard deviations are about 150.
            assert!((850..=1150).contains(&n), "cell {cell}: {n}");
        }
    }

    #[test]
    fn the_start_is_the_documented_draw() {
        let mut rng = Pcg32::seed_from_u64(42);
        let env = Corridor::new(42);
        let expected = ((u64::from(rng.next_u32()) * 9) >> 32) as u8;
        assert_eq!(env.cell(), expected);
        let mut again = Corridor::new(5);
        again.reset(Some(42));
        assert_eq!(again, env);
    }

    #[test]
    fn the_state_is_the_complement_coded_position() {
        assert_eq!(state_of(0), [0.0, 1.0]);
        assert_eq!(state_of(GOAL), [1.0, 0.0]);
        for cell in 0..CELLS {
            let [x, c] = state_of(cell);
            assert!((x - f32::from(cell) / 9.0).abs() < 1e-7);
            assert_eq!(c, 1.0 - x);
            assert!((0.0..=1.0).contains(&x) && (0.0..=1.0).contains(&c));
        }
        let mut env = Corridor::new(0);
        let obs = env.reset_to(4).unwrap();
        assert_eq!(obs.state, state_of(4));
        assert_eq!(obs.valid, 0b11);
        assert_eq!(obs.valid_actions().collect::<std::vec::Vec<_>>(), [0, 1]);
        assert!(obs.is_valid(LEFT) && obs.is_valid(RIGHT) && !obs.is_valid(2));
        assert_eq!(env.reset_to(0).unwrap().valid, 0b10);
    }

    #[test]
    fn right_walks_to_the_goal_and_ends_the_trial_with_reward_one() {
        let mut env = Corridor::new(0);
        env.reset_to(6).unwrap();
        for cell in 7..GOAL {
            let s = env.step(RIGHT).unwrap();
            assert_eq!(
                (env.cell(), s.reward, s.terminated, s.truncated),
                (cell, 0.0, false, false)
            );
            assert_eq!(s.outcome, None);
        }
        let s = env.step(RIGHT).unwrap();
        assert_eq!((s.reward, s.terminated, s.truncated), (1.0, true, false));
        assert_eq!(s.outcome, Some(Outcome::Goal));
        assert_eq!(s.observation.state, [1.0, 0.0]);
        assert_eq!(env.steps(), 3);
        assert!(env.is_done());
        assert_eq!(env.step(RIGHT), Err(StepError::EpisodeOver));
        assert_eq!(env.step(LEFT), Err(StepError::EpisodeOver));
    }

    #[test]
    fn left_moves_back_and_is_not_valid_at_cell_0() {
        let mut env = Corridor::new(0);
        env.reset_to(1).unwrap();
        let s = env.step(LEFT).unwrap();
        assert_eq!((env.cell(), s.observation.state), (0, [0.0, 1.0]));
        assert_eq!((s.reward, s.terminated, s.truncated), (0.0, false, false));
        assert_eq!(s.observation.valid, 0b10);
        assert!(!s.observation.is_valid(LEFT) && s.observation.is_valid(RIGHT));
        assert_eq!(
            s.observation.valid_actions().collect::<std::vec::Vec<_>>(),
            [RIGHT]
        );
        let before = env.clone();
        assert_eq!(env.step(LEFT), Err(StepError::InvalidAction));
        assert_eq!(env, before);
        env.step(RIGHT).unwrap();
        assert_eq!((env.cell(), env.steps()), (1, 2));
        for cell in 1..CELLS {
            assert_eq!(valid_of(cell), 0b11);
        }
    }

    #[test]
    fn the_twentieth_move_truncates_unless_it_reaches_the_goal() {
        let mut env = Corridor::new(0);
        env.reset_to(0).unwrap();
        for i in 1..MAX_STEPS {
            let a = if i % 2 == 1 { RIGHT } else { LEFT };
            assert!(env.step(a).unwrap().outcome.is_none());
        }
        assert_eq!(env.cell(), 1);
        let s = env.step(LEFT).unwrap();
        assert_eq!((s.terminated, s.truncated, s.reward), (false, true, 0.0));
        assert_eq!(s.outcome, Some(Outcome::Timeout));
        assert_eq!((env.cell(), s.observation.valid), (0, 0b10));
        assert_eq!(env.step(RIGHT), Err(StepError::EpisodeOver));
        // From cell 1, 11 moves back and forth and 8 to cell 8; the goal on the 20th: a success.
        env.reset_to(1).unwrap();
        for i in 1..MAX_STEPS {
            let a = if i > 11 || i % 2 == 0 { RIGHT } else { LEFT };
            assert!(env.step(a).unwrap().outcome.is_none());
        }
        assert_eq!(env.cell(), 8);
        let s = env.step(RIGHT).unwrap();
        assert_eq!(s.outcome, Some(Outcome::Goal));
        assert!(s.terminated && !s.truncated && s.reward == 1.0);
    }

    /// The environment's own record of the trial: running, then how it ended.
    #[test]
    fn the_environment_records_how_the_trial_ended() {
        let mut env = Corridor::new(0);
        env.reset_to(8).unwrap();
        assert_eq!((env.outcome(), env.is_done()), (None, false));
        env.step(RIGHT).unwrap();
        assert_eq!((env.outcome(), env.is_done()), (Some(Outcome::Goal), true));
        env.reset_to(0).unwrap();
        assert_eq!((env.outcome(), env.is_done()), (None, false));
        for i in 0..MAX_STEPS {
            env.step(if i % 2 == 0 { RIGHT } else { LEFT }).unwrap();
        }
        assert_eq!(
            (env.outcome(), env.is_done()),
            (Some(Outcome::Timeout), true)
        );
    }

    /// An action index past the actions is never valid, whatever bits a caller's observation
    /// holds; the errors say what was refused.
    #[test]
    fn validity_and_messages() {
        let obs = Observation {
            state: [0.5, 0.5],
            valid: 0xFF,
        };
        assert!(obs.is_valid(RIGHT) && !obs.is_valid(ACTIONS) && !obs.is_valid(7));
        assert_eq!(
            NotAStartCell(9).to_string(),
            "cell 9 is not a start cell (0..=8)"
        );
    }

    #[test]
    fn refused_calls_change_nothing() {
        let mut env = Corridor::new(9);
        let before = env.clone();
        assert_eq!(env.step(2), Err(StepError::InvalidAction));
        assert_eq!(env.step(usize::MAX), Err(StepError::InvalidAction));
        assert_eq!(env.reset_to(GOAL), Err(NotAStartCell(GOAL)));
        assert_eq!(env.reset_to(200), Err(NotAStartCell(200)));
        assert_eq!(env, before);
        // reset_to draws nothing: the next random start is the one the stream gives anyway.
        let mut other = before.clone();
        env.reset_to(3).unwrap();
        assert_eq!(env.reset(None), other.reset(None));
        assert_eq!(env, other);
    }
}
