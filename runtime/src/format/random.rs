//! Seeded random models for demos, tests and benchmarks (needs `alloc`).

use alloc::vec::Vec;

use crate::arch::Architecture;
use crate::format::{write_model, WriteError};

/// SplitMix64 (Steele, Lea, Flood 2014): tiny, seeded, good enough for initial weights, and
/// it keeps `rand` out of the runtime's dependencies.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    fn next_signed_unit(&mut self) -> f32 {
        // 24 random mantissa bits → [0, 1) exactly representable in f32.
        let u = (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32;
        2.0 * u - 1.0
    }
}

/// Random weights for `arch`, in file order: weights Xavier-uniform
/// (`±sqrt(6 / (fan_in + fan_out))`), biases uniform in ±0.1 so the bias paths are exercised.
pub fn random_tensors(arch: &Architecture, seed: u64) -> Vec<(&'static str, Vec<f32>)> {
    let mut rng = SplitMix64(seed);
    arch.expected_tensors()
        .iter()
        .map(|t| {
            let limit = match t.shape.as_slice() {
                [rows, cols] => libm::sqrtf(6.0 / (*rows + *cols) as f32),
                _ => 0.1,
            };
            let values = (0..t.len())
                .map(|_| limit * rng.next_signed_unit())
                .collect();
            (t.name, values)
        })
        .collect()
}

/// A valid `.dsr` file for `arch` with [`random_tensors`] weights.
pub fn random_model_bytes(arch: &Architecture, seed: u64) -> Result<Vec<u8>, WriteError> {
    let tensors = random_tensors(arch, seed);
    let named: Vec<(&str, &[f32])> = tensors.iter().map(|(n, v)| (*n, v.as_slice())).collect();
    write_model(arch, &named)
}
