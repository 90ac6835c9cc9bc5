//! CRC-32 (IEEE 802.3, the zlib/PNG checksum) with a 1 KiB table built at compile time.
//!
//! Reflected polynomial `0xEDB8_8320`, initial value and final XOR `0xFFFF_FFFF`: identical
//! results to `crc32fast::hash`, so existing `.dsr` files stay valid. A table-per-byte
//! implementation instead of crc32fast's slice-by-16 keeps the flight-controller firmware
//! small (1 KiB of table instead of 16 KiB); the checksum runs once, at load time.

/// Reflected CRC-32 polynomial (IEEE 802.3).
const POLY: u32 = 0xEDB8_8320;

/// `TABLE[b]`: the CRC register after shifting byte `b` through eight polynomial steps.
static TABLE: [u32; 256] = build_table();

const fn build_table() -> [u32; 256] {
    let mut table = [0u32; 256];
    let mut b = 0;
    while b < 256 {
        let mut crc = b as u32;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ POLY
            } else {
                crc >> 1
            };
            bit += 1;
        }
        table[b] = crc;
        b += 1;
    }
    table
}

/// CRC-32 of `bytes` (same value as `crc32fast::hash`).
pub(crate) fn hash(bytes: &[u8]) -> u32 {
    let mut crc = 0xFFFF_FFFFu32;
    for &byte in bytes {
        // The index is the low byte of the register XOR the input byte, always < 256.
        crc = TABLE[usize::from((crc as u8) ^ byte)] ^ (crc >> 8);
    }
    !crc
}

#[cfg(test)]
mod tests {
    use super::hash;
    use rand::{RngCore, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn standard_check_value() {
        assert_eq!(hash(b"123456789"), 0xCBF4_3926);
        assert_eq!(hash(b""), 0);
    }

    #[test]
    fn matches_crc32fast_on_random_inputs() {
        let mut rng = ChaCha8Rng::seed_from_u64(0xC3C3);
        let mut buf = [0u8; 4096];
        rng.fill_bytes(&mut buf);
        // Every length up to 300 (covers crc32fast's SIMD/slice-by-16 block boundaries),
        // then a few long ones.
        for len in (0..300).chain([1000, 4095, 4096]) {
            assert_eq!(hash(&buf[..len]), crc32fast::hash(&buf[..len]), "len {len}");
        }
    }
}
