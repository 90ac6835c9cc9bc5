//! The three distillation losses, per sample, with their gradient with respect to the
//! student's Q-values `q_S ∈ R^A` given the teacher's `q_T ∈ R^A`.
//!
//! Notation: `softmax(x)_a = exp(x_a − lse(x))`, `lse(x) = log Σ_b exp(x_b)` computed as
//! `m + log Σ_b exp(x_b − m)` with `m = max_b x_b`, so nothing overflows even when the
//! teacher's Q-values are divided by τ = 0.01.
//!
//! - **KL** (the default): the teacher's distribution is sharpened by
//!   the temperature τ, the student's is taken at temperature 1,
//!   ```text
//!   p_T = softmax(q_T / τ),  p_S = softmax(q_S)
//!   L   = KL(p_T ‖ p_S) = Σ_a p_T,a (log p_T,a − log p_S,a)
//!   ∂L/∂q_S = p_S − p_T
//!   ```
//!   Terms with `p_T,a = 0` (underflowed) contribute `0 · log 0 = 0`. As τ → 0, `p_T`
//!   becomes the one-hot of the teacher's argmax, its entropy `−Σ p_T log p_T` goes to 0
//!   and `L` becomes the NLL below.
//! - **NLL**: cross-entropy on the teacher's greedy action `a* = argmax q_T` (lowest index
//!   on ties, as the runtime picks it),
//!   ```text
//!   L = −log p_S,a* = lse(q_S) − q_S,a*,   ∂L/∂q_S = p_S − onehot(a*)
//!   ```
//! - **MSE**: regression on the Q-values themselves,
//!   ```text
//!   L = ½ ‖q_S − q_T‖²,   ∂L/∂q_S = q_S − q_T
//!   ```
//!
//! A batch's loss is the mean over its samples ([`batch_loss_and_grad`]), so its gradient is
//! the per-sample gradient divided by the batch size — or, with a [`SampleWeighting`], the
//! weighted mean ([`weighted_batch_loss_and_grad`]).
//!
//! `A` is the action count of the teacher's and the student's action set (9 or 17; the two
//! must agree, which the distillation config checks): rows are `A` long.

use dsrnet_runtime::MAX_ACTIONS;
use serde::{Deserialize, Serialize};

use crate::controller::argmax;

/// How the samples of a batch are weighted in its mean loss.
///
/// Why weight: most decisions in `pathway-v1` barely matter (open space: every action keeps
/// the UAV safe, the teacher's Q-values lie close together), a few decide a collision (next
/// to an obstacle, in a dense swarm: the Q-values spread far apart). A uniform mean spends
/// the student's small capacity on both alike; its failures at N = 16 and 32 are obstacle
/// hits (reports/tuning/README.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum SampleWeighting {
    /// Every sample counts the same.
    #[default]
    Uniform,
    /// Sample i counts `r_i / mean_batch(r)` with `r_i = max_a q_T,a − min_a q_T,a`, the
    /// spread of the teacher's Q-values: how much the choice matters to the teacher. The
    /// weights average 1 over the batch, so the learning rate keeps its meaning; a batch whose
    /// spreads are all 0 (or not finite) falls back to uniform.
    QRange,
}

impl SampleWeighting {
    /// The lower-case name used in configs and reports.
    pub fn name(self) -> &'static str {
        match self {
            SampleWeighting::Uniform => "uniform",
            SampleWeighting::QRange => "q-range",
        }
    }

    /// The weight of every row of `q_t` (rows of `n_actions`) into `out` (overwritten).
    pub fn weights(self, q_t: &[f32], n_actions: usize, out: &mut Vec<f32>) {
        out.clear();
        let rows = q_t.chunks_exact(n_actions.max(1));
        match self {
            SampleWeighting::Uniform => out.extend(rows.map(|_| 1.0)),
            SampleWeighting::QRange => {
                out.extend(rows.map(|r| {
                    let (lo, hi) = r
                        .iter()
                        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &q| {
                            (lo.min(q), hi.max(q))
                        });
                    hi - lo
                }));
                let mean = out.iter().map(|&r| f64::from(r)).sum::<f64>() / out.len().max(1) as f64;
                if mean.is_finite() && mean > 0.0 {
                    let inv = (1.0 / mean) as f32;
                    out.iter_mut().for_each(|w| *w *= inv);
                } else {
                    out.iter_mut().for_each(|w| *w = 1.0);
                }
            }
        }
    }
}

impl core::fmt::Display for SampleWeighting {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// Which distillation loss trains the student.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum DistillLoss {
    /// KL(softmax(q_T/τ) ‖ softmax(q_S)): the teacher sharpened by τ, the student at
    /// temperature 1.
    #[default]
    Kl,
    /// Negative log-likelihood of the teacher's greedy action.
    Nll,
    /// ½‖q_S − q_T‖² on the Q-values.
    Mse,
}

impl DistillLoss {
    /// All three, in report order.
    pub const ALL: [DistillLoss; 3] = [DistillLoss::Kl, DistillLoss::Nll, DistillLoss::Mse];

    /// The lower-case name used on the command line, in file names and in reports.
    pub fn name(self) -> &'static str {
        match self {
            DistillLoss::Kl => "kl",
            DistillLoss::Nll => "nll",
            DistillLoss::Mse => "mse",
        }
    }

    /// The per-sample loss of `q_s` against `q_t`; writes ∂L/∂q_S into `dq`.
    /// `tau` is only read by [`DistillLoss::Kl`].
    ///
    /// # Panics
    /// When the slices differ in length or are longer than `MAX_ACTIONS` (a programming
    /// error).
    pub fn loss_and_grad(self, tau: f32, q_s: &[f32], q_t: &[f32], dq: &mut [f32]) -> f64 {
        match self {
            DistillLoss::Kl => kl(q_s, q_t, tau, dq),
            DistillLoss::Nll => nll(q_s, q_t, dq),
            DistillLoss::Mse => mse(q_s, q_t, dq),
        }
    }
}

impl core::fmt::Display for DistillLoss {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// `log softmax(scale · x)` into `out[..x.len()]`, in f64 (log-sum-exp with the max
/// subtracted); returns that prefix.
fn log_softmax<'o>(x: &[f32], scale: f64, out: &'o mut [f64; MAX_ACTIONS]) -> &'o mut [f64] {
    assert!(x.len() <= MAX_ACTIONS, "Q-value row length {}", x.len());
    let out = &mut out[..x.len()];
    let mut m = f64::NEG_INFINITY;
    for (o, &v) in out.iter_mut().zip(x) {
        *o = scale * f64::from(v);
        m = m.max(*o);
    }
    let sum: f64 = out.iter().map(|&v| (v - m).exp()).sum();
    let lse = m + sum.ln();
    out.iter_mut().for_each(|v| *v -= lse);
    out
}

/// Checks that the student row, the teacher row and the gradient row are one length.
fn check_rows(q_s: &[f32], q_t: &[f32], dq: &[f32]) {
    assert_eq!(q_s.len(), q_t.len(), "student/teacher Q-value row length");
    assert_eq!(dq.len(), q_s.len(), "gradient row length");
}

/// KL(softmax(q_t/τ) ‖ softmax(q_s)); writes `softmax(q_s) − softmax(q_t/τ)` into `dq`.
pub fn kl(q_s: &[f32], q_t: &[f32], tau: f32, dq: &mut [f32]) -> f64 {
    check_rows(q_s, q_t, dq);
    let (mut buf_t, mut buf_s) = ([0.0; MAX_ACTIONS], [0.0; MAX_ACTIONS]);
    let log_pt = log_softmax(q_t, 1.0 / f64::from(tau), &mut buf_t);
    let log_ps = log_softmax(q_s, 1.0, &mut buf_s);
    let mut loss = 0.0;
    for a in 0..q_s.len() {
        let pt = log_pt[a].exp();
        // 0 · log 0 = 0: an underflowed teacher probability contributes nothing.
        if pt > 0.0 {
            loss += pt * (log_pt[a] - log_ps[a]);
        }
        dq[a] = (log_ps[a].exp() - pt) as f32;
    }
    // KL ≥ 0; rounding can leave a tiny negative value when the distributions coincide.
    loss.max(0.0)
}

/// −log softmax(q_s)[argmax q_t]; writes `softmax(q_s) − onehot(argmax q_t)` into `dq`.
pub fn nll(q_s: &[f32], q_t: &[f32], dq: &mut [f32]) -> f64 {
    check_rows(q_s, q_t, dq);
    let target = argmax(q_t);
    let mut buf = [0.0; MAX_ACTIONS];
    let log_ps = log_softmax(q_s, 1.0, &mut buf);
    for (a, g) in dq.iter_mut().enumerate() {
        *g = (log_ps[a].exp() - f64::from(u8::from(a == target))) as f32;
    }
    -log_ps[target]
}

/// ½‖q_s − q_t‖²; writes `q_s − q_t` into `dq`.
pub fn mse(q_s: &[f32], q_t: &[f32], dq: &mut [f32]) -> f64 {
    check_rows(q_s, q_t, dq);
    let mut loss = 0.0;
    for a in 0..q_s.len() {
        let e = q_s[a] - q_t[a];
        dq[a] = e;
        loss += 0.5 * f64::from(e) * f64::from(e);
    }
    loss
}

/// Mean loss over a batch of rows (`q_s`, `q_t`: (B, A) row-major, `A = n_actions`);
/// writes the gradient of that mean, (B, A), into `dq`. An empty batch has loss 0.
///
/// # Panics
/// When the three slices differ in length or are not a multiple of `n_actions`, or
/// `n_actions` is 0 or above `MAX_ACTIONS`.
pub fn batch_loss_and_grad(
    loss: DistillLoss,
    tau: f32,
    n_actions: usize,
    q_s: &[f32],
    q_t: &[f32],
    dq: &mut [f32],
) -> f64 {
    let mut weights = Vec::new();
    weighted_batch_loss_and_grad(
        loss,
        tau,
        SampleWeighting::Uniform,
        (n_actions, q_s, q_t),
        dq,
        &mut weights,
    )
}

/// The weighted mean loss of a batch, `Σ_i w_i L_i / n`, and its gradient (row i is
/// `w_i / n` times the per-sample gradient) into `dq`; `rows` is `(n_actions, q_s, q_t)`,
/// `weights` scratch space for the per-row weights of `weighting`. With
/// [`SampleWeighting::Uniform`] this is exactly [`batch_loss_and_grad`].
///
/// # Panics
/// As [`batch_loss_and_grad`].
pub fn weighted_batch_loss_and_grad(
    loss: DistillLoss,
    tau: f32,
    weighting: SampleWeighting,
    (n_actions, q_s, q_t): (usize, &[f32], &[f32]),
    dq: &mut [f32],
    weights: &mut Vec<f32>,
) -> f64 {
    assert!(
        (1..=MAX_ACTIONS).contains(&n_actions),
        "n_actions {n_actions} outside 1..={MAX_ACTIONS}"
    );
    assert_eq!(q_s.len(), q_t.len(), "student/teacher batch length");
    assert_eq!(q_s.len(), dq.len(), "gradient batch length");
    assert_eq!(
        q_s.len() % n_actions,
        0,
        "batch is not a whole number of rows"
    );
    let n = q_s.len() / n_actions;
    if n == 0 {
        return 0.0;
    }
    weighting.weights(q_t, n_actions, weights);
    let mut total = 0.0;
    for (((s, t), g), &w) in q_s
        .chunks_exact(n_actions)
        .zip(q_t.chunks_exact(n_actions))
        .zip(dq.chunks_exact_mut(n_actions))
        .zip(weights.iter())
    {
        total += f64::from(w) * loss.loss_and_grad(tau, s, t, g);
        let scale = w / n as f32;
        g.iter_mut().for_each(|x| *x *= scale);
    }
    total / n as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Set 1's 9 actions, the row length of the hand-computed cases below.
    const N_ACTIONS: usize = 9;

    #[test]
    fn hand_computed_values() {
        let q_s = [0.0f32; N_ACTIONS];
        let mut q_t = [0.0f32; N_ACTIONS];
        q_t[3] = 1.0;
        let mut g = [0.0f32; N_ACTIONS];
        // Uniform student, one-hot teacher (τ small): KL = NLL = log 9.
        let ln9 = (N_ACTIONS as f64).ln();
        assert!((kl(&q_s, &q_t, 0.01, &mut g) - ln9).abs() < 1e-9);
        assert!((g[3] - (1.0 / 9.0 - 1.0)).abs() < 1e-6);
        assert!((nll(&q_s, &q_t, &mut g) - ln9).abs() < 1e-12);
        assert!((mse(&q_s, &q_t, &mut g) - 0.5).abs() < 1e-12);
        assert_eq!(g[3], -1.0);
        // Identical distributions: KL 0 and zero gradient, even at huge logits.
        let big = [900.0f32, -3.0, 2.0, 0.0, 1.0, 5.0, -7.0, 8.0, 899.0];
        let l = kl(&big, &big, 1.0, &mut g);
        assert!(
            l.abs() < 1e-12 && g.iter().all(|x| x.abs() < 1e-6),
            "{l} {g:?}"
        );
    }

    #[test]
    fn batch_is_the_mean() {
        let q_s = [0.5f32; 2 * N_ACTIONS];
        let mut q_t = [0.0f32; 2 * N_ACTIONS];
        q_t[N_ACTIONS] = 2.0;
        let mut g = [0.0f32; 2 * N_ACTIONS];
        let l = batch_loss_and_grad(DistillLoss::Mse, 0.01, N_ACTIONS, &q_s, &q_t, &mut g);
        let want = (9.0 * 0.125 + 8.0 * 0.125 + 0.5 * 2.25) / 2.0;
        assert!((l - want).abs() < 1e-9, "{l} vs {want}");
        assert!((g[N_ACTIONS] - (-1.5 / 2.0)).abs() < 1e-7);
    }

    #[test]
    fn q_range_weights_average_one_and_follow_the_teachers_spread() {
        let mut q_t = vec![0.0f32; 3 * N_ACTIONS];
        q_t[1] = 2.0; // row 0: spread 2
        q_t[N_ACTIONS] = -1.0; // row 1: spread 1 (row 2: spread 0)
        let mut w = Vec::new();
        SampleWeighting::QRange.weights(&q_t, N_ACTIONS, &mut w);
        assert_eq!(w, vec![2.0, 1.0, 0.0]);
        SampleWeighting::Uniform.weights(&q_t, N_ACTIONS, &mut w);
        assert_eq!(w, vec![1.0; 3]);
        // No spread anywhere (or a non-finite one): uniform.
        SampleWeighting::QRange.weights(&[0.5; 2 * N_ACTIONS], N_ACTIONS, &mut w);
        assert_eq!(w, vec![1.0; 2]);
        let mut bad = vec![0.0f32; N_ACTIONS];
        bad[0] = f32::INFINITY;
        SampleWeighting::QRange.weights(&bad, N_ACTIONS, &mut w);
        assert_eq!(w, vec![1.0]);
    }

    #[test]
    fn weighted_batch_gradient_matches_finite_differences() {
        let q_s: Vec<f32> = (0..2 * N_ACTIONS)
            .map(|i| (i as f32 * 0.37).sin())
            .collect();
        let q_t: Vec<f32> = (0..2 * N_ACTIONS)
            .map(|i| (i as f32 * 0.91).cos() * if i < N_ACTIONS { 3.0 } else { 0.5 })
            .collect();
        let mut w = Vec::new();
        for loss in DistillLoss::ALL {
            let f = |q: &[f32]| {
                let mut g = vec![0.0; q.len()];
                let mut w = Vec::new();
                weighted_batch_loss_and_grad(
                    loss,
                    0.5,
                    SampleWeighting::QRange,
                    (N_ACTIONS, q, &q_t),
                    &mut g,
                    &mut w,
                )
            };
            let mut g = vec![0.0; q_s.len()];
            weighted_batch_loss_and_grad(
                loss,
                0.5,
                SampleWeighting::QRange,
                (N_ACTIONS, &q_s, &q_t),
                &mut g,
                &mut w,
            );
            for i in 0..q_s.len() {
                let h = 1e-3f32;
                let (mut up, mut down) = (q_s.clone(), q_s.clone());
                up[i] += h;
                down[i] -= h;
                let fd = (f(&up) - f(&down)) / (2.0 * f64::from(h));
                assert!(
                    (fd - f64::from(g[i])).abs() < 2e-3,
                    "{loss} component {i}: finite difference {fd}, analytic {}",
                    g[i]
                );
            }
            // The row with the larger teacher spread pulls harder than uniform weighting.
            let mut u = vec![0.0; q_s.len()];
            batch_loss_and_grad(loss, 0.5, N_ACTIONS, &q_s, &q_t, &mut u);
            let norm = |v: &[f32]| v.iter().map(|x| x * x).sum::<f32>().sqrt();
            assert!(norm(&g[..N_ACTIONS]) > norm(&u[..N_ACTIONS]), "{loss}");
        }
    }

    #[test]
    fn set_2_rows_are_17_long() {
        // A uniform student over 17 actions, a one-hot teacher: KL = NLL = log 17, and the
        // teacher's action gets 1/17 − 1.
        let a = 17;
        let q_s = vec![0.0f32; 2 * a];
        let mut q_t = vec![0.0f32; 2 * a];
        q_t[12] = 1.0;
        q_t[a + 16] = 1.0;
        for loss in [DistillLoss::Kl, DistillLoss::Nll] {
            let mut g = vec![0.0f32; 2 * a];
            let l = batch_loss_and_grad(loss, 0.01, a, &q_s, &q_t, &mut g);
            assert!((l - (a as f64).ln()).abs() < 1e-9, "{loss}: {l}");
            // The batch mean halves each row's gradient.
            assert!((g[12] - (1.0 / 17.0 - 1.0) / 2.0).abs() < 1e-6, "{loss}");
            assert!(
                (g[a + 16] - (1.0 / 17.0 - 1.0) / 2.0).abs() < 1e-6,
                "{loss}"
            );
            assert!((g[0] - 1.0 / 34.0).abs() < 1e-6, "{loss}");
        }
        // Read as rows of 9 the same numbers are another batch (4 rows of 9 would not
        // divide 34): a wrong row length is caught, not silently mis-sliced.
        let r = std::panic::catch_unwind(|| {
            let mut g = vec![0.0f32; 2 * a];
            batch_loss_and_grad(DistillLoss::Mse, 0.01, 9, &q_s, &q_t, &mut g)
        });
        assert!(r.is_err());
        let mut w = Vec::new();
        SampleWeighting::QRange.weights(&q_t, a, &mut w);
        assert_eq!(w, vec![1.0, 1.0]);
    }
}
