//! Progress bars on stderr: the binary's implementation of the libraries'
//! [`Progress`] callbacks.

use dsrnet_trainer::progress::Progress;
use indicatif::{ProgressBar, ProgressStyle};

/// Bar layout of a training run (units: env steps).
pub const TRAIN_TEMPLATE: &str =
    "{elapsed_precise} [{bar:30}] {pos}/{len} env steps ({per_sec}, eta {eta}) {msg}";
/// Bar layout of a distillation (units: collection passes, epochs, evaluations per stage).
pub const DISTILL_TEMPLATE: &str = "{elapsed_precise} {prefix} [{bar:30}] {pos}/{len} {msg}";
/// Bar layout of a benchmark evaluation (units: episodes).
pub const EPISODES_TEMPLATE: &str = "{msg:>16} [{bar:40}] {pos}/{len} episodes, eta {eta}";

/// A progress bar that follows a computation's stages: each stage restarts the bar at 0 of
/// its own length, with the stage's name as the bar's prefix.
#[derive(Debug)]
pub struct Bar(ProgressBar);

impl Bar {
    /// A bar drawn with `template` (one of the `*_TEMPLATE`s), or a hidden one when `show`
    /// is false (`--quiet`).
    pub fn new(show: bool, template: &str) -> Self {
        if !show {
            return Bar(ProgressBar::hidden());
        }
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template(template)
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        Bar(bar)
    }
}

impl Drop for Bar {
    fn drop(&mut self) {
        // A command that fails halfway leaves no half-drawn bar above its error.
        self.0.finish_and_clear();
    }
}

impl Progress for Bar {
    fn stage(&self, name: &str, units: u64) {
        self.0.set_prefix(name.to_owned());
        self.0.set_length(units);
        self.0.set_position(0);
    }

    fn advance(&self, units: u64) {
        self.0.inc(units);
    }

    fn status(&self, message: &str) {
        self.0.set_message(message.to_owned());
    }

    fn tick(&self) {
        self.0.tick();
    }

    fn finish(&self) {
        self.0.finish_and_clear();
    }
}
