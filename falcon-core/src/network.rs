//! The FALCON network: code activation, competition, readout, template matching, match tracking,
//! template learning and node creation (spec §3 and §4), with node confidence and the capacity
//! policy (spec §8).
//!
//! # Storage
//!
//! [`Falcon`] keeps its committed category nodes in a `heapless::Vec` of capacity `CAP`, inline
//! in the struct: no allocation, and the RAM is `CAP` times the size of a node plus a small
//! constant (see the crate docs for the byte count). The uncommitted node is implicit (see
//! [`crate::category`]).
//!
//! # Prediction (spec §3)
//!
//! Every node gets the choice value T_j = Σ_k γ_k |x_k ∧ w_jk| / (α_k + |w_jk|) (Eq. 1) over the
//! channels with γ_k > 0; the uncommitted node gets Σ_k γ_k |x_k| / (α_k + n_k). The largest T
//! wins; ties go to the lowest index, and the uncommitted node counts as the last index, so ties
//! go to committed nodes. Comparisons are exact. No template matching is done unless the
//! prediction vigilance is above 0.
//!
//! # Learning (spec §4)
//!
//! The search visits nodes in decreasing order of T (ties by index). For each candidate J it
//! computes the match m_k = |x_k ∧ w_Jk| / |x_k| (1 for an empty field) on all three channels.
//! If every m_k ≥ ρ_k the node resonates and learns w ← (1 − β)w + β(x ∧ w) (Eq. 4). Otherwise it
//! is reset for the rest of the presentation, and if the state channel passed while the action
//! or reward channel failed, match tracking raises ρ_1 ← min(m_1 + ψ, 1). The uncommitted node
//! always resonates, so the search ends; when it wins, its templates become the input and a new
//! node is committed.
//!
//! Because T does not depend on the vigilance, the order of the search is fixed once the choice
//! values are known: the next candidate is the best node *after* the last one reset, in that
//! order. The search therefore needs no per-node reset flags, only the choice values.
//!
//! A node that fails the state test at the current state vigilance is reset without effect
//! (match tracking needs the state channel to pass), and ρ_1 only rises during a presentation,
//! so such a node can be dropped for good. When the first candidate is reset, the search lists
//! only the nodes that pass the state test and rank above the uncommitted node (a stack buffer
//! of 6 bytes per node), drops those that fail whenever match tracking raises ρ_1, and picks the
//! next candidate among the rest: a delayed-reward presentation resets some 25 nodes in a row,
//! and each pick no longer scans every node. The visits that matter are exactly those of the
//! full search, in the same order.
//!
//! # Work per step
//!
//! A TD-FALCON step ([`crate::TdFalcon`]) reads every state template once: one pass computes,
//! per node, the state overlap |s ∧ w_1| and the *state term* γ_1·|s ∧ w_1|/(α_1 + |w_1|) of
//! Eq. (1) ([`Falcon::state_terms`]), and enters the node into the value query of that state
//! (the best node per action). The agent keeps all three and, after learning, refreshes only
//! the node that changed, so the next step's action selection, its learning search and a
//! capacity event read no state template and multiply nothing per node. Each node caches,
//! besides its inverse choice denominators, the action term γ_2·w_c/(α_2 + |w_2|) of its own
//! one-hot action (recomputed when it learns; only the channels whose template changed are
//! divided again). The pass reads only the values of a state up to its *binary tail*, a
//! suffix of zeros with at most one 1, as a one-hot field makes ([`Scalar::unit_overlap_tail`]:
//! the minefield's 8 bearing values cost one template read). The kernel for the tail's shape is
//! chosen once per pass and the loop over the nodes is compiled for each kernel, so a node pays
//! no dispatch; the state terms and the value query follow in loops of their own (a loop
//! that does more keeps fewer registers for the kernel). The capacity policy's twin search
//! takes the kernel of the binary tail of the node whose twin it seeks (templates lie in
//! `[0, 1]`). Every shortcut gives the same values, bit for bit, as the definitions.
//!
//! # Capacity (spec §8)
//!
//! When the uncommitted node wins and `CAP` nodes are committed, [`CapacityPolicy`] decides. The
//! committed count never exceeds `CAP`, and [`LearnOutcome`] reports what happened.
//!
//! - [`CapacityPolicy::EvictRedundant`] (the default) gives up the most redundant piece of
//!   knowledge. Two nodes, or a node and the pattern, are *compatible* when they code the same
//!   kind of knowledge: their action templates overlap by at least ρ̄_2 and their reward templates
//!   by at least ρ̄_3 (the baseline vigilance tests of Eq. 3 for inputs of norm 1, a one-hot
//!   action and a complement-coded reward (Q, 1 − Q)). Their closeness is the overlap of their
//!   state templates |w_1 ∧ v_1|. The policy takes the closest compatible pair among the
//!   committed nodes and the pattern:
//!   - if the pattern and a node form it, and the node's value w_3,1 (the Q it reads out) is at
//!     least the pattern's, the pattern is merged into the node by template learning (Eq. 4), as
//!     a resonance would, and the node then reads out exactly the pattern's value
//!     ([`LearnOutcome::Merged`]); a pattern of higher value is never merged this way, as the
//!     first-component readout (min Q) would lose it;
//!   - otherwise two committed nodes form it: the less confident of them (ties: less recently
//!     used, then lower index; never a node used in the current step) is evicted, its twin keeps
//!     coding nearly the same states, action and value, and the pattern takes its slot
//!     ([`LearnOutcome::Evicted`]);
//!   - with no compatible pair at all it falls back to the lowest-confidence eviction.
//! - [`CapacityPolicy::EvictLowestConfidence`] (spec §8 item 3) evicts the node of lowest
//!   confidence (ties: least recently used, then lowest index; never a node used in the current
//!   step) and reuses its slot.
//! - [`CapacityPolicy::RefuseToLearn`] drops the pattern.
//!
//! The closest pair is kept up to date incrementally, so a full network pays O(N · dims) per
//! capacity event, not the O(N² · dims) of a search over all pairs. For each node the network
//! stores its *twin* (the index of its closest compatible node, a `u16`) and their overlap (one
//! scalar): 6 bytes per node for `f32`. Learning only shrinks templates (Eq. 4 with fuzzy AND),
//! so the overlaps and compatibilities of a node that learns can only fall: a stored overlap
//! stays an upper bound and learning costs nothing extra. At a capacity event the node with the
//! largest stored overlap is checked against its twin (one pass over the templates); if the
//! overlap fell, that node's twin is searched again (one pass over the nodes), until the largest
//! stored overlap is exact. The pattern's pass over the nodes, needed for the merge anyway, also
//! updates every node the new node becomes the twin of; both passes take the pattern's state
//! overlaps from the learning search when it has them (the TD agent's cache), and two one-hot
//! action templates are compared by their one common weight. The result is exactly that of a search
//! over all pairs (ties: the lowest index, then the lowest twin index), checked in debug builds.
//! A commit below capacity, a prune, an overwrite or a rebuild from a snapshot marks the twins
//! unknown; the next capacity event searches them again, once.

use crate::category::Category;
use crate::field::{ActionSet, Pattern};
use crate::params::{CapacityPolicy, Config};
use crate::scalar::{BinaryTail, OverlapPass, Scalar, with_tail_kernel};

/// The winner of a code competition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Winner {
    /// Committed node `index`.
    Committed(usize),
    /// The uncommitted node.
    Uncommitted,
}

/// The winner of a prediction and its choice value T_J.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice<S> {
    /// The winning node.
    pub winner: Winner,
    /// Its choice value T_J (Eq. 1), for diagnostics.
    pub value: S,
}

/// What a learning presentation did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LearnOutcome {
    /// Node `index` resonated and learned the pattern.
    Resonated {
        /// The node.
        index: usize,
    },
    /// The uncommitted node won; the pattern is now committed node `index`.
    Committed {
        /// The new node.
        index: usize,
    },
    /// The network was full: node `index` was evicted and its slot now holds the pattern.
    Evicted {
        /// The reused slot.
        index: usize,
        /// The confidence the evicted node had.
        confidence: f32,
    },
    /// A perfect state match failed on another channel and the reference code's overwrite option
    /// replaced node `index` with the pattern (spec §4 step 5).
    Overwritten {
        /// The node.
        index: usize,
    },
    /// The network was full and the pattern was not learned.
    Dropped,
    /// The network was full and [`CapacityPolicy::EvictRedundant`] merged the pattern into node
    /// `index`, its closest compatible node (template learning, Eq. 4, without the vigilance
    /// test). The node now reads out the pattern's value.
    Merged {
        /// The node.
        index: usize,
    },
}

impl LearnOutcome {
    /// The node that now codes the pattern, if any.
    pub fn index(&self) -> Option<usize> {
        match *self {
            Self::Resonated { index }
            | Self::Committed { index }
            | Self::Evicted { index, .. }
            | Self::Overwritten { index }
            | Self::Merged { index } => Some(index),
            Self::Dropped => None,
        }
    }

    /// Every node whose templates this presentation changed. Caches of per-node values (such
    /// as the TD agent's state overlaps) refresh exactly these. A capacity policy that changes
    /// several nodes in one presentation must report all of them here.
    pub fn changed_nodes(&self) -> impl Iterator<Item = usize> + Clone {
        self.index().into_iter()
    }
}

/// Counters of the capacity policy and other rare events.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Stats {
    /// Nodes evicted to make room (spec §8 item 3).
    pub evictions: u32,
    /// Patterns dropped because the network was full.
    pub drops: u32,
    /// Nodes removed by [`Falcon::prune`].
    pub pruned: u32,
    /// Perfect-state-match overwrites (spec §4 step 5).
    pub overwrites: u32,
}

/// The network's parameters, converted to its scalar once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct NetParams<S> {
    choice: [S; 3],
    learning_rate: [S; 3],
    vigilance: [S; 3],
    prediction_vigilance: [S; 3],
    predict_with_vigilance: bool,
    match_tracking: S,
    overwrite: bool,
    on_capacity: CapacityPolicy,
    initial_confidence: S,
    reinforce: S,
    penalize: S,
    decay: S,
    prune_threshold: S,
    /// 1 / (α_k + n_k): the inverse choice denominators of the all-ones uncommitted node.
    uncommitted_inverse: [S; 3],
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
            vigilance: p.vigilance.map(s),
            prediction_vigilance: p.prediction_vigilance.map(s),
            predict_with_vigilance: p.prediction_vigilance.iter().any(|&v| v > 0.0),
            match_tracking: s(p.match_tracking),
            overwrite: p.overwrite_on_perfect_state_match,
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

/// The twin of a node whose twin is not known (see the module docs on capacity).
const UNKNOWN_TWIN: u16 = u16::MAX;

/// The twin of a node that no other node is compatible with.
const NO_TWIN: u16 = u16::MAX - 1;

/// The twins of [`CapacityPolicy::EvictRedundant`] (see the module docs): for every committed
/// node, the index of its closest compatible node and an upper bound of their state overlap,
/// exact when neither node has learned since it was found.
#[derive(Debug, Clone)]
struct Twins<S, const CAP: usize> {
    partner: [u16; CAP],
    overlap: [S; CAP],
    /// Whether the entries describe the current nodes.
    valid: bool,
}

impl<S: Scalar, const CAP: usize> Twins<S, CAP> {
    #[inline(always)]
    fn new() -> Self {
        Self {
            partner: [UNKNOWN_TWIN; CAP],
            overlap: [S::ZERO; CAP],
            valid: false,
        }
    }

    /// The twin of node `j` if it is known: `Some(None)` when no node is compatible with it.
    fn of(&self, j: usize) -> Option<Option<(usize, S)>> {
        let p = *self.partner.get(j)?;
        match p {
            UNKNOWN_TWIN => None,
            NO_TWIN => Some(None),
            p => Some(self.overlap.get(j).map(|&o| (usize::from(p), o))),
        }
    }

    fn set(&mut self, j: usize, twin: Option<(usize, S)>) {
        if let (Some(p), Some(o)) = (self.partner.get_mut(j), self.overlap.get_mut(j)) {
            match twin {
                Some((t, overlap)) => {
                    *p = t as u16;
                    *o = overlap;
                }
                None => *p = NO_TWIN,
            }
        }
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
    nodes: heapless::Vec<Category<S, STATE, ACTION>, CAP, u16>,
    params: NetParams<S>,
    contribution: [S; 3],
    clock: u32,
    stats: Stats,
    twins: Twins<S, CAP>,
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
        const { assert!(CAP < NO_TWIN as usize, "at most 65533 committed nodes") };
        Self {
            nodes: heapless::Vec::new(),
            params: NetParams::new(config, [STATE, ACTION, 2]),
            contribution: config.params().contribution.map(S::from_f32),
            clock: 0,
            stats: Stats::default(),
            twins: Twins::new(),
        }
    }

    /// The number of committed nodes (the uncommitted node is not counted).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether no node is committed yet.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The committed nodes, in index order.
    pub fn categories(&self) -> &[Category<S, STATE, ACTION>] {
        &self.nodes
    }

    /// The configured contribution parameters γ (spec §2), as the network's scalar.
    pub fn contribution(&self) -> [S; 3] {
        self.contribution
    }

    /// The step clock: the number of [`Falcon::end_step`] calls so far.
    pub fn clock(&self) -> u32 {
        self.clock
    }

    /// Counters of evictions, drops, prunes and overwrites.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// Rebuilds a network from its parts (for snapshots): the parameters, the committed nodes'
    /// templates, confidences and last-used steps, the step clock and the counters. Every
    /// value must already be validated; the inverse denominators are recomputed, so the result
    /// behaves exactly as the network the parts came from.
    #[cfg(feature = "serde")]
    pub(crate) fn from_parts(
        config: &Config,
        nodes: impl IntoIterator<Item = ([S; STATE], [S; ACTION], [S; 2], S, u32)>,
        clock: u32,
        stats: Stats,
    ) -> Self {
        let mut net = Self::new(config);
        for (state, action, reward, confidence, last_used) in nodes {
            let node = Category::new(
                (state, action, reward),
                &net.params.choice,
                net.contribution[1],
                confidence,
                last_used,
            );
            if net.nodes.push(node).is_err() {
                break;
            }
        }
        net.clock = clock;
        net.stats = stats;
        net
    }

    /// Writes the parameters the network runs with into the network part of `p` (for
    /// snapshots): converted back to `f32`, so exact for `f32` and the rounded values for a
    /// fixed-point scalar, which convert back to the same scalar values.
    #[cfg(feature = "serde")]
    pub(crate) fn export_params(&self, p: &mut crate::params::Params) {
        let n = &self.params;
        let f = S::to_f32;
        p.choice = n.choice.map(f);
        p.learning_rate = n.learning_rate.map(f);
        p.contribution = self.contribution.map(f);
        p.vigilance = n.vigilance.map(f);
        p.prediction_vigilance = n.prediction_vigilance.map(f);
        p.match_tracking = f(n.match_tracking);
        p.overwrite_on_perfect_state_match = n.overwrite;
        p.on_capacity = n.on_capacity;
        p.confidence = crate::params::ConfidenceParams {
            initial: f(n.initial_confidence),
            reinforce: f(n.reinforce),
            penalize: f(n.penalize),
            decay: f(n.decay),
            prune_threshold: f(n.prune_threshold),
        };
    }

    /// Code activation and competition (spec §3): the winner for `pattern`, with contribution
    /// parameters `gamma`. With a prediction vigilance above 0, nodes that fail template matching
    /// are passed over (no match tracking).
    pub fn predict(&self, pattern: &Pattern<S, STATE, ACTION>, gamma: &[S; 3]) -> Choice<S> {
        let mut scores = heapless::Vec::new();
        let uncommitted = self.score_all(pattern, gamma, None, &mut scores);
        if !self.params.predict_with_vigilance {
            return best_after(&scores, uncommitted, None);
        }
        let input_norms = input_norms(pattern);
        let mut previous = None;
        loop {
            let choice = best_after(&scores, uncommitted, previous);
            let Winner::Committed(j) = choice.winner else {
                return choice;
            };
            let o = self.overlaps(j, pattern, None);
            if passes(&o, &input_norms, &self.params.prediction_vigilance) {
                return choice;
            }
            previous = Some((choice.value, j));
        }
    }

    /// The winners of the TD-FALCON value query (spec §6.2) for every action in `valid`: the
    /// state `state`, the one-hot action `a` and the reward field set to (1, 1).
    ///
    /// Returns, per action, the winner and its choice value (`None` for actions not in
    /// `valid`). One pass over the weights serves all actions: the state term of Eq. (1) is
    /// shared, and the overlap of a one-hot action with a template is one template value. The
    /// result is identical to calling [`Falcon::predict`] once per action.
    pub fn predict_actions(
        &self,
        state: &[S; STATE],
        valid: ActionSet,
        gamma: &[S; 3],
    ) -> [Option<Choice<S>>; ACTION] {
        self.predict_actions_inner(state, valid, gamma, None)
    }

    /// [`Falcon::predict_actions`] with the state terms of every committed node given (see
    /// [`Falcon::state_terms`]): no state template is read and no state term computed.
    /// Identical results when the terms are current; with a `gamma` other than the configured
    /// contribution vector the terms are not used.
    pub fn predict_actions_with_state_terms(
        &self,
        state: &[S; STATE],
        state_terms: &[S],
        valid: ActionSet,
        gamma: &[S; 3],
    ) -> [Option<Choice<S>>; ACTION] {
        debug_assert!(!self.uses_contribution(gamma) || self.terms_are_current(state, state_terms));
        self.predict_actions_inner(state, valid, gamma, Some(state_terms))
    }

    fn predict_actions_inner(
        &self,
        state: &[S; STATE],
        valid: ActionSet,
        gamma: &[S; 3],
        terms: Option<&[S]>,
    ) -> [Option<Choice<S>>; ACTION] {
        let mut out = [None; ACTION];
        if self.params.predict_with_vigilance {
            for (a, slot) in out
                .iter_mut()
                .enumerate()
                .filter(|(a, _)| valid.contains(*a))
            {
                let pattern = Pattern {
                    state: *state,
                    action: crate::field::one_hot(a),
                    reward: [S::ONE; 2],
                };
                *slot = Some(self.predict(&pattern, gamma));
            }
            return out;
        }
        let gamma_state = gamma[0];
        match terms {
            Some(terms) if self.uses_contribution(gamma) => {
                self.predict_actions_by(state, valid, gamma, |j, _| {
                    terms.get(j).copied().unwrap_or(S::ZERO)
                })
            }
            _ => self.predict_actions_by(state, valid, gamma, |_, node| {
                state_term(gamma_state, S::overlap(state, &node.state), node)
            }),
        }
    }

    /// Whether `gamma` is the configured contribution vector, which the nodes' cached action
    /// terms and [`Falcon::state_terms`] use.
    fn uses_contribution(&self, gamma: &[S; 3]) -> bool {
        *gamma == self.contribution
    }

    /// The value query without prediction vigilance, with node j's state term of Eq. (1)
    /// (γ_1·|x_1 ∧ w_j1|/(α_1 + |w_j1|), 0 if γ_1 = 0) given by `state_term(j, node)`.
    fn predict_actions_by(
        &self,
        state: &[S; STATE],
        valid: ActionSet,
        gamma: &[S; 3],
        state_term: impl Fn(usize, &Category<S, STATE, ACTION>) -> S,
    ) -> [Option<Choice<S>>; ACTION] {
        let mut query = ValueQuery::new(self.uncommitted_query_score(state, gamma));
        let cached_action_term = gamma[1] == self.contribution[1];
        for (j, node) in self.nodes.iter().enumerate() {
            query.add(j, state_term(j, node), node, gamma, cached_action_term);
        }
        query.finish(valid)
    }

    /// The uncommitted node's choice value in the value query for `state`.
    fn uncommitted_query_score(&self, state: &[S; STATE], gamma: &[S; 3]) -> S {
        let x_state = S::norm(state);
        self.uncommitted_score([x_state, S::ONE, S::ONE.sat_add(S::ONE)], gamma)
    }

    /// Whether the TD agent's cached value queries ([`ValueQuery`]) apply: no prediction
    /// vigilance (the query is then a pure competition).
    pub(crate) fn caches_queries(&self) -> bool {
        !self.params.predict_with_vigilance
    }

    /// [`Falcon::state_terms`] and the value query for `state`, into `query` (in place: it is
    /// some 30 words), in one pass over the state templates and two loops over what it cached:
    /// [`ValueQuery::finish`] gives what [`Falcon::predict_actions`] returns with the
    /// configured contribution vector (when [`Falcon::caches_queries`]).
    pub(crate) fn state_terms_and_query(
        &self,
        state: &[S; STATE],
        overlaps: &mut [S],
        terms: &mut [S],
        query: &mut ValueQuery<S, ACTION>,
    ) {
        self.state_overlaps(state, overlaps);
        let uncommitted = self.uncommitted_query_score(state, &self.contribution);
        terms_from_overlaps(self.contribution[0], overlaps, &self.nodes, terms);
        self.query_from_terms(uncommitted, terms, query);
    }

    /// [`Falcon::query_from_terms`] when γ_1, γ_2 > 0 and γ_3 = 0, into `query` (new), with a
    /// one-hot node's slots updated inline: nodes come in index order, so a strictly larger
    /// value replaces a slot's node.
    fn plain_query(&self, terms: &[S], query: &mut ValueQuery<S, ACTION>) {
        let gamma = &self.contribution;
        for (j, (&base, node)) in terms.iter().zip(self.nodes.iter()).enumerate() {
            let c = usize::from(node.one_hot);
            match (query.own.get_mut(c), query.class_best.get_mut(c)) {
                (Some(own), Some(class)) => {
                    let t = base.sat_add(node.action_term);
                    if t > own.0 {
                        *own = (t, j as u16);
                    }
                    if base > class.0 {
                        *class = (base, j as u16);
                    }
                }
                _ => query.add(j, base, node, gamma, true),
            }
        }
    }

    /// Brings `query` (for the state whose current terms are `terms`) up to date after the
    /// nodes `changed` changed: a changed node that held no slot enters the slots it now
    /// qualifies for; if it held one (its value may have fallen), the query is computed again
    /// from the terms (no template is read).
    pub(crate) fn refresh_query(
        &self,
        query: &mut ValueQuery<S, ACTION>,
        terms: &[S],
        changed: impl Iterator<Item = usize>,
    ) {
        let gamma = &self.contribution;
        for j in changed {
            match (self.nodes.get(j), terms.get(j)) {
                (Some(node), Some(&t)) if !query.holds(j) => query.add(j, t, node, gamma, true),
                (Some(node), Some(&t)) if query.keeps(j, t, node, gamma) => {}
                _ => {
                    self.query_from_terms(query.uncommitted, terms, query);
                    return;
                }
            }
        }
        debug_assert!({
            let mut fresh = ValueQuery::new(query.uncommitted);
            self.query_from_terms(query.uncommitted, terms, &mut fresh);
            fresh == *query
        });
    }

    /// The value query from the state terms of every node (uncommitted value `uncommitted`),
    /// into `query` (in place: it is some 30 words). The common case (γ_1, γ_2 > 0, γ_3 = 0)
    /// has a loop of its own ([`Falcon::plain_query`]).
    fn query_from_terms(&self, uncommitted: S, terms: &[S], query: &mut ValueQuery<S, ACTION>) {
        *query = ValueQuery::new(uncommitted);
        let gamma = &self.contribution;
        if gamma[0] > S::ZERO && gamma[1] > S::ZERO && gamma[2] == S::ZERO {
            self.plain_query(terms, query);
        } else {
            for (j, (node, &t)) in self.nodes.iter().zip(terms).enumerate() {
                query.add(j, t, node, gamma, true);
            }
        }
    }

    /// A learning presentation (spec §4): search, resonance or reset with match tracking,
    /// template learning, node creation, and the capacity policy when full.
    pub fn learn(&mut self, pattern: &Pattern<S, STATE, ACTION>, gamma: &[S; 3]) -> LearnOutcome {
        self.learn_inner(pattern, gamma, None, None, None)
    }

    /// [`Falcon::learn`] with work a value query already did: the state overlaps
    /// |x_1 ∧ w_j^c1| and state terms of every committed node (as [`Falcon::state_terms`]
    /// computes them for `pattern`'s state), and optionally `winner`, the winner that
    /// [`Falcon::predict_actions`] found for `pattern`'s state and one-hot action. The learning
    /// search then reads no state template and computes no state term (with a `gamma` other
    /// than the configured contribution vector the terms are not used).
    ///
    /// With the reward channel out of the competition (γ_3 = 0) and no prediction vigilance,
    /// the value query's winner has the same choice value as the first candidate of the learning
    /// search, so the search starts there and computes the other nodes' choice values only if
    /// that node is reset. The result is identical to [`Falcon::learn`] when the inputs are
    /// current (checked by `debug_assert!`).
    pub fn learn_with_state_terms(
        &mut self,
        pattern: &Pattern<S, STATE, ACTION>,
        gamma: &[S; 3],
        state_overlaps: &[S],
        state_terms: &[S],
        winner: Option<Choice<S>>,
    ) -> LearnOutcome {
        debug_assert!(
            self.nodes
                .iter()
                .zip(state_overlaps)
                .all(|(n, &o)| o == S::overlap(&pattern.state, &n.state))
        );
        debug_assert!(self.terms_are_current(&pattern.state, state_terms));
        let terms = Some(state_terms).filter(|_| self.uses_contribution(gamma));
        let hint_valid = gamma[2] == S::ZERO && !self.params.predict_with_vigilance;
        let first = winner.filter(|_| hint_valid);
        self.debug_check_hint(pattern, gamma, state_overlaps, first);
        self.learn_inner(pattern, gamma, Some(state_overlaps), terms, first)
    }

    /// Debug builds: the winner hint `first` is the learning search's first candidate.
    fn debug_check_hint(
        &self,
        pattern: &Pattern<S, STATE, ACTION>,
        gamma: &[S; 3],
        state_overlaps: &[S],
        first: Option<Choice<S>>,
    ) {
        #[cfg(debug_assertions)]
        if let Some(w) = first {
            let mut scores = heapless::Vec::new();
            let u = self.score_all(pattern, gamma, Some(state_overlaps), &mut scores);
            debug_assert_eq!(
                best_after(&scores, u, None),
                w,
                "stale winner hint: {scores:?}"
            );
        }
        #[cfg(not(debug_assertions))]
        let _ = (pattern, gamma, state_overlaps, first);
    }

    /// The state overlaps |state ∧ w_j^c1| of every committed node into `overlaps`, and their
    /// *state terms* γ_1·(|state ∧ w_j^c1|·1/(α_1 + |w_j^c1|)) of the choice function (Eq. 1,
    /// with the configured contribution γ_1; 0 if it is 0) into `terms`. Both should hold at
    /// least [`Falcon::len`] values; extra entries are left alone.
    ///
    /// This is the one pass over the state templates that a TD-FALCON step needs: the value
    /// queries for the state ([`Falcon::predict_actions_with_state_terms`]) and the learning
    /// presentation of it ([`Falcon::learn_with_state_terms`]) then read no state template.
    pub fn state_terms(&self, state: &[S; STATE], overlaps: &mut [S], terms: &mut [S]) {
        self.state_overlaps(state, overlaps);
        terms_from_overlaps(self.contribution[0], overlaps, &self.nodes, terms);
    }

    /// The state overlaps |state ∧ w_j^c1| of every committed node into `overlaps`, with the
    /// kernel of the state's binary tail if it lies in `[0, 1]` (the same values).
    fn state_overlaps(&self, state: &[S; STATE], overlaps: &mut [S]) {
        let tail = in_unit_range(state).then(|| BinaryTail::of(state));
        let pass = OverlapsPass {
            net: self,
            state,
            overlaps,
        };
        with_tail_kernel(tail, state, pass);
    }

    /// [`Falcon::state_terms`] for node `j` alone: (overlap, term); zeros for an unknown index.
    pub fn state_term(&self, j: usize, state: &[S; STATE]) -> (S, S) {
        self.nodes.get(j).map_or((S::ZERO, S::ZERO), |node| {
            let o = S::overlap(state, &node.state);
            (o, state_term(self.contribution[0], o, node))
        })
    }

    /// Whether `terms` are the state terms of `state` (for `debug_assert!`).
    fn terms_are_current(&self, state: &[S; STATE], terms: &[S]) -> bool {
        terms.len() >= self.nodes.len()
            && self
                .nodes
                .iter()
                .enumerate()
                .all(|(j, _)| self.state_term(j, state).1 == terms[j])
    }

    /// The search of spec §4; `first`, if given, is the known winner of the competition.
    ///
    /// The search visits the nodes in decreasing order of T, and a node that fails the state
    /// test at the current state vigilance is reset without any effect (match tracking needs the
    /// state channel to pass, and a perfect state match passes it). The state vigilance only
    /// rises, so such a node fails for the rest of the presentation: the search keeps only the
    /// [`Candidates`] that pass it (and rank above the uncommitted node), drops those that fail
    /// whenever match tracking raises it, and picks the next one among the rest. The visits that
    /// matter are exactly those of the full search, in the same order.
    fn learn_inner(
        &mut self,
        pattern: &Pattern<S, STATE, ACTION>,
        gamma: &[S; 3],
        cache: Option<&[S]>,
        terms: Option<&[S]>,
        mut first: Option<Choice<S>>,
    ) -> LearnOutcome {
        let input_norms = input_norms(pattern);
        let mut vigilance = self.params.vigilance;
        let mut threshold = vigilance[0].sat_mul(input_norms[0]);
        let mut candidates: Option<Candidates<S, CAP>> = None;
        let mut previous = None;
        loop {
            let choice = match first.take() {
                Some(known) => known,
                None => {
                    let list = match &mut candidates {
                        Some(list) => list,
                        None => candidates.insert(
                            self.candidates(pattern, gamma, cache, terms, threshold, previous),
                        ),
                    };
                    list.take_best()
                }
            };
            let Winner::Committed(j) = choice.winner else {
                return self.commit(pattern, cache);
            };
            let o = self.overlaps(j, pattern, cache);
            if passes(&o, &input_norms, &vigilance) {
                self.learn_template(j, pattern);
                return LearnOutcome::Resonated { index: j };
            }
            // A perfect state match: |x1 ∧ w1| = |x1|.
            if self.params.overwrite && o[0] >= input_norms[0] {
                // Spec §4 step 5 ([R]): every *weight* of J becomes the input; the node keeps
                // its confidence, as the reference code does.
                let confidence = self.nodes.get(j).map(|n| n.confidence);
                self.write_node(j, pattern);
                if let (Some(c), Some(node)) = (confidence, self.nodes.get_mut(j)) {
                    node.confidence = c;
                }
                self.twins.valid = false;
                self.stats.overwrites = self.stats.overwrites.saturating_add(1);
                return LearnOutcome::Overwritten { index: j };
            }
            // Not every channel passed: if the state channel did, the failure came from the
            // action or reward channel, and match tracking raises the state vigilance to the
            // node's state match plus ψ (the only division of the search, once per reset).
            if o[0] >= threshold {
                let m1 = S::match_ratio(o[0], input_norms[0]);
                vigilance[0] = m1.sat_add(self.params.match_tracking).fuzzy_and(S::ONE);
                threshold = vigilance[0].sat_mul(input_norms[0]);
                if let Some(list) = &mut candidates {
                    list.retain(|k| {
                        self.nodes.get(k).is_some_and(|n| {
                            cached_overlap(cache, k, &pattern.state, &n.state) >= threshold
                        })
                    });
                }
            }
            previous = Some((choice.value, j));
        }
    }

    /// The nodes the search may still visit after `previous`: those whose state overlap is at
    /// least `threshold` (ρ_1·|x_1|) and whose choice value is at least the uncommitted node's.
    ///
    /// With the state terms given (for the configured contribution vector) and a one-hot action
    /// on action a, a one-hot node's choice value is its state term plus, if it codes action a,
    /// its cached action term (the action overlap is w_a), plus the reward term: the terms
    /// that Eq. (1) adds, in its order, without a multiplication (for another action the
    /// action term is exactly 0).
    fn candidates(
        &self,
        pattern: &Pattern<S, STATE, ACTION>,
        gamma: &[S; 3],
        cache: Option<&[S]>,
        terms: Option<&[S]>,
        threshold: S,
        previous: Option<(S, usize)>,
    ) -> Candidates<S, CAP> {
        let uncommitted = self.uncommitted_score(input_norms(pattern), gamma);
        let mut list = Candidates::new(uncommitted);
        let action = one_hot_index(&pattern.action);
        for (j, node) in self.nodes.iter().enumerate() {
            let o_state = cached_overlap(cache, j, &pattern.state, &node.state);
            if o_state < threshold {
                continue;
            }
            let inv = &node.inverse_denominator;
            let t = match (cached(terms, j), action, node.one_hot_action()) {
                (Some(base), Some(a), Some(c)) => {
                    let t = if gamma[1] > S::ZERO && a == c {
                        base.sat_add(node.action_term)
                    } else {
                        base
                    };
                    if gamma[2] > S::ZERO {
                        let o = S::overlap(&pattern.reward, &node.reward);
                        t.sat_add(choice_term(gamma[2], o, inv[2]))
                    } else {
                        t
                    }
                }
                _ => {
                    let o = overlaps(node, pattern, gamma, Some(o_state));
                    (0..3)
                        .filter(|&k| gamma[k] > S::ZERO)
                        .fold(S::ZERO, |t, k| {
                            t.sat_add(choice_term(gamma[k], o[k], inv[k]))
                        })
                }
            };
            if t >= uncommitted && after(previous, t, j) {
                list.push(t, j);
            }
        }
        list
    }

    /// Reinforces node `index`: c ← c + η(1 − c) (spec §8). Does nothing for an unknown index.
    pub fn reinforce(&mut self, index: usize) {
        let eta = self.params.reinforce;
        if let Some(node) = self.nodes.get_mut(index) {
            let c = node.confidence;
            node.confidence = c.sat_add(eta.sat_mul(S::ONE.sat_sub(c))).clamp01();
        }
    }

    /// Penalizes node `index`: c ← c − ζc (spec §8). Does nothing for an unknown index.
    pub fn penalize(&mut self, index: usize) {
        let zeta = self.params.penalize;
        if let Some(node) = self.nodes.get_mut(index) {
            let c = node.confidence;
            node.confidence = c.sat_sub(zeta.sat_mul(c)).clamp01();
        }
    }

    /// Ends a step: decays every confidence, c ← c − δc, and advances the step clock (spec §8).
    /// The agents call it once per sense-act-learn step.
    pub fn end_step(&mut self) {
        let delta = self.params.decay;
        // δ and c lie in [0, 1], so δ·c ≤ c (rounded too: c is representable) and
        // c − δ·c lies in [0, c]: no clamp is needed.
        for node in self.nodes.iter_mut() {
            let c = node.confidence;
            node.confidence = c.sat_sub(delta.sat_mul(c));
            debug_assert!(node.confidence >= S::ZERO && node.confidence <= c);
        }
        self.clock = self.clock.wrapping_add(1);
    }

    /// Removes every node whose confidence is below the prune threshold τ (spec §8 item 4), keeping
    /// the order of the others. Returns how many were removed. Indices of later nodes shift.
    pub fn prune(&mut self) -> usize {
        let tau = self.params.prune_threshold;
        let before = self.nodes.len();
        self.nodes.retain(|n| n.confidence >= tau);
        let removed = before - self.nodes.len();
        if removed > 0 {
            self.twins.valid = false;
        }
        self.stats.pruned = self.stats.pruned.saturating_add(removed as u32);
        removed
    }

    /// The choice values of every committed node into `scores` (a stack buffer that needs no
    /// initialisation; passed in, as returning it would copy all of it); returns the
    /// uncommitted node's.
    fn score_all(
        &self,
        pattern: &Pattern<S, STATE, ACTION>,
        gamma: &[S; 3],
        cache: Option<&[S]>,
        scores: &mut heapless::Vec<S, CAP, u16>,
    ) -> S {
        for (j, node) in self.nodes.iter().enumerate() {
            let o = overlaps(node, pattern, gamma, cached(cache, j));
            let inv = &node.inverse_denominator;
            let t = (0..3)
                .filter(|&k| gamma[k] > S::ZERO)
                .fold(S::ZERO, |t, k| {
                    t.sat_add(choice_term(gamma[k], o[k], inv[k]))
                });
            // Cannot fail: there are at most CAP nodes.
            let _ = scores.push(t);
        }
        self.uncommitted_score(input_norms(pattern), gamma)
    }

    /// The choice value of the all-ones uncommitted node for inputs of norms `x_norms`.
    fn uncommitted_score(&self, x_norms: [S; 3], gamma: &[S; 3]) -> S {
        let inv = &self.params.uncommitted_inverse;
        (0..3)
            .filter(|&k| gamma[k] > S::ZERO)
            .fold(S::ZERO, |t, k| {
                t.sat_add(choice_term(gamma[k], x_norms[k], inv[k]))
            })
    }

    /// The overlaps |x_k ∧ w_jk| of node `j` with `pattern` on all three channels, the
    /// numerators of the match values m_k of Eq. (3).
    fn overlaps(
        &self,
        j: usize,
        pattern: &Pattern<S, STATE, ACTION>,
        cache: Option<&[S]>,
    ) -> [S; 3] {
        match self.nodes.get(j) {
            Some(node) => overlaps(node, pattern, &[S::ONE; 3], cached(cache, j)),
            None => input_norms(pattern),
        }
    }

    /// Template learning, Eq. (4), on node `j`.
    fn learn_template(&mut self, j: usize, pattern: &Pattern<S, STATE, ACTION>) {
        let beta = self.params.learning_rate;
        let clock = self.clock;
        let Some(node) = self.nodes.get_mut(j) else {
            return;
        };
        let changed = [
            learn_channel(&mut node.state, &pattern.state, beta[0]),
            learn_channel(&mut node.action, &pattern.action, beta[1]),
            learn_channel(&mut node.reward, &pattern.reward, beta[2]),
        ];
        node.refresh(&self.params.choice, self.contribution[1], changed);
        node.last_used = clock;
        debug_assert!(node.is_well_formed());
    }

    /// Replaces node `j` by a fresh node holding `pattern`.
    fn write_node(&mut self, j: usize, pattern: &Pattern<S, STATE, ACTION>) {
        let fresh = self.fresh_node(pattern);
        if let Some(node) = self.nodes.get_mut(j) {
            *node = fresh;
        }
    }

    fn fresh_node(&self, pattern: &Pattern<S, STATE, ACTION>) -> Category<S, STATE, ACTION> {
        Category::new(
            (pattern.state, pattern.action, pattern.reward),
            &self.params.choice,
            self.contribution[1],
            self.params.initial_confidence,
            self.clock,
        )
    }

    /// The uncommitted node won: commit the pattern, or apply the capacity policy. `cache`, if
    /// given, holds the pattern's state overlaps with every node (as the search used them).
    fn commit(&mut self, pattern: &Pattern<S, STATE, ACTION>, cache: Option<&[S]>) -> LearnOutcome {
        let fresh = self.fresh_node(pattern);
        let index = self.nodes.len();
        if self.nodes.push(fresh).is_ok() {
            self.twins.valid = false;
            return LearnOutcome::Committed { index };
        }
        let victim = match self.params.on_capacity {
            CapacityPolicy::RefuseToLearn => None,
            CapacityPolicy::EvictLowestConfidence => self.eviction_victim(),
            CapacityPolicy::EvictRedundant => return self.evict_redundant(pattern, cache),
        };
        self.evict(victim, pattern, None)
    }

    /// Writes `pattern` over node `victim`, or drops it if there is none.
    fn evict(
        &mut self,
        victim: Option<usize>,
        pattern: &Pattern<S, STATE, ACTION>,
        cache: Option<&[S]>,
    ) -> LearnOutcome {
        let Some(index) = victim else {
            self.stats.drops = self.stats.drops.saturating_add(1);
            return LearnOutcome::Dropped;
        };
        let confidence = self.nodes.get(index).map_or(0.0, |n| n.confidence.to_f32());
        self.write_node(index, pattern);
        self.stats.evictions = self.stats.evictions.saturating_add(1);
        if self.params.on_capacity == CapacityPolicy::EvictRedundant {
            self.twins_insert(index, cache);
        }
        LearnOutcome::Evicted { index, confidence }
    }

    /// [`CapacityPolicy::EvictRedundant`] (see the module docs).
    fn evict_redundant(
        &mut self,
        pattern: &Pattern<S, STATE, ACTION>,
        cache: Option<&[S]>,
    ) -> LearnOutcome {
        let absorber = self.closest_absorber(pattern, cache);
        let pair = self.closest_pair();
        if CAP <= 256 {
            debug_assert_eq!(pair, self.closest_pair_by_search(), "twins out of date");
        }
        if let Some((j, o)) = absorber
            && pair.is_none_or(|(_, _, po)| o >= po)
        {
            self.learn_template(j, pattern);
            return LearnOutcome::Merged { index: j };
        }
        let victim = pair.and_then(|(a, b, _)| self.pair_victim(a, b));
        match (victim, absorber) {
            (Some(v), _) => self.evict(Some(v), pattern, cache),
            // Both nodes of the pair were used in this step.
            (None, Some((j, _))) => {
                self.learn_template(j, pattern);
                LearnOutcome::Merged { index: j }
            }
            (None, None) => {
                let victim = self.eviction_victim();
                self.evict(victim, pattern, cache)
            }
        }
    }

    /// The overlap of committed nodes `a` and `b` if they are compatible.
    fn node_overlap(&self, a: usize, b: usize) -> Option<S> {
        let (na, nb) = (self.nodes.get(a)?, self.nodes.get(b)?);
        twin_overlap(
            &self.params.vigilance,
            (&na.state, &na.action, &na.reward),
            na.one_hot_action(),
            nb,
            || S::overlap(&na.state, &nb.state),
        )
    }

    /// The closest node compatible with `pattern` whose value w_3,1 is at least the pattern's
    /// (ties: the lowest index), and their overlap; `cache` holds the pattern's state overlaps.
    fn closest_absorber(
        &self,
        pattern: &Pattern<S, STATE, ACTION>,
        cache: Option<&[S]>,
    ) -> Option<(usize, S)> {
        let x = (&pattern.state, &pattern.action, &pattern.reward);
        let class = sole_nonzero(&pattern.action);
        let mut best: Option<(S, usize)> = None;
        for (j, node) in self.nodes.iter().enumerate() {
            if pattern.reward[0] > node.reward[0] {
                continue;
            }
            let state_overlap = || cached_overlap(cache, j, &pattern.state, &node.state);
            if let Some(o) = twin_overlap(&self.params.vigilance, x, class, node, state_overlap) {
                keep_first_max(&mut best, o, j);
            }
        }
        best.map(|(o, j)| (j, o))
    }

    /// The closest compatible pair of committed nodes (a, b, overlap): the lowest `a` with the
    /// largest overlap, then the lowest `b`. Updates the twins on the way (module docs).
    fn closest_pair(&mut self) -> Option<(usize, usize, S)> {
        if !self.twins.valid {
            self.twins.partner = [UNKNOWN_TWIN; CAP];
            self.twins.valid = true;
        }
        // Each node is searched at most once, so this ends after at most 2N + 1 rounds.
        for _ in 0..=2 * self.nodes.len() {
            let mut top: Option<(S, usize)> = None;
            let mut unknown = None;
            for j in 0..self.nodes.len() {
                match self.twins.of(j) {
                    None => {
                        unknown = Some(j);
                        break;
                    }
                    Some(Some((_, o))) => keep_first_max(&mut top, o, j),
                    Some(None) => {}
                }
            }
            if let Some(j) = unknown {
                self.search_twin(j);
                continue;
            }
            let (o, a) = top?;
            let b = self.twins.of(a).flatten().map(|(b, _)| b)?;
            if self.node_overlap(a, b) == Some(o) {
                return Some((a, b, o));
            }
            self.search_twin(a);
        }
        None
    }

    /// Searches the twin of node `k` among all the others. Templates lie in `[0, 1]`, so the
    /// state overlaps take the kernel for node k's binary tail.
    fn search_twin(&mut self, k: usize) {
        let Some(node) = self.nodes.get(k) else {
            return;
        };
        let tail = BinaryTail::of(&node.state);
        let best = with_tail_kernel(Some(tail), &node.state, TwinSearch { net: self, k });
        self.twins.set(k, best.map(|(o, m)| (m, o)));
    }

    /// Node `v` was just written: searches its twin and makes it the twin of every node it is
    /// closer to than that node's twin. `cache`, if given, holds the state overlaps of node v's
    /// new state template (the pattern's state) with every other node.
    fn twins_insert(&mut self, v: usize, cache: Option<&[S]>) {
        let Some(node) = self.nodes.get(v) else {
            return;
        };
        let x = (&node.state, &node.action, &node.reward);
        let class = node.one_hot_action();
        let twins = &mut self.twins;
        let mut best: Option<(S, usize)> = None;
        for (m, other) in self.nodes.iter().enumerate() {
            if m == v {
                continue;
            }
            let state_overlap = || cached_overlap(cache, m, x.0, &other.state);
            let Some(o) = twin_overlap(&self.params.vigilance, x, class, other, state_overlap)
            else {
                continue;
            };
            keep_first_max(&mut best, o, m);
            let beaten = match twins.of(m) {
                None => false,
                Some(None) => true,
                Some(Some((t, bound))) => o > bound || (o == bound && v < t),
            };
            if beaten {
                twins.set(m, Some((v, o)));
            }
        }
        twins.set(v, best.map(|(o, m)| (m, o)));
    }

    /// [`Falcon::closest_pair`] by a search over all pairs, to check it.
    fn closest_pair_by_search(&self) -> Option<(usize, usize, S)> {
        let mut best: Option<(usize, usize, S)> = None;
        for a in 0..self.nodes.len() {
            for b in 0..self.nodes.len() {
                if a == b {
                    continue;
                }
                if let Some(o) = self.node_overlap(a, b)
                    && best.is_none_or(|(_, _, bo)| o > bo)
                {
                    best = Some((a, b, o));
                }
            }
        }
        best
    }

    /// The node of the pair (`a`, `b`) to evict: the less confident, then the less recently
    /// used, then the lower index; never a node used in the current step.
    fn pair_victim(&self, a: usize, b: usize) -> Option<usize> {
        let clock = self.clock;
        let rank = |j: usize| {
            self.nodes
                .get(j)
                .filter(|n| n.last_used != clock)
                .map(|n| (n.confidence, n.last_used, j))
        };
        match (rank(a), rank(b)) {
            (Some(x), Some(y)) => {
                let x_first = x.0 < y.0 || (x.0 == y.0 && (x.1, x.2) < (y.1, y.2));
                Some(if x_first { x.2 } else { y.2 })
            }
            (Some(x), None) | (None, Some(x)) => Some(x.2),
            (None, None) => None,
        }
    }

    /// The node to evict: lowest confidence, then least recently used, then lowest index; never a
    /// node used in the current step.
    fn eviction_victim(&self) -> Option<usize> {
        let clock = self.clock;
        let mut victim: Option<(usize, S, u32)> = None;
        for (j, node) in self.nodes.iter().enumerate() {
            if node.last_used == clock {
                continue;
            }
            let better = match victim {
                None => true,
                Some((_, c, used)) => {
                    node.confidence < c || (node.confidence == c && node.last_used < used)
                }
            };
            if better {
                victim = Some((j, node.confidence, node.last_used));
            }
        }
        victim.map(|(j, _, _)| j)
    }
}

/// The value query of spec §6.2 for one state, before the valid actions are known: for each
/// action class, the best node of that class with its own action (`own`) and without it
/// (`class_best`), and per action the best node whose action template is not one-hot
/// (`general`). Slots hold (T, index); -1 marks an empty slot (choice values are never
/// negative), and ties go to the lowest index, whatever the order of insertion.
///
/// A node whose action template is one-hot on action c (every TD-FALCON node: it learns one-hot
/// actions with fuzzy AND) scores T(c) = (state + action) + reward terms, and for every other
/// action the action term is 0, so T(a) = state + reward terms. The best of those "other" values
/// for action a is the best over the classes c != a. Nodes with other action templates are
/// scored for every action. Sums are formed in the same order as `predict`, so the values are
/// identical to it. 3 · ACTION · 8 bytes plus one scalar (124 bytes for the minefield).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ValueQuery<S, const ACTION: usize> {
    own: [(S, u16); ACTION],
    class_best: [(S, u16); ACTION],
    general: [(S, u16); ACTION],
    uncommitted: S,
}

/// The index of an empty [`ValueQuery`] slot.
const EMPTY_SLOT: u16 = u16::MAX;

/// An empty [`ValueQuery`] slot: a value below every choice value (−1) and the largest index.
fn empty_slot<S: Scalar>() -> (S, u16) {
    (S::ZERO.sat_sub(S::ONE), EMPTY_SLOT)
}

/// Whether the node and value `y` take a slot from `x`: a larger value, or the same value and a
/// lower index. A node beats an empty slot ([`empty_slot`]): choice values are at least 0.
#[inline(always)]
fn beats<S: Scalar>(y: (S, u16), x: (S, u16)) -> bool {
    y.0 > x.0 || (y.0 == x.0 && y.1 < x.1)
}

impl<S: Scalar, const ACTION: usize> ValueQuery<S, ACTION> {
    pub(crate) fn new(uncommitted: S) -> Self {
        let empty = empty_slot();
        Self {
            own: [empty; ACTION],
            class_best: [empty; ACTION],
            general: [empty; ACTION],
            uncommitted,
        }
    }

    /// Whether node `j` holds a slot.
    fn holds(&self, j: usize) -> bool {
        let j = j as u16;
        self.own
            .iter()
            .chain(&self.class_best)
            .chain(&self.general)
            .any(|&(_, i)| i == j)
    }

    /// Whether node `j`, which holds a slot, still holds exactly those of its slots with its
    /// new state term `base` when its values did not fall: then the slots take the new values
    /// and the query is up to date (every other node's value was at most the old one, and an
    /// equal one had a higher index). Only for a one-hot node with γ_3 = 0 whose slots are
    /// those of its own class; otherwise `false` (recompute).
    fn keeps<const STATE: usize>(
        &mut self,
        j: usize,
        base: S,
        node: &Category<S, STATE, ACTION>,
        gamma: &[S; 3],
    ) -> bool {
        let c = usize::from(node.one_hot);
        let ju = j as u16;
        if gamma[2] > S::ZERO || c >= ACTION || self.general.iter().any(|&(_, i)| i == ju) {
            return false;
        }
        let foreign =
            |slots: &[(S, u16)]| slots.iter().enumerate().any(|(k, s)| k != c && s.1 == ju);
        if foreign(&self.own) || foreign(&self.class_best) {
            return false; // the node changed its class
        }
        let own_t = if gamma[1] > S::ZERO {
            base.sat_add(node.action_term)
        } else {
            base
        };
        let (own, class) = (self.own[c], self.class_best[c]);
        let own_ok = own.1 != ju || own_t >= own.0;
        let class_ok = class.1 != ju || base >= class.0;
        if !(own_ok && class_ok) {
            return false;
        }
        // Enter the new values (a slot it did not hold: the usual rule).
        for (slot, t) in [(&mut self.own[c], own_t), (&mut self.class_best[c], base)] {
            if slot.1 == ju || beats((t, ju), *slot) {
                *slot = (t, ju);
            }
        }
        true
    }

    /// Enters node `j`, whose state term is `base`, into the slots it beats. The node's own
    /// action term is its cached one when `cached_action_term` (γ_2 is the configured one).
    #[inline(always)]
    fn add<const STATE: usize>(
        &mut self,
        j: usize,
        base: S,
        node: &Category<S, STATE, ACTION>,
        gamma: &[S; 3],
        cached_action_term: bool,
    ) {
        debug_assert!(base >= S::ZERO);
        let inv = &node.inverse_denominator;
        let (with_action, with_reward) = (gamma[1] > S::ZERO, gamma[2] > S::ZERO);
        let reward_term = with_reward.then(|| choice_term(gamma[2], S::norm(&node.reward), inv[2]));
        let plus_reward = |t: S| reward_term.map_or(t, |r| t.sat_add(r));
        let j = j as u16;
        let enter = |slot: &mut (S, u16), t: S| {
            if beats((t, j), *slot) {
                *slot = (t, j);
            }
        };
        let c = usize::from(node.one_hot);
        if let (Some(own), Some(class)) = (self.own.get_mut(c), self.class_best.get_mut(c)) {
            let t = if !with_action {
                base
            } else if cached_action_term {
                base.sat_add(node.action_term)
            } else {
                base.sat_add(choice_term(gamma[1], node.action[c], inv[1]))
            };
            enter(own, plus_reward(t));
            enter(class, plus_reward(base));
        } else {
            for (slot, &w) in self.general.iter_mut().zip(&node.action) {
                let t = if with_action {
                    base.sat_add(choice_term(gamma[1], w, inv[1]))
                } else {
                    base
                };
                enter(slot, plus_reward(t));
            }
        }
    }

    /// The winner and its choice value for every action in `valid` (`None` for the others).
    ///
    /// For action a the candidates are its own slot, its general slot and the class slots of
    /// the other classes. The class slot of a's own class may join them, as it never beats a's
    /// own slot: its node is of class a, and with its action term (at least 0) it is valued at
    /// least as much in a's own slot, which keeps the first node of the largest value. So the
    /// best class slot of all stands for those of the other classes.
    pub(crate) fn finish(&self, valid: ActionSet) -> [Option<Choice<S>>; ACTION] {
        let better = |x, y| if beats(y, x) { y } else { x };
        let class = self
            .class_best
            .iter()
            .fold(empty_slot(), |x, &y| better(x, y));
        let mut out = [None; ACTION];
        for (a, out) in out.iter_mut().enumerate() {
            if !valid.contains(a) {
                continue;
            }
            let best = better(better(self.own[a], self.general[a]), class);
            *out = Some(if best.1 != EMPTY_SLOT && best.0 >= self.uncommitted {
                Choice {
                    winner: Winner::Committed(usize::from(best.1)),
                    value: best.0,
                }
            } else {
                Choice {
                    winner: Winner::Uncommitted,
                    value: self.uncommitted,
                }
            });
        }
        out
    }
}

/// The state overlaps of every node ([`Falcon::state_overlaps`]), for one overlap kernel.
struct OverlapsPass<'a, S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> {
    net: &'a Falcon<S, STATE, ACTION, CAP>,
    state: &'a [S; STATE],
    overlaps: &'a mut [S],
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> OverlapPass<S, STATE>
    for OverlapsPass<'_, S, STATE, ACTION, CAP>
{
    type Output = ();

    #[inline(always)]
    fn run(self, overlap: impl Fn(&[S; STATE], &[S; STATE]) -> S) {
        for (o, node) in self.overlaps.iter_mut().zip(self.net.nodes.iter()) {
            *o = overlap(self.state, &node.state);
        }
    }
}

/// The pass of [`Falcon::search_twin`] for node `k`: the closest node compatible with it and
/// their overlap, for one overlap kernel.
struct TwinSearch<'a, S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> {
    net: &'a Falcon<S, STATE, ACTION, CAP>,
    k: usize,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> OverlapPass<S, STATE>
    for TwinSearch<'_, S, STATE, ACTION, CAP>
{
    type Output = Option<(S, usize)>;

    #[inline(always)]
    fn run(self, overlap: impl Fn(&[S; STATE], &[S; STATE]) -> S) -> Option<(S, usize)> {
        let node = self.net.nodes.get(self.k)?;
        let x = (&node.state, &node.action, &node.reward);
        let class = node.one_hot_action();
        let rho = &self.net.params.vigilance;
        let mut best: Option<(S, usize)> = None;
        for (m, other) in self.net.nodes.iter().enumerate() {
            if m != self.k
                && let Some(o) = twin_overlap(rho, x, class, other, || overlap(x.0, &other.state))
            {
                keep_first_max(&mut best, o, m);
            }
        }
        best
    }
}

/// The nodes a learning search may still visit (see [`Falcon::learn`]'s search): their choice
/// values and indices, in no particular order. A stack buffer of 6 bytes per node for `f32` and
/// `I16F16`.
struct Candidates<S, const CAP: usize> {
    value: heapless::Vec<S, CAP, u16>,
    index: heapless::Vec<u16, CAP, u16>,
    uncommitted: S,
}

impl<S: Scalar, const CAP: usize> Candidates<S, CAP> {
    fn new(uncommitted: S) -> Self {
        Self {
            value: heapless::Vec::new(),
            index: heapless::Vec::new(),
            uncommitted,
        }
    }

    fn push(&mut self, t: S, j: usize) {
        // Cannot fail: there are at most CAP nodes.
        let _ = self.value.push(t);
        let _ = self.index.push(j as u16);
    }

    /// Removes and returns the first candidate in search order (the largest T, ties by the
    /// lowest index), or the uncommitted node when none is left.
    fn take_best(&mut self) -> Choice<S> {
        let mut best: Option<(S, u16, usize)> = None;
        for (p, (&t, &j)) in self.value.iter().zip(&self.index).enumerate() {
            if best.is_none_or(|(bt, bj, _)| t > bt || (t == bt && j < bj)) {
                best = Some((t, j, p));
            }
        }
        let Some((t, j, p)) = best else {
            return Choice {
                winner: Winner::Uncommitted,
                value: self.uncommitted,
            };
        };
        self.value.swap_remove(p);
        self.index.swap_remove(p);
        Choice {
            winner: Winner::Committed(usize::from(j)),
            value: t,
        }
    }

    /// Keeps the candidates j for which `keep(j)`.
    fn retain(&mut self, keep: impl Fn(usize) -> bool) {
        let mut p = 0;
        while p < self.index.len() {
            if keep(usize::from(self.index[p])) {
                p += 1;
            } else {
                self.value.swap_remove(p);
                self.index.swap_remove(p);
            }
        }
    }
}

/// Whether (t, j) comes strictly after `previous` in search order.
#[inline]
fn after<S: Scalar>(previous: Option<(S, usize)>, t: S, j: usize) -> bool {
    match previous {
        None => true,
        Some((tp, jp)) => t < tp || (t == tp && j > jp),
    }
}

/// The state overlap |a_1 ∧ b_1| of two sets of templates if they are compatible (see the
/// module docs on capacity): their action and reward templates overlap by at least the baseline
/// vigilance ρ̄_2 and ρ̄_3.
///
/// `a_class` is the action whose weight is a's only nonzero action weight, if there is one,
/// and `state_overlap` computes the state overlap (called only for a compatible pair). When
/// both action templates have a single nonzero weight their overlap is the smaller of the two
/// weights of a common action, or 0: the comparison with ρ̄_2 needs no sum.
fn twin_overlap<S: Scalar, const STATE: usize, const ACTION: usize>(
    rho: &[S; 3],
    a: (&[S; STATE], &[S; ACTION], &[S; 2]),
    a_class: Option<usize>,
    b: &Category<S, STATE, ACTION>,
    state_overlap: impl FnOnce() -> S,
) -> Option<S> {
    let action = match (a_class, b.one_hot_action()) {
        (Some(c), Some(d)) if c == d => a.1[c].fuzzy_and(b.action[c]),
        (Some(_), Some(_)) => S::ZERO,
        _ => S::overlap(a.1, &b.action),
    };
    let compatible = action >= rho[1] && S::overlap(a.2, &b.reward) >= rho[2];
    compatible.then(state_overlap)
}

/// The index of the only nonzero value of `v`, if there is exactly one.
fn sole_nonzero<S: Scalar>(v: &[S]) -> Option<usize> {
    let mut nonzero = v.iter().enumerate().filter(|(_, x)| **x != S::ZERO);
    match (nonzero.next(), nonzero.next()) {
        (Some((c, _)), None) => Some(c),
        _ => None,
    }
}

/// Keeps the first (lowest-index) maximum: replaces `slot` only by a strictly larger value.
#[inline]
fn keep_first_max<S: Scalar>(slot: &mut Option<(S, usize)>, t: S, j: usize) {
    if slot.is_none_or(|(best, _)| t > best) {
        *slot = Some((t, j));
    }
}

/// Whether every value of `x` lies in `[0, 1]`, as the templates' do: then
/// [`Scalar::unit_overlap_tail`] applies (inputs that came through [`crate::field`] always do).
fn in_unit_range<S: Scalar>(x: &[S]) -> bool {
    x.len() < 32768 && x.iter().all(|&v| v >= S::ZERO && v <= S::ONE)
}

/// The action a if `action` is exactly the one-hot vector of a (1 at a, 0 elsewhere).
fn one_hot_index<S: Scalar>(action: &[S]) -> Option<usize> {
    let a = action.iter().position(|&v| v != S::ZERO)?;
    let rest_zero = action.iter().skip(a + 1).all(|&v| v == S::ZERO);
    (action[a] == S::ONE && rest_zero).then_some(a)
}

/// Entry `j` of an optional cache of state overlaps.
#[inline]
fn cached<S: Scalar>(cache: Option<&[S]>, j: usize) -> Option<S> {
    cache.and_then(|c| c.get(j).copied())
}

/// Entry `j` of an optional cache of state overlaps, or the overlap of `x` and `w` computed.
#[inline]
fn cached_overlap<S: Scalar>(cache: Option<&[S]>, j: usize, x: &[S], w: &[S]) -> S {
    cached(cache, j).unwrap_or_else(|| S::overlap(x, w))
}

/// The state channel's term of Eq. (1) for `node` with state overlap `overlap` (0 if γ_1 = 0).
#[inline]
fn state_term<S: Scalar, const STATE: usize, const ACTION: usize>(
    gamma: S,
    overlap: S,
    node: &Category<S, STATE, ACTION>,
) -> S {
    if gamma > S::ZERO {
        choice_term(gamma, overlap, node.inverse_denominator[0])
    } else {
        S::ZERO
    }
}

/// The state terms of Eq. (1) of `nodes` from their state overlaps, into `terms`: what
/// [`state_term`] gives for each, with the test of γ_1 made once for the loop (each case of
/// [`choice_term`] has a loop of its own). Out of line, so that its loop has the registers to
/// itself (on a Cortex-M4F 0.5 instructions less per node and step, and 1.2 KB less code).
#[inline(never)]
fn terms_from_overlaps<S: Scalar, const STATE: usize, const ACTION: usize>(
    gamma: S,
    overlaps: &[S],
    nodes: &[Category<S, STATE, ACTION>],
    terms: &mut [S],
) {
    #[inline(always)]
    fn fill<S: Scalar, const STATE: usize, const ACTION: usize>(
        overlaps: &[S],
        nodes: &[Category<S, STATE, ACTION>],
        terms: &mut [S],
        weigh: impl Fn(S) -> S,
    ) {
        for ((&o, node), t) in overlaps.iter().zip(nodes).zip(terms.iter_mut()) {
            *t = weigh(o.sat_mul(node.inverse_denominator[0]));
        }
    }
    match (gamma > S::ZERO, halves(gamma)) {
        (false, _) => fill(overlaps, nodes, terms, |_| S::ZERO),
        (true, true) => fill(overlaps, nodes, terms, S::halve),
        (true, false) => fill(overlaps, nodes, terms, |y| gamma.sat_mul(y)),
    }
}

/// Whether [`choice_term`] takes γ = 1/2 as a [`Scalar::halve`].
#[inline]
fn halves<S: Scalar>(gamma: S) -> bool {
    S::HALVE_IS_A_SHIFT && gamma == S::from_f32(0.5)
}

/// γ · overlap · 1/(α + norm): one channel's term of Eq. (1), without a division. γ = 1/2 (the
/// default for two channels) is a shift where that is cheaper than a product
/// ([`Scalar::halve`]; the same value).
#[inline]
fn choice_term<S: Scalar>(gamma: S, overlap: S, inverse_denominator: S) -> S {
    let y = overlap.sat_mul(inverse_denominator);
    if halves(gamma) {
        y.halve()
    } else {
        gamma.sat_mul(y)
    }
}

/// A field width as a scalar (the norm of an all-ones template).
fn width<S: Scalar>(n: usize) -> S {
    (0..n).fold(S::ZERO, |acc, _| acc.sat_add(S::ONE))
}

/// |x_k| for the three channels.
fn input_norms<S: Scalar, const STATE: usize, const ACTION: usize>(
    pattern: &Pattern<S, STATE, ACTION>,
) -> [S; 3] {
    [
        S::norm(&pattern.state),
        S::norm(&pattern.action),
        S::norm(&pattern.reward),
    ]
}

/// Overlaps |x_k ∧ w_k| of `node` with `pattern`, on the channels with `gamma_k > 0` (0 on the
/// others).
fn overlaps<S: Scalar, const STATE: usize, const ACTION: usize>(
    node: &Category<S, STATE, ACTION>,
    pattern: &Pattern<S, STATE, ACTION>,
    gamma: &[S; 3],
    cached_state_overlap: Option<S>,
) -> [S; 3] {
    let mut o = [S::ZERO; 3];
    if gamma[0] > S::ZERO {
        o[0] = cached_state_overlap.unwrap_or_else(|| S::overlap(&pattern.state, &node.state));
    }
    if gamma[1] > S::ZERO {
        o[1] = S::overlap(&pattern.action, &node.action);
    }
    if gamma[2] > S::ZERO {
        o[2] = S::overlap(&pattern.reward, &node.reward);
    }
    o
}

/// The vigilance test on every channel: |x_k ∧ w_k| ≥ ρ_k·|x_k| (Eq. 3 without a division).
fn passes<S: Scalar>(overlap: &[S; 3], x_norms: &[S; 3], rho: &[S; 3]) -> bool {
    (0..3).all(|k| S::ratio_at_least(overlap[k], x_norms[k], rho[k]))
}

/// w ← (1 − β)w + β(x ∧ w), Eq. (4). Returns whether any weight changed.
///
/// With β = 1 (fast learning, the default) this is w ← x ∧ w: 0·w + 1·m is exactly m for both
/// scalars (the sum's sign of zero aside, which the final clamp makes +0 either way), so no
/// product is computed.
fn learn_channel<S: Scalar>(w: &mut [S], x: &[S], beta: S) -> bool {
    let mut changed = false;
    if beta == S::ONE {
        for (wi, &xi) in w.iter_mut().zip(x) {
            let old = *wi;
            *wi = xi.fuzzy_and(old).clamp01();
            changed |= *wi != old;
        }
        return changed;
    }
    let keep = S::ONE.sat_sub(beta);
    for (wi, &xi) in w.iter_mut().zip(x) {
        let old = *wi;
        // Exactly, (1 − β)w + β(x ∧ w) ≤ w; the two rounded products can sum to one unit
        // above w (I16F16: (1 − β)·0.5 and β·0.5 both rounding up when β's last bit is set;
        // found by the `learn_sequence`/`params` fuzz targets), so the result is capped at w.
        *wi = keep
            .sat_mul(old)
            .sat_add(beta.sat_mul(xi.fuzzy_and(old)))
            .fuzzy_and(old)
            .clamp01();
        debug_assert!(*wi <= old, "fuzzy-ART learning never increases a weight");
        changed |= *wi != old;
    }
    changed
}

/// The best node in search order strictly after `previous` = (T, index): the largest T, ties by
/// lowest index, the uncommitted node ranking after every committed node of equal T.
fn best_after<S: Scalar>(scores: &[S], uncommitted: S, previous: Option<(S, usize)>) -> Choice<S> {
    let mut best_committed: Option<(S, usize)> = None;
    for (j, &t) in scores.iter().enumerate() {
        if after(previous, t, j) && best_committed.is_none_or(|(bt, _)| t > bt) {
            best_committed = Some((t, j));
        }
    }
    match best_committed {
        Some((t, j)) if t >= uncommitted => Choice {
            winner: Winner::Committed(j),
            value: t,
        },
        _ => Choice {
            winner: Winner::Uncommitted,
            value: uncommitted,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{InputPolicy, one_hot};
    use crate::params::Params;

    /// A minefield-shaped state: 5 sonar values, their complements, a one-hot bearing; |S| = 6.
    fn minefield_state(sonar: [f32; 5], bearing: usize) -> [f32; 18] {
        let mut s = [0.0; 18];
        for (i, v) in sonar.iter().enumerate() {
            s[i] = *v;
            s[5 + i] = 1.0 - v;
        }
        s[10 + bearing] = 1.0;
        s
    }

    fn pattern<const N: usize, const A: usize>(
        s: &[f32; N],
        a: usize,
        q: f32,
    ) -> Pattern<f32, N, A> {
        let mut action = [0.0; A];
        action[a] = 1.0;
        Pattern::new(s, &action, &[q, 1.0 - q], InputPolicy::Reject).unwrap()
    }

    fn config() -> Config {
        Params::delayed_reward().check().unwrap()
    }

    #[test]
    fn choice_values_of_spec_section_3() {
        let mut net = Falcon::<f32, 18, 5, 4>::new(&config());
        let s = minefield_state([0.25, 1.0, 0.5, 1.0 / 3.0, 0.1], 2);
        let gamma = net.contribution();
        let learned = pattern::<18, 5>(&s, 1, 0.7);
        let query_same = Pattern {
            reward: [1.0; 2],
            ..learned
        };
        let t = net.predict(&query_same, &gamma);
        assert_eq!(t.winner, Winner::Uncommitted);
        assert!((t.value - 0.26379).abs() < 1e-5, "{}", t.value);
        net.learn(&learned, &gamma);
        let t = net.predict(&query_same, &gamma);
        assert_eq!(t.winner, Winner::Committed(0));
        assert!((t.value - 0.94635).abs() < 1e-5, "{}", t.value);
        let query_other = Pattern {
            action: one_hot(3),
            ..query_same
        };
        let t = net.predict(&query_other, &gamma);
        assert_eq!(t.winner, Winner::Committed(0));
        assert!((t.value - 0.49180).abs() < 1e-5, "{}", t.value);
    }

    #[test]
    fn fast_action_query_equals_one_prediction_per_action() {
        let mut net = Falcon::<f32, 18, 5, 64>::new(&config());
        let gamma = net.contribution();
        let mut seed = 12345u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / 16_777_216.0
        };
        for i in 0..60 {
            let sonar = [next(), next(), next(), next(), next()];
            let s = minefield_state(sonar, i % 8);
            net.learn(&pattern::<18, 5>(&s, i % 5, next()), &gamma);
        }
        assert!(net.len() > 5);
        for i in 0..40 {
            let s = minefield_state([next(), next(), next(), next(), next()], i % 8);
            let state = Pattern::<f32, 18, 5>::new(&s, &[0.0; 5], &[0.0; 2], InputPolicy::Reject)
                .unwrap()
                .state;
            let valid = ActionSet::from_mask(0b11111 & !(1 << (i % 5)));
            let fast = net.predict_actions(&state, valid, &gamma);
            for (a, fast) in fast.iter().enumerate() {
                let slow = valid.contains(a).then(|| {
                    net.predict(
                        &Pattern {
                            state,
                            action: one_hot(a),
                            reward: [1.0; 2],
                        },
                        &gamma,
                    )
                });
                assert_eq!(*fast, slow, "action {a}");
            }
        }
    }

    #[test]
    fn same_state_other_action_creates_a_node_by_match_tracking() {
        let mut net = Falcon::<f32, 18, 5, 8>::new(&config());
        let gamma = net.contribution();
        let s = minefield_state([0.5, 0.5, 0.25, 1.0, 0.2], 0);
        assert_eq!(
            net.learn(&pattern::<18, 5>(&s, 2, 0.8), &gamma),
            LearnOutcome::Committed { index: 0 }
        );
        // Node 0 wins on the state (T = 0.4918 > 0.2638) but its action template fails the
        // action vigilance (m = 0 < 0.2): reset, ρ1 ← 1 + ψ capped at 1, the uncommitted node wins.
        assert_eq!(
            net.learn(&pattern::<18, 5>(&s, 4, 0.8), &gamma),
            LearnOutcome::Committed { index: 1 }
        );
        // The same state and action again resonates with the node that codes it.
        assert_eq!(
            net.learn(&pattern::<18, 5>(&s, 4, 0.6), &gamma),
            LearnOutcome::Resonated { index: 1 }
        );
        // With β = 1 the reward template becomes (min Q, 1 − max Q) = (0.6, 0.2).
        let w = net.categories()[1].reward_template();
        assert!((w[0] - 0.6).abs() < 1e-6 && (w[1] - 0.2).abs() < 1e-6);
    }

    #[test]
    fn reward_mismatch_raises_state_vigilance_past_a_generalized_node() {
        let mut net = Falcon::<f32, 2, 1, 8>::new(&config());
        let gamma = net.contribution();
        // A node generalized over a box of states.
        net.learn(&pattern::<2, 1>(&[0.5, 0.5], 0, 0.9), &gamma);
        assert_eq!(
            net.learn(&pattern::<2, 1>(&[0.4, 0.6], 0, 0.9), &gamma),
            LearnOutcome::Resonated { index: 0 }
        );
        // A low Q at the same kind of state fails the reward vigilance 0.5: match tracking sets
        // ρ1 = m1 + ψ, so the generalized node cannot take it and a new node is committed.
        let out = net.learn(&pattern::<2, 1>(&[0.4, 0.6], 0, 0.1), &gamma);
        assert_eq!(out, LearnOutcome::Committed { index: 1 });
        let w = net.categories()[0].reward_template();
        assert!((w[0] - 0.9).abs() < 1e-6 && (w[1] - 0.1).abs() < 1e-6);
    }

    #[test]
    fn perfect_state_overwrite_option() {
        let mut p = Params::delayed_reward();
        p.overwrite_on_perfect_state_match = true;
        let mut net = Falcon::<f32, 4, 5, 8>::new(&p.check().unwrap());
        let gamma = net.contribution();
        let s = [0.3, 0.7, 0.6, 0.4];
        net.learn(&pattern::<4, 5>(&s, 0, 0.9), &gamma);
        // Node 0 wins (T = 0.5·2/2.1 = 0.476 against 0.5·2/4.1 + 0.5/5.1 = 0.342), matches the
        // state perfectly and fails on the action: the option overwrites it.
        let out = net.learn(&pattern::<4, 5>(&s, 1, 0.9), &gamma);
        assert_eq!(out, LearnOutcome::Overwritten { index: 0 });
        assert_eq!(net.len(), 1);
        assert_eq!(
            net.categories()[0].action_template(),
            &[0.0, 1.0, 0.0, 0.0, 0.0]
        );
        assert_eq!(net.stats().overwrites, 1);
        // Only the weights are overwritten: the node keeps its confidence
        // (c0 = 0.5 after one step of decay δ = 0.0005 is 0.49975, not reset to c0).
        let mut net = Falcon::<f32, 4, 5, 8>::new(&p.check().unwrap());
        net.learn(&pattern::<4, 5>(&s, 0, 0.9), &gamma);
        net.end_step();
        let before = net.categories()[0].confidence();
        assert!(before < 0.5, "{before}");
        net.learn(&pattern::<4, 5>(&s, 1, 0.9), &gamma);
        assert_eq!(net.categories()[0].confidence(), before);
    }

    fn distinct_patterns() -> impl Iterator<Item = Pattern<f32, 2, 1>> {
        (0..10).map(|i| pattern::<2, 1>(&[i as f32 / 10.0, 1.0 - i as f32 / 10.0], 0, 0.5))
    }

    #[test]
    fn capacity_one_and_two_are_never_exceeded() {
        let mut p = Params::delayed_reward();
        p.vigilance = [0.99, 0.2, 0.5];
        p.on_capacity = CapacityPolicy::EvictLowestConfidence;
        let config = p.check().unwrap();
        let mut one = Falcon::<f32, 2, 1, 1>::new(&config);
        let mut two = Falcon::<f32, 2, 1, 2>::new(&config);
        let gamma = one.contribution();
        for (i, x) in distinct_patterns().enumerate() {
            let a = one.learn(&x, &gamma);
            let b = two.learn(&x, &gamma);
            one.end_step();
            two.end_step();
            assert!(one.len() <= 1 && two.len() <= 2);
            if i >= 2 {
                assert!(matches!(a, LearnOutcome::Evicted { index: 0, .. }), "{a:?}");
                assert!(matches!(b, LearnOutcome::Evicted { .. }), "{b:?}");
            }
        }
        assert_eq!(one.stats().evictions, 9);
        assert_eq!(two.stats().evictions, 8);
    }

    #[test]
    fn eviction_takes_lowest_confidence_then_least_recent() {
        let mut p = Params::delayed_reward();
        p.vigilance = [0.99, 0.2, 0.5];
        p.on_capacity = CapacityPolicy::EvictLowestConfidence;
        let mut net = Falcon::<f32, 2, 1, 3>::new(&p.check().unwrap());
        let gamma = net.contribution();
        let xs: std::vec::Vec<_> = distinct_patterns().collect();
        for x in &xs[..3] {
            net.learn(x, &gamma);
            net.end_step();
        }
        // All three have confidence 0.5 decayed by their age; node 0 is oldest and lowest.
        net.reinforce(0);
        // Now node 1 has the lowest confidence.
        assert!(matches!(
            net.learn(&xs[3], &gamma),
            LearnOutcome::Evicted { index: 1, .. }
        ));
        // Equal confidences: the least recently used goes. Make nodes 0 and 2 equal.
        let mut q = Params::delayed_reward();
        q.vigilance = [0.99, 0.2, 0.5];
        q.on_capacity = CapacityPolicy::EvictLowestConfidence;
        q.confidence.decay = 0.0;
        let mut net = Falcon::<f32, 2, 1, 2>::new(&q.check().unwrap());
        net.learn(&xs[0], &gamma);
        net.end_step();
        net.learn(&xs[1], &gamma);
        net.end_step();
        // Node 0 is used again and becomes more recent than node 1; both keep confidence 0.5.
        assert_eq!(
            net.learn(&xs[0], &gamma),
            LearnOutcome::Resonated { index: 0 }
        );
        net.end_step();
        assert!(matches!(
            net.learn(&xs[5], &gamma),
            LearnOutcome::Evicted { index: 1, .. }
        ));
    }

    #[test]
    fn nodes_used_in_the_current_step_are_not_evicted() {
        let mut p = Params::delayed_reward();
        p.vigilance = [0.99, 0.2, 0.5];
        p.on_capacity = CapacityPolicy::EvictLowestConfidence;
        let mut net = Falcon::<f32, 2, 1, 1>::new(&p.check().unwrap());
        let gamma = net.contribution();
        let xs: std::vec::Vec<_> = distinct_patterns().collect();
        net.learn(&xs[0], &gamma);
        // Same step: the only node was just committed, so nothing can be evicted.
        assert_eq!(net.learn(&xs[5], &gamma), LearnOutcome::Dropped);
        assert_eq!(net.stats().drops, 1);
        net.end_step();
        assert!(matches!(
            net.learn(&xs[5], &gamma),
            LearnOutcome::Evicted { index: 0, .. }
        ));
    }

    /// A config whose learning search commits every new state (state vigilance 0.99).
    fn redundant_config() -> Config {
        let mut p = Params::delayed_reward();
        p.vigilance = [0.99, 0.2, 0.5];
        assert_eq!(p.on_capacity, CapacityPolicy::EvictRedundant, "the default");
        p.check().unwrap()
    }

    #[test]
    fn redundant_eviction_and_merge_on_a_small_example() {
        let mut net = Falcon::<f32, 2, 2, 3>::new(&redundant_config());
        let gamma = net.contribution();
        // Values that f32 holds exactly, so the templates can be compared exactly.
        let x = |s: f32, a: usize, q: f32| pattern::<2, 2>(&[s, 1.0 - s], a, q);
        for (s, q) in [(0.125, 0.875), (0.75, 0.875), (0.6875, 0.75)] {
            assert!(matches!(
                net.learn(&x(s, 0, q), &gamma),
                LearnOutcome::Committed { .. }
            ));
            net.end_step();
        }
        // State overlaps: nodes (1, 2) 0.9375, (0, 2) 0.4375, (0, 1) 0.375; all three are
        // compatible (action 0, reward overlaps ≥ 0.5). A pattern of value 0.9375 is above every
        // node's value, so it is merged into none: node 1, the less confident of the closest
        // pair (it is older, so its confidence has decayed more), makes room.
        let before = net.categories().to_vec();
        assert!(before[1].confidence() < before[2].confidence());
        let out = net.learn(&x(0.375, 0, 0.9375), &gamma);
        assert!(
            matches!(out, LearnOutcome::Evicted { index: 1, .. }),
            "{out:?}"
        );
        assert_eq!(net.categories()[1].state_template(), &[0.375, 0.625]);
        assert_eq!(net.categories()[0], before[0]);
        assert_eq!(net.categories()[2], before[2]);
        assert_eq!(net.stats().evictions, 1);
        net.end_step();
        // Now (0, 1) is the closest pair, at 0.125 + 0.625 = 0.75. A pattern of value 0.5 at
        // 0.75 is closer to node 2 (0.6875 + 0.25 = 0.9375), whose value 0.75 is above it:
        // merged by fuzzy AND, and node 2 now reads out 0.5.
        let out = net.learn(&x(0.75, 0, 0.5), &gamma);
        assert_eq!(out, LearnOutcome::Merged { index: 2 });
        let merged = &net.categories()[2];
        assert_eq!(merged.state_template(), &[0.6875, 0.25]);
        assert_eq!(merged.reward_template(), &[0.5, 0.25]);
        assert_eq!(net.len(), 3);
        assert_eq!(net.stats().evictions, 1);
        net.end_step();
        // Another action is compatible with no node: the closest pair is still (0, 1), and its
        // less confident node 0 (node 1 was rewritten later) goes.
        let out = net.learn(&x(0.25, 1, 0.25), &gamma);
        assert!(
            matches!(out, LearnOutcome::Evicted { index: 0, .. }),
            "{out:?}"
        );
        assert_eq!(net.categories()[0].action_template(), &[0.0, 1.0]);
        assert_eq!(net.stats().evictions, 2);
    }

    #[test]
    fn redundant_policy_spares_nodes_used_in_the_current_step() {
        let mut net = Falcon::<f32, 2, 1, 2>::new(&redundant_config());
        let gamma = net.contribution();
        let x = |s: f32, q: f32| pattern::<2, 1>(&[s, 1.0 - s], 0, q);
        net.learn(&x(0.2, 0.5), &gamma);
        net.learn(&x(0.6, 0.5), &gamma);
        // Same step: both nodes were just committed and the pattern's value 0.9 is above theirs.
        assert_eq!(net.learn(&x(0.9, 0.9), &gamma), LearnOutcome::Dropped);
        // A pattern of lower value can still be merged into the closest node.
        assert_eq!(
            net.learn(&x(0.7, 0.3), &gamma),
            LearnOutcome::Merged { index: 1 }
        );
        net.end_step();
        assert!(matches!(
            net.learn(&x(0.9, 0.9), &gamma),
            LearnOutcome::Evicted { .. }
        ));
        assert_eq!(net.len(), 2);
    }

    /// Random minefield-shaped presentations through a full network: the capacity holds, the
    /// nodes stay well formed, and the incrementally kept closest pair is always the one a
    /// search over all pairs finds, also across prunes (which make the twins unknown).
    fn redundant_policy_stress<S: Scalar>() {
        let mut p = Params::delayed_reward();
        p.confidence.prune_threshold = 0.3;
        p.confidence.decay = 0.01;
        let mut net = Falcon::<S, 18, 5, 16>::new(&p.check().unwrap());
        let gamma = net.contribution();
        let mut seed = 4242u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / 16_777_216.0
        };
        let (mut merged, mut evicted) = (0, 0);
        for i in 0..3000 {
            let s = minefield_state([next(), next(), next(), next(), next()], i % 8);
            let a = (next() * 5.0) as usize % 5;
            let q = next();
            let mut action = [0.0; 5];
            action[a] = 1.0;
            let x =
                Pattern::<S, 18, 5>::new(&s, &action, &[q, 1.0 - q], InputPolicy::Reject).unwrap();
            match net.learn(&x, &gamma) {
                LearnOutcome::Merged { .. } => merged += 1,
                LearnOutcome::Evicted { .. } => evicted += 1,
                _ => {}
            }
            if net.len() == 16 {
                assert_eq!(net.closest_pair(), net.closest_pair_by_search());
            }
            assert!(net.len() <= 16);
            assert!(net.categories().iter().all(Category::is_well_formed));
            net.end_step();
            if i % 700 == 699 {
                net.prune();
            }
        }
        assert!(
            merged > 20 && evicted > 100,
            "{merged} merges, {evicted} evictions"
        );
        assert!(net.stats().pruned > 0);
    }

    #[test]
    fn redundant_policy_keeps_capacity_and_its_twins_exact() {
        redundant_policy_stress::<f32>();
        #[cfg(feature = "fixed")]
        redundant_policy_stress::<fixed::types::I16F16>();
    }

    #[test]
    fn policies_do_not_matter_before_the_network_is_full() {
        let policies = [
            CapacityPolicy::EvictRedundant,
            CapacityPolicy::EvictLowestConfidence,
            CapacityPolicy::RefuseToLearn,
        ];
        let nets: std::vec::Vec<_> = policies
            .iter()
            .map(|&policy| {
                let mut p = Params::delayed_reward();
                p.on_capacity = policy;
                let mut net = Falcon::<f32, 18, 5, 512>::new(&p.check().unwrap());
                let gamma = net.contribution();
                let mut seed = 7u32;
                let mut next = || {
                    seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    (seed >> 8) as f32 / 16_777_216.0
                };
                for i in 0..400 {
                    let s = minefield_state([next(), next(), next(), next(), next()], i % 8);
                    net.learn(&pattern::<18, 5>(&s, i % 5, next()), &gamma);
                    net.end_step();
                }
                assert!(net.len() < 512);
                net
            })
            .collect();
        assert_eq!(nets[0].categories(), nets[1].categories());
        assert_eq!(nets[0].categories(), nets[2].categories());
    }

    #[test]
    fn refuse_to_learn_drops_when_full() {
        let mut p = Params::delayed_reward();
        p.vigilance = [0.99, 0.2, 0.5];
        p.on_capacity = CapacityPolicy::RefuseToLearn;
        let mut net = Falcon::<f32, 2, 1, 2>::new(&p.check().unwrap());
        let gamma = net.contribution();
        let outcomes: std::vec::Vec<_> =
            distinct_patterns().map(|x| net.learn(&x, &gamma)).collect();
        assert_eq!(outcomes[2], LearnOutcome::Dropped);
        assert_eq!(net.len(), 2);
        assert_eq!(net.stats().drops, 8);
    }

    #[test]
    fn confidence_updates_and_pruning() {
        let mut net = Falcon::<f32, 2, 1, 4>::new(&config());
        let gamma = net.contribution();
        net.learn(&pattern::<2, 1>(&[0.1, 0.9], 0, 0.5), &gamma);
        net.learn(&pattern::<2, 1>(&[0.9, 0.1], 0, 0.5), &gamma);
        assert_eq!(net.len(), 2);
        net.reinforce(0); // 0.5 + 0.5·0.5 = 0.75
        net.penalize(1); // 0.5 − 0.2·0.5 = 0.4
        net.end_step(); // × 0.9995
        let c: std::vec::Vec<f32> = net.categories().iter().map(|n| n.confidence()).collect();
        assert!((c[0] - 0.75 * 0.9995).abs() < 1e-6 && (c[1] - 0.4 * 0.9995).abs() < 1e-6);
        for _ in 0..5 {
            net.penalize(1);
        }
        // 0.4·0.9995·0.8^5 ≈ 0.131 ≥ τ: nothing pruned yet.
        assert_eq!(net.prune(), 0);
        for _ in 0..15 {
            net.penalize(1);
        }
        // 0.4·0.9995·0.8^20 ≈ 0.0046 < τ = 0.01.
        assert_eq!(net.prune(), 1);
        assert_eq!(net.len(), 1);
        assert_eq!(net.stats().pruned, 1);
        assert!((net.categories()[0].confidence() - 0.75 * 0.9995).abs() < 1e-6);
    }

    #[test]
    fn learning_never_increases_weights_and_keeps_them_in_the_unit_range() {
        let mut net = Falcon::<f32, 18, 5, 32>::new(&config());
        let gamma = net.contribution();
        let mut seed = 99u32;
        let mut next = || {
            seed = seed.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (seed >> 8) as f32 / 16_777_216.0
        };
        for i in 0..500 {
            let before = net.clone();
            let s = minefield_state([next(), next(), next(), next(), next()], i % 8);
            let out = net.learn(&pattern::<18, 5>(&s, i % 5, next()), &gamma);
            if let LearnOutcome::Resonated { index } = out {
                let (old, new) = (&before.categories()[index], &net.categories()[index]);
                assert!(old.state.iter().zip(&new.state).all(|(o, n)| n <= o));
                assert!(old.reward.iter().zip(&new.reward).all(|(o, n)| n <= o));
            }
            assert!(net.categories().iter().all(Category::is_well_formed));
            assert!(net.len() <= 32);
        }
    }

    #[test]
    fn vigilance_one_and_zero() {
        // ρ = 1 on every channel: only identical patterns share a node.
        let mut p = Params::delayed_reward();
        p.vigilance = [1.0; 3];
        let mut strict = Falcon::<f32, 2, 1, 16>::new(&p.check().unwrap());
        // ρ = 0: no reset ever happens, the winner of the competition always learns.
        p.vigilance = [0.0; 3];
        let mut lax = Falcon::<f32, 2, 1, 16>::new(&p.check().unwrap());
        let gamma = strict.contribution();
        for x in distinct_patterns() {
            strict.learn(&x, &gamma);
            let winner = lax.predict(&Pattern { ..x }, &gamma).winner;
            match (winner, lax.learn(&x, &gamma)) {
                (Winner::Committed(j), LearnOutcome::Resonated { index }) => assert_eq!(j, index),
                (Winner::Uncommitted, LearnOutcome::Committed { .. }) => {}
                other => panic!("search went past the winner: {other:?}"),
            }
        }
        assert_eq!(strict.len(), 10);
        assert!(lax.len() < 10);
    }

    #[test]
    fn memory_is_weights_plus_a_constant() {
        use core::mem::size_of;
        // One minefield node: 25 template values, 3 inverse choice denominators, the one-hot
        // action index (1 byte, padded to 4), its cached action term, a confidence and a
        // last-used step.
        assert_eq!(
            size_of::<Category<f32, 18, 5>>(),
            25 * 4 + 3 * 4 + 4 + 4 + 4 + 4
        );
        // Plus the twin of the capacity policy: an index (u16) and an overlap (one scalar).
        let per_node = size_of::<Category<f32, 18, 5>>() + 2 + 4;
        let n64 = size_of::<Falcon<f32, 18, 5, 64>>();
        let n256 = size_of::<Falcon<f32, 18, 5, 256>>();
        assert_eq!(n256 - n64, 192 * per_node);
        let overhead = n64 - 64 * per_node;
        assert!(overhead <= 128, "constant part is {overhead} bytes");
    }

    #[cfg(feature = "fixed")]
    #[test]
    fn fixed_point_choice_values_are_within_the_precision_contract() {
        use fixed::types::I16F16;
        const CHOICE_TOL: f32 = 4e-4;
        let config = config();
        let mut net = Falcon::<I16F16, 18, 5, 4>::new(&config);
        let s = minefield_state([0.25, 1.0, 0.5, 1.0 / 3.0, 0.1], 2);
        let gamma = net.contribution();
        let action = |a: usize| {
            let mut v = [0.0f32; 5];
            v[a] = 1.0;
            v
        };
        let learned = Pattern::new(&s, &action(1), &[0.7, 0.3], InputPolicy::Reject).unwrap();
        let query = Pattern {
            reward: [I16F16::ONE; 2],
            ..learned
        };
        let t = net.predict(&query, &gamma).value.to_f32();
        assert!((t - 0.26379).abs() < CHOICE_TOL, "{t}");
        assert_eq!(
            net.learn(&learned, &gamma),
            LearnOutcome::Committed { index: 0 }
        );
        let t = net.predict(&query, &gamma);
        assert_eq!(t.winner, Winner::Committed(0));
        assert!((t.value.to_f32() - 0.94635).abs() < CHOICE_TOL, "{t:?}");
        let other = Pattern {
            action: one_hot(3),
            ..query
        };
        let t = net.predict(&other, &gamma).value.to_f32();
        assert!((t - 0.49180).abs() < CHOICE_TOL, "{t}");
        // Match tracking works the same: another action at the same state is a new node.
        let again = Pattern::new(&s, &action(4), &[0.7, 0.3], InputPolicy::Reject).unwrap();
        assert_eq!(
            net.learn(&again, &gamma),
            LearnOutcome::Committed { index: 1 }
        );
    }
}
