//! Gymnasium's `MountainCar-v0` (Gymnasium 1.4.0, `classic_control/mountain_car.py`, the
//! default `goal_velocity=0`): Moore's car in a valley, too weak to drive up the right hill
//! without first swinging back up the left one; `no_std`, allocation-free and panic-free.
//!
//! # Dynamics
//!
//! The state is the car's position and velocity. Action 0 ([`LEFT`]) accelerates left, 1
//! ([`COAST`]) not at all, 2 ([`RIGHT`]) right. One step, Gymnasium's, in `f64` and in its order
//! of operations:
//!
//! ```text
//! velocity ← velocity + ((action − 1) · FORCE + cos(3 · position) · (−GRAVITY))
//! velocity ← clip(velocity, −MAX_SPEED, MAX_SPEED)
//! position ← clip(position + velocity, MIN_POSITION, MAX_POSITION)
//! if position = MIN_POSITION and velocity < 0: velocity ← 0
//! ```
//!
//! with [`FORCE`] = 0.001, [`GRAVITY`] = 0.0025, [`MAX_SPEED`] = 0.07, [`MIN_POSITION`] = −1.2
//! and [`MAX_POSITION`] = 0.6: the left wall stops the car (an inelastic collision); the right
//! end is past the goal. The cosine is `libm`'s (Gymnasium's is C's `math.cos`; the conformance
//! fixtures, `tests/gymnasium.rs`, allow 10⁻⁹).
//!
//! # Reward and end
//!
//! Every step's reward is −1. The step is **terminated** when
//! `position ≥ GOAL_POSITION and velocity ≥ GOAL_VELOCITY` ([`GOAL_POSITION`] = 0.5,
//! [`GOAL_VELOCITY`] = 0): the car reached the flag, the **success**. Gymnasium's `TimeLimit`
//! truncates the episode at [`MAX_STEPS`] = 200 steps: the step that makes it 200 is
//! `truncated = true`, `terminated = false`, unless it reached the goal (then `terminated`
//! alone; Gymnasium would set both).
//!
//! # Start
//!
//! [`Env::reset`] draws the position uniformly in `[−0.6, −0.4)` ([`START_LOW`], [`START_HIGH`])
//! and sets the velocity to 0, as Gymnasium's `np_random.uniform(low=-0.6, high=-0.4)`, with the
//! environment's own `Pcg32`: `low + (high − low) · u`, `u = (next_u64() >> 11) · 2⁻⁵³`, numpy's
//! formula, one `next_u64` (numpy's generator is not reproduced: the same distribution, not the
//! same numbers). `Some(seed)` first reseeds with `Pcg32::seed_from_u64(seed)`.
//! [`MountainCar::reset_to`] starts on a given state instead (any values, for tests and
//! evaluation, as setting Gymnasium's `env.unwrapped.state`) and draws nothing.
//!
//! # Observation and FALCON's state
//!
//! The observation is `[position, velocity]` in `f64`; Gymnasium returns it as `float32` and
//! keeps the `f64` state inside, which is what is returned here. [`Env::encode`] is
//! [`ENCODING`], the observation space's bounds (`[−1.2, 0.6]` and `[−0.07, 0.07]`, which the
//! dynamics keep every state within): scaled to `[0, 1]` and complement coded into
//! [`STATE_DIM`] = 4 values.
//!
//! # Reward for FALCON
//!
//! [`Env::falcon_reward`] is 0 on every step: the goal's terminal value (1, `Next::Success`)
//! carries it, and the discount makes the value of a state `γ^k` for a goal `k` steps ahead.
//! Gymnasium's return is `−steps`; both rank policies by the steps to the goal, so a FALCON
//! learner's best policy is Gymnasium's. (A per-step reward `r > 0` would add
//! `r (1 − γ^k) / (1 − γ)` to the value of a goal `k` steps ahead, which grows with `k` and
//! blunts the difference.)
//!
//! ```
//! use falcon_tasks::env::Env;
//! use falcon_tasks::mountain_car::{LEFT, MountainCar};
//!
//! let mut env = MountainCar::new(0);
//! env.reset_to([-1.19, -0.02]);
//! let step = env.step(LEFT).unwrap();
//! assert_eq!(step.observation, [-1.2, 0.0]); // the wall stops the car
//! ```

use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::draw::uniform;
use crate::env::{BoxEncoding, Env, Step, StepError};

/// The left end of the track.
pub const MIN_POSITION: f64 = -1.2;

/// The right end of the track.
pub const MAX_POSITION: f64 = 0.6;

/// The largest speed.
pub const MAX_SPEED: f64 = 0.07;

/// The flag's position.
pub const GOAL_POSITION: f64 = 0.5;

/// The least velocity at the flag that ends the episode.
pub const GOAL_VELOCITY: f64 = 0.0;

/// The engine's acceleration.
pub const FORCE: f64 = 0.001;

/// The factor of the slope's pull, `cos(3 · position)`.
pub const GRAVITY: f64 = 0.0025;

/// The step limit (Gymnasium's `max_episode_steps` for `MountainCar-v0`).
pub const MAX_STEPS: u32 = 200;

/// The lower bound of the start position.
pub const START_LOW: f64 = -0.6;

/// The upper bound of the start position.
pub const START_HIGH: f64 = -0.4;

/// Length of FALCON's state: two values complement coded.
pub const STATE_DIM: usize = 4;

/// Number of actions.
pub const ACTIONS: usize = 3;

/// Accelerate left.
pub const LEFT: usize = 0;

/// Do not accelerate.
pub const COAST: usize = 1;

/// Accelerate right.
pub const RIGHT: usize = 2;

/// FALCON's encoding: the observation space's bounds.
pub const ENCODING: BoxEncoding<2> = BoxEncoding {
    low: [MIN_POSITION, -MAX_SPEED],
    high: [MAX_POSITION, MAX_SPEED],
};

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum End {
    /// Terminated at the flag: the success.
    Goal,
    /// Truncated at [`MAX_STEPS`].
    Timeout,
}

/// The mountain-car environment (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct MountainCar {
    rng: Pcg32,
    state: [f64; 2],
    steps: u32,
    end: Option<End>,
}

impl MountainCar {
    /// Seeds the environment's `Pcg32` with `seed_from_u64(seed)` and starts an episode as
    /// [`Env::reset`]`(None)` does.
    pub fn new(seed: u64) -> Self {
        let mut env = Self {
            rng: Pcg32::seed_from_u64(seed),
            state: [0.0; 2],
            steps: 0,
            end: None,
        };
        env.reset(None);
        env
    }

    /// Starts an episode on `state` (`[position, velocity]`; any values, as setting
    /// Gymnasium's `env.unwrapped.state`), for tests and evaluation; draws nothing. Returns the
    /// observation.
    pub fn reset_to(&mut self, state: [f64; 2]) -> [f64; 2] {
        self.state = state;
        self.steps = 0;
        self.end = None;
        state
    }

    /// The state `[position, velocity]`.
    pub fn state(&self) -> [f64; 2] {
        self.state
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.end.is_some()
    }
}

/// MountainCar as an [`Env`] (module docs).
impl Env for MountainCar {
    type Observation = [f64; 2];
    const STATE_DIM: usize = STATE_DIM;
    const ACTIONS: usize = ACTIONS;

    fn reset(&mut self, seed: Option<u64>) -> [f64; 2] {
        if let Some(seed) = seed {
            self.rng = Pcg32::seed_from_u64(seed);
        }
        let position = uniform(&mut self.rng, START_LOW, START_HIGH);
        self.reset_to([position, 0.0])
    }

    fn step(&mut self, action: usize) -> Result<Step<[f64; 2]>, StepError> {
        if self.end.is_some() {
            return Err(StepError::EpisodeOver);
        }
        // `(action − 1) · FORCE`, the product Python forms from the integer.
        let push = match action {
            LEFT => -FORCE,
            COAST => 0.0,
            RIGHT => FORCE,
            _ => return Err(StepError::InvalidAction),
        };
        let [position, velocity] = self.state;
        let velocity = velocity + (push + libm::cos(3.0 * position) * (-GRAVITY));
        let velocity = velocity.clamp(-MAX_SPEED, MAX_SPEED);
        let position = (position + velocity).clamp(MIN_POSITION, MAX_POSITION);
        let velocity = if position == MIN_POSITION && velocity < 0.0 {
            0.0
        } else {
            velocity
        };
        let terminated = position >= GOAL_POSITION && velocity >= GOAL_VELOCITY;
        self.state = [position, velocity];
        self.steps = self.steps.saturating_add(1);
        let truncated = !terminated && self.steps >= MAX_STEPS;
        self.end = match (terminated, truncated) {
            (true, _) => Some(End::Goal),
            (false, true) => Some(End::Timeout),
            (false, false) => None,
        };
        Ok(Step {
            observation: self.state,
            reward: -1.0,
            terminated,
            truncated,
            valid: 0b111,
        })
    }

    fn valid(&self) -> u32 {
        0b111
    }

    fn encode(&self, observation: &[f64; 2], state: &mut [f32]) {
        ENCODING.encode(observation, state);
    }

    /// Whether the car reached the flag.
    fn is_success(&self) -> bool {
        self.end == Some(End::Goal)
    }

    /// 0: the goal's terminal value carries the task (module docs).
    fn falcon_reward(&self, _step: &Step<[f64; 2]>) -> f32 {
        0.0
    }
}

#[cfg(test)]
mod tests;
