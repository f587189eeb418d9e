//! TD-FALCON (§6): Q-value prediction, action selection, the four TD rules and value
//! learning, with the usage signal of §8 (product policy item 2).
//!
//! One training step (§6.6) is `act` then `learn`:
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
//! Choices where the paper is silent (docs/algorithm.md §9):
//! - an empty valid set at s' gives M = 0 (the floor of 0 in the authors' lab code's max) and no a';
//! - on a truncated step (timeout) under on-policy SARSA, a' is still drawn for the target
//!   (consuming the generator) but is not kept, because the trial is over;
//! - the `Ratio` readout of a reward template (0, 0) is 0.5;
//! - the optional TD penalty hits the cached prediction winner before the learning
//!   presentation (so an eviction during learning cannot redirect it);
//! - a learning outcome other than `Resonated` (commit, eviction, overwrite, drop) triggers no
//!   reinforcement.

use rand_core::Rng;

use crate::network::{RefLearnOutcome, RefNetwork};
use crate::params::{RefParams, RefPolicy, RefQReadout, RefSarsaMode, RefTdRule};
use crate::policy::{epsilon_greedy, pick_max, softmax, valid_actions};

/// What followed the action: the next state, or the end of the trial (§7.5).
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

/// The Q readout of a node (§6.2): `q0` for the uncommitted node, otherwise per `readout`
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

/// The TD value update of §6.4 for `rule`: TD = r + γ M − Q, then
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

/// The reference TD-FALCON agent (§6).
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

    /// Q(s, a) and the prediction winner (`None` = uncommitted) for one action (§6.2).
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

    /// Chooses the action to execute at `state` (§6.6 step 2) and remembers S, a, Q(s, a).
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

    /// Learns from the outcome of the last `act` (§6.6 steps 4-5), then ends the step.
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

        // Value learning (§6.5).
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
mod tests;
