//! TD-FALCON (`docs/algorithm.md` §6): the sense-act-learn loop with temporal-difference value
//! estimation.
//!
//! - [`TdFalcon`] (`agent`): the agent, one step at a time ([`TdFalcon::act`], then
//!   [`TdFalcon::learn`], and [`TdFalcon::end_trial`] after each trial);
//! - [`update`] and [`readout`] (`rule`): the TD rules Q, BQ, S, BS (§6.4) and the Q readout of
//!   a reward template (§6.2);
//! - `step_cache`: the two state passes of a step (the current state and the next one), so that
//!   a step reads every state template once.

mod agent;
mod rule;
mod step_cache;

pub use agent::{Next, StepReport, TdFalcon, TdStats};
pub use rule::{TdUpdate, readout, update};
