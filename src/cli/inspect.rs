//! `dsrnet inspect`.

use std::path::PathBuf;

use anyhow::Context;
use dsrnet_trainer::inspect::describe;

/// Arguments of `inspect`.
#[derive(clap::Args, Debug, Clone)]
pub struct InspectArgs {
    /// A `.dsr` model file or a training checkpoint.
    pub file: PathBuf,
}

/// Runs `inspect`.
pub fn run(args: &InspectArgs) -> anyhow::Result<()> {
    let bytes =
        std::fs::read(&args.file).with_context(|| format!("reading {}", args.file.display()))?;
    print!("{}", describe(&bytes)?);
    Ok(())
}
