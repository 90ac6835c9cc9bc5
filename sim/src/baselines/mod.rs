//! Baseline controllers flown on the same seeds as the learned policies.
//!
//! - [`Straight`]: full speed at the goal, no avoidance (the lower bound).
//! - [`Orca`]: ORCA (optimal reciprocal collision avoidance) through `dodgy_3d`.

mod orca;
mod straight;

pub use orca::{Orca, OrcaConfig};
pub use straight::Straight;

use crate::controller::Controller;

/// The baselines by name, for command lines and reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Baseline {
    /// [`Straight`].
    Straight,
    /// [`Orca`] with [`OrcaConfig::default`].
    Orca,
}

impl Baseline {
    /// Every baseline.
    pub const ALL: [Baseline; 2] = [Baseline::Straight, Baseline::Orca];

    /// Name used in reports (`straight`, `orca`).
    pub fn name(self) -> &'static str {
        match self {
            Baseline::Straight => "straight",
            Baseline::Orca => "orca",
        }
    }

    /// A fresh controller.
    pub fn controller(self) -> Box<dyn Controller> {
        match self {
            Baseline::Straight => Box::new(Straight),
            Baseline::Orca => Box::new(Orca::new(OrcaConfig::default())),
        }
    }
}

/// A pathway-v1 episode of `n_uavs` flown by ORCA for `warmup_steps` from training seed
/// 1,000,000, and ORCA's commands for its next step: a mid-episode state (UAVs spread out,
/// neighbours in range) for measuring the cost of one sim step. The sim-step benchmark and the
/// step-cost example both start from it.
///
/// # Panics
/// If `n_uavs` is not a swarm size pathway-v1 can hold.
pub fn orca_mid_episode(n_uavs: usize, warmup_steps: usize) -> (crate::Env, Vec<[f32; 3]>) {
    let mut env =
        crate::Env::new(crate::ScenarioConfig::pathway_v1(), n_uavs).expect("valid swarm size");
    env.reset(1_000_000);
    let mut orca = Orca::new(OrcaConfig::default());
    let mut cmds = vec![[0.0f32; 3]; n_uavs];
    for _ in 0..warmup_steps {
        orca.commands(&env, &mut cmds);
        env.step_velocities(&cmds);
    }
    orca.commands(&env, &mut cmds);
    (env, cmds)
}
