//! Tasks for FALCON agents: `no_std`, allocation-free and panic-free environments with a
//! Gymnasium-shaped interface (reset with a seed; a step returns the observation, the reward and
//! the `terminated` / `truncated` flags).
//!
//! - [`env`](mod@env): the [`Env`](env::Env) trait every task implements, the observation encoders and
//!   [`check_env`](env::check_env), the contract checker to run on an environment of your own.
//! - [`minefield`]: the minefield navigation task of Tan, Lu & Xiao (2008), the paper's
//!   benchmark (`docs/algorithm.md` §7).
//! - [`corridor`]: a ten-cell corridor with the reward at one end, the smallest delayed-reward
//!   task (two state values, two actions), to compare learners' arithmetic on.
//!
//! Four of Gymnasium's (1.4.0) standard tasks, with its dynamics, constants, limits and step
//! limits, checked against fixtures generated with the `gymnasium` package
//! (`tests/gymnasium.rs`); each module documents its start distribution, its FALCON encoding,
//! its success and its reward for FALCON:
//!
//! - [`cartpole`]: `CartPole-v1`, balance a pole on a cart for 500 steps (8 state values,
//!   2 actions).
//! - [`mountain_car`]: `MountainCar-v0`, drive an underpowered car up a hill within 200 steps
//!   (4 state values, 3 actions).
//! - [`cliff_walking`]: `CliffWalking-v1`, a 4 × 12 grid with a cliff along the shortest path
//!   (48 states one-hot, 4 actions).
//! - [`frozen_lake`]: `FrozenLake-v1` and `FrozenLake8x8-v1`, a slippery lake with holes
//!   (16 or 64 states one-hot, 4 actions).
//!
//! The discrete tasks share [`tabular`]'s episode rules and expose their transition tables, from
//! which [`optimal`] computes the best achievable success rate and return within a task's step
//! limit (value iteration and backward induction), the ceiling to report a learner against.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs, missing_debug_implementations)]

#[cfg(test)]
extern crate std;

pub mod cartpole;
pub mod cliff_walking;
pub mod corridor;
mod draw;
pub mod env;
pub mod frozen_lake;
pub mod minefield;
pub mod mountain_car;
pub mod optimal;
pub mod tabular;
