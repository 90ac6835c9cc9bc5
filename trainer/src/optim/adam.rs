//! Adam, PyTorch semantics (bias-corrected moments, ε outside the square root):
//! `m ← β₁ m + (1 − β₁) g`, `v ← β₂ v + (1 − β₂) g²`,
//! `p ← p − lr · (m / (1 − β₁ᵗ)) / (√(v / (1 − β₂ᵗ)) + ε)`.

/// Adam hyperparameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdamConfig {
    /// Learning rate (default 5e-4).
    pub lr: f32,
    /// First-moment decay β₁ (default 0.9).
    pub beta1: f32,
    /// Second-moment decay β₂ (default 0.999).
    pub beta2: f32,
    /// Term added to the denominator (default 1e-8).
    pub eps: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        AdamConfig {
            lr: 5e-4,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
        }
    }
}

/// Adam with its per-parameter moments.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    /// Hyperparameters.
    pub config: AdamConfig,
    /// First moment, one per parameter.
    pub exp_avg: Vec<f32>,
    /// Second moment, one per parameter.
    pub exp_avg_sq: Vec<f32>,
    /// Updates taken (the `t` of the bias correction).
    pub n_steps: u64,
}

impl Adam {
    /// Zero state for `n_params` parameters.
    pub fn new(config: AdamConfig, n_params: usize) -> Self {
        Adam {
            config,
            exp_avg: vec![0.0; n_params],
            exp_avg_sq: vec![0.0; n_params],
            n_steps: 0,
        }
    }

    /// One update.
    ///
    /// # Panics
    /// When the slice lengths differ from the state's.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(params.len(), self.exp_avg.len(), "params/state length");
        assert_eq!(grads.len(), self.exp_avg.len(), "grads/state length");
        self.n_steps += 1;
        let AdamConfig {
            lr,
            beta1,
            beta2,
            eps,
        } = self.config;
        // Bias corrections in f64: βᵗ for large t underflows gracefully either way, but
        // f64 keeps the early steps exact.
        let t = self.n_steps as i32;
        let bc1 = (1.0 - f64::from(beta1).powi(t)) as f32;
        let bc2_sqrt = (1.0 - f64::from(beta2).powi(t)).sqrt() as f32;
        let step_size = lr / bc1;
        for (((p, &g), m), v) in params
            .iter_mut()
            .zip(grads)
            .zip(&mut self.exp_avg)
            .zip(&mut self.exp_avg_sq)
        {
            *m = beta1 * *m + (1.0 - beta1) * g;
            *v = beta2 * *v + (1.0 - beta2) * g * g;
            *p -= step_size * *m / (v.sqrt() / bc2_sqrt + eps);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_is_lr_times_sign() {
        // With bias correction, m̂ = g and v̂ = g², so the first step is lr · g/(|g| + ε).
        let mut o = Adam::new(AdamConfig::default(), 3);
        let mut p = [0.0f32, 1.0, -1.0];
        o.step(&mut p, &[2.0, -0.1, 0.0]);
        assert!((p[0] + 5e-4).abs() < 1e-8);
        assert!((p[1] - (1.0 + 5e-4)).abs() < 1e-7);
        assert_eq!(p[2], -1.0);
    }

    #[test]
    fn minimises_a_quadratic() {
        let mut o = Adam::new(
            AdamConfig {
                lr: 1e-2,
                ..AdamConfig::default()
            },
            1,
        );
        let mut p = [3.0f32];
        for _ in 0..3000 {
            let g = [2.0 * p[0]];
            o.step(&mut p, &g);
        }
        assert!(p[0].abs() < 0.05, "{}", p[0]);
    }
}
