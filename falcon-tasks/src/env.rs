//! The environment interface every task implements, its observation encoders, and a checker a
//! user can run on an environment of their own.
//!
//! # The contract
//!
//! [`Env`] has the shape of a Gymnasium environment with a `Discrete` action space:
//!
//! - [`Env::reset`]`(seed)` starts an episode and returns its first observation. `Some(seed)`
//!   reseeds the environment's own random stream first; `None` continues it. The same seed
//!   gives the same episode for the same actions, bit for bit.
//! - [`Env::step`]`(action)` returns a [`Step`]: the next observation, the reward, the
//!   `terminated` and `truncated` flags (never both), and the actions valid next. A refused
//!   step ([`StepError`]) changes nothing: an action index `≥ ACTIONS` or one the state does not
//!   allow is [`StepError::InvalidAction`]; any step after the episode ended is
//!   [`StepError::EpisodeOver`], checked first.
//! - [`Env::valid`] is the set of actions valid now, as a bit set (bit `a` for action `a`), never
//!   empty, never with a bit at or above [`Env::ACTIONS`]. Gymnasium has no such set in its API
//!   (some environments give an `action_mask` in `info`); tasks without forbidden actions
//!   return all of them.
//! - `terminated` means the episode reached a state of the task that ends it: the TD learners
//!   use a terminal value there and do not bootstrap. [`Env::is_success`] says, after it, whether
//!   that end is a success (the goal) or a failure (a hole, a fallen pole). `truncated` is a cut
//!   by a step limit: not a state of the task, so a learner bootstraps from the observation.
//!
//! # Encoding (FALCON's state field)
//!
//! A FALCON agent senses a vector of [`Env::STATE_DIM`] values in `[0, 1]`;
//! [`Env::encode`] turns an observation into it. Two encoders cover the standard spaces:
//!
//! - [`BoxEncoding`]: a `Box` of `N` real values with bounds `low`, `high` per value. Each value
//!   is clipped into its bounds, scaled to `x = (v − low) / (high − low)` and complement coded,
//!   `(x_1..x_N, 1 − x_1..1 − x_N)`: `2N` values whose sum is always `N`, which keeps fuzzy ART's
//!   templates from shrinking to nothing (category proliferation).
//! - [`one_hot`]: a `Discrete(n)` state `s` as `n` values, 1 at index `s` and 0 elsewhere.
//!
//! # Rewards for FALCON
//!
//! The bounded TD rules keep values in `[0, 1]` only if rewards are there too, and Gymnasium's
//! are not (−1 per step, −100 at a cliff). [`Env::falcon_reward`] is each task's documented
//! mapping of a step's reward into `[0, 1]`; the task modules give theirs. The reward reported
//! as the return of an episode is always Gymnasium's [`Step::reward`].
//!
//! [`check_env`] checks all of this on any environment.

use core::fmt;

use rand_core::{Rng, SeedableRng};
use rand_pcg::Pcg32;

/// The largest number of actions an environment may have: valid sets are `u32` bit sets.
pub const MAX_ACTIONS: usize = 32;

/// A reinforcement-learning environment with a discrete action space, shaped like Gymnasium's.
/// See the module docs for the contract.
pub trait Env {
    /// What a step returns (Gymnasium's observation): the state values of a `Box` space, the
    /// state index of a `Discrete` one.
    type Observation: Copy + PartialEq + fmt::Debug;

    /// The length of the encoded state ([`Env::encode`]).
    const STATE_DIM: usize;

    /// The number of actions, `1..=`[`MAX_ACTIONS`]; actions are `0..ACTIONS`.
    const ACTIONS: usize;

    /// Starts an episode and returns its first observation; `Some(seed)` reseeds first.
    fn reset(&mut self, seed: Option<u64>) -> Self::Observation;

    /// Takes `action`.
    ///
    /// # Errors
    ///
    /// [`StepError::EpisodeOver`] after the episode ended, [`StepError::InvalidAction`] for an
    /// action outside [`Env::valid`]; the environment is unchanged.
    fn step(&mut self, action: usize) -> Result<Step<Self::Observation>, StepError>;

    /// The actions valid now, bit `a` for action `a`; never 0.
    fn valid(&self) -> u32;

    /// Writes FALCON's state of `observation` into `state[..STATE_DIM]`, every value in
    /// `[0, 1]`. `state` is at least `STATE_DIM` long.
    fn encode(&self, observation: &Self::Observation, state: &mut [f32]);

    /// Whether the episode ended in the task's success (meaningful once it has ended).
    fn is_success(&self) -> bool;

    /// The reward of `step` mapped into `[0, 1]` for the FALCON agents (see each task).
    fn falcon_reward(&self, step: &Step<Self::Observation>) -> f32;
}

/// The result of one [`Env::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step<O> {
    /// The observation after the step.
    pub observation: O,
    /// The task's reward (Gymnasium's).
    pub reward: f64,
    /// The episode ended in a state of the task (success or failure: [`Env::is_success`]).
    pub terminated: bool,
    /// The episode was cut by the step limit; never together with `terminated`.
    pub truncated: bool,
    /// The actions valid in the new state, as [`Env::valid`].
    pub valid: u32,
}

impl<O> Step<O> {
    /// Whether the episode ended with this step.
    pub const fn is_done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A step that was refused. It changed nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StepError {
    /// The action index is `≥ ACTIONS`, or the action is not valid in this state.
    InvalidAction,
    /// The episode has ended; reset the environment.
    EpisodeOver,
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidAction => write!(f, "the action is out of range or not valid here"),
            Self::EpisodeOver => write!(f, "the episode is over; reset the environment"),
        }
    }
}

impl core::error::Error for StepError {}

/// The encoding of a `Box` observation of `N` values: clip into `[low, high]`, scale to
/// `[0, 1]`, complement code into `2N` values (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoxEncoding<const N: usize> {
    /// The lower bound of each value.
    pub low: [f64; N],
    /// The upper bound of each value, above `low`.
    pub high: [f64; N],
}

impl<const N: usize> BoxEncoding<N> {
    /// The length of the encoding, `2N`.
    pub const DIM: usize = 2 * N;

    /// Writes `(x_1..x_N, 1 − x_1..1 − x_N)` into `state[..2N]`, `x_i` the clipped and scaled
    /// value `i` computed in `f64` and rounded to `f32` once (so `x_i` and `1 − x_i` are the
    /// `f32`s nearest to the exact values). A NaN value encodes as 0.
    ///
    /// ```
    /// use falcon_tasks::env::BoxEncoding;
    ///
    /// let enc = BoxEncoding { low: [-1.0, 0.0], high: [1.0, 10.0] };
    /// let mut state = [0.0; 4];
    /// enc.encode(&[0.5, 25.0], &mut state); // the second value is clipped to 10
    /// assert_eq!(state, [0.75, 1.0, 0.25, 0.0]);
    /// ```
    pub fn encode(&self, values: &[f64; N], state: &mut [f32]) {
        let (xs, complements) = state[..2 * N].split_at_mut(N);
        for i in 0..N {
            let (lo, hi) = (self.low[i], self.high[i]);
            let x = ((values[i] - lo) / (hi - lo)).clamp(0.0, 1.0);
            let x = if x.is_nan() { 0.0 } else { x };
            xs[i] = x as f32;
            complements[i] = (1.0 - x) as f32;
        }
    }
}

/// Writes the one-hot code of state `index` into `state[..n]`: 1 at `index`, 0 elsewhere (all 0
/// if `index ≥ n`).
///
/// ```
/// let mut state = [9.0; 4];
/// falcon_tasks::env::one_hot(2, 4, &mut state);
/// assert_eq!(state, [0.0, 0.0, 1.0, 0.0]);
/// ```
pub fn one_hot(index: usize, n: usize, state: &mut [f32]) {
    for (i, v) in state[..n].iter_mut().enumerate() {
        *v = if i == index { 1.0 } else { 0.0 };
    }
}

/// What [`check_env`] ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CheckReport {
    /// Episodes played (each twice, for the determinism check).
    pub episodes: u32,
    /// Steps taken in the first play of them.
    pub steps: u64,
    /// Episodes that ended in the task's success ([`Env::is_success`]), terminated or truncated
    /// (CartPole's success is to be truncated at its step limit).
    pub successes: u32,
}

/// What [`check_env`] found wrong: the first violation of the contract.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CheckError {
    /// `STATE_DIM` is 0, or `ACTIONS` is 0 or above [`MAX_ACTIONS`].
    Shape,
    /// Longer than the state buffer the checker has (`MAX_STATE_DIM` = 1024 values).
    StateTooLong,
    /// An encoded value is NaN or outside `[0, 1]`, at this episode and step (0 = after reset).
    StateOutOfRange {
        /// The episode, from 0.
        episode: u32,
        /// The step of the episode, 0 for the observation of `reset`.
        step: u32,
        /// The index of the value in the encoded state.
        index: usize,
    },
    /// The valid set is empty or has a bit at or above `ACTIONS`, or a step's `valid` differs from
    /// [`Env::valid`] after it.
    BadValidSet {
        /// The episode.
        episode: u32,
        /// The step.
        step: u32,
    },
    /// A step returned both `terminated` and `truncated`.
    TerminatedAndTruncated {
        /// The episode.
        episode: u32,
        /// The step.
        step: u32,
    },
    /// A FALCON reward is NaN or outside `[0, 1]`.
    RewardOutOfRange {
        /// The episode.
        episode: u32,
        /// The step.
        step: u32,
    },
    /// A step with a valid action was refused, an action `≥ ACTIONS` was accepted, or a step
    /// after the end was not [`StepError::EpisodeOver`].
    Refusal {
        /// The episode.
        episode: u32,
        /// The step.
        step: u32,
    },
    /// An episode did not end within the checker's step limit.
    Endless {
        /// The episode.
        episode: u32,
    },
    /// Replaying the same seed and actions gave a different episode.
    NotDeterministic {
        /// The episode.
        episode: u32,
    },
}

impl fmt::Display for CheckError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Shape => write!(f, "STATE_DIM must be at least 1 and ACTIONS in 1..=32"),
            Self::StateTooLong => write!(f, "STATE_DIM is above the checker's {MAX_STATE_DIM}"),
            Self::StateOutOfRange {
                episode,
                step,
                index,
            } => write!(
                f,
                "episode {episode}, step {step}: encoded value {index} is not in [0, 1]"
            ),
            Self::BadValidSet { episode, step } => write!(
                f,
                "episode {episode}, step {step}: the valid set is empty, too wide, or not what valid() says"
            ),
            Self::TerminatedAndTruncated { episode, step } => write!(
                f,
                "episode {episode}, step {step}: both terminated and truncated"
            ),
            Self::RewardOutOfRange { episode, step } => write!(
                f,
                "episode {episode}, step {step}: the FALCON reward is not in [0, 1]"
            ),
            Self::Refusal { episode, step } => write!(
                f,
                "episode {episode}, step {step}: a step was refused or accepted against the contract"
            ),
            Self::Endless { episode } => {
                write!(f, "episode {episode} did not end within the step limit")
            }
            Self::NotDeterministic { episode } => write!(
                f,
                "episode {episode}: the same seed and actions gave a different episode"
            ),
        }
    }
}

impl core::error::Error for CheckError {}

/// The longest encoded state [`check_env`] checks.
pub const MAX_STATE_DIM: usize = 1024;

/// Checks `env` against the contract of [`Env`] over `episodes` episodes of a uniformly random
/// valid policy, the first from `reset(Some(seed))`, each at most `step_limit` steps. The
/// policy's `Pcg32` is seeded with `seed_from_u64(!seed)`: with `seed` itself it would replay
/// the stream of an environment seeded the usual way (`seed_from_u64(seed)`), and its actions
/// would be tied to the environment's draws (FrozenLake's slips). It checks
///
/// - the shape (`STATE_DIM ≥ 1`, `ACTIONS` in `1..=32`);
/// - every encoded state in `[0, 1]`, every FALCON reward in `[0, 1]`;
/// - every valid set non-empty, inside `0..ACTIONS`, and a step's `valid` equal to
///   [`Env::valid`] after it;
/// - never `terminated` and `truncated` together; every episode ends;
/// - the action `ACTIONS` refused as [`StepError::InvalidAction`], a step after the end refused
///   as [`StepError::EpisodeOver`];
/// - the same seed and actions give the same episodes: they are played twice and compared by a
///   64-bit fingerprint of every observation, reward and flag.
///
/// Allocation-free: it runs in `no_std` code and on a device.
///
/// # Errors
///
/// The first [`CheckError`] found.
pub fn check_env<E: Env>(
    env: &mut E,
    seed: u64,
    episodes: u32,
    step_limit: u32,
) -> Result<CheckReport, CheckError> {
    if E::STATE_DIM == 0 || E::ACTIONS == 0 || E::ACTIONS > MAX_ACTIONS {
        return Err(CheckError::Shape);
    }
    if E::STATE_DIM > MAX_STATE_DIM {
        return Err(CheckError::StateTooLong);
    }
    let first = play(env, seed, episodes, step_limit)?;
    let second = play(env, seed, episodes, step_limit)?;
    for (episode, (a, b)) in first.1.iter().zip(&second.1).enumerate() {
        if a != b {
            return Err(CheckError::NotDeterministic {
                episode: episode as u32,
            });
        }
    }
    Ok(first.0)
}

/// Episodes whose fingerprints [`check_env`] compares one by one; the rest are folded into the
/// last.
const FINGERPRINTS: usize = 16;

/// One play of [`check_env`]'s episodes: the report and the episodes' fingerprints.
fn play<E: Env>(
    env: &mut E,
    seed: u64,
    episodes: u32,
    step_limit: u32,
) -> Result<(CheckReport, [u64; FINGERPRINTS]), CheckError> {
    let mut rng = Pcg32::seed_from_u64(!seed);
    let mut state = [0.0f32; MAX_STATE_DIM];
    let mut prints = [FNV_OFFSET; FINGERPRINTS];
    let mut report = CheckReport {
        episodes,
        steps: 0,
        successes: 0,
    };
    let all = if E::ACTIONS == MAX_ACTIONS {
        u32::MAX
    } else {
        (1u32 << E::ACTIONS) - 1
    };
    for episode in 0..episodes {
        let print = &mut prints[(episode as usize).min(FINGERPRINTS - 1)];
        let mut observation = env.reset(if episode == 0 { Some(seed) } else { None });
        let mut step = 0u32;
        loop {
            env.encode(&observation, &mut state);
            let encoded = &state[..E::STATE_DIM];
            if let Some(index) = encoded.iter().position(|v| !(0.0..=1.0).contains(v)) {
                return Err(CheckError::StateOutOfRange {
                    episode,
                    step,
                    index,
                });
            }
            for v in encoded {
                *print = fnv(*print, u64::from(v.to_bits()));
            }
            let valid = env.valid();
            if valid == 0 || valid & !all != 0 {
                return Err(CheckError::BadValidSet { episode, step });
            }
            if step == step_limit {
                return Err(CheckError::Endless { episode });
            }
            if env.step(E::ACTIONS) != Err(StepError::InvalidAction) {
                return Err(CheckError::Refusal { episode, step });
            }
            let action = pick(valid, &mut rng);
            let Ok(next) = env.step(action) else {
                return Err(CheckError::Refusal { episode, step });
            };
            step += 1;
            report.steps += 1;
            if next.valid != env.valid() {
                return Err(CheckError::BadValidSet { episode, step });
            }
            if next.terminated && next.truncated {
                return Err(CheckError::TerminatedAndTruncated { episode, step });
            }
            let r = env.falcon_reward(&next);
            if !(0.0..=1.0).contains(&r) {
                return Err(CheckError::RewardOutOfRange { episode, step });
            }
            *print = fnv(*print, next.reward.to_bits());
            *print = fnv(*print, u64::from(r.to_bits()));
            // How the episode ended: a step that ends it has exactly one of the two flags (both
            // are refused above), and the steps after it are a new episode's, so `terminated`
            // alone tells a termination, a truncation and a step that goes on apart.
            *print = fnv(*print, u64::from(next.terminated));
            observation = next.observation;
            if next.is_done() {
                if env.is_success() {
                    report.successes += 1;
                }
                if env.step(action) != Err(StepError::EpisodeOver) {
                    return Err(CheckError::Refusal { episode, step });
                }
                env.encode(&observation, &mut state);
                if let Some(index) = state[..E::STATE_DIM]
                    .iter()
                    .position(|v| !(0.0..=1.0).contains(v))
                {
                    return Err(CheckError::StateOutOfRange {
                        episode,
                        step,
                        index,
                    });
                }
                break;
            }
        }
    }
    Ok((report, prints))
}

/// A uniformly drawn action of the non-empty bit set `valid`.
fn pick(valid: u32, rng: &mut Pcg32) -> usize {
    let n = u64::from(valid.count_ones());
    // < n ≤ 32, so the cast keeps the value.
    let mut k = ((u64::from(rng.next_u32()) * n) >> 32) as u32;
    let mut bits = valid;
    loop {
        let a = bits.trailing_zeros();
        if k == 0 {
            return a as usize;
        }
        k -= 1;
        bits &= bits - 1;
    }
}

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// One FNV-1a round over the eight bytes of `word`.
fn fnv(hash: u64, word: u64) -> u64 {
    word.to_le_bytes().iter().fold(hash, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[cfg(test)]
mod tests;
