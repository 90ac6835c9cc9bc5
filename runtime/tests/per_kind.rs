//! Per-kind attention (`Attention::PerKind`, format version 2): round trip, the version each
//! attention is written as, what each pool sees, order invariance, and the new errors.

mod common;

use common::{
    assert_close, load, parts, random_entities, random_features, random_own, rng, shipped, version,
    PlacedBytes,
};
use dsrnet_runtime::format::{encode_raw, HEADER_LEN};
use dsrnet_runtime::kernels::{Blocked, Nalgebra};
use dsrnet_runtime::{
    random_model_bytes, random_tensors, reference, write_model, Architecture, Attention,
    EntityKind, Features, LoadError, Model, Observation, Scratch, StudentScratch, MAX_D_MODEL,
    MAX_ENTITIES, MAX_HIDDEN,
};
use proptest::prelude::*;
use rand::seq::SliceRandom;

fn per_kind(arch: Architecture) -> Architecture {
    arch.with_attention(Attention::PerKind)
}

#[test]
fn a_per_kind_model_round_trips_as_version_2() {
    for arch in [
        per_kind(Architecture::student()),
        per_kind(Architecture::teacher()),
    ] {
        let tensors = random_tensors(&arch, 5);
        let named: Vec<(&str, &[f32])> = tensors.iter().map(|(n, v)| (*n, v.as_slice())).collect();
        let bytes = write_model(&arch, &named).unwrap();
        assert_eq!(version(&bytes), 2);
        let placed = PlacedBytes::new(&bytes, 0);
        let in_place = Model::from_bytes(placed.bytes()).unwrap();
        assert_eq!(in_place.architecture(), &arch);
        assert_eq!(in_place.architecture().attention(), Attention::PerKind);
        let d = arch.d_model as usize;
        assert_eq!(in_place.tensor("attn.o.w").unwrap().len(), d * 2 * d);
        for (name, values) in &tensors {
            assert_eq!(in_place.tensor(name).unwrap(), values.as_slice(), "{name}");
        }
        let mut buffer = vec![0.0; Model::required_buffer_len(&bytes).unwrap()];
        let copied = Model::from_bytes_in(&bytes, &mut buffer).unwrap();
        let owned = load(&bytes).unwrap();
        let (spec, data) = parts(&bytes);
        // The spec re-encodes to the same bytes: the attention survives the trip.
        assert_eq!(encode_raw(&spec, &data).unwrap(), bytes);

        let mut r = rng(3);
        let mut scratch = Scratch::new();
        for n in [0, 1, 5, 12, 30] {
            let ents = random_entities(&mut r, n);
            let obs = Observation {
                own: random_own(&mut r),
                entities: &ents,
            };
            let a = in_place.decide(&obs, &mut scratch);
            assert_eq!(a.fallback, None);
            assert_eq!(a, copied.decide(&obs, &mut scratch));
            assert_eq!(a, owned.decide(&obs, &mut scratch));
        }
    }
}

#[test]
fn shared_models_are_still_written_as_version_1_byte_for_byte() {
    // Re-writing every shipped file (models/, archive included) from its own tensors gives
    // the shipped bytes.
    fn dsr_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dsr_files(&path, out);
            } else if path.extension().is_some_and(|e| e == "dsr") {
                out.push(path);
            }
        }
    }
    let mut files = Vec::new();
    dsr_files(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models"),
        &mut files,
    );
    assert!(files.len() >= 2, "{files:?}");
    for path in &files {
        let name = path.display();
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(version(&bytes), 1, "{name}");
        let model = load(&bytes).unwrap();
        assert_eq!(model.architecture().attention(), Attention::Shared);
        let arch = model.architecture().clone();
        let tensors: Vec<(&str, &[f32])> = arch
            .expected_tensors()
            .iter()
            .map(|t| (t.name, model.tensor(t.name).unwrap()))
            .collect();
        assert_eq!(write_model(&arch, &tensors).unwrap(), bytes, "{name}");
    }
    let bytes = random_model_bytes(&Architecture::student(), 1).unwrap();
    assert_eq!(version(&bytes), 1);
}

#[test]
fn a_version_1_file_decides_exactly_as_the_shared_forward() {
    // The shipped student against the textbook reference, and bit for bit between the
    // student-sized and the default scratch (which take different fixed/general copies).
    let model = load(&shipped("student.dsr")).unwrap();
    let mut big = Scratch::new();
    let mut small = StudentScratch::zeroed();
    let mut r = rng(17);
    for n in 0..=MAX_ENTITIES {
        let f = random_features(&mut r, n);
        let q = model.q_values(&f, &mut big);
        // Trained weights on arbitrary features give Q-values in the tens: a tolerance
        // relative to the largest keeps the small ones from failing on cancellation alone.
        let scale = q.iter().fold(1f32, |m, v| m.max(v.abs()));
        let slow = reference::q_values(&model, &f);
        assert_close(&q, &slow, 1e-5 * scale, &format!("n={n}"));
        let q_small = model.q_values(&f, &mut small);
        assert_eq!(q.map(f32::to_bits), q_small.map(f32::to_bits), "n={n}");
    }
}

/// Every backend and both scratch sizes against the reference.
fn check_against_reference(model: &Model<'_>, f: &Features, what: &str) {
    let mut big = Scratch::new();
    let slow = reference::q_values(model, f);
    let blocked = model.q_values_with::<Blocked, MAX_D_MODEL, MAX_HIDDEN>(f, &mut big);
    let nalgebra = model.q_values_with::<Nalgebra, MAX_D_MODEL, MAX_HIDDEN>(f, &mut big);
    assert_close(&blocked, &slow, 1e-5, what);
    assert_close(&nalgebra, &slow, 1e-5, what);
    #[cfg(feature = "faer")]
    {
        use dsrnet_runtime::kernels::Faer;
        let faer = model.q_values_with::<Faer, MAX_D_MODEL, MAX_HIDDEN>(f, &mut big);
        assert_close(&faer, &slow, 1e-5, what);
    }
    if model.fits_scratch::<16, 32>() {
        let small = model.q_values(f, &mut StudentScratch::zeroed());
        assert_eq!(blocked.map(f32::to_bits), small.map(f32::to_bits), "{what}");
    }
}

#[test]
fn per_kind_presets_agree_with_the_reference_for_every_entity_count() {
    for (arch, seed) in [
        (per_kind(Architecture::student()), 1),
        (per_kind(Architecture::teacher()), 2),
    ] {
        let model = load(&random_model_bytes(&arch, seed).unwrap()).unwrap();
        let mut r = rng(seed);
        for n in 0..=MAX_ENTITIES {
            for _ in 0..3 {
                let f = random_features(&mut r, n);
                check_against_reference(&model, &f, &format!("d={} n={n}", arch.d_model));
            }
        }
    }
}

/// A per-kind student whose `attn.o.w` keeps only one pool's half (`keep` 0: UAVs, 1:
/// obstacles), and the shared student whose `attn.o.w` is that half.
fn half_models(keep: usize) -> (Model<'static>, Model<'static>) {
    let arch = per_kind(Architecture::student());
    let d = arch.d_model as usize;
    let mut tensors = random_tensors(&arch, 9);
    let mut half = Vec::new();
    for (name, v) in &mut tensors {
        if *name == "attn.o.w" {
            for row in v.chunks_exact_mut(2 * d) {
                half.extend_from_slice(&row[keep * d..(keep + 1) * d]);
                row[(1 - keep) * d..(2 - keep) * d].fill(0.0);
            }
        }
    }
    let named: Vec<(&str, &[f32])> = tensors.iter().map(|(n, v)| (*n, v.as_slice())).collect();
    let pk = load(&write_model(&arch, &named).unwrap()).unwrap();
    let shared: Vec<(&str, &[f32])> = named
        .iter()
        .map(|&(n, v)| {
            if n == "attn.o.w" {
                (n, &half[..])
            } else {
                (n, v)
            }
        })
        .collect();
    let sh = load(&write_model(&Architecture::student(), &shared).unwrap()).unwrap();
    (pk, sh)
}

/// `f` with only the rows of `kind`.
fn only(f: &Features, kind: EntityKind) -> Features {
    let mut g = Features {
        n_entities: 0,
        ..f.clone()
    };
    for j in 0..f.n_entities {
        if f.kinds[j] == kind {
            g.entities[g.n_entities] = f.entities[j];
            g.kinds[g.n_entities] = kind;
            g.n_entities += 1;
        }
    }
    g
}

#[test]
fn with_no_obstacles_the_obstacle_pool_is_the_own_tokens_value() {
    // Obstacle half only: whatever UAVs are sensed, the output is that of attention over e_0
    // alone (α = 1, o_obs = W_v e_0 + b_v), which the shared model computes for n = 0.
    let (pk, sh) = half_models(1);
    let mut scratch = Scratch::new();
    let mut r = rng(4);
    for n in [0, 1, 4, 8, 16] {
        let f = only(&random_features(&mut r, n), EntityKind::Uav);
        let alone = Features {
            n_entities: 0,
            ..f.clone()
        };
        let q = pk.q_values(&f, &mut scratch);
        assert_close(
            &q,
            &sh.q_values(&alone, &mut scratch),
            1e-5,
            &format!("n={n}"),
        );
        assert_close(
            &q,
            &pk.q_values(&alone, &mut scratch),
            1e-5,
            &format!("n={n}"),
        );
    }
}

#[test]
fn each_pool_sees_only_its_kind() {
    // UAV half only: the obstacles do not matter, and the UAV pool is the shared attention
    // over e_0 and the UAVs. Obstacle half only: likewise the other way round.
    let mut scratch = Scratch::new();
    let mut r = rng(5);
    for (keep, kind) in [(0, EntityKind::Uav), (1, EntityKind::Obstacle)] {
        let (pk, sh) = half_models(keep);
        for n in [2, 7, 16] {
            let f = random_features(&mut r, n);
            let mine = only(&f, kind);
            let q = pk.q_values(&f, &mut scratch);
            assert_close(
                &q,
                &pk.q_values(&mine, &mut scratch),
                1e-5,
                "other kind removed",
            );
            assert_close(
                &q,
                &sh.q_values(&mine, &mut scratch),
                1e-5,
                "shared over one kind",
            );
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn entity_order_within_and_across_kinds_does_not_matter(seed in any::<u64>(), n in 0usize..=MAX_ENTITIES) {
        let model = load(&random_model_bytes(&per_kind(Architecture::student()), 21).unwrap()).unwrap();
        let mut r = rng(seed);
        let f = random_features(&mut r, n);
        let mut order: Vec<usize> = (0..n).collect();
        order.shuffle(&mut r);
        let mut g = f.clone();
        for (to, &from) in order.iter().enumerate() {
            g.entities[to] = f.entities[from];
            g.kinds[to] = f.kinds[from];
        }
        let mut scratch = Scratch::new();
        assert_close(&model.q_values(&f, &mut scratch), &model.q_values(&g, &mut scratch), 1e-5, "shuffled");
    }

    #[test]
    fn random_per_kind_architectures_agree_with_the_reference(
        d_head in 1u16..=8,
        heads_log in 0usize..4,
        mlp in proptest::collection::vec(1u16..=48, 1..=4),
        seed in any::<u64>(),
        n in 0usize..=MAX_ENTITIES,
    ) {
        let n_heads = 1u16 << heads_log;
        let arch = per_kind(Architecture::new(d_head * n_heads, n_heads, &mlp).unwrap());
        let model = load(&random_model_bytes(&arch, seed).unwrap()).unwrap();
        let f = random_features(&mut rng(seed ^ 0xfeed), n);
        check_against_reference(&model, &f, &format!("{arch:?} n={n}"));
    }

    #[test]
    fn mutated_per_kind_files_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
    ) {
        let mut bytes = random_model_bytes(&per_kind(Architecture::student()), 3).unwrap();
        for (at, value) in &edits {
            let i = at.index(400);
            bytes[i] = *value;
        }
        let crc = crc32fast::hash(&bytes[HEADER_LEN..]);
        bytes[16..20].copy_from_slice(&crc.to_le_bytes());
        if let Ok(model) = load(&bytes) {
            let mut r = rng(1);
            let ents = random_entities(&mut r, 6);
            let d = model.decide(&Observation { own: random_own(&mut r), entities: &ents }, &mut Scratch::new());
            prop_assert!(d.q.iter().all(|q| q.is_finite()) || d.fallback.is_some());
        }
    }
}

/// `bytes` with header version `v` and a fixed checksum (the version is outside the CRC).
fn relabelled(bytes: &[u8], v: u16) -> Vec<u8> {
    let mut b = bytes.to_vec();
    b[4..6].copy_from_slice(&v.to_le_bytes());
    b
}

#[test]
fn unknown_versions_and_attention_codes_are_named() {
    let pk = random_model_bytes(&per_kind(Architecture::student()), 2).unwrap();
    let shared = random_model_bytes(&Architecture::student(), 2).unwrap();
    for (bytes, v) in [(&pk, 0u16), (&pk, 3), (&shared, 7)] {
        let err = load(&relabelled(bytes, v)).unwrap_err();
        assert_eq!(err, LoadError::UnsupportedVersion { found: v });
        assert_eq!(
            err.to_string(),
            format!("unsupported .dsr format version: expected 1 or 2, found {v}")
        );
    }
    // A version-1 spec read as version 2 runs out of bytes where the attention would be; a
    // version-2 spec read as version 1 leaves the attention byte over.
    assert!(matches!(
        load(&relabelled(&shared, 2)).unwrap_err(),
        LoadError::SpecDecode { .. }
    ));
    assert!(matches!(
        load(&relabelled(&pk, 1)).unwrap_err(),
        LoadError::SpecTrailingBytes { .. }
    ));
    // The attention code is the spec's last byte; 7 is no attention kind.
    let spec_len = u32::from_le_bytes(pk[8..12].try_into().unwrap()) as usize;
    let mut bad = pk.clone();
    assert_eq!(bad[HEADER_LEN + spec_len - 1], 1);
    bad[HEADER_LEN + spec_len - 1] = 7;
    let crc = crc32fast::hash(&bad[HEADER_LEN..]);
    bad[16..20].copy_from_slice(&crc.to_le_bytes());
    let err = load(&bad).unwrap_err();
    assert_eq!(err, LoadError::UnknownAttention { found: 7 });
    assert_eq!(
        err.to_string(),
        "architecture attention: expected 0 (shared) or 1 (per-kind), found 7"
    );
    // A per-kind table with a shared-sized attn.o.w is a shape error, named.
    let (mut spec, data) = parts(&pk);
    spec.architecture.set_attention(Attention::Shared);
    let err = load(&encode_raw(&spec, &data).unwrap()).unwrap_err();
    assert!(
        matches!(
            err,
            LoadError::ShapeMismatch {
                name: "attn.o.w",
                ..
            }
        ),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        "tensor \"attn.o.w\": expected shape [16, 16], found [16, 32]"
    );
}
