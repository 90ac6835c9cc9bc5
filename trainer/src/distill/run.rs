//! The whole distillation pipeline, top to bottom: load the teacher, DAgger rounds of
//! collection and training, (optionally) a final fresh fit and the choice between it and the
//! DAgger student on validation worlds, (optionally) the loss comparison, export, evaluation
//! of teacher and students through the runtime, and the report.

use std::path::{Path, PathBuf};

use anyhow::Context;
use dsrnet_sim::ScenarioConfig;

use super::collect::{collect, Behaviour, CollectPlan, CollectStats, Teacher};
use super::config::{candidate_seed, DistillConfig, FinalFit, FitStart};
use super::dataset::Dataset;
use super::eval::{evaluate_dsr, ratio};
use super::fit::{eval_split, run_fits, Fit};
use super::loss::{DistillLoss, SampleWeighting};
use super::report::{write_report, CompareRow, EvalRow, ReportInput, RoundRow};
use super::select::{select, Selection};
use super::train::{held_out_stats, HeldOutStats, StudentTrainer, TrainSettings};
use crate::env::{scenario_config, training_episode_seed};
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
    let out = &opts.out_dir;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    std::fs::write(out.join(CONFIG_FILE), cfg.to_toml())?;
    let mut log = JsonlLog::create(&out.join(LOG_FILE))?;
    let collect_scenario = scenario_config(cfg.scenario, cfg.max_episode_steps);

    // 1. The student, its trainer and the (empty) dataset, each on its own seeded stream.
    let init = DsrNet::init(&cfg.student, &mut stream_rng(cfg.seed, Stream::Init))?;
    let settings = TrainSettings {
        loss: cfg.loss,
        tau: cfg.tau,
        batch_size: cfg.batch_size,
        lr: cfg.lr,
        grad_clip_norm: cfg.grad_clip_norm,
        weighting: SampleWeighting::Uniform,
    };
    let mut trainer =
        StudentTrainer::new(init.clone(), settings, stream_rng(cfg.seed, Stream::Replay));
    let dataset_rng = stream_rng(cfg.seed, Stream::Dataset);
    let mut dataset = if cfg.per_size_capacity {
        Dataset::per_size(
            cfg.dataset_capacity,
            cfg.uavs.len(),
            cfg.holdout_fraction,
            dataset_rng,
        )
    } else {
        Dataset::new(cfg.dataset_capacity, cfg.holdout_fraction, dataset_rng)
    };
    let mut beta_rng = stream_rng(cfg.seed, Stream::Explore);

    progress.stage(
        "dagger",
        u64::from(cfg.rounds) * (cfg.uavs.len() as u64 + u64::from(cfg.epochs_per_round)),
    );

    // 2. DAgger rounds: collect at every N, then train on everything kept so far.
    let mut episode_counter = 0u64;
    let mut collected = CollectStats::default();
    let mut rounds = Vec::new();
    for round in 0..cfg.rounds {
        // Round 0 is the teacher alone; β = beta_decay^round afterwards.
        let beta = if round == 0 {
            1.0
        } else {
            cfg.beta_decay.powi(round as i32)
        };
        let behaviour = Behaviour {
            student: (round > 0).then_some(&trainer.net),
            beta,
        };
        let mut this_round = CollectStats::default();
        for &n in &cfg.uavs {
            progress.status(&format!("round {round}: collecting at N = {n}"));
            let plan = CollectPlan {
                scenario: &collect_scenario,
                n_uavs: n,
                env_steps: cfg.steps_per_round,
            };
            let start = episode_counter;
            let s = collect(
                &mut teacher,
                behaviour,
                plan,
                |k| training_episode_seed(cfg.seed, start + k),
                &mut beta_rng,
                &mut dataset,
            )
            .with_context(|| format!("collecting at {n} UAVs"))?;
            episode_counter += s.episodes;
            this_round += s;
            progress.advance(1);
        }
        collected += this_round;
        let decisions = (this_round.teacher_actions + this_round.student_actions).max(1);
        log.record(
            &[("kind", "collect"), ("loss", cfg.loss.name())],
            &[
                ("round", f64::from(round)),
                ("distill/beta", beta),
                ("distill/samples", this_round.samples as f64),
                ("distill/episodes", this_round.episodes as f64),
                (
                    "distill/student_action_share",
                    this_round.student_actions as f64 / decisions as f64,
                ),
                ("distill/dataset_size", dataset.train.len() as f64),
                ("distill/holdout_size", dataset.holdout.len() as f64),
                (
                    "distill/samples_seen",
                    (dataset.train.seen() + dataset.holdout.seen()) as f64,
                ),
            ],
        )?;
        let mut last = None;
        for epoch in 0..cfg.epochs_per_round {
            let e = trainer.epoch(dataset.train.items());
            let h = held_out_stats(&trainer.net, cfg.loss, cfg.tau, eval_split(&dataset));
            log.record(
                &[("kind", "train"), ("loss", cfg.loss.name())],
                &[
                    ("round", f64::from(round)),
                    ("epoch", f64::from(epoch)),
                    ("updates", trainer.updates() as f64),
                    ("distill/loss", e.loss),
                    ("distill/grad_norm_max", f64::from(e.max_grad_norm)),
                    ("distill/holdout_loss", h.loss),
                    ("distill/agreement", h.agreement),
                ],
            )?;
            progress.status(&format!(
                "round {round} epoch {epoch}: loss {:.4}, agreement {:.3}",
                e.loss, h.agreement
            ));
            progress.advance(1);
            last = Some((e, h));
        }
        if let Some((e, h)) = last {
            rounds.push(RoundRow {
                round,
                beta,
                samples: this_round.samples,
                student_share: this_round.student_actions as f64 / decisions as f64,
                dataset_size: dataset.train.len(),
                loss: e.loss,
                agreement: h.agreement,
            });
        }
        log.flush()?;
    }
    let dagger_held_out = held_out_stats(&trainer.net, cfg.loss, cfg.tau, eval_split(&dataset));
    log.record(
        &[("kind", "final"), ("loss", cfg.loss.name())],
        &[
            ("updates", trainer.updates() as f64),
            ("distill/agreement", dagger_held_out.agreement),
        ],
    )?;
    let dagger_bytes = export_checked(&trainer.net)?;

    // 4. Fits on the final dataset, run together on `opts.jobs` threads: the final-fit
    //    candidates (from scratch, or more epochs of the DAgger student) and the loss
    //    comparison's fresh students (the final fit's candidate 0 is reused where it is the
    //    same run).
    let mut fits = Vec::new();
    if let Some(ff) = &cfg.final_fit {
        for k in 0..ff.candidates {
            let seed = candidate_seed(cfg.seed, k);
            let start = match (ff.start, k) {
                (FitStart::Fresh, 0) => init.clone(),
                (FitStart::Fresh, _) => {
                    DsrNet::init(&cfg.student, &mut stream_rng(seed, Stream::Init))?
                }
                (FitStart::Dagger, _) => trainer.net.clone(),
            };
            fits.push(Fit {
                start,
                settings: TrainSettings {
                    loss: ff.loss,
                    weighting: ff.weighting,
                    ..settings
                },
                seed,
                epochs: ff.epochs,
                schedule: Some(*ff),
                kind: "final_fit",
                candidate: Some(k),
            });
        }
    }
    let compare_epochs = cfg.rounds * cfg.epochs_per_round;
    // Per compared loss: the index of its fit in `fits`.
    let mut compare_fit = Vec::new();
    if opts.compare_losses {
        for loss in DistillLoss::ALL {
            let reused = cfg
                .final_fit
                .as_ref()
                .is_some_and(|ff| ff.is_plain_fit(loss, compare_epochs));
            if reused {
                compare_fit.push((loss, 0));
            } else {
                compare_fit.push((loss, fits.len()));
                fits.push(Fit {
                    start: init.clone(),
                    settings: TrainSettings { loss, ..settings },
                    seed: cfg.seed,
                    epochs: compare_epochs,
                    schedule: None,
                    kind: "compare",
                    candidate: None,
                });
            }
        }
    }
    let outputs = run_fits(&fits, &dataset, opts.jobs, &mut log, progress)?;
    let mut compare_nets = Vec::new();
    for &(loss, i) in &compare_fit {
        let bytes = export_checked(&outputs[i].net)?;
        crate::checkpoint::write_atomic(&out.join(format!("student_{loss}.dsr")), &bytes)?;
        compare_nets.push((loss, bytes, outputs[i].held_out.clone()));
    }

    // 5. The shipped student: the DAgger student, or the final-fit candidate that flies best
    //    on validation worlds.
    let eval_scenario = scenario_config(cfg.scenario, ScenarioConfig::pathway_v1().max_steps);
    let mut selection = None;
    let (student_net, student_bytes) = match &cfg.final_fit {
        Some(ff) => {
            crate::checkpoint::write_atomic(&out.join(DAGGER_STUDENT_FILE), &dagger_bytes)?;
            let mut candidates = vec![(format!("DAgger ({})", cfg.loss), dagger_bytes.clone())];
            for (k, output) in (0..ff.candidates).zip(&outputs) {
                let bytes = export_checked(&output.net)?;
                crate::checkpoint::write_atomic(&out.join(final_fit_file(k)), &bytes)?;
                candidates.push((candidate_name(ff, k), bytes));
            }
            progress.stage("selection", cfg.uavs.len() as u64);
            progress.status("choosing the student on validation worlds");
            let sel = select(
                teacher_bytes,
                &candidates,
                &eval_scenario,
                &cfg.uavs,
                ff.selection_episodes,
                || progress.tick(),
            )?;
            for row in &sel.rows {
                let mut values = vec![
                    ("n_uavs".to_owned(), row.n_uavs as f64),
                    ("teacher".to_owned(), row.teacher),
                    ("dagger".to_owned(), row.candidates[0]),
                ];
                for (k, &succ) in (0..ff.candidates).zip(&row.candidates[1..]) {
                    values.push((final_fit_tag(k), succ));
                }
                let values: Vec<(&str, f64)> =
                    values.iter().map(|(k, v)| (k.as_str(), *v)).collect();
                log.record(&[("kind", "selection")], &values)?;
            }
            progress.advance(cfg.uavs.len() as u64);
            let chosen = sel.chosen;
            selection = Some(sel);
            let student = match chosen {
                0 => trainer.net.clone(),
                c => outputs[c - 1].net.clone(),
            };
            (student, candidates.swap_remove(chosen).1)
        }
        None => (trainer.net.clone(), dagger_bytes),
    };
    // The shipped student's figures, on the run's loss whichever candidate it is.
    let held_out = held_out_stats(&student_net, cfg.loss, cfg.tau, eval_split(&dataset));
    let train = held_out_stats(&student_net, cfg.loss, cfg.tau, dataset.train.items());
    let student_path = out.join(STUDENT_FILE);
    crate::checkpoint::write_atomic(&student_path, &student_bytes)
        .with_context(|| format!("writing {}", student_path.display()))?;

    // 6. Teacher and students in the sim, every UAV through the runtime's decide.
    let mut eval = Vec::new();
    let mut compare: Vec<CompareRow> = compare_nets
        .iter()
        .map(|(loss, _, h)| CompareRow {
            loss: *loss,
            agreement: h.agreement,
            success: Vec::new(),
        })
        .collect();
    if cfg.eval_episodes > 0 {
        progress.stage(
            "evaluation",
            (2 + compare_nets.len() as u64) * cfg.uavs.len() as u64,
        );
        for &n in &cfg.uavs {
            progress.status(&format!("evaluating at N = {n}"));
            let tick = || progress.tick();
            let teacher_m =
                evaluate_dsr(teacher_bytes, &eval_scenario, n, cfg.eval_episodes, tick)?;
            progress.advance(1);
            let student_m =
                evaluate_dsr(&student_bytes, &eval_scenario, n, cfg.eval_episodes, tick)?;
            progress.advance(1);
            for (row, (_, bytes, _)) in compare.iter_mut().zip(&compare_nets) {
                let m = evaluate_dsr(bytes, &eval_scenario, n, cfg.eval_episodes, tick)?;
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
    }
    progress.finish();
    log.flush()?;

    // 7. The report.
    let params = (teacher.model().param_count(), student_net.n_params());
    let report_path = out.join(REPORT_FILE);
    let input = ReportInput {
        cfg,
        teacher_name: &opts.teacher_name,
        params,
        bytes: (teacher_bytes.len(), student_bytes.len()),
        collected,
        samples_kept: (dataset.train.len(), dataset.holdout.len()),
        rounds: &rounds,
        held_out: &held_out,
        held_out_is_train: dataset.holdout.is_empty(),
        train: &train,
        eval: &eval,
        compare: &compare,
        selection: selection.as_ref(),
    };
    std::fs::write(&report_path, write_report(&input))
        .with_context(|| format!("writing {}", report_path.display()))?;
    Ok(DistillSummary {
        student_path,
        report_path,
        params,
        held_out,
        train,
        eval,
        compare,
        collected,
        selection,
    })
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
