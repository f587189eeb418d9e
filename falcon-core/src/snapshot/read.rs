//! Reading a snapshot: every check of the module docs, in order, before anything is built.

use serde::Deserialize;

use super::crc::crc32;
use super::wire::{Counters, ParamsWire, Shape, TdTail};
use super::write::{Parts, Tail};
use super::{
    CRC_LEN, FORMAT_VERSION, MAGIC, Saved, ScalarKind, SnapshotError, SnapshotInfo, SnapshotKind,
};
use crate::network::{Falcon, Stats};
use crate::params::{Config, Params};
use crate::scalar::Scalar;

/// A cursor over bytes that decodes postcard values.
#[derive(Clone, Copy)]
pub(super) struct Reader<'a> {
    rest: &'a [u8],
}

impl core::fmt::Debug for Reader<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "Reader({} bytes left)", self.rest.len())
    }
}

impl<'a> Reader<'a> {
    /// Decodes the next value; a decoding failure is a malformed body.
    pub(super) fn take<T: Deserialize<'a>>(&mut self) -> Result<T, SnapshotError> {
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
pub(crate) struct Parsed<'a> {
    pub(super) info: SnapshotInfo,
    pub(super) config: Config,
    pub(super) stats: Stats,
    /// The node section (field 11 after the count).
    pub(super) nodes: Reader<'a>,
    pub(super) tail: Tail,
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
pub(super) fn parse(bytes: &[u8]) -> Result<Parsed<'_>, SnapshotError> {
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
    /// Checks that the snapshot fits the type `T`: the kind, the scalar, the widths and the
    /// capacity.
    pub(super) fn fits<T: Saved>(&self) -> Result<(), SnapshotError> {
        let info = &self.info;
        let [state, action, capacity] = T::SHAPE;
        if info.kind != T::KIND {
            return Err(SnapshotError::KindMismatch {
                expected: T::KIND,
                found: info.kind,
            });
        }
        if T::scalar() != Some(info.scalar) {
            return Err(SnapshotError::ScalarMismatch {
                expected: T::SCALAR_NAME,
                found: info.scalar,
            });
        }
        if [info.state, info.action] != [state, action] {
            return Err(SnapshotError::ShapeMismatch {
                expected: [state, action],
                found: [info.state, info.action],
            });
        }
        if info.nodes > capacity {
            return Err(SnapshotError::CapacityExceeded {
                nodes: info.nodes,
                capacity,
            });
        }
        Ok(())
    }

    /// Builds the network (after [`Parsed::fits`]).
    pub(super) fn network<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>(
        &self,
    ) -> Result<Falcon<S, STATE, ACTION, CAP>, SnapshotError> {
        let mut r = self.nodes;
        let nodes = (0..self.info.nodes).map_while(|_| read_node(&mut r).ok());
        let net = Falcon::from_parts(&self.config, nodes, self.info.clock, self.stats);
        // Cannot differ: the same bytes passed `check_nodes`.
        if net.len() == self.info.nodes {
            // Parameters valid as `f32` can round to invalid ones in `S` (I16F16: a choice
            // parameter or learning rate below 2⁻¹⁷ becomes 0). `save` refuses such a network,
            // so `load` does too, rather than build one that runs with them.
            Parts::of(&net).check()?;
            Ok(net)
        } else {
            Err(SnapshotError::Malformed {
                reason: "a node could not be decoded",
            })
        }
    }
}
