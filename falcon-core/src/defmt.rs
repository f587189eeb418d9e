//! `defmt::Format` for the public types (feature `defmt`), for firmware that logs with
//! [defmt](https://defmt.ferrous-systems.com).
//!
//! Scalars are logged as `f32` (`Scalar::to_f32`), so a network prints the same numbers whatever
//! its number type; with the `fixed` feature, `fixed`'s own `defmt` support is enabled too.
//! Networks and agents print a summary (node count, capacity, clock, counters), not their
//! templates: log a [`Category`] to see one node.
//!
//! Build check (never on the host, where defmt does not link):
//! `DEFMT_LOG=trace cargo build -p falcon-core --target thumbv7em-none-eabihf --features defmt,fixed`.

#![cfg(feature = "defmt")]

use ::defmt::{Format, Formatter, write};

use crate::category::Category;
use crate::error::{Channel, Error, InputError, ParamError};
use crate::field::{ActionSet, InputPolicy, Pattern};
use crate::network::{Choice, Falcon, LearnOutcome, Stats, Winner};
use crate::params::{
    CapacityPolicy, ConfidenceParams, Config, Exploration, Params, QReadout, ReactiveParams,
    SarsaMode, TdParams, TdRule,
};
use crate::policy::EpsilonSchedule;
use crate::r_falcon::{Feedback, RFalcon, ReactiveReport};
use crate::scalar::Scalar;
use crate::td::TdUpdate;
use crate::td_falcon::{Next, StepReport, TdFalcon, TdStats};

/// A vector of scalars as `f32` values.
fn floats<S: Scalar, const N: usize>(values: &[S; N]) -> [f32; N] {
    values.map(S::to_f32)
}

impl Format for Channel {
    fn format(&self, f: Formatter<'_>) {
        let name = match self {
            Self::State => "state",
            Self::Action => "action",
            Self::Reward => "reward",
        };
        write!(f, "{=str}", name);
    }
}

impl Format for InputError {
    fn format(&self, f: Formatter<'_>) {
        match *self {
            Self::NonFinite { channel, index } => {
                write!(
                    f,
                    "NonFinite {{ channel: {}, index: {=usize} }}",
                    channel, index
                )
            }
            Self::OutOfRange { channel, index } => {
                write!(
                    f,
                    "OutOfRange {{ channel: {}, index: {=usize} }}",
                    channel, index
                )
            }
            Self::WrongLength {
                channel,
                expected,
                found,
            } => write!(
                f,
                "WrongLength {{ channel: {}, expected: {=usize}, found: {=usize} }}",
                channel, expected, found
            ),
            Self::InvalidAction { action } => {
                write!(f, "InvalidAction {{ action: {=usize} }}", action)
            }
            Self::InvalidActionSet => write!(f, "InvalidActionSet"),
        }
    }
}

impl Format for Error {
    fn format(&self, f: Formatter<'_>) {
        match self {
            Self::Input(e) => write!(f, "Input({})", e),
            Self::NoPendingAction => write!(f, "NoPendingAction"),
        }
    }
}

impl Format for ParamError {
    fn format(&self, f: Formatter<'_>) {
        match *self {
            Self::ChoiceNotPositive { channel, value } => write!(
                f,
                "ChoiceNotPositive {{ channel: {=u8}, value: {=f32} }}",
                channel, value
            ),
            Self::OutOfUnitRange { name, value } => write!(
                f,
                "OutOfUnitRange {{ name: {=str}, value: {=f32} }}",
                name, value
            ),
            Self::LearningRateNotPositive { channel, value } => write!(
                f,
                "LearningRateNotPositive {{ channel: {=u8}, value: {=f32} }}",
                channel, value
            ),
            Self::NoContributingChannel => write!(f, "NoContributingChannel"),
            Self::TemperatureNotPositive { value } => {
                write!(f, "TemperatureNotPositive {{ value: {=f32} }}", value)
            }
        }
    }
}

impl Format for InputPolicy {
    fn format(&self, f: Formatter<'_>) {
        match self {
            Self::Reject => write!(f, "Reject"),
            Self::Clamp => write!(f, "Clamp"),
        }
    }
}

impl Format for ActionSet {
    fn format(&self, f: Formatter<'_>) {
        write!(f, "ActionSet({=u32:#b})", self.mask());
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize> Format for Pattern<S, STATE, ACTION> {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Pattern {{ state: {}, action: {}, reward: {} }}",
            floats(self.state()),
            floats(self.action()),
            floats(self.reward())
        );
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize> Format for Category<S, STATE, ACTION> {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Category {{ state: {}, action: {}, reward: {}, confidence: {=f32}, last_used: {=u32} }}",
            floats(self.state_template()),
            floats(self.action_template()),
            floats(self.reward_template()),
            self.confidence().to_f32(),
            self.last_used()
        );
    }
}

impl Format for Winner {
    fn format(&self, f: Formatter<'_>) {
        match *self {
            Self::Committed(j) => write!(f, "Committed({=usize})", j),
            Self::Uncommitted => write!(f, "Uncommitted"),
        }
    }
}

impl<S: Scalar> Format for Choice<S> {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Choice {{ winner: {}, value: {=f32} }}",
            self.winner,
            self.value.to_f32()
        );
    }
}

impl Format for LearnOutcome {
    fn format(&self, f: Formatter<'_>) {
        match *self {
            Self::Resonated { index } => write!(f, "Resonated {{ index: {=usize} }}", index),
            Self::Committed { index } => write!(f, "Committed {{ index: {=usize} }}", index),
            Self::Evicted { index, confidence } => write!(
                f,
                "Evicted {{ index: {=usize}, confidence: {=f32} }}",
                index, confidence
            ),
            Self::Overwritten { index } => write!(f, "Overwritten {{ index: {=usize} }}", index),
            Self::Dropped => write!(f, "Dropped"),
            Self::Merged { index } => write!(f, "Merged {{ index: {=usize} }}", index),
        }
    }
}

impl Format for Stats {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Stats {{ evictions: {=u32}, drops: {=u32}, pruned: {=u32}, overwrites: {=u32} }}",
            self.evictions, self.drops, self.pruned, self.overwrites
        );
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Format
    for Falcon<S, STATE, ACTION, CAP>
{
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Falcon {{ scalar: {=str}, nodes: {=usize}/{=usize}, clock: {=u32}, stats: {} }}",
            S::NAME,
            self.len(),
            CAP,
            self.clock(),
            self.stats()
        );
    }
}

impl Format for TdRule {
    fn format(&self, f: Formatter<'_>) {
        match self {
            Self::QLearning => write!(f, "QLearning"),
            Self::BoundedQLearning => write!(f, "BoundedQLearning"),
            Self::Sarsa => write!(f, "Sarsa"),
            Self::BoundedSarsa => write!(f, "BoundedSarsa"),
        }
    }
}

impl Format for QReadout {
    fn format(&self, f: Formatter<'_>) {
        match self {
            Self::FirstComponent => write!(f, "FirstComponent"),
            Self::Ratio => write!(f, "Ratio"),
            Self::Centroid => write!(f, "Centroid"),
        }
    }
}

impl Format for SarsaMode {
    fn format(&self, f: Formatter<'_>) {
        match self {
            Self::OnPolicy => write!(f, "OnPolicy"),
            Self::Independent => write!(f, "Independent"),
        }
    }
}

impl Format for Exploration {
    fn format(&self, f: Formatter<'_>) {
        match *self {
            Self::EpsilonGreedy { start, decay, min } => write!(
                f,
                "EpsilonGreedy {{ start: {=f32}, decay: {=f32}, min: {=f32} }}",
                start, decay, min
            ),
            Self::Greedy => write!(f, "Greedy"),
            Self::Softmax { temperature } => {
                write!(f, "Softmax {{ temperature: {=f32} }}", temperature)
            }
        }
    }
}

impl Format for CapacityPolicy {
    fn format(&self, f: Formatter<'_>) {
        match self {
            Self::EvictLowestConfidence => write!(f, "EvictLowestConfidence"),
            Self::RefuseToLearn => write!(f, "RefuseToLearn"),
            Self::EvictRedundant => write!(f, "EvictRedundant"),
        }
    }
}

impl Format for ConfidenceParams {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "ConfidenceParams {{ initial: {=f32}, reinforce: {=f32}, penalize: {=f32}, decay: {=f32}, prune_threshold: {=f32} }}",
            self.initial, self.reinforce, self.penalize, self.decay, self.prune_threshold
        );
    }
}

impl Format for TdParams {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "TdParams {{ rule: {}, learning_rate: {=f32}, discount: {=f32}, initial_q: {=f32}, readout: {}, success_value: {=f32}, failure_value: {=f32}, sarsa: {}, immediate_reward_as_q: {=bool} }}",
            self.rule,
            self.learning_rate,
            self.discount,
            self.initial_q,
            self.readout,
            self.success_value,
            self.failure_value,
            self.sarsa,
            self.immediate_reward_as_q
        );
    }
}

impl Format for ReactiveParams {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "ReactiveParams {{ contribution: {=[?]}, learn_on_terminal_only: {=bool}, random_ties: {=bool} }}",
            &self.contribution[..],
            self.learn_on_terminal_only,
            self.random_ties
        );
    }
}

impl Format for Params {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "Params {{ choice: {=[?]}, learning_rate: {=[?]}, contribution: {=[?]}, vigilance: {=[?]}, prediction_vigilance: {=[?]}, match_tracking: {=f32}, overwrite_on_perfect_state_match: {=bool}, confidence: {}, on_capacity: {}, input_policy: {}, td: {}, exploration: {}, reactive: {} }}",
            &self.choice[..],
            &self.learning_rate[..],
            &self.contribution[..],
            &self.vigilance[..],
            &self.prediction_vigilance[..],
            self.match_tracking,
            self.overwrite_on_perfect_state_match,
            self.confidence,
            self.on_capacity,
            self.input_policy,
            self.td,
            self.exploration,
            self.reactive
        );
    }
}

impl Format for Config {
    fn format(&self, f: Formatter<'_>) {
        write!(f, "Config({})", self.params());
    }
}

impl Format for EpsilonSchedule {
    fn format(&self, f: Formatter<'_>) {
        write!(f, "EpsilonSchedule {{ value: {=f32} }}", self.value());
    }
}

impl<S: Scalar> Format for TdUpdate<S> {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "TdUpdate {{ q_new: {=f32}, td_error: {=f32}, clamped: {=bool} }}",
            self.q_new.to_f32(),
            self.td_error.to_f32(),
            self.clamped
        );
    }
}

impl Format for Next<'_> {
    fn format(&self, f: Formatter<'_>) {
        match *self {
            Self::Continue { state, valid } => {
                write!(f, "Continue {{ state: {=[?]}, valid: {} }}", state, valid)
            }
            Self::Truncated { state, valid } => {
                write!(f, "Truncated {{ state: {=[?]}, valid: {} }}", state, valid)
            }
            Self::Success => write!(f, "Success"),
            Self::Failure => write!(f, "Failure"),
        }
    }
}

impl Format for StepReport {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "StepReport {{ action: {=usize}, q: {=f32}, q_new: {=f32}, td_error: {=f32}, clamped: {=bool}, outcome: {} }}",
            self.action, self.q, self.q_new, self.td_error, self.clamped, self.outcome
        );
    }
}

impl Format for TdStats {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "TdStats {{ steps: {=u32}, trials: {=u32}, clamps: {=u32} }}",
            self.steps, self.trials, self.clamps
        );
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Format
    for TdFalcon<S, STATE, ACTION, CAP>
{
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "TdFalcon {{ network: {}, epsilon: {=f32}, stats: {} }}",
            self.network(),
            self.epsilon(),
            self.stats()
        );
    }
}

impl Format for Feedback {
    fn format(&self, f: Formatter<'_>) {
        match self {
            Self::Reward => write!(f, "Reward"),
            Self::Penalty => write!(f, "Penalty"),
            Self::Skipped => write!(f, "Skipped"),
        }
    }
}

impl Format for ReactiveReport {
    fn format(&self, f: Formatter<'_>) {
        write!(
            f,
            "ReactiveReport {{ action: {=usize}, feedback: {}, outcome: {} }}",
            self.action, self.feedback, self.outcome
        );
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Format
    for RFalcon<S, STATE, ACTION, CAP>
{
    fn format(&self, f: Formatter<'_>) {
        write!(f, "RFalcon {{ network: {} }}", self.network());
    }
}
