//! Executing one step of the graph ([`super::dag`]), the same code for the local executor's
//! threads and for `dsrnet pipeline --step <id>` on any machine that sees the report folder.
//! A step is idempotent: it returns `None` when its output is already there, resumes a
//! training run from its checkpoint, and restarts an interrupted distillation.
//!
//! `--step` records the wall time of a step that ran in `<out>/steps/<id>.json`, one file
//! per step so that steps finishing on different machines at once never write the same
//! file; `--report-only` merges them into `task_times.json`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context};
use dsrnet_trainer::best::BEST_MODEL_FILE;
use dsrnet_trainer::distill::{distill, DistillOptions};
use dsrnet_trainer::progress::Silent;
use serde::{Deserialize, Serialize};

use super::dag::{distill_dir, student_model, teacher_model, Step, Work};
use super::runs::run_training;
use super::PipelineConfig;

/// Runs `step`; its wall time in seconds, or `None` when it was already done.
pub fn execute(cfg: &PipelineConfig, out: &Path, step: &Step<'_>) -> anyhow::Result<Option<f64>> {
    match step.work {
        Work::Teacher { spec, ships } => {
            let t = run_training(spec)?;
            // The shipped teacher is the best validation snapshot (unless a pick ships).
            if ships {
                copy(&spec.dir.join(BEST_MODEL_FILE), &teacher_model(out))?;
            }
            Ok(t)
        }
        Work::Train(spec) => run_training(spec),
        Work::Pick(runs) => {
            let rule = cfg
                .pick_teacher
                .as_ref()
                .context("a pick step without [pick_teacher] in the config")?;
            super::pick::run(rule, out, runs)
        }
        Work::Distill => distill_teacher(cfg, out),
    }
}

fn distill_teacher(cfg: &PipelineConfig, out: &Path) -> anyhow::Result<Option<f64>> {
    let student = student_model(out);
    if student.exists() {
        return Ok(None);
    }
    let t = Instant::now();
    let bytes = dsrnet_trainer::distill::run::read_teacher(&teacher_model(out))?;
    let summary = distill(
        &cfg.distill,
        &bytes,
        &DistillOptions {
            out_dir: distill_dir(out),
            compare_losses: true,
            teacher_name: "models/teacher.dsr".into(),
            jobs: cfg.jobs,
        },
        &Silent,
    )?;
    copy(&summary.student_path, &student)?;
    Ok(Some(t.elapsed().as_secs_f64()))
}

/// What `--step` leaves beside the runs.
#[derive(Debug, Serialize, Deserialize)]
struct StepRecord {
    /// Wall time of the step's last execution that did the work, in seconds.
    wall_s: f64,
}

fn record_path(out: &Path, id: &str) -> PathBuf {
    out.join("steps").join(format!("{id}.json"))
}

/// `dsrnet pipeline --step <id>`: runs the step with that id once its dependencies have
/// finished, and records its wall time.
pub fn run_one(
    cfg: &PipelineConfig,
    out: &Path,
    steps: &[Step<'_>],
    id: &str,
) -> anyhow::Result<()> {
    let Some(step) = steps.iter().find(|s| s.id == id) else {
        bail!(
            "no step `{id}` in this pipeline; its steps are {}",
            steps
                .iter()
                .map(|s| s.id.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    };
    for &d in &step.deps {
        let marker = steps[d].done_marker(out);
        if !marker.exists() {
            bail!(
                "step `{id}` needs step `{}` first (no {} yet)",
                steps[d].id,
                marker.display()
            );
        }
    }
    std::fs::create_dir_all(out.join("models"))
        .with_context(|| format!("creating {}", out.display()))?;
    match execute(cfg, out, step).with_context(|| format!("pipeline step `{id}`"))? {
        Some(wall_s) => {
            let path = record_path(out, id);
            std::fs::create_dir_all(out.join("steps"))?;
            std::fs::write(&path, serde_json::to_vec_pretty(&StepRecord { wall_s })?)
                .with_context(|| format!("writing {}", path.display()))?;
            eprintln!("{}: done in {wall_s:.0} s", step.name);
        }
        None => eprintln!("{}: already done", step.name),
    }
    Ok(())
}

/// For `--report-only`: checks every step has finished and returns (name, wall time
/// recorded by `--step`) per step in order (`None` when no step record exists, e.g. for a
/// step the local executor ran).
pub fn recorded_times(
    out: &Path,
    steps: &[Step<'_>],
) -> anyhow::Result<Vec<(String, Option<f64>)>> {
    let unfinished: Vec<&str> = steps
        .iter()
        .filter(|s| !s.done_marker(out).exists())
        .map(|s| s.id.as_str())
        .collect();
    if !unfinished.is_empty() {
        bail!(
            "--report-only needs every step finished; not finished in {}: {} (run each with \
             `dsrnet pipeline --step <id>` and the same config and --out)",
            out.display(),
            unfinished.join(", ")
        );
    }
    steps
        .iter()
        .map(|s| {
            let path = record_path(out, &s.id);
            let wall_s = match std::fs::read(&path) {
                Ok(b) => Some(
                    serde_json::from_slice::<StepRecord>(&b)
                        .with_context(|| format!("{} is not a step record", path.display()))?
                        .wall_s,
                ),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
                Err(e) => return Err(e).with_context(|| format!("reading {}", path.display())),
            };
            Ok((s.name.clone(), wall_s))
        })
        .collect()
}

fn copy(from: &Path, to: &Path) -> anyhow::Result<()> {
    std::fs::copy(from, to)
        .map(|_| ())
        .with_context(|| format!("copying {} to {}", from.display(), to.display()))
}
