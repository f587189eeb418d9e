//! # falcon-core
//!
//! FALCON, R-FALCON and TD-FALCON (Tan, Lu & Xiao, *IEEE TNN* 19(2), 2008): a self-organizing
//! neural network of the adaptive-resonance family that learns by reinforcement, written for
//! microcontroller firmware. `#![no_std]`, no allocation, no `unsafe`, no panic on user input.
//! The algorithm is described in the repository's `docs/algorithm.md`; section numbers below
//! ("§4") refer to it.
//!
//! ## Architecture, bottom up
//!
//! - [`scalar`]: the number type, [`Scalar`] (`f32`; `I16F16` with the `fixed` feature), with
//!   its precision contract. The summation kernels behind it are private to the crate.
//! - [`field`]: the three input fields (state, action, reward), the validation boundary
//!   ([`FieldValues`]: an array, checked by the compiler, or a slice), complement coding,
//!   [`ActionSet`].
//! - [`category`]: a committed category node, its three templates and its confidence.
//! - [`network`]: [`Falcon`], the network: choice and competition (§3), the learning search
//!   with match tracking, template learning and node creation (§4), confidence and the capacity
//!   policy (§8), the value query (§6.2), one file per concern. It keeps the state pass of the
//!   last state it was shown, so a prediction and the learning presentation of the same state
//!   read every state template once.
//! - [`td`]: TD-FALCON (§6): the TD rules Q, BQ, S, BS and the Q readout, and the agent
//!   [`TdFalcon`].
//! - [`r_falcon`]: R-FALCON (§5), the agent [`RFalcon`].
//! - [`policy`]: ε-greedy, greedy and softmax action selection and the random-number protocol
//!   (§6.3).
//! - [`params`]: [`Params`] with the Table II presets, validated once into a [`Config`].
//! - [`error`]: small typed errors.
//! - `snapshot` (feature `snapshot`): save and load networks and agents as checked,
//!   CRC-guarded postcard bytes, and read a snapshot of any shape (`snapshot::contents`).
//! - `rng06` (feature `rand_core_06`): a `rand_core` 0.6 generator (a HAL's) as the `rand_core`
//!   0.10 generator the agents take.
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
//! A network is a value of fixed size: `Falcon<S, STATE, ACTION, CAP>` stores `CAP` category
//! nodes inline, each `STATE + ACTION + 2` template values, its three inverse choice
//! denominators and the cached action term of its one-hot action (one `S` each), the one-hot
//! action's index (`u8`, padded), a confidence (one `S`) and a last-used step (`u32`). For the
//! minefield (18 state values, 5 actions) with `f32` or `I16F16`, a node is
//! 25 · 4 + 3 · 4 + 4 + 4 + 4 + 4 = 128 bytes. Per node the network adds the capacity policy's
//! *twin* (an index, `u16`, and an overlap, one `S`: 6 bytes) and its state pass (a state
//! overlap and a state term: 8 bytes), 142 bytes in all. The rest is a constant: the converted
//! parameters, the counters, the clock, and the state pass's state and value query (332 bytes
//! for the minefield). `TdFalcon` keeps a second state pass (8 bytes per node) and a constant
//! (its parameters, the step in progress, the second pass's state and query): 150 bytes per
//! node plus 736. The learning search uses a stack buffer of 6 bytes per node while it runs.
//! `cargo run -p falcon-core --example sizes` prints the sizes; a test in `network` checks them.
//!
//! ## Determinism
//!
//! Randomness enters only through the [`rand_core::Rng`] the caller passes to each call, drawn by
//! the documented protocol of [`policy`]: the same seed gives the same run, bit for bit, on the
//! same build.
//!
//! ## Choices where the algorithm leaves room
//!
//! - The uncommitted node is implicit (all ones, never stored), so there is always exactly one.
//! - Match tracking raises the state vigilance whenever the state channel passed and another
//!   channel failed (§4).
//! - On eviction the new pattern takes the evicted node's slot (index), so other indices stay put.
//! - When the network is full, the default [`CapacityPolicy::EvictRedundant`] gives up
//!   redundant knowledge (one node of the closest compatible pair, or merges the pattern into
//!   its closest compatible node) instead of the lowest-confidence node
//!   ([`CapacityPolicy::EvictLowestConfidence`], still available); `docs/capacity.md` compares
//!   them. A network that never fills behaves the same under every policy.
//! - [`Falcon::end_step`] decays confidences once per sense-act-learn step; both agents learn at
//!   most once per step, so "per step" and "per learning presentation" (§8) coincide for
//!   them. Low-level users call it at the rate they choose.
//! - The TD agent reinforces a node whenever a learning presentation resonates with it (§8);
//!   the optional penalty on large TD errors is not implemented.

#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs, missing_debug_implementations)]
#![cfg_attr(docsrs, feature(doc_cfg))]

#[cfg(test)]
extern crate std;

pub mod category;
mod defmt;
pub mod error;
pub mod field;
mod kernel;
pub mod network;
pub mod params;
pub mod policy;
pub mod r_falcon;
#[cfg(feature = "rand_core_06")]
#[cfg_attr(docsrs, doc(cfg(feature = "rand_core_06")))]
pub mod rng06;
pub mod scalar;
#[cfg(feature = "snapshot")]
#[cfg_attr(docsrs, doc(cfg(feature = "snapshot")))]
pub mod snapshot;
pub mod td;

pub use category::Category;
pub use error::{Channel, Error, InputError, ParamError};
pub use field::{ActionSet, FieldValues, InputPolicy, Pattern, complement_code, normalize};
/// The fixed-point scalar (16 integer and 16 fractional bits) of the `fixed` crate, re-exported
/// so that a firmware project needs no dependency of its own on `fixed`.
#[cfg(feature = "fixed")]
#[cfg_attr(docsrs, doc(cfg(feature = "fixed")))]
pub use fixed::types::I16F16;
pub use network::{Choice, Falcon, LearnOutcome, Stats, Winner};
pub use params::{
    CapacityPolicy, ConfidenceParams, Config, Exploration, Params, QReadout, ReactiveParams,
    SarsaMode, TdParams, TdRule,
};
pub use r_falcon::{Feedback, RFalcon, ReactiveReport};
pub use scalar::Scalar;
#[cfg(feature = "snapshot")]
#[cfg_attr(docsrs, doc(cfg(feature = "snapshot")))]
pub use snapshot::{Snapshot, SnapshotError, SnapshotInfo, SnapshotKind};

/// The repository README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
struct ReadmeDoctests;

/// The guide to using the crate on a task of one's own (`docs/guide.md`), compiled and run as a
/// doctest.
#[cfg(doctest)]
#[doc = include_str!("../../docs/guide.md")]
struct GuideDoctests;
pub use td::{Next, StepReport, TdFalcon, TdStats};
