//! The three-channel FALCON network: prediction (spec §3), learning (spec §4) and node
//! confidence with fixed capacity (spec §8).
//!
//! Committed nodes `0..len()` live in a `Vec`; they are followed conceptually by exactly one
//! uncommitted node whose weights are all ones. In the APIs below a node is named by
//! `Option<usize>`: `Some(j)` is committed node `j`, `None` is the uncommitted node.
//!
//! Learning (spec §4), for one presentation `(x1, x2, x3)`:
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

use super::params::{RefOnCapacity, RefParams};

/// One committed node: three templates plus its confidence bookkeeping (spec §1, §8).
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
    /// (spec §8, `EvictLowestConfidence`, or the redundant node of `EvictRedundant`).
    Evicted {
        /// Index of the replaced node (it now holds the new pattern).
        index: usize,
        /// The evicted node's confidence.
        old_confidence: f64,
        /// The evicted node's last-used step.
        old_last_used: u64,
    },
    /// With `overwrite_on_perfect_state_match`: committed node `j` had m^{c1} = 1 but failed on
    /// another channel, and all its weights were overwritten with the input (spec §4 item 5).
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

/// The reference FALCON network (spec §3, §4, §8).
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

    /// Prediction (spec §3): the winner of code competition (`None` = uncommitted) and the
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

    /// Learning (spec §4 and the capacity rule of §8) of one presentation with the baseline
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
            if self.params.overwrite_on_perfect_state_match && m[0] == 1.0 {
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

    /// Reinforce committed node `j`: `c ← c + η (1 − c)` (spec §8).
    pub fn reinforce(&mut self, j: usize) {
        let eta = self.params.confidence.reinforce;
        let c = &mut self.nodes[j].confidence;
        *c += eta * (1.0 - *c);
    }

    /// Penalize committed node `j`: `c ← c − ζ c` (spec §8).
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

    /// Threshold pruning (spec §8 item 4): remove the committed nodes with `c < τ`, keeping the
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
mod tests {
    use super::*;
    use rand_core::SeedableRng;
    use rand_pcg::Pcg32;

    use super::super::policy::{below, uniform01};

    /// A minefield-like state with |S| = 6: five sonar values, their complements and a bearing
    /// one-hot of 8.
    fn minefield_state(sonar: [f64; 5], bearing: usize) -> Vec<f64> {
        let mut s: Vec<f64> = sonar.to_vec();
        s.extend(sonar.iter().map(|v| 1.0 - v));
        let mut b = vec![0.0; 8];
        b[bearing] = 1.0;
        s.extend(b);
        s
    }

    fn one_hot(n: usize, a: usize) -> Vec<f64> {
        let mut v = vec![0.0; n];
        v[a] = 1.0;
        v
    }

    const TD_GAMMA: [f64; 3] = [0.5, 0.5, 0.0];

    #[test]
    fn choice_values_of_section_3() {
        let mut net = RefNetwork::new([18, 5, 2], RefParams::delayed());
        let s = minefield_state([0.25, 1.0, 1.0, 1.0, 1.0 / 13.0], 3);
        assert!((norm(&s) - 6.0).abs() < 1e-12);
        let ones = [1.0; 2];
        // Empty network: only the uncommitted node, 0.5·6/18.1 + 0.5·1/5.1 = 0.26379.
        let (w, t) = net.predict(&s, &one_hot(5, 2), &ones, TD_GAMMA);
        assert_eq!(w, None);
        assert_eq!(t.len(), 1);
        assert!((t[0] - 0.26379).abs() < 5e-6);
        assert!((t[0] - (0.5 * 6.0 / 18.1 + 0.5 * 1.0 / 5.1)).abs() < 1e-12);

        assert_eq!(
            net.learn(&s, &one_hot(5, 2), &[0.5, 0.5], TD_GAMMA),
            RefLearnOutcome::Committed(0)
        );
        // Same state, same action: 0.5·6/6.1 + 0.5·1/1.1 = 0.94635.
        let (w, t) = net.predict(&s, &one_hot(5, 2), &ones, TD_GAMMA);
        assert_eq!(w, Some(0));
        assert!((t[0] - 0.94635).abs() < 5e-6);
        assert!((t[1] - 0.26379).abs() < 5e-6);
        // Same state, different action: 0.5·6/6.1 = 0.49180.
        let (w, t) = net.predict(&s, &one_hot(5, 4), &ones, TD_GAMMA);
        assert_eq!(w, Some(0));
        assert!((t[0] - 0.49180).abs() < 5e-6);
    }

    #[test]
    fn match_tracking_creates_a_node_for_a_new_action() {
        let mut net = RefNetwork::new([18, 5, 2], RefParams::delayed());
        let s = minefield_state([0.5, 0.25, 1.0, 0.125, 0.0625], 0);
        assert_eq!(
            net.learn(&s, &one_hot(5, 1), &[0.3, 0.7], TD_GAMMA),
            RefLearnOutcome::Committed(0)
        );
        // Node 0 wins (0.4918 > 0.2638) but its action match is 0 < 0.2: reset, state match 1
        // raises ρ1 to min(1.001, 1) = 1; the uncommitted node is next and commits.
        assert_eq!(
            net.learn(&s, &one_hot(5, 3), &[0.3, 0.7], TD_GAMMA),
            RefLearnOutcome::Committed(1)
        );
        assert_eq!(net.len(), 2);
        assert_eq!(net.node(0).action, one_hot(5, 1));
        assert_eq!(net.node(1).action, one_hot(5, 3));
        // Presenting the first pair again resonates with node 0.
        assert_eq!(
            net.learn(&s, &one_hot(5, 1), &[0.3, 0.7], TD_GAMMA),
            RefLearnOutcome::Resonated(0)
        );
        assert_eq!(net.len(), 2);
    }

    #[test]
    fn perfect_state_match_overwrite_option() {
        let params = RefParams {
            overwrite_on_perfect_state_match: true,
            ..RefParams::delayed()
        };
        let mut net = RefNetwork::new([18, 5, 2], params);
        let s = minefield_state([0.5, 0.25, 1.0, 0.125, 0.0625], 0);
        net.learn(&s, &one_hot(5, 1), &[0.3, 0.7], TD_GAMMA);
        assert_eq!(
            net.learn(&s, &one_hot(5, 3), &[0.9, 0.1], TD_GAMMA),
            RefLearnOutcome::Overwritten(0)
        );
        assert_eq!(net.len(), 1);
        assert_eq!(net.overwrites(), 1);
        assert_eq!(net.node(0).state, s);
        assert_eq!(net.node(0).action, one_hot(5, 3));
        assert_eq!(net.node(0).reward, vec![0.9, 0.1]);
    }

    #[test]
    fn match_tracking_rejects_a_weaker_state_match() {
        // One complement-coded feature, two actions, state-only choice γ = (1, 0, 0).
        let g = [1.0, 0.0, 0.0];
        let mut net = RefNetwork::new([2, 2, 2], RefParams::delayed());
        net.learn(&[0.5, 0.5], &[1.0, 0.0], &[1.0, 0.0], g);
        net.learn(&[0.3, 0.7], &[0.0, 1.0], &[1.0, 0.0], g);
        assert_eq!(net.len(), 2);
        // x = (0.45, 0.55), action 1:
        //   T0 = (0.45 + 0.5)/1.1 = 0.8636, T1 = (0.3 + 0.55)/1.1 = 0.7727, T_u = 1/2.1 = 0.476.
        //   Node 0: m = (0.95, 0, 1) fails on the action, ρ1 ← 0.951.
        //   Node 1: m = (0.85, 1, 1) would resonate at baseline, but 0.85 < 0.951: reset.
        //   The uncommitted node commits node 2.
        let (w, t) = net.predict(&[0.45, 0.55], &[1.0, 1.0], &[1.0, 0.0], g);
        assert_eq!(w, Some(0));
        assert!((t[0] - 0.95 / 1.1).abs() < 1e-12);
        assert!((t[1] - 0.85 / 1.1).abs() < 1e-12);
        assert_eq!(
            net.learn(&[0.45, 0.55], &[0.0, 1.0], &[1.0, 0.0], g),
            RefLearnOutcome::Committed(2)
        );
        // x = (0.35, 0.65), action 1: T1 = (0.3 + 0.65)/1.1 beats T0 = (0.35 + 0.5)/1.1, and the
        // new node 2 = (0.45, 0.55): T2 = (0.35 + 0.55)/1.1. Node 1 resonates directly.
        assert_eq!(
            net.learn(&[0.35, 0.65], &[0.0, 1.0], &[1.0, 0.0], g),
            RefLearnOutcome::Resonated(1)
        );
        // Learning with β = 1: w ← x ∧ w = (0.3, 0.65).
        assert_eq!(net.node(1).state, vec![0.3, 0.65]);
    }

    #[test]
    fn reward_vigilance_and_template_min() {
        // Reward template after learning Q values {0.3, 0.6}: (min Q, 1 − max Q) = (0.3, 0.4).
        let mut net = RefNetwork::new([18, 5, 2], RefParams::delayed());
        let s = minefield_state([1.0, 1.0, 1.0, 1.0, 1.0], 2);
        net.learn(&s, &one_hot(5, 0), &[0.3, 0.7], TD_GAMMA);
        // Reward match of (0.6, 0.4) against (0.3, 0.7): 0.3 + 0.4 = 0.7 ≥ 0.5, resonates.
        assert_eq!(
            net.learn(&s, &one_hot(5, 0), &[0.6, 0.4], TD_GAMMA),
            RefLearnOutcome::Resonated(0)
        );
        assert!((net.node(0).reward[0] - 0.3).abs() < 1e-15);
        assert!((net.node(0).reward[1] - 0.4).abs() < 1e-15);
        // Reward match of (0.95, 0.05): 0.3 + 0.05 = 0.35 < 0.5: reset with the state channel
        // passed (m1 = 1 → ρ1 = 1), the uncommitted node commits.
        assert_eq!(
            net.learn(&s, &one_hot(5, 0), &[0.95, 0.05], TD_GAMMA),
            RefLearnOutcome::Committed(1)
        );
    }

    #[test]
    fn tie_goes_to_the_lowest_index() {
        let mut net = RefNetwork::new([2, 1, 2], RefParams::delayed());
        let g = [1.0, 0.0, 0.0];
        // Two nodes with the same state template but different rewards (made by match tracking).
        net.learn(&[0.5, 0.5], &[1.0], &[1.0, 0.0], g);
        net.learn(&[0.5, 0.5], &[1.0], &[0.0, 1.0], g);
        assert_eq!(net.len(), 2);
        let (w, t) = net.predict(&[0.5, 0.5], &[1.0], &[1.0, 1.0], g);
        assert_eq!(t[0], t[1]);
        assert_eq!(w, Some(0));
    }

    #[test]
    fn empty_input_matches_fully() {
        let net = RefNetwork::new([2, 2, 2], RefParams::delayed());
        assert_eq!(
            net.match_values(None, [&[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0]]),
            [1.0; 3]
        );
    }

    #[test]
    fn prediction_vigilance_resets_poor_winners() {
        let g = [1.0, 0.0, 0.0];
        let params = RefParams {
            prediction_vigilance: [0.9, 0.0, 0.0],
            ..RefParams::delayed()
        };
        let mut net = RefNetwork::new([2, 1, 2], params);
        net.learn(&[0.5, 0.5], &[1.0], &[1.0, 0.0], g);
        // x = (0.1, 0.9): T0 = (0.1 + 0.5)/1.1 = 0.545 > T_u = 1/2.1; m1 = 0.6 < 0.9: reset.
        let (w, _) = net.predict(&[0.1, 0.9], &[1.0], &[1.0, 1.0], g);
        assert_eq!(w, None);
        // x = (0.45, 0.55): m1 = 0.95 ≥ 0.9.
        let (w, _) = net.predict(&[0.45, 0.55], &[1.0], &[1.0, 1.0], g);
        assert_eq!(w, Some(0));
        // Default (zero) prediction vigilance: node 0 wins the first query too.
        let mut plain = RefNetwork::new([2, 1, 2], RefParams::delayed());
        plain.learn(&[0.5, 0.5], &[1.0], &[1.0, 0.0], g);
        assert_eq!(
            plain.predict(&[0.1, 0.9], &[1.0], &[1.0, 1.0], g).0,
            Some(0)
        );
    }

    /// A random complement-coded presentation for [2 features, 3 actions, reward].
    fn random_pattern(rng: &mut Pcg32) -> [Vec<f64>; 3] {
        let f1 = (below(rng, 5) as f64) / 4.0;
        let f2 = (below(rng, 5) as f64) / 4.0;
        let a = below(rng, 3);
        let q = uniform01(rng);
        [
            vec![f1, f2, 1.0 - f1, 1.0 - f2],
            one_hot(3, a),
            vec![q, 1.0 - q],
        ]
    }

    #[test]
    fn weights_never_increase_with_beta_one() {
        let mut rng = Pcg32::seed_from_u64(7);
        let mut net = RefNetwork::new([4, 3, 2], RefParams::delayed());
        for _ in 0..2000 {
            let before: Vec<RefNode> = net.nodes().to_vec();
            let [x1, x2, x3] = random_pattern(&mut rng);
            let out = net.learn(&x1, &x2, &x3, TD_GAMMA);
            for (j, old) in before.iter().enumerate() {
                let new = net.node(j);
                for k in 0..3 {
                    for (o, n) in old.channel(k).iter().zip(new.channel(k)) {
                        assert!(
                            n <= o,
                            "weight increased at node {j} channel {k}: {o} -> {n}"
                        );
                    }
                }
            }
            if let RefLearnOutcome::Resonated(j) = out {
                // With β = 1 the template becomes exactly x ∧ w_old.
                for k in 0..3 {
                    let x = [&x1, &x2, &x3][k];
                    for ((o, n), xi) in before[j]
                        .channel(k)
                        .iter()
                        .zip(net.node(j).channel(k))
                        .zip(x)
                    {
                        assert_eq!(*n, o.min(*xi));
                    }
                }
            }
            net.end_step();
        }
        assert!(net.len() > 10);
    }

    fn run_capacity(capacity: usize, seed: u64) -> RefNetwork {
        let params = RefParams {
            capacity,
            on_capacity: RefOnCapacity::EvictLowestConfidence,
            ..RefParams::delayed()
        };
        let mut rng = Pcg32::seed_from_u64(seed);
        let mut net = RefNetwork::new([4, 3, 2], params);
        for i in 0..3000 {
            let [x1, x2, x3] = random_pattern(&mut rng);
            let out = net.learn(&x1, &x2, &x3, TD_GAMMA);
            assert!(net.len() <= capacity);
            if let RefLearnOutcome::Evicted { index, .. } = out {
                assert_eq!(net.node(index).state, x1);
                assert_eq!(net.node(index).confidence, 0.5);
            }
            // Three presentations per step, so with capacity 2 every node can be in use in the
            // current step and drops happen too.
            if i % 3 == 2 {
                net.end_step();
            }
        }
        net
    }

    #[test]
    fn capacity_one_and_two_are_never_exceeded() {
        for capacity in [1, 2] {
            let net = run_capacity(capacity, 11 + capacity as u64);
            assert_eq!(net.len(), capacity);
            assert!(net.evictions() > 0);
            assert!(net.drops() > 0);
        }
    }

    #[test]
    fn redundant_eviction_and_merge_on_a_small_example() {
        // The same example as the core's test of `EvictRedundant`.
        let params = RefParams {
            capacity: 3,
            vigilance: [0.99, 0.2, 0.5],
            ..RefParams::delayed()
        };
        assert_eq!(params.on_capacity, RefOnCapacity::EvictRedundant);
        let g = [0.5, 0.5, 0.0];
        let mut net = RefNetwork::new([2, 2, 2], params);
        let learn = |net: &mut RefNetwork, s: f64, a: usize, q: f64| {
            let mut action = [0.0; 2];
            action[a] = 1.0;
            net.learn(&[s, 1.0 - s], &action, &[q, 1.0 - q], g)
        };
        for (j, (s, q)) in [(0.125, 0.875), (0.75, 0.875), (0.6875, 0.75)]
            .into_iter()
            .enumerate()
        {
            assert_eq!(learn(&mut net, s, 0, q), RefLearnOutcome::Committed(j));
            net.end_step();
        }
        assert_eq!(net.compatible_pairs()[2], (1, 2, 0.9375));
        let out = learn(&mut net, 0.375, 0, 0.9375);
        assert!(
            matches!(out, RefLearnOutcome::Evicted { index: 1, .. }),
            "{out:?}"
        );
        net.end_step();
        assert_eq!(learn(&mut net, 0.75, 0, 0.5), RefLearnOutcome::Merged(2));
        assert_eq!(net.node(2).state, vec![0.6875, 0.25]);
        assert_eq!(net.node(2).reward, vec![0.5, 0.25]);
        net.end_step();
        let out = learn(&mut net, 0.25, 1, 0.25);
        assert!(
            matches!(out, RefLearnOutcome::Evicted { index: 0, .. }),
            "{out:?}"
        );
        assert_eq!(net.evictions(), 2);
    }

    #[test]
    fn eviction_order() {
        let params = RefParams {
            capacity: 2,
            on_capacity: RefOnCapacity::EvictLowestConfidence,
            ..RefParams::delayed()
        };
        let g = [1.0, 0.0, 0.0];
        let mut net = RefNetwork::new([2, 1, 2], params);
        let (a, b, c) = ([1.0, 0.0], [0.0, 1.0], [0.5, 0.5]);
        // Capacity 1 in a single step: the only node was used now, so a new pattern is dropped.
        assert_eq!(
            net.learn(&a, &[1.0], &[1.0, 0.0], g),
            RefLearnOutcome::Committed(0)
        );
        net.end_step(); // node 0: 0.5 · 0.9995 = 0.49975
        assert_eq!(
            net.learn(&b, &[1.0], &[1.0, 0.0], g),
            RefLearnOutcome::Committed(1)
        );
        net.end_step(); // node 0: 0.49975 · 0.9995, node 1: 0.49975
        assert!((net.node(0).confidence - 0.5 * 0.9995 * 0.9995).abs() < 1e-15);
        assert!((net.node(1).confidence - 0.49975).abs() < 1e-15);
        // c = (0.5, 0.5) matches node 0 with 0.5 / 1 ≥ 0.2 on the state channel... so use a
        // reward that fails: (0, 1) against (1, 0) has reward match 0.
        let out = net.learn(&c, &[1.0], &[0.0, 1.0], g);
        assert_eq!(
            out,
            RefLearnOutcome::Evicted {
                index: 0,
                old_confidence: 0.5 * 0.9995 * 0.9995,
                old_last_used: 0
            }
        );
        assert_eq!(net.node(0).state, c.to_vec());
        assert_eq!(net.node(0).last_used, 2);
        // Same step: node 0 is protected, node 1 is evictable.
        let out = net.learn(&a, &[1.0], &[0.5, 0.5], g);
        assert!(matches!(out, RefLearnOutcome::Evicted { index: 1, .. }));
        // Same step again: both nodes used now, so the pattern is dropped.
        let out = net.learn(&b, &[1.0], &[0.0, 1.0], g);
        assert_eq!(out, RefLearnOutcome::Dropped);
        assert_eq!((net.evictions(), net.drops()), (2, 1));
    }

    #[test]
    fn eviction_ties_by_last_used_then_index() {
        // c0 = 0: every confidence stays exactly 0, so only last-used and index decide.
        let mut params = RefParams {
            capacity: 2,
            on_capacity: RefOnCapacity::EvictLowestConfidence,
            ..RefParams::delayed()
        };
        params.confidence.initial = 0.0;
        let g = [1.0, 0.0, 0.0];
        let mut net = RefNetwork::new([2, 1, 2], params);
        net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g); // node 0, step 0
        net.end_step();
        net.learn(&[0.0, 1.0], &[1.0], &[1.0, 0.0], g); // node 1, step 1
        net.end_step();
        assert_eq!(
            net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g),
            RefLearnOutcome::Resonated(0)
        ); // node 0 used at step 2
        net.end_step();
        // Step 3: both have c = 0; node 1 was used least recently.
        let out = net.learn(&[0.5, 0.5], &[1.0], &[0.0, 1.0], g);
        assert!(matches!(
            out,
            RefLearnOutcome::Evicted {
                index: 1,
                old_last_used: 1,
                ..
            }
        ));
        // Two nodes committed in the same step with equal confidence: lowest index goes.
        let mut net = RefNetwork::new([2, 1, 2], params);
        net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g);
        net.learn(&[0.0, 1.0], &[1.0], &[1.0, 0.0], g);
        net.end_step();
        let out = net.learn(&[0.5, 0.5], &[1.0], &[0.0, 1.0], g);
        assert!(matches!(out, RefLearnOutcome::Evicted { index: 0, .. }));
    }

    #[test]
    fn refuse_to_learn_drops() {
        let params = RefParams {
            capacity: 1,
            on_capacity: RefOnCapacity::RefuseToLearn,
            ..RefParams::delayed()
        };
        let g = [1.0, 0.0, 0.0];
        let mut net = RefNetwork::new([2, 1, 2], params);
        net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g);
        net.end_step();
        assert_eq!(
            net.learn(&[0.0, 1.0], &[1.0], &[1.0, 0.0], g),
            RefLearnOutcome::Dropped
        );
        assert_eq!((net.len(), net.drops(), net.evictions()), (1, 1, 0));
        assert_eq!(net.node(0).state, vec![1.0, 0.0]);
    }

    #[test]
    fn confidence_updates_and_pruning() {
        let g = [1.0, 0.0, 0.0];
        let mut net = RefNetwork::new([2, 1, 2], RefParams::delayed());
        net.learn(&[1.0, 0.0], &[1.0], &[1.0, 0.0], g);
        net.learn(&[0.0, 1.0], &[1.0], &[1.0, 0.0], g);
        assert_eq!(net.confidences(), vec![0.5, 0.5]);
        net.reinforce(0); // 0.5 + 0.5 · 0.5 = 0.75
        net.penalize(1); // 0.5 − 0.2 · 0.5 = 0.4
        assert_eq!(net.confidences(), vec![0.75, 0.4]);
        net.end_step();
        assert!((net.node(0).confidence - 0.75 * 0.9995).abs() < 1e-15);
        assert!((net.node(1).confidence - 0.4 * 0.9995).abs() < 1e-15);
        assert_eq!(net.step_clock(), 1);
        // Penalize node 1 down to below 0.01: 0.4 · 0.9995 · 0.8^n < 0.01 needs n = 17.
        for _ in 0..16 {
            net.penalize(1);
        }
        assert!(net.node(1).confidence > 0.01);
        assert_eq!(net.prune(), 0);
        net.penalize(1);
        assert!(net.node(1).confidence < 0.01);
        assert_eq!(net.prune(), 1);
        assert_eq!((net.len(), net.prunes()), (1, 1));
        assert_eq!(net.node(0).state, vec![1.0, 0.0]);
    }

    #[test]
    #[should_panic(expected = "not in [0, 1]")]
    fn rejects_out_of_range_input() {
        let net = RefNetwork::new([2, 1, 2], RefParams::delayed());
        net.predict(&[1.5, 0.0], &[1.0], &[1.0, 1.0], [1.0, 0.0, 0.0]);
    }
}
