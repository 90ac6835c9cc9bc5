//! Errors of the sim library.

/// Why a scenario or an environment could not be built.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum SimError {
    /// A config field has an unusable value.
    InvalidConfig {
        /// The field (or fields) at fault.
        field: &'static str,
        /// What is required.
        reason: &'static str,
    },
    /// The swarm size is outside what the world supports.
    InvalidSwarmSize {
        /// The requested number of UAVs.
        n_uavs: usize,
        /// The largest supported number.
        max: usize,
    },
}

impl core::fmt::Display for SimError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SimError::InvalidConfig { field, reason } => {
                write!(f, "invalid scenario config: `{field}` {reason}")
            }
            SimError::InvalidSwarmSize { n_uavs, max } => {
                write!(
                    f,
                    "unsupported swarm size {n_uavs}; supported sizes are 1..={max}"
                )
            }
        }
    }
}

impl std::error::Error for SimError {}
