//! The trainer's subcommands: `train`, `transfer`, `export`, `inspect`, `distill`. The `dsrnet` binary flattens
//! [`TrainerCommand`] into its own command enum and calls [`run`].

mod export;
mod inspect;
mod train;

pub use export::ExportArgs;
pub use inspect::{describe, InspectArgs};
pub use train::{TrainArgs, TransferArgs};

/// The trainer's subcommands.
#[derive(clap::Subcommand, Debug, Clone)]
pub enum TrainerCommand {
    /// Train a DSRNet policy (QMIX or independent Double DQN) on a pathway scenario.
    Train(TrainArgs),
    /// Train at a new swarm size starting from another run's agent and mixer weights
    /// (fresh optimizer, replay and counters); the method's 4 → 8 → 16 → 32 curriculum step.
    Transfer(TransferArgs),
    /// Export the agent network of a training checkpoint to a runtime `.dsr` model file.
    Export(ExportArgs),
    /// Print what a `.dsr` model or a training checkpoint holds.
    Inspect(InspectArgs),
    /// Distill a `.dsr` teacher into a small student (KL, NLL or MSE; DAgger collection).
    Distill(crate::distill::cli::DistillArgs),
}

/// Runs one trainer subcommand.
pub fn run(cmd: TrainerCommand) -> anyhow::Result<()> {
    match cmd {
        TrainerCommand::Train(a) => train::run(&a),
        TrainerCommand::Transfer(a) => train::run_transfer(&a),
        TrainerCommand::Export(a) => export::run(&a),
        TrainerCommand::Inspect(a) => inspect::run(&a),
        TrainerCommand::Distill(a) => crate::distill::cli::run(&a),
    }
}
