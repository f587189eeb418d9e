//! The wire types of the snapshot format: private mirrors of the public types, so that the
//! bytes do not move when a public type is reordered. The conversions destructure [`Params`]
//! and match its enums exhaustively, so a new parameter or variant does not compile until it
//! has an encoding (see the versioning rules in the module docs).

use serde::{Deserialize, Serialize};

use crate::field::InputPolicy;
use crate::params::{
    CapacityPolicy, ConfidenceParams, Exploration, Params, QReadout, ReactiveParams, SarsaMode,
    TdParams, TdRule,
};

#[derive(Serialize, Deserialize)]
pub(super) struct Shape {
    pub(super) kind: u8,
    pub(super) scalar: u8,
    pub(super) state: u32,
    pub(super) action: u32,
    pub(super) capacity: u32,
}

#[derive(Serialize, Deserialize)]
pub(super) struct Counters {
    pub(super) clock: u32,
    pub(super) evictions: u32,
    pub(super) drops: u32,
    pub(super) pruned: u32,
    pub(super) overwrites: u32,
    pub(super) nodes: u32,
}

#[derive(Clone, Copy, Serialize, Deserialize)]
pub(crate) struct TdTail {
    pub(super) epsilon: f32,
    pub(super) steps: u32,
    pub(super) trials: u32,
    pub(super) clamps: u32,
    pub(super) next_action: Option<u8>,
}

/// The two overwrite options in the byte that was once the `bool` of the first: 0 and 1 are
/// that `bool`'s encodings, so older snapshots read unchanged.
#[derive(Serialize, Deserialize)]
pub(super) enum OverwriteWire {
    Never,
    PerfectState,
    PerfectStateAndAction,
    Both,
}

#[derive(Serialize, Deserialize)]
pub(super) enum CapacityWire {
    EvictLowestConfidence,
    RefuseToLearn,
    EvictRedundant,
}

#[derive(Serialize, Deserialize)]
pub(super) enum InputPolicyWire {
    Reject,
    Clamp,
}

#[derive(Serialize, Deserialize)]
pub(super) enum RuleWire {
    QLearning,
    BoundedQLearning,
    Sarsa,
    BoundedSarsa,
}

#[derive(Serialize, Deserialize)]
pub(super) enum ReadoutWire {
    FirstComponent,
    Ratio,
    Centroid,
}

#[derive(Serialize, Deserialize)]
pub(super) enum SarsaWire {
    OnPolicy,
    Independent,
}

#[derive(Serialize, Deserialize)]
pub(super) enum ExplorationWire {
    EpsilonGreedy { start: f32, decay: f32, min: f32 },
    Greedy,
    Softmax { temperature: f32 },
}

#[derive(Serialize, Deserialize)]
pub(super) struct ParamsWire {
    pub(super) choice: [f32; 3],
    pub(super) learning_rate: [f32; 3],
    pub(super) contribution: [f32; 3],
    pub(super) vigilance: [f32; 3],
    pub(super) prediction_vigilance: [f32; 3],
    pub(super) match_tracking: f32,
    pub(super) overwrite: OverwriteWire,
    pub(super) confidence: [f32; 5],
    pub(super) on_capacity: CapacityWire,
    pub(super) input_policy: InputPolicyWire,
    pub(super) td_rule: RuleWire,
    pub(super) td_learning_rate: f32,
    pub(super) td_discount: f32,
    pub(super) td_initial_q: f32,
    pub(super) td_readout: ReadoutWire,
    pub(super) td_success_value: f32,
    pub(super) td_failure_value: f32,
    pub(super) td_sarsa: SarsaWire,
    pub(super) td_immediate_reward_as_q: bool,
    pub(super) exploration: ExplorationWire,
    pub(super) reactive_contribution: [f32; 3],
    pub(super) reactive_learn_on_terminal_only: bool,
    pub(super) reactive_random_ties: bool,
}

impl From<&Params> for ParamsWire {
    fn from(p: &Params) -> Self {
        let Params {
            choice,
            learning_rate,
            contribution,
            vigilance,
            prediction_vigilance,
            match_tracking,
            overwrite_on_perfect_state_match,
            overwrite_on_perfect_state_action_match,
            confidence,
            on_capacity,
            input_policy,
            td,
            exploration,
            reactive,
        } = *p;
        let ConfidenceParams {
            initial,
            reinforce,
            penalize,
            decay,
            prune_threshold,
        } = confidence;
        let TdParams {
            rule,
            learning_rate: td_learning_rate,
            discount,
            initial_q,
            readout,
            success_value,
            failure_value,
            sarsa,
            immediate_reward_as_q,
        } = td;
        let ReactiveParams {
            contribution: reactive_contribution,
            learn_on_terminal_only,
            random_ties,
        } = reactive;
        Self {
            choice,
            learning_rate,
            contribution,
            vigilance,
            prediction_vigilance,
            match_tracking,
            overwrite: match (
                overwrite_on_perfect_state_match,
                overwrite_on_perfect_state_action_match,
            ) {
                (false, false) => OverwriteWire::Never,
                (true, false) => OverwriteWire::PerfectState,
                (false, true) => OverwriteWire::PerfectStateAndAction,
                (true, true) => OverwriteWire::Both,
            },
            confidence: [initial, reinforce, penalize, decay, prune_threshold],
            on_capacity: match on_capacity {
                CapacityPolicy::EvictLowestConfidence => CapacityWire::EvictLowestConfidence,
                CapacityPolicy::RefuseToLearn => CapacityWire::RefuseToLearn,
                CapacityPolicy::EvictRedundant => CapacityWire::EvictRedundant,
            },
            input_policy: match input_policy {
                InputPolicy::Reject => InputPolicyWire::Reject,
                InputPolicy::Clamp => InputPolicyWire::Clamp,
            },
            td_rule: match rule {
                TdRule::QLearning => RuleWire::QLearning,
                TdRule::BoundedQLearning => RuleWire::BoundedQLearning,
                TdRule::Sarsa => RuleWire::Sarsa,
                TdRule::BoundedSarsa => RuleWire::BoundedSarsa,
            },
            td_learning_rate,
            td_discount: discount,
            td_initial_q: initial_q,
            td_readout: match readout {
                QReadout::FirstComponent => ReadoutWire::FirstComponent,
                QReadout::Ratio => ReadoutWire::Ratio,
                QReadout::Centroid => ReadoutWire::Centroid,
            },
            td_success_value: success_value,
            td_failure_value: failure_value,
            td_sarsa: match sarsa {
                SarsaMode::OnPolicy => SarsaWire::OnPolicy,
                SarsaMode::Independent => SarsaWire::Independent,
            },
            td_immediate_reward_as_q: immediate_reward_as_q,
            exploration: match exploration {
                Exploration::EpsilonGreedy { start, decay, min } => {
                    ExplorationWire::EpsilonGreedy { start, decay, min }
                }
                Exploration::Greedy => ExplorationWire::Greedy,
                Exploration::Softmax { temperature } => ExplorationWire::Softmax { temperature },
            },
            reactive_contribution,
            reactive_learn_on_terminal_only: learn_on_terminal_only,
            reactive_random_ties: random_ties,
        }
    }
}

impl From<ParamsWire> for Params {
    fn from(w: ParamsWire) -> Self {
        let [initial, reinforce, penalize, decay, prune_threshold] = w.confidence;
        Self {
            choice: w.choice,
            learning_rate: w.learning_rate,
            contribution: w.contribution,
            vigilance: w.vigilance,
            prediction_vigilance: w.prediction_vigilance,
            match_tracking: w.match_tracking,
            overwrite_on_perfect_state_match: matches!(
                w.overwrite,
                OverwriteWire::PerfectState | OverwriteWire::Both
            ),
            overwrite_on_perfect_state_action_match: matches!(
                w.overwrite,
                OverwriteWire::PerfectStateAndAction | OverwriteWire::Both
            ),
            confidence: ConfidenceParams {
                initial,
                reinforce,
                penalize,
                decay,
                prune_threshold,
            },
            on_capacity: match w.on_capacity {
                CapacityWire::EvictLowestConfidence => CapacityPolicy::EvictLowestConfidence,
                CapacityWire::RefuseToLearn => CapacityPolicy::RefuseToLearn,
                CapacityWire::EvictRedundant => CapacityPolicy::EvictRedundant,
            },
            input_policy: match w.input_policy {
                InputPolicyWire::Reject => InputPolicy::Reject,
                InputPolicyWire::Clamp => InputPolicy::Clamp,
            },
            td: TdParams {
                rule: match w.td_rule {
                    RuleWire::QLearning => TdRule::QLearning,
                    RuleWire::BoundedQLearning => TdRule::BoundedQLearning,
                    RuleWire::Sarsa => TdRule::Sarsa,
                    RuleWire::BoundedSarsa => TdRule::BoundedSarsa,
                },
                learning_rate: w.td_learning_rate,
                discount: w.td_discount,
                initial_q: w.td_initial_q,
                readout: match w.td_readout {
                    ReadoutWire::FirstComponent => QReadout::FirstComponent,
                    ReadoutWire::Ratio => QReadout::Ratio,
                    ReadoutWire::Centroid => QReadout::Centroid,
                },
                success_value: w.td_success_value,
                failure_value: w.td_failure_value,
                sarsa: match w.td_sarsa {
                    SarsaWire::OnPolicy => SarsaMode::OnPolicy,
                    SarsaWire::Independent => SarsaMode::Independent,
                },
                immediate_reward_as_q: w.td_immediate_reward_as_q,
            },
            exploration: match w.exploration {
                ExplorationWire::EpsilonGreedy { start, decay, min } => {
                    Exploration::EpsilonGreedy { start, decay, min }
                }
                ExplorationWire::Greedy => Exploration::Greedy,
                ExplorationWire::Softmax { temperature } => Exploration::Softmax { temperature },
            },
            reactive: ReactiveParams {
                contribution: w.reactive_contribution,
                learn_on_terminal_only: w.reactive_learn_on_terminal_only,
                random_ties: w.reactive_random_ties,
            },
        }
    }
}
