//! Snapshots: save a learned network or agent as bytes and load it back, safely (feature
//! `serde`).
//!
//! A device that learns in the field keeps what it learned across power cycles by writing a
//! snapshot to flash; a network trained on a host is flashed into firmware the same way. The
//! bytes come back from flash or a radio, so they are **untrusted**: [`Snapshot::load`] (for
//! [`Falcon`], [`TdFalcon`] and [`RFalcon`]) and [`inspect`] check everything and return a
//! typed [`SnapshotError`]; they never panic and never build a network from bytes that failed
//! a check. One implementation, the [`Snapshot`] trait, serves the three kinds.
//! A loaded object behaves exactly as the saved one: the same decisions, bit for bit (the
//! inverse choice denominators are recomputed from the templates, by the same code that computes
//! them while learning).
//!
//! ```
//! use falcon_core::{ActionSet, Next, Params, Snapshot, TdFalcon};
//! use rand_core::SeedableRng;
//!
//! type Agent = TdFalcon<f32, 4, 2, 16>;
//! let mut agent = Agent::new(&Params::delayed_reward().check().unwrap());
//! let mut rng = rand_pcg::Pcg32::seed_from_u64(3);
//! let s = [0.3, 0.7, 1.0, 0.0];
//! agent.act(&s, ActionSet::all(2), &mut rng).unwrap();
//! agent.learn(1.0, Next::Success, &mut rng).unwrap();
//!
//! // A buffer of the worst-case size for this type; firmware can make it a `static`.
//! let mut buf = [0u8; Agent::MAX_SNAPSHOT_LEN];
//! let bytes = agent.save(&mut buf).unwrap();
//! let loaded = Agent::load(bytes).unwrap();
//! assert_eq!(loaded.q_values(&s, ActionSet::all(2)), agent.q_values(&s, ActionSet::all(2)));
//!
//! // Any corruption is detected.
//! bytes[20] ^= 0x04;
//! assert!(Agent::load(bytes).is_err());
//! ```
//!
//! # Byte format, version 1
//!
//! A snapshot is a sequence of [postcard](https://docs.rs/postcard) values: unsigned integers
//! are LEB128 varints (7 bits per byte, low bits first), `f32` is 4 bytes little endian, `bool`
//! is one byte 0 or 1, `Option` is a byte 0 (none) or 1 followed by the value, an enum is its
//! variant index as a varint followed by the variant's fields, and `[u8; 4]` is 4 raw bytes.
//! The fields, in order:
//!
//! | # | field | encoding | value |
//! |---|---|---|---|
//! | 1 | magic | `[u8; 4]` | `"FLCN"` = `46 4C 43 4E` ([`MAGIC`]) |
//! | 2 | format version | `u16` varint | 1 ([`FORMAT_VERSION`]) |
//! | 3 | length | `u32` varint | the number of bytes of fields 4-12 (the *body*) |
//! | 4 | kind | `u8` | 0 a [`Falcon`] network, 1 a [`TdFalcon`] agent, 2 an [`RFalcon`] agent ([`SnapshotKind`]) |
//! | 5 | scalar | `u8` | 0 `f32`, 1 `I16F16` ([`ScalarKind`]) |
//! | 6 | state width | `u32` varint | `STATE` |
//! | 7 | action width | `u32` varint | `ACTION` |
//! | 8 | capacity | `u32` varint | `CAP` of the saved network |
//! | 9 | parameters | see below | the [`Params`] the object runs with |
//! | 10 | clock, evictions, drops, pruned, overwrites | 5 × `u32` varint | [`Falcon::clock`] and [`Falcon::stats`] |
//! | 11 | node count n, then n nodes | `u32` varint; per node `STATE + ACTION + 2` template values (state, action, reward) and the confidence as `f32`, then the last-used step as a `u32` varint | the committed nodes in index order |
//! | 12 | agent state | by kind | 0: nothing; 1: ε `f32`, steps, trials and clamp events as 3 × `u32` varint, the kept SARSA action as `Option<u8>`; 2: r_{t−1} `f32` |
//! | 13 | CRC | `[u8; 4]` | CRC-32/ISO-HDLC (the zlib / PNG CRC) of fields 1-12, little endian |
//!
//! The parameters (field 9), in order: `choice`, `learning_rate`, `contribution`, `vigilance`,
//! `prediction_vigilance` (5 × `[f32; 3]`); `match_tracking` `f32`;
//! the overwrite options (enum: 0 neither, 1 `overwrite_on_perfect_state_match`, 2
//! `overwrite_on_perfect_state_action_match`, 3 both; 0 and 1 are the `bool` of format 1's
//! first snapshots, which had only the first); the confidence `initial`, `reinforce`,
//! `penalize`, `decay`, `prune_threshold` (5 × `f32`); `on_capacity` (enum: 0
//! `EvictLowestConfidence`, 1 `RefuseToLearn`, 2 `EvictRedundant`); `input_policy` (0
//! `Reject`, 1 `Clamp`); the TD `rule` (0 `QLearning`, 1 `BoundedQLearning`, 2 `Sarsa`, 3
//! `BoundedSarsa`), `learning_rate`, `discount`, `initial_q` (3 × `f32`), `readout` (0
//! `FirstComponent`, 1 `Ratio`, 2 `Centroid`), `success_value`, `failure_value` (2 × `f32`),
//! `sarsa` (0 `OnPolicy`, 1 `Independent`), `immediate_reward_as_q` `bool`; `exploration` (0
//! `EpsilonGreedy` followed by `start`, `decay`, `min` as `f32`, 1 `Greedy`, 2 `Softmax`
//! followed by `temperature`); the reactive `contribution` `[f32; 3]`,
//! `learn_on_terminal_only` and `random_ties` (2 × `bool`).
//!
//! The parameters are the ones the object computes with, converted back to `f32`: for `f32`
//! they are the values it was built with; for `I16F16` they are the rounded fixed-point values
//! (exact in `f32`), which convert back to the same fixed-point values. Parts the object does
//! not use (the TD and exploration parameters of a network or of an R-FALCON agent, the
//! reactive options of a network or a TD agent) hold the [`Params::delayed_reward`] preset.
//!
//! Every scalar value of a node is stored as the `f32` it equals; for `I16F16` that is exact
//! (a value k / 2¹⁶ in `[0, 1]` has at most 17 significant bits).
//!
//! The uncommitted node is not stored: it is implicit (all ones), so a loaded network has
//! exactly one, as every network does. No step in progress is stored either: save between
//! steps (after `learn`), as the loaded agent has no pending action. A TD agent's cached state
//! overlaps are not stored; they are recomputed, with the same results, at the first `act`.
//!
//! # Checks, in order
//!
//! 1. the magic tag ([`SnapshotError::BadMagic`]; a cut inside it is
//!    [`SnapshotError::Truncated`]);
//! 2. the version ([`SnapshotError::UnsupportedVersion`]);
//! 3. the length: fewer bytes than announced is [`SnapshotError::Truncated`], more is
//!    [`SnapshotError::Malformed`];
//! 4. the CRC over everything before it ([`SnapshotError::BadCrc`]). CRC-32 detects every error
//!    of up to 3 flipped bits and every burst of up to 32 bits in a snapshot of this size, so
//!    corruption almost always stops here;
//! 5. the body: known kind, scalar and enum tags, no more nodes than the recorded capacity, the
//!    parameters pass [`Params::check`] ([`SnapshotError::InvalidParams`]), every template
//!    value and confidence (and ε, r_{t−1}) is in `[0, 1]` and representable in the recorded
//!    scalar ([`SnapshotError::ValueOutOfRange`]), a kept SARSA action exists, no byte is left
//!    over ([`SnapshotError::Malformed`]);
//! 6. when loading into a type: the kind ([`SnapshotError::KindMismatch`]), the scalar
//!    ([`SnapshotError::ScalarMismatch`]), the widths ([`SnapshotError::ShapeMismatch`]) and the
//!    node count against `CAP` ([`SnapshotError::CapacityExceeded`]).
//!
//! A snapshot loads into any `CAP` that holds its nodes. With the saved capacity the loaded
//! object is identical; with a larger one it decides identically and learns identically until
//! the smaller network would have been full.
//!
//! # Versioning
//!
//! The format is pinned by golden-byte tests (the files in `falcon-core/tests/golden/`). Any change to the
//! bytes written for the same object (a field added, removed or reordered, an enum tag
//! renumbered, an encoding changed, a new [`Params`] field) needs a new [`FORMAT_VERSION`] and
//! new golden files; a build reads only the versions it knows and rejects others with
//! [`SnapshotError::UnsupportedVersion`]. A new enum variant may keep the version if it takes
//! the next unused tag: every existing snapshot reads as before, and an older build refuses a
//! snapshot that uses the new tag as [`SnapshotError::Malformed`] (`EvictRedundant`, tag 2 of
//! the capacity policy, was added this way). The conversions in this module destructure
//! [`Params`] and match its enums exhaustively, so such a change does not compile until it has
//! been given an encoding.
//!
//! # Sizes
//!
//! [`max_len`] (and [`Snapshot::MAX_SNAPSHOT_LEN`]) bounds the size of any snapshot of a
//! shape, for sizing a static buffer; [`Snapshot::snapshot_len`] gives the exact size of one.
//! For the minefield (18 state values, 5 actions) a node takes 104-109 bytes and the rest at
//! most 222.
//! Where RAM cannot hold the whole snapshot, [`Snapshot::save_with`] streams it to a sink (a flash writer)
//! in small pieces; loading reads a `&[u8]`, which on most microcontrollers can be the flash
//! itself.

mod contents;
mod crc;
mod read;
#[cfg(test)]
mod tests;
mod wire;
mod write;

pub use crate::error::{FORMAT_VERSION, ScalarKind, SnapshotError, SnapshotKind};
use crate::network::Falcon;
use crate::params::Params;
use crate::r_falcon::RFalcon;
use crate::scalar::Scalar;
use crate::td::{TdFalcon, TdStats};
pub use contents::{AgentState, Contents, Nodes, SavedNode, Values, contents};
use read::Parsed;
use wire::TdTail;
use write::{Parts, Sink, Tail};

/// The first four bytes of every snapshot.
pub const MAGIC: [u8; 4] = *b"FLCN";

/// The largest encoded size of the parameters (field 9): 32 `f32` (with ε-greedy's three), 4
/// flags and 6 enum tags below 128.
const PARAMS_MAX_LEN: usize = 32 * 4 + 4 + 6;
/// Magic, version and length at their largest.
const HEADER_MAX_LEN: usize = 4 + 3 + 5;
/// Kind, scalar, widths and capacity at their largest.
const SHAPE_MAX_LEN: usize = 1 + 1 + 3 * 5;
/// Clock, counters and node count at their largest.
const COUNTERS_MAX_LEN: usize = 6 * 5;
/// The largest agent state (a TD agent's).
const TAIL_MAX_LEN: usize = 4 + 3 * 5 + 2;
/// The CRC.
const CRC_LEN: usize = 4;

/// An upper bound of the size in bytes of any snapshot of a network (or agent) with the given
/// widths and capacity; saturates at `usize::MAX`.
///
/// ```
/// // The minefield with room for 64 nodes: 64 · 109 + 222 bytes at most.
/// assert_eq!(falcon_core::snapshot::max_len(18, 5, 64), 7198);
/// ```
pub const fn max_len(state: usize, action: usize, capacity: usize) -> usize {
    let per_node = state
        .saturating_add(action)
        .saturating_add(3)
        .saturating_mul(4)
        .saturating_add(5);
    let fixed =
        HEADER_MAX_LEN + SHAPE_MAX_LEN + PARAMS_MAX_LEN + COUNTERS_MAX_LEN + TAIL_MAX_LEN + CRC_LEN;
    per_node.saturating_mul(capacity).saturating_add(fixed)
}

/// What [`inspect`] reports about a snapshot that passed every check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SnapshotInfo {
    /// The format version.
    pub version: u16,
    /// What the snapshot holds.
    pub kind: SnapshotKind,
    /// The network's number type.
    pub scalar: ScalarKind,
    /// The state width `STATE`.
    pub state: usize,
    /// The action width `ACTION`.
    pub action: usize,
    /// The capacity `CAP` of the saved network.
    pub capacity: usize,
    /// Its committed nodes.
    pub nodes: usize,
    /// The parameters (validated).
    pub params: Params,
    /// The step clock.
    pub clock: u32,
    /// The snapshot's size in bytes.
    pub len: usize,
}

/// Checks a snapshot completely (everything but the match with a Rust type) and reports what it
/// holds: to choose the type to load it into, or to describe it.
///
/// ```
/// use falcon_core::snapshot::{self, ScalarKind, SnapshotKind};
/// use falcon_core::{Falcon, Params, Snapshot};
///
/// let net = Falcon::<f32, 2, 1, 4>::new(&Params::delayed_reward().check().unwrap());
/// let mut buf = [0u8; 512];
/// let bytes = net.save(&mut buf).unwrap();
/// let info = snapshot::inspect(bytes).unwrap();
/// assert_eq!((info.kind, info.scalar), (SnapshotKind::Network, ScalarKind::F32));
/// assert_eq!((info.state, info.action, info.capacity, info.nodes), (2, 1, 4, 0));
/// assert!(snapshot::inspect(&bytes[..10]).is_err());
/// ```
pub fn inspect(bytes: &[u8]) -> Result<SnapshotInfo, SnapshotError> {
    read::parse(bytes).map(|p| p.info)
}

/// The hooks of a type that snapshots, private to the crate (the supertrait of [`Snapshot`]).
pub(crate) trait Saved: Sized {
    /// What a snapshot of the type holds.
    const KIND: SnapshotKind;
    /// The state width, action width and capacity of the type.
    const SHAPE: [usize; 3];
    /// The name of the network's scalar ([`Scalar::NAME`]).
    const SCALAR_NAME: &'static str;
    /// The network's scalar as recorded in a snapshot (`None`: a scalar the format does not
    /// know).
    fn scalar() -> Option<ScalarKind>;
    /// Writes the parameters the object runs with into `p` (field 9).
    fn export_params(&self, p: &mut Params);
    /// Fields 10 and 11: the network's clock, counters and nodes.
    fn write_network(&self, out: &mut Sink<'_>) -> Result<(), SnapshotError>;
    /// Field 12: the agent state.
    fn tail(&self) -> Tail;
    /// Builds the object from a snapshot that passed every check and fits the type.
    fn from_parsed(parsed: &Parsed<'_>) -> Result<Self, SnapshotError>;
}

/// Saving and loading snapshots: implemented by [`Falcon`], [`TdFalcon`] and [`RFalcon`] (the
/// format is in the module docs).
///
/// Save between steps: a step in progress (an `act` not yet followed by `learn`) is not
/// saved, and a loaded agent has none. A TD agent's state passes are not saved either; they
/// are recomputed, with the same results, at the first `act`.
// The hooks stay private to the crate (the lint warns of exactly that).
#[allow(private_bounds)]
pub trait Snapshot: Saved {
    /// An upper bound of the size of a snapshot of this type ([`max_len`]), for sizing a static
    /// buffer.
    const MAX_SNAPSHOT_LEN: usize = max_len(Self::SHAPE[0], Self::SHAPE[1], Self::SHAPE[2]);

    /// The exact size of this object's snapshot in bytes.
    fn snapshot_len(&self) -> usize {
        Parts::of(self).len()
    }

    /// Writes a snapshot into `buf`; returns the written prefix. Fails with
    /// [`SnapshotError::BufferTooSmall`] (and writes nothing useful) if `buf` is shorter than
    /// [`Snapshot::snapshot_len`].
    fn save<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], SnapshotError> {
        Parts::of(self).save(buf)
    }

    /// Streams a snapshot to `write`, in small pieces, in order; returns its size. An error of
    /// `write` (such as [`SnapshotError::WriteFailed`]) ends the save and is returned.
    fn save_with(
        &self,
        mut write: impl FnMut(&[u8]) -> Result<(), SnapshotError>,
    ) -> Result<usize, SnapshotError> {
        Parts::of(self).write(&mut write)
    }

    /// Loads a snapshot, checking everything (see the module docs). An agent runs with the
    /// parameters stored in the snapshot.
    fn load(bytes: &[u8]) -> Result<Self, SnapshotError> {
        let parsed = read::parse(bytes)?;
        parsed.fits::<Self>()?;
        Self::from_parsed(&parsed)
    }
}

/// The agent state a loaded agent needs, or a malformed snapshot.
fn missing_state() -> SnapshotError {
    SnapshotError::Malformed {
        reason: "the agent state is missing",
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Saved
    for Falcon<S, STATE, ACTION, CAP>
{
    const KIND: SnapshotKind = SnapshotKind::Network;
    const SHAPE: [usize; 3] = [STATE, ACTION, CAP];
    const SCALAR_NAME: &'static str = S::NAME;
    fn scalar() -> Option<ScalarKind> {
        ScalarKind::of::<S>()
    }
    fn export_params(&self, p: &mut Params) {
        Falcon::export_params(self, p);
    }
    fn write_network(&self, out: &mut Sink<'_>) -> Result<(), SnapshotError> {
        write::network(self, out)
    }
    fn tail(&self) -> Tail {
        Tail::None
    }
    fn from_parsed(parsed: &Parsed<'_>) -> Result<Self, SnapshotError> {
        parsed.network()
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Snapshot
    for Falcon<S, STATE, ACTION, CAP>
{
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Saved
    for TdFalcon<S, STATE, ACTION, CAP>
{
    const KIND: SnapshotKind = SnapshotKind::TdFalcon;
    const SHAPE: [usize; 3] = [STATE, ACTION, CAP];
    const SCALAR_NAME: &'static str = S::NAME;
    fn scalar() -> Option<ScalarKind> {
        ScalarKind::of::<S>()
    }
    fn export_params(&self, p: &mut Params) {
        TdFalcon::export_params(self, p);
    }
    fn write_network(&self, out: &mut Sink<'_>) -> Result<(), SnapshotError> {
        write::network(self.network(), out)
    }
    fn tail(&self) -> Tail {
        let stats = self.stats();
        Tail::Td(TdTail {
            epsilon: self.epsilon(),
            steps: stats.steps,
            trials: stats.trials,
            clamps: stats.clamps,
            next_action: self.next_action().and_then(|a| u8::try_from(a).ok()),
        })
    }
    fn from_parsed(parsed: &Parsed<'_>) -> Result<Self, SnapshotError> {
        let Tail::Td(t) = parsed.tail else {
            return Err(missing_state());
        };
        let stats = TdStats {
            steps: t.steps,
            trials: t.trials,
            clamps: t.clamps,
        };
        Ok(Self::from_parts(
            &parsed.config,
            parsed.network()?,
            t.epsilon,
            stats,
            t.next_action.map(usize::from),
        ))
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Snapshot
    for TdFalcon<S, STATE, ACTION, CAP>
{
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Saved
    for RFalcon<S, STATE, ACTION, CAP>
{
    const KIND: SnapshotKind = SnapshotKind::RFalcon;
    const SHAPE: [usize; 3] = [STATE, ACTION, CAP];
    const SCALAR_NAME: &'static str = S::NAME;
    fn scalar() -> Option<ScalarKind> {
        ScalarKind::of::<S>()
    }
    fn export_params(&self, p: &mut Params) {
        RFalcon::export_params(self, p);
    }
    fn write_network(&self, out: &mut Sink<'_>) -> Result<(), SnapshotError> {
        write::network(self.network(), out)
    }
    fn tail(&self) -> Tail {
        Tail::Reactive(self.previous_reward())
    }
    fn from_parsed(parsed: &Parsed<'_>) -> Result<Self, SnapshotError> {
        let Tail::Reactive(r) = parsed.tail else {
            return Err(missing_state());
        };
        Ok(Self::from_parts(
            &parsed.config,
            parsed.network()?,
            S::from_f32(r),
        ))
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> Snapshot
    for RFalcon<S, STATE, ACTION, CAP>
{
}
