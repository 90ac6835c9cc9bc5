//! Shared helpers for the runtime's integration tests: seeded observations and models.
#![allow(dead_code)]

use dsrnet_runtime::{
    random_model_bytes, Architecture, Entity, EntityKind, Features, OwnState, D_ENT, D_OWN,
    MAX_ENTITIES,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Bytes of a seeded random model, copied into a `u32` buffer so they are 4-byte aligned.
pub struct AlignedBytes {
    words: Vec<u32>,
    len: usize,
}

impl AlignedBytes {
    pub fn new(bytes: &[u8]) -> Self {
        let mut words = vec![0u32; bytes.len().div_ceil(4)];
        for (i, b) in bytes.iter().enumerate() {
            let shift = 8 * (i % 4);
            words[i / 4] |= u32::from(*b) << shift;
        }
        AlignedBytes {
            words,
            len: bytes.len(),
        }
    }

    pub fn bytes(&self) -> &[u8] {
        &bytemuck_bytes(&self.words)[..self.len]
    }
}

/// `&[u32]` as bytes (little-endian test hosts only, checked).
fn bytemuck_bytes(words: &[u32]) -> &[u8] {
    assert!(cfg!(target_endian = "little"));
    // Safe reinterpretation through a checked cast provided by the runtime's dependency.
    bytemuck::cast_slice(words)
}

pub fn model_bytes(arch: &Architecture, seed: u64) -> Vec<u8> {
    random_model_bytes(arch, seed).expect("valid architecture")
}

pub fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

pub fn random_own(rng: &mut ChaCha8Rng) -> OwnState {
    let mut c = [0.0; 6];
    for v in &mut c {
        *v = rng.random_range(-0.5..8.0);
    }
    OwnState {
        vel_mps: [
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-1.0..1.0),
        ],
        goal_rel_m: [
            rng.random_range(-40.0..40.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(-3.0..3.0),
        ],
        wall_clearance_m: c,
        radius_m: 0.2,
    }
}

pub fn random_entity(rng: &mut ChaCha8Rng) -> Entity {
    let kind = if rng.random_bool(0.5) {
        EntityKind::Uav
    } else {
        EntityKind::Obstacle
    };
    Entity {
        kind,
        rel_pos_m: [
            rng.random_range(-5.0..5.0),
            rng.random_range(-5.0..5.0),
            rng.random_range(-3.0..3.0),
        ],
        rel_vel_mps: [
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
            rng.random_range(-1.0..1.0),
        ],
        radius_m: rng.random_range(0.0..0.6),
    }
}

pub fn random_entities(rng: &mut ChaCha8Rng, n: usize) -> Vec<Entity> {
    (0..n).map(|_| random_entity(rng)).collect()
}

/// Features with arbitrary values in ±3 (not necessarily reachable by the featurizer).
pub fn random_features(rng: &mut ChaCha8Rng, n: usize) -> Features {
    let mut f = Features::default();
    for v in &mut f.own[..D_OWN] {
        *v = rng.random_range(-3.0..3.0);
    }
    for j in 0..n.min(MAX_ENTITIES) {
        for v in &mut f.entities[j][..D_ENT] {
            *v = rng.random_range(-3.0..3.0);
        }
        f.kinds[j] = if rng.random_bool(0.5) {
            EntityKind::Uav
        } else {
            EntityKind::Obstacle
        };
    }
    f.n_entities = n.min(MAX_ENTITIES);
    f
}

/// `|a - b| <= tol · max(1, |a|, |b|)` for every element.
pub fn assert_close(a: &[f32], b: &[f32], tol: f32, what: &str) {
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        let scale = 1f32.max(x.abs()).max(y.abs());
        assert!(
            (x - y).abs() <= tol * scale,
            "{what}: element {i}: {x} vs {y} (tol {tol})\n{a:?}\n{b:?}"
        );
    }
}
