//! The tasks the simulator runs: the minefield of the paper and the standard control tasks of
//! Gymnasium, all behind `falcon_tasks::env::Env`, and what the runner needs of a task beyond
//! that trait ([`Task`]).
//!
//! [`TaskKind`] names a task on the command line (`--task`); [`TaskSpec`] is one with its
//! configuration (the minefield's field); [`TaskKind::shape`] is the state length and the
//! number of actions, which the FALCON agents have in their types (the capacity menu of
//! `crate::agents` is per task).
//!
//! This module imports none of the crate's modules.

use falcon_tasks::env::Env;
use falcon_tasks::minefield::{BEARINGS, Config as FieldConfig, Minefield, SONARS};

/// A task of the simulator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum TaskKind {
    /// The minefield navigation task of the paper (`docs/algorithm.md` §7).
    #[default]
    Minefield,
}

impl TaskKind {
    /// Every task, the minefield first.
    pub const ALL: [TaskKind; 1] = [Self::Minefield];

    /// The name on the command line and in the JSON documents.
    pub fn name(self) -> &'static str {
        match self {
            Self::Minefield => "minefield",
        }
    }

    /// The state length and the number of actions of FALCON's fields.
    pub fn shape(self) -> (usize, usize) {
        match self {
            Self::Minefield => (Minefield::STATE_DIM, Minefield::ACTIONS),
        }
    }

    /// The optimum of a discrete task (value iteration on its transition table); `None` for the
    /// tasks without a finite model.
    pub fn optimum(self) -> Option<Optimum> {
        match self {
            Self::Minefield => None,
        }
    }

    /// How the baselines read the encoded state ([`Inputs`]).
    pub fn inputs(self) -> Inputs {
        match self {
            Self::Minefield => Inputs::Minefield,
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
}

impl Inputs {
    /// The number of values a network reads ([`Inputs::write`]).
    pub fn count(self) -> usize {
        match self {
            Self::Minefield => SONARS + BEARINGS,
        }
    }

    /// Writes the network's state inputs of the encoded `state` into `out[..self.count()]`.
    pub fn write(self, state: &[f32], out: &mut [f64]) {
        match self {
            Self::Minefield => {
                for (i, v) in out[..self.count()].iter_mut().enumerate() {
                    let src = if i < SONARS { i } else { i + SONARS };
                    *v = f64::from(state[src]);
                }
            }
        }
    }
}

/// The best a policy can do on a discrete task, from value iteration on its transition table.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Optimum {
    /// The optimal expected return of an episode.
    pub mean_return: f64,
    /// The optimal success probability of an episode.
    pub success: f64,
}

/// A task with its configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TaskSpec {
    /// The minefield with this field.
    Minefield(FieldConfig),
}

impl TaskSpec {
    /// Which task.
    pub fn kind(&self) -> TaskKind {
        match self {
            Self::Minefield(_) => TaskKind::Minefield,
        }
    }

    /// The spec of a task without configuration; `None` for the minefield, which has a field.
    pub fn of(kind: TaskKind) -> Option<Self> {
        match kind {
            TaskKind::Minefield => None,
        }
    }

    /// The minefield's field, if this is the minefield.
    pub fn field(&self) -> Option<&FieldConfig> {
        match self {
            Self::Minefield(field) => Some(field),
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
    fn start_reward(&self) -> f32;
    /// The length of the shortest path of the episode, for the normalized step (`None`: the task
    /// has none).
    fn shortest_distance(&self) -> Option<u16>;
}

impl Task for Minefield {
    fn start_reward(&self) -> f32 {
        self.current_reward()
    }

    fn shortest_distance(&self) -> Option<u16> {
        Some(Minefield::shortest_distance(self))
    }
}

/// Builds the environment of `spec` from `seed` and runs `f` on it (the task types differ, so
/// the code that plays them is generic: [`WithTask`]). This is the one place that lists each
/// task's type with its shape.
pub fn with_task<F: WithTask>(spec: &TaskSpec, seed: u64, f: F) -> F::Output {
    match spec {
        TaskSpec::Minefield(field) => f
            .run::<Minefield, { Minefield::STATE_DIM }, { Minefield::ACTIONS }>(
                Minefield::new(*field, seed).expect("the field config was validated"),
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
}
