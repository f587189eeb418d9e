//! Snapshots: save a learned network or agent as bytes and load it back, safely (feature
//! `serde`).
//!
//! A device that learns in the field keeps what it learned across power cycles by writing a
//! snapshot to flash; a network trained on a host is flashed into firmware the same way. The
//! bytes come back from flash or a radio, so they are **untrusted**: [`Falcon::load`],
//! [`TdFalcon::load`], [`RFalcon::load`] and [`inspect`] check everything and return a typed
//! [`SnapshotError`]; they never panic and never build a network from bytes that failed a check.
//! A loaded object behaves exactly as the saved one: the same decisions, bit for bit (the
//! inverse choice denominators are recomputed from the templates, by the same code that computes
//! them while learning).
//!
//! ```
//! use falcon_core::{ActionSet, Next, Params, TdFalcon};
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
//! `overwrite_on_perfect_state_match` `bool`; the confidence `initial`, `reinforce`,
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
//! The format is pinned by golden-byte tests (`falcon-core/tests/golden/`). Any change to the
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
//! [`max_len`] (and `MAX_SNAPSHOT_LEN` on each type) bounds the size of any snapshot of a
//! shape, for sizing a static buffer; `snapshot_len` gives the exact size of one. For the
//! minefield (18 state values, 5 actions) a node takes 104-109 bytes and the rest at most 222.
//! Where RAM cannot hold the whole snapshot, `save_with` streams it to a sink (a flash writer)
//! in small pieces; loading reads a `&[u8]`, which on most microcontrollers can be the flash
//! itself.

use core::fmt;

use serde::{Deserialize, Serialize};

use crate::error::ParamError;
use crate::field::InputPolicy;
use crate::network::{Falcon, Stats};
use crate::params::{
    CapacityPolicy, ConfidenceParams, Config, Exploration, Params, QReadout, ReactiveParams,
    SarsaMode, TdParams, TdRule,
};
use crate::r_falcon::RFalcon;
use crate::scalar::Scalar;
use crate::td::{TdFalcon, TdStats};

/// The first four bytes of every snapshot.
pub const MAGIC: [u8; 4] = *b"FLCN";

/// The format version this build writes (and the only one it reads).
pub const FORMAT_VERSION: u16 = 1;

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

/// What a snapshot holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SnapshotKind {
    /// A bare [`Falcon`] network.
    Network,
    /// A [`TdFalcon`] agent.
    TdFalcon,
    /// An [`RFalcon`] agent.
    RFalcon,
}

impl SnapshotKind {
    /// A readable name.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Network => "FALCON network",
            Self::TdFalcon => "TD-FALCON agent",
            Self::RFalcon => "R-FALCON agent",
        }
    }

    const fn tag(self) -> u8 {
        match self {
            Self::Network => 0,
            Self::TdFalcon => 1,
            Self::RFalcon => 2,
        }
    }

    const fn from_tag(tag: u8) -> Option<Self> {
        match tag {
            0 => Some(Self::Network),
            1 => Some(Self::TdFalcon),
            2 => Some(Self::RFalcon),
            _ => None,
        }
    }
}

impl fmt::Display for SnapshotKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The number type of a saved network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ScalarKind {
    /// `f32`.
    F32,
    /// `fixed::types::I16F16` (feature `fixed`).
    I16F16,
}

impl ScalarKind {
    /// The kind of the scalar `S`, by its [`Scalar::NAME`].
    pub fn of<S: Scalar>() -> Option<Self> {
        match S::NAME.as_bytes() {
            b"f32" => Some(Self::F32),
            b"I16F16" => Some(Self::I16F16),
            _ => None,
        }
    }

    /// The type's name, as [`Scalar::NAME`] spells it.
    pub const fn name(self) -> &'static str {
        match self {
            Self::F32 => "f32",
            Self::I16F16 => "I16F16",
        }
    }

    const fn tag(self) -> u8 {
        match self {
            Self::F32 => 0,
            Self::I16F16 => 1,
        }
    }

    const fn from_tag(tag: u8) -> Option<Self> {
        match tag {
            0 => Some(Self::F32),
            1 => Some(Self::I16F16),
            _ => None,
        }
    }

    /// Whether `v` is in `[0, 1]` and exactly a value of this scalar.
    fn holds_unit(self, v: f32) -> bool {
        if !(0.0..=1.0).contains(&v) {
            return false;
        }
        match self {
            Self::F32 => true,
            // A multiple of 2⁻¹⁶; scaling by a power of two is exact.
            Self::I16F16 => {
                let scaled = v * 65_536.0;
                (scaled as u32) as f32 == scaled
            }
        }
    }
}

impl fmt::Display for ScalarKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a snapshot could not be written or read.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum SnapshotError {
    /// The output buffer of `save` is too small.
    BufferTooSmall {
        /// The snapshot's size.
        needed: usize,
        /// The buffer's size.
        available: usize,
    },
    /// A `save_with` sink refused the bytes (sinks return it on a write failure).
    WriteFailed,
    /// The bytes do not start with [`MAGIC`]: not a snapshot.
    BadMagic,
    /// A format version this build does not read.
    UnsupportedVersion {
        /// The version found.
        found: u16,
    },
    /// The bytes end before the snapshot does.
    Truncated {
        /// The length the header announces (`None` when the cut falls inside the header).
        expected: Option<usize>,
        /// The length given.
        found: usize,
    },
    /// The CRC does not match the bytes: the snapshot is corrupted.
    BadCrc {
        /// The CRC stored in the snapshot.
        stored: u32,
        /// The CRC of the bytes.
        computed: u32,
    },
    /// The snapshot holds another kind of object.
    KindMismatch {
        /// The kind being loaded.
        expected: SnapshotKind,
        /// The kind in the snapshot.
        found: SnapshotKind,
    },
    /// The snapshot's network uses another number type.
    ScalarMismatch {
        /// The scalar of the type being loaded ([`Scalar::NAME`]).
        expected: &'static str,
        /// The scalar in the snapshot.
        found: ScalarKind,
    },
    /// The snapshot's field widths differ from the type's.
    ShapeMismatch {
        /// The type's (state, action) widths.
        expected: [usize; 2],
        /// The snapshot's.
        found: [usize; 2],
    },
    /// The snapshot has more committed nodes than the type's capacity.
    CapacityExceeded {
        /// Nodes in the snapshot.
        nodes: usize,
        /// The type's capacity `CAP`.
        capacity: usize,
    },
    /// A stored value is outside `[0, 1]` (or NaN, or not a value of the recorded scalar).
    ValueOutOfRange {
        /// The node it belongs to (`None` for an agent value: ε or r_{t−1}).
        node: Option<usize>,
        /// The value.
        value: f32,
    },
    /// The stored parameters fail [`Params::check`] (on `save`: the object's parameters,
    /// converted back to `f32`, would).
    InvalidParams(ParamError),
    /// The bytes are not a well-formed snapshot (an unknown tag, a field running past the end,
    /// bytes left over, ...).
    Malformed {
        /// What is wrong.
        reason: &'static str,
    },
}

impl fmt::Display for SnapshotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::BufferTooSmall { needed, available } => write!(
                f,
                "snapshot buffer too small: {needed} bytes needed, {available} available"
            ),
            Self::WriteFailed => f.write_str("writing the snapshot failed"),
            Self::BadMagic => f.write_str("not a FALCON snapshot (bad magic tag)"),
            Self::UnsupportedVersion { found } => write!(
                f,
                "unsupported snapshot format version {found} (this build reads version \
                 {FORMAT_VERSION})"
            ),
            Self::Truncated {
                expected: Some(expected),
                found,
            } => write!(f, "snapshot truncated: {found} bytes of {expected}"),
            Self::Truncated {
                expected: None,
                found,
            } => write!(f, "snapshot truncated: {found} bytes end inside the header"),
            Self::BadCrc { stored, computed } => write!(
                f,
                "snapshot corrupted: CRC mismatch (stored {stored:#010x}, computed \
                 {computed:#010x})"
            ),
            Self::KindMismatch { expected, found } => {
                write!(f, "snapshot holds a {found}, not a {expected}")
            }
            Self::ScalarMismatch { expected, found } => {
                write!(f, "snapshot network computes in {found}, not in {expected}")
            }
            Self::ShapeMismatch { expected, found } => write!(
                f,
                "snapshot has {} state and {} action values, the network takes {} and {}",
                found[0], found[1], expected[0], expected[1]
            ),
            Self::CapacityExceeded { nodes, capacity } => write!(
                f,
                "snapshot has {nodes} nodes, more than the capacity {capacity}"
            ),
            Self::ValueOutOfRange {
                node: Some(node),
                value,
            } => write!(
                f,
                "snapshot node {node} holds {value}, not a valid value in [0, 1]"
            ),
            Self::ValueOutOfRange { node: None, value } => write!(
                f,
                "snapshot agent state holds {value}, not a valid value in [0, 1]"
            ),
            Self::InvalidParams(e) => write!(f, "snapshot parameters are invalid: {e}"),
            Self::Malformed { reason } => write!(f, "snapshot malformed: {reason}"),
        }
    }
}

impl core::error::Error for SnapshotError {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Self::InvalidParams(e) => Some(e),
            _ => None,
        }
    }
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
/// use falcon_core::{Falcon, Params};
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
    parse(bytes).map(|p| p.info)
}

// ---------------------------------------------------------------------------------------------
// CRC-32
// ---------------------------------------------------------------------------------------------

/// CRC-32/ISO-HDLC (reflected polynomial 0xEDB88320, initial value and final XOR 0xFFFFFFFF),
/// four bits at a time from a 16-entry table (64 bytes of flash).
#[derive(Debug, Clone, Copy)]
struct Crc32(u32);

/// The CRC of each nibble value, computed at compile time.
const CRC_NIBBLES: [u32; 16] = {
    let mut table = [0u32; 16];
    let mut n = 0;
    while n < 16 {
        let mut crc = n as u32;
        let mut bit = 0;
        while bit < 4 {
            crc = if crc & 1 == 1 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
            bit += 1;
        }
        table[n] = crc;
        n += 1;
    }
    table
};

impl Crc32 {
    const fn new() -> Self {
        Self(0xFFFF_FFFF)
    }

    fn update(&mut self, bytes: &[u8]) {
        let nibble = |crc: u32| (crc >> 4) ^ CRC_NIBBLES[(crc & 0xF) as usize];
        let mut crc = self.0;
        for &b in bytes {
            crc = nibble(nibble(crc ^ u32::from(b)));
        }
        self.0 = crc;
    }

    const fn finish(self) -> u32 {
        !self.0
    }
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = Crc32::new();
    c.update(bytes);
    c.finish()
}

// ---------------------------------------------------------------------------------------------
// Wire types: private mirrors of the public ones, so that the format does not move when a
// public type is reordered.
// ---------------------------------------------------------------------------------------------

#[derive(Serialize, Deserialize)]
struct Shape {
    kind: u8,
    scalar: u8,
    state: u32,
    action: u32,
    capacity: u32,
}

#[derive(Serialize, Deserialize)]
struct Counters {
    clock: u32,
    evictions: u32,
    drops: u32,
    pruned: u32,
    overwrites: u32,
    nodes: u32,
}

#[derive(Clone, Copy, Serialize, Deserialize)]
struct TdTail {
    epsilon: f32,
    steps: u32,
    trials: u32,
    clamps: u32,
    next_action: Option<u8>,
}

#[derive(Serialize, Deserialize)]
enum CapacityWire {
    EvictLowestConfidence,
    RefuseToLearn,
    EvictRedundant,
}

#[derive(Serialize, Deserialize)]
enum InputPolicyWire {
    Reject,
    Clamp,
}

#[derive(Serialize, Deserialize)]
enum RuleWire {
    QLearning,
    BoundedQLearning,
    Sarsa,
    BoundedSarsa,
}

#[derive(Serialize, Deserialize)]
enum ReadoutWire {
    FirstComponent,
    Ratio,
    Centroid,
}

#[derive(Serialize, Deserialize)]
enum SarsaWire {
    OnPolicy,
    Independent,
}

#[derive(Serialize, Deserialize)]
enum ExplorationWire {
    EpsilonGreedy { start: f32, decay: f32, min: f32 },
    Greedy,
    Softmax { temperature: f32 },
}

#[derive(Serialize, Deserialize)]
struct ParamsWire {
    choice: [f32; 3],
    learning_rate: [f32; 3],
    contribution: [f32; 3],
    vigilance: [f32; 3],
    prediction_vigilance: [f32; 3],
    match_tracking: f32,
    overwrite_on_perfect_state_match: bool,
    confidence: [f32; 5],
    on_capacity: CapacityWire,
    input_policy: InputPolicyWire,
    td_rule: RuleWire,
    td_learning_rate: f32,
    td_discount: f32,
    td_initial_q: f32,
    td_readout: ReadoutWire,
    td_success_value: f32,
    td_failure_value: f32,
    td_sarsa: SarsaWire,
    td_immediate_reward_as_q: bool,
    exploration: ExplorationWire,
    reactive_contribution: [f32; 3],
    reactive_learn_on_terminal_only: bool,
    reactive_random_ties: bool,
}

impl From<&Params> for ParamsWire {
    fn from(p: &Params) -> Self {
        let Params {
            choice,
            learning_rate,
            contribution,
            vigilance,
            prediction_vigilance,
            match_tracking,
            overwrite_on_perfect_state_match,
            confidence,
            on_capacity,
            input_policy,
            td,
            exploration,
            reactive,
        } = *p;
        let ConfidenceParams {
            initial,
            reinforce,
            penalize,
            decay,
            prune_threshold,
        } = confidence;
        let TdParams {
            rule,
            learning_rate: td_learning_rate,
            discount,
            initial_q,
            readout,
            success_value,
            failure_value,
            sarsa,
            immediate_reward_as_q,
        } = td;
        let ReactiveParams {
            contribution: reactive_contribution,
            learn_on_terminal_only,
            random_ties,
        } = reactive;
        Self {
            choice,
            learning_rate,
            contribution,
            vigilance,
            prediction_vigilance,
            match_tracking,
            overwrite_on_perfect_state_match,
            confidence: [initial, reinforce, penalize, decay, prune_threshold],
            on_capacity: match on_capacity {
                CapacityPolicy::EvictLowestConfidence => CapacityWire::EvictLowestConfidence,
                CapacityPolicy::RefuseToLearn => CapacityWire::RefuseToLearn,
                CapacityPolicy::EvictRedundant => CapacityWire::EvictRedundant,
            },
            input_policy: match input_policy {
                InputPolicy::Reject => InputPolicyWire::Reject,
                InputPolicy::Clamp => InputPolicyWire::Clamp,
            },
            td_rule: match rule {
                TdRule::QLearning => RuleWire::QLearning,
                TdRule::BoundedQLearning => RuleWire::BoundedQLearning,
                TdRule::Sarsa => RuleWire::Sarsa,
                TdRule::BoundedSarsa => RuleWire::BoundedSarsa,
            },
            td_learning_rate,
            td_discount: discount,
            td_initial_q: initial_q,
            td_readout: match readout {
                QReadout::FirstComponent => ReadoutWire::FirstComponent,
                QReadout::Ratio => ReadoutWire::Ratio,
                QReadout::Centroid => ReadoutWire::Centroid,
            },
            td_success_value: success_value,
            td_failure_value: failure_value,
            td_sarsa: match sarsa {
                SarsaMode::OnPolicy => SarsaWire::OnPolicy,
                SarsaMode::Independent => SarsaWire::Independent,
            },
            td_immediate_reward_as_q: immediate_reward_as_q,
            exploration: match exploration {
                Exploration::EpsilonGreedy { start, decay, min } => {
                    ExplorationWire::EpsilonGreedy { start, decay, min }
                }
                Exploration::Greedy => ExplorationWire::Greedy,
                Exploration::Softmax { temperature } => ExplorationWire::Softmax { temperature },
            },
            reactive_contribution,
            reactive_learn_on_terminal_only: learn_on_terminal_only,
            reactive_random_ties: random_ties,
        }
    }
}

impl From<ParamsWire> for Params {
    fn from(w: ParamsWire) -> Self {
        let [initial, reinforce, penalize, decay, prune_threshold] = w.confidence;
        Self {
            choice: w.choice,
            learning_rate: w.learning_rate,
            contribution: w.contribution,
            vigilance: w.vigilance,
            prediction_vigilance: w.prediction_vigilance,
            match_tracking: w.match_tracking,
            overwrite_on_perfect_state_match: w.overwrite_on_perfect_state_match,
            confidence: ConfidenceParams {
                initial,
                reinforce,
                penalize,
                decay,
                prune_threshold,
            },
            on_capacity: match w.on_capacity {
                CapacityWire::EvictLowestConfidence => CapacityPolicy::EvictLowestConfidence,
                CapacityWire::RefuseToLearn => CapacityPolicy::RefuseToLearn,
                CapacityWire::EvictRedundant => CapacityPolicy::EvictRedundant,
            },
            input_policy: match w.input_policy {
                InputPolicyWire::Reject => InputPolicy::Reject,
                InputPolicyWire::Clamp => InputPolicy::Clamp,
            },
            td: TdParams {
                rule: match w.td_rule {
                    RuleWire::QLearning => TdRule::QLearning,
                    RuleWire::BoundedQLearning => TdRule::BoundedQLearning,
                    RuleWire::Sarsa => TdRule::Sarsa,
                    RuleWire::BoundedSarsa => TdRule::BoundedSarsa,
                },
                learning_rate: w.td_learning_rate,
                discount: w.td_discount,
                initial_q: w.td_initial_q,
                readout: match w.td_readout {
                    ReadoutWire::FirstComponent => QReadout::FirstComponent,
                    ReadoutWire::Ratio => QReadout::Ratio,
                    ReadoutWire::Centroid => QReadout::Centroid,
                },
                success_value: w.td_success_value,
                failure_value: w.td_failure_value,
                sarsa: match w.td_sarsa {
                    SarsaWire::OnPolicy => SarsaMode::OnPolicy,
                    SarsaWire::Independent => SarsaMode::Independent,
                },
                immediate_reward_as_q: w.td_immediate_reward_as_q,
            },
            exploration: match w.exploration {
                ExplorationWire::EpsilonGreedy { start, decay, min } => {
                    Exploration::EpsilonGreedy { start, decay, min }
                }
                ExplorationWire::Greedy => Exploration::Greedy,
                ExplorationWire::Softmax { temperature } => Exploration::Softmax { temperature },
            },
            reactive: ReactiveParams {
                contribution: w.reactive_contribution,
                learn_on_terminal_only: w.reactive_learn_on_terminal_only,
                random_ties: w.reactive_random_ties,
            },
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

/// Where encoded bytes go: a caller's sink, with a running CRC and byte count.
struct Sink<'w> {
    write: &'w mut dyn FnMut(&[u8]) -> Result<(), SnapshotError>,
    crc: Crc32,
    len: usize,
    error: Option<SnapshotError>,
}

impl<'w> Sink<'w> {
    fn new(write: &'w mut dyn FnMut(&[u8]) -> Result<(), SnapshotError>) -> Self {
        Self {
            write,
            crc: Crc32::new(),
            len: 0,
            error: None,
        }
    }

    fn bytes(&mut self, bytes: &[u8]) -> Result<(), SnapshotError> {
        if let Some(e) = self.error {
            return Err(e);
        }
        self.crc.update(bytes);
        self.len = self.len.saturating_add(bytes.len());
        (self.write)(bytes).inspect_err(|&e| self.error = Some(e))
    }

    /// Appends the postcard encoding of `value`.
    fn put<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), SnapshotError> {
        match postcard::serialize_with_flavor(value, Flavor(self)) {
            Ok(()) => Ok(()),
            Err(_) => Err(self.error.unwrap_or(SnapshotError::WriteFailed)),
        }
    }
}

/// A postcard flavor that forwards to a [`Sink`].
struct Flavor<'s, 'w>(&'s mut Sink<'w>);

impl postcard::ser_flavors::Flavor for Flavor<'_, '_> {
    type Output = ();

    fn try_extend(&mut self, data: &[u8]) -> postcard::Result<()> {
        self.0
            .bytes(data)
            .map_err(|_| postcard::Error::SerializeBufferFull)
    }

    fn try_push(&mut self, data: u8) -> postcard::Result<()> {
        self.try_extend(&[data])
    }

    fn finalize(self) -> postcard::Result<()> {
        Ok(())
    }
}

/// The agent state of field 12.
#[derive(Clone, Copy)]
enum Tail {
    None,
    Td(TdTail),
    Reactive(f32),
}

/// Everything a snapshot holds, borrowed from the object being saved.
struct Parts<'a, S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize> {
    kind: SnapshotKind,
    net: &'a Falcon<S, STATE, ACTION, CAP>,
    params: Params,
    tail: Tail,
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Parts<'_, S, STATE, ACTION, CAP>
{
    /// Fields 4-12.
    fn body(&self, out: &mut Sink<'_>) -> Result<(), SnapshotError> {
        let scalar = ScalarKind::of::<S>().map_or(u8::MAX, ScalarKind::tag);
        out.put(&Shape {
            kind: self.kind.tag(),
            scalar,
            state: to_u32(STATE),
            action: to_u32(ACTION),
            capacity: to_u32(CAP),
        })?;
        out.put(&ParamsWire::from(&self.params))?;
        let stats = self.net.stats();
        out.put(&Counters {
            clock: self.net.clock(),
            evictions: stats.evictions,
            drops: stats.drops,
            pruned: stats.pruned,
            overwrites: stats.overwrites,
            nodes: to_u32(self.net.len()),
        })?;
        for node in self.net.categories() {
            let confidence = node.confidence();
            let values = node
                .state_template()
                .iter()
                .chain(node.action_template())
                .chain(node.reward_template())
                .chain(core::iter::once(&confidence));
            for v in values {
                out.put(&v.to_f32())?;
            }
            out.put(&node.last_used())?;
        }
        match self.tail {
            Tail::None => Ok(()),
            Tail::Td(t) => out.put(&t),
            Tail::Reactive(r) => out.put(&r),
        }
    }

    /// The size of fields 4-12.
    fn body_len(&self) -> usize {
        let mut discard = |_: &[u8]| Ok(());
        let mut count = Sink::new(&mut discard);
        // Counting cannot fail: the sink accepts everything.
        let _ = self.body(&mut count);
        count.len
    }

    /// Checks that the snapshot will load: the parameters as stored pass [`Params::check`].
    fn check(&self) -> Result<(), SnapshotError> {
        self.params
            .check()
            .map(|_| ())
            .map_err(SnapshotError::InvalidParams)
    }

    fn len(&self) -> usize {
        let body = self.body_len();
        let header = 4 + varint_len(u32::from(FORMAT_VERSION)) + varint_len(to_u32(body));
        header + body + CRC_LEN
    }

    /// Writes the whole snapshot; returns its size.
    fn write(
        &self,
        write: &mut dyn FnMut(&[u8]) -> Result<(), SnapshotError>,
    ) -> Result<usize, SnapshotError> {
        self.check()?;
        let body = self.body_len();
        let mut out = Sink::new(write);
        out.put(&MAGIC)?;
        out.put(&FORMAT_VERSION)?;
        out.put(&to_u32(body))?;
        self.body(&mut out)?;
        let crc = out.crc.finish();
        out.put(&crc.to_le_bytes())?;
        Ok(out.len)
    }

    /// Writes the snapshot into `buf`; returns the written prefix.
    fn save<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], SnapshotError> {
        self.check()?;
        let needed = self.len();
        let available = buf.len();
        if available < needed {
            return Err(SnapshotError::BufferTooSmall { needed, available });
        }
        let mut at = 0usize;
        let mut copy = |bytes: &[u8]| {
            let end = at + bytes.len();
            match buf.get_mut(at..end) {
                Some(dst) => {
                    dst.copy_from_slice(bytes);
                    at = end;
                    Ok(())
                }
                None => Err(SnapshotError::BufferTooSmall { needed, available }),
            }
        };
        let written = self.write(&mut copy)?;
        Ok(&mut buf[..written])
    }
}

/// A width or count as `u32` (saturating: a `usize` above `u32::MAX` cannot occur here).
fn to_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// The size of the varint encoding of `n`.
const fn varint_len(n: u32) -> usize {
    match n {
        0..0x80 => 1,
        0x80..0x4000 => 2,
        0x4000..0x20_0000 => 3,
        0x20_0000..0x1000_0000 => 4,
        _ => 5,
    }
}

// ---------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------

/// A cursor over bytes that decodes postcard values.
#[derive(Clone, Copy)]
struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    /// Decodes the next value; a decoding failure is a malformed body.
    fn take<T: Deserialize<'a>>(&mut self) -> Result<T, SnapshotError> {
        let (value, rest) = postcard::take_from_bytes(self.rest).map_err(malformed)?;
        self.rest = rest;
        Ok(value)
    }
}

fn malformed(e: postcard::Error) -> SnapshotError {
    let reason = match e {
        postcard::Error::DeserializeUnexpectedEnd => "a field runs past the end of the body",
        postcard::Error::DeserializeBadVarint => "an integer is not a valid varint",
        postcard::Error::DeserializeBadBool => "a flag is neither 0 nor 1",
        postcard::Error::DeserializeBadOption => "an optional value has a bad tag",
        postcard::Error::DeserializeBadEnum => "an enum tag is out of range",
        _ => "a field cannot be decoded (unknown enum tag?)",
    };
    SnapshotError::Malformed { reason }
}

/// Everything [`parse`] found, checked.
struct Parsed<'a> {
    info: SnapshotInfo,
    config: Config,
    stats: Stats,
    /// The node section (field 11 after the count).
    nodes: Reader<'a>,
    tail: Tail,
}

/// Checks the frame (magic, version, length, CRC) and returns the body.
fn frame(bytes: &[u8]) -> Result<(u16, &[u8]), SnapshotError> {
    let found = bytes.len();
    let truncated = SnapshotError::Truncated {
        expected: None,
        found,
    };
    match bytes.get(..MAGIC.len()) {
        Some(m) if m == MAGIC => {}
        Some(_) => return Err(SnapshotError::BadMagic),
        None if MAGIC.starts_with(bytes) => return Err(truncated),
        None => return Err(SnapshotError::BadMagic),
    }
    let header_error = |e| match e {
        postcard::Error::DeserializeUnexpectedEnd => truncated,
        e => malformed(e),
    };
    let rest = &bytes[MAGIC.len()..];
    let (version, rest) = postcard::take_from_bytes::<u16>(rest).map_err(header_error)?;
    if version != FORMAT_VERSION {
        return Err(SnapshotError::UnsupportedVersion { found: version });
    }
    let (length, rest) = postcard::take_from_bytes::<u32>(rest).map_err(header_error)?;
    let header_len = found - rest.len();
    let body_len = usize::try_from(length).unwrap_or(usize::MAX);
    let expected = header_len.saturating_add(body_len).saturating_add(CRC_LEN);
    if found < expected {
        return Err(SnapshotError::Truncated {
            expected: Some(expected),
            found,
        });
    }
    if found > expected {
        return Err(SnapshotError::Malformed {
            reason: "bytes follow the end of the snapshot",
        });
    }
    let (covered, stored) = bytes.split_at(expected - CRC_LEN);
    let stored = <[u8; CRC_LEN]>::try_from(stored).map_err(|_| truncated)?;
    let stored = u32::from_le_bytes(stored);
    let computed = crc32(covered);
    if stored != computed {
        return Err(SnapshotError::BadCrc { stored, computed });
    }
    Ok((version, &covered[header_len..]))
}

/// Checks a whole snapshot.
fn parse(bytes: &[u8]) -> Result<Parsed<'_>, SnapshotError> {
    let (version, body) = frame(bytes)?;
    let mut r = Reader { rest: body };
    let shape: Shape = r.take()?;
    let kind = SnapshotKind::from_tag(shape.kind).ok_or(SnapshotError::Malformed {
        reason: "unknown kind of snapshot",
    })?;
    let scalar = ScalarKind::from_tag(shape.scalar).ok_or(SnapshotError::Malformed {
        reason: "unknown scalar",
    })?;
    let params = Params::from(r.take::<ParamsWire>()?);
    let config = params.check().map_err(SnapshotError::InvalidParams)?;
    let counters: Counters = r.take()?;
    if counters.nodes > shape.capacity {
        return Err(SnapshotError::Malformed {
            reason: "more nodes than the recorded capacity",
        });
    }
    let (state, action) = (shape.state as usize, shape.action as usize);
    let nodes = r;
    check_nodes(&mut r, state, action, counters.nodes as usize, scalar)?;
    // ε is an `f32` whatever the network's scalar; r_{t−1} is a value of the scalar.
    let unit = |v: f32, scalar: ScalarKind| {
        if scalar.holds_unit(v) {
            Ok(v)
        } else {
            Err(SnapshotError::ValueOutOfRange {
                node: None,
                value: v,
            })
        }
    };
    let tail = match kind {
        SnapshotKind::Network => Tail::None,
        SnapshotKind::TdFalcon => {
            let t: TdTail = r.take()?;
            unit(t.epsilon, ScalarKind::F32)?;
            if t.next_action.is_some_and(|a| usize::from(a) >= action) {
                return Err(SnapshotError::Malformed {
                    reason: "the kept SARSA action does not exist",
                });
            }
            Tail::Td(t)
        }
        SnapshotKind::RFalcon => Tail::Reactive(unit(r.take()?, scalar)?),
    };
    if !r.rest.is_empty() {
        return Err(SnapshotError::Malformed {
            reason: "bytes left after the last field",
        });
    }
    Ok(Parsed {
        info: SnapshotInfo {
            version,
            kind,
            scalar,
            state,
            action,
            capacity: shape.capacity as usize,
            nodes: counters.nodes as usize,
            params,
            clock: counters.clock,
            len: bytes.len(),
        },
        config,
        stats: Stats {
            evictions: counters.evictions,
            drops: counters.drops,
            pruned: counters.pruned,
            overwrites: counters.overwrites,
        },
        nodes,
        tail,
    })
}

/// Walks `n` nodes of the given widths, checking every value.
fn check_nodes(
    r: &mut Reader<'_>,
    state: usize,
    action: usize,
    n: usize,
    scalar: ScalarKind,
) -> Result<(), SnapshotError> {
    let values = state.saturating_add(action).saturating_add(3);
    for node in 0..n {
        for _ in 0..values {
            let v: f32 = r.take()?;
            if !scalar.holds_unit(v) {
                return Err(SnapshotError::ValueOutOfRange {
                    node: Some(node),
                    value: v,
                });
            }
        }
        let _last_used: u32 = r.take()?;
    }
    Ok(())
}

/// One checked node: templates, confidence, last-used step.
type NodeParts<S, const STATE: usize, const ACTION: usize> =
    ([S; STATE], [S; ACTION], [S; 2], S, u32);

/// Decodes one node that [`check_nodes`] has checked.
fn read_node<S: Scalar, const STATE: usize, const ACTION: usize>(
    r: &mut Reader<'_>,
) -> Result<NodeParts<S, STATE, ACTION>, SnapshotError> {
    let mut state = [S::ZERO; STATE];
    let mut action = [S::ZERO; ACTION];
    let mut reward = [S::ZERO; 2];
    for slot in state.iter_mut().chain(&mut action).chain(&mut reward) {
        *slot = S::from_f32(r.take()?);
    }
    let confidence = S::from_f32(r.take()?);
    Ok((state, action, reward, confidence, r.take()?))
}

impl Parsed<'_> {
    /// Checks that the snapshot fits the type `Falcon<S, STATE, ACTION, CAP>` and holds `kind`.
    fn fits<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>(
        &self,
        kind: SnapshotKind,
    ) -> Result<(), SnapshotError> {
        let info = &self.info;
        if info.kind != kind {
            return Err(SnapshotError::KindMismatch {
                expected: kind,
                found: info.kind,
            });
        }
        if ScalarKind::of::<S>() != Some(info.scalar) {
            return Err(SnapshotError::ScalarMismatch {
                expected: S::NAME,
                found: info.scalar,
            });
        }
        if [info.state, info.action] != [STATE, ACTION] {
            return Err(SnapshotError::ShapeMismatch {
                expected: [STATE, ACTION],
                found: [info.state, info.action],
            });
        }
        if info.nodes > CAP {
            return Err(SnapshotError::CapacityExceeded {
                nodes: info.nodes,
                capacity: CAP,
            });
        }
        Ok(())
    }

    /// Builds the network (after [`Parsed::fits`]).
    fn network<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>(
        &self,
    ) -> Result<Falcon<S, STATE, ACTION, CAP>, SnapshotError> {
        let mut r = self.nodes;
        let nodes = (0..self.info.nodes).map_while(|_| read_node(&mut r).ok());
        let net = Falcon::from_parts(&self.config, nodes, self.info.clock, self.stats);
        // Cannot differ: the same bytes passed `check_nodes`.
        if net.len() == self.info.nodes {
            // Parameters valid as `f32` can round to invalid ones in `S` (I16F16: a choice
            // parameter or learning rate below 2⁻¹⁷ becomes 0). `save` refuses such a network,
            // so `load` does too, rather than build one that runs with them (found by the
            // `snapshot_decode` fuzz target).
            net.parts().check()?;
            Ok(net)
        } else {
            Err(SnapshotError::Malformed {
                reason: "a node could not be decoded",
            })
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The public methods
// ---------------------------------------------------------------------------------------------

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    Falcon<S, STATE, ACTION, CAP>
{
    /// An upper bound of the size of a snapshot of this type ([`max_len`]), for sizing a static
    /// buffer.
    pub const MAX_SNAPSHOT_LEN: usize = max_len(STATE, ACTION, CAP);

    fn parts(&self) -> Parts<'_, S, STATE, ACTION, CAP> {
        let mut params = Params::delayed_reward();
        self.export_params(&mut params);
        Parts {
            kind: SnapshotKind::Network,
            net: self,
            params,
            tail: Tail::None,
        }
    }

    /// The exact size of this network's snapshot in bytes.
    pub fn snapshot_len(&self) -> usize {
        self.parts().len()
    }

    /// Writes a snapshot of the network into `buf` (see [`crate::snapshot`] for the format);
    /// returns the written prefix. Fails with [`SnapshotError::BufferTooSmall`] (and writes
    /// nothing useful) if `buf` is shorter than [`Falcon::snapshot_len`].
    pub fn save<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], SnapshotError> {
        self.parts().save(buf)
    }

    /// Streams a snapshot of the network to `write`, in small pieces, in order; returns its
    /// size. An error of `write` (such as [`SnapshotError::WriteFailed`]) ends the save and is
    /// returned.
    pub fn save_with(
        &self,
        mut write: impl FnMut(&[u8]) -> Result<(), SnapshotError>,
    ) -> Result<usize, SnapshotError> {
        self.parts().write(&mut write)
    }

    /// Loads a network snapshot, checking everything (see [`crate::snapshot`]).
    pub fn load(bytes: &[u8]) -> Result<Self, SnapshotError> {
        let parsed = parse(bytes)?;
        parsed.fits::<S, STATE, ACTION, CAP>(SnapshotKind::Network)?;
        parsed.network()
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    TdFalcon<S, STATE, ACTION, CAP>
{
    /// An upper bound of the size of a snapshot of this type ([`max_len`]), for sizing a static
    /// buffer.
    pub const MAX_SNAPSHOT_LEN: usize = max_len(STATE, ACTION, CAP);

    fn parts(&self) -> Parts<'_, S, STATE, ACTION, CAP> {
        let mut params = Params::delayed_reward();
        self.export_params(&mut params);
        let stats = self.stats();
        Parts {
            kind: SnapshotKind::TdFalcon,
            net: self.network(),
            params,
            tail: Tail::Td(TdTail {
                epsilon: self.epsilon(),
                steps: stats.steps,
                trials: stats.trials,
                clamps: stats.clamps,
                next_action: self.next_action().and_then(|a| u8::try_from(a).ok()),
            }),
        }
    }

    /// The exact size of this agent's snapshot in bytes.
    pub fn snapshot_len(&self) -> usize {
        self.parts().len()
    }

    /// Writes a snapshot of the agent (its network, parameters, ε, counters and kept SARSA
    /// action) into `buf`; returns the written prefix. Save between steps: a step in progress
    /// (an `act` not yet followed by `learn`) is not saved.
    pub fn save<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], SnapshotError> {
        self.parts().save(buf)
    }

    /// Streams a snapshot of the agent to `write`; see [`Falcon::save_with`].
    pub fn save_with(
        &self,
        mut write: impl FnMut(&[u8]) -> Result<(), SnapshotError>,
    ) -> Result<usize, SnapshotError> {
        self.parts().write(&mut write)
    }

    /// Loads a TD-FALCON snapshot, checking everything (see [`crate::snapshot`]). The agent
    /// runs with the parameters stored in the snapshot.
    pub fn load(bytes: &[u8]) -> Result<Self, SnapshotError> {
        let parsed = parse(bytes)?;
        parsed.fits::<S, STATE, ACTION, CAP>(SnapshotKind::TdFalcon)?;
        let net = parsed.network()?;
        let Tail::Td(t) = parsed.tail else {
            return Err(SnapshotError::Malformed {
                reason: "the agent state is missing",
            });
        };
        let stats = TdStats {
            steps: t.steps,
            trials: t.trials,
            clamps: t.clamps,
        };
        Ok(Self::from_parts(
            &parsed.config,
            net,
            t.epsilon,
            stats,
            t.next_action.map(usize::from),
        ))
    }
}

impl<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>
    RFalcon<S, STATE, ACTION, CAP>
{
    /// An upper bound of the size of a snapshot of this type ([`max_len`]), for sizing a static
    /// buffer.
    pub const MAX_SNAPSHOT_LEN: usize = max_len(STATE, ACTION, CAP);

    fn parts(&self) -> Parts<'_, S, STATE, ACTION, CAP> {
        let mut params = Params::delayed_reward();
        self.export_params(&mut params);
        Parts {
            kind: SnapshotKind::RFalcon,
            net: self.network(),
            params,
            tail: Tail::Reactive(self.previous_reward()),
        }
    }

    /// The exact size of this agent's snapshot in bytes.
    pub fn snapshot_len(&self) -> usize {
        self.parts().len()
    }

    /// Writes a snapshot of the agent (its network, parameters and r_{t−1}) into `buf`;
    /// returns the written prefix. A step in progress is not saved.
    pub fn save<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], SnapshotError> {
        self.parts().save(buf)
    }

    /// Streams a snapshot of the agent to `write`; see [`Falcon::save_with`].
    pub fn save_with(
        &self,
        mut write: impl FnMut(&[u8]) -> Result<(), SnapshotError>,
    ) -> Result<usize, SnapshotError> {
        self.parts().write(&mut write)
    }

    /// Loads an R-FALCON snapshot, checking everything (see [`crate::snapshot`]).
    pub fn load(bytes: &[u8]) -> Result<Self, SnapshotError> {
        let parsed = parse(bytes)?;
        parsed.fits::<S, STATE, ACTION, CAP>(SnapshotKind::RFalcon)?;
        let net = parsed.network()?;
        let Tail::Reactive(r) = parsed.tail else {
            return Err(SnapshotError::Malformed {
                reason: "the agent state is missing",
            });
        };
        Ok(Self::from_parts(&parsed.config, net, S::from_f32(r)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{ActionSet, Pattern};
    use crate::network::LearnOutcome;
    use crate::td::Next;
    use rand_core::{Rng, SeedableRng};
    use rand_pcg::Pcg32;
    use std::vec::Vec;

    fn config() -> Config {
        Params::delayed_reward().check().unwrap()
    }

    /// A snapshot as a `Vec`.
    fn bytes_of(save: impl FnOnce(&mut [u8]) -> Result<usize, SnapshotError>) -> Vec<u8> {
        let mut buf = std::vec![0u8; 1 << 20];
        let n = save(&mut buf).unwrap();
        buf.truncate(n);
        buf
    }

    fn td_bytes<S: Scalar, const ST: usize, const AC: usize, const CAP: usize>(
        agent: &TdFalcon<S, ST, AC, CAP>,
    ) -> Vec<u8> {
        bytes_of(|b| agent.save(b).map(|s| s.len()))
    }

    /// The length of fields 1-3.
    fn header_len(bytes: &[u8]) -> usize {
        let mut at = 5;
        while bytes[at] & 0x80 != 0 {
            at += 1;
        }
        at + 1
    }

    /// Recomputes the CRC after an edit of the body.
    fn reseal(bytes: &mut [u8]) {
        let n = bytes.len() - 4;
        let crc = crc32(&bytes[..n]);
        bytes[n..].copy_from_slice(&crc.to_le_bytes());
    }

    /// Frames `body` as a snapshot with a valid header and CRC.
    fn framed(body: &[u8]) -> Vec<u8> {
        let mut out = MAGIC.to_vec();
        out.push(1);
        let mut n = body.len() as u32;
        loop {
            let b = (n & 0x7F) as u8;
            n >>= 7;
            if n == 0 {
                out.push(b);
                break;
            }
            out.push(b | 0x80);
        }
        out.extend_from_slice(body);
        out.extend_from_slice(&crc32(&out).to_le_bytes());
        out
    }

    /// A complement-coded state of `N / 2` random values.
    fn random_state<const N: usize>(rng: &mut Pcg32) -> [f32; N] {
        let mut s = [0.0; N];
        for i in 0..N / 2 {
            let v = crate::policy::uniform01(rng);
            s[i] = v;
            s[N / 2 + i] = 1.0 - v;
        }
        s
    }

    /// A small task: action `round(3 · s_0) mod A` succeeds, others fail, and some steps
    /// continue to a random next state.
    fn train<S: Scalar, const ST: usize, const AC: usize, const CAP: usize>(
        params: Params,
        seed: u64,
        steps: usize,
    ) -> TdFalcon<S, ST, AC, CAP> {
        let mut agent = TdFalcon::<S, ST, AC, CAP>::new(&params.check().unwrap());
        let mut rng = Pcg32::seed_from_u64(seed);
        let valid = ActionSet::all(AC);
        let mut s = random_state::<ST>(&mut rng);
        for _ in 0..steps {
            let a = agent.act(&s, valid, &mut rng).unwrap();
            let good = (s[0] * 3.0) as usize % AC;
            let next = random_state::<ST>(&mut rng);
            if rng.next_u32() % 3 == 0 {
                agent
                    .learn(
                        0.0,
                        Next::Continue {
                            state: &next,
                            valid,
                        },
                        &mut rng,
                    )
                    .unwrap();
            } else {
                let (r, n) = if a == good {
                    (1.0, Next::Success)
                } else {
                    (0.0, Next::Failure)
                };
                agent.learn(r, n, &mut rng).unwrap();
                agent.end_trial();
            }
            s = next;
        }
        agent
    }

    #[test]
    fn crc_is_the_standard_crc32() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    #[test]
    fn varint_lengths() {
        for (n, len) in [
            (0, 1),
            (127, 1),
            (128, 2),
            (16_383, 2),
            (16_384, 3),
            (u32::MAX, 5),
        ] {
            assert_eq!(varint_len(n), len);
            assert_eq!(postcard::experimental::serialized_size(&n).unwrap(), len);
        }
    }

    #[test]
    fn params_fit_their_bound() {
        let mut p = Params::delayed_reward();
        let explorations = [
            Exploration::EpsilonGreedy {
                start: 0.5,
                decay: 0.1,
                min: 0.0,
            },
            Exploration::Greedy,
            Exploration::Softmax { temperature: 0.5 },
        ];
        for e in explorations {
            p.exploration = e;
            let len = postcard::experimental::serialized_size(&ParamsWire::from(&p)).unwrap();
            assert!(len <= PARAMS_MAX_LEN, "{len}");
        }
        p.exploration = explorations[0];
        assert_eq!(
            postcard::experimental::serialized_size(&ParamsWire::from(&p)).unwrap(),
            PARAMS_MAX_LEN
        );
    }

    /// The byte format of the module docs, spelled out for a one-node network.
    #[test]
    fn format_v1_byte_by_byte() {
        let mut net = Falcon::<f32, 2, 1, 2>::new(&config());
        let p = Pattern::new(
            &[0.25, 0.75],
            &[1.0],
            &[1.0, 0.0],
            crate::InputPolicy::Reject,
        )
        .unwrap();
        let gamma = net.contribution();
        assert_eq!(net.learn(&p, &gamma), LearnOutcome::Committed { index: 0 });
        net.end_step();
        let mut buf = [0u8; 512];
        let bytes = net.save(&mut buf).unwrap().to_vec();

        enum V {
            B(u8),
            F(f32),
        }
        use V::{B, F};
        let confidence = 0.5f32 - 0.0005f32 * 0.5f32;
        #[rustfmt::skip]
        let body = [
            // kind, scalar, state, action, capacity
            B(0), B(0), B(2), B(1), B(2),
            // choice, learning rate, contribution, vigilance, prediction vigilance
            F(0.1), F(0.1), F(0.1), F(1.0), F(1.0), F(1.0), F(0.5), F(0.5), F(0.0),
            F(0.2), F(0.2), F(0.5), F(0.0), F(0.0), F(0.0),
            // match tracking, overwrite, confidence (c0, η, ζ, δ, τ)
            F(0.001), B(0), F(0.5), F(0.5), F(0.2), F(0.0005), F(0.01),
            // capacity policy (2: EvictRedundant, the default), input policy
            B(2), B(0),
            // TD rule (BQ), α, γ, Q0, readout, success and failure values, SARSA mode, Q = r
            B(1), F(0.5), F(0.9), F(0.5), B(0), F(1.0), F(0.0), B(0), B(0),
            // exploration: ε-greedy (start, decay, min)
            B(0), F(0.5), F(0.0005), F(0.005),
            // reactive contribution, terminal-only, random ties
            F(1.0), F(0.0), F(0.0), B(0), B(1),
            // clock, evictions, drops, pruned, overwrites, node count
            B(1), B(0), B(0), B(0), B(0), B(1),
            // node 0: state, action, reward templates, confidence, last used
            F(0.25), F(0.75), F(1.0), F(1.0), F(0.0), F(confidence), B(0),
        ];
        let mut expected = Vec::new();
        for v in body {
            match v {
                B(b) => expected.push(b),
                F(f) => expected.extend_from_slice(&f.to_le_bytes()),
            }
        }
        assert_eq!(expected.len(), 174);
        let mut framed_expected = std::vec![0x46, 0x4C, 0x43, 0x4E, 0x01, 0xAE, 0x01];
        framed_expected.extend_from_slice(&expected);
        let crc = crc32(&framed_expected);
        framed_expected.extend_from_slice(&crc.to_le_bytes());
        assert_eq!(bytes, framed_expected);
        assert_eq!(bytes.len(), net.snapshot_len());
        assert_eq!(framed(&expected), bytes);

        let loaded = Falcon::<f32, 2, 1, 2>::load(&bytes).unwrap();
        assert_eq!(loaded.categories(), net.categories());
        assert_eq!((loaded.clock(), loaded.stats()), (net.clock(), net.stats()));
    }

    fn golden_params() -> Params {
        let mut p = Params::delayed_reward();
        // The golden files were written when the spec's eviction was the default.
        p.on_capacity = CapacityPolicy::EvictLowestConfidence;
        p.exploration = Exploration::EpsilonGreedy {
            start: 0.5,
            decay: 0.05,
            min: 0.05,
        };
        p
    }

    fn golden_td_f32() -> TdFalcon<f32, 4, 3, 8> {
        train(golden_params(), 2024, 40)
    }

    #[cfg(feature = "fixed")]
    fn golden_td_fixed() -> TdFalcon<fixed::types::I16F16, 4, 3, 8> {
        train(golden_params(), 2024, 40)
    }

    fn golden_r_f32() -> RFalcon<f32, 4, 3, 8> {
        let mut p = Params::immediate_reward();
        // The golden files were written when the spec's eviction was the default.
        p.on_capacity = CapacityPolicy::EvictLowestConfidence;
        let mut agent = RFalcon::<f32, 4, 3, 8>::new(&p.check().unwrap());
        let mut rng = Pcg32::seed_from_u64(7);
        for trial in 0..12 {
            agent.begin_trial(0.2).unwrap();
            let s = random_state::<4>(&mut rng);
            let a = agent.act(&s, ActionSet::all(3), &mut rng).unwrap();
            let r = if a == trial % 3 { 1.0 } else { 0.0 };
            agent.learn(r, true).unwrap();
        }
        agent
    }

    fn golden_path(name: &str) -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/golden")
            .join(name)
    }

    /// Writes the golden files: `cargo test -p falcon-core --features serde,fixed -- --ignored
    /// bless_golden_files`, only together with a new [`FORMAT_VERSION`].
    #[test]
    #[ignore = "writes the golden files"]
    fn bless_golden_files() {
        std::fs::create_dir_all(golden_path("")).unwrap();
        std::fs::write(golden_path("td_f32_v1.bin"), td_bytes(&golden_td_f32())).unwrap();
        #[cfg(feature = "fixed")]
        std::fs::write(
            golden_path("td_i16f16_v1.bin"),
            td_bytes(&golden_td_fixed()),
        )
        .unwrap();
        let r = golden_r_f32();
        std::fs::write(
            golden_path("r_f32_v1.bin"),
            bytes_of(|b| r.save(b).map(|s| s.len())),
        )
        .unwrap();
    }

    #[test]
    fn golden_bytes_pin_the_format() {
        let agent = golden_td_f32();
        assert!(agent.network().len() >= 4, "{}", agent.network().len());
        assert_eq!(
            td_bytes(&agent),
            include_bytes!("../tests/golden/td_f32_v1.bin"),
            "the f32 TD-FALCON snapshot changed: a new format needs a new FORMAT_VERSION"
        );
        let r = golden_r_f32();
        assert_eq!(
            bytes_of(|b| r.save(b).map(|s| s.len())),
            include_bytes!("../tests/golden/r_f32_v1.bin"),
            "the R-FALCON snapshot changed: a new format needs a new FORMAT_VERSION"
        );
        // And the committed files load into agents that decide as the originals.
        let loaded =
            TdFalcon::<f32, 4, 3, 8>::load(include_bytes!("../tests/golden/td_f32_v1.bin"))
                .unwrap();
        assert_eq!(loaded.network().categories(), agent.network().categories());
        assert_eq!(loaded.epsilon().to_bits(), agent.epsilon().to_bits());
    }

    #[cfg(feature = "fixed")]
    #[test]
    fn golden_bytes_pin_the_fixed_point_format() {
        let agent = golden_td_fixed();
        assert_eq!(
            td_bytes(&agent),
            include_bytes!("../tests/golden/td_i16f16_v1.bin"),
            "the I16F16 TD-FALCON snapshot changed: a new format needs a new FORMAT_VERSION"
        );
        let info = inspect(include_bytes!("../tests/golden/td_i16f16_v1.bin")).unwrap();
        assert_eq!(info.scalar, ScalarKind::I16F16);
        // The stored parameters are the fixed-point values: δ = 0.0005 is 33 / 2¹⁶.
        assert_eq!(info.params.confidence.decay, 33.0 / 65_536.0);
    }

    /// Same decisions, bit for bit, and the same learning afterwards.
    fn round_trip_decides_identically<S: Scalar>() {
        const ST: usize = 10;
        let agent: TdFalcon<S, ST, 4, 96> = train(Params::delayed_reward(), 99, 3000);
        assert!(agent.network().len() > 20, "{}", agent.network().len());
        let bytes = td_bytes(&agent);
        assert!(bytes.len() <= TdFalcon::<S, ST, 4, 96>::MAX_SNAPSHOT_LEN);
        assert_eq!(bytes.len(), agent.snapshot_len());
        let mut loaded = TdFalcon::<S, ST, 4, 96>::load(&bytes).unwrap();
        assert_eq!(loaded.network().categories(), agent.network().categories());
        assert_eq!(loaded.stats(), agent.stats());
        assert_eq!(loaded.epsilon().to_bits(), agent.epsilon().to_bits());
        // Saving the loaded agent gives the same bytes.
        assert_eq!(td_bytes(&loaded), bytes);

        let mut rng = Pcg32::seed_from_u64(5);
        for i in 0..2000 {
            let s = random_state::<ST>(&mut rng);
            let valid = ActionSet::from_mask(1 + (i % 15));
            let (qa, qb) = (
                agent.q_values(&s, valid).unwrap(),
                loaded.q_values(&s, valid).unwrap(),
            );
            let bits = |q: [Option<f32>; 4]| q.map(|v| v.map(f32::to_bits));
            assert_eq!(bits(qa), bits(qb));
            let (mut r1, mut r2) = (
                Pcg32::seed_from_u64(i.into()),
                Pcg32::seed_from_u64(i.into()),
            );
            assert_eq!(
                agent.act_greedy(&s, valid, &mut r1).unwrap(),
                loaded.act_greedy(&s, valid, &mut r2).unwrap()
            );
        }
        // Learning on from both gives identical agents.
        let mut original = agent.clone();
        let (mut r1, mut r2) = (Pcg32::seed_from_u64(77), Pcg32::seed_from_u64(77));
        for _ in 0..300 {
            let s = random_state::<ST>(&mut r1);
            let _ = random_state::<ST>(&mut r2);
            let a = original.act(&s, ActionSet::all(4), &mut r1).unwrap();
            let b = loaded.act(&s, ActionSet::all(4), &mut r2).unwrap();
            assert_eq!(a, b);
            let ra = original.learn(0.3, Next::Failure, &mut r1).unwrap();
            let rb = loaded.learn(0.3, Next::Failure, &mut r2).unwrap();
            assert_eq!(ra, rb);
            original.end_trial();
            loaded.end_trial();
        }
        assert_eq!(td_bytes(&original), td_bytes(&loaded));
    }

    #[test]
    fn round_trip_f32() {
        round_trip_decides_identically::<f32>();
    }

    #[cfg(feature = "fixed")]
    #[test]
    fn round_trip_fixed() {
        round_trip_decides_identically::<fixed::types::I16F16>();
    }

    #[test]
    fn r_falcon_round_trip() {
        let agent = golden_r_f32();
        let bytes = bytes_of(|b| agent.save(b).map(|s| s.len()));
        let mut loaded = RFalcon::<f32, 4, 3, 8>::load(&bytes).unwrap();
        assert_eq!(loaded.network().categories(), agent.network().categories());
        assert_eq!(loaded.previous_reward(), agent.previous_reward());
        let mut original = agent.clone();
        let (mut r1, mut r2) = (Pcg32::seed_from_u64(3), Pcg32::seed_from_u64(3));
        for _ in 0..200 {
            let s = random_state::<4>(&mut r1);
            let _ = random_state::<4>(&mut r2);
            assert_eq!(
                original.act(&s, ActionSet::all(3), &mut r1).unwrap(),
                loaded.act(&s, ActionSet::all(3), &mut r2).unwrap()
            );
        }
        assert_eq!(
            TdFalcon::<f32, 4, 3, 8>::load(&bytes).unwrap_err(),
            SnapshotError::KindMismatch {
                expected: SnapshotKind::TdFalcon,
                found: SnapshotKind::RFalcon
            }
        );
    }

    #[test]
    fn every_single_bit_flip_is_rejected() {
        let bytes = td_bytes(&golden_td_f32());
        let header = header_len(&bytes);
        let mut crc_errors = 0;
        for i in 0..bytes.len() {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[i] ^= 1 << bit;
                let err = TdFalcon::<f32, 4, 3, 8>::load(&b).unwrap_err();
                assert_eq!(inspect(&b).unwrap_err(), err);
                if i >= header {
                    assert!(
                        matches!(err, SnapshotError::BadCrc { .. }),
                        "{i}.{bit}: {err}"
                    );
                    crc_errors += 1;
                }
            }
        }
        assert_eq!(crc_errors, 8 * (bytes.len() - header));
    }

    #[test]
    fn every_truncation_is_rejected() {
        let bytes = td_bytes(&golden_td_f32());
        for n in 0..bytes.len() {
            let err = TdFalcon::<f32, 4, 3, 8>::load(&bytes[..n]).unwrap_err();
            assert!(matches!(err, SnapshotError::Truncated { .. }), "{n}: {err}");
            if n >= header_len(&bytes) {
                assert_eq!(
                    err,
                    SnapshotError::Truncated {
                        expected: Some(bytes.len()),
                        found: n
                    }
                );
            }
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(
            TdFalcon::<f32, 4, 3, 8>::load(&longer),
            Err(SnapshotError::Malformed { .. })
        ));
    }

    #[test]
    fn random_bytes_never_panic() {
        let valid = td_bytes(&golden_td_f32());
        let mut rng = Pcg32::seed_from_u64(0xF00D);
        let mut buf = [0u8; 1024];
        for i in 0..20_000 {
            let len = (rng.next_u32() % 1024) as usize;
            for b in &mut buf[..len] {
                *b = rng.next_u32() as u8;
            }
            // Half of the cases start with a valid magic tag and version.
            if i % 2 == 0 && len >= 5 {
                buf[..4].copy_from_slice(&MAGIC);
                buf[4] = 1;
            }
            assert!(TdFalcon::<f32, 4, 3, 8>::load(&buf[..len]).is_err());
            assert!(inspect(&buf[..len]).is_err());
        }
        // Random bodies inside a valid frame and CRC reach the body checks.
        for _ in 0..20_000 {
            let len = (rng.next_u32() % 600) as usize;
            let body: Vec<u8> = (0..len).map(|_| rng.next_u32() as u8).collect();
            let b = framed(&body);
            let _ = TdFalcon::<f32, 4, 3, 8>::load(&b);
            let _ = RFalcon::<f32, 4, 3, 8>::load(&b);
            let _ = Falcon::<f32, 4, 3, 8>::load(&b);
            let _ = inspect(&b);
        }
        // A valid snapshot with a few random bytes changed, resealed: every outcome is an
        // error or a network that passed every check.
        let mut loaded = 0;
        for _ in 0..20_000 {
            let mut b = valid.clone();
            let header = header_len(&b);
            for _ in 0..1 + rng.next_u32() % 3 {
                let at = header + (rng.next_u32() as usize) % (b.len() - header - 4);
                b[at] = rng.next_u32() as u8;
            }
            reseal(&mut b);
            if let Ok(agent) = TdFalcon::<f32, 4, 3, 8>::load(&b) {
                loaded += 1;
                assert!(
                    agent
                        .network()
                        .categories()
                        .iter()
                        .all(|n| n.is_well_formed())
                );
                assert!(agent.network().len() <= 8);
            }
        }
        assert!(loaded > 0);
    }

    /// The offset of the first value of node 0 in a snapshot of `agent`.
    fn first_node_offset(bytes: &[u8]) -> usize {
        // Header, shape (5 one-byte fields for small widths), parameters (ε-greedy), counters
        // (one byte each for small values: checked by the caller).
        header_len(bytes) + 5 + PARAMS_MAX_LEN + 6
    }

    #[test]
    fn out_of_range_values_with_a_valid_crc_are_rejected() {
        let agent = golden_td_f32();
        let bytes = td_bytes(&agent);
        let at = first_node_offset(&bytes);
        let first = agent.network().categories()[0].state_template()[0];
        assert_eq!(bytes[at..at + 4], first.to_le_bytes(), "offset of node 0");
        for bad in [1.5f32, -0.25, f32::NAN, f32::INFINITY] {
            let mut b = bytes.clone();
            b[at..at + 4].copy_from_slice(&bad.to_le_bytes());
            reseal(&mut b);
            let err = TdFalcon::<f32, 4, 3, 8>::load(&b).unwrap_err();
            assert!(
                matches!(err, SnapshotError::ValueOutOfRange { node: Some(0), value } if value.to_bits() == bad.to_bits()),
                "{err:?}"
            );
        }
        // A bad parameter: vigilance 2.
        let mut b = bytes.clone();
        let vigilance = header_len(&bytes) + 5 + 9 * 4;
        assert_eq!(b[vigilance..vigilance + 4], 0.2f32.to_le_bytes());
        b[vigilance..vigilance + 4].copy_from_slice(&2.0f32.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(
            TdFalcon::<f32, 4, 3, 8>::load(&b),
            Err(SnapshotError::InvalidParams(
                ParamError::OutOfUnitRange { .. }
            ))
        ));
        // An unknown enum tag (the TD rule).
        let mut b = bytes.clone();
        let rule = header_len(&bytes) + 5 + 15 * 4 + 4 + 1 + 5 * 4 + 2;
        assert_eq!(b[rule], 1, "BQ");
        b[rule] = 9;
        reseal(&mut b);
        assert!(matches!(
            TdFalcon::<f32, 4, 3, 8>::load(&b),
            Err(SnapshotError::Malformed { .. })
        ));
        // ε out of range: the tail starts 4 + 3 + 2 bytes before the CRC (no kept action).
        let mut b = bytes.clone();
        assert_eq!(agent.next_action(), None);
        let n = b.len();
        let eps = n - 4 - 1 - 3 - 4;
        assert_eq!(b[eps..eps + 4], agent.epsilon().to_le_bytes());
        b[eps..eps + 4].copy_from_slice(&1.25f32.to_le_bytes());
        reseal(&mut b);
        assert_eq!(
            TdFalcon::<f32, 4, 3, 8>::load(&b).unwrap_err(),
            SnapshotError::ValueOutOfRange {
                node: None,
                value: 1.25
            }
        );
    }

    #[cfg(feature = "fixed")]
    #[test]
    fn values_a_fixed_point_network_cannot_hold_are_rejected() {
        use fixed::types::I16F16;
        let agent = golden_td_fixed();
        let bytes = td_bytes(&agent);
        let at = first_node_offset(&bytes);
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&0.3f32.to_le_bytes());
        reseal(&mut b);
        assert!(matches!(
            TdFalcon::<I16F16, 4, 3, 8>::load(&b),
            Err(SnapshotError::ValueOutOfRange { node: Some(0), .. })
        ));
        // 0.25 is a value of I16F16.
        let mut b = bytes.clone();
        b[at..at + 4].copy_from_slice(&0.25f32.to_le_bytes());
        reseal(&mut b);
        assert!(TdFalcon::<I16F16, 4, 3, 8>::load(&b).is_ok());
        // The scalar must match.
        assert_eq!(
            TdFalcon::<f32, 4, 3, 8>::load(&bytes).unwrap_err(),
            SnapshotError::ScalarMismatch {
                expected: "f32",
                found: ScalarKind::I16F16
            }
        );
        assert_eq!(
            TdFalcon::<I16F16, 4, 3, 8>::load(&td_bytes(&golden_td_f32())).unwrap_err(),
            SnapshotError::ScalarMismatch {
                expected: "I16F16",
                found: ScalarKind::F32
            }
        );
    }

    #[test]
    fn wrong_type_shape_or_capacity_is_rejected() {
        let agent = golden_td_f32();
        let n = agent.network().len();
        let bytes = td_bytes(&agent);
        assert_eq!(
            TdFalcon::<f32, 6, 3, 8>::load(&bytes).unwrap_err(),
            SnapshotError::ShapeMismatch {
                expected: [6, 3],
                found: [4, 3]
            }
        );
        assert_eq!(
            TdFalcon::<f32, 4, 2, 8>::load(&bytes).unwrap_err(),
            SnapshotError::ShapeMismatch {
                expected: [4, 2],
                found: [4, 3]
            }
        );
        assert_eq!(
            TdFalcon::<f32, 4, 3, 2>::load(&bytes).unwrap_err(),
            SnapshotError::CapacityExceeded {
                nodes: n,
                capacity: 2
            }
        );
        assert_eq!(
            Falcon::<f32, 4, 3, 8>::load(&bytes).unwrap_err(),
            SnapshotError::KindMismatch {
                expected: SnapshotKind::Network,
                found: SnapshotKind::TdFalcon
            }
        );
        // A larger capacity holds the nodes and decides the same.
        let bigger = TdFalcon::<f32, 4, 3, 32>::load(&bytes).unwrap();
        assert_eq!(bigger.network().categories(), agent.network().categories());
        // A version this build does not know is refused before anything else.
        let mut b = bytes.clone();
        b[4] = 2;
        assert_eq!(
            inspect(&b).unwrap_err(),
            SnapshotError::UnsupportedVersion { found: 2 }
        );
        let mut b = bytes.clone();
        b[0] = b'X';
        assert_eq!(inspect(&b).unwrap_err(), SnapshotError::BadMagic);
        assert_eq!(
            inspect(b"FL").unwrap_err(),
            SnapshotError::Truncated {
                expected: None,
                found: 2
            }
        );
        assert_eq!(inspect(b"XY").unwrap_err(), SnapshotError::BadMagic);
    }

    #[test]
    fn buffers_and_streaming() {
        let agent = golden_td_f32();
        let bytes = td_bytes(&agent);
        let mut small = std::vec![0u8; bytes.len() - 1];
        assert_eq!(
            agent.save(&mut small).unwrap_err(),
            SnapshotError::BufferTooSmall {
                needed: bytes.len(),
                available: bytes.len() - 1
            }
        );
        let mut streamed = Vec::new();
        let mut pieces = 0;
        let n = agent
            .save_with(|piece| {
                pieces += 1;
                streamed.extend_from_slice(piece);
                Ok(())
            })
            .unwrap();
        assert_eq!((n, &streamed), (bytes.len(), &bytes));
        assert!(pieces > 10);
        let mut written = 0;
        let err = agent
            .save_with(|piece| {
                written += piece.len();
                if written > 100 {
                    Err(SnapshotError::WriteFailed)
                } else {
                    Ok(())
                }
            })
            .unwrap_err();
        assert_eq!(err, SnapshotError::WriteFailed);
        let info = inspect(&bytes).unwrap();
        assert_eq!(info.nodes, agent.network().len());
        assert_eq!(info.len, bytes.len());
        assert_eq!(info.params.exploration, golden_params().exploration);
    }

    #[test]
    fn network_counters_survive() {
        let mut p = Params::delayed_reward();
        p.vigilance = [0.99, 0.2, 0.5];
        p.on_capacity = CapacityPolicy::EvictLowestConfidence;
        let mut net = Falcon::<f32, 2, 1, 2>::new(&p.check().unwrap());
        let gamma = net.contribution();
        for i in 0..6 {
            let x = i as f32 / 6.0;
            let pat = Pattern::new(
                &[x, 1.0 - x],
                &[1.0],
                &[0.5, 0.5],
                crate::InputPolicy::Reject,
            )
            .unwrap();
            net.learn(&pat, &gamma);
            net.end_step();
        }
        assert!(net.stats().evictions > 0);
        let mut buf = std::vec![0u8; Falcon::<f32, 2, 1, 2>::MAX_SNAPSHOT_LEN];
        let bytes = net.save(&mut buf).unwrap();
        let loaded = Falcon::<f32, 2, 1, 2>::load(bytes).unwrap();
        assert_eq!(loaded.stats(), net.stats());
        assert_eq!(loaded.clock(), net.clock());
        assert_eq!(loaded.categories(), net.categories());
    }

    #[test]
    fn unrepresentable_parameters_are_refused_on_save() {
        // A softmax temperature is checked by `Params::check` like every other parameter; a
        // network whose parameters were valid stays valid when converted back, so this needs a
        // parameter that the fixed-point scalar rounds to an invalid value.
        #[cfg(feature = "fixed")]
        {
            let mut p = Params::delayed_reward();
            p.learning_rate = [1.0, 1.0, 1e-6];
            let net = Falcon::<fixed::types::I16F16, 2, 1, 2>::new(&p.check().unwrap());
            let mut buf = [0u8; 1024];
            assert!(matches!(
                net.save(&mut buf),
                Err(SnapshotError::InvalidParams(
                    ParamError::LearningRateNotPositive { .. }
                ))
            ));
        }
    }
}
