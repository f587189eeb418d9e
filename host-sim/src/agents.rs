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
//! This module imports only `crate::task`.

use falcon_core::{Config, Scalar, TdRule};
use falcon_tasks::cartpole::CartPole;
use falcon_tasks::cliff_walking::CliffWalking;
use falcon_tasks::env::Env;
use falcon_tasks::frozen_lake::{FrozenLake4, FrozenLake8};
use falcon_tasks::minefield::Minefield;
use falcon_tasks::mountain_car::MountainCar;
use fixed::types::I16F16;

use crate::task::TaskKind;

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

/// What to build: the agent, its validated parameters, the number type and the capacity (the
/// task is the experiment's).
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

/// Code generic over the network's shape, number type and capacity, which [`instantiate`] runs
/// at the types a runtime (task, [`ScalarKind`], capacity) triple names: `D` state values and
/// `A` actions (the task's [`TaskKind::shape`]), number type `S`, capacity `CAP`.
///
/// ```
/// use falcon_core::Scalar;
/// use host_sim::agents::{Instantiate, ScalarKind, instantiate};
/// use host_sim::task::TaskKind;
///
/// /// The shape, the name of the scalar and the capacity, as the types see them.
/// struct Probe;
///
/// impl Instantiate for Probe {
///     type Output = (usize, usize, &'static str, usize);
///     fn run<S: Scalar + Send + 'static, const D: usize, const A: usize, const CAP: usize>(
///         self,
///     ) -> Self::Output {
///         (D, A, S::NAME, CAP)
///     }
/// }
///
/// let minefield = TaskKind::Minefield;
/// assert_eq!(instantiate(minefield, ScalarKind::Fixed, 64, Probe), Some((18, 5, "I16F16", 64)));
/// assert_eq!(instantiate(minefield, ScalarKind::F32, 65, Probe), None);
/// ```
pub trait Instantiate {
    /// What the code returns.
    type Output;
    /// Runs the code with `D` state values, `A` actions, number type `S` and capacity `CAP`.
    fn run<S: Scalar + Send + 'static, const D: usize, const A: usize, const CAP: usize>(
        self,
    ) -> Self::Output;
}

/// Runs `f` at the shape of `task`, the number type `scalar` names and the capacity `capacity`;
/// `None` (and `f` does not run) if `capacity` is not one of the task's [`capacities`].
pub fn instantiate<F: Instantiate>(
    task: TaskKind,
    scalar: ScalarKind,
    capacity: usize,
    f: F,
) -> Option<F::Output> {
    match scalar {
        ScalarKind::F32 => at_capacity::<f32, F>(task, capacity, f),
        ScalarKind::Fixed => at_capacity::<I16F16, F>(task, capacity, f),
    }
}

/// The menu: writes [`CAPACITIES`], [`capacities`] and the match of [`at_capacity`] from one
/// list per task. Every (task, capacity) pair compiles the agents once per number type, so the
/// tasks other than the minefield have a short menu.
macro_rules! capacity_menu {
    ($($task:ident: ($d:expr, $a:expr) [$($cap:literal),+];)+) => {
        /// The compiled capacities (maximum committed nodes) of the minefield, smallest first.
        pub const CAPACITIES: [usize; capacity_menu!(@first_len $([$($cap),+])+)] =
            capacity_menu!(@first $([$($cap),+])+);

        /// The compiled capacities of `task`, smallest first.
        pub fn capacities(task: TaskKind) -> &'static [usize] {
            match task {
                $(TaskKind::$task => &[$($cap),+],)+
            }
        }

        /// [`instantiate`] on the minefield only: for code that runs nowhere else (R-FALCON,
        /// `eval`'s snapshots, `compare`'s lockstep), so that it is compiled for the minefield's
        /// shape alone.
        pub fn instantiate_minefield<F: Instantiate>(
            scalar: ScalarKind,
            capacity: usize,
            f: F,
        ) -> Option<F::Output> {
            fn at<S: Scalar + Send + 'static, F: Instantiate>(
                capacity: usize,
                f: F,
            ) -> Option<F::Output> {
                capacity_menu!(@minefield capacity, f, S, $([$task: ($d, $a) $($cap),+])+)
            }
            match scalar {
                ScalarKind::F32 => at::<f32, F>(capacity, f),
                ScalarKind::Fixed => at::<I16F16, F>(capacity, f),
            }
        }

        /// Runs `f` at scalar `S`, the shape of `task` and capacity `capacity`, if it is on the
        /// menu.
        fn at_capacity<S: Scalar + Send + 'static, F: Instantiate>(
            task: TaskKind,
            capacity: usize,
            f: F,
        ) -> Option<F::Output> {
            match task {
                $(TaskKind::$task => match capacity {
                    $($cap => Some(f.run::<S, { $d }, { $a }, $cap>()),)+
                    _ => None,
                },)+
            }
        }
    };
    (@first [$($cap:literal),+] $($rest:tt)*) => { [$($cap),+] };
    (@minefield $capacity:ident, $f:ident, $s:ty, [Minefield: ($d:expr, $a:expr) $($cap:literal),+] $($rest:tt)*) => {
        match $capacity {
            $($cap => Some($f.run::<$s, { $d }, { $a }, $cap>()),)+
            _ => None,
        }
    };
    (@first_len [$($cap:literal),+] $($rest:tt)*) => { [$($cap),+].len() };
}

capacity_menu! {
    Minefield: (Minefield::STATE_DIM, Minefield::ACTIONS)
        [16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192];
    Cartpole: (CartPole::STATE_DIM, CartPole::ACTIONS) [64, 8192];
    MountainCar: (MountainCar::STATE_DIM, MountainCar::ACTIONS) [64, 8192];
    CliffWalking: (CliffWalking::STATE_DIM, CliffWalking::ACTIONS) [64, 8192];
    FrozenLake4: (FrozenLake4::STATE_DIM, FrozenLake4::ACTIONS) [64, 8192];
    FrozenLake8: (FrozenLake8::STATE_DIM, FrozenLake8::ACTIONS) [64, 8192];
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Probe;

    impl Instantiate for Probe {
        type Output = (usize, usize, &'static str, usize);
        fn run<S: Scalar + Send + 'static, const D: usize, const A: usize, const CAP: usize>(
            self,
        ) -> Self::Output {
            (D, A, S::NAME, CAP)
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

    /// Every capacity of a task's menu runs at exactly that capacity, the task's shape and the
    /// scalar asked for; no other capacity runs. Every menu has the default capacity.
    #[test]
    fn the_menu_is_the_capacities() {
        for task in TaskKind::ALL {
            let menu = capacities(task);
            let (d, a) = task.shape();
            for (scalar, name) in [(ScalarKind::F32, "f32"), (ScalarKind::Fixed, "I16F16")] {
                for capacity in 0..=menu[menu.len() - 1] + 1 {
                    let expected = menu.contains(&capacity).then_some((d, a, name, capacity));
                    assert_eq!(
                        instantiate(task, scalar, capacity, Probe),
                        expected,
                        "{task:?} {capacity}"
                    );
                }
            }
            assert!(menu.windows(2).all(|w| w[0] < w[1]), "{task:?}");
            assert!(menu.contains(&DEFAULT_CAPACITY), "{task:?}");
        }
        assert_eq!(capacities(TaskKind::Minefield), CAPACITIES);
        // The minefield's own entry point is the minefield's menu, and nothing else.
        for scalar in [ScalarKind::F32, ScalarKind::Fixed] {
            for capacity in 0..=CAPACITIES[CAPACITIES.len() - 1] + 1 {
                assert_eq!(
                    instantiate_minefield(scalar, capacity, Probe),
                    instantiate(TaskKind::Minefield, scalar, capacity, Probe),
                    "{capacity}"
                );
            }
        }
    }
}
