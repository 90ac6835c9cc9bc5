//! `Scratch` capacity: a small scratch decides exactly like the default one on a model it
//! holds, and falls back (never panics) on one it does not.

mod common;

use common::{model_bytes, random_entities, random_features, random_own, rng};
use dsrnet_runtime::{
    Action, Architecture, FallbackReason, Model, Observation, Scratch, StudentScratch, MAX_ENTITIES,
};

#[test]
fn student_scratch_decides_bit_exactly_like_the_default_scratch() {
    let model = Model::from_bytes_owned(&model_bytes(&Architecture::student(), 31)).unwrap();
    assert!(model.fits_scratch::<16, 32>());
    assert!(model.fits(16, 32));
    let mut small = StudentScratch::zeroed();
    let mut large = Scratch::new();
    let mut r = rng(31);
    for n in [0, 1, 5, MAX_ENTITIES, MAX_ENTITIES + 3] {
        let ents = random_entities(&mut r, n);
        let obs = Observation {
            own: random_own(&mut r),
            entities: &ents,
        };
        let a = model.decide(&obs, &mut small);
        let b = model.decide(&obs, &mut large);
        assert_eq!(a.fallback, None, "n={n}");
        assert_eq!(a.action, b.action, "n={n}");
        assert_eq!(a.q.map(f32::to_bits), b.q.map(f32::to_bits), "n={n}");
        let f = random_features(&mut r, n.min(MAX_ENTITIES));
        let qa = model.q_values(&f, &mut small);
        let qb = model.q_values(&f, &mut large);
        assert_eq!(qa.map(f32::to_bits), qb.map(f32::to_bits), "n={n}");
    }
}

#[test]
fn a_model_too_large_for_the_scratch_hovers_with_a_reason() {
    let teacher = Model::from_bytes_owned(&model_bytes(&Architecture::teacher(), 32)).unwrap();
    assert!(!teacher.fits_scratch::<16, 32>());
    // d_model fits but the MLP does not, and the other way round.
    assert!(!teacher.fits(64, 127));
    assert!(!teacher.fits(63, 128));
    assert!(teacher.fits(64, 128));
    let mut small = StudentScratch::zeroed();
    let mut r = rng(32);
    let ents = random_entities(&mut r, 7);
    let obs = Observation {
        own: random_own(&mut r),
        entities: &ents,
    };
    let d = teacher.decide(&obs, &mut small);
    assert_eq!(d.action, Action::Hover);
    assert_eq!(d.fallback, Some(FallbackReason::ScratchTooSmall));
    let f = random_features(&mut r, 7);
    assert!(teacher.q_values(&f, &mut small).iter().all(|q| q.is_nan()));
    // Exactly large enough is enough.
    let mut exact = Scratch::<64, 128>::zeroed();
    assert_eq!(teacher.decide(&obs, &mut exact).fallback, None);
}

#[test]
fn student_scratch_is_a_fraction_of_the_default() {
    let small = core::mem::size_of::<StudentScratch>();
    let large = core::mem::size_of::<Scratch>();
    assert!(small < 4 * 1024, "StudentScratch is {small} bytes");
    assert!(
        large > 5 * small,
        "Scratch {large} bytes, StudentScratch {small} bytes"
    );
}
