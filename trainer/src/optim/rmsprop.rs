//! RMSprop, PyTorch semantics (no momentum, not centred):
//! `v ← α v + (1 − α) g²`, `p ← p − lr · g / (√v + ε)`.

/// RMSprop hyperparameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RmsPropConfig {
    /// Learning rate (default 5e-4, PyMARL's QMIX).
    pub lr: f32,
    /// Smoothing constant α (default 0.99).
    pub alpha: f32,
    /// Term added to the denominator (default 1e-5, PyMARL's `optim_eps`).
    pub eps: f32,
}

impl Default for RmsPropConfig {
    fn default() -> Self {
        RmsPropConfig {
            lr: 5e-4,
            alpha: 0.99,
            eps: 1e-5,
        }
    }
}

/// RMSprop with its per-parameter square average.
#[derive(Clone, Debug, PartialEq)]
pub struct RmsProp {
    /// Hyperparameters.
    pub config: RmsPropConfig,
    /// Running average of squared gradients, one per parameter.
    pub square_avg: Vec<f32>,
    /// Updates taken.
    pub n_steps: u64,
}

impl RmsProp {
    /// Zero state for `n_params` parameters.
    pub fn new(config: RmsPropConfig, n_params: usize) -> Self {
        RmsProp {
            config,
            square_avg: vec![0.0; n_params],
            n_steps: 0,
        }
    }

    /// One update.
    ///
    /// # Panics
    /// When the slice lengths differ from the state's.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(params.len(), self.square_avg.len(), "params/state length");
        assert_eq!(grads.len(), self.square_avg.len(), "grads/state length");
        let RmsPropConfig { lr, alpha, eps } = self.config;
        for ((p, &g), v) in params.iter_mut().zip(grads).zip(&mut self.square_avg) {
            *v = alpha * *v + (1.0 - alpha) * g * g;
            *p -= lr * g / (v.sqrt() + eps);
        }
        self.n_steps += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_step_matches_hand_computation() {
        // v = 0.01 g² ; step = lr g / (√v + ε) = lr · g / (0.1 |g| + 1e-5)
        let mut o = RmsProp::new(RmsPropConfig::default(), 2);
        let mut p = [1.0f32, -2.0];
        o.step(&mut p, &[0.5, -3.0]);
        let want0 = 1.0 - 5e-4 * 0.5 / (0.05 + 1e-5);
        let want1 = -2.0 + 5e-4 * 3.0 / (0.3 + 1e-5);
        assert!((p[0] - want0).abs() < 1e-7, "{} vs {want0}", p[0]);
        assert!((p[1] - want1).abs() < 1e-7, "{} vs {want1}", p[1]);
    }

    #[test]
    fn minimises_a_quadratic() {
        let mut o = RmsProp::new(
            RmsPropConfig {
                lr: 1e-2,
                ..RmsPropConfig::default()
            },
            1,
        );
        let mut p = [3.0f32];
        for _ in 0..2000 {
            let g = [2.0 * p[0]];
            o.step(&mut p, &g);
        }
        assert!(p[0].abs() < 0.05, "{}", p[0]);
    }
}
