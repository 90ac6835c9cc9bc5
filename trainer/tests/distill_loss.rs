//! The distillation losses: gradients against finite differences, and KL at τ → 0 against
//! NLL on the teacher's argmax, on rows of both action sets (9 and 17 actions).

use dsrnet_runtime::ActionSet;
use dsrnet_trainer::distill::loss::{kl, mse, nll};
use dsrnet_trainer::distill::DistillLoss;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Row lengths of action sets 1 and 2.
const A1: usize = ActionSet::V1.len();
const A2: usize = ActionSet::V2.len();

fn rand_q<const N_ACTIONS: usize>(rng: &mut ChaCha8Rng, scale: f32) -> [f32; N_ACTIONS] {
    std::array::from_fn(|_| rng.random_range(-scale..scale))
}

/// Central differences of `loss` at `q_s`, one action at a time, using the step actually
/// represented in f32 as the denominator.
fn finite_difference<const N_ACTIONS: usize>(
    loss: impl Fn(&[f32]) -> f64,
    q_s: &[f32; N_ACTIONS],
) -> [f64; N_ACTIONS] {
    let eps = 1e-3f32;
    std::array::from_fn(|a| {
        let (mut up, mut down) = (*q_s, *q_s);
        up[a] += eps;
        down[a] -= eps;
        (loss(&up) - loss(&down)) / f64::from(up[a] - down[a])
    })
}

fn check(loss: DistillLoss, tau: f32, seed: u64, scale: f32) {
    check_rows::<A1>(loss, tau, seed, scale);
    check_rows::<A2>(loss, tau, seed, scale);
}

fn check_rows<const N_ACTIONS: usize>(loss: DistillLoss, tau: f32, seed: u64, scale: f32) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..20 {
        let q_s = rand_q::<N_ACTIONS>(&mut rng, scale);
        let q_t = rand_q::<N_ACTIONS>(&mut rng, scale);
        let mut g = [0.0f32; N_ACTIONS];
        loss.loss_and_grad(tau, &q_s, &q_t, &mut g);
        let f = |q: &[f32]| {
            let mut scratch = [0.0f32; N_ACTIONS];
            loss.loss_and_grad(tau, q, &q_t, &mut scratch)
        };
        let fd = finite_difference(f, &q_s);
        for a in 0..N_ACTIONS {
            let err = (fd[a] - f64::from(g[a])).abs();
            assert!(
                err < 1e-3 * (1.0 + fd[a].abs()),
                "{loss} τ {tau} action {a}: analytic {} vs finite difference {}",
                g[a],
                fd[a]
            );
        }
    }
}

// KL(p_T ‖ softmax(q_S)) with p_T = softmax(q_T/τ): ∂L/∂q_S,a = softmax(q_S)_a − p_T,a.
#[test]
fn kl_gradient_matches_finite_differences() {
    for (tau, seed) in [(1.0, 1), (0.1, 2), (0.01, 3)] {
        check(DistillLoss::Kl, tau, seed, 3.0);
    }
    // Large logits: the log-sum-exp must keep the loss finite and the gradient right.
    check(DistillLoss::Kl, 0.01, 4, 300.0);
}

// NLL = lse(q_S) − q_S,a* with a* = argmax q_T: ∂L/∂q_S,a = softmax(q_S)_a − [a = a*].
#[test]
fn nll_gradient_matches_finite_differences() {
    check(DistillLoss::Nll, 0.01, 5, 3.0);
    check(DistillLoss::Nll, 0.01, 6, 300.0);
}

// MSE = ½ Σ_a (q_S,a − q_T,a)²: ∂L/∂q_S,a = q_S,a − q_T,a.
#[test]
fn mse_gradient_matches_finite_differences() {
    check(DistillLoss::Mse, 0.01, 7, 3.0);
}

// KL(p_T^τ ‖ p_S) = CE(p_T^τ, p_S) − H(p_T^τ); as τ → 0, p_T^τ → onehot(argmax q_T), so the
// entropy term vanishes and both the loss and its gradient become NLL's.
#[test]
fn kl_tends_to_nll_as_tau_shrinks() {
    kl_tends_to_nll::<A1>();
    kl_tends_to_nll::<A2>();
}

fn kl_tends_to_nll<const N_ACTIONS: usize>() {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for _ in 0..20 {
        let q_s = rand_q::<N_ACTIONS>(&mut rng, 2.0);
        let mut q_t = rand_q::<N_ACTIONS>(&mut rng, 2.0);
        // A top-two margin of at least 0.1, so p_T at τ = 0.001 is one-hot to within e^-100.
        let top = dsrnet_trainer::controller::argmax(&q_t);
        q_t[top] += 0.1;
        let (mut g_kl, mut g_nll) = ([0.0f32; N_ACTIONS], [0.0f32; N_ACTIONS]);
        let l_nll = nll(&q_s, &q_t, &mut g_nll);
        let mut gaps = Vec::new();
        for tau in [1.0, 0.3, 0.1, 0.03, 0.01, 0.001] {
            let l_kl = kl(&q_s, &q_t, tau, &mut g_kl);
            let grad_gap = g_kl
                .iter()
                .zip(&g_nll)
                .map(|(a, b)| f64::from((a - b).abs()))
                .fold(0.0, f64::max);
            gaps.push(((l_kl - l_nll).abs(), grad_gap));
        }
        let (first, prev) = (gaps[0], gaps[gaps.len() - 1]);
        assert!(
            prev.0 <= first.0 + 1e-9 && prev.1 <= first.1 + 1e-9,
            "{gaps:?}"
        );
        assert!(prev.0 < 1e-6 && prev.1 < 1e-6, "τ = 0.001 gaps {prev:?}");
    }
}

#[test]
fn losses_are_finite_on_extreme_inputs() {
    let q_s = [1e4f32, -1e4, 0.0, 3.0, -3.0, 1e4, 5.0, 0.0, -1.0];
    let q_t = [-1e4f32, 1e4, 1.0, 0.0, 0.0, -5.0, 2.0, 0.0, 7.0];
    for loss in DistillLoss::ALL {
        let mut g = [0.0f32; A1];
        let l = loss.loss_and_grad(0.01, &q_s, &q_t, &mut g);
        assert!(l.is_finite() && l >= 0.0, "{loss}: {l}");
        assert!(g.iter().all(|x| x.is_finite()), "{loss}: {g:?}");
    }
    let mut g = [0.0f32; A1];
    // A constant shift of the student's Q-values leaves the softmax losses unchanged.
    let shifted: Vec<f32> = q_s.iter().map(|x| x + 100.0).collect();
    let a = kl(&q_s, &q_t, 0.01, &mut g);
    let b = kl(&shifted, &q_t, 0.01, &mut g);
    assert!((a - b).abs() < 1e-6 * a.max(1.0), "{a} vs {b}");
    let _ = mse(&q_s, &q_t, &mut g);
}
