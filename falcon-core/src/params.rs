//! Parameters (§2, Table II), options (§9) and their validation.
//!
//! Configuration is kept apart from state: [`Params`] is a plain struct with public fields that
//! the caller fills in (start from a preset), [`Params::check`] validates it once and returns a
//! [`Config`], and networks and agents are built from a `Config` and cannot fail. Every default
//! below is the one of `docs/algorithm.md`; the field docs name the symbol and the section.
//!
//! ```
//! use falcon_core::{Params, TdRule};
//! let mut params = Params::delayed_reward();
//! params.td.rule = TdRule::BoundedQLearning;
//! let config = params.check().expect("Table II values are valid");
//! assert_eq!(config.params().td.discount, 0.9);
//!
//! params.vigilance[0] = 1.5;
//! assert!(params.check().is_err());
//! ```

use crate::error::ParamError;
use crate::field::InputPolicy;

/// The temporal-difference rule of TD-FALCON (§6.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum TdRule {
    /// Q-FALCON: threshold Q-learning, Eqs. (9)-(11).
    QLearning,
    /// BQ-FALCON: bounded Q-learning, Eqs. (12)-(13).
    BoundedQLearning,
    /// S-FALCON: threshold SARSA, Eq. (17).
    Sarsa,
    /// BS-FALCON: bounded SARSA, Eq. (18).
    BoundedSarsa,
}

impl TdRule {
    /// Whether the rule bootstraps from the action the policy takes next (SARSA).
    pub const fn is_sarsa(self) -> bool {
        matches!(self, Self::Sarsa | Self::BoundedSarsa)
    }

    /// Whether the rule is a bounded one (ΔQ = α·TD·(1 − Q)).
    pub const fn is_bounded(self) -> bool {
        matches!(self, Self::BoundedQLearning | Self::BoundedSarsa)
    }
}

/// How a node's reward template is read as a Q value (§6.2 and §9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum QReadout {
    /// Q = w^c3_1, the first component; the authors' lab code's rule and the default.
    #[default]
    FirstComponent,
    /// Q = w1 / (w1 + w2).
    Ratio,
    /// Q = (w1 + 1 − w2) / 2, the centre of the reward box (artlib).
    Centroid,
}

/// Which next action SARSA bootstraps from (§6.4, §9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum SarsaMode {
    /// True on-policy SARSA: a' is chosen by the behaviour policy, kept, and executed at the next
    /// step (the default).
    #[default]
    OnPolicy,
    /// The authors' lab code: a' is drawn for the TD target only; the next step selects again.
    Independent,
}

/// The action-selection policy (§6.3).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum Exploration {
    /// ε-greedy over the valid actions, ε decaying linearly per trial: ε ← max(ε − decay, min).
    EpsilonGreedy {
        /// ε_0.
        start: f32,
        /// Δε per trial.
        decay: f32,
        /// ε_min.
        min: f32,
    },
    /// Always the action with the largest Q (ties at random).
    Greedy,
    /// Softmax, Eq. (8): P(a) ∝ exp(Q(s,a)/τ) over the valid actions.
    Softmax {
        /// The temperature τ > 0.
        temperature: f32,
    },
}

/// What happens when a new category must be committed and the network is full (§8).
///
/// A policy acts only when the network is full, so a network that never fills (the paper's
/// experiments) behaves the same under every policy. The policies are described in the
/// [`crate::network`] module docs.
///
/// The default gives up knowledge that is coded twice rather than the least confident node of
/// the original algorithm; `docs/capacity.md` has the measurements behind the choice and the
/// other variants tried.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[non_exhaustive]
pub enum CapacityPolicy {
    /// Evict the redundant: the less confident node of the closest compatible pair of
    /// committed nodes, or merge the pattern into its closest compatible node when that pair
    /// is closer and the node's value is at least the pattern's (see [`crate::network`]). The
    /// default.
    #[default]
    EvictRedundant,
    /// Replace the committed node of lowest confidence (ties: least recently used, then lowest
    /// index; never a node used in the current step): §8
    EvictLowestConfidence,
    /// Learn nothing: the pattern is dropped (the authors' lab code's behaviour).
    RefuseToLearn,
}

/// Node confidence (§8): the usage signal behind eviction and pruning.
///
/// Confidence decides which node [`CapacityPolicy::EvictLowestConfidence`] evicts and, under
/// [`CapacityPolicy::EvictRedundant`], which node of the closest pair goes. It has no other
/// effect on a TD-FALCON network, so these values change nothing while the network is not full
/// (`docs/capacity.md` measures other decays).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
#[non_exhaustive]
pub struct ConfidenceParams {
    /// c_0, the confidence of a newly committed node (0.5).
    pub initial: f32,
    /// η: reinforcement c ← c + η(1 − c) (0.5).
    pub reinforce: f32,
    /// ζ: penalty c ← c − ζc (0.2).
    pub penalize: f32,
    /// δ: decay c ← c − δc at every [`crate::Falcon::end_step`] (0.0005).
    pub decay: f32,
    /// τ: [`crate::Falcon::prune`] removes nodes whose confidence is below it (0.01).
    pub prune_threshold: f32,
}

impl ConfidenceParams {
    /// The values of §8
    pub const SPEC: Self = Self {
        initial: 0.5,
        reinforce: 0.5,
        penalize: 0.2,
        decay: 0.0005,
        prune_threshold: 0.01,
    };
}

impl Default for ConfidenceParams {
    fn default() -> Self {
        Self::SPEC
    }
}

/// TD-FALCON's value-estimation parameters (§2 and §6.4).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
#[non_exhaustive]
pub struct TdParams {
    /// The TD rule (BQ-FALCON by default).
    pub rule: TdRule,
    /// α, the TD learning rate (0.5).
    pub learning_rate: f32,
    /// γ, the discount factor (0.9 with delayed reward, 0.5 in the immediate-reward preset).
    pub discount: f32,
    /// Q_0, the Q value read from the uncommitted node (0.5).
    pub initial_q: f32,
    /// How a reward template is read as a Q value.
    pub readout: QReadout,
    /// M after a successful terminal outcome (reaching the target): 1, not the textbook 0 (§6.4:
    /// the upward step it gives at the target is what stores positive values).
    pub success_value: f32,
    /// M after a failed terminal outcome (hitting a mine): 0.
    pub failure_value: f32,
    /// Which a' SARSA bootstraps from.
    pub sarsa: SarsaMode,
    /// The authors' lab code's shortcut Q_new = r (§6.4, §9); off.
    pub immediate_reward_as_q: bool,
}

/// R-FALCON's options (§5).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
#[non_exhaustive]
pub struct ReactiveParams {
    /// The contribution parameters of R-FALCON's choice: (1, 0, 0), the state channel only.
    pub contribution: [f32; 3],
    /// Learn only on terminal steps (the paper's reading of the delayed setting); off.
    pub learn_on_terminal_only: bool,
    /// Break ties between maximal action-template values at random (true) or by lowest index (the
    /// authors' lab code).
    pub random_ties: bool,
}

impl ReactiveParams {
    /// The defaults of §5: state-only choice, learning on every step, random ties.
    pub const SPEC: Self = Self {
        contribution: [1.0, 0.0, 0.0],
        learn_on_terminal_only: false,
        random_ties: true,
    };
}

impl Default for ReactiveParams {
    fn default() -> Self {
        Self::SPEC
    }
}

/// All parameters of a FALCON network and its agents, unvalidated. Start from a preset.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
#[non_exhaustive]
pub struct Params {
    /// α^ck, the choice parameters of Eq. (1), one per channel (0.1, 0.1, 0.1); each > 0.
    pub choice: [f32; 3],
    /// β^ck, the learning rates of Eq. (4) (1, 1, 1: fast learning); each in (0, 1].
    pub learning_rate: [f32; 3],
    /// γ^ck, the contribution parameters of TD-FALCON's choice (0.5, 0.5, 0).
    pub contribution: [f32; 3],
    /// ρ̄^ck, the baseline vigilance of learning (0.2, 0.2, 0.5).
    pub vigilance: [f32; 3],
    /// ρ_perf, the vigilance of prediction (0, 0, 0: prediction does no template matching).
    pub prediction_vigilance: [f32; 3],
    /// ψ, the match-tracking increment (0.001).
    pub match_tracking: f32,
    /// The authors' lab code's overwrite on a perfect state match (§4); off.
    pub overwrite_on_perfect_state_match: bool,
    /// Ours: overwrite a node whose state and action templates match the input perfectly when
    /// only its reward channel fails (§4). With fast learning a reward template otherwise keeps
    /// the range of every value it has seen and its first component, the Q readout, never rises
    /// again; with this option (and a reward vigilance that refuses a changed value, such as 1)
    /// a node's Q is its latest TD estimate, as a table's entry is. Off: the paper's network.
    pub overwrite_on_perfect_state_action_match: bool,
    /// Node confidence.
    pub confidence: ConfidenceParams,
    /// What to do when the network is full.
    pub on_capacity: CapacityPolicy,
    /// What to do with finite inputs outside `[0, 1]`.
    pub input_policy: InputPolicy,
    /// TD-FALCON's value estimation.
    pub td: TdParams,
    /// The action-selection policy of TD-FALCON.
    pub exploration: Exploration,
    /// R-FALCON's options.
    pub reactive: ReactiveParams,
}

impl Default for TdParams {
    /// The delayed-reward preset's.
    fn default() -> Self {
        Params::delayed_reward().td
    }
}

impl Default for Params {
    /// The delayed-reward preset.
    fn default() -> Self {
        Self::delayed_reward()
    }
}

impl Params {
    /// Table II with delayed reward: discount 0.9.
    pub const fn delayed_reward() -> Self {
        Self {
            choice: [0.1, 0.1, 0.1],
            learning_rate: [1.0, 1.0, 1.0],
            contribution: [0.5, 0.5, 0.0],
            vigilance: [0.2, 0.2, 0.5],
            prediction_vigilance: [0.0, 0.0, 0.0],
            match_tracking: 0.001,
            overwrite_on_perfect_state_match: false,
            overwrite_on_perfect_state_action_match: false,
            confidence: ConfidenceParams::SPEC,
            on_capacity: CapacityPolicy::EvictRedundant,
            input_policy: InputPolicy::Reject,
            td: TdParams {
                rule: TdRule::BoundedQLearning,
                learning_rate: 0.5,
                discount: 0.9,
                initial_q: 0.5,
                readout: QReadout::FirstComponent,
                success_value: 1.0,
                failure_value: 0.0,
                sarsa: SarsaMode::OnPolicy,
                immediate_reward_as_q: false,
            },
            exploration: Exploration::EpsilonGreedy {
                start: 0.5,
                decay: 0.0005,
                min: 0.005,
            },
            reactive: ReactiveParams::SPEC,
        }
    }

    /// Table II with immediate reward and the discount 0.5 (§2, §9).
    pub const fn immediate_reward() -> Self {
        let mut p = Self::delayed_reward();
        p.td.discount = 0.5;
        p
    }

    /// Immediate reward with the paper's printed discount 0.1 (with it the bounded rules stall
    /// around 50% success; `docs/algorithm.md` §2 discusses the value).
    pub const fn paper_immediate_reward() -> Self {
        let mut p = Self::delayed_reward();
        p.td.discount = 0.1;
        p
    }

    /// Validates every parameter once.
    pub fn check(self) -> Result<Config, ParamError> {
        for (k, &a) in self.choice.iter().enumerate() {
            if !(a.is_finite() && a > 0.0) {
                return Err(ParamError::ChoiceNotPositive {
                    channel: k as u8,
                    value: a,
                });
            }
        }
        for (k, &b) in self.learning_rate.iter().enumerate() {
            if !(b > 0.0 && b <= 1.0) {
                return Err(ParamError::LearningRateNotPositive {
                    channel: k as u8,
                    value: b,
                });
            }
        }
        unit_all("contribution", &self.contribution)?;
        nonzero_sum(&self.contribution)?;
        unit_all("vigilance", &self.vigilance)?;
        unit_all("prediction vigilance", &self.prediction_vigilance)?;
        let c = &self.confidence;
        let td = &self.td;
        let r = &self.reactive;
        unit_all(
            "a scalar parameter",
            &[
                self.match_tracking,
                c.initial,
                c.reinforce,
                c.penalize,
                c.decay,
                c.prune_threshold,
                td.learning_rate,
                td.discount,
                td.initial_q,
                td.success_value,
                td.failure_value,
            ],
        )
        .map_err(|e| name_scalar_error(e, &self))?;
        unit_all("R-FALCON contribution", &r.contribution)?;
        nonzero_sum(&r.contribution)?;
        match self.exploration {
            Exploration::EpsilonGreedy { start, decay, min } => {
                unit("epsilon start", start)?;
                unit("epsilon decay", decay)?;
                unit("epsilon min", min)?;
            }
            Exploration::Greedy => {}
            Exploration::Softmax { temperature } => {
                if !(temperature.is_finite() && temperature > 0.0) {
                    return Err(ParamError::TemperatureNotPositive { value: temperature });
                }
            }
        }
        Ok(Config(self))
    }
}

fn unit(name: &'static str, value: f32) -> Result<(), ParamError> {
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(ParamError::OutOfUnitRange { name, value })
    }
}

fn unit_all(name: &'static str, values: &[f32]) -> Result<(), ParamError> {
    values.iter().try_for_each(|&v| unit(name, v))
}

fn nonzero_sum(values: &[f32; 3]) -> Result<(), ParamError> {
    if values.iter().any(|&v| v > 0.0) {
        Ok(())
    } else {
        Err(ParamError::NoContributingChannel)
    }
}

/// Replaces the generic name of a failed scalar check by the parameter's own.
fn name_scalar_error(e: ParamError, p: &Params) -> ParamError {
    let ParamError::OutOfUnitRange { value, .. } = e else {
        return e;
    };
    let c = &p.confidence;
    let td = &p.td;
    let named = [
        ("match tracking", p.match_tracking),
        ("initial confidence", c.initial),
        ("confidence reinforcement", c.reinforce),
        ("confidence penalty", c.penalize),
        ("confidence decay", c.decay),
        ("prune threshold", c.prune_threshold),
        ("TD learning rate", td.learning_rate),
        ("discount", td.discount),
        ("initial Q", td.initial_q),
        ("success value", td.success_value),
        ("failure value", td.failure_value),
    ];
    let name = named
        .iter()
        .find(|(_, v)| v.to_bits() == value.to_bits())
        .map_or("a scalar parameter", |(n, _)| *n);
    ParamError::OutOfUnitRange { name, value }
}

/// Validated parameters: what [`Params::check`] returns and networks are built from. With the
/// `serde` feature it serializes as its [`Params`], and deserializing it validates them.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "Params", into = "Params")
)]
pub struct Config(Params);

impl Config {
    /// The validated parameters.
    pub const fn params(&self) -> &Params {
        &self.0
    }
}

impl TryFrom<Params> for Config {
    type Error = ParamError;

    fn try_from(p: Params) -> Result<Self, ParamError> {
        p.check()
    }
}

impl From<Config> for Params {
    fn from(c: Config) -> Self {
        c.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parameters as a configuration file: every field by name, the enums by variant, a
    /// missing field at its default, and a `Config` validated when it is read.
    #[cfg(feature = "serde")]
    #[test]
    fn parameters_serialize_by_name_and_configs_validate() {
        let mut p = Params::immediate_reward();
        p.td.rule = TdRule::Sarsa;
        p.exploration = Exploration::Softmax { temperature: 0.25 };
        let text = serde_json::to_string(&p).unwrap();
        assert!(text.contains("\"rule\":\"Sarsa\""), "{text}");
        assert!(text.contains("\"discount\":0.5"), "{text}");
        assert_eq!(serde_json::from_str::<Params>(&text).unwrap(), p);
        let partial: Params = serde_json::from_str(r#"{"vigilance": [0.9, 0.2, 0.5]}"#).unwrap();
        assert_eq!(partial.vigilance, [0.9, 0.2, 0.5]);
        assert_eq!(partial.td, Params::delayed_reward().td);
        let config: Config = serde_json::from_str(&text).unwrap();
        assert_eq!(*config.params(), p);
        assert_eq!(serde_json::to_string(&config).unwrap(), text);
        let bad = serde_json::from_str::<Config>(r#"{"vigilance": [1.5, 0.2, 0.5]}"#);
        let message = std::string::ToString::to_string(&bad.unwrap_err());
        assert!(
            message.contains("vigilance must be in [0, 1], but is 1.5"),
            "{message}"
        );
    }

    #[test]
    fn presets_are_valid_and_differ_in_discount() {
        assert_eq!(
            Params::delayed_reward()
                .check()
                .unwrap()
                .params()
                .td
                .discount,
            0.9
        );
        assert_eq!(
            Params::immediate_reward()
                .check()
                .unwrap()
                .params()
                .td
                .discount,
            0.5
        );
        assert_eq!(
            Params::paper_immediate_reward()
                .check()
                .unwrap()
                .params()
                .td
                .discount,
            0.1
        );
        assert_eq!(Params::default().confidence, ConfidenceParams::default());
        assert_eq!(Params::default().reactive, ReactiveParams::default());
    }

    #[test]
    fn bad_values_are_named() {
        let mut p = Params::delayed_reward();
        p.choice[1] = 0.0;
        assert_eq!(
            p.check(),
            Err(ParamError::ChoiceNotPositive {
                channel: 1,
                value: 0.0
            })
        );
        let mut p = Params::delayed_reward();
        p.td.discount = f32::NAN;
        assert!(matches!(
            p.check(),
            Err(ParamError::OutOfUnitRange {
                name: "discount",
                ..
            })
        ));
        let mut p = Params::delayed_reward();
        p.learning_rate[2] = 0.0;
        assert!(p.check().is_err());
        let mut p = Params::delayed_reward();
        p.contribution = [0.0; 3];
        assert_eq!(p.check(), Err(ParamError::NoContributingChannel));
        let mut p = Params::delayed_reward();
        p.exploration = Exploration::Softmax { temperature: 0.0 };
        assert!(p.check().is_err());
        let mut p = Params::delayed_reward();
        p.exploration = Exploration::EpsilonGreedy {
            start: 1.5,
            decay: 0.0,
            min: 0.0,
        };
        assert!(p.check().is_err());
    }
}
