//! `dsrnet pipeline`: the method end to end from one config. Train the teacher, run the
//! transfer study (curriculum teacher → 8 → 16 → 32 against from-scratch runs, over seeds),
//! distill the teacher into the student, evaluate teacher, student and baselines through the
//! runtime, and write a report folder:
//!
//! ```text
//! <out>/pipeline.toml        the config that ran
//! <out>/runs/…               every training run (eval.csv, train.csv, best.dsr, …)
//! <out>/pick/…               (with `[pick_teacher]`) the validation table and decision of
//!                            which fine-tuned transfer run ships as the teacher
//! <out>/distill/…            the distillation run and its report
//! <out>/models/{teacher,student}.dsr
//! <out>/curves_n<N>.svg      transfer vs scratch learning curves per swarm size
//! <out>/eval/…               benchmark table (CSV) and metric plots
//! <out>/report.md            everything above in one page
//! <out>/task_times.json      wall time of every step when it ran
//! <out>/steps/<id>.json      (planned runs only) a step's wall time, written by `--step`
//! ```
//!
//! Restartable: finished runs are skipped and interrupted ones resumed (see [`runs`]).
//!
//! The work is a graph of steps ([`dag`]) that runs here on `jobs` threads, or elsewhere:
//! `--plan <dir>` writes it as `plan.json` and `slurm.sh` ([`planfile`]), another engine
//! runs each step as `dsrnet pipeline --step <id>` ([`step`]) on machines sharing the report
//! folder, and `--report-only` evaluates and writes the same report as the local run.

mod card;
mod config;
pub mod curves;
mod dag;
mod pick;
mod planfile;
mod report;
mod runs;
mod step;
mod summary;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context;
use dsrnet_trainer::config::TrainConfig;
use dsrnet_trainer::env::FIRST_VALIDATION_SEED;
use dsrnet_trainer::schedule::SchedulePlan;

pub use config::{ChainRule, PipelineConfig, TransferStudy, QUICK_TOML};
use runs::{run_all, RunSpec, Task};

use dsrnet_sim::baselines::Baseline;
use dsrnet_sim::ScenarioConfig;

use crate::benchmark::{self, Benchmark};
use crate::cli::progress::{Bar, EPISODES_TEMPLATE};

/// `n` with a comma between groups of three digits (900000 → "900,000"), as the cards write
/// seeds.
fn with_thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::with_capacity(digits.len() + digits.len() / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// How the final fit entered the shipped student, for the card ("" without one).
fn final_fit_sentence(d: &dsrnet_trainer::distill::DistillConfig) -> String {
    match &d.final_fit {
        Some(f) => format!(
            "Then {} on the final dataset; of the fits and the DAgger student, the one with \
             the highest worst success ratio to the teacher on {} validation worlds per N \
             (seeds from {}) is this file (which one: `distill/report.md`). ",
            f.describe(),
            f.selection_episodes,
            with_thousands(FIRST_VALIDATION_SEED)
        ),
        None => String::new(),
    }
}

/// Arguments of `dsrnet pipeline`.
#[derive(clap::Args, Debug)]
pub struct PipelineArgs {
    /// Pipeline config (budgets, seeds, the teacher's and the distillation's configs).
    #[arg(
        long,
        default_value = "configs/pipeline.toml",
        conflicts_with = "quick"
    )]
    pub config: PathBuf,
    /// Use the built-in tiny budgets instead (configs/pipeline-quick.toml): minutes on a
    /// laptop, checks that every stage runs, not that the policy is good.
    #[arg(long)]
    pub quick: bool,
    /// Report folder; run again with the same folder to continue an interrupted pipeline.
    #[arg(long, default_value = "reports/pipeline")]
    pub out: PathBuf,
    /// Training runs at once (overrides the config's `jobs`).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Write the pipeline as a graph of steps into this folder and run nothing: `plan.json`
    /// (each step one `dsrnet pipeline --step` command with its dependencies, cores, inputs
    /// and outputs; `tools/ray_pipeline.py` runs it on Ray) and `slurm.sh` (Slurm array
    /// jobs). The steps write into --out, made absolute.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["step", "report_only"])]
    pub plan: Option<PathBuf>,
    /// Run one step of the plan by its id (`teacher_n4`, `transfer_n8_seed0`,
    /// `scratch_n8_seed0`, `distill`): skipped when finished, resumed from its checkpoint
    /// when interrupted. Its dependencies must have finished.
    #[arg(long, value_name = "ID", conflicts_with = "report_only")]
    pub step: Option<String>,
    /// Train nothing: check that every step has finished, then run the benchmark
    /// evaluation and write the model cards and report.md exactly as the local pipeline.
    #[arg(long)]
    pub report_only: bool,
}

/// The run directories of one pipeline, by role.
pub struct Plan {
    /// The teacher's run.
    pub teacher: RunSpec,
    /// Per transfer size: (size, the size it transfers from, transfer runs, scratch runs),
    /// one run per seed.
    pub study: Vec<(usize, usize, Vec<RunSpec>, Vec<RunSpec>)>,
}

/// The training runs `cfg` asks for, laid out under `out/runs`; fails when the transfer
/// study's `both_arms` / `transfer_arm` keys do not make valid run configs.
pub fn plan(cfg: &PipelineConfig, out: &Path) -> anyhow::Result<Plan> {
    let runs = out.join("runs");
    // Pipeline checkpoints leave the replay out: they stay small (tens of MB instead of
    // GBs at 32 UAVs), and an interrupted run resumes with a refilled replay.
    let base = TrainConfig {
        checkpoint_replay: false,
        ..cfg.teacher.clone()
    };
    let teacher = RunSpec {
        name: format!("teacher n{}", base.n_uavs),
        dir: runs.join(format!("teacher_n{}", base.n_uavs)),
        from: None,
        cfg: base.clone(),
    };
    let t = &cfg.transfer;
    let mut study = Vec::new();
    let mut prev_n = base.n_uavs;
    for (k, &n) in t.sizes.iter().enumerate() {
        let stage = |seed: u64, kind: &str, epsilon_start: f32, freeze: u64| {
            let cfg = TrainConfig {
                exp_name: format!("{kind}{n}"),
                n_uavs: n,
                // A study arm trains at its one size, even after a teacher trained across
                // several (`both_arms` may set a set of sizes again).
                n_uavs_choices: None,
                n_uavs_weights: None,
                total_env_steps: t.steps[k],
                seed,
                eval_every_steps: t.eval_every_steps[k],
                eval_episodes: t.eval_episodes.unwrap_or(base.eval_episodes),
                checkpoint_every_steps: t.checkpoint_every_steps.unwrap_or(t.steps[k]),
                checkpoint_replay: t.checkpoint_replay.unwrap_or(false),
                // Both arms explore over the same share of their budget.
                epsilon_anneal_steps: base.epsilon_anneal_steps.min(t.steps[k] / 4),
                epsilon_start,
                lr_warmup_updates: t.lr_warmup_updates.unwrap_or(base.lr_warmup_updates),
                freeze_agent_updates: freeze,
                ..base.clone()
            };
            // The study's own keys win over what the pipeline derives, both arms alike.
            TransferStudy::overridden(&cfg, t.both_arms.as_ref(), "both_arms")
        };
        let chain = t.chain.unwrap_or_default();
        // The file of a transfer run the next size starts from.
        let chain_file = match chain {
            ChainRule::Best | ChainRule::BestAfterWarmup => {
                dsrnet_trainer::best::BEST_CHECKPOINT_FILE
            }
            ChainRule::Final => dsrnet_trainer::train::CHECKPOINT_FILE,
        };
        let transfer_epsilon = t.transfer_epsilon_start.unwrap_or(base.epsilon_start);
        let transfer_freeze = t.transfer_freeze_agent_updates.unwrap_or(0);
        let mut transfer = Vec::new();
        let mut scratch = Vec::new();
        for s in 0..t.seeds_per_size[k] as u64 {
            // Seed s continues seed s's chain; the first step starts from the one teacher,
            // at its best validation snapshot (not its last state: a greedy DQN policy swings
            // between evaluations, and the last state can be far worse).
            let from = if k == 0 {
                teacher.dir.join(dsrnet_trainer::best::BEST_CHECKPOINT_FILE)
            } else {
                runs.join(format!("transfer_n{prev_n}_seed{s}"))
                    .join(chain_file)
            };
            let mut transfer_cfg = TransferStudy::overridden(
                &stage(s, "transfer", transfer_epsilon, transfer_freeze)?,
                t.transfer_arm.as_ref(),
                "transfer_arm",
            )?;
            if chain == ChainRule::BestAfterWarmup {
                transfer_cfg.best_from_updates =
                    transfer_cfg.lr_warmup_updates + transfer_cfg.freeze_agent_updates;
            }
            transfer.push(RunSpec {
                name: format!("transfer {prev_n}->{n} seed{s}"),
                dir: runs.join(format!("transfer_n{n}_seed{s}")),
                from: Some(from),
                cfg: transfer_cfg,
            });
            if t.scratch {
                scratch.push(RunSpec {
                    name: format!("scratch n{n} seed{s}"),
                    dir: runs.join(format!("scratch_n{n}_seed{s}")),
                    from: None,
                    cfg: TransferStudy::overridden(
                        &stage(s, "scratch", base.epsilon_start, base.freeze_agent_updates)?,
                        t.scratch_arm.as_ref(),
                        "scratch_arm",
                    )?,
                });
            }
        }
        study.push((n, prev_n, transfer, scratch));
        prev_n = n;
    }
    Ok(Plan { teacher, study })
}

/// Prints, for every run of `plan`, what in its schedules cannot work as configured (ε
/// done before learning, a target never copied, …) with the numbers.
fn warn_schedules(plan: &Plan) {
    let runs = std::iter::once(&plan.teacher).chain(
        plan.study
            .iter()
            .flat_map(|(_, _, tr, sc)| tr.iter().chain(sc)),
    );
    for spec in runs {
        for w in SchedulePlan::of(&spec.cfg).warnings() {
            eprintln!("pipeline: warning: {}: {w}", spec.name);
        }
    }
}

/// Runs `dsrnet pipeline`: the whole pipeline here, or (`--plan`) writes its step graph,
/// or (`--step`) runs one step of it, or (`--report-only`) writes the report of finished
/// steps.
pub fn run(args: &PipelineArgs) -> anyhow::Result<()> {
    let mut cfg = if args.quick {
        PipelineConfig::from_toml_str(QUICK_TOML)?
    } else {
        PipelineConfig::from_toml_file(&args.config)?
    };
    if let Some(j) = args.jobs {
        cfg.jobs = j;
    }
    cfg.validate()?;
    if let Some(dir) = &args.plan {
        return write_plan(&cfg, args, dir);
    }
    let out = &args.out;
    let plan = plan(&cfg, out)?;
    if args.step.is_none() {
        warn_schedules(&plan);
    }
    let steps = dag::steps(&plan, cfg.pick_teacher.is_some());
    if let Some(id) = &args.step {
        return step::run_one(&cfg, out, &steps, id);
    }
    std::fs::create_dir_all(out.join("models"))
        .with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("pipeline.toml"), cfg.to_toml_string()?)?;
    let t0 = Instant::now();
    let teacher_model = dag::teacher_model(out);
    let student_model = dag::student_model(out);
    let now = if args.report_only {
        step::recorded_times(out, &steps)?
    } else {
        run_locally(&cfg, out, &steps)?
    };
    // Wall times survive restarts: a task reused now keeps the time it took when it ran.
    let task_times = remember_times(out, now)?;

    // The benchmark evaluation, every learned policy through the runtime.
    let controllers = benchmark::contenders(
        &[Baseline::Orca, Baseline::Straight],
        &[teacher_model.clone(), student_model.clone()],
        None,
    )?;
    let bench = Benchmark {
        scenario: ScenarioConfig::pathway_v1(),
        uavs: cfg.eval.uavs.clone(),
        episodes: cfg.eval.episodes,
        first_seed: 0,
        out: out.join("eval"),
        render: true,
        crashes: true,
    };
    let (results, crashes) =
        benchmark::run_with_crashes(&bench, &controllers, &Bar::new(true, EPISODES_TEMPLATE))?;

    // Every run is read once, for the cards and the report alike.
    let summary = summary::Summary::build(&cfg, &plan, out, &results)?;
    write_cards(&cfg, &plan, &summary, out, &task_times, &results)?;
    let report = report::write(&report::Input {
        cfg: &cfg,
        out,
        summary: &summary,
        task_times,
        results: &results,
        crashes: &crashes,
        wall_s: t0.elapsed().as_secs_f64(),
        quick: args.quick,
    })?;
    println!("wrote {}", report.display());
    Ok(())
}

/// Runs every step on `cfg.jobs` threads: (step name, wall time or `None` when reused).
fn run_locally(
    cfg: &PipelineConfig,
    out: &Path,
    steps: &[dag::Step<'_>],
) -> anyhow::Result<Vec<(String, Option<f64>)>> {
    let tasks: Vec<Task<'_>> = steps
        .iter()
        .map(|s| Task {
            name: s.name.clone(),
            deps: s.deps.clone(),
            run: Box::new(move || step::execute(cfg, out, s)),
        })
        .collect();
    eprintln!(
        "pipeline: {} tasks on {} threads, report in {}",
        tasks.len(),
        cfg.jobs,
        out.display()
    );
    let times = run_all(&tasks, cfg.jobs)?;
    Ok(steps.iter().map(|s| s.name.clone()).zip(times).collect())
}

/// `--plan <dir>`: the config next to the runs (the steps read it) and the step graph.
fn write_plan(cfg: &PipelineConfig, args: &PipelineArgs, dir: &Path) -> anyhow::Result<()> {
    // Every machine runs its steps from its own working directory: absolute paths only.
    let out = std::path::absolute(&args.out)
        .with_context(|| format!("resolving {}", args.out.display()))?;
    std::fs::create_dir_all(out.join("models"))
        .with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join("pipeline.toml"), cfg.to_toml_string()?)?;
    let plan = plan(cfg, &out)?;
    warn_schedules(&plan);
    let steps = dag::steps(&plan, cfg.pick_teacher.is_some());
    let inv = planfile::Invocation {
        cfg,
        quick: args.quick,
        out: &out,
    };
    for path in planfile::write(&inv, &steps, dir)? {
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// Merges this invocation's task times into `out/task_times.json` (a reused task keeps its
/// recorded time) and returns them in task order.
fn remember_times(
    out: &Path,
    now: Vec<(String, Option<f64>)>,
) -> anyhow::Result<Vec<(String, Option<f64>)>> {
    let path = out.join("task_times.json");
    let mut known: std::collections::BTreeMap<String, f64> = match std::fs::read(&path) {
        Ok(b) => serde_json::from_slice(&b)
            .with_context(|| format!("{} is not a task-time record", path.display()))?,
        Err(_) => Default::default(),
    };
    for (name, t) in &now {
        if let Some(t) = t {
            known.insert(name.clone(), *t);
        }
    }
    std::fs::write(&path, serde_json::to_vec_pretty(&known)?)
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(now
        .into_iter()
        .map(|(name, t)| {
            let t = t.or_else(|| known.get(&name).copied());
            (name, t)
        })
        .collect())
}

/// How a picked teacher was made: the teacher run, the curriculum that fine-tuned it and the
/// validation pick.
fn picked_teacher_provenance(
    cfg: &PipelineConfig,
    summary: &summary::Summary,
    p: &pick::PickRecord,
) -> String {
    let r = &cfg.teacher;
    let run = format!(
        "{:?} with the N-invariant mixer, {} UAVs, seed {}, {} env steps, agent d_model {} / \
         {} heads / MLP {:?}{}",
        r.learner,
        r.n_uavs,
        r.seed,
        with_thousands(r.total_env_steps),
        r.agent.d_model,
        r.agent.n_heads,
        r.agent.mlp_hidden,
        summary
            .teacher
            .best
            .as_ref()
            .map_or(String::new(), |b| format!(
                " (best validation success {:.3} at {} env steps)",
                b.success, b.env_steps
            )),
    );
    let t = &cfg.transfer;
    let mut sizes = format!("{}", cfg.teacher.n_uavs);
    for (n, steps) in t.sizes.iter().zip(&t.steps) {
        sizes += &format!(" → {n} ({} env steps)", with_thousands(*steps));
    }
    let mut keys = String::new();
    if let Some(k) = &summary.both_arms {
        keys += &format!(" Every fine-tuning run sets {k}.");
    }
    if let Some(k) = &summary.transfer_arm {
        keys += &format!(" The transfer runs set {k}.");
    }
    let c = p.pick();
    let per_size = c
        .success
        .iter()
        .map(|(n, v, lo, hi)| format!("{v:.3} [{lo:.3}, {hi:.3}] at N = {n}"))
        .collect::<Vec<_>>()
        .join(", ");
    let last = t.sizes.last().copied().unwrap_or(cfg.teacher.n_uavs);
    format!(
        "`cargo run --release -- pipeline --config configs/pipeline.toml`: the pipeline's \
         teacher run ({run}), fine-tuned by its transfer curriculum {sizes}, each size starting from {} of the size before, with \
         ε from {}{}.{keys} This file is the {} of \
         `{}`, picked by the config's fixed rule among the {} candidates at N = {last} (each \
         run's best validation snapshot and final state): the highest mean success on {} \
         validation episodes per size at N = {:?} (seeds {}..{}, never the benchmark's), \
         {:.3}: {per_size}. Every candidate's figures: the pipeline report's \"Shipped \
         teacher\" section and `pick/metrics.csv`.",
        report::chain_source(summary.chain),
        t.transfer_epsilon_start
            .unwrap_or(cfg.teacher.epsilon_start),
        match t.lr_warmup_updates.unwrap_or(cfg.teacher.lr_warmup_updates) {
            0 => String::new(),
            w => format!(" and a {w}-update learning-rate warm-up"),
        },
        c.snapshot.describe(),
        c.run,
        p.candidates.len(),
        p.episodes,
        p.uavs,
        with_thousands(p.first_seed),
        with_thousands(p.first_seed + p.episodes - 1),
        c.mean_success,
    )
}

/// The teacher's and the student's MODEL_CARD files next to them in `out/models`.
fn write_cards(
    cfg: &PipelineConfig,
    plan: &Plan,
    summary: &summary::Summary,
    out: &Path,
    task_times: &[(String, Option<f64>)],
    results: &[(String, dsrnet_sim::Metrics)],
) -> anyhow::Result<()> {
    let time_of = |name: &str| {
        task_times
            .iter()
            .find(|(n, _)| n == name)
            .and_then(|(_, t)| *t)
            .map_or("not recorded".into(), |t| {
                format!("{:.0} s ({:.1} min)", t, t / 60.0)
            })
    };
    let machine = card::machine();
    let t = &plan.teacher.cfg;
    let best = summary.teacher.best.as_ref();
    let teacher_prov = format!(
        "`cargo run --release -- pipeline --config configs/pipeline.toml` (its `[teacher]` \
         table is `configs/teacher-4.toml`): {:?} with the N-invariant mixer, {} UAVs, seed \
         {}, {} env steps, agent d_model {} / {} heads / MLP {:?}. This file is the \
         best greedy validation snapshot (validation seeds {}..{}, never the benchmark's \
         0..N){}. Wall time {} on {machine}, sharing the machine with the pipeline's other \
         runs ({} jobs, each trainer on up to 2 threads).",
        t.learner,
        t.n_uavs,
        t.seed,
        t.total_env_steps,
        t.agent.d_model,
        t.agent.n_heads,
        t.agent.mlp_hidden,
        with_thousands(FIRST_VALIDATION_SEED),
        FIRST_VALIDATION_SEED + u64::from(t.eval_episodes.max(1)) - 1,
        best.map_or(String::new(), |b| format!(
            ": validation success {:.3} [{:.3}, {:.3}] at {} env steps ({} updates)",
            b.success, b.success_lo, b.success_hi, b.env_steps, b.updates
        )),
        time_of(&plan.teacher.name),
        cfg.jobs
    );
    let (teacher_role, teacher_prov) = match &summary.pick {
        None => (
            "The QMIX teacher: the large policy the transfer study and the student start \
             from. Runs on a companion computer; too large for a flight controller.",
            teacher_prov,
        ),
        Some(p) => (
            "The QMIX teacher, fine-tuned at a larger swarm size by the transfer curriculum: \
             the large policy the student is distilled from. Runs on a companion computer; \
             too large for a flight controller.",
            picked_teacher_provenance(cfg, summary, p),
        ),
    };
    let d = &cfg.distill;
    let student_prov = format!(
        "Distilled from `teacher.dsr` by the same pipeline (its config's `[distill]` table; \
         alone: that table as a file for `dsrnet distill --teacher teacher.dsr --config`): \
         {} loss, τ = {}, {} DAgger rounds of {} env steps per swarm size at N ∈ {:?} (the \
         teacher flies with probability {}^round), {} epochs per round, a training set of at \
         most {} samples, Adam lr {}, batch {}, seed {}. \
         {}Student d_model {} / {} heads / MLP {:?}. Wall time {} on {machine}. Details: the \
         pipeline's `distill/report.md`.",
        d.loss.name(),
        d.tau,
        d.rounds,
        d.steps_per_round,
        d.uavs,
        d.beta_decay,
        d.epochs_per_round,
        d.dataset_capacity,
        d.lr,
        d.batch_size,
        d.seed,
        final_fit_sentence(d),
        d.student.d_model,
        d.student.n_heads,
        d.student.mlp_hidden,
        time_of("distill")
    );
    let models = out.join("models");
    card::write_card(
        &models,
        &card::Card {
            name: "teacher",
            role: teacher_role,
            provenance: teacher_prov,
            results,
            episodes: cfg.eval.episodes,
            uavs: &cfg.eval.uavs,
        },
    )?;
    card::write_card(
        &models,
        &card::Card {
            name: "student",
            role: "The distilled student: the policy to deploy (fits a Cortex-M7 in 64 KiB \
                   flash / 16 KiB RAM, see docs/DEPLOY.md) and the demo's default.",
            provenance: student_prov,
            results,
            episodes: cfg.eval.episodes,
            uavs: &cfg.eval.uavs,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use config::PipelineConfig;

    #[test]
    fn transfer_epsilon_and_freeze_apply_to_the_transfer_arm_and_warm_up_to_both() {
        let mut cfg = PipelineConfig::from_toml_str(config::QUICK_TOML).unwrap();
        cfg.transfer.transfer_epsilon_start = Some(0.3);
        cfg.transfer.lr_warmup_updates = Some(50);
        cfg.transfer.transfer_freeze_agent_updates = Some(20);
        let p = plan(&cfg, Path::new("out")).unwrap();
        assert_eq!(p.teacher.cfg.epsilon_start, cfg.teacher.epsilon_start);
        assert_eq!(
            p.teacher.cfg.lr_warmup_updates,
            cfg.teacher.lr_warmup_updates
        );
        for (_, _, transfer, scratch) in &p.study {
            for (tr, sc) in transfer.iter().zip(scratch) {
                assert_eq!(tr.cfg.epsilon_start, 0.3);
                assert_eq!(sc.cfg.epsilon_start, cfg.teacher.epsilon_start);
                assert_eq!(
                    (tr.cfg.lr_warmup_updates, sc.cfg.lr_warmup_updates),
                    (50, 50)
                );
                assert_eq!(
                    (tr.cfg.freeze_agent_updates, sc.cfg.freeze_agent_updates),
                    (20, 0)
                );
                // Otherwise the twins are the same run but for the starting weights.
                let same_but_start = TrainConfig {
                    epsilon_start: sc.cfg.epsilon_start,
                    freeze_agent_updates: sc.cfg.freeze_agent_updates,
                    exp_name: sc.cfg.exp_name.clone(),
                    ..tr.cfg.clone()
                };
                assert_eq!(same_but_start, sc.cfg);
            }
        }
        // Unset, both arms explore alike.
        cfg.transfer.transfer_epsilon_start = None;
        let p = plan(&cfg, Path::new("out")).unwrap();
        let (_, _, transfer, scratch) = &p.study[0];
        assert_eq!(transfer[0].cfg.epsilon_start, scratch[0].cfg.epsilon_start);
    }

    #[test]
    fn the_chain_rule_picks_the_next_sizes_source_and_its_best_snapshot_rule() {
        let mut cfg = PipelineConfig::from_toml_str(config::QUICK_TOML).unwrap();
        cfg.transfer.lr_warmup_updates = Some(50);
        cfg.transfer.transfer_freeze_agent_updates = Some(20);
        let source = |p: &Plan, k: usize| p.study[k].2[0].from.clone().unwrap();
        // Default: best.bin everywhere, every evaluation competes.
        let p = plan(&cfg, Path::new("out")).unwrap();
        assert!(source(&p, 1).ends_with("transfer_n3_seed0/best.bin"));
        assert_eq!(p.study[1].2[0].cfg.best_from_updates, 0);
        // best-after-warmup: the best snapshot of a transfer run comes after warm-up + freeze.
        cfg.transfer.chain = Some(ChainRule::BestAfterWarmup);
        let p = plan(&cfg, Path::new("out")).unwrap();
        assert!(source(&p, 1).ends_with("transfer_n3_seed0/best.bin"));
        for (_, _, transfer, scratch) in &p.study {
            assert_eq!(transfer[0].cfg.best_from_updates, 70);
            assert_eq!(scratch[0].cfg.best_from_updates, 0);
        }
        // final: the last state; the first size still starts from the teacher's best.
        cfg.transfer.chain = Some(ChainRule::Final);
        let p = plan(&cfg, Path::new("out")).unwrap();
        assert!(source(&p, 0).ends_with("teacher_n2/best.bin"));
        assert!(source(&p, 1).ends_with("transfer_n3_seed0/checkpoint.bin"));
    }

    #[test]
    fn study_keys_apply_to_both_arms_or_the_transfer_arm_and_bad_ones_are_refused() {
        let text = format!(
            "{}\n",
            config::QUICK_TOML.replace(
                "[transfer]\n",
                "[transfer]\nboth_arms = { target_update = { kind = \"soft\", tau = 0.01 }, \
                 epsilon_anneal_steps = 77 }\ntransfer_arm = { anchor_l2 = 2.0 }\n\
                 scratch_arm = { total_env_steps = 5000, stop_at_success = 0.8 }\n\
                 checkpoint_every_steps = 100\ncheckpoint_replay = true\n",
            )
        );
        let cfg = PipelineConfig::from_toml_str(&text).unwrap();
        let p = plan(&cfg, Path::new("out")).unwrap();
        let soft = dsrnet_trainer::config::TargetUpdate::Polyak { tau: 0.01 };
        for (_, _, transfer, scratch) in &p.study {
            for (spec, anchor) in [(&transfer[0], 2.0), (&scratch[0], 0.0)] {
                assert_eq!(spec.cfg.target_update, soft);
                // The study's key wins over the pipeline's derived ε schedule.
                assert_eq!(spec.cfg.epsilon_anneal_steps, 77);
                assert_eq!(spec.cfg.anchor_l2, anchor);
                assert_eq!(spec.cfg.checkpoint_every_steps, 100);
                assert!(spec.cfg.checkpoint_replay);
            }
            // The scratch arm's own budget and stop; the transfer arm keeps the study's.
            assert_eq!(scratch[0].cfg.total_env_steps, 5000);
            assert_eq!(scratch[0].cfg.stop_at_success, 0.8);
            assert_eq!(transfer[0].cfg.stop_at_success, 0.0);
            assert_ne!(transfer[0].cfg.total_env_steps, 5000);
        }
        // The teacher is not part of the study.
        assert_eq!(p.teacher.cfg.anchor_l2, 0.0);
        assert!(!p.teacher.cfg.checkpoint_replay);
        // An unknown key or a bad value is an error that names where it came from.
        for (bad, key) in [
            (
                "transfer_arm = { anchor_l3 = 1.0 }",
                "transfer.transfer_arm",
            ),
            ("both_arms = { gamma = 2.0 }", "transfer.both_arms"),
            (
                "scratch_arm = { stop_at_success = 2.0 }",
                "transfer.scratch_arm",
            ),
        ] {
            let text = config::QUICK_TOML.replace("[transfer]\n", &format!("[transfer]\n{bad}\n"));
            let err = PipelineConfig::from_toml_str(&text).unwrap_err();
            assert!(format!("{err:#}").contains(key), "{err:#}");
        }
    }
}
