//! Learned policies in the evaluation loop: every UAV decides through the runtime's
//! `Model::decide` on the exported `.dsr` file, exactly as on the UAV itself, optionally
//! followed by the runtime's boundary guard (`BoundaryGuard::choose`), as a UAV flying it would.
use std::path::Path;

use anyhow::Context;
use dsrnet_runtime::{Action, BoundaryGuard, Model, Observation, Scratch};
use dsrnet_sim::DiscretePolicy;

/// A `.dsr` model flown through the runtime; counts the decisions that fell back to hover.
pub struct RuntimePolicy {
    model: Model<'static>,
    // Boxed: the scratch is ~23 KiB and controllers are moved around.
    scratch: Box<Scratch>,
    /// Decisions made.
    pub decisions: u64,
    /// Decisions where the input was unusable and the runtime hovered instead.
    pub fallbacks: u64,
    /// The boundary guard applied after every decision, if any.
    guard: Option<BoundaryGuard>,
    /// Decisions the guard changed.
    pub overrides: u64,
}

impl std::fmt::Debug for RuntimePolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RuntimePolicy")
            .field("params", &self.model.param_count())
            .field("decisions", &self.decisions)
            .field("fallbacks", &self.fallbacks)
            .field("guard", &self.guard)
            .field("overrides", &self.overrides)
            .finish()
    }
}

impl RuntimePolicy {
    /// Wraps a loaded model.
    pub fn new(model: Model<'static>) -> Self {
        RuntimePolicy {
            model,
            scratch: Box::new(Scratch::new()),
            decisions: 0,
            fallbacks: 0,
            guard: None,
            overrides: 0,
        }
    }

    /// The same policy with `guard` choosing among its actions after every decision.
    pub fn with_guard(mut self, guard: BoundaryGuard) -> anyhow::Result<Self> {
        guard.validate()?;
        self.guard = Some(guard);
        Ok(self)
    }

    /// Reads and validates a `.dsr` file.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        let model = Model::from_bytes_owned(&bytes)
            .with_context(|| format!("loading model {}", path.display()))?;
        Ok(Self::new(model))
    }

    /// The loaded model.
    pub fn model(&self) -> &Model<'static> {
        &self.model
    }
}

impl DiscretePolicy for RuntimePolicy {
    fn act(&mut self, obs: &Observation<'_>) -> Action {
        let d = self.model.decide(obs, &mut self.scratch);
        self.decisions += 1;
        self.fallbacks += u64::from(d.fallback.is_some());
        match &self.guard {
            Some(g) => {
                let out = g.choose(&d, &obs.own);
                self.overrides += u64::from(out.overridden);
                out.action
            }
            None => d.action,
        }
    }
}
