//! The tasks the simulator runs: the minefield of the paper and four of Gymnasium's standard
//! tasks, all behind `falcon_tasks::env::Env`, and what the runner needs of a task beyond that
//! trait ([`Task`]).
//!
//! [`TaskKind`] names a task on the command line (`--task`); [`TaskSpec`] is one with its
//! configuration (the minefield's field); [`TaskKind::shape`] is the state length and the
//! number of actions, which the FALCON agents have in their types (the capacity menu of
//! `crate::agents` is per task). [`with_task`] is the one place that turns a spec into its
//! environment type.
//!
//! | `--task` | environment | state values | actions | step limit |
//! |---|---|---|---|---|
//! | `minefield` | the paper's (`falcon_tasks::minefield`) | 18 | 5 | 30 |
//! | `cartpole` | `CartPole-v1` | 8 (4 complement coded) | 2 | 500 |
//! | `mountain-car` | `MountainCar-v0` | 4 (2 complement coded) | 3 | 200 |
//! | `cliff-walking` | `CliffWalking-v1` | 48 (one-hot) | 4 | [`CLIFF_STEP_LIMIT`] (Gymnasium: none) |
//! | `frozen-lake-4` | `FrozenLake-v1`, slippery | 16 (one-hot) | 4 | 100 |
//! | `frozen-lake-8` | `FrozenLake8x8-v1`, slippery | 64 (one-hot) | 4 | 200 |
//!
//! This module imports none of the crate's modules.

use falcon_tasks::cartpole::CartPole;
use falcon_tasks::cliff_walking::CliffWalking;
use falcon_tasks::env::Env;
use falcon_tasks::frozen_lake::{FrozenLake4, FrozenLake8};
use falcon_tasks::minefield::{BEARINGS, Config as FieldConfig, Minefield, SONARS};
use falcon_tasks::mountain_car::MountainCar;
pub use falcon_tasks::optimal::Optimum;

/// The step limit of the simulator's cliff walk. Gymnasium's `CliffWalking-v1` has none, and a
/// greedy policy that walks in a circle would never end an episode: the simulator truncates
/// after this many steps (a truncation bootstraps, so the values the learners estimate are the
/// task's). A uniformly random walk needs about 4,000 steps to reach the goal, so early
/// episodes still explore the whole grid.
pub const CLIFF_STEP_LIMIT: u32 = 10_000;

/// A task of the simulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, clap::ValueEnum, serde::Serialize)]
pub enum TaskKind {
    /// The minefield navigation task of the paper (`docs/algorithm.md` §7).
    #[default]
    #[serde(rename = "minefield")]
    Minefield,
    /// Gymnasium's `CartPole-v1`: keep a pole upright for 500 steps.
    #[serde(rename = "cartpole")]
    Cartpole,
    /// Gymnasium's `MountainCar-v0`: drive an underpowered car up a hill in 200 steps.
    #[serde(rename = "mountain-car")]
    MountainCar,
    /// Gymnasium's `CliffWalking-v1`: walk along a cliff to the goal.
    #[serde(rename = "cliff-walking")]
    CliffWalking,
    /// Gymnasium's `FrozenLake-v1` (4 x 4, slippery).
    #[value(name = "frozen-lake-4")]
    #[serde(rename = "frozen-lake-4")]
    FrozenLake4,
    /// Gymnasium's `FrozenLake8x8-v1` (8 x 8, slippery).
    #[value(name = "frozen-lake-8")]
    #[serde(rename = "frozen-lake-8")]
    FrozenLake8,
}

impl TaskKind {
    /// Every task, the minefield first.
    pub const ALL: [TaskKind; 6] = [
        Self::Minefield,
        Self::Cartpole,
        Self::MountainCar,
        Self::CliffWalking,
        Self::FrozenLake4,
        Self::FrozenLake8,
    ];

    /// The name on the command line and in the JSON documents.
    pub fn name(self) -> &'static str {
        match self {
            Self::Minefield => "minefield",
            Self::Cartpole => "cartpole",
            Self::MountainCar => "mountain-car",
            Self::CliffWalking => "cliff-walking",
            Self::FrozenLake4 => "frozen-lake-4",
            Self::FrozenLake8 => "frozen-lake-8",
        }
    }

    /// The state length and the number of actions of FALCON's fields.
    pub fn shape(self) -> (usize, usize) {
        match self {
            Self::Minefield => (Minefield::STATE_DIM, Minefield::ACTIONS),
            Self::Cartpole => (CartPole::STATE_DIM, CartPole::ACTIONS),
            Self::MountainCar => (MountainCar::STATE_DIM, MountainCar::ACTIONS),
            Self::CliffWalking => (CliffWalking::STATE_DIM, CliffWalking::ACTIONS),
            Self::FrozenLake4 => (FrozenLake4::STATE_DIM, FrozenLake4::ACTIONS),
            Self::FrozenLake8 => (FrozenLake8::STATE_DIM, FrozenLake8::ACTIONS),
        }
    }

    /// The optimum of a discrete task within its step limit, from its transition table
    /// (`falcon_tasks::optimal`); `None` for the tasks without a finite model.
    pub fn optimum(self) -> Option<Optimum> {
        match self {
            Self::Minefield | Self::Cartpole | Self::MountainCar => None,
            Self::CliffWalking => Some(cliff_walking().optimum()),
            Self::FrozenLake4 => Some(FrozenLake4::new_4x4(0).optimum()),
            Self::FrozenLake8 => Some(FrozenLake8::new_8x8(0).optimum()),
        }
    }

    /// How the baselines read the encoded state ([`Inputs`]).
    pub fn inputs(self) -> Inputs {
        match self {
            Self::Minefield => Inputs::Minefield,
            Self::Cartpole => Inputs::Box {
                values: 4,
                bins: 10,
            },
            Self::MountainCar => Inputs::Box {
                values: 2,
                bins: 20,
            },
            Self::CliffWalking | Self::FrozenLake4 | Self::FrozenLake8 => Inputs::Discrete {
                states: self.shape().0,
            },
        }
    }
}

/// How a baseline reads a task's encoded state: which values carry the information, and how a
/// table discretizes them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inputs {
    /// The minefield: 5 sonar readings (the complements dropped, TNN08 §VI-D: "the sonar
    /// signals are not complement coded") and the 8-value one-hot bearing.
    Minefield,
    /// A complement-coded `Box` of `values` values: a network reads the scaled values `x_i`
    /// (the complements dropped); a table cuts each into `bins` equal bins of `[0, 1]`
    /// (CartPole 10 per value over the encoding's bounds, 10^4 states; MountainCar 20, 400
    /// states).
    Box {
        /// The values before complement coding.
        values: usize,
        /// Bins per value of a table.
        bins: usize,
    },
    /// A one-hot `Discrete` state: a network reads the one-hot vector, a table the index.
    Discrete {
        /// The number of states.
        states: usize,
    },
}

impl Inputs {
    /// The number of values a network reads ([`Inputs::write`]).
    pub fn count(self) -> usize {
        match self {
            Self::Minefield => SONARS + BEARINGS,
            Self::Box { values, .. } => values,
            Self::Discrete { states } => states,
        }
    }

    /// Writes the network's state inputs of the encoded `state` into `out[..self.count()]`.
    pub fn write(self, state: &[f32], out: &mut [f64]) {
        let n = self.count();
        match self {
            Self::Minefield => {
                for (i, v) in out[..n].iter_mut().enumerate() {
                    let src = if i < SONARS { i } else { i + SONARS };
                    *v = f64::from(state[src]);
                }
            }
            Self::Box { .. } | Self::Discrete { .. } => {
                for (v, &s) in out[..n].iter_mut().zip(state) {
                    *v = f64::from(s);
                }
            }
        }
    }
}

/// A task with its configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TaskSpec {
    /// The minefield with this field.
    Minefield(FieldConfig),
    /// `CartPole-v1`.
    Cartpole,
    /// `MountainCar-v0`.
    MountainCar,
    /// `CliffWalking-v1` with [`CLIFF_STEP_LIMIT`].
    CliffWalking,
    /// `FrozenLake-v1`, 4 x 4.
    FrozenLake4,
    /// `FrozenLake8x8-v1`.
    FrozenLake8,
}

impl TaskSpec {
    /// The spec of `kind`; the minefield has the paper's field with the reward scheme
    /// `reward`.
    pub fn of(kind: TaskKind, reward: falcon_tasks::minefield::RewardScheme) -> Self {
        match kind {
            TaskKind::Minefield => Self::Minefield(FieldConfig {
                reward,
                ..FieldConfig::PAPER
            }),
            TaskKind::Cartpole => Self::Cartpole,
            TaskKind::MountainCar => Self::MountainCar,
            TaskKind::CliffWalking => Self::CliffWalking,
            TaskKind::FrozenLake4 => Self::FrozenLake4,
            TaskKind::FrozenLake8 => Self::FrozenLake8,
        }
    }

    /// Which task.
    pub fn kind(&self) -> TaskKind {
        match self {
            Self::Minefield(_) => TaskKind::Minefield,
            Self::Cartpole => TaskKind::Cartpole,
            Self::MountainCar => TaskKind::MountainCar,
            Self::CliffWalking => TaskKind::CliffWalking,
            Self::FrozenLake4 => TaskKind::FrozenLake4,
            Self::FrozenLake8 => TaskKind::FrozenLake8,
        }
    }

    /// The minefield's field, if this is the minefield.
    pub fn field(&self) -> Option<&FieldConfig> {
        match self {
            Self::Minefield(field) => Some(field),
            _ => None,
        }
    }
}

/// What the runner needs of a task beyond [`Env`]: the start reward of R-FALCON and the
/// minefield's normalized step.
///
/// Every task is an `Env` whose encoding, FALCON reward and success are its own (each task
/// module of `falcon_tasks` documents them).
pub trait Task: Env + Send + Clone {
    /// R-FALCON's r_{t−1} at the start of an episode: the reward value of the start state.
    fn start_reward(&self) -> f32 {
        0.0
    }
    /// The length of the shortest path of the episode, for the normalized step (`None`: the task
    /// has none).
    fn shortest_distance(&self) -> Option<u16> {
        None
    }
}

impl Task for Minefield {
    fn start_reward(&self) -> f32 {
        self.current_reward()
    }

    fn shortest_distance(&self) -> Option<u16> {
        Some(Minefield::shortest_distance(self))
    }
}

impl Task for CartPole {}
impl Task for MountainCar {}
impl Task for CliffWalking {}
impl Task for FrozenLake4 {}
impl Task for FrozenLake8 {}

/// The simulator's cliff walk: Gymnasium's with [`CLIFF_STEP_LIMIT`].
fn cliff_walking() -> CliffWalking {
    CliffWalking::with_step_limit(CLIFF_STEP_LIMIT)
}

/// Builds the environment of `spec` from `seed` and runs `f` on it (the task types differ, so
/// the code that plays them is generic: [`WithTask`]). This is the one place that lists each
/// task's type with its shape.
pub fn with_task<F: WithTask>(spec: &TaskSpec, seed: u64, f: F) -> F::Output {
    match *spec {
        TaskSpec::Minefield(field) => f
            .run::<Minefield, { Minefield::STATE_DIM }, { Minefield::ACTIONS }>(
                Minefield::new(field, seed).expect("the field config was validated"),
            ),
        TaskSpec::Cartpole => {
            f.run::<CartPole, { CartPole::STATE_DIM }, { CartPole::ACTIONS }>(CartPole::new(seed))
        }
        TaskSpec::MountainCar => f
            .run::<MountainCar, { MountainCar::STATE_DIM }, { MountainCar::ACTIONS }>(
                MountainCar::new(seed),
            ),
        TaskSpec::CliffWalking => f
            .run::<CliffWalking, { CliffWalking::STATE_DIM }, { CliffWalking::ACTIONS }>(
                cliff_walking(),
            ),
        TaskSpec::FrozenLake4 => f
            .run::<FrozenLake4, { FrozenLake4::STATE_DIM }, { FrozenLake4::ACTIONS }>(
                FrozenLake4::new_4x4(seed),
            ),
        TaskSpec::FrozenLake8 => f
            .run::<FrozenLake8, { FrozenLake8::STATE_DIM }, { FrozenLake8::ACTIONS }>(
                FrozenLake8::new_8x8(seed),
            ),
    }
}

/// Code generic over the task type, which [`with_task`] runs on the environment a
/// [`TaskSpec`] names, with the task's shape as constants: `D = T::STATE_DIM` and
/// `A = T::ACTIONS` (for code that needs them in types, such as a FALCON agent's).
pub trait WithTask {
    /// What the code returns.
    type Output;
    /// Runs the code on `env`.
    fn run<T: Task, const D: usize, const A: usize>(self, env: T) -> Self::Output;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minefield_inputs_drop_the_complements() {
        let env = Minefield::new(FieldConfig::default(), 9).unwrap();
        let obs = env.observation();
        let mut x = [7.0; 14];
        Inputs::Minefield.write(&obs.state, &mut x);
        for (xi, si) in x.iter().zip(&obs.state[..SONARS]) {
            assert_eq!(*xi, f64::from(*si));
        }
        let b = obs.relative_bearing().unwrap() as usize;
        for i in 0..BEARINGS {
            assert_eq!(x[SONARS + i], if i == b { 1.0 } else { 0.0 });
        }
        assert_eq!(x[13], 7.0);
        assert_eq!(Inputs::Minefield.count(), 13);
    }

    /// A box's network inputs are the scaled values, a discrete state's its one-hot code.
    #[test]
    fn box_and_discrete_inputs() {
        let state = [0.25, 0.5, 0.75, 0.5];
        let mut x = [9.0; 3];
        Inputs::Box { values: 2, bins: 4 }.write(&state, &mut x);
        assert_eq!(x, [0.25, 0.5, 9.0]);
        Inputs::Discrete { states: 3 }.write(&[0.0, 1.0, 0.0], &mut x);
        assert_eq!(x, [0.0, 1.0, 0.0]);
        assert_eq!(Inputs::Box { values: 2, bins: 4 }.count(), 2);
        assert_eq!(Inputs::Discrete { states: 3 }.count(), 3);
    }

    /// Each task's spec builds the environment of its shape; the names are the command line's.
    #[test]
    fn every_task_builds_its_environment() {
        struct Shape;
        impl WithTask for Shape {
            type Output = (usize, usize, usize, usize);
            fn run<T: Task, const D: usize, const A: usize>(self, _env: T) -> Self::Output {
                (D, A, T::STATE_DIM, T::ACTIONS)
            }
        }
        let shapes = [(18, 5), (8, 2), (4, 3), (48, 4), (16, 4), (64, 4)];
        for (kind, (d, a)) in TaskKind::ALL.into_iter().zip(shapes) {
            let spec = TaskSpec::of(kind, falcon_tasks::minefield::RewardScheme::Delayed);
            assert_eq!(spec.kind(), kind);
            assert_eq!(with_task(&spec, 1, Shape), (d, a, d, a), "{kind:?}");
            assert_eq!(kind.shape(), (d, a));
            assert_eq!(
                <TaskKind as clap::ValueEnum>::from_str(kind.name(), false),
                Ok(kind)
            );
            assert_eq!(
                serde_json::to_value(kind).unwrap(),
                serde_json::json!(kind.name())
            );
            assert_eq!(spec.field().is_some(), kind == TaskKind::Minefield);
        }
    }

    /// The discrete tasks' optima within their step limits: the cliff's shortest safe path, and
    /// FrozenLake's success probabilities (Gymnasium's registry comments give 0.74 and 0.91).
    #[test]
    fn the_discrete_tasks_have_an_optimum() {
        let cliff = TaskKind::CliffWalking.optimum().unwrap();
        assert_eq!((cliff.expected_return, cliff.success), (-13.0, 1.0));
        let four = TaskKind::FrozenLake4.optimum().unwrap();
        assert!((four.success - 0.7442).abs() < 1e-4, "{four:?}");
        assert_eq!(four.expected_return, four.success);
        let eight = TaskKind::FrozenLake8.optimum().unwrap();
        assert!((eight.success - 0.9132).abs() < 1e-4, "{eight:?}");
        for kind in [
            TaskKind::Minefield,
            TaskKind::Cartpole,
            TaskKind::MountainCar,
        ] {
            assert!(kind.optimum().is_none());
        }
    }
}
