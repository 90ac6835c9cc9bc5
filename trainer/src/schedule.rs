//! The exploration schedule: ε falls linearly with env steps, then stays.

use crate::config::TrainConfig;

/// Linear ε schedule over env steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpsilonSchedule {
    /// ε at step 0.
    pub start: f32,
    /// ε from `anneal_steps` on.
    pub end: f32,
    /// Steps over which ε moves from `start` to `end`.
    pub anneal_steps: u64,
}

impl EpsilonSchedule {
    /// The schedule of `cfg`.
    pub fn from_config(cfg: &TrainConfig) -> Self {
        EpsilonSchedule {
            start: cfg.epsilon_start,
            end: cfg.epsilon_end,
            anneal_steps: cfg.epsilon_anneal_steps,
        }
    }

    /// ε after `env_steps` steps.
    pub fn at(&self, env_steps: u64) -> f32 {
        if self.anneal_steps == 0 || env_steps >= self.anneal_steps {
            return self.end;
        }
        let frac = env_steps as f64 / self.anneal_steps as f64;
        (f64::from(self.start) + frac * (f64::from(self.end) - f64::from(self.start))) as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn linear_then_flat() {
        let s = EpsilonSchedule {
            start: 1.0,
            end: 0.05,
            anneal_steps: 50_000,
        };
        assert_eq!(s.at(0), 1.0);
        assert!((s.at(25_000) - 0.525).abs() < 1e-6);
        assert_eq!(s.at(50_000), 0.05);
        assert_eq!(s.at(1_000_000), 0.05);
    }
}
