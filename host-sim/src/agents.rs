//! The learners the simulator can run, behind one object-safe trait.
//!
//! A [`Learner`] plays the minefield one step at a time. The FALCON agents of `falcon-core` have
//! their capacity in the type (`TdFalcon<f32, 18, 5, CAP>`), so the command line picks one of a
//! menu of compiled capacities ([`CAPACITIES`]); [`build`] turns an [`AgentSpec`] into a boxed
//! learner of the right type.

use falcon_core::Snapshot;
use falcon_core::{
    ActionSet, Config, Falcon, LearnOutcome, Next, Params, RFalcon, Scalar, TdFalcon, TdRule,
};
use fixed::types::I16F16;
use minefield::{ACTIONS, Observation, Outcome, STATE_DIM, Step};
use rand_pcg::Pcg32;

/// The agents of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum AgentKind {
    /// R-FALCON, the reactive model (spec §5).
    R,
    /// Q-FALCON: threshold Q-learning.
    Q,
    /// BQ-FALCON: bounded Q-learning.
    Bq,
    /// S-FALCON: threshold SARSA.
    S,
    /// BS-FALCON: bounded SARSA.
    Bs,
    /// BP-Q: Q-learning with an 18-36-1 backpropagation network (spec §7.6; module `baselines`).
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

/// The compiled capacities (maximum committed nodes) the simulator offers.
pub const CAPACITIES: [usize; 10] = [16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192];

/// The default capacity: above what the unconstrained networks reach in the paper's protocol
/// (3000 trials): 660-980 nodes for TD-FALCON with delayed reward (spec §12), and about 4500 for
/// R-FALCON with delayed reward, whose penalty nodes keep growing (measured).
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

/// Counters a learner reports at the end of a block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct LearnerStats {
    /// Committed category nodes.
    pub nodes: usize,
    /// Nodes evicted so far.
    pub evictions: u32,
    /// Patterns dropped so far.
    pub drops: u32,
    /// Bounded-rule clamp events so far.
    pub clamps: u32,
    /// Patterns merged into a node by the capacity policy so far.
    pub merges: u32,
}

/// A minefield learner, one step at a time.
pub trait Learner: Send {
    /// A trial starts at the current position of `env_reward` value (R-FALCON's r_{t−1}).
    fn begin_trial(&mut self, start_reward: f32);
    /// Chooses a move in `observation`.
    fn act(&mut self, observation: &Observation, rng: &mut Pcg32) -> usize;
    /// Learns from the step the move produced.
    fn learn(&mut self, step: &Step, rng: &mut Pcg32);
    /// A trial ended.
    fn end_trial(&mut self);
    /// Node count and counters.
    fn stats(&self) -> LearnerStats;
    /// A snapshot of what the learner has learned ([`crate::persist`]), if it has a format.
    fn snapshot(&self) -> Result<Option<Vec<u8>>, falcon_core::SnapshotError> {
        Ok(None)
    }
}

/// Builds the learner of `spec`; `None` if the capacity is not in the menu. The baselines
/// ignore the capacity.
pub fn build(spec: &AgentSpec) -> Option<Box<dyn Learner>> {
    if !spec.kind.is_falcon() {
        return crate::baselines::build(spec);
    }
    macro_rules! menu {
        ($($cap:literal),*) => {
            match (spec.scalar, spec.capacity) {
                $((ScalarKind::F32, $cap) => Some(build_with::<f32, $cap>(spec)),)*
                $((ScalarKind::Fixed, $cap) => Some(build_with::<I16F16, $cap>(spec)),)*
                _ => None,
            }
        };
    }
    menu!(16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192)
}

fn build_with<S: Scalar + Send + 'static, const CAP: usize>(spec: &AgentSpec) -> Box<dyn Learner> {
    match spec.kind.td_rule() {
        None => Box::new(Reactive(
            Box::new(RFalcon::<S, STATE_DIM, ACTIONS, CAP>::new(&spec.config)),
            0,
        )),
        Some(rule) => {
            let mut params: Params = *spec.config.params();
            params.td.rule = rule;
            let config = params.check().expect("the rule does not affect validity");
            Box::new(Td(
                Box::new(TdFalcon::<S, STATE_DIM, ACTIONS, CAP>::new(&config)),
                0,
            ))
        }
    }
}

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

/// A TD-FALCON agent and the number of patterns its capacity policy merged.
struct Td<S: Scalar, const CAP: usize>(Box<TdFalcon<S, STATE_DIM, ACTIONS, CAP>>, u32);

impl<S: Scalar + Send, const CAP: usize> Learner for Td<S, CAP> {
    fn begin_trial(&mut self, _start_reward: f32) {}

    fn act(&mut self, observation: &Observation, rng: &mut Pcg32) -> usize {
        self.0
            .act(&observation.state, valid(observation), rng)
            .expect("the minefield gives valid input")
    }

    fn learn(&mut self, step: &Step, rng: &mut Pcg32) {
        let next = next_of(step);
        let report = self
            .0
            .learn(step.reward, next, rng)
            .expect("the minefield gives valid input");
        if let LearnOutcome::Merged { .. } = report.outcome {
            self.1 = self.1.saturating_add(1);
        }
    }

    fn end_trial(&mut self) {
        self.0.end_trial();
    }

    fn stats(&self) -> LearnerStats {
        network_stats(self.0.network(), self.0.stats().clamps, self.1)
    }

    fn snapshot(&self) -> Result<Option<Vec<u8>>, falcon_core::SnapshotError> {
        snapshot_bytes(self.0.snapshot_len(), |buf| Ok(self.0.save(buf)?.len()))
    }
}

/// An R-FALCON agent and the number of patterns its capacity policy merged.
struct Reactive<S: Scalar, const CAP: usize>(Box<RFalcon<S, STATE_DIM, ACTIONS, CAP>>, u32);

impl<S: Scalar + Send, const CAP: usize> Learner for Reactive<S, CAP> {
    fn begin_trial(&mut self, start_reward: f32) {
        self.0
            .begin_trial(start_reward)
            .expect("rewards lie in [0, 1]");
    }

    fn act(&mut self, observation: &Observation, rng: &mut Pcg32) -> usize {
        self.0
            .act(&observation.state, valid(observation), rng)
            .expect("the minefield gives valid input")
    }

    fn learn(&mut self, step: &Step, _rng: &mut Pcg32) {
        let report = self
            .0
            .learn(step.reward, step.terminated)
            .expect("rewards lie in [0, 1]");
        if let Some(LearnOutcome::Merged { .. }) = report.outcome {
            self.1 = self.1.saturating_add(1);
        }
    }

    fn end_trial(&mut self) {}

    fn stats(&self) -> LearnerStats {
        network_stats(self.0.network(), 0, self.1)
    }

    fn snapshot(&self) -> Result<Option<Vec<u8>>, falcon_core::SnapshotError> {
        snapshot_bytes(self.0.snapshot_len(), |buf| Ok(self.0.save(buf)?.len()))
    }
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
    save: impl FnOnce(&mut [u8]) -> Result<usize, falcon_core::SnapshotError>,
) -> Result<Option<Vec<u8>>, falcon_core::SnapshotError> {
    let mut buf = vec![0; len];
    let n = save(&mut buf)?;
    buf.truncate(n);
    Ok(Some(buf))
}
