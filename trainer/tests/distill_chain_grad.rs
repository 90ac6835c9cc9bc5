//! A distillation step's gradient through the student DSRNet against finite differences.

use dsrnet_runtime::{ActionSet, EntityKind, Features};
use dsrnet_trainer::distill::{
    DistillLoss, Sample, SampleWeighting, StudentTrainer, TrainSettings,
};
use dsrnet_trainer::nn::{DsrNet, DsrNetConfig, ParametersExt};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn random_sample(n_entities: usize, rng: &mut ChaCha8Rng) -> Sample {
    let mut f = Features {
        n_entities,
        ..Features::default()
    };
    f.own
        .iter_mut()
        .for_each(|x| *x = rng.random_range(-1.0..1.0));
    for j in 0..n_entities {
        f.entities[j]
            .iter_mut()
            .for_each(|x| *x = rng.random_range(-1.0..1.0));
        f.kinds[j] = if rng.random::<bool>() {
            EntityKind::Uav
        } else {
            EntityKind::Obstacle
        };
    }
    Sample {
        features: f,
        // Set 1's nine Q-values, the rest of the buffer zero.
        q_teacher: std::array::from_fn(|a| {
            if a < ActionSet::V1.len() {
                rng.random_range(-2.0..2.0)
            } else {
                0.0
            }
        }),
        action_set: ActionSet::V1,
        n_uavs: 2,
    }
}

// L(θ) = mean over the batch of loss(Q_θ(features), q_T); the trainer's gradient is
// backward(∂L/∂Q) through the whole DSRNet. Checked on, per tensor, the parameter with the
// largest |∂L/∂θ| (so the relative error means something), for every loss.
#[test]
fn distillation_gradient_through_the_student_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let cfg = DsrNetConfig {
        d_model: 8,
        n_heads: 2,
        mlp_hidden: vec![8],
        attention: dsrnet_runtime::Attention::Shared,
        action_set: dsrnet_runtime::ActionSet::V1,
    };
    let net = DsrNet::init(&cfg, &mut rng).unwrap();
    let samples: Vec<Sample> = [3, 0, 5, 1, 16]
        .iter()
        .map(|&n| random_sample(n, &mut rng))
        .collect();
    let refs: Vec<&Sample> = samples.iter().collect();
    let variants = DistillLoss::ALL
        .into_iter()
        .map(|l| (l, SampleWeighting::Uniform))
        .chain([(DistillLoss::Kl, SampleWeighting::QRange)]);
    for (loss, weighting) in variants {
        let settings = TrainSettings {
            loss,
            tau: 0.1,
            batch_size: 8,
            lr: 1e-3,
            grad_clip_norm: 10.0,
            weighting,
        };
        let mut t = StudentTrainer::new(net.clone(), settings, ChaCha8Rng::seed_from_u64(0));
        t.loss_and_grad(&refs);
        let grads = t.grads().flatten();
        let base = t.net.flatten();
        let mut checked = 0;
        let mut at = 0;
        for (name, len) in t.net.tensor_shapes() {
            let (k, g) = (at..at + len)
                .map(|k| (k, grads[k]))
                .fold(
                    (at, 0.0f32),
                    |b, x| if x.1.abs() > b.1.abs() { x } else { b },
                );
            at += len;
            if g.abs() < 1e-4 {
                continue; // a tensor with no signal here (e.g. an unused kind)
            }
            let eps = 1e-3f32;
            let mut p = base.clone();
            p[k] = base[k] + eps;
            t.net.unflatten(&p).unwrap();
            let up = t.loss_and_grad(&refs);
            p[k] = base[k] - eps;
            t.net.unflatten(&p).unwrap();
            let down = t.loss_and_grad(&refs);
            t.net.unflatten(&base).unwrap();
            let fd = (up - down) / f64::from(2.0 * eps);
            let err = (fd - f64::from(g)).abs();
            assert!(
                err <= 0.02 * fd.abs().max(f64::from(g.abs())) + 1e-4,
                "{loss} ({weighting}) {name}[{}]: analytic {g} vs finite difference {fd}",
                k - (at - len)
            );
            checked += 1;
        }
        assert!(
            checked >= 12,
            "{loss}: only {checked} tensors carried a gradient"
        );
    }
    assert_eq!(samples[0].teacher_q().len(), ActionSet::V1.len());
}
