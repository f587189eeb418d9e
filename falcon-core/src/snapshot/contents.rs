//! Reading a snapshot of any shape without a Rust type for it: the counters, the agent's state
//! and the committed nodes, for tools that describe snapshots (a host's `inspect`, a device's
//! log of what it restored).
//!
//! [`contents`] runs every check of [`super::inspect`] first, so the nodes it yields are the
//! ones a `load` would build, value for value (as the `f32` each equals).

use super::read::{Reader, parse};
use super::write::Tail;
use super::{SnapshotError, SnapshotInfo};
use crate::network::Stats;
use crate::td::TdStats;

/// Everything a checked snapshot holds, read without a type of its shape ([`contents`]).
#[derive(Debug, Clone)]
pub struct Contents<'a> {
    /// What [`super::inspect`] reports.
    pub info: SnapshotInfo,
    /// The network's counters.
    pub stats: Stats,
    /// The state of the agent around the network.
    pub agent: AgentState,
    nodes: Reader<'a>,
}

/// The state a snapshot keeps of the agent around its network (field 12 of the format).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum AgentState {
    /// A bare network: nothing.
    Network,
    /// A TD-FALCON agent.
    Td {
        /// The exploration rate ε.
        epsilon: f32,
        /// Its counters.
        stats: TdStats,
        /// The action SARSA chose for the next step, if one is kept.
        next_action: Option<usize>,
    },
    /// An R-FALCON agent.
    Reactive {
        /// The reward of the previous step, r_{t−1}.
        previous_reward: f32,
    },
}

/// Checks a snapshot completely, as [`super::inspect`] does, and gives all it holds.
///
/// ```
/// use falcon_core::snapshot::{self, AgentState};
/// use falcon_core::{ActionSet, Next, Params, Snapshot, TdFalcon};
/// use rand_core::SeedableRng;
///
/// let mut agent = TdFalcon::<f32, 2, 2, 8>::new(&Params::delayed_reward().check().unwrap());
/// let mut rng = rand_pcg::Pcg32::seed_from_u64(1);
/// agent.act(&[0.25, 0.75], ActionSet::all(2), &mut rng).unwrap();
/// agent.learn(1.0, Next::Success, &mut rng).unwrap();
/// let mut buf = [0u8; 512];
/// let contents = snapshot::contents(agent.save(&mut buf).unwrap()).unwrap();
/// assert!(matches!(contents.agent, AgentState::Td { .. }));
/// let node = contents.nodes().next().unwrap();
/// assert_eq!(node.state().collect::<Vec<f32>>(), [0.25, 0.75]);
/// assert_eq!(node.action().filter(|&v| v == 1.0).count(), 1);
/// assert_eq!(contents.nodes().count(), contents.info.nodes);
/// ```
pub fn contents(bytes: &[u8]) -> Result<Contents<'_>, SnapshotError> {
    let parsed = parse(bytes)?;
    let agent = match parsed.tail {
        Tail::None => AgentState::Network,
        Tail::Td(t) => AgentState::Td {
            epsilon: t.epsilon,
            stats: TdStats {
                steps: t.steps,
                trials: t.trials,
                clamps: t.clamps,
            },
            next_action: t.next_action.map(usize::from),
        },
        Tail::Reactive(previous_reward) => AgentState::Reactive { previous_reward },
    };
    Ok(Contents {
        info: parsed.info,
        stats: parsed.stats,
        agent,
        nodes: parsed.nodes,
    })
}

impl<'a> Contents<'a> {
    /// The committed nodes, in index order.
    pub fn nodes(&self) -> Nodes<'a> {
        Nodes {
            rest: self.nodes,
            left: self.info.nodes,
            state: self.info.state,
            action: self.info.action,
        }
    }
}

/// The committed nodes of a snapshot ([`Contents::nodes`]).
#[derive(Debug, Clone)]
pub struct Nodes<'a> {
    rest: Reader<'a>,
    left: usize,
    state: usize,
    action: usize,
}

impl<'a> Iterator for Nodes<'a> {
    type Item = SavedNode<'a>;

    fn next(&mut self) -> Option<SavedNode<'a>> {
        self.left = self.left.checked_sub(1)?;
        let start = self.rest;
        // The snapshot passed every check: these reads succeed.
        for _ in 0..self.state + self.action {
            self.rest.take::<f32>().ok()?;
        }
        let reward = [self.rest.take().ok()?, self.rest.take().ok()?];
        let confidence = self.rest.take().ok()?;
        let last_used = self.rest.take().ok()?;
        Some(SavedNode {
            start,
            state: self.state,
            action: self.action,
            reward,
            confidence,
            last_used,
        })
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}

/// One committed node of a snapshot: its templates, confidence and last-used step.
#[derive(Debug, Clone)]
pub struct SavedNode<'a> {
    start: Reader<'a>,
    state: usize,
    action: usize,
    /// The reward template (w₁, w₂): the node has learned values in [w₁, 1 − w₂].
    pub reward: [f32; 2],
    /// The confidence.
    pub confidence: f32,
    /// The step at which it last learned.
    pub last_used: u32,
}

impl<'a> SavedNode<'a> {
    /// The state template, `STATE` values.
    pub fn state(&self) -> Values<'a> {
        Values {
            rest: self.start,
            left: self.state,
        }
    }

    /// The action template, `ACTION` values.
    pub fn action(&self) -> Values<'a> {
        let mut rest = self.start;
        for _ in 0..self.state {
            let _ = rest.take::<f32>();
        }
        Values {
            rest,
            left: self.action,
        }
    }
}

/// The values of one template of a [`SavedNode`].
#[derive(Debug, Clone)]
pub struct Values<'a> {
    rest: Reader<'a>,
    left: usize,
}

impl Iterator for Values<'_> {
    type Item = f32;

    fn next(&mut self) -> Option<f32> {
        self.left = self.left.checked_sub(1)?;
        self.rest.take().ok()
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.left, Some(self.left))
    }
}

impl ExactSizeIterator for Nodes<'_> {}
impl ExactSizeIterator for Values<'_> {}
