//! Parity: the trainer's batched DsrNet forward and the runtime's `Model` compute the same
//! Q-values from the same weights (exported through the runtime's writer) to 1e-5.

use dsrnet_runtime::{
    featurize, ActionSet, Attention, Entity, EntityKind, Features, Model, Observation, OwnState,
    Scratch, MAX_ENTITIES,
};
use dsrnet_trainer::nn::{AgentBatch, DsrNet, DsrNetConfig, ParametersExt};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const TOL: f32 = 1e-5;

fn random_features(n: usize, rng: &mut ChaCha8Rng) -> Features {
    let mut f = Features::default();
    f.own
        .iter_mut()
        .for_each(|v| *v = rng.random_range(-1.5..1.5));
    for j in 0..n {
        f.entities[j]
            .iter_mut()
            .for_each(|v| *v = rng.random_range(-1.5..1.5));
        f.kinds[j] = if rng.random_bool(0.5) {
            EntityKind::Uav
        } else {
            EntityKind::Obstacle
        };
    }
    f.n_entities = n;
    f
}

fn random_observation_features(rng: &mut ChaCha8Rng) -> Features {
    let own = OwnState {
        vel_mps: [
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-0.5..0.5),
        ],
        goal_rel_m: [
            rng.random_range(-40.0..40.0),
            rng.random_range(-40.0..40.0),
            rng.random_range(-3.0..3.0),
        ],
        wall_clearance_m: [0.0; 6].map(|_: f32| rng.random_range(0.1..20.0)),
        radius_m: 0.2,
    };
    let n = rng.random_range(0..24);
    let entities: Vec<Entity> = (0..n)
        .map(|_| Entity {
            kind: if rng.random_bool(0.5) {
                EntityKind::Uav
            } else {
                EntityKind::Obstacle
            },
            rel_pos_m: [0.0; 3].map(|_: f32| rng.random_range(-6.0..6.0)),
            rel_vel_mps: [0.0; 3].map(|_: f32| rng.random_range(-3.0..3.0)),
            radius_m: rng.random_range(0.1..1.0),
        })
        .collect();
    let mut f = Features::default();
    featurize(
        &Observation {
            own,
            entities: &entities,
        },
        &mut f,
    )
    .unwrap();
    f
}

fn assert_parity(net: &DsrNet, feats: &[Features]) {
    let bytes = net.export_dsr().unwrap();
    let model = Model::from_bytes_owned(&bytes).unwrap();
    assert_eq!(model.param_count(), net.n_params());
    let q_trainer = net.q_values(&AgentBatch::from_features(feats));
    let mut scratch = Scratch::new();
    let mut worst = 0.0f32;
    let n_actions = net.n_actions();
    assert_eq!(model.action_set(), net.config().action_set);
    assert_eq!(q_trainer.len(), feats.len() * n_actions);
    for (b, f) in feats.iter().enumerate() {
        let q_runtime = model.q_values(f, &mut scratch);
        // Past the model's actions the runtime's buffer is zero.
        assert!(q_runtime[n_actions..].iter().all(|&q| q == 0.0));
        for (a, (&t, &r)) in q_trainer[b * n_actions..(b + 1) * n_actions]
            .iter()
            .zip(&q_runtime[..n_actions])
            .enumerate()
        {
            let err = (t - r).abs() / r.abs().max(1.0);
            worst = worst.max(err);
            assert!(
                err <= TOL,
                "agent {b} (n {}) action {a}: trainer {t} runtime {r}",
                f.n_entities
            );
        }
    }
    eprintln!("worst relative Q difference {worst:e}");
}

#[test]
fn teacher_and_student_match_the_runtime_on_random_features() {
    for (seed, cfg) in [(1, DsrNetConfig::teacher()), (2, DsrNetConfig::student())] {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let net = DsrNet::init(&cfg, &mut rng).unwrap();
        let feats: Vec<Features> = (0..40)
            .map(|i| random_features(i % (MAX_ENTITIES + 1), &mut rng))
            .collect();
        assert_parity(&net, &feats);
    }
}

#[test]
fn student_matches_the_runtime_on_featurized_observations() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let cfg = DsrNetConfig {
        d_model: 24,
        n_heads: 3,
        mlp_hidden: vec![40, 20, 16],
        attention: dsrnet_runtime::Attention::Shared,
        action_set: dsrnet_runtime::ActionSet::V1,
    };
    let net = DsrNet::init(&cfg, &mut rng).unwrap();
    let feats: Vec<Features> = (0..40)
        .map(|_| random_observation_features(&mut rng))
        .collect();
    assert_parity(&net, &feats);
}

/// Every attention and action set, at the teacher's and the student's shape: the trainer's
/// forward agrees with the runtime's, the export carries the right format and action-set
/// versions (per-kind attention is format version 2, shared stays 1), and it imports back
/// weight for weight.
#[test]
fn every_attention_and_action_set_matches_the_runtime_and_round_trips() {
    let mut seed = 11;
    for attention in [Attention::Shared, Attention::PerKind] {
        for action_set in ActionSet::ALL {
            for preset in [DsrNetConfig::teacher(), DsrNetConfig::student()] {
                let cfg = DsrNetConfig {
                    attention,
                    action_set,
                    ..preset
                };
                seed += 1;
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let net = DsrNet::init(&cfg, &mut rng).unwrap();
                assert_eq!(net.n_actions(), action_set.len());
                let mut feats: Vec<Features> = (0..40)
                    .map(|i| random_features(i % (MAX_ENTITIES + 1), &mut rng))
                    .collect();
                feats.extend((0..40).map(|_| random_observation_features(&mut rng)));
                assert_parity(&net, &feats);
                let bytes = net.export_dsr().unwrap();
                let format_version = if attention == Attention::PerKind {
                    2
                } else {
                    1
                };
                assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), format_version);
                let model = Model::from_bytes_owned(&bytes).unwrap();
                assert_eq!(model.architecture().attention(), attention);
                assert_eq!(model.action_set(), action_set);
                assert_eq!(model.spec().action_set_version, action_set.version());
                assert_eq!(DsrNet::from_model(&model).unwrap(), net);
            }
        }
    }
}

#[test]
fn import_from_a_runtime_model_round_trips_every_weight() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let net = DsrNet::init(&DsrNetConfig::student(), &mut rng).unwrap();
    let bytes = net.export_dsr().unwrap();
    let model = Model::from_bytes_owned(&bytes).unwrap();
    let back = DsrNet::from_model(&model).unwrap();
    assert_eq!(back, net);
}

#[test]
fn export_rejects_sizes_beyond_the_runtime() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let cfg = DsrNetConfig {
        d_model: 8,
        n_heads: 2,
        mlp_hidden: vec![300],
        attention: dsrnet_runtime::Attention::Shared,
        action_set: dsrnet_runtime::ActionSet::V1,
    };
    let net = DsrNet::init(&cfg, &mut rng).unwrap();
    assert!(net.export_dsr().is_err());
}
