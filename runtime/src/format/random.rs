//! Seeded random models for demos, tests and benchmarks (needs `alloc`).

use alloc::vec::Vec;

use crate::arch::Architecture;
use crate::format::{write_model, WriteError};
use crate::splitmix::SplitMix64;

/// Random weights for `arch`, in file order: weights Xavier-uniform
/// (`±sqrt(6 / (fan_in + fan_out))`), biases uniform in ±0.1 so the bias paths are exercised.
pub fn random_tensors(arch: &Architecture, seed: u64) -> Vec<(&'static str, Vec<f32>)> {
    let mut rng = SplitMix64::new(seed);
    arch.expected_tensors()
        .iter()
        .map(|t| {
            let limit = match t.shape.as_slice() {
                [rows, cols] => libm::sqrtf(6.0 / (*rows + *cols) as f32),
                _ => 0.1,
            };
            let values = (0..t.len())
                // Uniform in [-1, 1).
                .map(|_| limit * (2.0 * rng.next_unit_f32() - 1.0))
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
