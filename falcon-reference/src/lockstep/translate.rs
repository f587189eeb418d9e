//! The core's configuration as the reference's, and the core's nodes as reference nodes: how
//! the two implementations are given the same numbers.
//!
//! Every `f32` value widens exactly to `f64`, so the reference computes with the very values the
//! core holds, and every difference between the two is the core's rounding.

use falcon_core::{
    CapacityPolicy, Category, Exploration, InputPolicy, Params, QReadout, SarsaMode, Scalar, TdRule,
};

use crate::network::RefNode;
use crate::params::{
    RefConfidenceParams, RefDecayOn, RefEpsilonSchedule, RefOnCapacity, RefParams, RefPolicy,
    RefQReadout, RefSarsaMode, RefTdRule, RefTieBreak,
};

/// A parameter the reference cannot mirror.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unsupported(pub &'static str);

impl std::fmt::Display for Unsupported {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "the reference cannot mirror {}", self.0)
    }
}

impl std::error::Error for Unsupported {}

/// The reference's parameters for the core's `params` and `capacity`, field by field (`f32`
/// values widened exactly to `f64`, so both sides use the same numbers). Options the core does
/// not have take the reference's defaults (decay per step, no pruning, Q-learning max over the
/// valid actions, no direct-access shortcut, no TD penalty).
///
/// Fails for greedy exploration, which the reference does not offer (its ε-greedy with ε = 0
/// would draw one more number than the core's greedy policy), and for clamped inputs.
pub fn reference_params(params: &Params, capacity: usize) -> Result<RefParams, Unsupported> {
    let w3 = |v: [f32; 3]| v.map(f64::from);
    let c = &params.confidence;
    let td = &params.td;
    let (policy, epsilon) = match params.exploration {
        Exploration::EpsilonGreedy { start, decay, min } => (
            RefPolicy::EpsilonGreedy,
            RefEpsilonSchedule {
                initial: f64::from(start),
                decay: f64::from(decay),
                min: f64::from(min),
            },
        ),
        Exploration::Softmax { temperature } => (
            RefPolicy::Softmax {
                tau: f64::from(temperature),
            },
            RefEpsilonSchedule {
                initial: 0.0,
                decay: 0.0,
                min: 0.0,
            },
        ),
        Exploration::Greedy => return Err(Unsupported("greedy exploration")),
        _ => return Err(Unsupported("an exploration it does not know")),
    };
    if params.input_policy == InputPolicy::Clamp {
        return Err(Unsupported("clamped inputs"));
    }
    Ok(RefParams {
        alpha: w3(params.choice),
        beta: w3(params.learning_rate),
        gamma: w3(params.contribution),
        vigilance: w3(params.vigilance),
        prediction_vigilance: w3(params.prediction_vigilance),
        psi: f64::from(params.match_tracking),
        overwrite_on_perfect_state_match: params.overwrite_on_perfect_state_match,
        overwrite_on_perfect_state_action_match: params.overwrite_on_perfect_state_action_match,
        capacity,
        on_capacity: match params.on_capacity {
            CapacityPolicy::EvictLowestConfidence => RefOnCapacity::EvictLowestConfidence,
            CapacityPolicy::RefuseToLearn => RefOnCapacity::RefuseToLearn,
            CapacityPolicy::EvictRedundant => RefOnCapacity::EvictRedundant,
            _ => return Err(Unsupported("a capacity policy it does not know")),
        },
        confidence: RefConfidenceParams {
            initial: f64::from(c.initial),
            reinforce: f64::from(c.reinforce),
            penalize: f64::from(c.penalize),
            decay: f64::from(c.decay),
            decay_on: RefDecayOn::Step,
            prune_threshold: f64::from(c.prune_threshold),
            prune_every_trials: None,
        },
        td_rule: match td.rule {
            TdRule::QLearning => RefTdRule::Q,
            TdRule::BoundedQLearning => RefTdRule::BQ,
            TdRule::Sarsa => RefTdRule::S,
            TdRule::BoundedSarsa => RefTdRule::BS,
            _ => return Err(Unsupported("a TD rule it does not know")),
        },
        td_alpha: f64::from(td.learning_rate),
        discount: f64::from(td.discount),
        q0: f64::from(td.initial_q),
        readout: match td.readout {
            QReadout::FirstComponent => RefQReadout::FirstComponent,
            QReadout::Ratio => RefQReadout::Ratio,
            QReadout::Centroid => RefQReadout::Centroid,
            _ => return Err(Unsupported("a Q readout it does not know")),
        },
        terminal_success_value: f64::from(td.success_value),
        terminal_failure_value: f64::from(td.failure_value),
        policy,
        epsilon,
        sarsa_mode: match td.sarsa {
            SarsaMode::OnPolicy => RefSarsaMode::OnPolicy,
            SarsaMode::Independent => RefSarsaMode::Independent,
            _ => return Err(Unsupported("a SARSA mode it does not know")),
        },
        q_max_over_all_actions: false,
        immediate_reward_as_q: td.immediate_reward_as_q,
        direct_access_terminal_q: false,
        td_penalize_threshold: None,
        rfalcon_gamma: w3(params.reactive.contribution),
        rfalcon_learn_on_terminal_only: params.reactive.learn_on_terminal_only,
        rfalcon_tie_break: if params.reactive.random_ties {
            RefTieBreak::Random
        } else {
            RefTieBreak::LowestIndex
        },
    })
}

/// The core's nodes as reference nodes, widened exactly to `f64` (both scalars of the core are
/// exact in `f64`): how the reference adopts the core's network.
pub fn widen_nodes<T: Scalar, const S: usize, const A: usize>(
    core: &[Category<T, S, A>],
) -> Vec<RefNode> {
    let widen = |v: &[T]| v.iter().map(|&x| f64::from(x.to_f32())).collect();
    core.iter()
        .map(|n| RefNode {
            state: widen(n.state_template()),
            action: widen(n.action_template()),
            reward: widen(n.reward_template()),
            confidence: f64::from(n.confidence().to_f32()),
            last_used: u64::from(n.last_used()),
        })
        .collect()
}

/// The largest differences between index-aligned nodes of the core and the reference.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NodeDiffs {
    /// Of the state and action templates.
    pub templates: f64,
    /// Of the reward templates.
    pub rewards: f64,
    /// Of the confidences.
    pub confidences: f64,
}

impl NodeDiffs {
    /// The differences of the nodes both sides have (index-aligned; extra nodes are not
    /// compared).
    pub fn of<T: Scalar, const S: usize, const A: usize>(
        core: &[Category<T, S, A>],
        reference: &[RefNode],
    ) -> Self {
        let d = |a: &[T], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(&x, &y)| (f64::from(x.to_f32()) - y).abs())
                .fold(0.0, f64::max)
        };
        let mut out = Self::default();
        for (n, r) in core.iter().zip(reference) {
            out.templates = out
                .templates
                .max(d(n.state_template(), &r.state))
                .max(d(n.action_template(), &r.action));
            out.rewards = out.rewards.max(d(n.reward_template(), &r.reward));
            out.confidences = out
                .confidences
                .max((f64::from(n.confidence().to_f32()) - r.confidence).abs());
        }
        out
    }

    /// The largest template difference of any channel.
    pub fn weights(&self) -> f64 {
        self.templates.max(self.rewards)
    }
}
