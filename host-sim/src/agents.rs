//! What the simulator can run: the agents, their number types, the capacity menu, and the
//! specification (`AgentSpec`) of one learner.
//!
//! The FALCON agents of `falcon-core` have their number type and capacity in the type
//! (`TdFalcon<f32, 18, 5, CAP>`), so the command line picks one of a menu of compiled pairs:
//! [`ScalarKind`] times [`CAPACITIES`]. [`instantiate`] is that menu, the one place that turns a
//! runtime pair into the generic instantiation; code that needs the types implements
//! [`Instantiate`]. Building a learner from an [`AgentSpec`] is `crate::experiment::build`;
//! loading one from a snapshot, `crate::persist::load_agent`.
//!
//! This module imports none of the crate's modules.

use falcon_core::{Config, Scalar, TdRule};
use fixed::types::I16F16;

/// The agents of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AgentKind {
    /// R-FALCON, the reactive model (§5).
    R,
    /// Q-FALCON: threshold Q-learning.
    Q,
    /// BQ-FALCON: bounded Q-learning.
    Bq,
    /// S-FALCON: threshold SARSA.
    S,
    /// BS-FALCON: bounded SARSA.
    Bs,
    /// BP-Q: Q-learning with an 18-36-1 backpropagation network (§7.6; module `baselines`).
    Bpq,
    /// Direct NDP (Si et al.), action-dependent heuristic dynamic programming
    /// (module `baselines`).
    Ndp,
    /// Tabular Q-learning over quantized sonar readings and the bearing (module `baselines`).
    Tabular,
}

impl AgentKind {
    /// All five FALCON agents, in the paper's order.
    pub const ALL: [AgentKind; 5] = [Self::R, Self::Q, Self::Bq, Self::S, Self::Bs];

    /// The baselines: BP-Q and direct NDP (the paper's) and tabular Q-learning.
    pub const BASELINES: [AgentKind; 3] = [Self::Bpq, Self::Ndp, Self::Tabular];

    /// Whether this is one of the five FALCON agents (not a baseline).
    pub fn is_falcon(self) -> bool {
        Self::ALL.contains(&self)
    }

    /// The paper's name (R-FALCON, BQ-FALCON, ...).
    pub fn paper_name(self) -> &'static str {
        match self {
            Self::R => "R-FALCON",
            Self::Q => "Q-FALCON",
            Self::Bq => "BQ-FALCON",
            Self::S => "S-FALCON",
            Self::Bs => "BS-FALCON",
            Self::Bpq => "BP-Q",
            Self::Ndp => "Direct NDP",
            Self::Tabular => "Tabular Q",
        }
    }

    /// The TD rule, for the TD-FALCON agents (`None` for R-FALCON and the baselines).
    pub fn td_rule(self) -> Option<TdRule> {
        match self {
            Self::R | Self::Bpq | Self::Ndp | Self::Tabular => None,
            Self::Q => Some(TdRule::QLearning),
            Self::Bq => Some(TdRule::BoundedQLearning),
            Self::S => Some(TdRule::Sarsa),
            Self::Bs => Some(TdRule::BoundedSarsa),
        }
    }
}

/// The number type of the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ScalarKind {
    /// 32-bit IEEE floating point.
    #[default]
    F32,
    /// `I16F16` fixed point (falcon-core's `fixed` feature).
    Fixed,
}

/// The default capacity: above what the unconstrained networks reach in the paper's protocol
/// (3000 trials), so that the default runs are unconstrained (the node counts are in
/// `docs/capacity.md`).
pub const DEFAULT_CAPACITY: usize = 8192;

/// What to build: the agent, its validated parameters and the capacity.
#[derive(Debug, Clone, Copy)]
pub struct AgentSpec {
    /// Which agent.
    pub kind: AgentKind,
    /// The parameters (the TD rule is taken from `kind`).
    pub config: Config,
    /// The capacity, one of [`CAPACITIES`].
    pub capacity: usize,
    /// The number type.
    pub scalar: ScalarKind,
}

/// Code generic over the network's number type and capacity, which [`instantiate`] runs at the
/// types a runtime ([`ScalarKind`], capacity) pair names.
///
/// ```
/// use falcon_core::Scalar;
/// use host_sim::agents::{Instantiate, ScalarKind, instantiate};
///
/// /// The name of the scalar and the capacity, as the types see them.
/// struct Probe;
///
/// impl Instantiate for Probe {
///     type Output = (&'static str, usize);
///     fn run<S: Scalar + Send + 'static, const CAP: usize>(self) -> Self::Output {
///         (S::NAME, CAP)
///     }
/// }
///
/// assert_eq!(instantiate(ScalarKind::Fixed, 64, Probe), Some(("I16F16", 64)));
/// assert_eq!(instantiate(ScalarKind::F32, 65, Probe), None);
/// ```
pub trait Instantiate {
    /// What the code returns.
    type Output;
    /// Runs the code with number type `S` and capacity `CAP`.
    fn run<S: Scalar + Send + 'static, const CAP: usize>(self) -> Self::Output;
}

/// Runs `f` with the number type `scalar` names and the capacity `capacity`; `None` (and `f`
/// does not run) if `capacity` is not one of [`CAPACITIES`].
pub fn instantiate<F: Instantiate>(scalar: ScalarKind, capacity: usize, f: F) -> Option<F::Output> {
    match scalar {
        ScalarKind::F32 => at_capacity::<f32, F>(capacity, f),
        ScalarKind::Fixed => at_capacity::<I16F16, F>(capacity, f),
    }
}

/// The menu: writes [`CAPACITIES`] and the match of [`at_capacity`] from one list.
macro_rules! capacity_menu {
    ($($cap:literal),+) => {
        /// The compiled capacities (maximum committed nodes) the simulator offers, smallest first.
        pub const CAPACITIES: [usize; [$($cap),+].len()] = [$($cap),+];

        /// Runs `f` at scalar `S` and capacity `capacity`, if it is on the menu.
        fn at_capacity<S: Scalar + Send + 'static, F: Instantiate>(
            capacity: usize,
            f: F,
        ) -> Option<F::Output> {
            match capacity {
                $($cap => Some(f.run::<S, $cap>()),)+
                _ => None,
            }
        }
    };
}

capacity_menu!(16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192);

#[cfg(test)]
mod tests {
    use super::*;

    struct Probe;

    impl Instantiate for Probe {
        type Output = (&'static str, usize);
        fn run<S: Scalar + Send + 'static, const CAP: usize>(self) -> Self::Output {
            (S::NAME, CAP)
        }
    }

    /// The paper's names, and which agents are FALCON's.
    #[test]
    fn the_agents_of_the_paper() {
        let names = [
            (AgentKind::R, "R-FALCON"),
            (AgentKind::Q, "Q-FALCON"),
            (AgentKind::Bq, "BQ-FALCON"),
            (AgentKind::S, "S-FALCON"),
            (AgentKind::Bs, "BS-FALCON"),
            (AgentKind::Bpq, "BP-Q"),
            (AgentKind::Ndp, "Direct NDP"),
            (AgentKind::Tabular, "Tabular Q"),
        ];
        for (kind, name) in names {
            assert_eq!(kind.paper_name(), name);
            assert_eq!(kind.is_falcon(), name.ends_with("-FALCON"), "{name}");
        }
    }

    /// Every capacity of the menu runs at exactly that capacity and the scalar asked for; no
    /// other capacity runs.
    #[test]
    fn the_menu_is_the_capacities() {
        for (scalar, name) in [(ScalarKind::F32, "f32"), (ScalarKind::Fixed, "I16F16")] {
            for capacity in 0..=CAPACITIES[CAPACITIES.len() - 1] + 1 {
                let expected = CAPACITIES.contains(&capacity).then_some((name, capacity));
                assert_eq!(instantiate(scalar, capacity, Probe), expected, "{capacity}");
            }
        }
        assert!(CAPACITIES.windows(2).all(|w| w[0] < w[1]));
        assert!(CAPACITIES.contains(&DEFAULT_CAPACITY));
    }
}
