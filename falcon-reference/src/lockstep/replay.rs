//! The near-tie replay: whether a search can end where the other implementation's ended when
//! decisions that sit within the tolerances go the other way.
//!
//! It replays the reference's search (docs/algorithm.md §3 for a prediction; §4 for a learning
//! presentation, with the capacity rule of §8) on a reference network: candidates in decreasing
//! choice value, ties by index, the uncommitted node after committed nodes of equal value;
//! template matching against the current vigilance; for learning, match tracking, the
//! perfect-state-match overwrite and the capacity rule. At every decision that two
//! implementations may take differently it branches:
//!
//! - **the next candidate**: another remaining node whose choice value is within
//!   [`Tolerances::choice`] of the best one may come first (an exact tie counts too, unless the
//!   two nodes have the same templates on the channels that take part, so that both
//!   implementations compute the same value);
//! - **resonance**: a match value within [`Tolerances::matching`] of the vigilance it is tested
//!   against (the baseline, or the state vigilance raised by match tracking) may pass or fail,
//!   except a match against a vigilance of 0 (m ≥ 0 on both sides) and an exact match of 1
//!   against a vigilance of 1 on a channel that learns fast and whose input both sides hold
//!   exactly ([`Tolerances::exact_inputs`]; β = 1: its templates are minima of inputs, exact on
//!   both sides, so both compute m = 1; with β < 1 the templates round, and a match of 1 may be
//!   one ulp below it on the other side; and an input each side computes, like TD-FALCON's
//!   Q_new, may differ);
//! - **the overwrite option**: a state match within the tolerance below 1 may count as 1;
//! - **eviction**: any evictable node whose confidence is within [`Tolerances::confidence`] of
//!   the lowest may be the victim; for the redundancy policy, any pair whose state overlap is
//!   within [`Tolerances::overlap`] of the closest.
//!
//! [`reach`] returns the fewest such decisions that lead to the target (empty when the search
//! gets there without any), or `None` when no combination does: then the two outcomes differ by
//! more than rounding, a discrepancy. [`near_tie`] is the same, in words, for a mismatch.
//!
//! Used by the lockstep engine ([`crate::lockstep`]), the conformance tests and the fuzz target
//! that compares the fixed-point core with the `f32` core (on the `f32` network widened to
//! `f64`, with the fixed-point precision contract as its [`Tolerances`]).

use falcon_core::LearnOutcome;

use super::tolerance::Tolerances;
use crate::network::{RefLearnOutcome, RefNetwork, RefNode, and_norm};
use crate::params::RefOnCapacity;

/// Where a search ends (§3 for a prediction; §4 and the capacity rule of §8 for learning).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SearchEnd {
    /// Committed node `j` resonated and learned.
    Resonated(usize),
    /// The perfect-state-match overwrite replaced node `j`.
    Overwritten(usize),
    /// The uncommitted node won and the pattern became a new node.
    Committed,
    /// The uncommitted node won at capacity and node `j` was evicted for the pattern.
    Evicted(usize),
    /// The uncommitted node won at capacity and the pattern was dropped.
    Dropped,
    /// The uncommitted node won at capacity and the pattern was merged into node `j`.
    Merged(usize),
    /// A prediction chose node `j` (`None`: the uncommitted node).
    Predicted(Option<usize>),
}

impl SearchEnd {
    /// Where the core's search ended.
    pub fn of_core(outcome: &LearnOutcome) -> Self {
        match *outcome {
            LearnOutcome::Resonated { index } => Self::Resonated(index),
            LearnOutcome::Overwritten { index } => Self::Overwritten(index),
            LearnOutcome::Committed { .. } => Self::Committed,
            LearnOutcome::Evicted { index, .. } => Self::Evicted(index),
            LearnOutcome::Dropped => Self::Dropped,
            LearnOutcome::Merged { index } => Self::Merged(index),
        }
    }

    /// Where the reference's search ended.
    pub fn of_reference(outcome: &RefLearnOutcome) -> Self {
        match *outcome {
            RefLearnOutcome::Resonated(j) => Self::Resonated(j),
            RefLearnOutcome::Overwritten(j) => Self::Overwritten(j),
            RefLearnOutcome::Committed(_) => Self::Committed,
            RefLearnOutcome::Evicted { index, .. } => Self::Evicted(index),
            RefLearnOutcome::Dropped => Self::Dropped,
            RefLearnOutcome::Merged(j) => Self::Merged(j),
        }
    }
}

/// The most search states [`reach`] explores before it gives up (unexplained).
const NEAR_TIE_SEARCH_LIMIT: usize = 100_000;

/// Which search [`reach`] replays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Search {
    /// A learning presentation at step `clock` of the network (the step whose nodes cannot be
    /// evicted), from the baseline vigilance, with match tracking and the capacity rule.
    Learning {
        /// The network's step clock before the presentation.
        clock: u64,
    },
    /// A prediction: the prediction vigilance, no match tracking (§3 item 4).
    Prediction,
}

/// What an option of the redundancy policy does.
#[derive(Debug, Clone, Copy)]
enum Redundancy {
    /// Merge the pattern into node `j`.
    Merge(usize),
    /// Evict node `v` of a pair.
    Evict(usize),
    /// A pair whose nodes were both used in this step: the pattern merges instead.
    Blocked,
}

/// The fewest near-tie decisions (in words) that take the `search` for pattern `x` with
/// contributions `gamma` on `net` (the reference network *before* the presentation) to
/// `target`: empty when it gets there without any, `None` when it cannot (see the module docs).
pub fn reach(
    net: &RefNetwork,
    x: [&[f64]; 3],
    gamma: [f64; 3],
    search: Search,
    target: SearchEnd,
    tolerances: &Tolerances,
) -> Option<Vec<String>> {
    let replay = Replay {
        net,
        x,
        gamma,
        search,
        target,
        tol: *tolerances,
        t: net.choices(x, gamma),
        ones: [
            vec![1.0; x[0].len()],
            vec![1.0; x[1].len()],
            vec![1.0; x[2].len()],
        ],
        visited: std::cell::Cell::new(0),
    };
    let p = net.params();
    let rho = match search {
        Search::Learning { .. } => p.vigilance,
        Search::Prediction => p.prediction_vigilance,
    };
    let mut best: Option<Vec<String>> = None;
    replay.explore(vec![false; net.len()], rho, Vec::new(), &mut best);
    best
}

/// The near-tie that explains why the other implementation's search ended at `target` where
/// this one did not: [`reach`]'s decisions joined, `None` when none explains it (a discrepancy)
/// or when the search gets there without one (then nothing differed).
pub fn near_tie(
    net: &RefNetwork,
    x: [&[f64]; 3],
    gamma: [f64; 3],
    search: Search,
    target: SearchEnd,
    tolerances: &Tolerances,
) -> Option<String> {
    reach(net, x, gamma, search, target, tolerances)
        .filter(|flips| !flips.is_empty())
        .map(|flips| flips.join("; "))
}

/// The state of [`reach`]'s replay.
struct Replay<'a> {
    net: &'a RefNetwork,
    x: [&'a [f64]; 3],
    gamma: [f64; 3],
    search: Search,
    target: SearchEnd,
    tol: Tolerances,
    t: Vec<f64>,
    ones: [Vec<f64>; 3],
    visited: std::cell::Cell<usize>,
}

impl Replay<'_> {
    fn templates(&self, j: Option<usize>) -> [&[f64]; 3] {
        match j {
            Some(j) => self.net.weights(Some(j)),
            None => [&self.ones[0], &self.ones[1], &self.ones[2]],
        }
    }

    fn same_templates(&self, a: Option<usize>, b: Option<usize>) -> bool {
        let (wa, wb) = (self.templates(a), self.templates(b));
        (0..3).all(|k| self.gamma[k] <= 0.0 || wa[k] == wb[k])
    }

    fn value(&self, j: Option<usize>) -> f64 {
        j.map_or(self.t[self.net.len()], |j| self.t[j])
    }

    /// Records `flips` if the search ended at the target with fewer flips than the best so far.
    fn end(&self, end: SearchEnd, flips: Vec<String>, best: &mut Option<Vec<String>>) {
        if end == self.target && best.as_ref().is_none_or(|b| flips.len() < b.len()) {
            *best = Some(flips);
        }
    }

    fn explore(
        &self,
        excluded: Vec<bool>,
        rho: [f64; 3],
        flips: Vec<String>,
        best: &mut Option<Vec<String>>,
    ) {
        self.visited.set(self.visited.get() + 1);
        if self.visited.get() > NEAR_TIE_SEARCH_LIMIT
            || best.as_ref().is_some_and(|b| b.len() <= flips.len())
        {
            return;
        }
        let n = self.net.len();
        let t = &self.t;
        let mut order: Vec<usize> = (0..n).filter(|&i| !excluded[i]).collect();
        order.sort_by(|&a, &b| t[b].total_cmp(&t[a]).then(a.cmp(&b)));
        let split = order.iter().take_while(|&&i| t[i] >= t[n]).count();
        let sequence: Vec<Option<usize>> = order[..split]
            .iter()
            .map(|&i| Some(i))
            .chain([None])
            .chain(order[split..].iter().map(|&i| Some(i)))
            .collect();
        let name = |j: Option<usize>| {
            j.map_or_else(
                || "the uncommitted node".to_string(),
                |j| format!("node {j}"),
            )
        };
        let top = sequence[0];
        for (rank, &candidate) in sequence.iter().enumerate() {
            let gap = self.value(top) - self.value(candidate);
            let mut flips = flips.clone();
            if rank > 0 {
                if gap >= self.tol.choice {
                    break;
                }
                if gap == 0.0 && self.same_templates(top, candidate) {
                    continue;
                }
                flips.push(format!(
                    "{} before {} (choice values differ by {gap:.3e})",
                    name(candidate),
                    name(top)
                ));
            }
            match candidate {
                None => self.uncommitted(flips, best),
                Some(j) => self.candidate(j, excluded.clone(), rho, flips, best),
            }
        }
    }

    /// The uncommitted node won: the prediction's winner, or commit, or the capacity rule.
    fn uncommitted(&self, flips: Vec<String>, best: &mut Option<Vec<String>>) {
        let Search::Learning { clock } = self.search else {
            return self.end(SearchEnd::Predicted(None), flips, best);
        };
        let p = self.net.params();
        if self.net.len() < p.capacity {
            return self.end(SearchEnd::Committed, flips, best);
        }
        if p.on_capacity == RefOnCapacity::RefuseToLearn {
            return self.end(SearchEnd::Dropped, flips, best);
        }
        if p.on_capacity == RefOnCapacity::EvictRedundant {
            return self.redundant(clock, flips, best);
        }
        self.lowest_confidence_eviction(clock, flips, best);
    }

    /// The lowest-confidence eviction (ties: least recently used, then lowest index; never a
    /// node used in this step), with its near-ties: every candidate whose confidence is within
    /// [`Tolerances::confidence`] of the lowest.
    fn lowest_confidence_eviction(
        &self,
        clock: u64,
        flips: Vec<String>,
        best: &mut Option<Vec<String>>,
    ) {
        let mut victims: Vec<(usize, &RefNode)> = self
            .net
            .nodes()
            .iter()
            .enumerate()
            .filter(|(_, v)| v.last_used != clock)
            .collect();
        victims.sort_by(|(i, a), (j, b)| {
            a.confidence
                .total_cmp(&b.confidence)
                .then(a.last_used.cmp(&b.last_used))
                .then(i.cmp(j))
        });
        let Some(&(first, lowest)) = victims.first() else {
            return self.end(SearchEnd::Dropped, flips, best);
        };
        for &(v, node) in &victims {
            let gap = node.confidence - lowest.confidence;
            if gap >= self.tol.confidence {
                break;
            }
            let mut flips = flips.clone();
            if v != first {
                flips.push(format!(
                    "eviction of node {v} instead of node {first} (confidences differ by {gap:.3e})"
                ));
            }
            self.end(SearchEnd::Evicted(v), flips, best);
        }
    }

    /// `EvictRedundant` at capacity, with its near-ties: a candidate (node, input) or (node,
    /// node) pair whose state overlap is within [`Tolerances::overlap`] of the closest may be
    /// taken, a compatibility or value test within the match tolerance of its channel of its
    /// threshold may go either way, and either node of a pair whose confidences are within
    /// [`Tolerances::confidence`] may be the victim; an option whose tests pass within their
    /// tolerance is not certain. A pair whose nodes were both used in this
    /// step counts as closest all the same, and then the pattern merges into the closest node
    /// it may merge into (or, with none, the lowest-confidence eviction applies), as
    /// [`RefNetwork::learn`] does.
    fn redundant(&self, clock: u64, flips: Vec<String>, best: &mut Option<Vec<String>>) {
        let net = self.net;
        let rho = net.params().vigilance;
        let tol = self.tol;
        let near = |k: usize, v: f64, threshold: f64| (v - threshold).abs() < tol.matching[k];
        // (state overlap, whether it is certain, what it does)
        let mut options: Vec<(f64, bool, Redundancy)> = Vec::new();
        // A test passes for sure when it passes here and lies beyond the tolerance of its
        // threshold; within it, it may go either way.
        let passes = |k: usize, v: f64, threshold: f64| v >= threshold && !near(k, v, threshold);
        let may_pass = |k: usize, v: f64, threshold: f64| v >= threshold || near(k, v, threshold);
        let compat = |a: [&[f64]; 3], b: &RefNode| {
            let (o2, o3) = (and_norm(a[1], &b.action), and_norm(a[2], &b.reward));
            let sure = passes(1, o2, rho[1]) && passes(2, o3, rho[2]);
            let maybe = may_pass(1, o2, rho[1]) && may_pass(2, o3, rho[2]);
            maybe.then(|| (and_norm(a[0], &b.state), sure))
        };
        for (j, node) in net.nodes().iter().enumerate() {
            // The value test x₃,₁ ≤ w₃,₁, that is w₃,₁ ≥ x₃,₁.
            let (value, threshold) = (node.reward[0], self.x[2][0]);
            if !may_pass(2, value, threshold) {
                continue;
            }
            if let Some((o, sure)) = compat(self.x, node) {
                let sure = sure && passes(2, value, threshold);
                options.push((o, sure, Redundancy::Merge(j)));
            }
        }
        let merges = options.clone();
        let nodes = net.nodes();
        for (a, na) in nodes.iter().enumerate() {
            let t = [&na.state[..], &na.action[..], &na.reward[..]];
            for (b, nb) in nodes.iter().enumerate().skip(a + 1) {
                let Some((o, sure)) = compat(t, nb) else {
                    continue;
                };
                let usable: Vec<usize> = [a, b]
                    .into_iter()
                    .filter(|&v| nodes[v].last_used != clock)
                    .collect();
                let Some(&first) = usable.iter().min_by(|&&i, &&j| {
                    let (x, y) = (&nodes[i], &nodes[j]);
                    x.confidence
                        .total_cmp(&y.confidence)
                        .then(x.last_used.cmp(&y.last_used))
                        .then(i.cmp(&j))
                }) else {
                    options.push((o, sure, Redundancy::Blocked));
                    continue;
                };
                for &v in &usable {
                    let close =
                        (nodes[v].confidence - nodes[first].confidence).abs() < tol.confidence;
                    if v == first || close {
                        options.push((o, sure && v == first, Redundancy::Evict(v)));
                    }
                }
            }
        }
        self.closest(&options, clock, flips, best, &merges);
    }

    /// Takes the closest option that is certain (or the fallback if there is none), then every
    /// option within [`Tolerances::overlap`] of it or closer; `merges` are the options a
    /// blocked pair falls back to.
    fn closest(
        &self,
        options: &[(f64, bool, Redundancy)],
        clock: u64,
        flips: Vec<String>,
        best: &mut Option<Vec<String>>,
        merges: &[(f64, bool, Redundancy)],
    ) {
        let top = options
            .iter()
            .filter(|(_, sure, _)| *sure)
            .map(|(o, _, _)| *o)
            .fold(f64::NEG_INFINITY, f64::max);
        let mut chosen = false;
        let mut sorted = options.to_vec();
        // Stable: of equal overlaps, a merge (listed first) is taken before a pair.
        sorted.sort_by(|a, b| b.0.total_cmp(&a.0));
        for (o, sure, what) in sorted {
            if o < top - self.tol.overlap {
                break;
            }
            let mut flips = flips.clone();
            if !(sure && o == top) || chosen {
                flips.push(format!(
                    "redundancy choice {what:?} (state overlap {o:.6}, closest certain {top:.6})"
                ));
            }
            chosen |= sure && o == top;
            match what {
                Redundancy::Merge(j) => self.end(SearchEnd::Merged(j), flips, best),
                Redundancy::Evict(v) => self.end(SearchEnd::Evicted(v), flips, best),
                // Both nodes were used in this step: the closest merge instead.
                Redundancy::Blocked => self.closest(merges, clock, flips, best, &[]),
            }
        }
        if top == f64::NEG_INFINITY {
            // No certain option: the fallback of the rule.
            self.lowest_confidence_eviction(clock, flips, best);
        }
    }

    /// Committed node `j` is the candidate: template matching, then resonance (learning), the
    /// winner (prediction) or reset.
    fn candidate(
        &self,
        j: usize,
        mut excluded: Vec<bool>,
        rho: [f64; 3],
        flips: Vec<String>,
        best: &mut Option<Vec<String>>,
    ) {
        let p = self.net.params();
        let learning = matches!(self.search, Search::Learning { .. });
        if !learning && rho.iter().all(|&r| r <= 0.0) {
            // No prediction vigilance: the first candidate wins without a match test.
            return self.end(SearchEnd::Predicted(Some(j)), flips, best);
        }
        let m = self.net.match_values(Some(j), self.x);
        let near: Vec<usize> = (0..3)
            .filter(|&k| {
                (m[k] - rho[k]).abs() < self.tol.matching[k]
                    && rho[k] > 0.0
                    && !(m[k] == 1.0
                        && rho[k] == 1.0
                        && p.beta[k] == 1.0
                        && self.tol.exact_inputs[k])
            })
            .collect();
        excluded[j] = true;
        // Every combination of the near-tie channels going the other way.
        for mask in 0..(1u32 << near.len()) {
            let mut flips = flips.clone();
            let mut pass = [0, 1, 2].map(|k| m[k] >= rho[k]);
            for (bit, &k) in near.iter().enumerate() {
                if mask & (1 << bit) != 0 {
                    pass[k] = !pass[k];
                    flips.push(format!(
                        "node {j}: match {:.12} on channel {} {} vigilance {:.12}",
                        m[k],
                        k + 1,
                        if pass[k] { "passes" } else { "fails" },
                        rho[k]
                    ));
                }
            }
            if pass.iter().all(|&ok| ok) {
                let end = if learning {
                    SearchEnd::Resonated(j)
                } else {
                    SearchEnd::Predicted(Some(j))
                };
                self.end(end, flips, best);
                continue;
            }
            if !learning {
                self.explore(excluded.clone(), rho, flips, best);
                continue;
            }
            // The second option also needs a perfect action match (one-hot actions match
            // exactly or not at all, so no tolerance there).
            if p.overwrite_on_perfect_state_match
                || (p.overwrite_on_perfect_state_action_match && m[1] == 1.0)
            {
                let near_one = m[0] != 1.0 && 1.0 - m[0] < self.tol.matching[0];
                if m[0] == 1.0 || near_one {
                    let mut f = flips.clone();
                    if near_one {
                        f.push(format!("node {j}: state match {:.12} counts as 1", m[0]));
                    }
                    self.end(SearchEnd::Overwritten(j), f, best);
                    if !near_one {
                        continue;
                    }
                }
            }
            let mut rho = rho;
            if pass[0] {
                rho[0] = (m[0] + p.psi).min(1.0);
            }
            self.explore(excluded.clone(), rho, flips, best);
        }
    }
}
