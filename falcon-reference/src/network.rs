//! The three-channel FALCON network: prediction (§3), learning (§4) and node
//! confidence with fixed capacity (§8).
//!
//! Committed nodes `0..len()` live in a `Vec`; they are followed conceptually by exactly one
//! uncommitted node whose weights are all ones. In the APIs below a node is named by
//! `Option<usize>`: `Some(j)` is committed node `j`, `None` is the uncommitted node.
//!
//! Learning (§4), for one presentation `(x1, x2, x3)`:
//! 1. vigilance starts at the baseline ρ̄;
//! 2. the choice values T_j of Eq.(1) are computed for every node (channels with γ_k > 0 only);
//! 3. the winner is the first maximum of a strict `>` scan over the nodes not yet reset
//!    (committed in index order, the uncommitted node last);
//! 4. the winner's match m_k = |x ∧ w| / |x| (1 when |x| = 0), Eq.(3), is checked against
//!    ρ_k on all three channels;
//! 5. on resonance, Eq.(4): w ← (1 − β) w + β (x ∧ w);
//! 6. on a mismatch the winner is reset (excluded); if the state channel passed
//!    (m1 ≥ ρ1), match tracking sets ρ1 ← min(m1 + ψ, 1); the search goes on at 3.
//!    With `overwrite_on_perfect_state_match`, a mismatch with m1 = 1 instead overwrites the
//!    winner with the input and stops;
//! 7. if the uncommitted node wins it always resonates (m = 1): the pattern is committed as a
//!    new node (w = x), or, at capacity, the capacity rule of §8 applies.

use crate::params::{RefOnCapacity, RefParams};

/// One committed node: three templates plus its confidence bookkeeping (§1, §8).
#[derive(Debug, Clone, PartialEq)]
pub struct RefNode {
    /// State (sensory) template w^{c1}.
    pub state: Vec<f64>,
    /// Action (motor) template w^{c2}.
    pub action: Vec<f64>,
    /// Reward (feedback) template w^{c3}.
    pub reward: Vec<f64>,
    /// Confidence c_j ∈ [0, 1].
    pub confidence: f64,
    /// Step clock of the last learning presentation that resonated with, committed, evicted
    /// into or overwrote this node.
    pub last_used: u64,
}

impl RefNode {
    /// The template of channel `k` (0 = state, 1 = action, 2 = reward).
    pub fn channel(&self, k: usize) -> &[f64] {
        match k {
            0 => &self.state,
            1 => &self.action,
            2 => &self.reward,
            _ => panic!("channel index {k} out of range 0..3"),
        }
    }

    fn channel_mut(&mut self, k: usize) -> &mut Vec<f64> {
        match k {
            0 => &mut self.state,
            1 => &mut self.action,
            2 => &mut self.reward,
            _ => panic!("channel index {k} out of range 0..3"),
        }
    }
}

/// The result of one learning presentation ([`RefNetwork::learn`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RefLearnOutcome {
    /// The search resonated with committed node `j`, which learned by Eq.(4).
    Resonated(usize),
    /// The uncommitted node won and became committed node `j` (the last index).
    Committed(usize),
    /// At capacity: committed node `index` was replaced in place by the new pattern
    /// (§8, `EvictLowestConfidence`, or the redundant node of `EvictRedundant`).
    Evicted {
        /// Index of the replaced node (it now holds the new pattern).
        index: usize,
        /// The evicted node's confidence.
        old_confidence: f64,
        /// The evicted node's last-used step.
        old_last_used: u64,
    },
    /// With `overwrite_on_perfect_state_match`: committed node `j` had m^{c1} = 1 but failed on
    /// another channel, and all its weights were overwritten with the input (§4 item 5).
    Overwritten(usize),
    /// At capacity with no admissible eviction (or `RefuseToLearn`): nothing was learned.
    Dropped,
    /// At capacity (`EvictRedundant`): the input was learned into committed node `j`, its
    /// closest compatible node (Eq. 4, no vigilance test).
    Merged(usize),
}

impl RefLearnOutcome {
    /// The node that holds the pattern after learning, if any.
    pub fn node(&self) -> Option<usize> {
        match *self {
            RefLearnOutcome::Resonated(j)
            | RefLearnOutcome::Committed(j)
            | RefLearnOutcome::Overwritten(j)
            | RefLearnOutcome::Merged(j) => Some(j),
            RefLearnOutcome::Evicted { index, .. } => Some(index),
            RefLearnOutcome::Dropped => None,
        }
    }
}

/// `|x|`, the L1 norm (all values are non-negative).
pub fn norm(x: &[f64]) -> f64 {
    x.iter().sum()
}

/// `|x ∧ w|`, the L1 norm of the element-wise minimum.
pub fn and_norm(x: &[f64], w: &[f64]) -> f64 {
    x.iter().zip(w).map(|(a, b)| a.min(*b)).sum()
}

/// The reference FALCON network (§3, §4, §8).
#[derive(Debug, Clone)]
pub struct RefNetwork {
    params: RefParams,
    dims: [usize; 3],
    nodes: Vec<RefNode>,
    /// The all-ones templates of the uncommitted node.
    ones: [Vec<f64>; 3],
    clock: u64,
    evictions: u64,
    drops: u64,
    prunes: u64,
    overwrites: u64,
}

impl RefNetwork {
    /// An empty network (only the uncommitted node) with channel widths `dims`
    /// (`[n1, n2, n3]`, e.g. `[18, 5, 2]` for the minefield).
    pub fn new(dims: [usize; 3], params: RefParams) -> Self {
        Self {
            params,
            dims,
            nodes: Vec::new(),
            ones: [vec![1.0; dims[0]], vec![1.0; dims[1]], vec![1.0; dims[2]]],
            clock: 0,
            evictions: 0,
            drops: 0,
            prunes: 0,
            overwrites: 0,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &RefParams {
        &self.params
    }

    /// The channel widths `[n1, n2, n3]`.
    pub fn dims(&self) -> [usize; 3] {
        self.dims
    }

    /// The number of committed nodes (the uncommitted node is not counted).
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// `true` when no node is committed.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The committed nodes.
    pub fn nodes(&self) -> &[RefNode] {
        &self.nodes
    }

    /// The committed nodes, mutably (in index order; the uncommitted node stays implicit). For
    /// lockstep comparisons that re-synchronize the reference with another implementation after a
    /// documented near-tie; templates must stay in [0, 1] and the list within the capacity.
    pub fn nodes_mut(&mut self) -> &mut Vec<RefNode> {
        &mut self.nodes
    }

    /// Committed node `j`.
    pub fn node(&self, j: usize) -> &RefNode {
        &self.nodes[j]
    }

    /// The templates `[state, action, reward]` of a node (`None` = uncommitted, all ones).
    pub fn weights(&self, j: Option<usize>) -> [&[f64]; 3] {
        match j {
            Some(j) => {
                let n = &self.nodes[j];
                [&n.state, &n.action, &n.reward]
            }
            None => [&self.ones[0], &self.ones[1], &self.ones[2]],
        }
    }

    /// The confidences of the committed nodes, in index order.
    pub fn confidences(&self) -> Vec<f64> {
        self.nodes.iter().map(|n| n.confidence).collect()
    }

    /// The step clock (number of [`end_step`](Self::end_step) calls so far).
    pub fn step_clock(&self) -> u64 {
        self.clock
    }

    /// Number of evictions so far.
    pub fn evictions(&self) -> u64 {
        self.evictions
    }

    /// Number of dropped patterns so far.
    pub fn drops(&self) -> u64 {
        self.drops
    }

    /// Number of nodes removed by [`prune`](Self::prune) so far.
    pub fn prunes(&self) -> u64 {
        self.prunes
    }

    /// Number of perfect-state-match overwrites so far.
    pub fn overwrites(&self) -> u64 {
        self.overwrites
    }

    fn check_input(&self, x: [&[f64]; 3]) {
        for (k, xk) in x.iter().enumerate() {
            assert_eq!(
                xk.len(),
                self.dims[k],
                "channel {k} has width {} but the network expects {}",
                xk.len(),
                self.dims[k]
            );
            for &v in xk.iter() {
                assert!(
                    v.is_finite() && (0.0..=1.0).contains(&v),
                    "channel {k} value {v} is not in [0, 1]"
                );
            }
        }
    }

    /// Choice value T_j of Eq.(1) for node `j` (`None` = uncommitted):
    /// `Σ_{k: γ_k > 0} γ_k |x_k ∧ w_k| / (α_k + |w_k|)`.
    pub fn choice(&self, j: Option<usize>, x: [&[f64]; 3], gamma: [f64; 3]) -> f64 {
        let w = self.weights(j);
        let mut t = 0.0;
        for k in 0..3 {
            if gamma[k] > 0.0 {
                t += gamma[k] * and_norm(x[k], w[k]) / (self.params.alpha[k] + norm(w[k]));
            }
        }
        t
    }

    /// Choice values of all nodes: index `j < len()` for committed node `j`, the last entry
    /// (index `len()`) for the uncommitted node.
    pub fn choices(&self, x: [&[f64]; 3], gamma: [f64; 3]) -> Vec<f64> {
        (0..self.nodes.len())
            .map(Some)
            .chain(core::iter::once(None))
            .map(|j| self.choice(j, x, gamma))
            .collect()
    }

    /// Match values m_k of Eq.(3) of node `j` for all three channels:
    /// `|x_k ∧ w_k| / |x_k|`, defined as 1 when `|x_k| = 0`.
    pub fn match_values(&self, j: Option<usize>, x: [&[f64]; 3]) -> [f64; 3] {
        let w = self.weights(j);
        let mut m = [1.0; 3];
        for k in 0..3 {
            let size = norm(x[k]);
            if size != 0.0 {
                m[k] = and_norm(x[k], w[k]) / size;
            }
        }
        m
    }

    /// Code competition: the first maximum of a strict `>` scan over the non-excluded entries of
    /// `t` (index `len()` = uncommitted). Returns the index into `t`.
    fn competition(t: &[f64], excluded: &[bool]) -> usize {
        let mut best: Option<usize> = None;
        for (j, &tj) in t.iter().enumerate() {
            if excluded[j] {
                continue;
            }
            match best {
                None => best = Some(j),
                Some(b) if tj > t[b] => best = Some(j),
                Some(_) => {}
            }
        }
        best.expect("the uncommitted node is never excluded")
    }

    /// Prediction (§3): the winner of code competition (`None` = uncommitted) and the
    /// choice values of all nodes (as [`choices`](Self::choices)).
    ///
    /// Without prediction vigilance (the default, all zeros) there is no template matching.
    /// When some component of `prediction_vigilance` is > 0, a winner whose match fails on any
    /// of the three channels is reset and the competition repeats (no match tracking); the
    /// uncommitted node always passes.
    ///
    /// # Panics
    /// If a channel has the wrong width or a value outside [0, 1].
    pub fn predict(
        &self,
        x1: &[f64],
        x2: &[f64],
        x3: &[f64],
        gamma: [f64; 3],
    ) -> (Option<usize>, Vec<f64>) {
        let x = [x1, x2, x3];
        self.check_input(x);
        let t = self.choices(x, gamma);
        let n = self.nodes.len();
        let rho = self.params.prediction_vigilance;
        let check = rho.iter().any(|&r| r > 0.0);
        let mut excluded = vec![false; n + 1];
        loop {
            let j = Self::competition(&t, &excluded);
            if j == n {
                return (None, t);
            }
            if !check {
                return (Some(j), t);
            }
            let m = self.match_values(Some(j), x);
            if (0..3).all(|k| m[k] >= rho[k]) {
                return (Some(j), t);
            }
            excluded[j] = true;
        }
    }

    /// Learning (§4 and the capacity rule of §8) of one presentation with the baseline
    /// vigilance.
    ///
    /// # Panics
    /// If a channel has the wrong width or a value outside [0, 1].
    pub fn learn(
        &mut self,
        x1: &[f64],
        x2: &[f64],
        x3: &[f64],
        gamma: [f64; 3],
    ) -> RefLearnOutcome {
        let x = [x1, x2, x3];
        self.check_input(x);
        let t = self.choices(x, gamma);
        let n = self.nodes.len();
        let mut rho = self.params.vigilance;
        let mut excluded = vec![false; n + 1];
        loop {
            let j = Self::competition(&t, &excluded);
            if j == n {
                // The uncommitted node: m = 1 on every channel, so it always resonates.
                return self.commit(x);
            }
            let m = self.match_values(Some(j), x);
            if (0..3).all(|k| m[k] >= rho[k]) {
                self.learn_node(j, x);
                return RefLearnOutcome::Resonated(j);
            }
            // Mismatch.
            let overwrite = self.params.overwrite_on_perfect_state_match
                || (self.params.overwrite_on_perfect_state_action_match && m[1] == 1.0);
            if overwrite && m[0] == 1.0 {
                let clock = self.clock;
                let node = &mut self.nodes[j];
                for (k, xk) in x.iter().enumerate() {
                    *node.channel_mut(k) = xk.to_vec();
                }
                node.last_used = clock;
                self.overwrites += 1;
                return RefLearnOutcome::Overwritten(j);
            }
            excluded[j] = true;
            if m[0] >= rho[0] {
                // The state channel passed, so the action and/or reward channel failed.
                rho[0] = (m[0] + self.params.psi).min(1.0);
            }
        }
    }

    /// Template learning, Eq.(4), for committed node `j`.
    fn learn_node(&mut self, j: usize, x: [&[f64]; 3]) {
        let beta = self.params.beta;
        let clock = self.clock;
        let node = &mut self.nodes[j];
        for (k, xk) in x.iter().enumerate() {
            let w = node.channel_mut(k);
            for (wi, &xi) in w.iter_mut().zip(xk.iter()) {
                *wi = (1.0 - beta[k]) * *wi + beta[k] * xi.min(*wi);
            }
        }
        node.last_used = clock;
    }

    fn fresh_node(&self, x: [&[f64]; 3]) -> RefNode {
        // The uncommitted node learns with β = 1: w = x ∧ 1 = x.
        RefNode {
            state: x[0].to_vec(),
            action: x[1].to_vec(),
            reward: x[2].to_vec(),
            confidence: self.params.confidence.initial,
            last_used: self.clock,
        }
    }

    /// The uncommitted node won: commit, or apply the capacity rule.
    fn commit(&mut self, x: [&[f64]; 3]) -> RefLearnOutcome {
        if self.nodes.len() < self.params.capacity {
            let node = self.fresh_node(x);
            self.nodes.push(node);
            return RefLearnOutcome::Committed(self.nodes.len() - 1);
        }
        match self.params.on_capacity {
            RefOnCapacity::RefuseToLearn => {
                self.drops += 1;
                RefLearnOutcome::Dropped
            }
            RefOnCapacity::EvictLowestConfidence => {
                let victim = self.eviction_candidate();
                self.evict(victim, x)
            }
            RefOnCapacity::EvictRedundant => self.evict_redundant(x),
        }
    }

    /// Replaces node `victim` by the input, or drops it if there is none.
    fn evict(&mut self, victim: Option<usize>, x: [&[f64]; 3]) -> RefLearnOutcome {
        let Some(e) = victim else {
            self.drops += 1;
            return RefLearnOutcome::Dropped;
        };
        let old = &self.nodes[e];
        let outcome = RefLearnOutcome::Evicted {
            index: e,
            old_confidence: old.confidence,
            old_last_used: old.last_used,
        };
        self.nodes[e] = self.fresh_node(x);
        self.evictions += 1;
        outcome
    }

    /// `EvictRedundant` (see [`RefOnCapacity::EvictRedundant`]), by a search over all pairs.
    fn evict_redundant(&mut self, x: [&[f64]; 3]) -> RefLearnOutcome {
        let first_max = |best: Option<(usize, usize, f64)>, c: (usize, usize, f64)| match best {
            Some(b) if b.2 >= c.2 => Some(b),
            _ => Some(c),
        };
        let absorber = self
            .absorbers(x)
            .into_iter()
            .map(|(j, o)| (j, j, o))
            .fold(None, first_max);
        let pair = self.compatible_pairs().into_iter().fold(None, first_max);
        if let Some((j, _, o)) = absorber
            && pair.is_none_or(|p| o >= p.2)
        {
            self.learn_node(j, x);
            return RefLearnOutcome::Merged(j);
        }
        match (pair.and_then(|(a, b, _)| self.pair_victim(a, b)), absorber) {
            (Some(v), _) => self.evict(Some(v), x),
            (None, Some((j, _, _))) => {
                self.learn_node(j, x);
                RefLearnOutcome::Merged(j)
            }
            (None, None) => {
                let victim = self.eviction_candidate();
                self.evict(victim, x)
            }
        }
    }

    /// The state overlap of templates `a` with node `b` if they are compatible for
    /// `EvictRedundant`: action and reward overlaps at least ρ̄2 and ρ̄3.
    pub fn redundancy_overlap(&self, a: [&[f64]; 3], b: &RefNode) -> Option<f64> {
        let rho = self.params.vigilance;
        let compatible = and_norm(a[1], &b.action) >= rho[1] && and_norm(a[2], &b.reward) >= rho[2];
        compatible.then(|| and_norm(a[0], &b.state))
    }

    /// The nodes `EvictRedundant` may merge input `x` into (compatible, value w3\[0\] ≥ x3\[0\]),
    /// with their state overlap, in index order.
    pub fn absorbers(&self, x: [&[f64]; 3]) -> Vec<(usize, f64)> {
        self.nodes
            .iter()
            .enumerate()
            .filter(|(_, n)| x[2][0] <= n.reward[0])
            .filter_map(|(j, n)| self.redundancy_overlap(x, n).map(|o| (j, o)))
            .collect()
    }

    /// The compatible pairs (a < b) of committed nodes with their state overlap, in order.
    pub fn compatible_pairs(&self) -> Vec<(usize, usize, f64)> {
        let mut pairs = Vec::new();
        for (a, na) in self.nodes.iter().enumerate() {
            let t = [&na.state[..], &na.action[..], &na.reward[..]];
            for (b, nb) in self.nodes.iter().enumerate().skip(a + 1) {
                if let Some(o) = self.redundancy_overlap(t, nb) {
                    pairs.push((a, b, o));
                }
            }
        }
        pairs
    }

    /// The node of pair (`a`, `b`) `EvictRedundant` evicts: the less confident, then the less
    /// recently used, then the lower index, among those not used in the current step.
    pub fn pair_victim(&self, a: usize, b: usize) -> Option<usize> {
        [a, b]
            .into_iter()
            .filter(|&j| self.nodes[j].last_used != self.clock)
            .min_by(|&i, &j| {
                let (x, y) = (&self.nodes[i], &self.nodes[j]);
                x.confidence
                    .total_cmp(&y.confidence)
                    .then(x.last_used.cmp(&y.last_used))
                    .then(i.cmp(&j))
            })
    }

    /// The node to evict: minimum confidence, then smallest last-used step, then lowest index,
    /// among the nodes not used in the current step.
    pub fn eviction_candidate(&self) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (j, node) in self.nodes.iter().enumerate() {
            if node.last_used == self.clock {
                continue;
            }
            best = match best {
                None => Some(j),
                Some(b) => {
                    let cur = &self.nodes[b];
                    let better = node.confidence < cur.confidence
                        || (node.confidence == cur.confidence && node.last_used < cur.last_used);
                    if better { Some(j) } else { Some(b) }
                }
            };
        }
        best
    }

    /// Reinforce committed node `j`: `c ← c + η (1 − c)` (§8).
    pub fn reinforce(&mut self, j: usize) {
        let eta = self.params.confidence.reinforce;
        let c = &mut self.nodes[j].confidence;
        *c += eta * (1.0 - *c);
    }

    /// Penalize committed node `j`: `c ← c − ζ c` (§8).
    pub fn penalize(&mut self, j: usize) {
        let zeta = self.params.confidence.penalize;
        let c = &mut self.nodes[j].confidence;
        *c -= zeta * *c;
    }

    /// End of a step: decay every committed node, `c ← c (1 − δ)`, and advance the step clock.
    pub fn end_step(&mut self) {
        let delta = self.params.confidence.decay;
        for node in &mut self.nodes {
            node.confidence *= 1.0 - delta;
        }
        self.clock += 1;
    }

    /// Threshold pruning (§8 item 4): remove the committed nodes with `c < τ`, keeping the
    /// order of the others. Returns the number removed.
    pub fn prune(&mut self) -> usize {
        let tau = self.params.confidence.prune_threshold;
        let before = self.nodes.len();
        self.nodes.retain(|n| n.confidence >= tau);
        let removed = before - self.nodes.len();
        self.prunes += removed as u64;
        removed
    }
}

#[cfg(test)]
mod tests;
