//! SplitMix64 (Steele, Lea, Flood 2014): a tiny seeded generator, integer-only, so it
//! produces the same numbers on every target. The runtime uses it for its seeded random
//! models; the deployment fixtures for their observation set. It keeps `rand` out of the
//! runtime's dependencies. Not for anything that needs statistical strength or secrecy.

/// The generator's state: one 64-bit counter.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator started at `seed`.
    pub const fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)` from the top 24 bits: a 24-bit integer converts to `f32` exactly
    /// and the scale is a power of two, so the value is the same on every target.
    pub fn next_unit_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / 16_777_216.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_first_outputs_and_unit_range() {
        // The reference sequence of SplitMix64 from seed 0.
        let mut r = SplitMix64::new(0);
        assert_eq!(r.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(r.next_u64(), 0x6E78_9E6A_A1B9_65F4);
        let mut r = SplitMix64::new(42);
        for _ in 0..1000 {
            let u = r.next_unit_f32();
            assert!((0.0..1.0).contains(&u));
        }
    }
}
