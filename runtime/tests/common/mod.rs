//! Shared helpers for the runtime's integration tests: seeded observations and models.
#![allow(dead_code)]

use dsrnet_runtime::{
    random_model_bytes, Architecture, Entity, EntityKind, Features, OwnState, D_ENT, D_OWN,
    MAX_ENTITIES,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A copy of some bytes at a chosen address alignment: `offset` bytes past a 4-aligned one.
pub struct PlacedBytes {
    words: Vec<u32>,
    offset: usize,
    len: usize,
}

impl PlacedBytes {
    pub fn new(bytes: &[u8], offset: usize) -> Self {
        let mut words = vec![0u32; (bytes.len() + offset).div_ceil(4) + 1];
        bytemuck::cast_slice_mut::<u32, u8>(&mut words)[offset..offset + bytes.len()]
            .copy_from_slice(bytes);
        PlacedBytes {
            words,
            offset,
            len: bytes.len(),
        }
    }

    pub fn bytes(&self) -> &[u8] {
        &bytemuck::cast_slice::<u32, u8>(&self.words)[self.offset..self.offset + self.len]
    }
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
