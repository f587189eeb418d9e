//! An independent reference implementation of FALCON, R-FALCON and TD-FALCON in `f64`, and the
//! lockstep engine that judges the optimized `falcon-core` against it.
//!
//! The model ([`network`], [`params`], [`policy`], [`td`], [`reactive`]) shares no code with the
//! core: it is written straight from the project's description of the algorithm
//! (`docs/algorithm.md`, whose section numbers the docs cite), in `f64` with `Vec`, favouring
//! clarity over speed.
//!
//! - [`params`]: every parameter and option (§2, with the options of §3-§6, §8 and §9), and the
//!   presets [`RefParams::delayed`] and [`RefParams::immediate`].
//! - [`network`]: the three-channel network [`RefNetwork`]: input fields and coding (§1),
//!   prediction with choice Eq.(1), competition and readout (§3), learning with template
//!   matching Eq.(3), reset, match tracking, template learning Eq.(4) and node creation (§4),
//!   and node confidence with fixed capacity, eviction and pruning (§8).
//! - [`td`]: TD-FALCON [`RefTdAgent`] (§6): Q prediction Eqs.(6)-(7), ε-greedy or softmax
//!   Eq.(8), the Q / BQ / S / BS rules Eqs.(9)-(18) and value learning.
//! - [`reactive`]: R-FALCON [`RefReactiveAgent`] (§5).
//! - [`policy`]: the fixed random-number protocol shared with the core for lockstep runs, and
//!   the action-selection rules built on it.
//! - [`lockstep`]: the engine that runs the core and the reference side by side and tells
//!   rounding (near-ties) from discrepancies; `host-sim compare`, the conformance tests and the
//!   fuzz targets all use it.
//!
//! Inputs of the model are checked with `assert!`: a channel of the wrong width or a value
//! outside [0, 1] panics (this is a test oracle, not a product API).

pub mod lockstep;
pub mod network;
pub mod params;
pub mod policy;
pub mod reactive;
pub mod td;

pub use network::{RefLearnOutcome, RefNetwork, RefNode};
pub use params::{
    RefConfidenceParams, RefDecayOn, RefEpsilonSchedule, RefOnCapacity, RefParams, RefPolicy,
    RefQReadout, RefSarsaMode, RefTdRule, RefTieBreak,
};
pub use policy::{below, epsilon_greedy, softmax, uniform01};
pub use reactive::{RefReactiveAgent, RefReactiveStepInfo};
pub use td::{RefNext, RefStepInfo, RefTdAgent, q_readout, td_update};
