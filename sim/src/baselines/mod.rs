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
