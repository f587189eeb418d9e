//! Errors.
//!
//! One small enum per concern, each `Copy`, with a `Display` that says what was wrong and an
//! implementation of [`core::error::Error`]:
//!
//! - [`ParamError`]: a parameter of [`crate::Params`] is outside its domain (checked once, by
//!   [`crate::Params::check`]);
//! - [`InputError`]: a value handed to the network at run time is unusable (NaN, infinite, out of
//!   `[0, 1]`, wrong length, invalid action). A call that returns it has left the network exactly
//!   as it was;
//! - [`Error`]: what agent calls return, wrapping [`InputError`] and the protocol errors of the
//!   sense-act-learn loop; [`ParamError`] and the snapshot module's `SnapshotError` convert
//!   into it, so a function that checks parameters, restores a snapshot and runs the agent can
//!   return `Result<_, falcon_core::Error>` and use `?` on all three (no allocation, no
//!   `Box<dyn Error>`).

use core::fmt;

#[cfg(feature = "snapshot")]
mod snapshot;
#[cfg(feature = "snapshot")]
pub use snapshot::{FORMAT_VERSION, ScalarKind, SnapshotError, SnapshotKind};

/// A parameter outside its domain. The offending value is carried as `f32`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ParamError {
    /// A choice parameter α (§2) is not finite or not > 0.
    ChoiceNotPositive {
        /// Channel index (0 state, 1 action, 2 reward).
        channel: u8,
        /// The rejected value.
        value: f32,
    },
    /// A value that must lie in `[0, 1]` does not (rates, vigilances, contributions, ε, ...).
    OutOfUnitRange {
        /// Which parameter.
        name: &'static str,
        /// The rejected value.
        value: f32,
    },
    /// A learning rate β is 0 (learning would do nothing) or outside `(0, 1]`.
    LearningRateNotPositive {
        /// Channel index (0 state, 1 action, 2 reward).
        channel: u8,
        /// The rejected value.
        value: f32,
    },
    /// The contribution parameters γ of a choice all are 0: no channel would take part in the
    /// code competition.
    NoContributingChannel,
    /// The softmax temperature τ is not finite or not > 0.
    TemperatureNotPositive {
        /// The rejected value.
        value: f32,
    },
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::ChoiceNotPositive { channel, value } => {
                write!(
                    f,
                    "choice parameter of channel {channel} must be > 0, but is {value}"
                )
            }
            Self::OutOfUnitRange { name, value } => {
                write!(f, "{name} must be in [0, 1], but is {value}")
            }
            Self::LearningRateNotPositive { channel, value } => {
                write!(
                    f,
                    "learning rate of channel {channel} must be in (0, 1], but is {value}"
                )
            }
            Self::NoContributingChannel => {
                f.write_str("at least one contribution parameter must be > 0")
            }
            Self::TemperatureNotPositive { value } => {
                write!(f, "softmax temperature must be > 0, but is {value}")
            }
        }
    }
}

impl core::error::Error for ParamError {}

/// Which input channel a value belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Channel {
    /// The sensory field F1^c1 (the state).
    State,
    /// The motor field F1^c2 (the action).
    Action,
    /// The feedback field F1^c3 (the reward).
    Reward,
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::State => "state",
            Self::Action => "action",
            Self::Reward => "reward",
        })
    }
}

/// A run-time input the network cannot use. The call that returned it changed nothing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum InputError {
    /// A value is NaN or infinite.
    NonFinite {
        /// The channel of the value.
        channel: Channel,
        /// Its index within the channel.
        index: usize,
    },
    /// A value lies outside `[0, 1]` (and the input policy is [`crate::InputPolicy::Reject`]).
    OutOfRange {
        /// The channel of the value.
        channel: Channel,
        /// Its index within the channel.
        index: usize,
    },
    /// A channel has the wrong number of values.
    WrongLength {
        /// The channel.
        channel: Channel,
        /// The width the network was built with.
        expected: usize,
        /// The width given.
        found: usize,
    },
    /// An action index is not below the number of actions.
    InvalidAction {
        /// The rejected index.
        action: usize,
    },
    /// The set of valid actions is empty or names actions the network does not have.
    InvalidActionSet,
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NonFinite { channel, index } => {
                write!(f, "the {channel} value at index {index} is not finite")
            }
            Self::OutOfRange { channel, index } => {
                write!(f, "the {channel} value at index {index} is outside [0, 1]")
            }
            Self::WrongLength {
                channel,
                expected,
                found,
            } => {
                write!(
                    f,
                    "{channel} has {found} values, the network takes {expected}"
                )
            }
            Self::InvalidAction { action } => write!(f, "action {action} does not exist"),
            Self::InvalidActionSet => {
                f.write_str("the set of valid actions is empty or names unknown actions")
            }
        }
    }
}

impl core::error::Error for InputError {}

/// The crate's error: what an agent call (sense, act, learn) returns, and what the other errors
/// convert into for one `?`. An agent call that returns it changed nothing.
///
/// ```
/// use falcon_core::{ActionSet, Error, Params, TdFalcon};
///
/// fn first_move(state: &[f32]) -> Result<usize, Error> {
///     let config = Params::delayed_reward().check()?; // a ParamError
///     let agent = TdFalcon::<f32, 2, 2, 8>::new(&config);
///     let mut rng = rand_pcg::Pcg32::new(1, 1);
///     Ok(agent.act_greedy(state, ActionSet::all(2), &mut rng)?) // an agent Error
/// }
/// assert!(first_move(&[0.5, 0.5]).is_ok());
/// assert!(matches!(first_move(&[0.5]), Err(Error::Input(_))));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum Error {
    /// An input value or length is unusable.
    Input(InputError),
    /// `learn` was called without an action chosen by `act` since the last learning step.
    NoPendingAction,
    /// A parameter is outside its domain ([`crate::Params::check`]).
    Params(ParamError),
    /// A snapshot could not be written or read (feature `snapshot`).
    #[cfg(feature = "snapshot")]
    Snapshot(SnapshotError),
}

impl From<InputError> for Error {
    fn from(e: InputError) -> Self {
        Self::Input(e)
    }
}

impl From<ParamError> for Error {
    fn from(e: ParamError) -> Self {
        Self::Params(e)
    }
}

#[cfg(feature = "snapshot")]
impl From<SnapshotError> for Error {
    fn from(e: SnapshotError) -> Self {
        Self::Snapshot(e)
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Input(e) => e.fmt(f),
            Self::NoPendingAction => f.write_str("learn called before act chose an action"),
            Self::Params(e) => e.fmt(f),
            #[cfg(feature = "snapshot")]
            Self::Snapshot(e) => e.fmt(f),
        }
    }
}

impl core::error::Error for Error {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::Input(e) => Some(e),
            Self::NoPendingAction => None,
            Self::Params(e) => Some(e),
            #[cfg(feature = "snapshot")]
            Self::Snapshot(e) => Some(e),
        }
    }
}

#[cfg(test)]
mod tests {
    use core::error::Error as _;
    use std::string::ToString;

    use super::*;

    /// Every message says what was wrong and where: the index is named as an index.
    #[test]
    fn messages_name_the_value_at_fault() {
        let text = |e: InputError| e.to_string();
        assert_eq!(
            text(InputError::NonFinite {
                channel: Channel::State,
                index: 3
            }),
            "the state value at index 3 is not finite"
        );
        assert_eq!(
            text(InputError::OutOfRange {
                channel: Channel::Reward,
                index: 0
            }),
            "the reward value at index 0 is outside [0, 1]"
        );
        assert_eq!(
            text(InputError::WrongLength {
                channel: Channel::Action,
                expected: 5,
                found: 4
            }),
            "action has 4 values, the network takes 5"
        );
        assert_eq!(
            text(InputError::InvalidAction { action: 7 }),
            "action 7 does not exist"
        );
        assert!(text(InputError::InvalidActionSet).contains("empty"));
    }

    /// The crate's error shows and chains what it wraps.
    #[test]
    fn error_wraps_every_kind() {
        let input = InputError::InvalidAction { action: 2 };
        let e = Error::from(input);
        assert_eq!(e, Error::Input(input));
        assert_eq!(e.to_string(), input.to_string());
        assert_eq!(e.source().map(ToString::to_string), Some(input.to_string()));
        let p = ParamError::TemperatureNotPositive { value: -1.0 };
        let e = Error::from(p);
        assert_eq!(e, Error::Params(p));
        assert_eq!(e.to_string(), "softmax temperature must be > 0, but is -1");
        assert_eq!(e.source().map(ToString::to_string), Some(p.to_string()));
        let e = Error::NoPendingAction;
        assert_eq!(e.to_string(), "learn called before act chose an action");
        assert!(e.source().is_none());
    }

    #[cfg(feature = "snapshot")]
    #[test]
    fn snapshot_errors_convert() {
        let s = SnapshotError::BadMagic;
        let e = Error::from(s);
        assert_eq!(e, Error::Snapshot(s));
        assert_eq!(e.to_string(), s.to_string());
        assert_eq!(e.source().map(ToString::to_string), Some(s.to_string()));
    }
}
