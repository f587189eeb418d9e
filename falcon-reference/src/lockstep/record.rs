//! What a lockstep run found: the counters, the largest differences and the first divergences.

use rand_pcg::Pcg32;

#[cfg(doc)]
use super::tolerance::{CONFIDENCE_TOLERANCE, Q_TOLERANCE};

/// A difference between core and reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DivergenceKind {
    /// A prediction picked different winners.
    Winner,
    /// The agents chose different actions.
    Action,
    /// A learning presentation had different outcomes (or R-FALCON judged the step differently).
    Learn,
    /// The node counts differ.
    NodeCount,
    /// A template value differs by more than [`Q_TOLERANCE`] or a confidence by more than
    /// [`CONFIDENCE_TOLERANCE`].
    Weights,
}

/// The first disagreement of a lockstep run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Divergence {
    /// What disagreed.
    pub kind: DivergenceKind,
    /// The trial (1-based).
    pub trial: u32,
    /// The move number within the trial (1-based).
    pub step: u32,
    /// The core's action at that step.
    pub core_action: Option<usize>,
    /// The reference's action at that step.
    pub reference_action: Option<usize>,
    /// The core's values per action (Q, or R-FALCON's action-template readout); `None` for
    /// invalid actions.
    pub core_values: Vec<Option<f64>>,
    /// The reference's values per action.
    pub reference_values: Vec<Option<f64>>,
    /// The reference's margin between its two largest choice values (the smallest over the
    /// queries of the step; infinite when only the uncommitted node competes).
    pub choice_margin: f64,
    /// The reference's margin between its two largest values among the valid actions.
    pub value_margin: Option<f64>,
    /// What differed, in words.
    pub detail: String,
    /// The near-tie that explains it (`None`: unexplained, a discrepancy).
    pub near_tie: Option<String>,
}

/// The counters of a lockstep run: what was compared, what differed, and whether a near-tie
/// explains it.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Record {
    /// Moves made.
    pub steps: u64,
    /// Moves where the actions differed.
    pub action_disagreements: u64,
    /// Action disagreements explained by a near-tie (of Q values, or of a winner at that step).
    pub action_near_ties: u64,
    /// Largest |Q_core − Q_ref| over the valid actions of every query whose winners agree
    /// (R-FALCON: the action-template readout). A near-tie winner mismatch reads another node's
    /// value; those queries are counted in `near_ties` instead.
    pub max_q_diff: f64,
    /// Largest |Q_new,core − Q_new,ref| over the learning steps without a near-tie (TD-FALCON):
    /// a near-tie of the cached Q(s, a) or of the next-state value M changes the TD target.
    pub max_q_new_diff: f64,
    /// Largest |T_core − T_ref| of the winner's choice value, over queries with the same winner.
    pub max_choice_diff: f64,
    /// Largest template difference over the nodes, while the node counts agree.
    pub max_weight_diff: f64,
    /// Largest confidence difference over the nodes, while the node counts agree.
    pub max_confidence_diff: f64,
    /// Largest |ε_core − ε_ref| at the start of a trial (before the reference takes the core's).
    pub max_epsilon_diff: f64,
    /// Largest |nodes_core − nodes_ref| after any step (after a near-tie re-synchronization).
    pub node_count_diff_max: usize,
    /// Winner queries compared.
    pub winner_queries: u64,
    /// Queries whose winners differed.
    pub winner_mismatches: u64,
    /// Of those, the near-ties ([`crate::lockstep::replay`] reaches the core's winner).
    pub near_ties: u64,
    /// Learning presentations compared.
    pub presentations: u64,
    /// Learning presentations whose outcomes differed.
    pub learn_mismatches: u64,
    /// Of those, the near-ties ([`crate::lockstep::replay`] reaches the core's outcome).
    pub learn_near_ties: u64,
    /// Steps after which the reference adopted the core's nodes because the step had a near-tie
    /// (0 when strict).
    pub node_resyncs: u64,
    /// Steps after which a template value differed by more than [`Q_TOLERANCE`] or a confidence
    /// by more than [`CONFIDENCE_TOLERANCE`] (with equal node counts).
    pub weight_mismatches: u64,
    /// Disagreements of any kind that no near-tie explains: discrepancies.
    pub unexplained: u64,
    /// Times the reference's generator was re-synchronized to the core's.
    pub rng_resyncs: u64,
    /// The first disagreement, `None` (JSON `null`) if there was none.
    pub first_divergence: Option<Divergence>,
    /// The first disagreement that no near-tie explains, `None` if there was none.
    pub first_unexplained: Option<Divergence>,
}

impl Record {
    /// The fraction of moves where both chose the same action (1 before the first move).
    pub fn action_agreement(&self) -> f64 {
        if self.steps == 0 {
            1.0
        } else {
            (self.steps - self.action_disagreements) as f64 / self.steps as f64
        }
    }

    /// Compares the winners and values of a query; returns the first near-tie winner mismatch.
    pub(crate) fn absorb_query(&mut self, q: &Query, at: (u32, u32)) -> Option<String> {
        let mut tie = None;
        for w in &q.winners {
            self.winner_queries += 1;
            if w.core == w.reference {
                self.max_choice_diff = self
                    .max_choice_diff
                    .max((w.core_choice - w.reference_choice).abs());
                for &a in &w.actions {
                    if let (Some(c), Some(r)) = (q.core_values[a], q.reference_values[a]) {
                        self.max_q_diff = self.max_q_diff.max((c - r).abs());
                    }
                }
                continue;
            }
            self.winner_mismatches += 1;
            let name = |n: Option<usize>| {
                n.map_or_else(|| "uncommitted".to_string(), |j| format!("node {j}"))
            };
            let detail = format!(
                "winner of {}: core {} (T = {:.9}), reference {} (T = {:.9})",
                w.label,
                name(w.core),
                w.core_choice,
                name(w.reference),
                w.reference_choice,
            );
            let near = w.near_tie.clone();
            if near.is_some() {
                self.near_ties += 1;
                tie = tie.or_else(|| near.clone());
            }
            self.diverge(DivergenceKind::Winner, at, q, (None, None), detail, near);
        }
        tie
    }

    pub(crate) fn diverge(
        &mut self,
        kind: DivergenceKind,
        (trial, step): (u32, u32),
        q: &Query,
        (core_action, reference_action): (Option<usize>, Option<usize>),
        detail: String,
        near_tie: Option<String>,
    ) {
        let unexplained = near_tie.is_none();
        if unexplained {
            self.unexplained += 1;
        }
        if self.first_divergence.is_some() && (!unexplained || self.first_unexplained.is_some()) {
            return;
        }
        let d = Divergence {
            kind,
            trial,
            step,
            core_action,
            reference_action,
            core_values: q.core_values.clone(),
            reference_values: q.reference_values.clone(),
            choice_margin: q
                .winners
                .iter()
                .map(|w| w.margin)
                .fold(f64::INFINITY, f64::min),
            value_margin: top_two_margin(q.reference_values.iter().flatten().copied()),
            detail,
            near_tie,
        };
        if unexplained && self.first_unexplained.is_none() {
            self.first_unexplained = Some(d.clone());
        }
        if self.first_divergence.is_none() {
            self.first_divergence = Some(d);
        }
    }

    pub(crate) fn resync(&mut self, core: &Pcg32, reference: &mut Pcg32) {
        if core != reference {
            *reference = core.clone();
            self.rng_resyncs += 1;
        }
    }
}

/// The gap between the largest and the second largest value (`None` with fewer than two).
pub(crate) fn top_two_margin(values: impl Iterator<Item = f64>) -> Option<f64> {
    let mut best = f64::NEG_INFINITY;
    let mut second = f64::NEG_INFINITY;
    let mut n = 0;
    for v in values {
        n += 1;
        if v > best {
            second = best;
            best = v;
        } else if v > second {
            second = v;
        }
    }
    (n >= 2).then_some(best - second)
}

/// One prediction's winners on both sides (opaque outside the engine).
#[derive(Debug)]
pub struct WinnerPair {
    pub(crate) label: String,
    /// The actions whose values this prediction determines.
    pub(crate) actions: Vec<usize>,
    pub(crate) core: Option<usize>,
    pub(crate) reference: Option<usize>,
    pub(crate) core_choice: f64,
    pub(crate) reference_choice: f64,
    /// The reference's margin between its two largest choice values.
    pub(crate) margin: f64,
    /// When the winners differ: the near-tie that lets the reference's search reach the core's
    /// winner (`None`: unexplained).
    pub(crate) near_tie: Option<String>,
}

/// The side-effect-free value query of a state on both sides (opaque outside the engine).
#[derive(Debug)]
pub struct Query {
    pub(crate) core_values: Vec<Option<f64>>,
    pub(crate) reference_values: Vec<Option<f64>>,
    pub(crate) winners: Vec<WinnerPair>,
}

/// What a learning step compared: the Q_new difference and a mismatch (in words) with the
/// near-tie that explains it.
#[derive(Debug)]
pub struct Learned {
    pub(crate) q_new_diff: Option<f64>,
    pub(crate) mismatch: Option<(String, Option<String>)>,
}
