//! `dsrnet eval`: the benchmark table (metrics with Wilson 95 % intervals) per controller × N.
//!
//! ```text
//! cargo run --release -- eval --controller straight --controller orca --uavs 2,4,8,16,32 --episodes 500
//! ```
//! Writes `<out>/metrics.csv`, and with `--render` the first episode of every controller at
//! the largest N as `<out>/<controller>_n<N>_seed0.svg` (top and side views) and `.json`.

use std::path::PathBuf;

use anyhow::bail;
use dsrnet_sim::baselines::Baseline;
use dsrnet_sim::{Preset, ScenarioConfig};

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

/// The world to evaluate in. The robustness presets are pathway-v1 with one assumption
/// broken each (docs/WORLD.md, "Robustness presets"); every controller gets the same
/// corrupted observations on the same seeds.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScenarioArg {
    /// The frozen benchmark.
    PathwayV1,
    /// pathway-v1 without pillars and balls (a training curriculum stage, not the benchmark).
    PathwayV1NoObstacles,
    /// pathway-v1's worlds, with Gaussian noise (σ 0.25 m, 0.25 m/s) on every sensed UAV's
    /// and obstacle's relative position and velocity; breaks ORCA's exact-state assumption.
    PathwayV1Noise,
    /// pathway-v1's worlds, the sensed UAVs and obstacles 3 steps (0.3 s) old, own state
    /// current; breaks the assumption that neighbours are where they are seen.
    PathwayV1Latency,
    /// pathway-v1's worlds, a quarter of the UAVs (at least one) flying straight at their
    /// goal without yielding, left out of the metrics; breaks ORCA's reciprocity.
    PathwayV1Intruders,
    /// 18 balls at 1.0–2.0 m/s instead of 6 at 0.5–1.5 m/s (other worlds than
    /// pathway-v1's); beyond the traffic the policies were trained in.
    PathwayV1Dense,
}

impl ScenarioArg {
    /// The sim's preset of this name.
    pub fn preset(self) -> Preset {
        match self {
            ScenarioArg::PathwayV1 => Preset::PathwayV1,
            ScenarioArg::PathwayV1NoObstacles => Preset::PathwayV1NoObstacles,
            ScenarioArg::PathwayV1Noise => Preset::PathwayV1Noise,
            ScenarioArg::PathwayV1Latency => Preset::PathwayV1Latency,
            ScenarioArg::PathwayV1Intruders => Preset::PathwayV1Intruders,
            ScenarioArg::PathwayV1Dense => Preset::PathwayV1Dense,
        }
    }

    /// The world of this name.
    pub fn config(self) -> ScenarioConfig {
        self.preset().config()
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
    /// Episodes per swarm size (evaluation seeds 0..episodes).
    #[arg(long, default_value_t = 500)]
    pub episodes: u64,
    /// Output directory.
    #[arg(long, default_value = "reports/eval")]
    pub out: PathBuf,
    /// Also draw and export the first episode of each controller at the largest N.
    #[arg(long)]
    pub render: bool,
    /// Scenario: the frozen benchmark, or a robustness preset beside it.
    #[arg(long, value_enum, default_value_t = ScenarioArg::PathwayV1)]
    pub scenario: ScenarioArg,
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
    let controllers = benchmark::contenders(&baselines, &args.models)?;
    let plan = Benchmark {
        scenario: args.scenario.config(),
        uavs: args.uavs.clone(),
        episodes: args.episodes,
        out: args.out.clone(),
        render: args.render,
    };
    benchmark::run(&plan, &controllers, &Bar::new(true, EPISODES_TEMPLATE)).map(|_| ())
}

#[cfg(test)]
mod tests {
    use clap::ValueEnum;

    use super::*;

    /// The command line's names are the sim's preset names, so `--scenario X` writes `X`
    /// into the CSV's scenario column.
    #[test]
    fn every_scenario_arg_is_the_preset_of_its_name() {
        for arg in ScenarioArg::value_variants() {
            let name = arg.to_possible_value().unwrap().get_name().to_string();
            assert_eq!(arg.preset().name(), name);
            assert_eq!(Preset::from_name(&name), Some(arg.preset()));
        }
        assert_eq!(ScenarioArg::value_variants().len(), Preset::ALL.len());
    }
}
