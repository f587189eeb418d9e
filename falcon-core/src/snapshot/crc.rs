//! The CRC that guards a snapshot (field 13 of the format): CRC-32/ISO-HDLC, the zlib and PNG
//! CRC (reflected polynomial 0xEDB88320, initial value and final XOR 0xFFFFFFFF).

/// CRC-32/ISO-HDLC (reflected polynomial 0xEDB88320, initial value and final XOR 0xFFFFFFFF),
/// four bits at a time from a 16-entry table (64 bytes of flash).
#[derive(Debug, Clone, Copy)]
pub(super) struct Crc32(u32);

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
    pub(super) const fn new() -> Self {
        Self(0xFFFF_FFFF)
    }

    pub(super) fn update(&mut self, bytes: &[u8]) {
        let nibble = |crc: u32| (crc >> 4) ^ CRC_NIBBLES[(crc & 0xF) as usize];
        let mut crc = self.0;
        for &b in bytes {
            crc = nibble(nibble(crc ^ u32::from(b)));
        }
        self.0 = crc;
    }

    pub(super) const fn finish(self) -> u32 {
        !self.0
    }
}

pub(super) fn crc32(bytes: &[u8]) -> u32 {
    let mut c = Crc32::new();
    c.update(bytes);
    c.finish()
}

#[cfg(test)]
mod tests {
    use super::crc32;

    #[test]
    fn crc_is_the_standard_crc32() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }
}
