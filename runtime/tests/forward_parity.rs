//! The fast forward pass agrees with the textbook reference (which does not reassociate the
//! attention), on many shapes, weights and inputs, with 0 entities up to the cap.

mod common;

use common::{assert_close, model_bytes, random_features, rng};
use dsrnet_runtime::{reference, Architecture, Model, Scratch, MAX_ENTITIES};
use proptest::prelude::*;

const TOL: f32 = 1e-5;

#[test]
fn reference_presets_agree_for_every_entity_count() {
    let mut scratch = Scratch::new();
    for (arch, seed) in [(Architecture::student(), 1), (Architecture::teacher(), 2)] {
        let bytes = model_bytes(&arch, seed);
        let model = Model::from_bytes_owned(&bytes).unwrap();
        let mut r = rng(seed);
        for n in 0..=MAX_ENTITIES {
            let f = random_features(&mut r, n);
            let fast = model.q_values(&f, &mut scratch);
            let slow = reference::q_values(&model, &f);
            assert_close(&fast, &slow, TOL, &format!("{arch:?} n={n}"));
        }
    }
}

fn arch_strategy() -> impl Strategy<Value = Architecture> {
    (
        1u16..=8,
        1usize..=4,
        1u16..=40,
        proptest::collection::vec(1u16..=48, 1..=4),
    )
        .prop_filter_map("heads must fit", |(d_head, heads_log, _, mlp)| {
            let n_heads = [1u16, 2, 4, 8][heads_log - 1];
            let d_model = d_head * n_heads;
            Architecture::new(d_model, n_heads, &mlp).ok()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn random_architectures_agree(arch in arch_strategy(), seed in any::<u64>(), n in 0usize..=MAX_ENTITIES) {
        let bytes = model_bytes(&arch, seed);
        let model = Model::from_bytes_owned(&bytes).unwrap();
        let f = random_features(&mut rng(seed ^ 0xfeed), n);
        let mut scratch = Scratch::new();
        let fast = model.q_values(&f, &mut scratch);
        let slow = reference::q_values(&model, &f);
        assert_close(&fast, &slow, TOL, &format!("{arch:?} n={n}"));
    }
}
