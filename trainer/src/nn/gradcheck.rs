//! Finite-difference gradient checks shared by the layer tests (test builds only).
//!
//! Losses are evaluated in f32 and summed in f64; central differences with a step `eps`.
//! Each tensor is checked on up to [`ELEMENTS_PER_TENSOR`] single elements and on
//! [`DIRECTIONS_PER_TENSOR`] random unit directions, so every tensor's gradient is tested
//! as a whole as well as element by element.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::params::{Parameters, ParametersExt};

/// Single elements checked per tensor.
const ELEMENTS_PER_TENSOR: usize = 12;
/// Random directions checked per tensor.
const DIRECTIONS_PER_TENSOR: usize = 3;

/// `n` values uniform in `±scale`.
pub fn rand_vec<R: Rng + ?Sized>(n: usize, scale: f32, rng: &mut R) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-scale..scale)).collect()
}

fn close(fd: f64, analytic: f64, rel_tol: f64, abs_tol: f64) -> bool {
    (fd - analytic).abs() <= rel_tol * fd.abs().max(analytic.abs()) + abs_tol
}

/// Perturbs `model` along `dir` (flat, same layout) by `±eps` and returns the central difference.
fn directional_fd<P: Parameters + Clone>(
    model: &P,
    flat: &[f32],
    dir: &[f32],
    eps: f32,
    loss: &impl Fn(&P) -> f64,
) -> f64 {
    let eval = |sign: f32| {
        let mut m = model.clone();
        let shifted: Vec<f32> = flat
            .iter()
            .zip(dir)
            .map(|(&x, &d)| x + sign * eps * d)
            .collect();
        m.unflatten(&shifted).unwrap();
        loss(&m)
    };
    (eval(1.0) - eval(-1.0)) / (2.0 * f64::from(eps))
}

/// Asserts that `grads` (same layout as `model`) is dL/dθ for `loss` at `model`.
pub fn check_param_grads<P: Parameters + Clone>(
    model: &P,
    grads: &P,
    loss: impl Fn(&P) -> f64,
    eps: f32,
    rel_tol: f64,
) {
    let flat = model.flatten();
    let g = grads.flatten();
    assert_eq!(flat.len(), g.len(), "gradient layout");
    let mut rng = ChaCha8Rng::seed_from_u64(0x9d);
    let mut start = 0;
    for (name, len) in model.tensor_shapes() {
        let gt = &g[start..start + len];
        let g_norm = gt
            .iter()
            .map(|&x| f64::from(x) * f64::from(x))
            .sum::<f64>()
            .sqrt();
        let g_max = gt.iter().fold(0.0f64, |m, &x| m.max(f64::from(x).abs()));
        let abs_tol = 3e-4 + 2e-3 * g_max;
        let n_elem = len.min(ELEMENTS_PER_TENSOR);
        for k in 0..n_elem {
            let i = if len <= ELEMENTS_PER_TENSOR {
                k
            } else {
                rng.random_range(0..len)
            };
            let mut dir = vec![0.0f32; flat.len()];
            dir[start + i] = 1.0;
            let fd = directional_fd(model, &flat, &dir, eps, &loss);
            let an = f64::from(gt[i]);
            assert!(
                close(fd, an, rel_tol, abs_tol),
                "{name}[{i}]: analytic {an:.6} vs fd {fd:.6}"
            );
        }
        for _ in 0..DIRECTIONS_PER_TENSOR {
            let mut dir = vec![0.0f32; flat.len()];
            let v: Vec<f32> = (0..len).map(|_| rng.random_range(-1.0f32..1.0)).collect();
            let v_norm = v.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-12);
            for (d, x) in dir[start..start + len].iter_mut().zip(&v) {
                *d = x / v_norm;
            }
            let fd = directional_fd(model, &flat, &dir, eps, &loss);
            let an: f64 = gt
                .iter()
                .zip(&dir[start..start + len])
                .map(|(&a, &b)| f64::from(a * b))
                .sum();
            assert!(
                (fd - an).abs() <= rel_tol * g_norm.max(fd.abs()) + 3e-4,
                "{name} along a random direction: analytic {an:.6} vs fd {fd:.6} (|g| {g_norm:.4})"
            );
        }
        start += len;
    }
}

/// Asserts that `dx` is dL/dx for `loss` at `x`, element by element.
pub fn check_input_grad(
    x: &[f32],
    dx: &[f32],
    loss: impl Fn(&[f32]) -> f64,
    eps: f32,
    rel_tol: f64,
) {
    assert_eq!(x.len(), dx.len());
    let g_max = dx.iter().fold(0.0f64, |m, &v| m.max(f64::from(v).abs()));
    for i in 0..x.len() {
        let mut hi = x.to_vec();
        hi[i] += eps;
        let mut lo = x.to_vec();
        lo[i] -= eps;
        let fd = (loss(&hi) - loss(&lo)) / (2.0 * f64::from(eps));
        let an = f64::from(dx[i]);
        assert!(
            close(fd, an, rel_tol, 3e-4 + 2e-3 * g_max),
            "dx[{i}]: analytic {an:.6} vs fd {fd:.6}"
        );
    }
}

/// A feature set with `n` entities of random kinds and values of order 1.
pub fn random_features<R: Rng + ?Sized>(n: usize, rng: &mut R) -> dsrnet_runtime::Features {
    use dsrnet_runtime::{EntityKind, Features};
    let mut f = Features::default();
    for v in f.own.iter_mut() {
        *v = rng.random_range(-1.0..1.0);
    }
    for j in 0..n {
        for v in f.entities[j].iter_mut() {
            *v = rng.random_range(-1.0..1.0);
        }
        f.kinds[j] = if rng.random_bool(0.5) {
            EntityKind::Uav
        } else {
            EntityKind::Obstacle
        };
    }
    f.n_entities = n;
    f
}
