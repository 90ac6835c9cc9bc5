//! Action set 2 (17 actions, speed control): a set-2 model round-trips through the writer
//! and the loader and decides, shipped set-1 files stay set 1, and a file whose
//! `action_set_version` or `n_actions` is wrong gets the error naming what was expected.

mod common;

use common::{
    assert_close, fix_crc, load, parts, random_entities, random_features, random_own, rng, shipped,
    version, PlacedBytes,
};
use dsrnet_runtime::format::{encode_raw, HEADER_LEN};
use dsrnet_runtime::{
    random_model_bytes, random_tensors, reference, write_model, Action, ActionSet, Architecture,
    Attention, LoadError, Model, Observation, Scratch, StudentScratch, WriteError, MAX_ACTIONS,
    MAX_ENTITIES,
};

fn v2(arch: Architecture) -> Architecture {
    arch.with_action_set(ActionSet::V2)
}

#[test]
fn set_2_sizes_only_the_head() {
    let (s1, s2) = (Architecture::student(), v2(Architecture::student()));
    assert_eq!((s1.action_set(), s1.n_actions), (ActionSet::V1, 9));
    assert_eq!((s2.action_set(), s2.n_actions), (ActionSet::V2, 17));
    // + 8 rows of the head: 8 × (32 + 1) for the student, 8 × (128 + 1) for the teacher.
    assert_eq!(s2.param_count(), 4_057 + 8 * 33);
    assert_eq!(v2(Architecture::teacher()).param_count(), 53_065 + 8 * 129);
    let t = s2.expected_tensors();
    let head = &t[t.len() - 2..];
    assert_eq!(head[0].name, "head.w");
    assert_eq!(head[0].shape.as_slice(), &[17, 32]);
    assert_eq!(head[1].shape.as_slice(), &[17]);
    // Everything before the head is the set-1 table.
    assert_eq!(&t[..t.len() - 2], &s1.expected_tensors()[..t.len() - 2]);
    assert_eq!(s2.validate(), Ok(()));
    assert!(s2.flops_per_forward(8) > s1.flops_per_forward(8));
    // Back to set 1: the same architecture as before.
    assert_eq!(s2.clone().with_action_set(ActionSet::V1), s1);
    assert_eq!(
        v2(Architecture::new(16, 2, &[32, 32]).unwrap()),
        s2,
        "new + with_action_set"
    );
}

#[test]
fn a_set_2_model_round_trips_and_decides() {
    let per_kind = v2(Architecture::student()).with_attention(Attention::PerKind);
    for arch in [
        v2(Architecture::student()),
        v2(Architecture::teacher()),
        per_kind,
    ] {
        let tensors = random_tensors(&arch, 9);
        let named: Vec<(&str, &[f32])> = tensors.iter().map(|(n, v)| (*n, v.as_slice())).collect();
        let bytes = write_model(&arch, &named).unwrap();
        // The action set is a spec field, not a format version: shared attention stays 1.
        assert_eq!(version(&bytes), arch.attention().format_version());
        let placed = PlacedBytes::new(&bytes, 0);
        let in_place = Model::from_bytes(placed.bytes()).unwrap();
        assert_eq!(in_place.architecture(), &arch);
        assert_eq!(in_place.action_set(), ActionSet::V2);
        assert_eq!(in_place.spec().action_set_version, 2);
        assert_eq!(in_place.spec().architecture.n_actions, 17);
        for (name, values) in &tensors {
            assert_eq!(in_place.tensor(name).unwrap(), values.as_slice(), "{name}");
        }
        let mut buffer = vec![0.0; Model::required_buffer_len(&bytes).unwrap()];
        let copied = Model::from_bytes_in(&bytes, &mut buffer).unwrap();
        let owned = load(&bytes).unwrap();
        // Loading and re-writing gives the same bytes: the set survives the trip.
        let (spec, data) = parts(&bytes);
        assert_eq!(encode_raw(&spec, &data).unwrap(), bytes);
        let rewritten: Vec<(&str, &[f32])> = arch
            .expected_tensors()
            .iter()
            .map(|t| (t.name, owned.tensor(t.name).unwrap()))
            .collect();
        assert_eq!(
            write_model(owned.architecture(), &rewritten).unwrap(),
            bytes
        );

        let mut r = rng(4);
        let mut scratch = Scratch::new();
        let mut seen = [false; MAX_ACTIONS];
        for n in [0, 1, 3, 8, 12, 16, 30] {
            for _ in 0..8 {
                let ents = random_entities(&mut r, n);
                let obs = Observation {
                    own: random_own(&mut r),
                    entities: &ents,
                };
                let d = in_place.decide(&obs, &mut scratch);
                assert_eq!(d.fallback, None);
                assert_eq!(d, copied.decide(&obs, &mut scratch));
                assert_eq!(d, owned.decide(&obs, &mut scratch));
                assert_eq!(d.q_values().len(), 17);
                assert!(d.q_values().iter().all(|q| q.is_finite()));
                let best = (0..17).fold(0, |b, i| if d.q[i] > d.q[b] { i } else { b });
                assert_eq!(d.action, ActionSet::V2.actions()[best]);
                seen[d.action.index()] = true;
                // What is flown is the runtime's mapping of that action.
                let v = d.action.velocity_command(&obs.own, 2.0);
                assert!(v.iter().all(|c| c.is_finite()));
            }
        }
        // Random weights on random scenes reach the half-speed half of the head too.
        assert!(seen[9..].iter().any(|&s| s), "{seen:?}");
    }
}

#[test]
fn a_set_2_forward_agrees_with_the_reference_on_every_path() {
    // Student-sized models take the fixed copy on the host with the default scratch and
    // with `StudentScratch`; a width of 24 takes the general copy.
    for arch in [
        v2(Architecture::student()),
        v2(Architecture::student()).with_attention(Attention::PerKind),
        v2(Architecture::new(24, 3, &[20, 12, 8]).unwrap()),
    ] {
        let model = load(&random_model_bytes(&arch, 13).unwrap()).unwrap();
        let mut r = rng(21);
        let mut big = Scratch::new();
        let mut small = StudentScratch::zeroed();
        for n in 0..=MAX_ENTITIES {
            let f = random_features(&mut r, n);
            let q = model.q_values(&f, &mut big);
            let slow = reference::q_values(&model, &f);
            assert_close(&q, &slow, 1e-5, &format!("n={n}"));
            assert!(q[..17].iter().all(|v| v.is_finite()));
            if model.fits_scratch::<16, 32>() {
                let q_small = model.q_values(&f, &mut small);
                assert_eq!(q.map(f32::to_bits), q_small.map(f32::to_bits), "n={n}");
            }
        }
    }
}

#[test]
fn the_first_nine_q_values_of_a_set_2_head_are_a_set_1_head() {
    // Same weights but for the 8 extra head rows: the shared rows give the same bits.
    let s1 = Architecture::student();
    let s2 = v2(s1.clone());
    let t1 = random_tensors(&s1, 3);
    let mut t2 = t1.clone();
    for (name, v) in &mut t2 {
        match *name {
            "head.w" => v.extend((0..8 * 32).map(|i| (i as f32 * 0.01).sin())),
            "head.b" => v.extend([0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7, -0.8]),
            _ => {}
        }
    }
    let write = |arch: &Architecture, t: &[(&'static str, Vec<f32>)]| -> Vec<u8> {
        let r: Vec<(&str, &[f32])> = t.iter().map(|(n, v)| (*n, v.as_slice())).collect();
        write_model(arch, &r).unwrap()
    };
    // A row's result does not depend on how many rows the kernel computes with it.
    let (m1, m2) = (
        load(&write(&s1, &t1)).unwrap(),
        load(&write(&s2, &t2)).unwrap(),
    );
    assert_eq!(
        (m1.action_set(), m2.action_set()),
        (ActionSet::V1, ActionSet::V2)
    );
    let mut scratch = Scratch::new();
    let mut r = rng(8);
    for n in 0..=MAX_ENTITIES {
        let f = random_features(&mut r, n);
        let (q1, q2) = (m1.q_values(&f, &mut scratch), m2.q_values(&f, &mut scratch));
        assert_eq!(
            q1[..9].iter().map(|q| q.to_bits()).collect::<Vec<_>>(),
            q2[..9].iter().map(|q| q.to_bits()).collect::<Vec<_>>(),
            "n={n}"
        );
        assert!(q1[9..].iter().all(|&q| q == 0.0));
    }
}

#[test]
fn shipped_models_are_set_1() {
    for name in ["student.dsr", "teacher.dsr"] {
        let model = load(&shipped(name)).unwrap();
        assert_eq!(model.action_set(), ActionSet::V1, "{name}");
        assert_eq!(model.spec().action_set_version, 1, "{name}");
        assert_eq!(model.architecture().n_actions, 9, "{name}");
        let d = model.decide(
            &Observation {
                own: random_own(&mut rng(2)),
                entities: &random_entities(&mut rng(3), 6),
            },
            &mut Scratch::new(),
        );
        assert_eq!(d.action_set, ActionSet::V1);
        assert!(ActionSet::V1.contains(d.action), "{name}: {:?}", d.action);
        assert!(d.q[9..].iter().all(|&q| q == 0.0));
    }
}

/// The spec bytes of the student (`docs/FORMAT.md`): `n_actions` is spec byte 7, the action
/// set version byte 9 (file offsets 27 and 29).
const N_ACTIONS_AT: usize = HEADER_LEN + 7;
const ACTION_SET_AT: usize = HEADER_LEN + 9;

#[test]
fn the_spec_bytes_are_where_the_format_doc_says() {
    let s1 = random_model_bytes(&Architecture::student(), 1).unwrap();
    let s2 = random_model_bytes(&v2(Architecture::student()), 1).unwrap();
    assert_eq!((s1[N_ACTIONS_AT], s1[ACTION_SET_AT]), (0x09, 0x01));
    assert_eq!((s2[N_ACTIONS_AT], s2[ACTION_SET_AT]), (0x11, 0x02));
    // The same spec length (17 is a one-byte varint like 9), the head 8 × 33 floats longer.
    assert_eq!(s1[8..12], s2[8..12]);
    assert_eq!(s2.len() - s1.len(), 4 * 8 * 33);
}

#[test]
fn a_corrupted_action_set_or_action_count_names_what_was_expected() {
    let s1 = random_model_bytes(&Architecture::student(), 1).unwrap();
    let s2 = random_model_bytes(&v2(Architecture::student()), 1).unwrap();
    let cases: [(&[u8], usize, u8, LoadError); 6] = [
        // Set 1 with a set-2 label: 9 actions where set 2 has 17.
        (
            &s1,
            ACTION_SET_AT,
            2,
            LoadError::ActionCountMismatch {
                action_set_version: 2,
                expected: 17,
                found: 9,
            },
        ),
        // Set 2 with a set-1 label.
        (
            &s2,
            ACTION_SET_AT,
            1,
            LoadError::ActionCountMismatch {
                action_set_version: 1,
                expected: 9,
                found: 17,
            },
        ),
        (
            &s1,
            ACTION_SET_AT,
            3,
            LoadError::ActionSetVersion { found: 3 },
        ),
        (
            &s2,
            ACTION_SET_AT,
            0,
            LoadError::ActionSetVersion { found: 0 },
        ),
        (
            &s1,
            N_ACTIONS_AT,
            17,
            LoadError::ActionCountMismatch {
                action_set_version: 1,
                expected: 9,
                found: 17,
            },
        ),
        (
            &s2,
            N_ACTIONS_AT,
            16,
            LoadError::ActionCountMismatch {
                action_set_version: 2,
                expected: 17,
                found: 16,
            },
        ),
    ];
    for (file, at, value, want) in cases {
        let mut bytes = file.to_vec();
        bytes[at] = value;
        // Without a matching checksum it is corruption, reported as such.
        assert!(matches!(
            load(&bytes),
            Err(LoadError::ChecksumMismatch { .. })
        ));
        fix_crc(&mut bytes);
        let err = load(&bytes).unwrap_err();
        assert_eq!(err, want);
        let msg = err.to_string();
        assert!(msg.contains("expected") && msg.contains("found"), "{msg}");
        assert!(Model::from_bytes_in(&bytes, &mut vec![0.0; 5000]).is_err());
    }
    let msg = LoadError::ActionSetVersion { found: 3 }.to_string();
    assert_eq!(
        msg,
        "action set version: expected 1 (9 actions) or 2 (17 actions), found 3"
    );
    let msg = LoadError::ActionCountMismatch {
        action_set_version: 2,
        expected: 17,
        found: 9,
    }
    .to_string();
    assert_eq!(
        msg,
        "architecture n_actions: expected 17 (action set 2), found 9"
    );
}

#[test]
fn a_set_2_spec_with_a_set_1_head_is_rejected_before_the_tensors() {
    // Relabel a set-1 file's spec as set 2 with 17 actions: the head is then 9 rows short.
    let (mut spec, data) = parts(&random_model_bytes(&Architecture::student(), 2).unwrap());
    spec.action_set_version = 2;
    spec.architecture.n_actions = 17;
    let err = load(&encode_raw(&spec, &data).unwrap()).unwrap_err();
    assert!(
        matches!(err, LoadError::ShapeMismatch { name: "head.w", .. }),
        "{err}"
    );
    // And the other way: 17 rows in a set-1 file.
    let (mut spec, data) = parts(&random_model_bytes(&v2(Architecture::student()), 2).unwrap());
    spec.action_set_version = 1;
    spec.architecture.n_actions = 9;
    let err = load(&encode_raw(&spec, &data).unwrap()).unwrap_err();
    assert!(
        matches!(err, LoadError::ShapeMismatch { name: "head.w", .. }),
        "{err}"
    );
}

#[test]
fn the_writer_refuses_an_action_count_that_is_not_the_sets() {
    let mut arch = v2(Architecture::student());
    arch.n_actions = 9;
    let tensors = random_tensors(&Architecture::student(), 1);
    let named: Vec<(&str, &[f32])> = tensors.iter().map(|(n, v)| (*n, v.as_slice())).collect();
    assert_eq!(
        write_model(&arch, &named),
        Err(WriteError::InvalidArchitecture(
            LoadError::ActionCountMismatch {
                action_set_version: 2,
                expected: 17,
                found: 9,
            }
        ))
    );
    // A set-2 architecture needs the 17-row head.
    let arch = v2(Architecture::student());
    assert!(matches!(
        write_model(&arch, &named),
        Err(WriteError::WrongLength {
            name: "head.w",
            expected: 544,
            found: 288
        })
    ));
    assert_eq!(Action::Hover.index(), 0);
}
