//! `dsrnet eval`: the benchmark table (metrics with Wilson 95 % intervals) per controller × N.
//!
//! ```text
//! cargo run --release -- eval --controller straight --controller orca --uavs 2,4,8,16,32 --episodes 500
//! ```
//! Writes `<out>/metrics.csv`, and with `--render` the first episode of every controller at
//! the largest N as `<out>/<controller>_n<N>_seed0.svg` (top and side views) and `.json`.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Context};
use dsrnet_sim::baselines::Baseline;
use dsrnet_sim::render::Trajectory;
use dsrnet_sim::{
    evaluate_seeds, run_episode, Controller, DiscreteController, Env, Metrics, ScenarioConfig,
};
use indicatif::{ProgressBar, ProgressStyle};

use crate::figures;
use crate::policy::RuntimePolicy;

/// Baseline controllers selectable on the command line.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerArg {
    /// Full speed straight at the goal.
    Straight,
    /// ORCA (dodgy_3d).
    Orca,
}

impl ControllerArg {
    fn baseline(self) -> Baseline {
        match self {
            ControllerArg::Straight => Baseline::Straight,
            ControllerArg::Orca => Baseline::Orca,
        }
    }
}

/// The world to evaluate in.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScenarioArg {
    /// The frozen benchmark.
    PathwayV1,
    /// pathway-v1 without pillars and balls (a training curriculum stage, not the benchmark).
    PathwayV1NoObstacles,
}

impl ScenarioArg {
    fn config(self) -> ScenarioConfig {
        match self {
            ScenarioArg::PathwayV1 => ScenarioConfig::pathway_v1(),
            ScenarioArg::PathwayV1NoObstacles => ScenarioConfig::pathway_v1().without_obstacles(),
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
    /// Episodes per swarm size (evaluation seeds 0..episodes).
    #[arg(long, default_value_t = 500)]
    pub episodes: u64,
    /// Output directory.
    #[arg(long, default_value = "reports/eval")]
    pub out: PathBuf,
    /// Also draw and export the first episode of each controller at the largest N.
    #[arg(long)]
    pub render: bool,
    /// Scenario.
    #[arg(long, value_enum, default_value_t = ScenarioArg::PathwayV1)]
    pub scenario: ScenarioArg,
}

/// A controller to evaluate: a report name and a factory (one fresh controller per N).
pub struct NamedController {
    /// Name in the table and the CSV.
    pub name: String,
    /// Builds a fresh controller.
    pub make: Box<dyn Fn() -> anyhow::Result<Box<dyn Controller>>>,
}

/// Everything `args` asks to evaluate; straight and orca when nothing is named.
pub fn controllers_for(args: &EvalArgs) -> anyhow::Result<Vec<NamedController>> {
    let mut picked = args.controllers.clone();
    if picked.is_empty() && args.models.is_empty() {
        picked = vec![ControllerArg::Straight, ControllerArg::Orca];
    }
    let mut out: Vec<NamedController> = Vec::new();
    for c in picked {
        let b = c.baseline();
        if out.iter().any(|n| n.name == b.name()) {
            continue;
        }
        out.push(NamedController {
            name: b.name().to_string(),
            make: Box::new(move || Ok(b.controller())),
        });
    }
    for path in &args.models {
        // Fail now, not after the baselines have run, on a missing or corrupt file.
        RuntimePolicy::load(path)?;
        let mut name = path
            .file_stem()
            .map_or("model".to_string(), |s| s.to_string_lossy().into_owned());
        while out.iter().any(|n| n.name == name) {
            name.push('\'');
        }
        let path = path.clone();
        out.push(NamedController {
            name,
            make: Box::new(move || {
                Ok(
                    Box::new(DiscreteController::new(RuntimePolicy::load(&path)?))
                        as Box<dyn Controller>,
                )
            }),
        });
    }
    Ok(out)
}

/// Runs `dsrnet eval`.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    let controllers = controllers_for(args)?;
    run_controllers(args, &controllers).map(|_| ())
}

/// Evaluates `controllers` at every N of `args`, prints the table, writes the CSV (and the
/// renders); returns `(name, metrics)` per controller × N.
pub fn run_controllers(
    args: &EvalArgs,
    controllers: &[NamedController],
) -> anyhow::Result<Vec<(String, Metrics)>> {
    if args.uavs.is_empty() {
        bail!("--uavs needs at least one swarm size");
    }
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let config = args.scenario.config();
    for &n in &args.uavs {
        Env::new(config.clone(), n).with_context(|| format!("swarm size {n}"))?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;

    let total = controllers.len() as u64 * args.uavs.len() as u64 * args.episodes;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{msg:>16} [{bar:40}] {pos}/{len} episodes, eta {eta}")
            .context("progress template")?
            .progress_chars("=> "),
    );
    let mut results = Vec::new();
    for nc in controllers {
        for &n in &args.uavs {
            bar.set_message(format!("{} N={n}", nc.name));
            let mut ctl = (nc.make)()?;
            let m = evaluate_seeds(&mut ctl, &config, n, 0..args.episodes, |_| bar.inc(1))?;
            results.push((nc.name.clone(), m));
        }
    }
    bar.finish_and_clear();

    println!("{}", table(config.name, &results));
    let csv_path = args.out.join("metrics.csv");
    let mut csv = format!("scenario,{}\n", Metrics::CSV_HEADER);
    for (name, m) in &results {
        let _ = writeln!(csv, "{},{}", config.name, m.csv_row(name));
    }
    std::fs::write(&csv_path, csv).with_context(|| format!("writing {}", csv_path.display()))?;
    println!("wrote {}", csv_path.display());
    if args.uavs.len() > 1 {
        for p in figures::write_figure_8(&results, &args.out)? {
            println!("wrote {p}");
        }
    }

    if args.render {
        let n = *args.uavs.iter().max().unwrap_or(&2);
        for nc in controllers {
            let mut env = Env::new(config.clone(), n)?;
            let mut ctl = (nc.make)()?;
            let mut traj = Trajectory::new(&env);
            run_episode(&mut env, &mut ctl, 0, |e| traj.record(e));
            let stem = args.out.join(format!("{}_n{n}_seed0", nc.name));
            let svg = stem.with_extension("svg");
            traj.write_svg(&svg)
                .with_context(|| format!("drawing {}", svg.display()))?;
            let json = stem.with_extension("json");
            traj.write_json(&json)
                .with_context(|| format!("writing {}", json.display()))?;
            println!("wrote {} and {}", svg.display(), json.display());
        }
    }
    Ok(results)
}

fn pct(p: &dsrnet_sim::Proportion) -> String {
    format!(
        "{:5.1} [{:5.1},{:5.1}]",
        100.0 * p.value,
        100.0 * p.low,
        100.0 * p.high
    )
}

/// The metrics as a fixed-width text table (percentages with Wilson 95 % intervals).
pub fn table(scenario: &str, results: &[(String, Metrics)]) -> String {
    let w = results
        .iter()
        .map(|(name, _)| name.len())
        .max()
        .unwrap_or(0)
        .max("controller".len());
    let mut s = format!(
        "{scenario}: % of UAVs (episode_success: % of episodes), Wilson 95% intervals\n\
         {:<w$} {:>3} {:>5}  {:<19}  {:<19}  {:<19}  {:<19}  {:<19}  {:<19}  {:>7}  {:>7}\n",
        "controller",
        "N",
        "eps",
        "uav_uav_safe",
        "uav_obstacle_safe",
        "success",
        "episode_success",
        "arrived",
        "timeout",
        "ttg_s",
        "minsep_m"
    );
    for (name, m) in results {
        let ttg = m
            .mean_time_to_goal_s
            .map_or("-".to_string(), |t| format!("{t:.2}"));
        let _ = writeln!(
            s,
            "{:<w$} {:>3} {:>5}  {}  {}  {}  {}  {}  {}  {:>7}  {:>7.3}",
            name,
            m.n_uavs,
            m.episodes,
            pct(&m.uav_uav_safe),
            pct(&m.uav_obstacle_safe),
            pct(&m.success),
            pct(&m.episode_success),
            pct(&m.arrived),
            pct(&m.timeout),
            ttg,
            m.mean_min_separation_m
        );
    }
    s
}
