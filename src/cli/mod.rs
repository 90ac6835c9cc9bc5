//! Command-line definition and dispatch.
use clap::{Parser, Subcommand};

mod demo;
pub mod eval;
mod export_onnx;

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
    /// Export a `.dsr` model as an ONNX graph (features + mask in, Q-values out).
    ExportOnnx(export_onnx::ExportOnnxArgs),
    /// Training, export and inspection (`train`, `export`, `inspect`).
    #[command(flatten)]
    Trainer(dsrnet_trainer::cli::TrainerCommand),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Demo(args) => demo::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Pipeline(args) => crate::pipeline::run(&args),
        Command::ExportOnnx(args) => export_onnx::run(&args),
        Command::Trainer(cmd) => dsrnet_trainer::cli::run(cmd),
    }
}
