//! Gymnasium's `FrozenLake-v1` (the 4 × 4 map) and `FrozenLake8x8-v1` (the 8 × 8 map), slippery
//! as registered (Gymnasium 1.4.0, `toy_text/frozen_lake.py`, `is_slippery=True`,
//! `success_rate=1/3`, `reward_schedule=(1, 0, 0)`): `no_std`, allocation-free and panic-free.
//!
//! # The task
//!
//! A square lake of `side × side` tiles, state `s = row · side + col`, row 0 at the top: `S` the
//! start (state 0), `F` frozen, `H` a hole, `G` the goal (the last state). The two maps are
//! Gymnasium's `MAPS` ([`MAP_4X4`], [`MAP_8X8`]):
//!
//! ```text
//! SFFF      SFFFFFFF
//! FHFH      FFFFFFFF
//! FFFH      FFFHFFFF
//! HFFG      FFFFFHFF
//!           FFFHFFFF
//!           FHHFFFHF
//!           FHFFHFHF
//!           FFFHFFFG
//! ```
//!
//! Four actions, Gymnasium's numbers: [`LEFT`] = 0, [`DOWN`] = 1, [`RIGHT`] = 2, [`UP`] = 3. The
//! ice is **slippery**: the agent moves in the chosen direction `a` or in either perpendicular
//! one. Gymnasium's `P[s][a]` ([`FrozenLake::transitions`]) lists, for a start or frozen tile,
//! three outcomes in the order of the directions `(a − 1) mod 4`, `a`, `(a + 1) mod 4`, with
//! probabilities [`FAIL_RATE`], [`SUCCESS_RATE`], [`FAIL_RATE`]: `1/3` and
//! `(1 − 1/3) / 2` (= 0.33333333333333337 in `f64`, one unit in the last place above `1/3`),
//! exactly as Gymnasium computes them. A move off the lake leaves the agent where it is, and an
//! outcome is listed as it is even when two directions end on the same tile (they are not
//! merged). Each outcome's reward is 1 onto `G` and 0 otherwise; it is terminated onto `G` or an
//! `H`. For `G` and the holes the table lists one outcome, `(1, s, 0, terminated)`: a step from
//! there (only after [`FrozenLake::reset_to`] put the agent there) stays, terminated.
//!
//! The step takes one outcome by the rules of [`crate::tabular`]: one draw `below(3)` of the
//! environment's own `Pcg32` picks among the three in Gymnasium's order, so each has
//! probability 1/3 (Gymnasium's, to within 10⁻⁹; its `categorical_sample` on numpy's generator
//! is not reproduced). The start draws nothing: Gymnasium's start distribution is all on `S`.
//!
//! # Step limit and success
//!
//! Gymnasium's `TimeLimit`: 100 steps on the 4 × 4 map, 200 on the 8 × 8 ([`LakeMap::step_limit`]);
//! the step that reaches it is truncated unless it terminated. The **success** is reaching `G`
//! (reward 1); a hole is a failure. The best success rate within the limit is
//! [`FrozenLake::optimum`], by backward induction over the steps ([`crate::optimal`]): 0.74419
//! on the 4 × 4 map and 0.91322 on the 8 × 8 (Gymnasium's registration comments say
//! "optimum = 0.74" and "0.91"). Without a limit it would be 14/17 = 0.82353 and 1: the
//! cautious policies that are safest take long, and the limit cuts some of them off.
//!
//! # Observation and FALCON's state
//!
//! The observation is the state index (`usize`, Gymnasium's `int`); [`Env::encode`] writes it
//! one-hot into `S` values (16 or 64, [`crate::env::one_hot`]).
//!
//! # Reward for FALCON
//!
//! Gymnasium's reward is already in `[0, 1]`, so [`Env::falcon_reward`] is the reward itself: 1
//! onto the goal, 0 elsewhere. The goal's step ends with `Next::Success` (terminal value 1), a
//! hole's with `Next::Failure` (0): a hole is worse than any frozen tile, and the discount makes
//! the shorter of two equally safe paths better.
//!
//! # Types
//!
//! [`FrozenLake<S>`](FrozenLake) is one body for any map of `S` tiles; [`FrozenLake4`] and
//! [`FrozenLake8`] name the two, and [`FrozenLake::new_4x4`] and [`FrozenLake::new_8x8`] build
//! them.
//!
//! ```
//! use falcon_tasks::env::Env;
//! use falcon_tasks::frozen_lake::{DOWN, FrozenLake, RIGHT};
//!
//! let mut lake = FrozenLake::new_4x4(3);
//! let mut steps = 0;
//! loop {
//!     let step = lake.step(if steps % 2 == 0 { DOWN } else { RIGHT }).unwrap();
//!     steps += 1;
//!     if step.terminated || step.truncated {
//!         break;
//!     }
//! }
//! assert!(lake.is_done() && steps <= 100);
//! ```

use crate::env::{Env, Step, StepError, one_hot};
use crate::optimal::{self, Model, Optimum, Outcome, Outcomes};
use crate::tabular::{FOUR_ACTIONS, NotAState, Walk};

/// Number of actions.
pub const ACTIONS: usize = 4;

/// Move one column left.
pub const LEFT: usize = 0;

/// Move one row down.
pub const DOWN: usize = 1;

/// Move one column right.
pub const RIGHT: usize = 2;

/// Move one row up.
pub const UP: usize = 3;

/// The probability of moving in the chosen direction: Gymnasium's `success_rate`, `1/3`.
pub const SUCCESS_RATE: f64 = 1.0 / 3.0;

/// The probability of each perpendicular slip, `(1 − SUCCESS_RATE) / 2` as Gymnasium computes
/// it.
pub const FAIL_RATE: f64 = (1.0 - SUCCESS_RATE) / 2.0;

/// A map of `S` tiles (`S` a square) and its step limit: one of Gymnasium's two registrations.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LakeMap<const S: usize> {
    /// The tiles row by row: `b'S'`, `b'F'`, `b'H'`, `b'G'`.
    tiles: [u8; S],
    step_limit: u32,
}

/// Gymnasium's `"4x4"` map with `FrozenLake-v1`'s limit of 100 steps.
pub const MAP_4X4: LakeMap<16> = LakeMap {
    tiles: *b"SFFF\
              FHFH\
              FFFH\
              HFFG",
    step_limit: 100,
};

/// Gymnasium's `"8x8"` map with `FrozenLake8x8-v1`'s limit of 200 steps.
pub const MAP_8X8: LakeMap<64> = LakeMap {
    tiles: *b"SFFFFFFF\
              FFFFFFFF\
              FFFHFFFF\
              FFFFFHFF\
              FFFHFFFF\
              FHHFFFHF\
              FHFFHFHF\
              FFFHFFFG",
    step_limit: 200,
};

impl<const S: usize> LakeMap<S> {
    /// The side of the square.
    pub const fn side(&self) -> usize {
        S.isqrt()
    }

    /// The tile of `state` (`b'S'`, `b'F'`, `b'H'` or `b'G'`), `None` outside the map.
    pub fn tile(&self, state: usize) -> Option<u8> {
        self.tiles.get(state).copied()
    }

    /// The episode's step limit (Gymnasium's `max_episode_steps`).
    pub const fn step_limit(&self) -> u32 {
        self.step_limit
    }

    /// The start state, the `S` tile.
    fn start(&self) -> usize {
        self.tiles.iter().position(|&t| t == b'S').unwrap_or(0)
    }

    /// The tile one move in `direction` from `state`, staying on the lake.
    fn moved(&self, state: usize, direction: usize) -> usize {
        let side = self.side();
        let (row, col) = (state / side, state % side);
        let (row, col) = match direction {
            LEFT => (row, col.saturating_sub(1)),
            DOWN => ((row + 1).min(side - 1), col),
            RIGHT => (row, (col + 1).min(side - 1)),
            _ => (row.saturating_sub(1), col),
        };
        row * side + col
    }

    /// Gymnasium's `P[state][action]` (module docs).
    fn transitions(&self, state: usize, action: usize) -> Outcomes {
        let Some(tile) = self.tile(state) else {
            return Outcomes::NONE;
        };
        if action >= ACTIONS {
            return Outcomes::NONE;
        }
        if matches!(tile, b'G' | b'H') {
            return Outcomes::new([Outcome {
                probability: 1.0,
                next: state,
                reward: 0.0,
                terminated: true,
            }]);
        }
        let outcome = |direction: usize| {
            let next = self.moved(state, direction);
            let tile = self.tile(next);
            Outcome {
                probability: if direction == action {
                    SUCCESS_RATE
                } else {
                    FAIL_RATE
                },
                next,
                reward: if tile == Some(b'G') { 1.0 } else { 0.0 },
                terminated: matches!(tile, Some(b'G' | b'H')),
            }
        };
        Outcomes::new([
            outcome((action + 3) % 4),
            outcome(action),
            outcome((action + 1) % 4),
        ])
    }

    /// Whether `state` is the goal.
    fn is_goal(&self, state: usize) -> bool {
        self.tile(state) == Some(b'G')
    }
}

/// The frozen lake on a map of `S` tiles (module docs).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FrozenLake<const S: usize> {
    map: LakeMap<S>,
    walk: Walk,
}

/// `FrozenLake-v1`: the 4 × 4 map.
pub type FrozenLake4 = FrozenLake<16>;

/// `FrozenLake8x8-v1`: the 8 × 8 map.
pub type FrozenLake8 = FrozenLake<64>;

impl FrozenLake<16> {
    /// `FrozenLake-v1`, the slip generator seeded with `Pcg32::seed_from_u64(seed)`.
    pub fn new_4x4(seed: u64) -> Self {
        Self::new(MAP_4X4, seed)
    }
}

impl FrozenLake<64> {
    /// `FrozenLake8x8-v1`, the slip generator seeded with `Pcg32::seed_from_u64(seed)`.
    pub fn new_8x8(seed: u64) -> Self {
        Self::new(MAP_8X8, seed)
    }
}

impl<const S: usize> FrozenLake<S> {
    /// The lake on `map`, the slip generator seeded with `Pcg32::seed_from_u64(seed)`, an
    /// episode started on the start tile.
    pub fn new(map: LakeMap<S>, seed: u64) -> Self {
        Self {
            map,
            walk: Walk::new(seed, map.start(), Some(map.step_limit)),
        }
    }

    /// The map.
    pub fn map(&self) -> &LakeMap<S> {
        &self.map
    }

    /// Gymnasium's `P[state][action]`: the three slips of a start or frozen tile in Gymnasium's
    /// order, the one `(1, state, 0, terminated)` of a hole or the goal, [`Outcomes::NONE`]
    /// outside the map or for `action ≥ 4`.
    ///
    /// ```
    /// use falcon_tasks::frozen_lake::{FrozenLake, LEFT};
    ///
    /// let lake = FrozenLake::new_4x4(0);
    /// // Left from the corner: up (stays), left (stays), down (to 4).
    /// let nexts: Vec<usize> = lake.transitions(0, LEFT).as_slice().iter().map(|o| o.next).collect();
    /// assert_eq!(nexts, [0, 0, 4]);
    /// ```
    pub fn transitions(&self, state: usize, action: usize) -> Outcomes {
        self.map.transitions(state, action)
    }

    /// Starts an episode on `state` (any tile, as setting Gymnasium's `env.unwrapped.s`), for
    /// tests and evaluation; draws nothing.
    ///
    /// # Errors
    ///
    /// [`NotAState`] for `state ≥ S`; the environment is unchanged.
    pub fn reset_to(&mut self, state: usize) -> Result<usize, NotAState> {
        if state >= S {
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

    /// The optimal success probability from the start within the map's step limit, by
    /// backward induction ([`optimal::optimum`]); the expected return is the same number (the
    /// reward is 1 at the goal only).
    pub fn optimum(&self) -> Optimum {
        optimal::optimum(self, Some(self.map.step_limit))
    }
}

impl<const S: usize> Model<S, ACTIONS> for FrozenLake<S> {
    fn start(&self) -> usize {
        self.map.start()
    }

    fn transitions(&self, state: usize, action: usize) -> Outcomes {
        self.map.transitions(state, action)
    }

    fn is_goal(&self, state: usize) -> bool {
        self.map.is_goal(state)
    }
}

/// The lake as an [`Env`]: the observation is the state index, encoded one-hot; the success is
/// reaching the goal; the FALCON reward is the reward.
impl<const S: usize> Env for FrozenLake<S> {
    type Observation = usize;
    const STATE_DIM: usize = S;
    const ACTIONS: usize = ACTIONS;

    fn reset(&mut self, seed: Option<u64>) -> usize {
        self.walk.reset(seed, self.map.start())
    }

    fn step(&mut self, action: usize) -> Result<Step<usize>, StepError> {
        let map = &self.map;
        self.walk.step(
            action,
            |state, action| map.transitions(state, action),
            |state| map.is_goal(state),
        )
    }

    fn valid(&self) -> u32 {
        FOUR_ACTIONS
    }

    fn encode(&self, observation: &usize, state: &mut [f32]) {
        one_hot(*observation, S, state);
    }

    fn is_success(&self) -> bool {
        self.walk.is_success()
    }

    fn falcon_reward(&self, step: &Step<usize>) -> f32 {
        step.reward as f32
    }
}

#[cfg(test)]
mod tests;
