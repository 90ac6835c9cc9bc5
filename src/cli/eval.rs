//! `dsrnet eval`: the benchmark table (metrics with Wilson 95 % intervals) per controller × N.
//!
//! ```text
//! cargo run --release -- eval --controller straight --controller orca --uavs 2,4,8,16,32 --episodes 500
//! ```
//! Writes `<out>/metrics.csv` (with `--crashes` also `<out>/crashes.csv`), and with `--render` the first episode of every controller at
//! the largest N as `<out>/<controller>_n<N>_seed<first-seed>.svg` (top and side views) and `.json`.

use std::path::PathBuf;

use anyhow::bail;
use dsrnet_sim::baselines::Baseline;
use dsrnet_sim::Preset;

use super::progress::{Bar, EPISODES_TEMPLATE};
use crate::benchmark::{self, Benchmark};

/// Baseline controllers selectable on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerArg {
    /// Full speed straight at the goal.
    Straight,
    /// ORCA (dodgy_3d).
    Orca,
}

impl ControllerArg {
    /// The sim's baseline of this name.
    pub fn baseline(self) -> Baseline {
        match self {
            ControllerArg::Straight => Baseline::Straight,
            ControllerArg::Orca => Baseline::Orca,
        }
    }
}

/// Arguments of `dsrnet eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// Baseline controller to evaluate (repeatable).
    #[arg(long = "controller", value_enum)]
    pub controllers: Vec<ControllerArg>,
    /// Learned policy to evaluate: a `.dsr` file, decided through the runtime's
    /// `Model::decide` exactly as on a UAV (repeatable).
    #[arg(long = "model")]
    pub models: Vec<PathBuf>,
    /// Swarm sizes, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16,32")]
    pub uavs: Vec<usize>,
    /// Episodes per swarm size (seeds first-seed..first-seed + episodes).
    #[arg(long, default_value_t = 500)]
    pub episodes: u64,
    /// First episode seed. The benchmark's seeds start at 0 (the default); to choose between
    /// candidate policies without looking at the benchmark, evaluate them on validation
    /// seeds, which start at 900000 (the trainer's validation evaluations use the same).
    #[arg(long, default_value_t = 0)]
    pub first_seed: u64,
    /// Output directory.
    #[arg(long, default_value = "reports/eval")]
    pub out: PathBuf,
    /// Also draw and export the first episode of each controller at the largest N.
    #[arg(long)]
    pub render: bool,
    /// Also count what every crashed UAV hit (floor, ceiling, side and end walls, pillars,
    /// balls, and how many of those crashes came in the first 2.5 s): a table, and
    /// `crashes.csv` beside `metrics.csv`.
    #[arg(long)]
    pub crashes: bool,
    /// Scenario: the frozen benchmark, or a robustness preset beside it (pathway-v1 with
    /// one assumption broken; docs/WORLD.md, "Robustness presets"). Every controller gets the
    /// same corrupted observations on the same seeds.
    #[arg(long, value_enum, default_value_t = Preset::PathwayV1)]
    pub scenario: Preset,
    /// Also fly every model under the runtime's boundary guard (`BoundaryGuard`,
    /// docs/RUNTIME.md): after each decision, an action from which the UAV could no longer
    /// brake before a wall, the floor or the ceiling is replaced by the best one that can.
    /// Each model then appears twice in the table, the guarded one as `<name>+guard`.
    #[arg(long)]
    pub guard: bool,
}

/// Runs `dsrnet eval`: the named baselines and models, straight and orca when nothing is
/// named.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    if args.uavs.is_empty() {
        bail!("--uavs needs at least one swarm size");
    }
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let mut baselines: Vec<Baseline> = args.controllers.iter().map(|c| c.baseline()).collect();
    if baselines.is_empty() && args.models.is_empty() {
        baselines = vec![Baseline::Straight, Baseline::Orca];
    }
    let scenario = args.scenario.config();
    if args.guard && args.models.is_empty() {
        bail!("--guard guards learned policies: name at least one --model");
    }
    let guard = args.guard.then(|| scenario.boundary_guard());
    let controllers = benchmark::contenders(&baselines, &args.models, guard)?;
    let plan = Benchmark {
        scenario,
        uavs: args.uavs.clone(),
        episodes: args.episodes,
        first_seed: args.first_seed,
        out: args.out.clone(),
        render: args.render,
        crashes: args.crashes,
    };
    benchmark::run(&plan, &controllers, &Bar::new(true, EPISODES_TEMPLATE)).map(|_| ())
}

#[cfg(test)]
mod tests {
    use clap::ValueEnum;

    use super::*;

    /// The command line's scenario names are the sim's preset names, so `--scenario X`
    /// writes `X` into the CSV's scenario column.
    #[test]
    fn every_scenario_value_is_the_preset_of_its_name() {
        for p in Preset::value_variants() {
            let name = p.to_possible_value().unwrap().get_name().to_string();
            assert_eq!(p.name(), name);
            assert_eq!(Preset::from_name(&name), Some(*p));
        }
        assert_eq!(Preset::value_variants(), Preset::ALL);
    }
}
