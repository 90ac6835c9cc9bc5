//! Command-line definition and dispatch: every flag of `dsrnet` is parsed here and every
//! progress bar drawn here ([`progress`]); the commands call plain functions of the library
//! crates and of [`crate::benchmark`].
use clap::{Parser, Subcommand};

mod demo;
mod distill;
pub mod eval;
mod export;
mod export_onnx;
mod inspect;
pub mod progress;
mod train;

/// dsrnet: train collision-avoidance policies for UAV swarms, transfer them to larger swarms,
/// distill them into tiny students and fly them with an allocation-free runtime.
#[derive(Parser, Debug)]
#[command(name = "dsrnet", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run the main job on the shipped default and say where the results are.
    Demo(demo::DemoArgs),
    /// Evaluate controllers on pathway-v1: the benchmark metrics table per swarm size.
    Eval(eval::EvalArgs),
    /// The method end to end from one config: teacher, transfer study, distillation,
    /// benchmark evaluation, and a report folder.
    Pipeline(crate::pipeline::PipelineArgs),
    /// Train a DSRNet policy (QMIX or independent Double DQN) on a pathway scenario.
    Train(train::TrainArgs),
    /// Train at a new swarm size starting from another run's agent and mixer weights
    /// (fresh optimizer, replay and counters); the method's 4 → 8 → 16 → 32 curriculum step.
    Transfer(train::TransferArgs),
    /// Export the agent network of a training checkpoint to a runtime `.dsr` model file.
    Export(export::ExportArgs),
    /// Print what a `.dsr` model or a training checkpoint holds.
    Inspect(inspect::InspectArgs),
    /// Distill a `.dsr` teacher into a small student (KL, NLL or MSE; DAgger collection).
    Distill(distill::DistillArgs),
    /// Export a `.dsr` model as an ONNX graph (features + mask in, Q-values out).
    ExportOnnx(export_onnx::ExportOnnxArgs),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Demo(args) => demo::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Pipeline(args) => crate::pipeline::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Transfer(args) => train::run_transfer(&args),
        Command::Export(args) => export::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Distill(args) => distill::run(&args),
        Command::ExportOnnx(args) => export_onnx::run(&args),
    }
}
