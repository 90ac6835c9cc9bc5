//! Where a training run's wall time goes, phase by phase.
//!
//! The training loop and the runner add the wall time of each phase as it happens (two clock
//! reads around a phase, about 50 ns, against milliseconds per env step), so every run
//! carries its own breakdown in [`crate::train::TrainSummary::phases`]. Nothing here changes
//! what a run computes.

use std::time::Instant;

/// Wall seconds spent in each phase of a training run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Featurizing every UAV's observation (the runtime's featurizer over the sim's
    /// sensing), once per frame: the features serve acting and replay alike.
    pub observe_s: f64,
    /// The batched DSRNet forward and ε-greedy choice of every flying UAV.
    pub act_s: f64,
    /// The world step: dynamics, swept collisions, rewards.
    pub sim_s: f64,
    /// Recording frames into the episode and pushing it into the replay buffer.
    pub replay_s: f64,
    /// Learner updates, batch sampling included.
    pub update_s: f64,
    /// Greedy validation evaluations and best-snapshot writes.
    pub eval_s: f64,
    /// Periodic and final checkpoints.
    pub checkpoint_s: f64,
}

impl PhaseTimes {
    /// The phases with their names, in loop order.
    pub fn named(&self) -> [(&'static str, f64); 7] {
        [
            ("observe", self.observe_s),
            ("act", self.act_s),
            ("sim", self.sim_s),
            ("replay", self.replay_s),
            ("update", self.update_s),
            ("eval", self.eval_s),
            ("checkpoint", self.checkpoint_s),
        ]
    }

    /// Seconds over all phases.
    pub fn total_s(&self) -> f64 {
        self.named().iter().map(|(_, s)| s).sum()
    }

    /// Adds `other` phase by phase.
    pub fn add(&mut self, other: &PhaseTimes) {
        self.observe_s += other.observe_s;
        self.act_s += other.act_s;
        self.sim_s += other.sim_s;
        self.replay_s += other.replay_s;
        self.update_s += other.update_s;
        self.eval_s += other.eval_s;
        self.checkpoint_s += other.checkpoint_s;
    }
}

/// Runs `f` and adds its wall time to `*slot`.
pub(crate) fn timed<T>(slot: &mut f64, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let out = f();
    *slot += t0.elapsed().as_secs_f64();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn timed_adds_to_its_slot_and_totals_add_up() {
        let mut p = PhaseTimes::default();
        let v = timed(&mut p.sim_s, || 7);
        assert_eq!(v, 7);
        assert!(p.sim_s >= 0.0);
        p.update_s = 2.0;
        p.act_s = 1.0;
        let mut q = p;
        q.add(&p);
        assert_eq!(q.update_s, 4.0);
        assert!((q.total_s() - 2.0 * p.total_s()).abs() < 1e-12);
        assert_eq!(p.named()[4], ("update", 2.0));
    }
}
