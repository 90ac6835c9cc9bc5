//! Global-norm gradient clipping, as `torch.nn.utils.clip_grad_norm_`.

/// Scales `grads` in place so their global L2 norm is at most `max_norm`; returns the norm
/// before clipping (the figure logged as `train/grad_norm`).
///
/// Like PyTorch, the scale is `max_norm / (norm + 1e-6)` and only applied when below 1. A
/// non-finite norm leaves the gradients untouched; the caller decides what to do with it.
pub fn clip_grad_norm(grads: &mut [f32], max_norm: f32) -> f32 {
    // Accumulate in f64: 60k squared terms in f32 lose digits the clip decision depends on.
    let norm = grads
        .iter()
        .map(|&g| f64::from(g) * f64::from(g))
        .sum::<f64>()
        .sqrt() as f32;
    if norm.is_finite() {
        let coef = max_norm / (norm + 1e-6);
        if coef < 1.0 {
            grads.iter_mut().for_each(|g| *g *= coef);
        }
    }
    norm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_only_above_the_limit() {
        let mut g = [3.0f32, 4.0];
        assert_eq!(clip_grad_norm(&mut g, 10.0), 5.0);
        assert_eq!(g, [3.0, 4.0]);
        let n = clip_grad_norm(&mut g, 1.0);
        assert_eq!(n, 5.0);
        let after = (g[0] * g[0] + g[1] * g[1]).sqrt();
        assert!((after - 1.0).abs() < 1e-5, "{after}");
        assert!((g[0] / g[1] - 0.75).abs() < 1e-6);
    }
}
