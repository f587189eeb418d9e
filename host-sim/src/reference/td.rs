//! TD-FALCON (spec §6): Q-value prediction, action selection, the four TD rules and value
//! learning, with the usage signal of spec §8 (product policy item 2).
//!
//! One training step (spec §6.6) is `act` then `learn`:
//! - [`RefTdAgent::act`] predicts Q(s, a) for every valid action by presenting
//!   (S, one-hot(a), (1, 1)) with γ = (0.5, 0.5, 0) (Eqs.(6)-(7), §6.2), chooses an action by
//!   the behaviour policy (§6.3), and caches S, a, Q(s, a) and the prediction winner. Under
//!   on-policy SARSA the a' chosen in the previous `learn` is returned instead if it is valid.
//! - [`RefTdAgent::learn`] computes the next-state value M (1 after success, 0 after failure,
//!   otherwise `max_{a' ∈ V(s')} Q(s', a')` or `Q(s', a')` for SARSA, a truncated step
//!   bootstrapping as usual), TD = r + γ M − Q, the new value by the selected rule (§6.4), and
//!   presents (S, one-hot(a), (Q_new, 1 − Q_new)) for learning (§6.5). A resonance with an
//!   existing committed node reinforces it; then the step ends (confidence decay).
//! - [`RefTdAgent::end_trial`] decays ε: ε ← max(ε − Δε, ε_min).
//!
//! Choices where the spec is silent:
//! - an empty valid set at s' gives M = 0 (the floor of 0 in \[R\]'s max) and no a';
//! - on a truncated step (timeout) under on-policy SARSA, a' is still drawn for the target
//!   (consuming the generator) but is not kept, because the trial is over;
//! - the `Ratio` readout of a reward template (0, 0) is 0.5;
//! - the optional TD penalty hits the cached prediction winner before the learning
//!   presentation (so an eviction during learning cannot redirect it);
//! - a learning outcome other than `Resonated` (commit, eviction, overwrite, drop) triggers no
//!   reinforcement.

use rand_core::Rng;

use super::network::{RefLearnOutcome, RefNetwork};
use super::params::{RefParams, RefPolicy, RefQReadout, RefSarsaMode, RefTdRule};
use super::policy::{epsilon_greedy, pick_max, softmax, valid_actions};

/// What followed the action: the next state, or the end of the trial (spec §7.5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RefNext<'a> {
    /// The trial goes on at `state` with the valid-action mask `valid`.
    Continue {
        /// The next state s'.
        state: &'a [f64],
        /// Valid actions at s' (bit `a` = action `a`).
        valid: u8,
    },
    /// The trial was cut (timeout) at `state`; not an MDP terminal, so TD bootstraps from s'.
    Truncated {
        /// The state s' where the trial was cut.
        state: &'a [f64],
        /// Valid actions at s'.
        valid: u8,
    },
    /// The target was reached: M = `terminal_success_value` (1).
    Success,
    /// A mine was hit: M = `terminal_failure_value` (0).
    Failure,
}

/// Diagnostics of one [`RefTdAgent::learn`] call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefStepInfo {
    /// The action that was learned about.
    pub action: usize,
    /// Q(s, a) predicted in `act`.
    pub q: f64,
    /// The next-state value M.
    pub next_value: f64,
    /// TD = r + γ M − Q(s, a).
    pub td: f64,
    /// The value presented for learning.
    pub q_new: f64,
    /// `true` when the bounded rule left [0, 1] and the safety clamp acted.
    pub clamped: bool,
    /// The SARSA next action a' drawn for the target (None for Q-learning and terminal steps).
    pub next_action: Option<usize>,
    /// The node penalized by the optional TD penalty, if any.
    pub penalized: Option<usize>,
    /// The result of the learning presentation.
    pub outcome: RefLearnOutcome,
}

/// The Q readout of a node (spec §6.2): `q0` for the uncommitted node, otherwise per `readout`
/// from the reward template `w = (w1, w2)`.
pub fn q_readout(readout: RefQReadout, q0: f64, reward_template: Option<&[f64]>) -> f64 {
    match reward_template {
        None => q0,
        Some(w) => match readout {
            RefQReadout::FirstComponent => w[0],
            RefQReadout::Ratio => {
                let s = w[0] + w[1];
                if s == 0.0 { 0.5 } else { w[0] / s }
            }
            RefQReadout::Centroid => (w[0] + 1.0 - w[1]) / 2.0,
        },
    }
}

/// The TD value update of spec §6.4 for `rule`: TD = r + γ M − Q, then
/// threshold rules `clip(Q + α TD)`, bounded rules `Q + α TD (1 − Q)` followed by a safety
/// clamp to [0, 1]. Returns `(TD, Q_new, clamped)`; `clamped` is only ever `true` for the
/// bounded rules.
pub fn td_update(
    rule: RefTdRule,
    q: f64,
    r: f64,
    discount: f64,
    m: f64,
    alpha: f64,
) -> (f64, f64, bool) {
    let td = r + discount * m - q;
    if rule.is_bounded() {
        let raw = q + alpha * td * (1.0 - q);
        let clamped = raw.clamp(0.0, 1.0);
        (td, clamped, clamped != raw)
    } else {
        (td, (q + alpha * td).clamp(0.0, 1.0), false)
    }
}

/// What `act` remembers for the following `learn`.
#[derive(Debug, Clone)]
struct Pending {
    state: Vec<f64>,
    action: usize,
    q: f64,
    winner: Option<usize>,
}

/// The reference TD-FALCON agent (spec §6).
#[derive(Debug, Clone)]
pub struct RefTdAgent {
    params: RefParams,
    network: RefNetwork,
    n_actions: usize,
    epsilon: f64,
    trials: u64,
    clamps: u64,
    pending: Option<Pending>,
    next_action: Option<usize>,
}

impl RefTdAgent {
    /// A fresh agent (one uncommitted node) for states of width `state_dim` and `n_actions`
    /// actions (at most 8, the width of the valid mask). ε starts at `params.epsilon.initial`.
    ///
    /// # Panics
    /// If `n_actions` is 0 or more than 8.
    pub fn new(params: RefParams, state_dim: usize, n_actions: usize) -> Self {
        assert!((1..=8).contains(&n_actions), "1..=8 actions are supported");
        Self {
            params,
            network: RefNetwork::new([state_dim, n_actions, 2], params),
            n_actions,
            epsilon: params.epsilon.initial,
            trials: 0,
            clamps: 0,
            pending: None,
            next_action: None,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &RefParams {
        &self.params
    }

    /// The network.
    pub fn network(&self) -> &RefNetwork {
        &self.network
    }

    /// The network, mutably (for experiments; the agent's cached prediction assumes the network
    /// does not change between `act` and `learn`).
    pub fn network_mut(&mut self) -> &mut RefNetwork {
        &mut self.network
    }

    /// The number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// The current ε.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }

    /// Overrides the current ε.
    pub fn set_epsilon(&mut self, epsilon: f64) {
        self.epsilon = epsilon;
    }

    /// Number of completed trials ([`end_trial`](Self::end_trial) calls).
    pub fn trials(&self) -> u64 {
        self.trials
    }

    /// Number of times the bounded-rule safety clamp acted.
    pub fn clamp_count(&self) -> u64 {
        self.clamps
    }

    /// The SARSA a' kept for the next `act` (on-policy mode only).
    pub fn pending_next_action(&self) -> Option<usize> {
        self.next_action
    }

    fn one_hot(&self, a: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.n_actions];
        v[a] = 1.0;
        v
    }

    /// Q(s, a) and the prediction winner (`None` = uncommitted) for one action (spec §6.2).
    pub fn q_value(&self, state: &[f64], action: usize) -> (f64, Option<usize>) {
        let (winner, _) =
            self.network
                .predict(state, &self.one_hot(action), &[1.0, 1.0], self.params.gamma);
        let template = winner.map(|j| self.network.node(j).reward.as_slice());
        (
            q_readout(self.params.readout, self.params.q0, template),
            winner,
        )
    }

    /// `(action, Q(s, a), winner)` for the valid actions of `valid`, in increasing order.
    pub fn q_values(&self, state: &[f64], valid: u8) -> Vec<(usize, f64, Option<usize>)> {
        valid_actions(valid, self.n_actions)
            .into_iter()
            .map(|a| {
                let (q, w) = self.q_value(state, a);
                (a, q, w)
            })
            .collect()
    }

    fn candidates(&self, state: &[f64], valid: u8) -> Vec<(usize, f64)> {
        self.q_values(state, valid)
            .into_iter()
            .map(|(a, q, _)| (a, q))
            .collect()
    }

    /// The behaviour policy (ε-greedy with the current ε, or softmax) over `candidates`.
    fn behaviour<R: Rng + ?Sized>(&self, candidates: &[(usize, f64)], rng: &mut R) -> usize {
        match self.params.policy {
            RefPolicy::EpsilonGreedy => epsilon_greedy(candidates, self.epsilon, rng),
            RefPolicy::Softmax { tau } => softmax(candidates, tau, rng),
        }
    }

    /// The greedy action at `state` (no exploration; ties broken with one `below` draw). Does
    /// not change the agent. For evaluation.
    ///
    /// # Panics
    /// If no action is valid.
    pub fn greedy_action<R: Rng + ?Sized>(&self, state: &[f64], valid: u8, rng: &mut R) -> usize {
        pick_max(&self.candidates(state, valid), rng)
    }

    /// Chooses the action to execute at `state` (spec §6.6 step 2) and remembers S, a, Q(s, a).
    ///
    /// Under on-policy SARSA, a kept a' that is valid in `valid` is returned without a draw.
    ///
    /// # Panics
    /// If no action is valid, or `state` does not fit the network.
    pub fn act<R: Rng + ?Sized>(&mut self, state: &[f64], valid: u8, rng: &mut R) -> usize {
        assert!(
            !valid_actions(valid, self.n_actions).is_empty(),
            "act needs at least one valid action"
        );
        let kept = self.next_action.take().filter(|&a| valid & (1u8 << a) != 0);
        let (action, q, winner) = match kept {
            Some(a) => {
                let (q, w) = self.q_value(state, a);
                (a, q, w)
            }
            None => {
                let qs = self.q_values(state, valid);
                let candidates: Vec<(usize, f64)> = qs.iter().map(|&(a, q, _)| (a, q)).collect();
                let a = self.behaviour(&candidates, rng);
                let &(_, q, w) = qs
                    .iter()
                    .find(|e| e.0 == a)
                    .expect("chosen among candidates");
                (a, q, w)
            }
        };
        self.pending = Some(Pending {
            state: state.to_vec(),
            action,
            q,
            winner,
        });
        action
    }

    /// Replaces the action chosen by the last [`act`](Self::act) with `action`, as if the policy
    /// had picked it: the cached Q(s, a) and prediction winner are recomputed for it. For lockstep
    /// comparisons that keep a reference running on another implementation's action after a
    /// disagreement; draws nothing.
    ///
    /// # Panics
    /// If there was no `act` since the last `learn`, or `action` is not below `n_actions`.
    pub fn override_action(&mut self, action: usize) {
        assert!(action < self.n_actions, "action {action} out of range");
        let pending = self
            .pending
            .take()
            .expect("override_action needs a preceding act");
        let (q, winner) = self.q_value(&pending.state, action);
        self.pending = Some(Pending {
            action,
            q,
            winner,
            ..pending
        });
    }

    /// Learns from the outcome of the last `act` (spec §6.6 steps 4-5), then ends the step.
    ///
    /// # Panics
    /// If there was no `act` since the last `learn`, or `reward` is not finite.
    pub fn learn<R: Rng + ?Sized>(
        &mut self,
        reward: f64,
        next: RefNext<'_>,
        rng: &mut R,
    ) -> RefStepInfo {
        assert!(reward.is_finite(), "reward must be finite");
        let pending = self.pending.take().expect("learn needs a preceding act");
        self.next_action = None;
        let p = self.params;

        // Next-state value M.
        let mut next_action = None;
        let next_value = match next {
            RefNext::Success => p.terminal_success_value,
            RefNext::Failure => p.terminal_failure_value,
            RefNext::Continue { state, valid } | RefNext::Truncated { state, valid } => {
                if p.td_rule.is_sarsa() {
                    let qs = self.candidates(state, valid);
                    if qs.is_empty() {
                        0.0
                    } else {
                        let a2 = self.behaviour(&qs, rng);
                        next_action = Some(a2);
                        qs.iter()
                            .find(|e| e.0 == a2)
                            .expect("chosen among candidates")
                            .1
                    }
                } else {
                    let mask = if p.q_max_over_all_actions {
                        u8::MAX
                    } else {
                        valid
                    };
                    self.candidates(state, mask)
                        .iter()
                        .map(|&(_, q)| q)
                        .fold(0.0, f64::max)
                }
            }
        };

        // New value.
        let (td, mut q_new, clamped) = td_update(
            p.td_rule, pending.q, reward, p.discount, next_value, p.td_alpha,
        );
        if clamped {
            self.clamps += 1;
        }
        if p.immediate_reward_as_q {
            q_new = reward;
        }
        if p.direct_access_terminal_q {
            match next {
                RefNext::Success => q_new = 1.0,
                RefNext::Failure => q_new = 0.0,
                _ => {}
            }
        }

        // Optional TD penalty of the prediction winner.
        let mut penalized = None;
        if let (Some(threshold), Some(j)) = (p.td_penalize_threshold, pending.winner)
            && td.abs() > threshold
        {
            self.network.penalize(j);
            penalized = Some(j);
        }

        // Value learning (spec §6.5).
        let action_vec = self.one_hot(pending.action);
        let outcome =
            self.network
                .learn(&pending.state, &action_vec, &[q_new, 1.0 - q_new], p.gamma);
        if let RefLearnOutcome::Resonated(j) = outcome {
            self.network.reinforce(j);
        }
        self.network.end_step();

        if matches!(next, RefNext::Continue { .. }) && p.sarsa_mode == RefSarsaMode::OnPolicy {
            self.next_action = next_action;
        }

        RefStepInfo {
            action: pending.action,
            q: pending.q,
            next_value,
            td,
            q_new,
            clamped,
            next_action,
            penalized,
            outcome,
        }
    }

    /// Ends a trial: ε ← max(ε − Δε, ε_min), forget any kept a', and run threshold pruning if
    /// it is due (`prune_every_trials`).
    pub fn end_trial(&mut self) {
        let e = self.params.epsilon;
        self.epsilon = (self.epsilon - e.decay).max(e.min);
        self.next_action = None;
        self.pending = None;
        self.trials += 1;
        if let Some(k) = self.params.confidence.prune_every_trials
            && k > 0
            && self.trials.is_multiple_of(k)
        {
            self.network.prune();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::policy::tests::Script;
    use super::*;
    use rand_core::SeedableRng;
    use rand_pcg::Pcg32;

    fn state(sonar: [f64; 5], bearing: usize) -> Vec<f64> {
        let mut s: Vec<f64> = sonar.to_vec();
        s.extend(sonar.iter().map(|v| 1.0 - v));
        let mut b = vec![0.0; 8];
        b[bearing] = 1.0;
        s.extend(b);
        s
    }

    #[test]
    fn worked_example_of_6_4() {
        // Q = 0.5, r = 0.2, γ = 0.1, M = 0.6: TD = −0.24, threshold 0.38, bounded 0.44.
        for rule in [RefTdRule::Q, RefTdRule::S] {
            let (td, q, c) = td_update(rule, 0.5, 0.2, 0.1, 0.6, 0.5);
            assert!((td + 0.24).abs() < 1e-12);
            assert!((q - 0.38).abs() < 1e-12);
            assert!(!c);
        }
        for rule in [RefTdRule::BQ, RefTdRule::BS] {
            let (_, q, c) = td_update(rule, 0.5, 0.2, 0.1, 0.6, 0.5);
            assert!((q - 0.44).abs() < 1e-12);
            assert!(!c);
        }
    }

    #[test]
    fn worked_example_through_the_agent() {
        // An empty network predicts Q_0 = 0.5; a terminal value of 0.6 plays the role of M.
        for (rule, expected) in [(RefTdRule::Q, 0.38), (RefTdRule::BQ, 0.44)] {
            let params = RefParams {
                discount: 0.1,
                terminal_success_value: 0.6,
                ..RefParams::delayed().with_rule(rule)
            };
            let mut agent = RefTdAgent::new(params, 18, 5);
            let s = state([0.5, 0.5, 0.5, 0.5, 0.5], 0);
            let mut rng = Pcg32::seed_from_u64(1);
            let a = agent.act(&s, 0b11111, &mut rng);
            let info = agent.learn(0.2, RefNext::Success, &mut rng);
            assert_eq!(info.q, 0.5);
            assert_eq!(info.next_value, 0.6);
            assert!((info.q_new - expected).abs() < 1e-12);
            assert_eq!(info.outcome, RefLearnOutcome::Committed(0));
            let node = agent.network().node(0);
            assert_eq!(node.reward, vec![info.q_new, 1.0 - info.q_new]);
            let (q, w) = agent.q_value(&s, a);
            assert_eq!((q, w), (info.q_new, Some(0)));
        }
    }

    #[test]
    fn bounded_rule_clamp_is_counted() {
        // α = 1, γ = 1, r = M = 1, Q = 0 gives 2 without the clamp (spec §6.4 counterexample).
        let (_, q, c) = td_update(RefTdRule::BQ, 0.0, 1.0, 1.0, 1.0, 1.0);
        assert_eq!((q, c), (1.0, true));
        let (_, q, c) = td_update(RefTdRule::Q, 0.0, 1.0, 1.0, 1.0, 1.0);
        assert_eq!((q, c), (1.0, false));
    }

    #[test]
    fn uncommitted_q_is_q0_and_readouts() {
        let agent = RefTdAgent::new(RefParams::delayed(), 18, 5);
        let s = state([1.0, 0.5, 0.25, 0.5, 1.0], 4);
        let qs = agent.q_values(&s, 0b10101);
        assert_eq!(qs, vec![(0, 0.5, None), (2, 0.5, None), (4, 0.5, None)]);
        // Reward template (min Q, 1 − max Q) = (0.2, 0.4) after Q values 0.2 and 0.6.
        let w = [0.2, 0.4];
        assert_eq!(q_readout(RefQReadout::FirstComponent, 0.5, Some(&w)), 0.2);
        assert!((q_readout(RefQReadout::Centroid, 0.5, Some(&w)) - 0.4).abs() < 1e-15);
        assert!((q_readout(RefQReadout::Ratio, 0.5, Some(&w)) - 0.2 / 0.6).abs() < 1e-15);
        // (1, 1) would read 0.5 under ratio and centroid too; the uncommitted node reads Q_0.
        assert_eq!(q_readout(RefQReadout::Ratio, 0.5, Some(&[1.0, 1.0])), 0.5);
        assert_eq!(
            q_readout(RefQReadout::Centroid, 0.5, Some(&[1.0, 1.0])),
            0.5
        );
        assert_eq!(q_readout(RefQReadout::Ratio, 0.7, None), 0.7);
    }

    #[test]
    fn epsilon_schedule() {
        let mut agent = RefTdAgent::new(RefParams::delayed(), 2, 2);
        assert_eq!(agent.epsilon(), 0.5);
        agent.end_trial();
        assert!((agent.epsilon() - 0.4995).abs() < 1e-12);
        for _ in 1..500 {
            agent.end_trial();
        }
        assert!((agent.epsilon() - 0.25).abs() < 1e-9);
        for _ in 500..989 {
            agent.end_trial();
        }
        // After 989 trials: 0.5 − 989 · 0.0005 = 0.0055, still above the floor.
        assert!((agent.epsilon() - 0.0055).abs() < 1e-9);
        for _ in 989..1000 {
            agent.end_trial();
        }
        assert_eq!(agent.epsilon(), 0.005);
        agent.end_trial();
        assert_eq!(agent.epsilon(), 0.005);
        assert_eq!(agent.trials(), 1001);
    }

    #[test]
    fn act_consumes_the_generator_as_specified() {
        // Empty network: every Q = 0.5, all tie.
        let mut agent = RefTdAgent::new(RefParams::delayed(), 2, 5);
        let s = [0.5, 0.5];
        // u = 0.75 ≥ ε = 0.5: greedy with a 3-way tie, below(3) of 2^31 = 1 → action 2.
        let mut r = Script::new(&[0xC000_0000, 0x8000_0000]);
        assert_eq!(agent.act(&s, 0b10101, &mut r), 2);
        assert_eq!(r.used, 2);
        // u = 0.25 < 0.5: explore, below(3) of 0 → first valid action 0.
        let mut r = Script::new(&[0x4000_0000, 0]);
        assert_eq!(agent.act(&s, 0b10101, &mut r), 0);
        assert_eq!(r.used, 2);
    }

    #[test]
    fn resonance_reinforces_and_steps_decay() {
        let mut agent = RefTdAgent::new(RefParams::delayed().with_rule(RefTdRule::Q), 2, 2);
        let s = [0.5, 0.5];
        let mut rng = Pcg32::seed_from_u64(3);
        let a = agent.act(&s, 0b01, &mut rng);
        assert_eq!(a, 0);
        // Failure: M = 0, Q = 0.5, r = 0: TD = −0.5, Q_new = 0.25.
        let info = agent.learn(0.0, RefNext::Failure, &mut rng);
        assert_eq!(info.q_new, 0.25);
        assert_eq!(info.outcome, RefLearnOutcome::Committed(0));
        assert!((agent.network().node(0).confidence - 0.5 * 0.9995).abs() < 1e-15);
        // Again: Q = 0.25, Q_new = 0.25 − 0.125 = 0.125; reward match 0.125 + 0.75 ≥ 0.5.
        agent.act(&s, 0b01, &mut rng);
        let info = agent.learn(0.0, RefNext::Failure, &mut rng);
        assert_eq!(info.q, 0.25);
        assert_eq!(info.q_new, 0.125);
        assert_eq!(info.outcome, RefLearnOutcome::Resonated(0));
        let c1 = 0.5 * 0.9995;
        let expected = (c1 + 0.5 * (1.0 - c1)) * 0.9995;
        assert!((agent.network().node(0).confidence - expected).abs() < 1e-15);
        assert_eq!(agent.network().step_clock(), 2);
    }

    #[test]
    fn q_learning_uses_max_over_valid_next_actions() {
        let params = RefParams::delayed().with_rule(RefTdRule::Q);
        let mut agent = RefTdAgent::new(params, 2, 2);
        let mut rng = Pcg32::seed_from_u64(5);
        let s1 = [1.0, 0.0];
        let s2 = [0.0, 1.0];
        // Teach Q(s2, 0) = 0.25 (failure from 0.5), leave Q(s2, 1) uncommitted-ish.
        agent.act(&s2, 0b01, &mut rng);
        agent.learn(0.0, RefNext::Failure, &mut rng);
        // Q(s2, 0): node 0 has T = 0.5·1/1.1 + 0.5·1/1.1 = 0.909 and reads 0.25.
        assert_eq!(agent.q_value(&s2, 0), (0.25, Some(0)));
        // Q(s2, 1): node 0 has T = 0.5·1/1.1 = 0.4545 < uncommitted 0.5·1/2.1 + 0.5·1/2.1 =
        // 0.4762, so Q(s2, 1) = Q_0 = 0.5.
        assert_eq!(agent.q_value(&s2, 1), (0.5, None));
        // From s1 (an unseen state), move to s2 where only action 0 is valid: M = 0.25.
        agent.act(&s1, 0b01, &mut rng);
        let info = agent.learn(
            0.0,
            RefNext::Continue {
                state: &s2,
                valid: 0b01,
            },
            &mut rng,
        );
        // Q(s1, 0): node 0 has T = 0.5·0/1.1 + 0.5·1/1.1 = 0.4545 > 0.4762? No: uncommitted
        // has 0.5·1/2.1 + 0.5·1/2.1 = 0.4762, so Q(s1, 0) = Q_0 = 0.5.
        assert_eq!(info.q, 0.5);
        assert_eq!(info.next_value, 0.25);
        // TD = 0 + 0.9·0.25 − 0.5 = −0.275; Q_new = 0.5 − 0.1375 = 0.3625.
        assert!((info.q_new - 0.3625).abs() < 1e-12);
        assert_eq!(info.next_action, None);
        // With the [R] option the max runs over all actions: M = max(0.25, 0.5) = 0.5.
        let params = RefParams {
            q_max_over_all_actions: true,
            ..params
        };
        let mut agent = RefTdAgent::new(params, 2, 2);
        agent.act(&s2, 0b01, &mut rng);
        agent.learn(0.0, RefNext::Failure, &mut rng);
        agent.act(&s1, 0b01, &mut rng);
        let info = agent.learn(
            0.0,
            RefNext::Continue {
                state: &s2,
                valid: 0b01,
            },
            &mut rng,
        );
        assert_eq!(info.next_value, 0.5);
    }

    #[test]
    fn on_policy_sarsa_executes_the_kept_action() {
        let params = RefParams {
            epsilon: super::super::params::RefEpsilonSchedule {
                initial: 1.0,
                decay: 0.0,
                min: 1.0,
            },
            ..RefParams::delayed().with_rule(RefTdRule::S)
        };
        let mut agent = RefTdAgent::new(params, 2, 3);
        let s1 = [1.0, 0.0];
        let s2 = [0.0, 1.0];
        // act: u = 0 < 1 explore, below(3) of 0 → action 0.
        let mut r = Script::new(&[0, 0, 0, 0xFFFF_FFFF]);
        assert_eq!(agent.act(&s1, 0b111, &mut r), 0);
        // learn: a' at s2 by the policy: u = 0, below(3) of 0xFFFF_FFFF → action 2.
        let info = agent.learn(
            0.0,
            RefNext::Continue {
                state: &s2,
                valid: 0b111,
            },
            &mut r,
        );
        assert_eq!(info.next_action, Some(2));
        assert_eq!(agent.pending_next_action(), Some(2));
        assert_eq!(r.used, 4);
        // The next act returns a' = 2 without any draw.
        let mut none = Script::new(&[]);
        assert_eq!(agent.act(&s2, 0b111, &mut none), 2);
        assert_eq!(none.used, 0);
        // If a' is invalid at the next act, the policy selects afresh.
        let mut r = Script::new(&[0, 0xFFFF_FFFF]);
        agent.learn(
            0.0,
            RefNext::Continue {
                state: &s1,
                valid: 0b111,
            },
            &mut r,
        );
        assert_eq!(agent.pending_next_action(), Some(2));
        let mut r2 = Script::new(&[0, 0]);
        assert_eq!(agent.act(&s1, 0b011, &mut r2), 0);
        assert_eq!(r2.used, 2);
        // Independent mode never keeps a'.
        let params = RefParams {
            sarsa_mode: RefSarsaMode::Independent,
            ..params
        };
        let mut agent = RefTdAgent::new(params, 2, 3);
        let mut r = Script::new(&[0, 0, 0, 0]);
        agent.act(&s1, 0b111, &mut r);
        let info = agent.learn(
            0.0,
            RefNext::Continue {
                state: &s2,
                valid: 0b111,
            },
            &mut r,
        );
        assert_eq!(info.next_action, Some(0));
        assert_eq!(agent.pending_next_action(), None);
    }

    #[test]
    fn truncation_bootstraps_without_keeping_a_prime() {
        let mut agent = RefTdAgent::new(RefParams::delayed().with_rule(RefTdRule::BS), 2, 2);
        let mut rng = Pcg32::seed_from_u64(9);
        agent.act(&[1.0, 0.0], 0b11, &mut rng);
        let info = agent.learn(
            0.0,
            RefNext::Truncated {
                state: &[0.0, 1.0],
                valid: 0b11,
            },
            &mut rng,
        );
        // Empty network before learning: Q = M = 0.5. TD = 0.9·0.5 − 0.5 = −0.05;
        // bounded: 0.5 − 0.5·0.05·0.5 = 0.4875.
        assert_eq!(info.next_value, 0.5);
        assert!((info.q_new - 0.4875).abs() < 1e-12);
        assert!(info.next_action.is_some());
        assert_eq!(agent.pending_next_action(), None);
    }

    #[test]
    fn shortcut_options() {
        let params = RefParams {
            immediate_reward_as_q: true,
            direct_access_terminal_q: true,
            ..RefParams::immediate()
        };
        let mut agent = RefTdAgent::new(params, 2, 2);
        let mut rng = Pcg32::seed_from_u64(2);
        agent.act(&[1.0, 0.0], 0b11, &mut rng);
        let info = agent.learn(
            0.3,
            RefNext::Continue {
                state: &[0.0, 1.0],
                valid: 0b11,
            },
            &mut rng,
        );
        assert_eq!(info.q_new, 0.3);
        agent.act(&[1.0, 0.0], 0b11, &mut rng);
        let info = agent.learn(0.3, RefNext::Success, &mut rng);
        assert_eq!(info.q_new, 1.0);
    }

    #[test]
    fn td_penalty_option() {
        let params = RefParams {
            td_penalize_threshold: Some(0.1),
            ..RefParams::delayed().with_rule(RefTdRule::Q)
        };
        let mut agent = RefTdAgent::new(params, 2, 1);
        let mut rng = Pcg32::seed_from_u64(2);
        let s = [1.0, 0.0];
        agent.act(&s, 0b1, &mut rng);
        let info = agent.learn(0.0, RefNext::Failure, &mut rng); // uncommitted winner
        assert_eq!(info.penalized, None);
        agent.act(&s, 0b1, &mut rng);
        // Q = 0.25, TD = −0.25, |TD| > 0.1: node 0 penalized, then it resonates and is
        // reinforced: ((0.5·0.9995)·0.8 + 0.5·(1 − 0.5·0.9995·0.8))·0.9995.
        let info = agent.learn(0.0, RefNext::Failure, &mut rng);
        assert_eq!(info.penalized, Some(0));
        assert_eq!(info.outcome, RefLearnOutcome::Resonated(0));
        let c = 0.5 * 0.9995 * 0.8;
        let expected = (c + 0.5 * (1.0 - c)) * 0.9995;
        assert!((agent.network().node(0).confidence - expected).abs() < 1e-15);
    }

    /// A corridor of 6 cells; start in the middle cells, target at cell 5 (success), mine at
    /// cell 0 (failure); actions 0 = left, 1 = right; 10 moves at most; delayed reward.
    fn corridor_run(seed: u64, rule: RefTdRule, trials: usize) -> (RefTdAgent, Vec<usize>) {
        let mut rng = Pcg32::seed_from_u64(seed);
        let params = RefParams::delayed().with_rule(rule);
        let mut agent = RefTdAgent::new(params, 12, 2);
        // Complement-coded one-hot position: (e_p, 1 − e_p).
        let code = |p: usize| -> Vec<f64> {
            let mut v = vec![0.0; 12];
            for i in 0..6 {
                v[i] = if i == p { 1.0 } else { 0.0 };
                v[6 + i] = 1.0 - v[i];
            }
            v
        };
        let mut actions = Vec::new();
        for _ in 0..trials {
            let mut p = 1 + super::super::policy::below(&mut rng, 4);
            for step in 1..=10 {
                let a = agent.act(&code(p), 0b11, &mut rng);
                actions.push(a);
                p = if a == 0 { p - 1 } else { p + 1 };
                let next_state = code(p);
                let (r, next) = match p {
                    5 => (1.0, RefNext::Success),
                    0 => (0.0, RefNext::Failure),
                    _ if step == 10 => (
                        0.0,
                        RefNext::Truncated {
                            state: &next_state,
                            valid: 0b11,
                        },
                    ),
                    _ => (
                        0.0,
                        RefNext::Continue {
                            state: &next_state,
                            valid: 0b11,
                        },
                    ),
                };
                let done = !matches!(next, RefNext::Continue { .. });
                agent.learn(r, next, &mut rng);
                if done {
                    break;
                }
            }
            agent.end_trial();
        }
        (agent, actions)
    }

    #[test]
    fn determinism_with_a_seed() {
        for rule in [RefTdRule::Q, RefTdRule::BQ, RefTdRule::S, RefTdRule::BS] {
            let (a1, acts1) = corridor_run(42, rule, 200);
            let (a2, acts2) = corridor_run(42, rule, 200);
            assert_eq!(acts1, acts2);
            assert_eq!(a1.network().nodes(), a2.network().nodes());
            let (_, acts3) = corridor_run(43, rule, 200);
            assert_ne!(acts1, acts3);
        }
    }

    #[test]
    fn pruning_runs_every_k_trials() {
        let mut params = RefParams::delayed();
        params.confidence.prune_every_trials = Some(2);
        params.confidence.prune_threshold = 0.6;
        let mut agent = RefTdAgent::new(params, 2, 1);
        let mut rng = Pcg32::seed_from_u64(4);
        agent.act(&[1.0, 0.0], 0b1, &mut rng);
        agent.learn(0.0, RefNext::Failure, &mut rng);
        // c = 0.5 · 0.9995 < 0.6, but pruning is due only after the second trial.
        agent.end_trial();
        assert_eq!(agent.network().len(), 1);
        agent.end_trial();
        assert_eq!(agent.network().len(), 0);
        assert_eq!(agent.network().prunes(), 1);
    }
}
