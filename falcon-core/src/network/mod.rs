//! The FALCON network (`docs/algorithm.md` §3, §4 and §8): code activation and competition,
//! template matching, match tracking, template learning, node creation, node confidence and the
//! capacity policy.
//!
//! # Contract
//!
//! - [`Falcon`] stores at most `CAP` committed category nodes inline (no allocation); the
//!   uncommitted node is implicit (all ones, see [`crate::category`]), so there is always
//!   exactly one. Its size is `CAP` times a per-node constant plus a constant (the crate docs
//!   give the bytes).
//! - [`Falcon::predict`] and [`Falcon::predict_actions`] are the competition of §3 (and §6.2's
//!   value query: one prediction per action); [`Falcon::learn`] is the search of §4 with the
//!   capacity policy of §8 when the uncommitted node wins a full network. [`LearnOutcome`] says
//!   what a presentation did; the committed count never exceeds `CAP`.
//! - Comparisons are exact; ties go to the lowest index and the uncommitted node ranks after
//!   every committed node of equal choice value. Every result is determined by the inputs and
//!   the network's state, bit for bit.
//! - The network keeps the *state pass* of the last state it was shown: the state overlaps and
//!   state terms of every node (and, after [`Falcon::predict_actions`], the value query). A
//!   prediction followed by the learning presentation of the same state reads every state
//!   template once; learning refreshes the pass for the nodes it changed. The pass is a cache:
//!   every result is the one the definitions give without it.
//!
//! # Where each concern lives
//!
//! | module | concern | section |
//! |---|---|---|
//! | `choice` | the choice function T_j, the uncommitted node's value, the winner | §3 |
//! | `search` | the learning search: resonance, reset, match tracking | §4 |
//! | `template` | template learning and node creation | §4 |
//! | `confidence` | reinforcement, penalty, decay, pruning | §8 |
//! | `capacity` | what a full network does ([`CapacityPolicy`]) | §8 |
//! | `twins` | the closest-compatible-pair index of [`CapacityPolicy::EvictRedundant`] | §8 |
//! | `value_query` | the best node per action for one state | §6.2 |
//! | `state_pass` | the state pass this network keeps | §3 |
//! | `oracle` | debug-build checks of the caches against the definitions | |
//!
//! What each shortcut costs and saves is measured in `docs/performance.md`; how the capacity
//! policies compare in `docs/capacity.md`.

mod capacity;
mod choice;
mod confidence;
mod oracle;
mod search;
pub(crate) mod state_pass;
mod template;
#[cfg(test)]
mod tests;
mod twins;
pub(crate) mod value_query;

use choice::width;
pub use choice::{Choice, Winner};
pub use search::LearnOutcome;

use crate::category::Category;
use crate::field::{ActionSet, Pattern, one_hot_index};
use crate::params::{CapacityPolicy, Config};
use crate::scalar::Scalar;
use state_pass::StatePass;
use twins::Twins;

/// Counters of the capacity policy and other rare events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Stats {
    /// Nodes evicted to make room (§8).
    pub evictions: u32,
    /// Patterns dropped because the network was full.
    pub drops: u32,
    /// Nodes removed by [`Falcon::prune`].
    pub pruned: u32,
    /// Perfect-state(-and-action)-match overwrites (§4).
    pub overwrites: u32,
}

/// The network's parameters, converted to its scalar once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct NetParams<S> {
    pub(crate) choice: [S; 3],
    pub(crate) learning_rate: [S; 3],
    /// The configured contribution vector γ, which the nodes' cached action terms and the
    /// state pass's terms use.
    pub(crate) contribution: [S; 3],
    pub(crate) vigilance: [S; 3],
    pub(crate) prediction_vigilance: [S; 3],
    pub(crate) predict_with_vigilance: bool,
    pub(crate) match_tracking: S,
    pub(crate) overwrite: bool,
    pub(crate) overwrite_state_action: bool,
    pub(crate) on_capacity: CapacityPolicy,
    pub(crate) initial_confidence: S,
    pub(crate) reinforce: S,
    pub(crate) penalize: S,
    pub(crate) decay: S,
    pub(crate) prune_threshold: S,
    /// 1 / (α_k + n_k): the inverse choice denominators of the all-ones uncommitted node.
    pub(crate) uncommitted_inverse: [S; 3],
}

impl<S: Scalar> NetParams<S> {
    /// The parameters of `config` for fields of the given widths.
    fn new(config: &Config, widths: [usize; 3]) -> Self {
        let p = config.params();
        let c = &p.confidence;
        let s = S::from_f32;
        let choice = p.choice.map(s);
        let mut uncommitted_inverse = [S::ZERO; 3];
        for ((inv, a), n) in uncommitted_inverse.iter_mut().zip(&choice).zip(widths) {
            *inv = S::ONE.sat_div(a.sat_add(width::<S>(n)));
        }
        Self {
            choice,
            learning_rate: p.learning_rate.map(s),
            contribution: p.contribution.map(s),
            vigilance: p.vigilance.map(s),
            prediction_vigilance: p.prediction_vigilance.map(s),
            predict_with_vigilance: p.prediction_vigilance.iter().any(|&v| v > 0.0),
            match_tracking: s(p.match_tracking),
            overwrite: p.overwrite_on_perfect_state_match,
            overwrite_state_action: p.overwrite_on_perfect_state_action_match,
            on_capacity: p.on_capacity,
            initial_confidence: s(c.initial),
            reinforce: s(c.reinforce),
            penalize: s(c.penalize),
            decay: s(c.decay),
            prune_threshold: s(c.prune_threshold),
            uncommitted_inverse,
        }
    }
}

/// The network proper: the committed nodes, the parameters, the step clock, the counters and
/// the capacity policy's index. Every algorithm of the network is an `impl` block of it, one
/// file per concern; [`Falcon`] is this plus the state pass it keeps.
#[derive(Debug, Clone)]
pub(crate) struct Network<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> {
    pub(crate) nodes: heapless::Vec<Category<S, STATE, ACTION>, CAP, u16>,
    pub(crate) params: NetParams<S>,
    pub(crate) clock: u32,
    pub(crate) stats: Stats,
    pub(crate) twins: Twins<S, CAP>,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Network<S, STATE, ACTION, CAP>
{
    #[inline(always)]
    fn new(config: &Config) -> Self {
        Self {
            nodes: heapless::Vec::new(),
            params: NetParams::new(config, [STATE, ACTION, 2]),
            clock: 0,
            stats: Stats::default(),
            twins: Twins::new(),
        }
    }

    /// Whether `gamma` is the configured contribution vector, which the nodes' cached action
    /// terms and the state pass's terms use.
    #[inline]
    pub(crate) fn uses_contribution(&self, gamma: &[S; 3]) -> bool {
        *gamma == self.params.contribution
    }

    /// Whether the value query is a pure competition (no prediction vigilance), so that a
    /// state pass can keep it.
    #[inline]
    pub(crate) fn caches_queries(&self) -> bool {
        !self.params.predict_with_vigilance
    }
}

/// A FALCON network of at most `CAP` committed category nodes over a state field of `STATE`
/// values and an action field of `ACTION` values (the reward field has two).
///
/// ```
/// use falcon_core::{Falcon, InputPolicy, LearnOutcome, Params, Pattern, Winner};
/// let config = Params::delayed_reward().check().unwrap();
/// let mut net = Falcon::<f32, 2, 2, 8>::new(&config);
/// let p = Pattern::new(&[0.25, 0.75], &[1.0, 0.0], &[0.9, 0.1], InputPolicy::Reject).unwrap();
/// let gamma = net.contribution();
/// assert_eq!(net.learn(&p, &gamma), LearnOutcome::Committed { index: 0 });
/// assert_eq!(net.predict(&p, &gamma).winner, Winner::Committed(0));
/// assert_eq!(net.len(), 1);
/// ```
#[derive(Debug, Clone)]
pub struct Falcon<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> {
    pub(crate) net: Network<S, STATE, ACTION, CAP>,
    pub(crate) pass: StatePass<S, STATE, ACTION, CAP>,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Falcon<S, STATE, ACTION, CAP>
{
    /// The maximum number of committed nodes.
    pub const CAPACITY: usize = CAP;

    /// An empty network (only the uncommitted node) with the given parameters.
    #[inline(always)]
    pub fn new(config: &Config) -> Self {
        const {
            assert!(
                CAP > 0,
                "a network needs room for at least one committed node"
            )
        };
        const { assert!(ACTION <= 32, "at most 32 actions") };
        const {
            assert!(
                CAP < twins::NO_TWIN as usize,
                "at most 65533 committed nodes"
            )
        };
        Self {
            net: Network::new(config),
            pass: StatePass::new(),
        }
    }

    /// The number of committed nodes (the uncommitted node is not counted).
    pub fn len(&self) -> usize {
        self.net.nodes.len()
    }

    /// Whether no node is committed yet.
    pub fn is_empty(&self) -> bool {
        self.net.nodes.is_empty()
    }

    /// The committed nodes, in index order.
    pub fn categories(&self) -> &[Category<S, STATE, ACTION>] {
        &self.net.nodes
    }

    /// The configured contribution parameters γ (§2), as the network's scalar.
    pub fn contribution(&self) -> [S; 3] {
        self.net.params.contribution
    }

    /// The step clock: the number of [`Falcon::end_step`] calls so far.
    pub fn clock(&self) -> u32 {
        self.net.clock
    }

    /// Counters of evictions, drops, prunes and overwrites.
    pub fn stats(&self) -> Stats {
        self.net.stats
    }

    /// Code activation and competition (§3): the winner for `pattern`, with contribution
    /// parameters `gamma`. With a prediction vigilance above 0, nodes that fail template matching
    /// are passed over (no match tracking).
    ///
    /// The network keeps the state pass of `pattern`'s state, so that learning it next reads
    /// no state template again.
    pub fn predict(&mut self, pattern: &Pattern<S, STATE, ACTION>, gamma: &[S; 3]) -> Choice<S> {
        let known = self.pass.ensure(&self.net, &pattern.state);
        self.net.predict(pattern, gamma, Some(known))
    }

    /// The winners of the value query (§6.2) for every action in `valid`: the state `state`,
    /// the one-hot action `a` and the reward field set to (1, 1).
    ///
    /// Returns, per action, the winner and its choice value (`None` for actions not in
    /// `valid`), identical to calling [`Falcon::predict`] once per action. One pass over the
    /// state templates serves all actions, and the network keeps it: a [`Falcon::learn`] of
    /// `state` next reads no state template and, when it resonates with the winner of its
    /// action, computes no other node's choice value.
    pub fn predict_actions(
        &mut self,
        state: &[S; STATE],
        valid: ActionSet,
        gamma: &[S; 3],
    ) -> [Option<Choice<S>>; ACTION] {
        self.pass.ensure(&self.net, state);
        if self.net.uses_contribution(gamma)
            && let Some(query) = self.pass.query(&self.net)
        {
            return query.finish(valid);
        }
        self.net
            .predict_actions(state, valid, gamma, self.pass.values_for(state))
    }

    /// A learning presentation (§4): search, resonance or reset with match tracking,
    /// template learning, node creation, and the capacity policy when full.
    pub fn learn(&mut self, pattern: &Pattern<S, STATE, ACTION>, gamma: &[S; 3]) -> LearnOutcome {
        let known = self.pass.values_for(&pattern.state);
        let first = one_hot_index(&pattern.action)
            .filter(|_| known.is_some() && self.net.uses_contribution(gamma))
            .and_then(|a| self.pass.kept_winner(a));
        let outcome = self.net.learn(pattern, gamma, known, first);
        self.pass.refresh(&self.net, outcome.changed_nodes(), false);
        outcome
    }

    /// Reinforces node `index`: c ← c + η(1 − c) (§8). Does nothing for an unknown index.
    pub fn reinforce(&mut self, index: usize) {
        self.net.reinforce(index);
    }

    /// Penalizes node `index`: c ← c − ζc (§8). Does nothing for an unknown index.
    pub fn penalize(&mut self, index: usize) {
        self.net.penalize(index);
    }

    /// Ends a step: decays every confidence, c ← c − δc, and advances the step clock (§8).
    /// The agents call it once per sense-act-learn step.
    pub fn end_step(&mut self) {
        self.net.end_step();
    }

    /// Removes every node whose confidence is below the prune threshold τ (§8), keeping the
    /// order of the others. Returns how many were removed. Indices of later nodes shift.
    pub fn prune(&mut self) -> usize {
        let removed = self.net.prune();
        if removed > 0 {
            self.pass.invalidate();
        }
        removed
    }

    /// Rebuilds a network from its parts (for snapshots): the parameters, the committed nodes'
    /// templates, confidences and last-used steps, the step clock and the counters. Every
    /// value must already be validated; the inverse denominators are recomputed, so the result
    /// behaves exactly as the network the parts came from.
    #[cfg(feature = "snapshot")]
    pub(crate) fn from_parts(
        config: &Config,
        nodes: impl IntoIterator<Item = ([S; STATE], [S; ACTION], [S; 2], S, u32)>,
        clock: u32,
        stats: Stats,
    ) -> Self {
        let mut falcon = Self::new(config);
        let net = &mut falcon.net;
        for (state, action, reward, confidence, last_used) in nodes {
            let node = Category::new(
                (state, action, reward),
                &net.params.choice,
                net.params.contribution[1],
                confidence,
                last_used,
            );
            if net.nodes.push(node).is_err() {
                break;
            }
        }
        net.clock = clock;
        net.stats = stats;
        falcon
    }

    /// Writes the parameters the network runs with into the network part of `p` (for
    /// snapshots): converted back to `f32`, so exact for `f32` and the rounded values for a
    /// fixed-point scalar, which convert back to the same scalar values.
    #[cfg(feature = "snapshot")]
    pub(crate) fn export_params(&self, p: &mut crate::params::Params) {
        let n = &self.net.params;
        let f = S::to_f32;
        p.choice = n.choice.map(f);
        p.learning_rate = n.learning_rate.map(f);
        p.contribution = n.contribution.map(f);
        p.vigilance = n.vigilance.map(f);
        p.prediction_vigilance = n.prediction_vigilance.map(f);
        p.match_tracking = f(n.match_tracking);
        p.overwrite_on_perfect_state_match = n.overwrite;
        p.overwrite_on_perfect_state_action_match = n.overwrite_state_action;
        p.on_capacity = n.on_capacity;
        p.confidence = crate::params::ConfidenceParams {
            initial: f(n.initial_confidence),
            reinforce: f(n.reinforce),
            penalize: f(n.penalize),
            decay: f(n.decay),
            prune_threshold: f(n.prune_threshold),
        };
    }
}
