//! The `.dsr` format: round trip, in-place versus copied loading, and every corruption
//! giving the right `LoadError` (never a panic).

mod common;

use common::{fix_crc, load, model_bytes, parts, random_entities, random_own, rng, PlacedBytes};
use dsrnet_runtime::format::{encode_raw, HEADER_LEN};
use dsrnet_runtime::{
    random_tensors, write_model, Architecture, LoadError, Model, ModelSpec, Observation, Scratch,
    Shape, WriteError,
};
use proptest::prelude::*;

fn student_bytes() -> Vec<u8> {
    model_bytes(&Architecture::student(), 11)
}

fn shape(dims: &[u32]) -> Shape {
    Shape::from_slice(dims).unwrap()
}

#[test]
fn write_then_read_gives_identical_weights_and_decisions() {
    let arch = Architecture::teacher();
    let tensors = random_tensors(&arch, 5);
    let named: Vec<(&str, &[f32])> = tensors.iter().map(|(n, v)| (*n, v.as_slice())).collect();
    let bytes = write_model(&arch, &named).unwrap();
    let placed = PlacedBytes::new(&bytes, 0);
    let in_place = Model::from_bytes(placed.bytes()).unwrap();
    assert!(in_place.is_in_place());
    assert_eq!(in_place.architecture(), &arch);
    assert_eq!(in_place.param_count(), 53_065);
    for (name, values) in &tensors {
        assert_eq!(in_place.tensor(name).unwrap(), values.as_slice(), "{name}");
    }
    assert_eq!(in_place.tensor("attn.k.b"), None);

    let mut buffer = vec![0.0; Model::required_buffer_len(&bytes).unwrap()];
    assert_eq!(buffer.len(), 53_065);
    let copied = Model::from_bytes_in(&bytes, &mut buffer).unwrap();
    assert!(!copied.is_in_place());
    let owned = Model::from_bytes_owned(&bytes).unwrap();

    let mut r = rng(3);
    let mut scratch = Scratch::new();
    for n in [0, 1, 5, 12, 30] {
        let ents = random_entities(&mut r, n);
        let obs = Observation {
            own: random_own(&mut r),
            entities: &ents,
        };
        let d = in_place.decide(&obs, &mut scratch);
        assert_eq!(d, copied.decide(&obs, &mut scratch));
        assert_eq!(d, owned.decide(&obs, &mut scratch));
    }
}

#[test]
fn misaligned_bytes_are_refused_in_place_and_copied_to_identical_decisions() {
    let bytes = student_bytes();
    let aligned = PlacedBytes::new(&bytes, 0);
    let reference = Model::from_bytes(aligned.bytes()).unwrap();
    let mut r = rng(9);
    let ents = random_entities(&mut r, 10);
    let obs = Observation {
        own: random_own(&mut r),
        entities: &ents,
    };
    let mut scratch = Scratch::new();
    let want = reference.decide(&obs, &mut scratch);
    for offset in 1..4 {
        let placed = PlacedBytes::new(&bytes, offset);
        assert_eq!(
            Model::from_bytes(placed.bytes()).unwrap_err(),
            LoadError::UnalignedData {
                address_mod_4: offset as u8
            }
        );
        let mut buffer = vec![0.0; Model::required_buffer_len(placed.bytes()).unwrap()];
        let model = Model::from_bytes_or_copy(placed.bytes(), &mut buffer).unwrap();
        assert!(!model.is_in_place());
        assert_eq!(model.decide(&obs, &mut scratch), want);
    }
    let mut small = vec![0.0; 10];
    assert_eq!(
        Model::from_bytes_in(&bytes, &mut small).unwrap_err(),
        LoadError::BufferTooSmall {
            expected: 4_057,
            found: 10
        }
    );
}

#[test]
fn truncation_at_every_length_is_reported() {
    let bytes = student_bytes();
    for len in 0..bytes.len() {
        let expected_len = if len < HEADER_LEN {
            HEADER_LEN as u64
        } else {
            bytes.len() as u64
        };
        assert_eq!(
            load(&bytes[..len]).unwrap_err(),
            LoadError::Truncated {
                expected_len,
                found_len: len as u64
            },
            "prefix of {len} bytes"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert_eq!(
        load(&longer).unwrap_err(),
        LoadError::TrailingBytes {
            expected_len: bytes.len() as u64,
            found_len: bytes.len() as u64 + 1
        }
    );
}

#[test]
fn every_flipped_bit_is_reported() {
    let bytes = student_bytes();
    let mut corrupt = bytes.clone();
    for i in 0..bytes.len() {
        corrupt[i] ^= 1 << (i % 8);
        let err = load(&corrupt).unwrap_err();
        let ok = match i {
            0..4 => matches!(err, LoadError::BadMagic { .. }),
            4..6 => matches!(err, LoadError::UnsupportedVersion { .. }),
            6..8 => matches!(err, LoadError::UnsupportedFlags { .. }),
            // The spec length moves the end of the spec and maybe the tensor data.
            8..12 => matches!(
                err,
                LoadError::Truncated { .. }
                    | LoadError::TrailingBytes { .. }
                    | LoadError::SpecDecode { .. }
                    | LoadError::SpecTrailingBytes { .. }
                    | LoadError::NonZeroPadding { .. }
            ),
            12..16 => matches!(
                err,
                LoadError::Truncated { .. } | LoadError::TrailingBytes { .. }
            ),
            _ => matches!(err, LoadError::ChecksumMismatch { .. }),
        };
        assert!(ok, "byte {i}: {err:?}");
        corrupt[i] = bytes[i];
    }
}

#[test]
fn wrong_magic_and_version_are_named() {
    let bytes = student_bytes();
    let mut b = bytes.clone();
    b[..4].copy_from_slice(b"GGUF");
    assert_eq!(
        load(&b).unwrap_err(),
        LoadError::BadMagic { found: *b"GGUF" }
    );
    let mut b = bytes.clone();
    b[4..6].copy_from_slice(&3u16.to_le_bytes());
    let err = load(&b).unwrap_err();
    assert_eq!(err, LoadError::UnsupportedVersion { found: 3 });
    assert_eq!(
        err.to_string(),
        "unsupported .dsr format version: expected 1 or 2, found 3"
    );
}

/// Re-encodes `spec` and `data` with a correct checksum and returns the load error.
fn reencoded_error(spec: &ModelSpec, data: &[f32]) -> LoadError {
    load(&encode_raw(spec, data).unwrap()).unwrap_err()
}

#[test]
fn table_errors_with_a_valid_checksum_are_reported() {
    let (spec, data) = parts(&student_bytes());
    // The unmodified parts re-encode to a valid file.
    assert!(load(&encode_raw(&spec, &data).unwrap()).is_ok());

    let mut s = spec.clone();
    s.tensors[0].shape = shape(&[16, 12]);
    let err = reencoded_error(&s, &data);
    assert_eq!(
        err,
        LoadError::ShapeMismatch {
            name: "own.w",
            expected: shape(&[16, 13]),
            found: shape(&[16, 12])
        }
    );
    assert_eq!(
        err.to_string(),
        "tensor \"own.w\": expected shape [16, 13], found [16, 12]"
    );

    let mut s = spec.clone();
    s.tensors[3].shape = shape(&[16, 1]);
    assert!(matches!(
        reencoded_error(&s, &data),
        LoadError::ShapeMismatch {
            name: "ent.uav.b",
            ..
        }
    ));

    let mut s = spec.clone();
    s.tensors.remove(8);
    assert_eq!(
        reencoded_error(&s, &data),
        LoadError::MissingTensor { name: "attn.k.w" }
    );

    let mut s = spec.clone();
    s.tensors[8].name = "attn.k.b".try_into().unwrap();
    assert_eq!(
        reencoded_error(&s, &data),
        LoadError::UnexpectedTensor {
            name: "attn.k.b".try_into().unwrap()
        }
    );

    let mut s = spec.clone();
    let dup = s.tensors[1].clone();
    s.tensors.push(dup).unwrap();
    assert_eq!(
        reencoded_error(&s, &data),
        LoadError::DuplicateTensor { name: "own.b" }
    );

    let mut s = spec.clone();
    s.tensors[2].offset_elems = s.tensors[0].offset_elems + 5;
    assert_eq!(
        reencoded_error(&s, &data),
        LoadError::TensorsOverlap {
            first: "own.w",
            second: "ent.uav.w"
        }
    );

    let mut s = spec.clone();
    s.tensors[1].offset_elems = 4_050;
    assert_eq!(
        reencoded_error(&s, &data),
        LoadError::TensorOutOfBounds {
            name: "own.b",
            offset_elems: 4_050,
            len_elems: 16,
            data_len_elems: 4_057
        }
    );

    let mut longer = data.clone();
    longer.push(0.5);
    assert_eq!(
        reencoded_error(&spec, &longer),
        LoadError::TensorDataLength {
            expected: 4 * 4_057,
            found: 4 * 4_058
        }
    );
}

#[test]
fn non_finite_weights_with_a_valid_checksum_are_reported() {
    let (spec, data) = parts(&student_bytes());
    let head_w = spec
        .tensors
        .iter()
        .find(|t| t.name.as_str() == "head.w")
        .unwrap()
        .offset_elems as usize;
    for (at, bad) in [
        (0, f32::NAN),
        (17, f32::INFINITY),
        (head_w + 7, f32::NEG_INFINITY),
    ] {
        let mut d = data.clone();
        d[at] = bad;
        let want = if at == 0 {
            LoadError::NonFiniteWeight {
                name: "own.w",
                index: 0,
            }
        } else if at == 17 {
            LoadError::NonFiniteWeight {
                name: "own.w",
                index: 17,
            }
        } else {
            LoadError::NonFiniteWeight {
                name: "head.w",
                index: 7,
            }
        };
        assert_eq!(reencoded_error(&spec, &d), want);
    }
}

/// An edit of a valid spec that makes it invalid.
type SpecEdit = Box<dyn Fn(&mut ModelSpec)>;

#[test]
fn architecture_and_version_errors_are_reported() {
    let (spec, data) = parts(&student_bytes());
    let cases: Vec<(SpecEdit, LoadError)> = vec![
        (
            Box::new(|s| s.architecture.d_model = 256),
            LoadError::DimensionOutOfRange {
                field: "d_model",
                min: 1,
                max: 128,
                found: 256,
            },
        ),
        (
            Box::new(|s| s.architecture.n_heads = 16),
            LoadError::DimensionOutOfRange {
                field: "n_heads",
                min: 1,
                max: 8,
                found: 16,
            },
        ),
        (
            Box::new(|s| s.architecture.n_heads = 3),
            LoadError::HeadsDoNotDivide {
                d_model: 16,
                n_heads: 3,
            },
        ),
        (
            Box::new(|s| s.architecture.mlp_hidden[1] = 1_000),
            LoadError::DimensionOutOfRange {
                field: "mlp hidden width",
                min: 1,
                max: 256,
                found: 1_000,
            },
        ),
        (
            Box::new(|s| s.architecture.mlp_hidden.clear()),
            LoadError::DimensionOutOfRange {
                field: "mlp layers",
                min: 1,
                max: 4,
                found: 0,
            },
        ),
        (
            Box::new(|s| s.architecture.n_actions = 8),
            LoadError::ActionCountMismatch {
                action_set_version: 1,
                expected: 9,
                found: 8,
            },
        ),
        (
            Box::new(|s| s.architecture.d_ent = 11),
            LoadError::ArchitectureMismatch {
                field: "d_ent",
                expected: 10,
                found: 11,
            },
        ),
        (
            Box::new(|s| s.feature_spec_version = 2),
            LoadError::FeatureSpecVersion {
                expected: 1,
                found: 2,
            },
        ),
        (
            Box::new(|s| s.action_set_version = 0),
            LoadError::ActionSetVersion { found: 0 },
        ),
        (
            Box::new(|s| s.action_set_version = 3),
            LoadError::ActionSetVersion { found: 3 },
        ),
        (
            // A set-1 architecture labelled set 2: set 2 has 17 actions.
            Box::new(|s| s.action_set_version = 2),
            LoadError::ActionCountMismatch {
                action_set_version: 2,
                expected: 17,
                found: 9,
            },
        ),
    ];
    for (edit, want) in cases {
        let mut s = spec.clone();
        edit(&mut s);
        let err = reencoded_error(&s, &data);
        assert_eq!(err, want);
        let msg = err.to_string();
        assert!(msg.contains("expected") && msg.contains("found"), "{msg}");
    }
}

#[test]
fn writer_rejects_bad_tensor_sets() {
    let arch = Architecture::student();
    let tensors = random_tensors(&arch, 1);
    let mut named: Vec<(&str, &[f32])> = tensors.iter().map(|(n, v)| (*n, v.as_slice())).collect();
    let short = [0.0f32; 3];
    let nan = {
        let mut v = tensors[1].1.clone();
        v[2] = f32::NAN;
        v
    };
    assert!(write_model(&arch, &named).is_ok());

    let mut n = named.clone();
    n.remove(4);
    assert_eq!(
        write_model(&arch, &n),
        Err(WriteError::MissingTensor {
            name: "ent.obstacle.w"
        })
    );
    let mut n = named.clone();
    n.push(("attn.k.b", &short));
    assert_eq!(
        write_model(&arch, &n),
        Err(WriteError::UnknownTensor {
            name: "attn.k.b".into()
        })
    );
    let mut n = named.clone();
    n.push(named[0]);
    assert_eq!(
        write_model(&arch, &n),
        Err(WriteError::DuplicateTensor { name: "own.w" })
    );
    named[1].1 = &short;
    assert_eq!(
        write_model(&arch, &named),
        Err(WriteError::WrongLength {
            name: "own.b",
            expected: 16,
            found: 3
        })
    );
    named[1].1 = &nan;
    assert_eq!(
        write_model(&arch, &named),
        Err(WriteError::NonFiniteWeight {
            name: "own.b",
            index: 2
        })
    );
    let mut bad = arch.clone();
    bad.n_heads = 5;
    assert!(matches!(
        write_model(&bad, &named),
        Err(WriteError::InvalidArchitecture(
            LoadError::HeadsDoNotDivide { .. }
        ))
    ));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_bytes_never_panic(mut bytes in proptest::collection::vec(any::<u8>(), 0..600), magic in any::<bool>()) {
        if magic && bytes.len() >= 8 {
            bytes[..4].copy_from_slice(b"DSRN");
            bytes[4..8].copy_from_slice(&[1, 0, 0, 0]);
        }
        prop_assert!(load(&bytes).is_err());
        let _ = Model::from_bytes(&bytes);
        let _ = Model::required_buffer_len(&bytes);
    }

    #[test]
    fn mutated_valid_files_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
        recrc in any::<bool>(),
    ) {
        let mut bytes = student_bytes();
        // Bias half the edits into the header and spec, where the structure is.
        let spec_end = 400.min(bytes.len());
        for (k, (at, value)) in edits.iter().enumerate() {
            let i = if k % 2 == 0 { at.index(spec_end) } else { at.index(bytes.len()) };
            bytes[i] = *value;
        }
        if truncate {
            bytes.truncate(cut.index(bytes.len()));
        }
        if recrc {
            fix_crc(&mut bytes);
        }
        if let Ok(model) = load(&bytes) {
            // Whatever loads must decide without panicking.
            let mut r = rng(1);
            let ents = random_entities(&mut r, 6);
            let d = model.decide(&Observation { own: random_own(&mut r), entities: &ents }, &mut Scratch::new());
            prop_assert!(d.q.iter().all(|q| q.is_finite()) || d.fallback.is_some());
        }
        let mut buffer = vec![0.0; 8192];
        let _ = Model::from_bytes_in(&bytes, &mut buffer);
    }
}
