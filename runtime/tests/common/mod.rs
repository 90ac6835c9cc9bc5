//! Shared helpers for the runtime's integration tests: seeded observations and models.
#![allow(dead_code)]

use dsrnet_runtime::format::HEADER_LEN;
use dsrnet_runtime::{
    random_model_bytes, Architecture, Entity, EntityKind, Features, LoadError, Model, ModelSpec,
    OwnState, D_ENT, D_OWN, MAX_ENTITIES,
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

/// Loads a model that owns a copy of `bytes`.
pub fn load(bytes: &[u8]) -> Result<Model<'static>, LoadError> {
    Model::from_bytes_owned(bytes)
}

/// The format version a file's header declares (bytes 4..6).
pub fn version(bytes: &[u8]) -> u16 {
    u16::from_le_bytes([bytes[4], bytes[5]])
}

/// The spec and the tensor data of a valid file.
pub fn parts(bytes: &[u8]) -> (ModelSpec, Vec<f32>) {
    let model = load(bytes).unwrap();
    let spec_len = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    let data_start = (HEADER_LEN + spec_len).div_ceil(16) * 16;
    let data = bytes[data_start..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    (model.spec().clone(), data)
}

/// Recomputes the header's CRC so a mutation reaches the spec decoder and the validator.
pub fn fix_crc(bytes: &mut [u8]) {
    if bytes.len() >= HEADER_LEN {
        let crc = crc32fast::hash(&bytes[HEADER_LEN..]);
        bytes[16..20].copy_from_slice(&crc.to_le_bytes());
    }
}

/// The bytes of a shipped model, `models/pathway-v1/<name>`.
pub fn shipped(name: &str) -> Vec<u8> {
    let path = format!("{}/../models/pathway-v1/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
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
