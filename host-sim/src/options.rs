//! The experiment's setting and options as the command line names them, and the parameters they
//! make: the reward setting with its parameter preset ([`Reward`]), and the options of the
//! open questions of `docs/algorithm.md` §9 ([`OptionArgs`]) applied on top of it.
//!
//! These are shared by the command line (`crate::cli`) and the work below it (the `paper`
//! report's tables are keyed by [`Reward`]; `compare` translates the same options), so they live
//! below `cli`, which re-exports them with its other argument groups.

use clap::{Args, ValueEnum};
use falcon_core::{CapacityPolicy, Exploration, Params, QReadout, SarsaMode};
use falcon_tasks::minefield::RewardScheme;

/// The reward scheme of the task (§7.5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Reward {
    /// Utility 1/(1 + distance) at every step.
    Immediate,
    /// 1 at the target, 0 otherwise.
    Delayed,
}

impl Reward {
    /// The setting's name in labels and headings: `immediate`, `delayed`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Immediate => "immediate",
            Self::Delayed => "delayed",
        }
    }

    /// The minefield's reward scheme.
    pub fn scheme(self) -> RewardScheme {
        match self {
            Self::Immediate => RewardScheme::Immediate,
            Self::Delayed => RewardScheme::Delayed,
        }
    }

    /// The parameter preset of the setting (§2, §9).
    pub fn preset(self) -> Params {
        match self {
            Self::Immediate => Params::immediate_reward(),
            Self::Delayed => Params::delayed_reward(),
        }
    }
}

/// How a reward template is read as Q (§9).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Readout {
    /// The first component (default).
    First,
    /// w1 / (w1 + w2).
    Ratio,
    /// (w1 + 1 − w2) / 2.
    Centroid,
}

/// What a full network does with a new category (§8; `falcon_core::CapacityPolicy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CapacityPolicyArg {
    /// Evict the redundant node of the closest compatible pair, or merge the pattern into its
    /// closest compatible node (default).
    Redundant,
    /// Evict the node of lowest confidence (§8 item 3).
    Confidence,
    /// Drop the pattern (the reference code).
    Refuse,
}

impl CapacityPolicyArg {
    /// The core's policy.
    pub fn policy(self) -> CapacityPolicy {
        match self {
            Self::Redundant => CapacityPolicy::EvictRedundant,
            Self::Confidence => CapacityPolicy::EvictLowestConfidence,
            Self::Refuse => CapacityPolicy::RefuseToLearn,
        }
    }
}

/// Options of the paper's open questions (`docs/algorithm.md` §9), to measure them. The default is the presets'
/// choice for every one.
#[derive(Debug, Clone, Default, Args)]
pub struct OptionArgs {
    /// Discount factor γ (default: 0.9 delayed, 0.5 immediate; the paper prints 0.1 for immediate).
    #[arg(long)]
    pub discount: Option<f32>,
    /// Q readout of a reward template.
    #[arg(long, value_enum)]
    pub readout: Option<Readout>,
    /// Next-state value M after reaching the target (default 1; the textbook value is 0).
    #[arg(long)]
    pub success_value: Option<f32>,
    /// SARSA draws a' for the target only and re-selects at the next step (the reference code).
    #[arg(long)]
    pub independent_sarsa: bool,
    /// Overwrite a node on a perfect state match that fails another channel (the reference code).
    #[arg(long)]
    pub overwrite: bool,
    /// Overwrite a node on a perfect state and action match that fails only the reward channel
    /// (ours): with `--reward-vigilance 1` a node's Q is its latest TD estimate.
    #[arg(long)]
    pub overwrite_state_action: bool,
    /// R-FALCON learns only on terminal steps (the paper's reading of the delayed setting).
    #[arg(long)]
    pub terminal_only: bool,
    /// What a full network does with a new category (default: redundant).
    #[arg(long, value_enum)]
    pub capacity_policy: Option<CapacityPolicyArg>,
    /// Baseline vigilance ρ̄ of the state field (default 0.2): how alike two states must be to
    /// share a category node (the tasks other than the minefield may want a finer grain).
    #[arg(long)]
    pub vigilance: Option<f32>,
    /// ε-greedy decay per trial (default 0.0005: ε falls from 0.5 to its floor 0.005 in 990
    /// trials).
    #[arg(long)]
    pub epsilon_decay: Option<f32>,
    /// Baseline vigilance ρ̄ of the reward field (default 0.5): how close two Q values must be to
    /// share a category node.
    #[arg(long)]
    pub reward_vigilance: Option<f32>,
    /// TD learning rate α of the value estimates (default 0.5).
    #[arg(long)]
    pub td_rate: Option<f32>,
}

impl OptionArgs {
    /// Applies the options that are set to `p`; the others leave it as it is.
    pub fn apply(&self, p: &mut Params) {
        if let Some(d) = self.discount {
            p.td.discount = d;
        }
        if let Some(r) = self.readout {
            p.td.readout = match r {
                Readout::First => QReadout::FirstComponent,
                Readout::Ratio => QReadout::Ratio,
                Readout::Centroid => QReadout::Centroid,
            };
        }
        if let Some(v) = self.success_value {
            p.td.success_value = v;
        }
        if self.independent_sarsa {
            p.td.sarsa = SarsaMode::Independent;
        }
        p.overwrite_on_perfect_state_match |= self.overwrite;
        p.overwrite_on_perfect_state_action_match |= self.overwrite_state_action;
        p.reactive.learn_on_terminal_only |= self.terminal_only;
        if let Some(c) = self.capacity_policy {
            p.on_capacity = c.policy();
        }
        if let Some(v) = self.vigilance {
            p.vigilance[0] = v;
        }
        if let Some(v) = self.reward_vigilance {
            p.vigilance[2] = v;
        }
        if let Some(a) = self.td_rate {
            p.td.learning_rate = a;
        }
        if let (Some(d), Exploration::EpsilonGreedy { decay, .. }) =
            (self.epsilon_decay, &mut p.exploration)
        {
            *decay = d;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_settings_name_their_scheme_and_preset() {
        assert_eq!(Reward::Immediate.scheme(), RewardScheme::Immediate);
        assert_eq!(Reward::Delayed.scheme(), RewardScheme::Delayed);
        assert_eq!(Reward::Immediate.preset(), Params::immediate_reward());
        assert_eq!(Reward::Delayed.preset(), Params::delayed_reward());
        assert_eq!(Reward::Immediate.name(), "immediate");
        assert_eq!(Reward::Delayed.name(), "delayed");
    }

    /// No option changes the preset; each one changes its own parameter and nothing else.
    #[test]
    fn options_change_only_what_they_set() {
        for reward in [Reward::Immediate, Reward::Delayed] {
            let mut p = reward.preset();
            OptionArgs::default().apply(&mut p);
            assert_eq!(p, reward.preset(), "{reward:?}");
        }
        let preset = Params::delayed_reward();
        let with = |options: OptionArgs| {
            let mut p = preset;
            options.apply(&mut p);
            p
        };
        let mut expected = preset;
        expected.td.discount = 0.3;
        expected.td.readout = QReadout::Centroid;
        expected.td.success_value = 0.0;
        expected.td.sarsa = SarsaMode::Independent;
        expected.overwrite_on_perfect_state_match = true;
        expected.overwrite_on_perfect_state_action_match = true;
        expected.reactive.learn_on_terminal_only = true;
        expected.on_capacity = CapacityPolicy::RefuseToLearn;
        expected.vigilance[0] = 0.75;
        expected.vigilance[2] = 0.9;
        expected.td.learning_rate = 0.2;
        expected.exploration = Exploration::EpsilonGreedy {
            start: 0.5,
            decay: 0.002,
            min: 0.005,
        };
        assert_ne!(expected, preset);
        let all = OptionArgs {
            discount: Some(0.3),
            readout: Some(Readout::Centroid),
            success_value: Some(0.0),
            independent_sarsa: true,
            overwrite: true,
            overwrite_state_action: true,
            terminal_only: true,
            capacity_policy: Some(CapacityPolicyArg::Refuse),
            vigilance: Some(0.75),
            epsilon_decay: Some(0.002),
            reward_vigilance: Some(0.9),
            td_rate: Some(0.2),
        };
        assert_eq!(with(all), expected);
        for (readout, q) in [
            (Readout::First, QReadout::FirstComponent),
            (Readout::Ratio, QReadout::Ratio),
            (Readout::Centroid, QReadout::Centroid),
        ] {
            let mut expected = preset;
            expected.td.readout = q;
            let options = OptionArgs {
                readout: Some(readout),
                ..OptionArgs::default()
            };
            assert_eq!(with(options), expected, "{readout:?}");
        }
        for (arg, policy) in [
            (CapacityPolicyArg::Redundant, CapacityPolicy::EvictRedundant),
            (
                CapacityPolicyArg::Confidence,
                CapacityPolicy::EvictLowestConfidence,
            ),
            (CapacityPolicyArg::Refuse, CapacityPolicy::RefuseToLearn),
        ] {
            let mut expected = preset;
            expected.on_capacity = policy;
            let options = OptionArgs {
                capacity_policy: Some(arg),
                ..OptionArgs::default()
            };
            assert_eq!(with(options), expected, "{arg:?}");
        }
    }
}
