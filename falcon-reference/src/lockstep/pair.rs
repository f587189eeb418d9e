//! What the engine asks of a pair of agents (a core agent and a reference agent of the same
//! kind), and the pieces both pairs share.

use falcon_core::{Falcon, LearnOutcome, Winner};
use rand_pcg::Pcg32;

use super::record::{Learned, Query, WinnerPair, top_two_margin};
use super::replay::{self, Search, SearchEnd};
use super::tolerance::Tolerances;
use super::translate::{NodeDiffs, widen_nodes};
use crate::network::{RefLearnOutcome, RefNetwork};

/// What followed a move: the next state and its valid actions (a bit mask), or the end of the
/// trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Then<'a> {
    /// The trial goes on in this state.
    Continue(&'a [f32], u8),
    /// The trial was cut off in this state (TD-FALCON bootstraps from it).
    Truncated(&'a [f32], u8),
    /// The target: a success.
    Success,
    /// A mine: a failure.
    Failure,
}

impl Then<'_> {
    /// The trial ended on a success or a failure (not a cut-off).
    pub fn terminated(&self) -> bool {
        matches!(self, Then::Success | Then::Failure)
    }
}

/// A core agent and a reference agent of the same kind, driven by [`super::Lockstep`].
pub trait Pair {
    /// What the core's `learn` reports.
    type Report;
    /// Starts a trial; returns the ε difference before the reference takes the core's ε.
    fn begin_trial(&mut self, start_reward: f32) -> f64;
    /// The side-effect-free value query of a state on both sides; `label` prefixes the names of
    /// its predictions.
    fn query(&self, state: &[f32], valid: u8, label: &str) -> Query;
    /// The query the TD target's next-state value M makes (before learning), if any.
    fn next_state_query(&self, then: Then<'_>) -> Option<Query>;
    /// Both agents choose an action in `state`: (core, reference).
    fn act(
        &mut self,
        state: &[f32],
        valid: u8,
        core: &mut Pcg32,
        reference: &mut Pcg32,
    ) -> (usize, usize);
    /// Makes the reference take `action` instead of its own choice.
    fn follow(&mut self, action: usize);
    /// Learns the move on both sides; classifies a mismatch against the reference's network
    /// before learning.
    fn learn(
        &mut self,
        reward: f32,
        then: Then<'_>,
        core: &mut Pcg32,
        reference: &mut Pcg32,
    ) -> (Self::Report, Learned);
    /// Ends the trial on both sides.
    fn end_trial(&mut self);
    /// Committed nodes: (core, reference).
    fn nodes(&self) -> (usize, usize);
    /// (largest template difference, largest confidence difference) over the common nodes.
    fn weight_diff(&self) -> (f64, f64);
    /// The reference's network takes the core's nodes (widened to `f64`).
    fn adopt_core_nodes(&mut self);
}

/// A core agent and a reference agent of the same kind: [`super::TdPair`] or
/// [`super::ReactivePair`].
#[derive(Debug, Clone)]
pub struct Agents<Core, Reference> {
    pub(crate) core: Box<Core>,
    pub(crate) reference: Reference,
    /// The reference network before the current learning step.
    pub(crate) shadow: RefNetwork,
    /// The state at the last `act`, widened.
    pub(crate) state: Vec<f64>,
}

impl<Core, Reference> Agents<Core, Reference> {
    /// Both agents; the shadow starts as a copy of the reference's (empty) network.
    pub(crate) fn of(core: Core, reference: Reference, network: &RefNetwork) -> Self {
        Self {
            core: Box::new(core),
            shadow: network.clone(),
            reference,
            state: Vec::new(),
        }
    }

    /// The core agent.
    pub fn core(&self) -> &Core {
        &self.core
    }

    /// The reference agent.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }
}

/// Committed nodes of both networks: (core, reference).
pub(crate) fn node_counts<const S: usize, const A: usize, const C: usize>(
    core: &Falcon<f32, S, A, C>,
    reference: &RefNetwork,
) -> (usize, usize) {
    (core.len(), reference.len())
}

/// (largest template difference, largest confidence difference) over the common nodes.
pub(crate) fn weight_diff<const S: usize, const A: usize, const C: usize>(
    core: &Falcon<f32, S, A, C>,
    reference: &RefNetwork,
) -> (f64, f64) {
    let d = NodeDiffs::of(core.categories(), reference.nodes());
    (d.weights(), d.confidences)
}

/// The reference network takes the core's nodes (widened to `f64`); returns its new shadow.
pub(crate) fn adopt<const S: usize, const A: usize, const C: usize>(
    core: &Falcon<f32, S, A, C>,
    reference: &mut RefNetwork,
) -> RefNetwork {
    *reference.nodes_mut() = widen_nodes(core.categories());
    reference.clone()
}

/// Brings `shadow` (a copy of `net` before its last learning step) up to date: the node that
/// learned is copied, the others only get their confidence and last-used step.
pub(crate) fn sync_shadow(shadow: &mut RefNetwork, net: &RefNetwork, changed: Option<usize>) {
    let dst = shadow.nodes_mut();
    let src = net.nodes();
    dst.truncate(src.len());
    for (i, s) in src.iter().enumerate() {
        match dst.get_mut(i) {
            None => dst.push(s.clone()),
            Some(d) if changed == Some(i) => d.clone_from(s),
            Some(d) => {
                d.confidence = s.confidence;
                d.last_used = s.last_used;
            }
        }
    }
}

/// `f32` values widened to `f64` (exact).
pub(crate) fn widen(values: &[f32]) -> Vec<f64> {
    values.iter().map(|&v| f64::from(v)).collect()
}

/// The one-hot vector of action `a` among `n`.
pub(crate) fn one_hot(n: usize, a: usize) -> Vec<f64> {
    let mut v = vec![0.0; n];
    v[a] = 1.0;
    v
}

/// A winner as a node index (`None`: the uncommitted node).
pub fn winner_index(w: Winner) -> Option<usize> {
    match w {
        Winner::Committed(j) => Some(j),
        Winner::Uncommitted => None,
    }
}

/// One prediction of both sides: the reference's winner and choice values come from its
/// prediction of `x`; a different core winner is explained by the prediction replay.
pub(crate) struct Prediction<'a> {
    pub(crate) label: String,
    pub(crate) actions: Vec<usize>,
    pub(crate) net: &'a RefNetwork,
    pub(crate) x: [&'a [f64]; 3],
    pub(crate) gamma: [f64; 3],
    pub(crate) core: (Winner, f64),
}

impl Prediction<'_> {
    /// The winners of both sides, with the near-tie that explains a difference.
    pub(crate) fn compare(self) -> WinnerPair {
        let (winner, t) = self
            .net
            .predict(self.x[0], self.x[1], self.x[2], self.gamma);
        let core = winner_index(self.core.0);
        let near_tie = (core != winner)
            .then(|| {
                replay::near_tie(
                    self.net,
                    self.x,
                    self.gamma,
                    Search::Prediction,
                    SearchEnd::Predicted(core),
                    &Tolerances::F32_AGAINST_F64,
                )
            })
            .flatten();
        WinnerPair {
            label: self.label,
            actions: self.actions,
            core,
            reference: winner,
            core_choice: self.core.1,
            reference_choice: winner.map_or(t[t.len() - 1], |j| t[j]),
            margin: top_two_margin(t.iter().copied()).unwrap_or(f64::INFINITY),
            near_tie,
        }
    }
}

/// Classifies a learning step: `None` when the outcomes agree, otherwise the mismatch in words
/// and the near-tie that explains it.
pub(crate) fn classify(
    before: &RefNetwork,
    x: [&[f64]; 3],
    gamma: [f64; 3],
    clock: u64,
    core: &LearnOutcome,
    reference: &RefLearnOutcome,
) -> Option<(String, Option<String>)> {
    let (c, r) = (outcome_text(core), ref_outcome_text(reference));
    (c != r).then(|| {
        (
            format!("learning: core {c}, reference {r}"),
            replay::near_tie(
                before,
                x,
                gamma,
                Search::Learning { clock },
                SearchEnd::of_core(core),
                &Tolerances::F32_AGAINST_F64,
            ),
        )
    })
}

/// The core's learning outcome in words (the node it names, not the evicted confidence).
fn outcome_text(o: &LearnOutcome) -> String {
    match *o {
        LearnOutcome::Resonated { index } => format!("resonated with {index}"),
        LearnOutcome::Committed { index } => format!("committed {index}"),
        LearnOutcome::Evicted { index, .. } => format!("evicted {index}"),
        LearnOutcome::Overwritten { index } => format!("overwrote {index}"),
        LearnOutcome::Dropped => "dropped".into(),
        LearnOutcome::Merged { index } => format!("merged into {index}"),
    }
}

/// The reference's learning outcome in the words of [`outcome_text`].
fn ref_outcome_text(o: &RefLearnOutcome) -> String {
    match *o {
        RefLearnOutcome::Resonated(j) => format!("resonated with {j}"),
        RefLearnOutcome::Committed(j) => format!("committed {j}"),
        RefLearnOutcome::Evicted { index, .. } => format!("evicted {index}"),
        RefLearnOutcome::Overwritten(j) => format!("overwrote {j}"),
        RefLearnOutcome::Dropped => "dropped".into(),
        RefLearnOutcome::Merged(j) => format!("merged into {j}"),
    }
}
