//! The `dsrnet` command line: a thin `main` over the library crates.
use std::process::ExitCode;

use clap::Parser;

mod benchmark;
mod cli;
mod figures;
mod pipeline;
mod policy;

fn main() -> ExitCode {
    match cli::run(cli::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
