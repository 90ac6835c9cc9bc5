//! The benchmark evaluation: a set of controllers (baselines and `.dsr` models flown through
//! the runtime) at every swarm size on the seeds `first_seed..first_seed + episodes` (the
//! benchmark's are `0..episodes`), the metrics table,
//! its CSV, the metric plots and optional rendered episodes. `dsrnet eval`, `dsrnet demo`
//! and the pipeline all run it through [`run`].

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{bail, Context};
use dsrnet_runtime::BoundaryGuard;
use dsrnet_sim::baselines::Baseline;
use dsrnet_sim::render::Trajectory;
use dsrnet_sim::{
    evaluate_seeds, evaluate_seeds_with_crashes, run_episode, Controller, CrashKind, CrashTally,
    DiscreteController, Env, Metrics, ScenarioConfig, EARLY_STEPS,
};
use dsrnet_trainer::progress::Progress;

use crate::figures;
use crate::policy::RuntimePolicy;

/// What to evaluate on and where the files go.
#[derive(Clone, Debug)]
pub struct Benchmark {
    /// The world.
    pub scenario: ScenarioConfig,
    /// Swarm sizes.
    pub uavs: Vec<usize>,
    /// Episodes per swarm size.
    pub episodes: u64,
    /// The first episode seed: episodes run on `first_seed..first_seed + episodes`. The
    /// benchmark's seeds start at 0; validation (choosing what ships) uses seeds from
    /// [`dsrnet_trainer::env::FIRST_VALIDATION_SEED`] so the benchmark stays unseen.
    pub first_seed: u64,
    /// Output directory (created).
    pub out: PathBuf,
    /// Also draw and export the first episode (seed `first_seed`) of each controller at the
    /// largest N.
    pub render: bool,
    /// Also count what every crashed UAV hit (floor, walls, pillars, balls) and write
    /// `crashes.csv`.
    pub crashes: bool,
}

/// A controller to evaluate: a report name and a factory (one fresh controller per N).
pub struct NamedController {
    /// Name in the table and the CSV.
    pub name: String,
    /// Builds a fresh controller.
    pub make: Box<dyn Fn() -> anyhow::Result<Box<dyn Controller>>>,
}

/// The `baselines` (each once), then every `.dsr` file in `models` (named by its file stem;
/// when two share one, the later by its folder and stem, then primed); each model is loaded now, so a bad file fails before anything
/// runs. With a `guard`, every model is followed by itself under that boundary guard, named
/// `<name>+guard`, so the table shows both on the same seeds.
pub fn contenders(
    baselines: &[Baseline],
    models: &[PathBuf],
    guard: Option<BoundaryGuard>,
) -> anyhow::Result<Vec<NamedController>> {
    let mut out: Vec<NamedController> = Vec::new();
    for &b in baselines {
        if out.iter().any(|n| n.name == b.name()) {
            continue;
        }
        out.push(NamedController {
            name: b.name().to_string(),
            make: Box::new(move || Ok(b.controller())),
        });
    }
    for path in models {
        let stem = path
            .file_stem()
            .map_or("model".to_string(), |s| s.to_string_lossy().into_owned());
        // Two files of one stem (`models/pathway-v1/student.dsr` beside an archived
        // `student.dsr`) are told apart by their folders, then by primes.
        let mut name = stem.clone();
        if out.iter().any(|n| n.name == name) {
            if let Some(dir) = path.parent().and_then(|d| d.file_name()) {
                name = format!("{}/{stem}", dir.to_string_lossy());
            }
        }
        while out.iter().any(|n| n.name == name) {
            name.push('\'');
        }
        out.push(model_contender(name.clone(), path)?);
        if let Some(g) = guard {
            out.push(guarded_contender(format!("{name}+guard"), path, g)?);
        }
    }
    Ok(out)
}

/// The `.dsr` file at `path` flown through the runtime and then `guard`, under `name`;
/// loaded and the guard checked now, so bad input fails before anything runs.
pub fn guarded_contender(
    name: String,
    path: &std::path::Path,
    guard: BoundaryGuard,
) -> anyhow::Result<NamedController> {
    RuntimePolicy::load(path)?.with_guard(guard)?;
    let path = path.to_path_buf();
    Ok(NamedController {
        name,
        make: Box::new(move || {
            Ok(Box::new(DiscreteController::new(
                RuntimePolicy::load(&path)?.with_guard(guard)?,
            )) as Box<dyn Controller>)
        }),
    })
}

/// The `.dsr` file at `path`, flown through the runtime, under `name`; loaded now, so a bad
/// file fails before anything runs.
pub fn model_contender(name: String, path: &std::path::Path) -> anyhow::Result<NamedController> {
    RuntimePolicy::load(path)?;
    let path = path.to_path_buf();
    Ok(NamedController {
        name,
        make: Box::new(move || {
            Ok(
                Box::new(DiscreteController::new(RuntimePolicy::load(&path)?))
                    as Box<dyn Controller>,
            )
        }),
    })
}

/// Evaluates `controllers` at every N of `b`, prints the table, writes the CSV, the plots
/// (and the renders); returns `(name, metrics)` per controller × N. `progress` hears one
/// stage, `benchmark`, in episodes.
pub fn run(
    b: &Benchmark,
    controllers: &[NamedController],
    progress: &dyn Progress,
) -> anyhow::Result<Vec<(String, Metrics)>> {
    run_with_crashes(b, controllers, progress).map(|(results, _)| results)
}

/// [`run`], also returning the crash tallies (one per controller × N when `b.crashes`, none
/// otherwise).
pub fn run_with_crashes(
    b: &Benchmark,
    controllers: &[NamedController],
    progress: &dyn Progress,
) -> anyhow::Result<CrashResults> {
    if b.uavs.is_empty() {
        bail!("the benchmark needs at least one swarm size");
    }
    if b.episodes == 0 {
        bail!("the benchmark needs at least one episode per swarm size");
    }
    let Some(end_seed) = b.first_seed.checked_add(b.episodes) else {
        bail!(
            "seeds {} + {} episodes overflow a 64-bit seed",
            b.first_seed,
            b.episodes
        );
    };
    let config = &b.scenario;
    for &n in &b.uavs {
        Env::new(config.clone(), n).with_context(|| format!("swarm size {n}"))?;
    }
    std::fs::create_dir_all(&b.out).with_context(|| format!("creating {}", b.out.display()))?;

    progress.stage(
        "benchmark",
        controllers.len() as u64 * b.uavs.len() as u64 * b.episodes,
    );
    let mut results = Vec::new();
    let mut tallies = Vec::new();
    for nc in controllers {
        for &n in &b.uavs {
            progress.status(&format!("{} N={n}", nc.name));
            let mut ctl = (nc.make)()?;
            let seeds = b.first_seed..end_seed;
            let m = if b.crashes {
                let (m, t) = evaluate_seeds_with_crashes(&mut ctl, config, n, seeds, || {
                    progress.advance(1)
                })?;
                tallies.push((nc.name.clone(), t));
                m
            } else {
                evaluate_seeds(&mut ctl, config, n, seeds, |_| progress.advance(1))?
            };
            results.push((nc.name.clone(), m));
        }
    }
    progress.finish();
    if b.crashes {
        println!("{}", crash_table(&tallies));
        write_csv(
            &b.out.join("crashes.csv"),
            CrashTally::CSV_HEADER,
            config.name,
            tallies.iter().map(|(name, t)| t.csv_row(name)),
        )?;
    }

    println!("seeds {}..{end_seed} at every swarm size", b.first_seed);
    println!("{}", table(config.name, &results));
    write_csv(
        &b.out.join("metrics.csv"),
        Metrics::CSV_HEADER,
        config.name,
        results.iter().map(|(name, m)| m.csv_row(name)),
    )?;
    if b.uavs.len() > 1 {
        for p in figures::write_metric_plots(&results, &b.out)? {
            println!("wrote {p}");
        }
    }

    if b.render {
        let n = *b.uavs.iter().max().unwrap_or(&2);
        for nc in controllers {
            let mut env = Env::new(config.clone(), n)?;
            let mut ctl = (nc.make)()?;
            let mut traj = Trajectory::new(&env);
            run_episode(&mut env, &mut ctl, b.first_seed, |e| traj.record(e));
            let stem = b.out.join(format!("{}_n{n}_seed{}", nc.name, b.first_seed));
            let svg = stem.with_extension("svg");
            traj.write_svg(&svg)
                .with_context(|| format!("drawing {}", svg.display()))?;
            let json = stem.with_extension("json");
            traj.write_json(&json)
                .with_context(|| format!("writing {}", json.display()))?;
            println!("wrote {} and {}", svg.display(), json.display());
        }
    }
    Ok((results, tallies))
}

/// Writes a CSV whose first column is the scenario, then says so.
fn write_csv(
    path: &std::path::Path,
    header: &str,
    scenario: &str,
    rows: impl Iterator<Item = String>,
) -> anyhow::Result<()> {
    let mut csv = format!("scenario,{header}\n");
    for row in rows {
        let _ = writeln!(csv, "{scenario},{row}");
    }
    std::fs::write(path, csv).with_context(|| format!("writing {}", path.display()))?;
    println!("wrote {}", path.display());
    Ok(())
}

/// The metrics and the crash tallies of a benchmark, per controller × N.
pub type CrashResults = (Vec<(String, Metrics)>, Vec<(String, CrashTally)>);

/// Width of a table's controller column: its longest name, at least the header's.
fn name_width<T>(rows: &[(String, T)]) -> usize {
    rows.iter()
        .map(|(name, _)| name.len())
        .max()
        .unwrap_or(0)
        .max("controller".len())
}

/// What crashed UAVs hit, per controller × N: % of all UAVs under test per kind.
pub fn crash_table(tallies: &[(String, CrashTally)]) -> String {
    let w = name_width(tallies);
    let mut s = format!(
        "crashes: % of UAVs, by what they hit (obstacle_early: world crashes in the first {} \
         steps)\n{:<w$} {:>4} {:>5} {:>7}",
        EARLY_STEPS, "controller", "N", "eps", "uav"
    );
    for k in CrashKind::ALL {
        let _ = write!(s, " {:>9}", k.name());
    }
    let _ = writeln!(s, " {:>14}", "obstacle_early");
    for (name, t) in tallies {
        let pct = |k: u64| 100.0 * k as f64 / t.uavs.max(1) as f64;
        let _ = write!(
            s,
            "{:<w$} {:>4} {:>5} {:>7.2}",
            name,
            t.n_uavs,
            t.episodes,
            pct(t.uav_collisions)
        );
        for k in t.by_kind {
            let _ = write!(s, " {:>9.2}", pct(k));
        }
        let _ = writeln!(s, " {:>14.2}", pct(t.early));
    }
    s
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
    let w = name_width(results);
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
