//! The error of reading and writing snapshots, and the vocabulary its variants name: what a
//! snapshot holds ([`SnapshotKind`]) and its number type ([`ScalarKind`]). They live with the
//! crate's other errors so that [`super::Error`] can wrap a [`SnapshotError`] without the errors
//! depending on the snapshot format (the snapshot module re-exports all three).

use core::fmt;

use super::ParamError;
use crate::scalar::Scalar;

/// The format version this build writes (and the only one it reads); the snapshot module
/// re-exports it with the format.
pub const FORMAT_VERSION: u16 = 1;

/// What a snapshot holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum SnapshotKind {
    /// A bare [`Falcon`](crate::Falcon) network.
    Network,
    /// A [`TdFalcon`](crate::TdFalcon) agent.
    TdFalcon,
    /// An [`RFalcon`](crate::RFalcon) agent.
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

    pub(crate) const fn tag(self) -> u8 {
        match self {
            Self::Network => 0,
            Self::TdFalcon => 1,
            Self::RFalcon => 2,
        }
    }

    pub(crate) const fn from_tag(tag: u8) -> Option<Self> {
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

    pub(crate) const fn tag(self) -> u8 {
        match self {
            Self::F32 => 0,
            Self::I16F16 => 1,
        }
    }

    pub(crate) const fn from_tag(tag: u8) -> Option<Self> {
        match tag {
            0 => Some(Self::F32),
            1 => Some(Self::I16F16),
            _ => None,
        }
    }

    /// Whether `v` is in `[0, 1]` and exactly a value of this scalar.
    pub(crate) fn holds_unit(self, v: f32) -> bool {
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
    /// The bytes do not start with `MAGIC`: not a snapshot.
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
    /// The stored parameters fail [`Params::check`](crate::Params::check) (on `save`: the object's parameters,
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
