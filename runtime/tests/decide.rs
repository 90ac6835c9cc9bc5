//! `Model::decide`: agreement with featurize + reference, invariance to entity order and to
//! swarm size beyond the sensing cap, fallbacks, tie-breaking.

mod common;

use common::{assert_close, model_bytes, random_entities, random_own, rng};
use dsrnet_runtime::{
    featurize, random_tensors, reference, write_model, Action, ActionSet, Architecture, Attention,
    Entity, EntityKind, FallbackReason, Features, Model, Observation, Scratch, MAX_ACTIONS,
};
use proptest::prelude::*;
use rand::seq::SliceRandom;

fn student() -> Model<'static> {
    Model::from_bytes_owned(&model_bytes(&Architecture::student(), 21)).unwrap()
}

/// Index of the largest value, lowest on ties.
fn argmax(q: &[f32]) -> usize {
    (0..q.len()).fold(0, |b, i| if q[i] > q[b] { i } else { b })
}

/// Gap between the best and second-best Q-value.
fn margin(q: &[f32]) -> f32 {
    let best = argmax(q);
    let second = (0..q.len())
        .filter(|&i| i != best)
        .map(|i| q[i])
        .fold(f32::NEG_INFINITY, f32::max);
    q[best] - second
}

#[test]
fn decide_is_featurize_then_forward_then_argmax() {
    let mut scratch = Scratch::new();
    let per_kind = Architecture::student().with_attention(Attention::PerKind);
    let v2 = |a: Architecture| a.with_action_set(ActionSet::V2);
    for (arch, seed) in [
        (Architecture::student(), 3),
        (Architecture::teacher(), 4),
        (per_kind.clone(), 5),
        (v2(Architecture::student()), 6),
        (v2(Architecture::teacher()), 7),
        (v2(per_kind), 8),
        (v2(Architecture::new(24, 3, &[20, 12, 8]).unwrap()), 9),
    ] {
        let set = arch.action_set();
        let model = Model::from_bytes_owned(&model_bytes(&arch, seed)).unwrap();
        let mut r = rng(seed);
        for n in [0, 1, 3, 8, 16, 17, 40] {
            let ents = random_entities(&mut r, n);
            let obs = Observation {
                own: random_own(&mut r),
                entities: &ents,
            };
            let d = model.decide(&obs, &mut scratch);
            assert_eq!(d.fallback, None);
            let mut f = Features::default();
            featurize(&obs, &mut f).unwrap();
            assert_eq!(f.n_entities, scratch.features().n_entities);
            let slow = reference::q_values(&model, &f);
            assert_close(&d.q, &slow, 1e-5, &format!("n={n}"));
            assert_eq!(d.action_set, set);
            assert_eq!(d.q_values().len(), set.len());
            // Past the model's actions the buffer is zero, not Q-values.
            assert!(d.q[set.len()..].iter().all(|&q| q == 0.0));
            assert!(slow[set.len()..].iter().all(|&q| q == 0.0));
            assert_eq!(d.action, set.actions()[argmax(d.q_values())]);
            if margin(&slow[..set.len()]) > 1e-4 {
                assert_eq!(d.action.index(), argmax(&slow[..set.len()]));
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn entity_order_does_not_matter(seed in any::<u64>(), n in 0usize..=24) {
        let model = student();
        let mut r = rng(seed);
        let mut ents = random_entities(&mut r, n);
        let own = random_own(&mut r);
        let mut scratch = Scratch::new();
        let a = model.decide(&Observation { own, entities: &ents }, &mut scratch);
        ents.shuffle(&mut r);
        let b = model.decide(&Observation { own, entities: &ents }, &mut scratch);
        // Shuffling can only change the summation order (and which of equally distant
        // entities the featurizer keeps, which random positions make impossible).
        assert_close(&a.q, &b.q, 1e-5, "shuffled");
        if margin(a.q_values()) > 1e-4 {
            prop_assert_eq!(a.action, b.action);
        }
    }

    #[test]
    fn uavs_beyond_the_cap_do_not_change_the_decision(seed in any::<u64>(), n_far in 0usize..40) {
        let model = student();
        let mut r = rng(seed);
        let own = random_own(&mut r);
        // A full kept set: 8 UAVs and 8 obstacles within 3 m.
        let mut near: Vec<Entity> = (0..16)
            .map(|i| {
                let mut e = random_entities(&mut r, 1)[0];
                e.kind = if i % 2 == 0 { EntityKind::Uav } else { EntityKind::Obstacle };
                e.rel_pos_m = [e.rel_pos_m[0] * 0.3, e.rel_pos_m[1] * 0.3, e.rel_pos_m[2] * 0.3];
                e.radius_m = 0.2;
                e
            })
            .collect();
        let mut scratch = Scratch::new();
        let alone = model.decide(&Observation { own, entities: &near }, &mut scratch);
        // A bigger swarm: more UAVs, all farther than every kept one, interleaved anywhere.
        for k in 0..n_far {
            let mut e = random_entities(&mut r, 1)[0];
            e.kind = EntityKind::Uav;
            e.rel_pos_m = [4.0 + k as f32 * 0.1, 0.5, 0.0];
            e.radius_m = 0.2;
            let at = r.random_range(0..=near.len());
            near.insert(at, e);
        }
        let crowded = model.decide(&Observation { own, entities: &near }, &mut scratch);
        // Same kept set in the same (nearest-first) order: bit-identical.
        prop_assert_eq!(alone, crowded);
    }
}

use rand::Rng;

#[test]
fn unusable_input_hovers_with_a_reason() {
    let model = student();
    let mut scratch = Scratch::new();
    let mut r = rng(8);
    let ents = random_entities(&mut r, 4);
    let mut own = random_own(&mut r);
    own.goal_rel_m[0] = f32::NAN;
    let d = model.decide(
        &Observation {
            own,
            entities: &ents,
        },
        &mut scratch,
    );
    assert_eq!(d.action, Action::Hover);
    assert_eq!(d.fallback, Some(FallbackReason::NonFiniteOwnState));
    assert_eq!(d.q, [0.0; MAX_ACTIONS]);
    assert_eq!(d.q_values(), [0.0; 9]);

    let own = random_own(&mut r);
    let mut bad = ents.clone();
    bad[2].rel_vel_mps[1] = f32::INFINITY;
    let d = model.decide(
        &Observation {
            own,
            entities: &bad,
        },
        &mut scratch,
    );
    assert_eq!(
        (d.action, d.fallback),
        (Action::Hover, Some(FallbackReason::NonFiniteEntity))
    );

    let mut far = ents.clone();
    far[0].rel_pos_m[2] = 1e6;
    let d = model.decide(
        &Observation {
            own,
            entities: &far,
        },
        &mut scratch,
    );
    assert_eq!(
        (d.action, d.fallback),
        (Action::Hover, Some(FallbackReason::OutOfRange))
    );
}

/// A student whose tensors are the seeded random ones, edited by `edit`.
fn edited_student(edit: impl Fn(&str, &mut Vec<f32>)) -> Vec<u8> {
    edited(&Architecture::student(), edit)
}

/// A model of `arch` whose tensors are the seeded random ones, edited by `edit`.
fn edited(arch: &Architecture, edit: impl Fn(&str, &mut Vec<f32>)) -> Vec<u8> {
    let arch = arch.clone();
    let mut tensors = random_tensors(&arch, 2);
    for (name, v) in &mut tensors {
        edit(name, v);
    }
    let named: Vec<(&str, &[f32])> = tensors.iter().map(|(n, v)| (*n, v.as_slice())).collect();
    write_model(&arch, &named).unwrap()
}

#[test]
fn overflowing_output_hovers_with_a_reason() {
    // Finite but enormous weights: every layer multiplies the scale until Q overflows.
    let bytes = edited_student(|_, v| v.iter_mut().for_each(|w| *w = w.signum() * 1e30));
    let model = Model::from_bytes_owned(&bytes).unwrap();
    let mut r = rng(5);
    let ents = random_entities(&mut r, 5);
    let d = model.decide(
        &Observation {
            own: random_own(&mut r),
            entities: &ents,
        },
        &mut Scratch::new(),
    );
    assert_eq!(d.action, Action::Hover);
    assert_eq!(d.fallback, Some(FallbackReason::NonFiniteOutput));
    assert!(d.q.iter().any(|q| !q.is_finite()));
}

#[test]
fn ties_go_to_the_lowest_action_index() {
    // Zero head weights: Q is the head bias, with a tie between actions 2 and 5.
    let bytes = edited_student(|name, v| match name {
        "head.w" => v.iter_mut().for_each(|w| *w = 0.0),
        "head.b" => v.copy_from_slice(&[0.0, -1.0, 3.0, 1.0, 2.0, 3.0, 0.5, 3.0 - 1e-6, -2.0]),
        _ => {}
    });
    let model = Model::from_bytes_owned(&bytes).unwrap();
    let mut r = rng(6);
    let ents = random_entities(&mut r, 3);
    let d = model.decide(
        &Observation {
            own: random_own(&mut r),
            entities: &ents,
        },
        &mut Scratch::new(),
    );
    assert_eq!(d.fallback, None);
    assert_eq!(d.action, Action::ForwardLeft);
}

/// Q from the head bias alone (zero head weights), for choosing which action wins.
fn bias_only(arch: &Architecture, bias: &[f32]) -> Model<'static> {
    let bias = bias.to_vec();
    let bytes = edited(arch, |name, v| match name {
        "head.w" => v.iter_mut().for_each(|w| *w = 0.0),
        "head.b" => v.copy_from_slice(&bias),
        _ => {}
    });
    Model::from_bytes_owned(&bytes).unwrap()
}

fn decide_once(model: &Model<'_>) -> dsrnet_runtime::Decision {
    let mut r = rng(6);
    let ents = random_entities(&mut r, 3);
    model.decide(
        &Observation {
            own: random_own(&mut r),
            entities: &ents,
        },
        &mut Scratch::new(),
    )
}

#[test]
fn the_argmax_is_over_the_models_actions_only() {
    // Every Q-value negative: the zeros past a set-1 model's 9 actions must not win.
    let v1 = bias_only(
        &Architecture::student(),
        &[-5.0, -4.0, -3.0, -9.0, -2.5, -7.0, -8.0, -6.0, -2.0],
    );
    let d = decide_once(&v1);
    assert_eq!((d.action, d.fallback), (Action::Backward, None));
    assert_eq!(d.action_set, ActionSet::V1);
    assert_eq!(d.q_values().len(), 9);
    assert_eq!(d.q_values()[8], -2.0);

    // Set 2: a half-speed action can win, and ties still go to the lowest index.
    let v2 = Architecture::student().with_action_set(ActionSet::V2);
    let mut bias = [-1.0f32; 17];
    bias[12] = 4.0; // SlowLeft
    bias[14] = 4.0; // SlowUp, tied: loses to the lower index
    bias[4] = 4.0 - 1e-6; // Left, just below
    let d = decide_once(&bias_only(&v2, &bias));
    assert_eq!((d.action, d.fallback), (Action::SlowLeft, None));
    assert_eq!(d.action_set, ActionSet::V2);
    assert_eq!(d.q_values(), bias);
    // Hover is still the fallback of a set-2 model: on a non-finite output ...
    let overflowing = edited(&v2, |_, v| {
        v.iter_mut().for_each(|w| *w = w.signum() * 1e30)
    });
    let d = decide_once(&Model::from_bytes_owned(&overflowing).unwrap());
    assert_eq!(
        (d.action, d.fallback),
        (Action::Hover, Some(FallbackReason::NonFiniteOutput))
    );
    assert!(d.q_values().iter().any(|q| !q.is_finite()));
    let d = decide_once(&bias_only(&v2, &[0.0; 17]));
    assert_eq!(d.action, Action::Hover, "all tied: index 0");
    // ... and on unusable input.
    let mut own = random_own(&mut rng(1));
    own.vel_mps[0] = f32::NAN;
    let d = bias_only(&v2, &bias).decide(&Observation { own, entities: &[] }, &mut Scratch::new());
    assert_eq!(d.action, Action::Hover);
    assert_eq!(d.fallback, Some(FallbackReason::NonFiniteOwnState));
    assert_eq!(d.q, [0.0; MAX_ACTIONS]);
}
