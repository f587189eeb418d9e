//! The FALCON agents on the minefield: one wrapper per kind, a TD-FALCON and an R-FALCON one, at
//! any number type and capacity. `run` trains them (through [`Learner`]), `eval` plays them
//! greedily and `inspect` reads their nodes (through [`FalconAgent`]).
//!
//! [`new`] builds a fresh agent of an [`AgentSpec`], [`load`] the agent a snapshot holds; both
//! reach the generic types through the capacity menu ([`crate::agents::instantiate`]). [`valid`]
//! and [`next_of`] translate the minefield's observations and steps into the core's inputs.

use falcon_core::snapshot::SnapshotKind;
use falcon_core::{
    ActionSet, Falcon, LearnOutcome, Next, Params, RFalcon, Scalar, SnapshotError, TdFalcon,
    TdStats,
};
use minefield::{ACTIONS, Observation, Outcome, STATE_DIM, Step};
use rand_pcg::Pcg32;

use crate::agents::{AgentSpec, Instantiate, ScalarKind, instantiate};
use crate::learner::{Learner, LearnerStats};

/// The moves valid in `observation`, as the core's action set.
pub fn valid(observation: &Observation) -> ActionSet {
    ActionSet::from_mask(u32::from(observation.valid))
}

/// What came after a minefield step, as TD-FALCON's [`Next`]: the target is a success, a mine a
/// failure, a timeout a truncation (the next state bootstraps), anything else a continuation.
pub fn next_of(step: &Step) -> Next<'_> {
    let obs = &step.observation;
    match step.outcome {
        Some(Outcome::Target) => Next::Success,
        Some(Outcome::Mine) => Next::Failure,
        Some(Outcome::Timeout) => Next::Truncated {
            state: &obs.state,
            valid: valid(obs),
        },
        None => Next::Continue {
            state: &obs.state,
            valid: valid(obs),
        },
    }
}

/// One committed category node, as `f32`.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeView {
    /// The state template (sonar readings, their complements, the one-hot bearing).
    pub state: Vec<f32>,
    /// The action template.
    pub action: Vec<f32>,
    /// The reward template (w1, w2): the node has learned Q values in [w1, 1 − w2].
    pub reward: [f32; 2],
    /// The confidence.
    pub confidence: f32,
    /// The step at which it last learned.
    pub last_used: u32,
}

/// A FALCON agent of the minefield's shape, of any number type and capacity: a [`Learner`] for
/// training, and what greedy play and a description need.
pub trait FalconAgent: Learner {
    /// Starts a trial (R-FALCON's r_{t−1}); fails on a reward outside [0, 1].
    fn start_trial(&mut self, start_reward: f32) -> Result<(), falcon_core::Error>;
    /// The agent's greedy move: no exploration, no learning. R-FALCON's choice is its policy
    /// (the best action of the winning node, spec §5), so for it this is its `act`.
    fn act_greedy(
        &mut self,
        observation: &Observation,
        rng: &mut Pcg32,
    ) -> Result<usize, falcon_core::Error>;
    /// The committed nodes.
    fn nodes(&self) -> Vec<NodeView>;
    /// The network's counters.
    fn network_stats(&self) -> falcon_core::Stats;
    /// A TD agent's counters and ε (`None` for R-FALCON).
    fn td_state(&self) -> Option<(TdStats, f32)>;
}

/// A fresh agent of `spec` (a FALCON kind), or `None` if its capacity is not on the menu.
pub fn new(spec: &AgentSpec) -> Option<Box<dyn FalconAgent>> {
    debug_assert!(spec.kind.is_falcon(), "{:?} is a baseline", spec.kind);
    instantiate(spec.scalar, spec.capacity, Fresh(spec))
}

/// The agent of kind `kind` that the snapshot `bytes` holds, at number type `scalar` and capacity
/// `capacity`; `None` if the capacity is not on the menu. A bare network (`SnapshotKind::Network`)
/// is loaded as R-FALCON, which refuses it.
pub fn load(
    scalar: ScalarKind,
    capacity: usize,
    kind: SnapshotKind,
    bytes: &[u8],
) -> Option<Result<Box<dyn FalconAgent>, SnapshotError>> {
    instantiate(scalar, capacity, Loaded { kind, bytes })
}

/// [`new`] at the menu's types.
struct Fresh<'a>(&'a AgentSpec);

impl Instantiate for Fresh<'_> {
    type Output = Box<dyn FalconAgent>;

    fn run<S: Scalar + Send + 'static, const CAP: usize>(self) -> Self::Output {
        let spec = self.0;
        match spec.kind.td_rule() {
            None => Box::new(Reactive::<S, CAP> {
                agent: Box::new(RFalcon::new(&spec.config)),
                merges: 0,
            }),
            Some(rule) => {
                let mut params: Params = *spec.config.params();
                params.td.rule = rule;
                let config = params.check().expect("the rule does not affect validity");
                Box::new(Td::<S, CAP> {
                    agent: Box::new(TdFalcon::new(&config)),
                    merges: 0,
                })
            }
        }
    }
}

/// [`load`] at the menu's types.
struct Loaded<'a> {
    kind: SnapshotKind,
    bytes: &'a [u8],
}

impl Instantiate for Loaded<'_> {
    type Output = Result<Box<dyn FalconAgent>, SnapshotError>;

    fn run<S: Scalar + Send + 'static, const CAP: usize>(self) -> Self::Output {
        Ok(match self.kind {
            SnapshotKind::TdFalcon => Box::new(Td::<S, CAP> {
                agent: Box::new(TdFalcon::load(self.bytes)?),
                merges: 0,
            }),
            SnapshotKind::RFalcon | SnapshotKind::Network => Box::new(Reactive::<S, CAP> {
                agent: Box::new(RFalcon::load(self.bytes)?),
                merges: 0,
            }),
        })
    }
}

/// A TD-FALCON agent and the number of patterns its capacity policy merged.
struct Td<S: Scalar, const CAP: usize> {
    agent: Box<TdFalcon<S, STATE_DIM, ACTIONS, CAP>>,
    merges: u32,
}

impl<S: Scalar + Send, const CAP: usize> Learner for Td<S, CAP> {
    fn begin_trial(&mut self, _start_reward: f32) {}

    fn act(&mut self, observation: &Observation, rng: &mut Pcg32) -> usize {
        self.agent
            .act(&observation.state, valid(observation), rng)
            .expect("the minefield gives valid input")
    }

    fn learn(&mut self, step: &Step, rng: &mut Pcg32) {
        let next = next_of(step);
        let report = self
            .agent
            .learn(step.reward, next, rng)
            .expect("the minefield gives valid input");
        if let LearnOutcome::Merged { .. } = report.outcome {
            self.merges = self.merges.saturating_add(1);
        }
    }

    fn end_trial(&mut self) {
        self.agent.end_trial();
    }

    fn stats(&self) -> LearnerStats {
        network_stats(self.agent.network(), self.agent.stats().clamps, self.merges)
    }

    fn snapshot(&self) -> Result<Option<Vec<u8>>, SnapshotError> {
        snapshot_bytes(self.agent.snapshot_len(), |buf| {
            Ok(self.agent.save(buf)?.len())
        })
    }
}

impl<S: Scalar + Send, const CAP: usize> FalconAgent for Td<S, CAP> {
    fn start_trial(&mut self, _start_reward: f32) -> Result<(), falcon_core::Error> {
        Ok(())
    }

    fn act_greedy(
        &mut self,
        observation: &Observation,
        rng: &mut Pcg32,
    ) -> Result<usize, falcon_core::Error> {
        self.agent
            .act_greedy(&observation.state, valid(observation), rng)
    }

    fn nodes(&self) -> Vec<NodeView> {
        views(self.agent.network())
    }

    fn network_stats(&self) -> falcon_core::Stats {
        self.agent.network().stats()
    }

    fn td_state(&self) -> Option<(TdStats, f32)> {
        Some((self.agent.stats(), self.agent.epsilon()))
    }
}

/// An R-FALCON agent and the number of patterns its capacity policy merged.
struct Reactive<S: Scalar, const CAP: usize> {
    agent: Box<RFalcon<S, STATE_DIM, ACTIONS, CAP>>,
    merges: u32,
}

impl<S: Scalar + Send, const CAP: usize> Learner for Reactive<S, CAP> {
    fn begin_trial(&mut self, start_reward: f32) {
        self.agent
            .begin_trial(start_reward)
            .expect("rewards lie in [0, 1]");
    }

    fn act(&mut self, observation: &Observation, rng: &mut Pcg32) -> usize {
        self.agent
            .act(&observation.state, valid(observation), rng)
            .expect("the minefield gives valid input")
    }

    fn learn(&mut self, step: &Step, _rng: &mut Pcg32) {
        let report = self
            .agent
            .learn(step.reward, step.terminated)
            .expect("rewards lie in [0, 1]");
        if let Some(LearnOutcome::Merged { .. }) = report.outcome {
            self.merges = self.merges.saturating_add(1);
        }
    }

    fn end_trial(&mut self) {}

    fn stats(&self) -> LearnerStats {
        network_stats(self.agent.network(), 0, self.merges)
    }

    fn snapshot(&self) -> Result<Option<Vec<u8>>, SnapshotError> {
        snapshot_bytes(self.agent.snapshot_len(), |buf| {
            Ok(self.agent.save(buf)?.len())
        })
    }
}

impl<S: Scalar + Send, const CAP: usize> FalconAgent for Reactive<S, CAP> {
    fn start_trial(&mut self, start_reward: f32) -> Result<(), falcon_core::Error> {
        self.agent.begin_trial(start_reward)
    }

    fn act_greedy(
        &mut self,
        observation: &Observation,
        rng: &mut Pcg32,
    ) -> Result<usize, falcon_core::Error> {
        self.agent.act(&observation.state, valid(observation), rng)
    }

    fn nodes(&self) -> Vec<NodeView> {
        views(self.agent.network())
    }

    fn network_stats(&self) -> falcon_core::Stats {
        self.agent.network().stats()
    }

    fn td_state(&self) -> Option<(TdStats, f32)> {
        None
    }
}

/// The committed nodes of `net`, as `f32`.
fn views<S: Scalar, const CAP: usize>(net: &Falcon<S, STATE_DIM, ACTIONS, CAP>) -> Vec<NodeView> {
    net.categories()
        .iter()
        .map(|n| NodeView {
            state: n.state_template().iter().map(|v| v.to_f32()).collect(),
            action: n.action_template().iter().map(|v| v.to_f32()).collect(),
            reward: n.reward_template().map(S::to_f32),
            confidence: n.confidence().to_f32(),
            last_used: n.last_used(),
        })
        .collect()
}

/// The counters of a FALCON agent's network, with its clamp events and merges.
fn network_stats<S: Scalar, const CAP: usize>(
    net: &Falcon<S, STATE_DIM, ACTIONS, CAP>,
    clamps: u32,
    merges: u32,
) -> LearnerStats {
    LearnerStats {
        nodes: net.len(),
        evictions: net.stats().evictions,
        drops: net.stats().drops,
        clamps,
        merges,
    }
}

/// A snapshot of at most `len` bytes, written by `save` (which returns the bytes written).
fn snapshot_bytes(
    len: usize,
    save: impl FnOnce(&mut [u8]) -> Result<usize, SnapshotError>,
) -> Result<Option<Vec<u8>>, SnapshotError> {
    let mut buf = vec![0; len];
    let n = save(&mut buf)?;
    buf.truncate(n);
    Ok(Some(buf))
}
