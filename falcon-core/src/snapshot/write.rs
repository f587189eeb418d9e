//! Writing a snapshot: the fields in order into a caller's sink, with the running CRC.

use serde::Serialize;

use super::crc::Crc32;
use super::wire::{Counters, ParamsWire, Shape, TdTail};
use super::{CRC_LEN, FORMAT_VERSION, MAGIC, Saved, ScalarKind, SnapshotError};
use crate::network::Falcon;
use crate::params::Params;
use crate::scalar::Scalar;

/// Where encoded bytes go: a caller's sink, with a running CRC and byte count.
pub(crate) struct Sink<'w> {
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
    pub(super) fn put<T: Serialize + ?Sized>(&mut self, value: &T) -> Result<(), SnapshotError> {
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
pub(crate) enum Tail {
    None,
    Td(TdTail),
    Reactive(f32),
}

/// Fields 10 and 11 of a network: the clock, the counters and the nodes.
pub(super) fn network<S: Scalar, const STATE: usize, const ACTION: usize, const CAP: usize>(
    net: &Falcon<S, STATE, ACTION, CAP>,
    out: &mut Sink<'_>,
) -> Result<(), SnapshotError> {
    let stats = net.stats();
    out.put(&Counters {
        clock: net.clock(),
        evictions: stats.evictions,
        drops: stats.drops,
        pruned: stats.pruned,
        overwrites: stats.overwrites,
        nodes: to_u32(net.len()),
    })?;
    for node in net.categories() {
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
    Ok(())
}

/// Everything a snapshot of `T` holds, borrowed from the object being saved.
pub(super) struct Parts<'a, T> {
    object: &'a T,
    /// The parameters the object runs with (field 9).
    params: Params,
}

impl<'a, T: Saved> Parts<'a, T> {
    pub(super) fn of(object: &'a T) -> Self {
        let mut params = Params::delayed_reward();
        object.export_params(&mut params);
        Self { object, params }
    }

    /// Fields 4-12.
    fn body(&self, out: &mut Sink<'_>) -> Result<(), SnapshotError> {
        let [state, action, capacity] = T::SHAPE;
        out.put(&Shape {
            kind: T::KIND.tag(),
            scalar: T::scalar().map_or(u8::MAX, ScalarKind::tag),
            state: to_u32(state),
            action: to_u32(action),
            capacity: to_u32(capacity),
        })?;
        out.put(&ParamsWire::from(&self.params))?;
        self.object.write_network(out)?;
        match self.object.tail() {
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
    pub(super) fn check(&self) -> Result<(), SnapshotError> {
        self.params
            .check()
            .map(|_| ())
            .map_err(SnapshotError::InvalidParams)
    }

    /// The size of the whole snapshot.
    pub(super) fn len(&self) -> usize {
        let body = self.body_len();
        let header = 4 + varint_len(u32::from(FORMAT_VERSION)) + varint_len(to_u32(body));
        header + body + CRC_LEN
    }

    /// Writes the whole snapshot; returns its size.
    pub(super) fn write(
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
        let crc = core::mem::replace(&mut out.crc, Crc32::new()).finish();
        out.put(&crc.to_le_bytes())?;
        Ok(out.len)
    }

    /// Writes the snapshot into `buf`; returns the written prefix.
    pub(super) fn save<'b>(&self, buf: &'b mut [u8]) -> Result<&'b mut [u8], SnapshotError> {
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
pub(super) fn to_u32(n: usize) -> u32 {
    u32::try_from(n).unwrap_or(u32::MAX)
}

/// The size of the varint encoding of `n`.
pub(super) const fn varint_len(n: u32) -> usize {
    match n {
        0..0x80 => 1,
        0x80..0x4000 => 2,
        0x4000..0x20_0000 => 3,
        0x20_0000..0x1000_0000 => 4,
        _ => 5,
    }
}
