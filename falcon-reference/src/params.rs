//! Parameters of the reference implementation (§2, with the options of §3-§6, §8 and §9).
//!
//! Everything is `f64` and every option of docs/algorithm.md has a field here. The two presets
//! [`RefParams::delayed`] and [`RefParams::immediate`] differ only in the TD discount factor
//! (0.9 and 0.5, §2 "γ (TD)" and §9).

/// What the network does when the learning search settles on the uncommitted node while the
/// number of committed nodes already equals the capacity (§8, product policy item 3 and 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefOnCapacity {
    /// Replace, in place, the committed node with the lowest confidence (ties: least recently
    /// used, then lowest index), never a node used in the current step (§8 item 3).
    EvictLowestConfidence,
    /// Drop the pattern: nothing is learned (the reference-code behaviour the authors' lab code).
    RefuseToLearn,
    /// \[X\] The product's default since the capacity work: give up redundant knowledge. Two
    /// nodes, or a node and the input, are compatible when their action templates and their
    /// reward templates overlap (|a ∧ b|) by at least the baseline vigilance ρ̄2 and ρ̄3; their
    /// closeness is the state overlap |a1 ∧ b1|. Of the closest compatible (node, input) pair
    /// whose node value w3\[0\] is at least the input's x3\[0\], and the closest compatible pair of
    /// nodes: if the former is at least as close, the input is learned into that node (Eq. 4)
    /// ([`RefLearnOutcome::Merged`](crate::RefLearnOutcome::Merged)); otherwise the less
    /// confident node of the pair (then less recently used, then lower index; never one used
    /// in the current step) is replaced by the input. Ties: lowest index, then lowest second
    /// index. With no compatible pair: as `EvictLowestConfidence`.
    EvictRedundant,
}

/// When node confidences decay (§8, product policy item 1: "per step (or per learning
/// presentation; make it configurable)").
///
/// The decay itself always happens in [`RefNetwork::end_step`](crate::RefNetwork::end_step);
/// this option decides when the agents call it. The TD agent learns on every step, so both
/// settings are identical there; they differ only for R-FALCON with
/// [`RefParams::rfalcon_learn_on_terminal_only`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefDecayOn {
    /// Decay after every environment step (default).
    Step,
    /// Decay only after steps that made a learning presentation.
    Learn,
}

/// Node confidence parameters (§8, "Published mechanism").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefConfidenceParams {
    /// Confidence of a freshly committed node, c_0 = 0.5.
    pub initial: f64,
    /// Reinforcement rate η = 0.5: `c ← c + η(1 − c)`.
    pub reinforce: f64,
    /// Penalty (erosion) rate ζ = 0.2: `c ← c − ζ c`.
    pub penalize: f64,
    /// Decay rate δ = 0.0005 per step: `c ← c (1 − δ)` for every committed node.
    pub decay: f64,
    /// When the decay is applied (default [`RefDecayOn::Step`]).
    pub decay_on: RefDecayOn,
    /// Pruning threshold τ = 0.01: pruning removes the nodes with `c < τ`.
    pub prune_threshold: f64,
    /// Run threshold pruning every this many trials (in `end_trial`); `None` (default) = off.
    pub prune_every_trials: Option<u64>,
}

impl Default for RefConfidenceParams {
    fn default() -> Self {
        Self {
            initial: 0.5,
            reinforce: 0.5,
            penalize: 0.2,
            decay: 0.0005,
            decay_on: RefDecayOn::Step,
            prune_threshold: 0.01,
            prune_every_trials: None,
        }
    }
}

/// The TD rule of TD-FALCON (§6.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefTdRule {
    /// Q-FALCON: threshold Q-learning, `clip(Q + α TD)`, Eqs.(9)-(11).
    Q,
    /// BQ-FALCON: bounded Q-learning, `Q + α TD (1 − Q)`, Eqs.(12)-(13).
    BQ,
    /// S-FALCON: threshold SARSA, Eq.(17), clipped like Q-FALCON.
    S,
    /// BS-FALCON: bounded SARSA, Eq.(18).
    BS,
}

impl RefTdRule {
    /// `true` for the SARSA rules (`S`, `BS`), whose next-state value is `Q(s', a')`.
    pub fn is_sarsa(self) -> bool {
        matches!(self, RefTdRule::S | RefTdRule::BS)
    }

    /// `true` for the bounded rules (`BQ`, `BS`).
    pub fn is_bounded(self) -> bool {
        matches!(self, RefTdRule::BQ | RefTdRule::BS)
    }
}

/// How a Q value is read from a committed winner's reward template `w = (w1, w2)`
/// (§6.2 and §9). An uncommitted winner always reads as `Q_0`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefQReadout {
    /// `Q = w1` (default, the authors' lab code).
    FirstComponent,
    /// `Q = w1 / (w1 + w2)`; when `w1 + w2 = 0` the reference returns 0.5 (see module docs of
    /// `td`).
    Ratio,
    /// `Q = (w1 + 1 − w2) / 2`, the centre of the reward box (\[A\]).
    Centroid,
}

/// The behaviour policy of TD-FALCON (§6.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RefPolicy {
    /// ε-greedy with the schedule of [`RefParams::epsilon`] (default).
    EpsilonGreedy,
    /// Softmax, Eq.(8), with temperature `tau > 0` (max-shifted).
    Softmax {
        /// The temperature τ (> 0).
        tau: f64,
    },
}

/// The ε schedule (§2): start, linear decay per trial, floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefEpsilonSchedule {
    /// ε_0 = 0.5.
    pub initial: f64,
    /// Δε = 0.0005, subtracted after each trial.
    pub decay: f64,
    /// ε_min = 0.005.
    pub min: f64,
}

impl Default for RefEpsilonSchedule {
    fn default() -> Self {
        Self {
            initial: 0.5,
            decay: 0.0005,
            min: 0.005,
        }
    }
}

/// Where the SARSA next action a' comes from (§6.4 "Terms inside TD", §9).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefSarsaMode {
    /// a' is drawn by the behaviour policy at s', kept, and executed at the next step if it is
    /// valid there (true on-policy SARSA, default \[X\]).
    OnPolicy,
    /// a' is drawn for the target only; the next step selects afresh (the authors' lab code).
    Independent,
}

/// How R-FALCON breaks ties between valid actions with the same maximal template value
/// (§5, "Action choice").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RefTieBreak {
    /// Uniformly at random among the valid maximal actions (product default \[X\]).
    Random,
    /// The lowest index (the authors' lab code).
    LowestIndex,
}

/// All parameters of the reference FALCON, R-FALCON and TD-FALCON.
///
/// Channel arrays are indexed `[state, action, reward]` (k = 1, 2, 3 in docs/algorithm.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RefParams {
    /// Choice parameters α^{ck} = (0.1, 0.1, 0.1), Eq.(1). Must be > 0.
    pub alpha: [f64; 3],
    /// Learning rates β^{ck} = (1, 1, 1), Eq.(4). The uncommitted node always learns with 1.
    pub beta: [f64; 3],
    /// TD-FALCON contribution parameters γ^{ck} = (0.5, 0.5, 0), Eq.(1).
    pub gamma: [f64; 3],
    /// Baseline vigilance ρ̄^{ck} = (0.2, 0.2, 0.5) used in learning, Eq.(3).
    pub vigilance: [f64; 3],
    /// Prediction vigilance ρ_perf = (0, 0, 0) (`perform_vigilance`, §3 item 4). When a
    /// component is > 0, prediction also checks the match of the winner on all three channels and
    /// resets failing winners (no match tracking).
    pub prediction_vigilance: [f64; 3],
    /// Match-tracking increment ψ = 0.001 (§4 item 4, §9).
    pub psi: f64,
    /// Overwrite a committed node whose state template matches perfectly (m^{c1} = 1) but which
    /// fails on another channel, instead of continuing the search (§4 item 5, the authors' lab code).
    /// Default `false`.
    pub overwrite_on_perfect_state_match: bool,
    /// Overwrite a committed node whose state and action templates match perfectly when only
    /// the reward channel fails (the core's option of the same name). Default `false`.
    pub overwrite_on_perfect_state_action_match: bool,
    /// Maximum number of committed nodes (default 9999, §2).
    pub capacity: usize,
    /// Capacity rule (default [`RefOnCapacity::EvictRedundant`], the product's; §8).
    pub on_capacity: RefOnCapacity,
    /// Node confidence parameters (§8).
    pub confidence: RefConfidenceParams,
    /// TD rule (default [`RefTdRule::BQ`]).
    pub td_rule: RefTdRule,
    /// TD learning rate α = 0.5.
    pub td_alpha: f64,
    /// TD discount factor γ: 0.9 in the delayed preset, 0.5 in the immediate preset.
    pub discount: f64,
    /// Q value read from an uncommitted winner, Q_0 = 0.5.
    pub q0: f64,
    /// Q readout (default [`RefQReadout::FirstComponent`]).
    pub readout: RefQReadout,
    /// Next-state value M after reaching the target (success): 1 the authors' lab code (§6.4, §9).
    pub terminal_success_value: f64,
    /// Next-state value M after hitting a mine (failure): 0.
    pub terminal_failure_value: f64,
    /// Behaviour policy (default ε-greedy).
    pub policy: RefPolicy,
    /// ε schedule.
    pub epsilon: RefEpsilonSchedule,
    /// SARSA a' mode (default [`RefSarsaMode::OnPolicy`]).
    pub sarsa_mode: RefSarsaMode,
    /// Q-learning: take `max Q(s', a')` over all actions instead of the valid ones
    /// (the authors' lab code, §6.4 / §9). Default `false`. (Q values are in [0, 1], so the authors' lab code's floor of 0 is
    /// implied.)
    pub q_max_over_all_actions: bool,
    /// the lab code's later shortcut `immediate_reward_as_q`: `Q_new = r`, no TD (§6.4, §9).
    /// Default `false`.
    pub immediate_reward_as_q: bool,
    /// the lab code's later shortcut `direct_access`: `Q_new = 1` at the target and `0` at a mine
    /// (§6.4). Applied after `immediate_reward_as_q`, so it wins on
    /// terminal steps. Default `false`.
    pub direct_access_terminal_q: bool,
    /// Optional TD-FALCON penalty (§8 product policy item 2): when `|TD| > threshold`, the
    /// committed node that won the prediction for the executed action is penalized (before the
    /// learning presentation). Default `None` (off).
    pub td_penalize_threshold: Option<f64>,
    /// R-FALCON contribution parameters, default (1, 0, 0): state channel only (§5, §9).
    pub rfalcon_gamma: [f64; 3],
    /// R-FALCON learns only on terminal steps (the paper's reading, §5 / §9). Default `false`.
    pub rfalcon_learn_on_terminal_only: bool,
    /// R-FALCON tie-breaking between maximal valid actions (default random, §5).
    pub rfalcon_tie_break: RefTieBreak,
}

impl RefParams {
    /// Delayed-reward preset: every default of §2 with discount 0.9.
    pub fn delayed() -> Self {
        Self {
            alpha: [0.1, 0.1, 0.1],
            beta: [1.0, 1.0, 1.0],
            gamma: [0.5, 0.5, 0.0],
            vigilance: [0.2, 0.2, 0.5],
            prediction_vigilance: [0.0, 0.0, 0.0],
            psi: 0.001,
            overwrite_on_perfect_state_match: false,
            overwrite_on_perfect_state_action_match: false,
            capacity: 9999,
            on_capacity: RefOnCapacity::EvictRedundant,
            confidence: RefConfidenceParams::default(),
            td_rule: RefTdRule::BQ,
            td_alpha: 0.5,
            discount: 0.9,
            q0: 0.5,
            readout: RefQReadout::FirstComponent,
            terminal_success_value: 1.0,
            terminal_failure_value: 0.0,
            policy: RefPolicy::EpsilonGreedy,
            epsilon: RefEpsilonSchedule::default(),
            sarsa_mode: RefSarsaMode::OnPolicy,
            q_max_over_all_actions: false,
            immediate_reward_as_q: false,
            direct_access_terminal_q: false,
            td_penalize_threshold: None,
            rfalcon_gamma: [1.0, 0.0, 0.0],
            rfalcon_learn_on_terminal_only: false,
            rfalcon_tie_break: RefTieBreak::Random,
        }
    }

    /// Immediate-reward preset: as [`RefParams::delayed`] but with discount 0.5 (§2, §9).
    pub fn immediate() -> Self {
        Self {
            discount: 0.5,
            ..Self::delayed()
        }
    }

    /// The same parameters with another TD rule (convenience for building variants).
    pub fn with_rule(self, td_rule: RefTdRule) -> Self {
        Self { td_rule, ..self }
    }
}

impl Default for RefParams {
    /// The delayed-reward preset.
    fn default() -> Self {
        Self::delayed()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_follow_table_ii() {
        let d = RefParams::delayed();
        assert_eq!(d.alpha, [0.1; 3]);
        assert_eq!(d.beta, [1.0; 3]);
        assert_eq!(d.gamma, [0.5, 0.5, 0.0]);
        assert_eq!(d.vigilance, [0.2, 0.2, 0.5]);
        assert_eq!(d.prediction_vigilance, [0.0; 3]);
        assert_eq!(d.psi, 0.001);
        assert_eq!(d.td_alpha, 0.5);
        assert_eq!(d.discount, 0.9);
        assert_eq!(d.q0, 0.5);
        assert_eq!(d.capacity, 9999);
        assert_eq!(d.epsilon.initial, 0.5);
        assert_eq!(d.epsilon.decay, 0.0005);
        assert_eq!(d.epsilon.min, 0.005);
        assert_eq!(d.confidence.initial, 0.5);
        assert_eq!(d.confidence.reinforce, 0.5);
        assert_eq!(d.confidence.penalize, 0.2);
        assert_eq!(d.confidence.decay, 0.0005);
        assert_eq!(d.confidence.prune_threshold, 0.01);
        assert_eq!(d.confidence.prune_every_trials, None);
        assert_eq!(d.rfalcon_gamma, [1.0, 0.0, 0.0]);
        assert!(!d.overwrite_on_perfect_state_match);
        assert!(!d.rfalcon_learn_on_terminal_only);
        let i = RefParams::immediate();
        assert_eq!(i.discount, 0.5);
        assert_eq!(RefParams { discount: 0.9, ..i }, d);
        assert_eq!(RefParams::default(), d);
    }
}
