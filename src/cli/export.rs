//! `dsrnet export`.

use std::path::PathBuf;

use anyhow::Context;

use dsrnet_trainer::checkpoint::Checkpoint;
use dsrnet_trainer::export::export_dsr;
use dsrnet_trainer::train::TrainState;

/// Arguments of `export`.
#[derive(clap::Args, Debug, Clone)]
pub struct ExportArgs {
    /// Training checkpoint (a run's checkpoint.bin).
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Output `.dsr` model file.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `export`.
pub fn run(args: &ExportArgs) -> anyhow::Result<()> {
    let ck = Checkpoint::load(&args.checkpoint)
        .with_context(|| format!("loading checkpoint {}", args.checkpoint.display()))?;
    let state = TrainState::from_checkpoint(&ck, None)?;
    export_dsr(&state.learner.agent, &args.out)?;
    println!(
        "exported the online agent network ({} env steps) to {}",
        ck.counters.env_steps,
        args.out.display()
    );
    Ok(())
}
