//! # falcon-core
//!
//! FALCON, R-FALCON and TD-FALCON (Tan, Lu & Xiao, *IEEE TNN* 19(2), 2008): a self-organizing
//! neural network of the adaptive-resonance family that learns by reinforcement, written for
//! microcontroller firmware. `#![no_std]`, no allocation, no `unsafe`, no panic on user input.
//! The algorithm follows the project's specification (`spec/falcon.md`); section numbers below
//! ("§4") refer to it.
//!
//! ## Architecture, bottom up
//!
//! - [`scalar`]: the number type. Kernels compute through the sealed [`Scalar`] trait (`f32`
//!   now; a fixed-point type plugs in without touching them).
//! - [`field`]: the three input fields (state, action, reward), the validation boundary, complement
//!   coding, [`ActionSet`].
//! - [`category`]: a committed category node, its three templates and its confidence.
//! - [`network`]: [`Falcon`], the network: choice, code competition, readout, template matching,
//!   vigilance, match tracking, template learning, node creation, confidence and capacity (§3, §4,
//!   §8).
//! - [`td`]: the TD rules Q, BQ, S, BS and the Q readout (§6.2, §6.4).
//! - [`policy`]: ε-greedy, greedy and softmax action selection and the random-number protocol
//!   (§6.3).
//! - [`td_falcon`] and [`r_falcon`]: the agents, [`TdFalcon`] (§6) and [`RFalcon`] (§5).
//! - [`params`]: [`Params`] with the Table II presets, validated once into a [`Config`].
//! - [`error`]: small typed errors.
//! - `snapshot` (feature `serde`): save and load networks and agents as checked, CRC-guarded
//!   postcard bytes.
//!
//! ## A TD-FALCON agent in a loop
//!
//! ```
//! use falcon_core::{ActionSet, Next, Params, TdFalcon};
//! use rand_core::SeedableRng;
//!
//! // 4 state values, 2 actions, room for 32 committed nodes.
//! let config = Params::delayed_reward().check().unwrap();
//! let mut agent = TdFalcon::<f32, 4, 2, 32>::new(&config);
//! let mut rng = rand_pcg::Pcg32::seed_from_u64(7);
//! for _trial in 0..20 {
//!     let state = [0.3, 0.7, 1.0, 0.0];
//!     let action = agent.act(&state, ActionSet::all(2), &mut rng).unwrap();
//!     // Action 1 reaches the goal, action 0 fails.
//!     let next = if action == 1 { Next::Success } else { Next::Failure };
//!     agent.learn(if action == 1 { 1.0 } else { 0.0 }, next, &mut rng).unwrap();
//!     agent.end_trial();
//! }
//! let q = agent.q_values(&[0.3, 0.7, 1.0, 0.0], ActionSet::all(2)).unwrap();
//! assert!(q[1].unwrap() > q[0].unwrap());
//! ```
//!
//! ## Memory
//!
//! A network is a value of fixed size: `Falcon<S, STATE, ACTION, CAP>` stores `CAP` category nodes
//! inline, each `STATE + ACTION + 2` template values, its three inverse choice denominators and
//! the cached action term of its one-hot action (one `S` each), the one-hot action's index
//! (`u8`, padded), a confidence (one `S`) and a last-used step (`u32`). For the minefield
//! (18 state values, 5 actions) with `f32` or `I16F16`, a node is
//! 25 · 4 + 3 · 4 + 4 + 4 + 4 + 4 = 128 bytes. The rest of the network is a constant: the node
//! count (`u16`), the converted parameters, the contribution vector, the step clock and four
//! counters. The capacity policy adds each node's *twin* (its closest compatible node: an
//! index, `u16`, and an overlap, one `S`; see [`network`]), 6 bytes per node. `TdFalcon` adds
//! 16 bytes per node (the state overlaps and state terms of the current and the next state, see
//! [`network`] on the work per step) and a constant (its parameters, the pending step and the
//! kept value query, 124 bytes for 5 actions). The learning search uses a stack buffer of
//! 6 bytes per node while it runs. The sizes are checked by a test in `network.rs`
//! (`memory_is_weights_plus_a_constant`), printed by `cargo run -p falcon-core --example sizes`
//! and listed in the README.
//!
//! ## Determinism
//!
//! Randomness enters only through the [`rand_core::Rng`] the caller passes to each call, drawn by
//! the documented protocol of [`policy`]: the same seed gives the same run, bit for bit, on the
//! same build.
//!
//! ## Choices where the spec leaves room
//!
//! - The uncommitted node is implicit (all ones, never stored), so there is always exactly one.
//! - Match tracking raises the state vigilance whenever the state channel passed and another
//!   channel failed (§4 step 4).
//! - On eviction the new pattern takes the evicted node's slot (index), so other indices stay put.
//! - When the network is full, the default [`CapacityPolicy::EvictRedundant`] gives up
//!   redundant knowledge (one node of the closest compatible pair, or merges the pattern into
//!   its closest compatible node) instead of the lowest-confidence node of §8 item 3
//!   ([`CapacityPolicy::EvictLowestConfidence`], still available): capped at 64 nodes,
//!   BQ-FALCON keeps 91% success with delayed reward instead of 61-65% (see [`params`] and
//!   [`network`]). A network that never fills behaves the same under every policy.
//! - [`Falcon::end_step`] decays confidences once per sense-act-learn step; both agents learn at
//!   most once per step, so "per step" and "per learning presentation" (§8 item 1) coincide for
//!   them. Low-level users call it at the rate they choose.
//! - The TD agent reinforces a node whenever a learning presentation resonates with it (§8 item 2);
//!   the optional penalty on large TD errors is not implemented.

#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs, missing_debug_implementations)]

#[cfg(test)]
extern crate std;

pub mod category;
mod defmt;
pub mod error;
pub mod field;
pub mod network;
pub mod params;
pub mod policy;
pub mod r_falcon;
pub mod scalar;
#[cfg(feature = "serde")]
pub mod snapshot;
pub mod td;
pub mod td_falcon;

pub use category::Category;
pub use error::{Channel, Error, InputError, ParamError};
pub use field::{ActionSet, InputPolicy, Pattern, complement_code, normalize};
pub use network::{Choice, Falcon, LearnOutcome, Stats, Winner};
pub use params::{
    CapacityPolicy, ConfidenceParams, Config, Exploration, Params, QReadout, ReactiveParams,
    SarsaMode, TdParams, TdRule,
};
pub use r_falcon::{Feedback, RFalcon, ReactiveReport};
pub use scalar::Scalar;
#[cfg(feature = "serde")]
pub use snapshot::{SnapshotError, SnapshotInfo, SnapshotKind};
pub use td_falcon::{Next, StepReport, TdFalcon, TdStats};
