//! Snapshot helpers for `snapshot_decode`: resealing mutated bytes (a valid header length and
//! CRC, so that mutations reach the body checks instead of stopping at the CRC) and the checks
//! on whatever decodes.

use falcon_core::Snapshot;
use falcon_core::snapshot::{self, SnapshotInfo, SnapshotKind};
use falcon_core::{ActionSet, Falcon, Next, RFalcon, Scalar, TdFalcon};
use rand_core::SeedableRng;
use rand_pcg::Pcg32;

use crate::invariants::{check_network, check_outcome, check_unit};

/// CRC-32/ISO-HDLC, bitwise (independent of the core's implementation).
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

fn varint(mut n: u32, out: &mut Vec<u8>) {
    loop {
        let byte = (n & 0x7F) as u8;
        n >>= 7;
        if n == 0 {
            out.push(byte);
            return;
        }
        out.push(byte | 0x80);
    }
}

/// Skips one varint (at most 5 bytes); `None` if the bytes end first.
fn skip_varint(bytes: &[u8]) -> Option<&[u8]> {
    let end = bytes.iter().take(5).position(|b| b & 0x80 == 0)?;
    Some(&bytes[end + 1..])
}

/// The snapshot of body `body`: magic, version 1, the body's length, the body, its CRC.
pub fn seal(body: &[u8]) -> Vec<u8> {
    let mut out = snapshot::MAGIC.to_vec();
    varint(u32::from(snapshot::FORMAT_VERSION), &mut out);
    varint(u32::try_from(body.len()).unwrap_or(u32::MAX), &mut out);
    out.extend_from_slice(body);
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// `bytes` with the header and CRC made valid: the body is what lies between the header (magic,
/// version and length, whatever their values) and the last four bytes.
pub fn reseal(bytes: &[u8]) -> Option<Vec<u8>> {
    let rest = skip_varint(skip_varint(bytes.get(4..)?)?)?;
    let body = rest.get(..rest.len().checked_sub(4)?)?;
    Some(seal(body))
}

/// Checks an object that loaded from untrusted bytes: the invariants, a save-load-save round
/// trip to the same bytes, agreement with `inspect`, and one learning step.
pub trait Decoded: Snapshot {
    /// What the snapshot must hold.
    const KIND: SnapshotKind;
    /// Saves.
    fn save_vec(&self) -> Result<Vec<u8>, falcon_core::SnapshotError> {
        save_into(Self::MAX_SNAPSHOT_LEN, |b| self.save(b).map(|s| s.len()))
    }
    /// The invariants, and the agreement with `info`.
    fn check(&self, info: &SnapshotInfo);
    /// One step of learning, with the invariants after it.
    fn exercise(&mut self);
}

fn save_into(
    len: usize,
    save: impl FnOnce(&mut [u8]) -> Result<usize, falcon_core::SnapshotError>,
) -> Result<Vec<u8>, falcon_core::SnapshotError> {
    let mut buf = vec![0u8; len];
    let n = save(&mut buf)?;
    buf.truncate(n);
    Ok(buf)
}

const PROBES: [[f32; 4]; 3] = [[0.0; 4], [1.0; 4], [0.25, 0.75, 0.5, 0.5]];

fn check_info<S: Scalar, const ST: usize, const AC: usize, const CAP: usize>(
    net: &Falcon<S, ST, AC, CAP>,
    info: &SnapshotInfo,
) {
    assert_eq!((info.state, info.action), (ST, AC));
    assert_eq!(info.nodes, net.len());
    assert_eq!(info.clock, net.clock());
    assert!(info.nodes <= info.capacity);
    check_network(net);
}

impl<S: Scalar, const CAP: usize> Decoded for Falcon<S, 4, 3, CAP> {
    const KIND: SnapshotKind = SnapshotKind::Network;
    fn check(&self, info: &SnapshotInfo) {
        check_info(self, info);
    }
    fn exercise(&mut self) {
        let gamma = self.contribution();
        for s in &PROBES {
            let p = falcon_core::Pattern::new(s, &[0.0, 1.0, 0.0], &[0.5, 0.5], Default::default())
                .unwrap();
            let _ = self.predict(&p, &gamma);
            let len = self.len();
            let out = self.learn(&p, &gamma);
            check_outcome(&out, len, self.len(), CAP);
            self.end_step();
            self.prune();
            check_network(self);
        }
    }
}

impl<S: Scalar, const CAP: usize> Decoded for TdFalcon<S, 4, 3, CAP> {
    const KIND: SnapshotKind = SnapshotKind::TdFalcon;
    fn check(&self, info: &SnapshotInfo) {
        check_info(self.network(), info);
        check_unit("epsilon", self.epsilon());
        assert!(self.next_action().is_none_or(|a| a < 3));
        for s in &PROBES {
            for q in self
                .q_values(s, ActionSet::all(3))
                .unwrap()
                .iter()
                .flatten()
            {
                check_unit("Q", *q);
            }
        }
    }
    fn exercise(&mut self) {
        let mut rng = Pcg32::seed_from_u64(1);
        for (i, s) in PROBES.iter().enumerate() {
            let a = self.act(s, ActionSet::all(3), &mut rng).unwrap();
            assert!(a < 3);
            let next = Next::Continue {
                state: &PROBES[(i + 1) % 3],
                valid: ActionSet::all(3),
            };
            let len = self.network().len();
            let report = self.learn(0.5, next, &mut rng).unwrap();
            check_unit("Q", report.q);
            check_unit("Q_new", report.q_new);
            check_outcome(&report.outcome, len, self.network().len(), CAP);
            check_network(self.network());
        }
        self.end_trial();
        check_unit("epsilon", self.epsilon());
    }
}

impl<S: Scalar, const CAP: usize> Decoded for RFalcon<S, 4, 3, CAP> {
    const KIND: SnapshotKind = SnapshotKind::RFalcon;
    fn check(&self, info: &SnapshotInfo) {
        check_info(self.network(), info);
        check_unit("previous reward", self.previous_reward());
    }
    fn exercise(&mut self) {
        let mut rng = Pcg32::seed_from_u64(1);
        for s in &PROBES {
            let a = self.act(s, ActionSet::all(3), &mut rng).unwrap();
            assert!(a < 3);
            let len = self.network().len();
            let report = self.learn(0.25, false).unwrap();
            if let Some(o) = report.outcome {
                check_outcome(&o, len, self.network().len(), CAP);
            }
            check_network(self.network());
        }
    }
}

/// Loads `bytes` as `T`; whatever loads must satisfy every invariant, agree with `inspect`,
/// survive a save-load-save round trip to the same bytes and learn.
pub fn check_decode<T: Decoded, S: Scalar>(bytes: &[u8]) {
    let Ok(mut obj) = T::load(bytes) else {
        return;
    };
    let info =
        snapshot::inspect(bytes).unwrap_or_else(|e| panic!("loads, but inspect refuses it: {e:?}"));
    assert_eq!(info.kind, T::KIND);
    assert_eq!(info.scalar.name(), S::NAME);
    assert_eq!(info.len, bytes.len());
    obj.check(&info);
    // Whatever loads saves again (`load` refuses parameters that `save` would), to bytes that
    // load and save to the same bytes.
    let saved = obj
        .save_vec()
        .unwrap_or_else(|e| panic!("a loaded object does not save: {e:?}"));
    let again = T::load(&saved).unwrap_or_else(|e| panic!("a re-saved snapshot fails: {e:?}"));
    assert_eq!(
        again.save_vec().as_ref(),
        Ok(&saved),
        "save-load-save differs"
    );
    obj.exercise();
}
