//! Schedules over env steps: ε falls linearly, then stays; the learning rate falls linearly
//! from `lr` to `lr_end` over the whole run when `lr_end` is set.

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

/// The learning rate of update number `updates` (0-based) taken after `env_steps` steps:
/// [`lr_decayed`], scaled by `(k + 1) / lr_warmup_updates` during the warm-up, where `k`
/// counts updates from the start and again from the end of `freeze_agent_updates`: the agent
/// network's optimizer statistics are still empty when it starts learning there, so its
/// first steps would be the same up-to-10× steps the first warm-up prevents.
pub fn lr_at(cfg: &TrainConfig, env_steps: u64, updates: u64) -> f32 {
    let lr = lr_decayed(cfg, env_steps);
    let k = match updates.checked_sub(cfg.freeze_agent_updates) {
        Some(after_freeze) if cfg.freeze_agent_updates > 0 => after_freeze,
        _ => updates,
    };
    if k >= cfg.lr_warmup_updates {
        return lr;
    }
    (f64::from(lr) * (k + 1) as f64 / cfg.lr_warmup_updates as f64) as f32
}

/// The learning rate after `env_steps` steps: `lr`, or the linear blend towards `lr_end`
/// reached at `total_env_steps` (and kept after it, for a run extended past its budget).
pub fn lr_decayed(cfg: &TrainConfig, env_steps: u64) -> f32 {
    let Some(end) = cfg.lr_end else {
        return cfg.lr;
    };
    if cfg.total_env_steps == 0 || env_steps >= cfg.total_env_steps {
        return end;
    }
    let frac = env_steps as f64 / cfg.total_env_steps as f64;
    (f64::from(cfg.lr) + frac * (f64::from(end) - f64::from(cfg.lr))) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lr_constant_without_end_and_linear_with_it() {
        let mut cfg = TrainConfig {
            lr: 5e-4,
            total_env_steps: 100_000,
            ..TrainConfig::default()
        };
        assert_eq!(lr_decayed(&cfg, 0), 5e-4);
        assert_eq!(lr_decayed(&cfg, 99_999), 5e-4);
        cfg.lr_end = Some(5e-5);
        assert_eq!(lr_decayed(&cfg, 0), 5e-4);
        assert!((lr_decayed(&cfg, 50_000) - 2.75e-4).abs() < 1e-9);
        assert_eq!(lr_decayed(&cfg, 100_000), 5e-5);
        assert_eq!(lr_decayed(&cfg, 200_000), 5e-5);
    }

    #[test]
    fn warm_up_ramps_the_first_updates_only() {
        let mut cfg = TrainConfig {
            lr: 1e-3,
            ..TrainConfig::default()
        };
        // No warm-up: every update at lr.
        assert_eq!(lr_at(&cfg, 0, 0), 1e-3);
        cfg.lr_warmup_updates = 4;
        let ramp: Vec<f32> = (0..6).map(|u| lr_at(&cfg, 0, u)).collect();
        assert_eq!(ramp, vec![2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 1e-3]);
        // With the agent frozen for 5 updates the ramp starts again when it thaws.
        cfg.freeze_agent_updates = 5;
        let ramp: Vec<f32> = (0..11).map(|u| lr_at(&cfg, 0, u)).collect();
        assert_eq!(
            ramp,
            vec![2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 2.5e-4, 5e-4, 7.5e-4, 1e-3, 1e-3, 1e-3]
        );
    }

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
