//! Progress reporting. Long computations (a training run, a distillation) tell an observer
//! how far they are through this trait; the library draws nothing itself (the `dsrnet`
//! binary implements it with a progress bar, tests and the pipeline pass [`Silent`]).
//!
//! A computation runs in stages; each announces its total work in units with
//! [`Progress::stage`] and then reports the units it finishes with [`Progress::advance`].
//! The count and the `advance` calls live side by side in the stage that does the work, so
//! they cannot drift apart.

/// An observer of a long computation. Every method defaults to doing nothing.
///
/// `Sync` because distillation fits run on several threads and report to one observer.
pub trait Progress: Sync {
    /// A stage named `name` with `units` work units begins.
    fn stage(&self, name: &str, units: u64) {
        let _ = (name, units);
    }
    /// `units` more work units of the current stage are done.
    fn advance(&self, units: u64) {
        let _ = units;
    }
    /// What is happening now, in a few words (shown beside the bar).
    fn status(&self, message: &str) {
        let _ = message;
    }
    /// Still busy inside a unit (e.g. one episode of an evaluation counted per swarm size).
    fn tick(&self) {}
    /// The computation is over (a progress bar clears itself, before results are printed).
    fn finish(&self) {}
}

/// Reports nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {}
