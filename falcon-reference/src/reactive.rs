//! R-FALCON, the reactive agent (§5), with node confidence (§8).
//!
//! - [`RefReactiveAgent::act`] presents (S, N = all ones, (1, 0)) with the R-FALCON contribution
//!   parameters (default (1, 0, 0): choice on the state channel only) and no vigilance. The
//!   winner's action template is read out and the valid action with the largest value is
//!   chosen; ties among valid maximal actions are broken uniformly at random (one
//!   `below(count)` draw, none for a single maximum) or by lowest index. If the winner is the
//!   uncommitted node, one `below(|V|)` draw picks a uniformly random valid action.
//! - [`RefReactiveAgent::learn`] compares r with the previous reward r_prev (set by
//!   [`RefReactiveAgent::begin_trial`], then updated to r after every step): if r > r_prev
//!   (and r ≠ 0) the pair is rewarded: learn (S, one-hot(a), (1, 0)) and reinforce the node the
//!   learning landed on; otherwise it is penalized: learn (S, 1 − one-hot(a), (r, 1 − r)) and
//!   penalize that node. Then the step ends (confidence decay).
//!
//! Choices where the paper is silent (docs/algorithm.md §9):
//! - since the action is chosen among the *valid* actions only, the fallback "the chosen action
//!   is invalid" of the authors' lab code cannot occur; when every valid action has template value 0 the tie rule
//!   picks uniformly among all valid actions, which is the same single `below(|V|)` draw as the
//!   fallback;
//! - "node J" of reinforce/penalize is the node that holds the pattern after the learning
//!   presentation (resonated, committed, evicted into or overwritten; none if dropped), as the authors' lab code
//!   applies it to the node selected by the learning search;
//! - with `rfalcon_learn_on_terminal_only`, a non-terminal step learns nothing but still
//!   updates r_prev and (with `RefDecayOn::Step`) ends the step.

use rand_core::Rng;

use crate::network::{RefLearnOutcome, RefNetwork};
use crate::params::{RefDecayOn, RefParams, RefTieBreak};
use crate::policy::{below, max_ties, valid_actions};

/// Diagnostics of one [`RefReactiveAgent::learn`] call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefReactiveStepInfo {
    /// The action that was judged.
    pub action: usize,
    /// `Some(true)` for a reward, `Some(false)` for a penalty, `None` when nothing was learned
    /// (terminal-only learning on a non-terminal step).
    pub rewarded: Option<bool>,
    /// The learning outcome, if a presentation was made.
    pub outcome: Option<RefLearnOutcome>,
    /// The node that was reinforced or penalized, if any.
    pub node: Option<usize>,
}

#[derive(Debug, Clone)]
struct Pending {
    state: Vec<f64>,
    action: usize,
}

/// The reference R-FALCON agent (§5).
#[derive(Debug, Clone)]
pub struct RefReactiveAgent {
    params: RefParams,
    network: RefNetwork,
    n_actions: usize,
    r_prev: f64,
    trials: u64,
    pending: Option<Pending>,
}

impl RefReactiveAgent {
    /// A fresh agent (one uncommitted node) for states of width `state_dim` and `n_actions`
    /// actions (at most 8). r_prev starts at 0.
    ///
    /// # Panics
    /// If `n_actions` is 0 or more than 8.
    pub fn new(params: RefParams, state_dim: usize, n_actions: usize) -> Self {
        assert!((1..=8).contains(&n_actions), "1..=8 actions are supported");
        Self {
            params,
            network: RefNetwork::new([state_dim, n_actions, 2], params),
            n_actions,
            r_prev: 0.0,
            trials: 0,
            pending: None,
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

    /// The network, mutably (for experiments).
    pub fn network_mut(&mut self) -> &mut RefNetwork {
        &mut self.network
    }

    /// The number of actions.
    pub fn n_actions(&self) -> usize {
        self.n_actions
    }

    /// The previous reward r_prev that the next step is judged against.
    pub fn previous_reward(&self) -> f64 {
        self.r_prev
    }

    /// Number of completed trials.
    pub fn trials(&self) -> u64 {
        self.trials
    }

    /// Starts a trial: r_prev ← `initial_reward` (the utility of the start position with
    /// immediate reward, 0 with delayed reward).
    pub fn begin_trial(&mut self, initial_reward: f64) {
        self.r_prev = initial_reward;
        self.pending = None;
    }

    /// The prediction at `state`: the winner (`None` = uncommitted) and its action template
    /// (all ones for the uncommitted node).
    pub fn predict(&self, state: &[f64]) -> (Option<usize>, Vec<f64>) {
        let ones = vec![1.0; self.n_actions];
        let (winner, _) =
            self.network
                .predict(state, &ones, &[1.0, 0.0], self.params.rfalcon_gamma);
        let template = self.network.weights(winner)[1].to_vec();
        (winner, template)
    }

    /// Chooses the action at `state` (§5, Eq.(5) and the fallback) and remembers S, a.
    ///
    /// # Panics
    /// If no action is valid, or `state` does not fit the network.
    pub fn act<R: Rng + ?Sized>(&mut self, state: &[f64], valid: u8, rng: &mut R) -> usize {
        let actions = valid_actions(valid, self.n_actions);
        assert!(!actions.is_empty(), "act needs at least one valid action");
        let (winner, template) = self.predict(state);
        let action = match winner {
            None => actions[below(rng, actions.len())],
            Some(_) => {
                let candidates: Vec<(usize, f64)> =
                    actions.iter().map(|&a| (a, template[a])).collect();
                let best = max_ties(&candidates);
                if best.len() == 1 || self.params.rfalcon_tie_break == RefTieBreak::LowestIndex {
                    best[0]
                } else {
                    best[below(rng, best.len())]
                }
            }
        };
        self.pending = Some(Pending {
            state: state.to_vec(),
            action,
        });
        action
    }

    /// Replaces the action chosen by the last [`act`](Self::act) with `action`. For lockstep
    /// comparisons that keep a reference running on another implementation's action after a
    /// disagreement; draws nothing.
    ///
    /// # Panics
    /// If there was no `act` since the last `learn`, or `action` is not below `n_actions`.
    pub fn override_action(&mut self, action: usize) {
        assert!(action < self.n_actions, "action {action} out of range");
        self.pending
            .as_mut()
            .expect("override_action needs a preceding act")
            .action = action;
    }

    /// Learns from the reward `reward` ∈ [0, 1] of the last move (§5, "Learning after each
    /// move"), sets r_prev ← r, and ends the step.
    ///
    /// `terminal` is `true` when the move reached the target or hit a mine; it matters only with
    /// `rfalcon_learn_on_terminal_only`.
    ///
    /// # Panics
    /// If there was no `act` since the last `learn`, or `reward` is outside [0, 1].
    pub fn learn(&mut self, reward: f64, terminal: bool) -> RefReactiveStepInfo {
        assert!(
            reward.is_finite() && (0.0..=1.0).contains(&reward),
            "reward {reward} is not in [0, 1]"
        );
        let pending = self.pending.take().expect("learn needs a preceding act");
        let learns = terminal || !self.params.rfalcon_learn_on_terminal_only;
        let mut info = RefReactiveStepInfo {
            action: pending.action,
            rewarded: None,
            outcome: None,
            node: None,
        };
        if learns {
            let rewarded = reward > self.r_prev && reward != 0.0;
            let g = self.params.rfalcon_gamma;
            let outcome = if rewarded {
                let mut a = vec![0.0; self.n_actions];
                a[pending.action] = 1.0;
                self.network.learn(&pending.state, &a, &[1.0, 0.0], g)
            } else {
                let mut a = vec![1.0; self.n_actions];
                a[pending.action] = 0.0;
                self.network
                    .learn(&pending.state, &a, &[reward, 1.0 - reward], g)
            };
            let node = outcome.node();
            if let Some(j) = node {
                if rewarded {
                    self.network.reinforce(j);
                } else {
                    self.network.penalize(j);
                }
            }
            info.rewarded = Some(rewarded);
            info.outcome = Some(outcome);
            info.node = node;
        }
        self.r_prev = reward;
        if learns || self.params.confidence.decay_on == RefDecayOn::Step {
            self.network.end_step();
        }
        info
    }

    /// Ends a trial: counts it and runs threshold pruning if it is due (`prune_every_trials`).
    pub fn end_trial(&mut self) {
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
    use super::*;
    use crate::policy::tests::Script;

    fn state(sonar: [f64; 5], bearing: usize) -> Vec<f64> {
        let mut s: Vec<f64> = sonar.to_vec();
        s.extend(sonar.iter().map(|v| 1.0 - v));
        let mut b = vec![0.0; 8];
        b[bearing] = 1.0;
        s.extend(b);
        s
    }

    #[test]
    fn fallback_when_uncommitted() {
        let mut agent = RefReactiveAgent::new(RefParams::immediate(), 18, 5);
        let s = state([0.5, 1.0, 0.25, 1.0, 0.5], 2);
        // Valid 1, 2, 4: below(3) of 0xFFFF_FFFF = 2 → action 4.
        let mut r = Script::new(&[0xFFFF_FFFF]);
        assert_eq!(agent.act(&s, 0b10110, &mut r), 4);
        assert_eq!(r.used, 1);
    }

    #[test]
    fn reward_and_penalty_learning() {
        let mut agent = RefReactiveAgent::new(RefParams::immediate(), 18, 5);
        let s = state([0.5, 1.0, 0.25, 1.0, 0.5], 2);
        agent.begin_trial(0.2);
        let mut r = Script::new(&[0x8000_0000]); // below(5) → 2
        assert_eq!(agent.act(&s, 0b11111, &mut r), 2);
        // 0.5 > 0.2: reward. Node 0 = (S, e_2, (1, 0)), confidence (0.5 + 0.5·0.5)·0.9995.
        let info = agent.learn(0.5, false);
        assert_eq!(info.rewarded, Some(true));
        assert_eq!(info.outcome, Some(RefLearnOutcome::Committed(0)));
        let n = agent.network().node(0);
        assert_eq!(n.action, vec![0.0, 0.0, 1.0, 0.0, 0.0]);
        assert_eq!(n.reward, vec![1.0, 0.0]);
        assert!((n.confidence - 0.75 * 0.9995).abs() < 1e-15);
        assert_eq!(agent.previous_reward(), 0.5);

        // Same state: node 0 wins (state-only choice 6/6.1 > 6/18.1), template e_2 → action 2
        // with no draw.
        let mut none = Script::new(&[]);
        assert_eq!(agent.act(&s, 0b11111, &mut none), 2);
        // 0.5 ≤ 0.5: penalty with (S, 1 − e_2, (0.5, 0.5)). Node 0 fails on the action channel
        // (match 0 < 0.2) with state match 1: ρ1 → 1, a new node 1 is committed and penalized.
        let info = agent.learn(0.5, false);
        assert_eq!(info.rewarded, Some(false));
        assert_eq!(info.outcome, Some(RefLearnOutcome::Committed(1)));
        let n = agent.network().node(1);
        assert_eq!(n.action, vec![1.0, 1.0, 0.0, 1.0, 1.0]);
        assert_eq!(n.reward, vec![0.5, 0.5]);
        assert!((n.confidence - 0.4 * 0.9995).abs() < 1e-15);
    }

    #[test]
    fn penalty_template_ties_are_random_among_valid_actions() {
        let mut agent = RefReactiveAgent::new(RefParams::delayed(), 18, 5);
        let s = state([1.0, 1.0, 1.0, 1.0, 1.0], 0);
        agent.begin_trial(0.0);
        let mut r = Script::new(&[0]); // below(5) → 0
        assert_eq!(agent.act(&s, 0b11111, &mut r), 0);
        // Mine: r = 0 → penalty, node 0 = (S, (0, 1, 1, 1, 1), (0, 1)).
        agent.learn(0.0, true);
        assert_eq!(
            agent.network().node(0).action,
            vec![0.0, 1.0, 1.0, 1.0, 1.0]
        );
        // Valid 0, 1, 3: maximal valid actions 1, 3 → below(2) of 2^31 = 1 → action 3.
        let mut r = Script::new(&[0x8000_0000]);
        assert_eq!(agent.act(&s, 0b01011, &mut r), 3);
        assert_eq!(r.used, 1);
        // Lowest-index tie-breaking takes action 1 without a draw.
        let mut params = RefParams::delayed();
        params.rfalcon_tie_break = RefTieBreak::LowestIndex;
        let mut agent2 = RefReactiveAgent::new(params, 18, 5);
        agent2.begin_trial(0.0);
        agent2.act(&s, 0b11111, &mut Script::new(&[0]));
        agent2.learn(0.0, true);
        let mut none = Script::new(&[]);
        assert_eq!(agent2.act(&s, 0b01011, &mut none), 1);
        // Only the penalized action valid: all valid values 0, one valid action, no draw.
        assert_eq!(agent.act(&s, 0b00001, &mut none), 0);
    }

    #[test]
    fn delayed_setting_learns_every_step_by_default() {
        let s = state([0.5, 0.5, 0.5, 0.5, 0.5], 1);
        let mut agent = RefReactiveAgent::new(RefParams::delayed(), 18, 5);
        agent.begin_trial(0.0);
        agent.act(&s, 0b11111, &mut Script::new(&[0]));
        let info = agent.learn(0.0, false);
        assert_eq!(info.rewarded, Some(false));
        assert_eq!(agent.network().len(), 1);

        let mut params = RefParams::delayed();
        params.rfalcon_learn_on_terminal_only = true;
        let mut agent = RefReactiveAgent::new(params, 18, 5);
        agent.begin_trial(0.0);
        agent.act(&s, 0b11111, &mut Script::new(&[0]));
        let info = agent.learn(0.0, false);
        assert_eq!((info.rewarded, info.outcome), (None, None));
        assert_eq!(agent.network().len(), 0);
        assert_eq!(agent.network().step_clock(), 1);
        agent.act(&s, 0b11111, &mut Script::new(&[0]));
        let info = agent.learn(1.0, true);
        assert_eq!(info.rewarded, Some(true));
        assert_eq!(agent.network().len(), 1);
    }
}
