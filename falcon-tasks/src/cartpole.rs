//! Gymnasium's `CartPole-v1` (Gymnasium 1.4.0, `classic_control/cartpole.py`, the default
//! reward, `sutton_barto_reward=False`): Barto, Sutton & Anderson's pole balancing, `no_std`,
//! allocation-free and panic-free.
//!
//! # Dynamics
//!
//! The state is `(x, ẋ, θ, θ̇)`: the cart's position and velocity, the pole's angle (0 upright)
//! and angular velocity. Action [`LEFT`] = 0 pushes the cart with the force `−F`, [`RIGHT`] = 1
//! with `+F`, `F` = [`FORCE_MAG`] = 10. With gravity `g` = [`GRAVITY`] = 9.8, the cart's mass
//! [`MASS_CART`] = 1, the pole's [`MASS_POLE`] = 0.1, their sum [`TOTAL_MASS`] (`0.1 + 1.0`), the
//! pole's half length `l` = [`LENGTH`] = 0.5 and [`POLE_MASS_LENGTH`] = `0.1 · 0.5`, one step is
//! Gymnasium's Euler step of `τ` = [`TAU`] = 0.02 s:
//!
//! ```text
//! temp   = (force + POLE_MASS_LENGTH · θ̇² · sin θ) / TOTAL_MASS
//! θ̈      = (g · sin θ − cos θ · temp) / (l · (4/3 − MASS_POLE · cos² θ / TOTAL_MASS))
//! ẍ      = temp − POLE_MASS_LENGTH · θ̈ · cos θ / TOTAL_MASS
//! x  ← x + τ · ẋ,   ẋ ← ẋ + τ · ẍ,   θ ← θ + τ · θ̇,   θ̇ ← θ̇ + τ · θ̈
//! ```
//!
//! in `f64`, every operation in the order of Gymnasium's Python (so the results agree to the
//! last bit wherever `libm`'s `sin` and `cos` agree with numpy's; the conformance fixtures,
//! `tests/gymnasium.rs`, allow 10⁻⁹).
//!
//! # Limits, reward, end
//!
//! The step is **terminated** when the new state has `x < −2.4` or `x > 2.4`
//! ([`X_THRESHOLD`]) or `θ < −θ_max` or `θ > θ_max`, `θ_max` = [`THETA_THRESHOLD`] =
//! `12 · 2 · π / 360` ≈ 0.2094 (12°): the pole fell, a **failure**. Every step's reward is
//! Gymnasium's 1, the terminating one's included. The episode is **truncated** by Gymnasium's
//! `TimeLimit` at [`MAX_STEPS`] = 500 steps: the step that makes it 500 is `truncated = true`,
//! `terminated = false`, and that is the task's **success** ([`Env::is_success`]): the pole was
//! balanced for the whole episode.
//!
//! Where Gymnasium differs: a step after the end returns reward 0 with a warning there
//! (`steps_beyond_terminated`); here it is refused with [`StepError::EpisodeOver`]. A pole that
//! falls on step 500 gives `terminated = true, truncated = true` there (the wrapper sets
//! `truncated` regardless); here `terminated` alone (this crate's steps never set both), a
//! failure.
//!
//! # Start
//!
//! [`Env::reset`] draws the four state values in order `x, ẋ, θ, θ̇`, each uniformly in
//! `[−0.05, 0.05)` ([`START_LOW`], [`START_HIGH`]), as Gymnasium's
//! `np_random.uniform(-0.05, 0.05, size=(4,))`, with the environment's own `Pcg32`:
//! `low + (high − low) · u`, `u = (next_u64() >> 11) · 2⁻⁵³`, numpy's formula, one `next_u64`
//! per value (numpy's generator is not reproduced: the same distribution, not the same numbers).
//! `Some(seed)` first reseeds with `Pcg32::seed_from_u64(seed)`. [`CartPole::reset_to`] starts
//! on a given state instead (any values, for tests and evaluation, as setting Gymnasium's
//! `env.unwrapped.state`) and draws nothing.
//!
//! # Observation and FALCON's state
//!
//! The observation is the state `[f64; 4]`. Gymnasium returns it rounded to `float32` and
//! steps on from its `float64` state; here the observation is that `f64` state, unrounded.
//! [`Env::encode`] is [`ENCODING`]: each value clipped into its
//! bounds, scaled to `[0, 1]` and complement coded into [`STATE_DIM`] = 8 values. The bounds are
//! the termination thresholds for `x` (±2.4) and `θ` (±0.2094), which every state before the end
//! lies within. Gymnasium's bounds of the velocities are infinite; here `ẋ ∈ ±3` and
//! `θ̇ ∈ ±3.5`: over 3,000 episodes of a uniformly random policy the largest `|ẋ|` was 2.84 and
//! the largest `|θ̇|` 3.34 (their terminating steps included), and a balancing policy stays well
//! inside, so clipping is rare and the range is not wasted.
//!
//! # Reward for FALCON
//!
//! [`Env::falcon_reward`] is 0 on the terminating step and [`FALCON_STEP_REWARD`] = 0.1 on every
//! other step (the truncating one included). Gymnasium's constant 1 would teach nothing to a
//! bounded TD learner (`Q ∈ [0, 1]`, `γ` = 0.9, terminal value 0 after a failure): the target of
//! the failing step would be `1 + γ · 0 = 1`, the most there is, the same as everywhere else. With
//! 0 there the failing step's target is 0, and a state from which the pole never falls is worth
//! `r / (1 − γ)` = `0.1 / 0.1` = 1, the top of the range: values fall with the nearness of a
//! fall.
//!
//! ```
//! use falcon_tasks::cartpole::{CartPole, RIGHT};
//! use falcon_tasks::env::Env;
//!
//! let mut env = CartPole::new(1);
//! env.reset_to([0.0; 4]);
//! let step = env.step(RIGHT).unwrap();
//! // Gymnasium's numbers: ẋ = 0.02 · 9.756…, θ̇ = 0.02 · −14.634…
//! assert_eq!(step.observation, [0.0, 0.1951219512195122, 0.0, -0.2926829268292683]);
//! assert_eq!((step.reward, step.terminated, step.truncated), (1.0, false, false));
//! ```

use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::draw::uniform;
use crate::env::{BoxEncoding, Env, Step, StepError};

/// Gravity (m/s²).
pub const GRAVITY: f64 = 9.8;

/// The cart's mass.
pub const MASS_CART: f64 = 1.0;

/// The pole's mass.
pub const MASS_POLE: f64 = 0.1;

/// `MASS_POLE + MASS_CART`, as Gymnasium adds them.
pub const TOTAL_MASS: f64 = MASS_POLE + MASS_CART;

/// Half the pole's length.
pub const LENGTH: f64 = 0.5;

/// `MASS_POLE · LENGTH`.
pub const POLE_MASS_LENGTH: f64 = MASS_POLE * LENGTH;

/// The magnitude of the push.
pub const FORCE_MAG: f64 = 10.0;

/// Seconds per step.
pub const TAU: f64 = 0.02;

/// The pole falls beyond ±12°: `12 · 2 · π / 360` radians, as Gymnasium computes it.
pub const THETA_THRESHOLD: f64 = 12.0 * 2.0 * core::f64::consts::PI / 360.0;

/// The cart leaves the track beyond ±2.4.
pub const X_THRESHOLD: f64 = 2.4;

/// The step limit (Gymnasium's `max_episode_steps` for `CartPole-v1`).
pub const MAX_STEPS: u32 = 500;

/// The lower bound of each start value.
pub const START_LOW: f64 = -0.05;

/// The upper bound of each start value.
pub const START_HIGH: f64 = 0.05;

/// Length of FALCON's state: four values complement coded.
pub const STATE_DIM: usize = 8;

/// Number of actions.
pub const ACTIONS: usize = 2;

/// Push the cart left.
pub const LEFT: usize = 0;

/// Push the cart right.
pub const RIGHT: usize = 1;

/// The FALCON reward of a step that does not terminate (module docs).
pub const FALCON_STEP_REWARD: f32 = 0.1;

/// FALCON's encoding of the state: bounds `x` ±2.4, `ẋ` ±3, `θ` ±[`THETA_THRESHOLD`], `θ̇` ±3.5
/// (module docs).
pub const ENCODING: BoxEncoding<4> = BoxEncoding {
    low: [-X_THRESHOLD, -3.0, -THETA_THRESHOLD, -3.5],
    high: [X_THRESHOLD, 3.0, THETA_THRESHOLD, 3.5],
};

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum End {
    /// Terminated: the pole fell or the cart left the track.
    Fell,
    /// Truncated at [`MAX_STEPS`]: the success.
    Balanced,
}

/// The cart-pole environment (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct CartPole {
    rng: Pcg32,
    state: [f64; 4],
    steps: u32,
    end: Option<End>,
}

impl CartPole {
    /// Seeds the environment's `Pcg32` with `seed_from_u64(seed)` and starts an episode as
    /// [`Env::reset`]`(None)` does.
    pub fn new(seed: u64) -> Self {
        let mut env = Self {
            rng: Pcg32::seed_from_u64(seed),
            state: [0.0; 4],
            steps: 0,
            end: None,
        };
        env.reset(None);
        env
    }

    /// Starts an episode on `state` (`x, ẋ, θ, θ̇`; any values, as setting Gymnasium's
    /// `env.unwrapped.state`), for tests and evaluation; draws nothing. Returns the observation.
    pub fn reset_to(&mut self, state: [f64; 4]) -> [f64; 4] {
        self.state = state;
        self.steps = 0;
        self.end = None;
        state
    }

    /// The state `x, ẋ, θ, θ̇`.
    pub fn state(&self) -> [f64; 4] {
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

/// One Euler step of Gymnasium's dynamics from `state` with the push `force`.
fn euler_step(state: [f64; 4], force: f64) -> [f64; 4] {
    let [x, x_dot, theta, theta_dot] = state;
    let costheta = libm::cos(theta);
    let sintheta = libm::sin(theta);
    let temp = (force + POLE_MASS_LENGTH * (theta_dot * theta_dot) * sintheta) / TOTAL_MASS;
    let thetaacc = (GRAVITY * sintheta - costheta * temp)
        / (LENGTH * (4.0 / 3.0 - MASS_POLE * (costheta * costheta) / TOTAL_MASS));
    let xacc = temp - POLE_MASS_LENGTH * thetaacc * costheta / TOTAL_MASS;
    [
        x + TAU * x_dot,
        x_dot + TAU * xacc,
        theta + TAU * theta_dot,
        theta_dot + TAU * thetaacc,
    ]
}

/// CartPole as an [`Env`] (module docs).
impl Env for CartPole {
    type Observation = [f64; 4];
    const STATE_DIM: usize = STATE_DIM;
    const ACTIONS: usize = ACTIONS;

    fn reset(&mut self, seed: Option<u64>) -> [f64; 4] {
        if let Some(seed) = seed {
            self.rng = Pcg32::seed_from_u64(seed);
        }
        let rng = &mut self.rng;
        let state = [(); 4].map(|()| uniform(rng, START_LOW, START_HIGH));
        self.reset_to(state)
    }

    fn step(&mut self, action: usize) -> Result<Step<[f64; 4]>, StepError> {
        if self.end.is_some() {
            return Err(StepError::EpisodeOver);
        }
        let force = match action {
            RIGHT => FORCE_MAG,
            LEFT => -FORCE_MAG,
            _ => return Err(StepError::InvalidAction),
        };
        let state = euler_step(self.state, force);
        let [x, _, theta, _] = state;
        // Gymnasium's four comparisons, not `!range.contains(..)`: a NaN value does not
        // terminate there.
        #[allow(clippy::manual_range_contains)]
        let terminated = x < -X_THRESHOLD
            || x > X_THRESHOLD
            || theta < -THETA_THRESHOLD
            || theta > THETA_THRESHOLD;
        self.state = state;
        self.steps = self.steps.saturating_add(1);
        let truncated = !terminated && self.steps >= MAX_STEPS;
        self.end = match (terminated, truncated) {
            (true, _) => Some(End::Fell),
            (false, true) => Some(End::Balanced),
            (false, false) => None,
        };
        Ok(Step {
            observation: state,
            reward: 1.0,
            terminated,
            truncated,
            valid: 0b11,
        })
    }

    fn valid(&self) -> u32 {
        0b11
    }

    fn encode(&self, observation: &[f64; 4], state: &mut [f32]) {
        ENCODING.encode(observation, state);
    }

    /// Whether the episode was truncated at [`MAX_STEPS`]: the pole stayed up.
    fn is_success(&self) -> bool {
        self.end == Some(End::Balanced)
    }

    /// 0 on the terminating step, [`FALCON_STEP_REWARD`] otherwise.
    fn falcon_reward(&self, step: &Step<[f64; 4]>) -> f32 {
        if step.terminated {
            0.0
        } else {
            FALCON_STEP_REWARD
        }
    }
}

#[cfg(test)]
mod tests;
