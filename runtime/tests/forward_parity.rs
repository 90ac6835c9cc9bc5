//! The fast forward pass agrees with the textbook reference (which does not reassociate the
//! attention), on many shapes, weights and inputs, with 0 entities up to the cap.

mod common;

use common::{assert_close, model_bytes, random_features, rng};
use dsrnet_runtime::kernels::{Blocked, Kernels, Nalgebra};
use dsrnet_runtime::{
    reference, ActionSet, Architecture, Features, Model, Scratch, MAX_ACTIONS, MAX_D_MODEL,
    MAX_ENTITIES, MAX_HIDDEN,
};
use proptest::prelude::*;

const TOL: f32 = 1e-5;

#[test]
fn reference_presets_agree_for_every_entity_count() {
    let mut scratch = Scratch::new();
    let v2 = |a: Architecture| a.with_action_set(ActionSet::V2);
    for (arch, seed) in [
        (Architecture::student(), 1),
        (Architecture::teacher(), 2),
        (v2(Architecture::student()), 3),
        (v2(Architecture::teacher()), 4),
    ] {
        let bytes = model_bytes(&arch, seed);
        let model = Model::from_bytes_owned(&bytes).unwrap();
        let mut r = rng(seed);
        for n in 0..=MAX_ENTITIES {
            let f = random_features(&mut r, n);
            check_backends(&model, &f, &mut scratch, &format!("{arch:?} n={n}"));
        }
    }
}

/// Every no_std backend, and the default path, against the reference.
fn check_backends(model: &Model<'_>, f: &Features, scratch: &mut Scratch, what: &str) {
    fn one<K: Kernels>(
        model: &Model<'_>,
        f: &Features,
        scratch: &mut Scratch,
    ) -> [f32; MAX_ACTIONS] {
        model.q_values_with::<K, MAX_D_MODEL, MAX_HIDDEN>(f, scratch)
    }
    let slow = reference::q_values(model, f);
    assert_close(&model.q_values(f, scratch), &slow, TOL, what);
    assert_close(&one::<Blocked>(model, f, scratch), &slow, TOL, what);
    assert_close(&one::<Nalgebra>(model, f, scratch), &slow, TOL, what);
}

fn arch_strategy() -> impl Strategy<Value = Architecture> {
    (
        1u16..=8,
        1usize..=4,
        1u16..=40,
        proptest::collection::vec(1u16..=48, 1..=4),
        proptest::sample::select(ActionSet::ALL.to_vec()),
    )
        .prop_filter_map("heads must fit", |(d_head, heads_log, _, mlp, set)| {
            let n_heads = [1u16, 2, 4, 8][heads_log - 1];
            let d_model = d_head * n_heads;
            Architecture::new(d_model, n_heads, &mlp)
                .ok()
                .map(|a| a.with_action_set(set))
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_architectures_agree(arch in arch_strategy(), seed in any::<u64>(), n in 0usize..=MAX_ENTITIES) {
        let bytes = model_bytes(&arch, seed);
        let model = Model::from_bytes_owned(&bytes).unwrap();
        let f = random_features(&mut rng(seed ^ 0xfeed), n);
        check_backends(&model, &f, &mut Scratch::new(), &format!("{arch:?} n={n}"));
    }
}

#[cfg(feature = "faer")]
#[test]
fn faer_backend_agrees_with_reference_and_nalgebra() {
    use dsrnet_runtime::kernels::Faer;
    let mut scratch = Scratch::new();
    let v2 = |a: Architecture| a.with_action_set(ActionSet::V2);
    for (arch, seed) in [
        (Architecture::student(), 5),
        (Architecture::teacher(), 6),
        (v2(Architecture::student()), 7),
    ] {
        let model = Model::from_bytes_owned(&model_bytes(&arch, seed)).unwrap();
        let mut r = rng(seed);
        for n in 0..=MAX_ENTITIES {
            let f = random_features(&mut r, n);
            let faer = model.q_values_with::<Faer, MAX_D_MODEL, MAX_HIDDEN>(&f, &mut scratch);
            let nalgebra =
                model.q_values_with::<Nalgebra, MAX_D_MODEL, MAX_HIDDEN>(&f, &mut scratch);
            let slow = reference::q_values(&model, &f);
            assert_close(&faer, &slow, TOL, &format!("faer {arch:?} n={n}"));
            assert_close(&faer, &nalgebra, TOL, &format!("faer/nalgebra n={n}"));
        }
    }
}
