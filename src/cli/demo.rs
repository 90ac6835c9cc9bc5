//! `dsrnet demo`: the main job on the shipped default, in about a minute.
//!
//! Loads the shipped student (`models/pathway-v1/student.dsr`) — or, when no trained model
//! ships yet, writes and loads a seeded random-weight student and says so — measures its
//! decision latency through the runtime, evaluates it with and without the runtime's
//! boundary guard against the `straight` and `orca` baselines at N = 2..32 on the evaluation
//! seeds, prints the table, and writes the CSV, the
//! metric plots and one rendered episode.
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use dsrnet_runtime::{Architecture, Model, Scratch};
use dsrnet_sim::render::Trajectory;
use dsrnet_sim::{run_episode, DiscreteController, Env, ScenarioConfig};

use dsrnet_sim::baselines::Baseline;

use super::progress::{Bar, EPISODES_TEMPLATE};
use crate::benchmark::{self, Benchmark};
use crate::policy::RuntimePolicy;

/// Where the shipped student lives, relative to the repository root.
pub const SHIPPED_STUDENT: &str = "models/pathway-v1/student.dsr";

/// Options of `dsrnet demo`.
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Model to fly (default: the shipped student; a seeded untrained one if none ships).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Episodes per swarm size (evaluation seeds 0..episodes); the benchmark uses 500.
    #[arg(long, default_value_t = 20)]
    pub episodes: u64,
    /// Swarm sizes, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "2,4,8,16,32")]
    pub uavs: Vec<usize>,
    /// Output directory for the table, plots and the rendered episode.
    #[arg(long, default_value = "reports/demo")]
    pub out: PathBuf,
    /// Seed of the random-weight model used when no trained model is available.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// Runs the demo.
pub fn run(args: &DemoArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let (model_path, trained) = pick_model(args)?;
    let policy = RuntimePolicy::load(&model_path)?;
    let arch = policy.model().architecture().clone();
    let file_bytes = std::fs::metadata(&model_path)?.len();
    println!(
        "model {}: d_model {}, {} heads, MLP {:?}, {} parameters, {} bytes on disk",
        model_path.display(),
        arch.d_model,
        arch.n_heads,
        arch.mlp_hidden.as_slice(),
        policy.model().param_count(),
        file_bytes
    );
    if !trained {
        println!(
            "NOTE: no trained model ships yet, so this model has seeded RANDOM, UNTRAINED weights:\n      \
             expect it to fly badly. The numbers below show the pipeline works, not a result."
        );
    }

    let ns = decision_latency_ns(policy.model())?;
    println!("decision latency (runtime Model::decide, 12 entities, this machine, 1 thread): median {ns:.0} ns");

    let label = model_path
        .file_stem()
        .map_or("model".to_string(), |s| s.to_string_lossy().into_owned());
    // The model with and without the runtime's boundary guard, as a UAV would fly it.
    let scenario = ScenarioConfig::pathway_v1();
    let controllers = benchmark::contenders(
        &[Baseline::Straight, Baseline::Orca],
        std::slice::from_ref(&model_path),
        Some(scenario.boundary_guard()),
    )?;
    let plan = Benchmark {
        scenario,
        uavs: args.uavs.clone(),
        episodes: args.episodes,
        first_seed: 0,
        out: args.out.clone(),
        render: false,
        crashes: false,
    };
    benchmark::run(&plan, &controllers, &Bar::new(true, EPISODES_TEMPLATE))?;

    let render_n = 8.min(*args.uavs.iter().max().unwrap_or(&8));
    let svg = render_episode(
        &model_path,
        render_n,
        &args.out.join(format!("{label}_n{render_n}_seed0")),
    )?;
    println!("wrote {svg} (one episode of {label}, {render_n} UAVs, seed 0)");
    println!("done: results are in {}", args.out.display());
    Ok(())
}

/// The model to fly and whether it is trained.
fn pick_model(args: &DemoArgs) -> anyhow::Result<(PathBuf, bool)> {
    if let Some(p) = &args.model {
        return Ok((p.clone(), true));
    }
    let shipped = Path::new(SHIPPED_STUDENT);
    if shipped.exists() {
        return Ok((shipped.to_path_buf(), true));
    }
    let bytes = dsrnet_runtime::random_model_bytes(&Architecture::student(), args.seed)
        .context("building the random-weight student")?;
    let path = args.out.join("untrained-student.dsr");
    write_atomically(&path, &bytes)?;
    println!("wrote {} (seed {})", path.display(), args.seed);
    Ok((path, false))
}

fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let tmp = path.with_extension("dsr.tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming to {}", path.display()))?;
    Ok(())
}

/// Median wall time of one decision on a crowded pathway-v1 observation (12 entities).
fn decision_latency_ns(model: &Model<'_>) -> anyhow::Result<f64> {
    let mut env = Env::new(ScenarioConfig::pathway_v1(), 32)?;
    // Step a few times with everyone flying straight, then take the most crowded UAV.
    env.reset(0);
    let mut straight = Baseline::Straight.controller();
    let mut cmds = vec![[0.0f32; 3]; env.n_uavs()];
    for _ in 0..40 {
        dsrnet_sim::Controller::commands(&mut straight, &env, &mut cmds);
        env.step_velocities(&cmds);
    }
    let i = (0..env.n_uavs())
        .filter(|&i| env.alive()[i])
        .max_by_key(|&i| env.observation(i).entities.len().min(12))
        .context("no UAV left flying to time")?;
    let ents: Vec<_> = env
        .observation(i)
        .entities
        .iter()
        .take(12)
        .copied()
        .collect();
    let obs = dsrnet_runtime::Observation {
        own: env.own_state(i),
        entities: &ents,
    };
    let mut scratch = Box::new(Scratch::new());
    const PER_BATCH: u32 = 2_000;
    let mut samples: Vec<f64> = (0..41)
        .map(|_| {
            let t = Instant::now();
            for _ in 0..PER_BATCH {
                std::hint::black_box(model.decide(std::hint::black_box(&obs), &mut scratch));
            }
            t.elapsed().as_nanos() as f64 / f64::from(PER_BATCH)
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    Ok(samples[samples.len() / 2])
}

fn render_episode(model_path: &Path, n: usize, stem: &Path) -> anyhow::Result<String> {
    let mut env = Env::new(ScenarioConfig::pathway_v1(), n)?;
    let mut ctl = DiscreteController::new(RuntimePolicy::load(model_path)?);
    let mut traj = Trajectory::new(&env);
    run_episode(&mut env, &mut ctl, 0, |e| traj.record(e));
    let svg = stem.with_extension("svg");
    traj.write_svg(&svg)
        .with_context(|| format!("drawing {}", svg.display()))?;
    traj.write_json(&stem.with_extension("json"))
        .with_context(|| format!("writing {}", stem.display()))?;
    Ok(svg.display().to_string())
}
