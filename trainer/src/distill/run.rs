//! The whole distillation, top to bottom in [`distill`]; each stage returns what the next
//! ones need:
//!
//! 1. set up the student, its trainer and the empty dataset, each on its own seeded stream;
//! 2. the DAgger rounds ([`dagger_rounds`]): collection and training;
//! 3. the fits on the final dataset ([`FitPlan`]): final-fit candidates and the loss
//!    comparison, on parallel threads;
//! 4. the choice of the shipped student on validation worlds (`choose_student`);
//! 5. the evaluation of teacher and students through the runtime (`evaluate`);
//! 6. the report.

use std::path::{Path, PathBuf};

use anyhow::Context;
use dsrnet_sim::ScenarioConfig;

use super::collect::{CollectStats, Teacher};
use super::config::{DistillConfig, FinalFit, FitStart};
use super::dagger::{dagger_rounds, DaggerOutcome};
use super::dataset::Dataset;
use super::eval::{evaluate_dsr, ratio};
use super::fit::{eval_split, FitOutput, FitPlan, FitResults};
use super::loss::{DistillLoss, SampleWeighting};
use super::report::{write_report, CompareRow, EvalRow, ReportInput};
use super::select::{select, Selection};
use super::train::{held_out_stats, HeldOutStats, StudentTrainer, TrainSettings};
use crate::env::scenario_config;
use crate::logger::JsonlLog;
use crate::nn::{DsrNet, ParametersExt};
use crate::progress::Progress;
use crate::rng::{stream_rng, Stream};

/// Files a run writes into its directory.
pub const STUDENT_FILE: &str = "student.dsr";
/// With a final fit: the DAgger student, kept beside the shipped one.
pub const DAGGER_STUDENT_FILE: &str = "student_dagger.dsr";
/// With a final fit: its candidate 0, kept beside the shipped one (candidate k > 0:
/// [`final_fit_file`]).
pub const FINAL_FIT_STUDENT_FILE: &str = "student_final_fit.dsr";

/// The tag of final-fit candidate `k` in file names and selection log records:
/// `final_fit`, `final_fit_1`, …
fn final_fit_tag(k: u32) -> String {
    match k {
        0 => "final_fit".to_owned(),
        k => format!("final_fit_{k}"),
    }
}

/// The file of final-fit candidate `k`: `student_final_fit.dsr` ([`FINAL_FIT_STUDENT_FILE`]),
/// `student_final_fit_1.dsr`, …
pub fn final_fit_file(k: u32) -> String {
    format!("student_{}.dsr", final_fit_tag(k))
}

/// A candidate's name in the selection table.
fn candidate_name(ff: &FinalFit, k: u32) -> String {
    let base = match ff.start {
        FitStart::Fresh => format!("final fit ({})", ff.loss),
        FitStart::Dagger => format!("DAgger + {} epochs ({})", ff.epochs, ff.loss),
    };
    if ff.candidates == 1 {
        base
    } else {
        format!("{base} #{k}")
    }
}
/// The metrics log: one JSON object per line, metric names namespaced `distill/*`, plus the
/// counters (`round`, `epoch`, `updates`) and the `kind` and `loss` a record belongs to.
pub const LOG_FILE: &str = "metrics.jsonl";
/// The report.
pub const REPORT_FILE: &str = "report.md";
/// The resolved config.
pub const CONFIG_FILE: &str = "config.toml";

/// How to run (not part of the experiment's config).
#[derive(Clone, Debug)]
pub struct DistillOptions {
    /// Run directory (created).
    pub out_dir: PathBuf,
    /// Also train one fresh student per loss on the final dataset and compare them.
    pub compare_losses: bool,
    /// Name of the teacher shown in the report (e.g. its path).
    pub teacher_name: String,
    /// Threads for the fits on the final dataset (final-fit candidates, loss comparison);
    /// the results do not depend on it.
    pub jobs: usize,
}

/// What a run produced.
#[derive(Clone, Debug)]
pub struct DistillSummary {
    /// The exported student.
    pub student_path: PathBuf,
    /// The report.
    pub report_path: PathBuf,
    /// Teacher and student parameter counts.
    pub params: (usize, usize),
    /// Final held-out figures (training set when nothing was held out).
    pub held_out: HeldOutStats,
    /// Final figures on the training set.
    pub train: HeldOutStats,
    /// Teacher and student metrics per swarm size (empty when `eval_episodes` is 0).
    pub eval: Vec<EvalRow>,
    /// One row per loss when comparing.
    pub compare: Vec<CompareRow>,
    /// Everything collected.
    pub collected: CollectStats,
    /// The choice between the DAgger student and the final fit (with a final fit only).
    pub selection: Option<Selection>,
}

/// Runs a distillation of the `.dsr` teacher in `teacher_bytes` with `cfg`; `progress`
/// hears the stages `dagger` (collection passes and epochs), `fits` (epochs), `selection`
/// and `evaluation` (one unit per policy and swarm size).
pub fn distill(
    cfg: &DistillConfig,
    teacher_bytes: &[u8],
    opts: &DistillOptions,
    progress: &dyn Progress,
) -> anyhow::Result<DistillSummary> {
    cfg.validate()?;
    let mut teacher = Teacher::from_bytes(teacher_bytes)
        .map_err(|e| anyhow::anyhow!("loading the teacher model: {e}"))?;
    // Before anything is written: the student must score the teacher's actions.
    cfg.check_teacher(teacher.model().action_set())?;
    let out = &opts.out_dir;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join(CONFIG_FILE), cfg.to_toml())?;
    let mut log = JsonlLog::create(&out.join(LOG_FILE))?;

    // 1. The student, its trainer and the (empty) dataset, each on its own seeded stream.
    let init = DsrNet::init(&cfg.student, &mut stream_rng(cfg.seed, Stream::Init))?;
    let settings = train_settings(cfg);
    let mut trainer =
        StudentTrainer::new(init.clone(), settings, stream_rng(cfg.seed, Stream::Replay));
    let mut dataset = empty_dataset(cfg);

    // 2. DAgger rounds: collect at every N, then train on everything kept so far.
    let dagger = dagger_rounds(
        cfg,
        &mut teacher,
        &mut trainer,
        &mut dataset,
        &mut log,
        progress,
    )?;
    let dagger_student = Exported::new(trainer.net)?;

    // 3. Fits on the final dataset, on `opts.jobs` threads; the comparison's students are
    //    kept beside the shipped one.
    let plan = FitPlan::new(
        cfg,
        opts.compare_losses,
        &init,
        &dagger_student.net,
        settings,
    )?;
    let fits = plan.run(&dataset, opts.jobs, &mut log, progress)?;
    let compared = export_compared(&fits.compare, out)?;

    // 4. The shipped student: the DAgger student, or the final-fit candidate that flies best
    //    on validation worlds.
    let chosen = choose_student(
        cfg,
        teacher_bytes,
        dagger_student,
        fits,
        out,
        &mut log,
        progress,
    )?;
    let student_path = out.join(STUDENT_FILE);
    crate::checkpoint::write_atomic(&student_path, &chosen.student.bytes)
        .with_context(|| format!("writing {}", student_path.display()))?;
    // The shipped student's figures, on the run's loss whichever candidate it is.
    let student = &chosen.student.net;
    let held_out = held_out_stats(student, cfg.loss, cfg.tau, eval_split(&dataset));
    let train = held_out_stats(student, cfg.loss, cfg.tau, dataset.train.items());

    // 5. Teacher and students in the sim, every UAV through the runtime's decide.
    let evaluation = evaluate(
        cfg,
        teacher_bytes,
        &chosen.student.bytes,
        &compared,
        &mut log,
        progress,
    )?;
    progress.finish();
    log.flush()?;

    // 6. The report.
    let DaggerOutcome { rounds, collected } = dagger;
    let params = (teacher.model().param_count(), student.n_params());
    let report_path = out.join(REPORT_FILE);
    let input = ReportInput {
        cfg,
        teacher_name: &opts.teacher_name,
        params,
        bytes: (teacher_bytes.len(), chosen.student.bytes.len()),
        collected,
        samples_kept: (dataset.train.len(), dataset.holdout.len()),
        rounds: &rounds,
        held_out: &held_out,
        held_out_is_train: dataset.holdout.is_empty(),
        train: &train,
        eval: &evaluation.eval,
        compare: &evaluation.compare,
        selection: chosen.selection.as_ref(),
    };
    std::fs::write(&report_path, write_report(&input))
        .with_context(|| format!("writing {}", report_path.display()))?;
    Ok(DistillSummary {
        student_path,
        report_path,
        params,
        held_out,
        train,
        eval: evaluation.eval,
        compare: evaluation.compare,
        collected,
        selection: chosen.selection,
    })
}

/// The world students are judged in, on validation and evaluation seeds alike: the run's
/// scenario with the benchmark's episode length (collection may use shorter episodes).
fn eval_scenario(cfg: &DistillConfig) -> ScenarioConfig {
    scenario_config(cfg.scenario, ScenarioConfig::pathway_v1().max_steps)
}

/// The run's training settings: its loss, batch, learning rate and clip, uniform weighting.
fn train_settings(cfg: &DistillConfig) -> TrainSettings {
    TrainSettings {
        loss: cfg.loss,
        tau: cfg.tau,
        batch_size: cfg.batch_size,
        lr: cfg.lr,
        grad_clip_norm: cfg.grad_clip_norm,
        weighting: SampleWeighting::Uniform,
    }
}

/// The empty dataset of `cfg`: one reservoir, or one per swarm size.
fn empty_dataset(cfg: &DistillConfig) -> Dataset {
    let rng = stream_rng(cfg.seed, Stream::Dataset);
    if cfg.per_size_capacity {
        Dataset::per_size(
            cfg.dataset_capacity,
            cfg.uavs.len(),
            cfg.holdout_fraction,
            rng,
        )
    } else {
        Dataset::new(cfg.dataset_capacity, cfg.holdout_fraction, rng)
    }
}

/// A student and its `.dsr` bytes (checked to load in the runtime).
#[derive(Clone, Debug)]
struct Exported {
    net: DsrNet,
    bytes: Vec<u8>,
}

impl Exported {
    fn new(net: DsrNet) -> anyhow::Result<Self> {
        let bytes = export_checked(&net)?;
        Ok(Exported { net, bytes })
    }
}

/// One student of the loss comparison, exported.
#[derive(Clone, Debug)]
struct Compared {
    loss: DistillLoss,
    bytes: Vec<u8>,
    held_out: HeldOutStats,
}

/// Exports the comparison's students and writes each as `student_{loss}.dsr` into `out`.
fn export_compared(
    compare: &[(DistillLoss, FitOutput)],
    out: &Path,
) -> anyhow::Result<Vec<Compared>> {
    let mut compared = Vec::with_capacity(compare.len());
    for (loss, output) in compare {
        let bytes = export_checked(&output.net)?;
        crate::checkpoint::write_atomic(&out.join(format!("student_{loss}.dsr")), &bytes)?;
        compared.push(Compared {
            loss: *loss,
            bytes,
            held_out: output.held_out.clone(),
        });
    }
    Ok(compared)
}

/// The shipped student and how it was chosen.
#[derive(Clone, Debug)]
struct Chosen {
    student: Exported,
    /// `None` without a final fit (the DAgger student ships).
    selection: Option<Selection>,
}

/// Without a final fit, the DAgger student. With one: writes the DAgger student and every
/// candidate beside the shipped file, flies them and the teacher on validation worlds
/// ([`select`]), logs the validation success of each per N, and returns the best.
fn choose_student(
    cfg: &DistillConfig,
    teacher_bytes: &[u8],
    dagger: Exported,
    fits: FitResults,
    out: &Path,
    log: &mut JsonlLog,
    progress: &dyn Progress,
) -> anyhow::Result<Chosen> {
    let Some(ff) = &cfg.final_fit else {
        return Ok(Chosen {
            student: dagger,
            selection: None,
        });
    };
    crate::checkpoint::write_atomic(&out.join(DAGGER_STUDENT_FILE), &dagger.bytes)?;
    let mut names = vec![format!("DAgger ({})", cfg.loss)];
    let mut candidates = vec![dagger];
    for (k, output) in (0..ff.candidates).zip(fits.candidates) {
        let exported = Exported::new(output.net)?;
        crate::checkpoint::write_atomic(&out.join(final_fit_file(k)), &exported.bytes)?;
        names.push(candidate_name(ff, k));
        candidates.push(exported);
    }
    progress.stage("selection", cfg.uavs.len() as u64);
    progress.status("choosing the student on validation worlds");
    let named: Vec<(String, Vec<u8>)> = names
        .into_iter()
        .zip(&candidates)
        .map(|(name, c)| (name, c.bytes.clone()))
        .collect();
    let selection = select(
        teacher_bytes,
        &named,
        &eval_scenario(cfg),
        &cfg.uavs,
        ff.selection_episodes,
        || progress.tick(),
    )?;
    for row in &selection.rows {
        let mut values = vec![
            ("n_uavs".to_owned(), row.n_uavs as f64),
            ("teacher".to_owned(), row.teacher),
            ("dagger".to_owned(), row.candidates[0]),
        ];
        for (k, &succ) in (0..ff.candidates).zip(&row.candidates[1..]) {
            values.push((final_fit_tag(k), succ));
        }
        let values: Vec<(&str, f64)> = values.iter().map(|(k, v)| (k.as_str(), *v)).collect();
        log.record(&[("kind", "selection")], &values)?;
    }
    progress.advance(cfg.uavs.len() as u64);
    Ok(Chosen {
        student: candidates.swap_remove(selection.chosen),
        selection: Some(selection),
    })
}

/// The sim metrics of teacher and students.
#[derive(Clone, Debug)]
struct Evaluation {
    /// Teacher and shipped student per swarm size.
    eval: Vec<EvalRow>,
    /// The comparison's students per swarm size.
    compare: Vec<CompareRow>,
}

/// Flies the teacher, the shipped student (`student_bytes`) and the comparison's students on
/// the evaluation seeds `0..cfg.eval_episodes` at every N (nothing when that is 0), logging
/// teacher and student.
fn evaluate(
    cfg: &DistillConfig,
    teacher_bytes: &[u8],
    student_bytes: &[u8],
    compared: &[Compared],
    log: &mut JsonlLog,
    progress: &dyn Progress,
) -> anyhow::Result<Evaluation> {
    let mut eval = Vec::new();
    let mut compare: Vec<CompareRow> = compared
        .iter()
        .map(|c| CompareRow {
            loss: c.loss,
            agreement: c.held_out.agreement,
            success: Vec::new(),
        })
        .collect();
    if cfg.eval_episodes == 0 {
        return Ok(Evaluation { eval, compare });
    }
    progress.stage(
        "evaluation",
        (2 + compared.len() as u64) * cfg.uavs.len() as u64,
    );
    let scenario = &eval_scenario(cfg);
    let episodes = cfg.eval_episodes;
    for &n in &cfg.uavs {
        progress.status(&format!("evaluating at N = {n}"));
        let tick = || progress.tick();
        let teacher_m = evaluate_dsr(teacher_bytes, scenario, n, episodes, tick)?;
        progress.advance(1);
        let student_m = evaluate_dsr(student_bytes, scenario, n, episodes, tick)?;
        progress.advance(1);
        for (row, c) in compare.iter_mut().zip(compared) {
            let m = evaluate_dsr(&c.bytes, scenario, n, episodes, tick)?;
            row.success
                .push((n, m.success.value, ratio(&m, &teacher_m)));
            progress.advance(1);
        }
        for (tag, m) in [("teacher", &teacher_m), ("student", &student_m)] {
            log.record(
                &[("kind", "eval"), ("policy", tag)],
                &[
                    ("n_uavs", n as f64),
                    ("eval/success", m.success.value),
                    ("eval/uav_uav_safe", m.uav_uav_safe.value),
                    ("eval/uav_obstacle_safe", m.uav_obstacle_safe.value),
                ],
            )?;
        }
        eval.push(EvalRow {
            n_uavs: n,
            teacher: teacher_m,
            student: student_m,
        });
    }
    Ok(Evaluation { eval, compare })
}

/// Exports `net` as `.dsr` bytes and checks that they load in the runtime.
fn export_checked(net: &DsrNet) -> anyhow::Result<Vec<u8>> {
    let bytes = net.export_dsr().context("exporting the student")?;
    dsrnet_runtime::Model::from_bytes_owned(&bytes)
        .map_err(|e| anyhow::anyhow!("the exported student does not load: {e}"))?;
    Ok(bytes)
}

/// Reads a teacher `.dsr` file.
pub fn read_teacher(path: &Path) -> anyhow::Result<Vec<u8>> {
    std::fs::read(path).with_context(|| format!("reading teacher {}", path.display()))
}
