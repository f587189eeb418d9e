//! Tasks for FALCON agents: `no_std`, allocation-free and panic-free environments with a
//! Gymnasium-shaped interface (reset with a seed; a step returns the observation, the reward and
//! the `terminated` / `truncated` flags).
//!
//! - [`env`]: the [`Env`](env::Env) trait every task implements, the observation encoders and
//!   [`check_env`](env::check_env), the contract checker to run on an environment of your own.
//! - [`minefield`]: the minefield navigation task of Tan, Lu & Xiao (2008), the paper's
//!   benchmark (`docs/algorithm.md` §7).
//! - [`corridor`]: a ten-cell corridor with the reward at one end, the smallest delayed-reward
//!   task (two state values, two actions), to compare learners' arithmetic on.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs, missing_debug_implementations)]

#[cfg(test)]
extern crate std;

pub mod corridor;
pub mod env;
pub mod minefield;
