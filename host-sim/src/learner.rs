//! What the experiment runner drives: a minefield learner one step at a time, and the counters it
//! reports.
//!
//! Every agent the simulator runs, the FALCON wrappers (`crate::falcon`) and the baselines
//! (`crate::baselines`), implements [`Learner`]; the runner (`crate::experiment`) sees nothing
//! else. This module is the bottom of the crate: it imports none of the crate's modules.

use minefield::{Observation, Step};
use rand_pcg::Pcg32;

/// Counters a learner reports at the end of a block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct LearnerStats {
    /// Committed category nodes.
    pub nodes: usize,
    /// Nodes evicted so far.
    pub evictions: u32,
    /// Patterns dropped so far.
    pub drops: u32,
    /// Bounded-rule clamp events so far.
    pub clamps: u32,
    /// Patterns merged into a node by the capacity policy so far.
    pub merges: u32,
}

/// A minefield learner, one step at a time.
///
/// The runner calls, per trial, [`begin_trial`](Self::begin_trial), then [`act`](Self::act) and
/// [`learn`](Self::learn) once per move until the trial ends, then
/// [`end_trial`](Self::end_trial). All randomness comes from the `Pcg32` passed in, so a run is a
/// function of its seeds.
pub trait Learner: Send {
    /// A trial starts at the current position of `env_reward` value (R-FALCON's r_{t−1}).
    fn begin_trial(&mut self, start_reward: f32);
    /// Chooses a move in `observation`.
    fn act(&mut self, observation: &Observation, rng: &mut Pcg32) -> usize;
    /// Learns from the step the move produced.
    fn learn(&mut self, step: &Step, rng: &mut Pcg32);
    /// A trial ended.
    fn end_trial(&mut self);
    /// Node count and counters.
    fn stats(&self) -> LearnerStats;
    /// A snapshot of what the learner has learned (the format of `falcon_core::snapshot`), if it
    /// has a format.
    fn snapshot(&self) -> Result<Option<Vec<u8>>, falcon_core::SnapshotError> {
        Ok(None)
    }
}
