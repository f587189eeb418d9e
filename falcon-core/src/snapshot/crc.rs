//! The CRC that guards a snapshot (field 13 of the format): CRC-32/ISO-HDLC, the zlib and PNG
//! CRC (reflected polynomial 0xEDB88320, initial value and final XOR 0xFFFFFFFF), from the
//! `crc` crate without a lookup table: the smallest code, and a save's time goes to the flash
//! writes anyway (`docs/performance.md` compares it with the table-driven variants).

/// The algorithm.
const CRC: crc::Crc<u32, crc::NoTable> = crc::Crc::<u32, crc::NoTable>::new(&crc::CRC_32_ISO_HDLC);

/// A running CRC.
pub(super) struct Crc32(crc::Digest<'static, u32, crc::NoTable>);

impl Crc32 {
    pub(super) fn new() -> Self {
        Self(CRC.digest())
    }

    pub(super) fn update(&mut self, bytes: &[u8]) {
        self.0.update(bytes);
    }

    pub(super) fn finish(self) -> u32 {
        self.0.finalize()
    }
}

/// The CRC of `bytes`.
pub(super) fn crc32(bytes: &[u8]) -> u32 {
    CRC.checksum(bytes)
}

#[cfg(test)]
mod tests {
    use super::{Crc32, crc32};

    #[test]
    fn crc_is_the_standard_crc32() {
        // The check value of CRC-32/ISO-HDLC.
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
        let mut running = Crc32::new();
        running.update(b"1234");
        running.update(b"56789");
        assert_eq!(running.finish(), 0xCBF4_3926);
    }
}
