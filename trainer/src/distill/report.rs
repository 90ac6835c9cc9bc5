//! `report.md` of a distillation run: sizes, data, agreement, sim metrics of teacher and
//! student per swarm size with the student/teacher success ratio, and the loss comparison.

use std::fmt::Write as _;

use dsrnet_sim::{Metrics, Proportion};

use super::collect::CollectStats;
use super::config::{DistillConfig, FinalFit, FitStart};
use super::loss::DistillLoss;
use super::select::Selection;
use super::train::HeldOutStats;

/// The success ratio a student must reach at every N.
pub const TARGET_SUCCESS_RATIO: f64 = 0.98;

/// One DAgger round's figures.
#[derive(Clone, Debug, PartialEq)]
pub struct RoundRow {
    /// Round index.
    pub round: u32,
    /// Teacher-action probability.
    pub beta: f64,
    /// Samples collected this round.
    pub samples: u64,
    /// Share of decisions the student flew.
    pub student_share: f64,
    /// Training samples kept after the round.
    pub dataset_size: usize,
    /// Training loss of the round's last epoch.
    pub loss: f64,
    /// Held-out agreement after the round.
    pub agreement: f64,
}

/// Teacher and student at one swarm size.
#[derive(Clone, Debug, PartialEq)]
pub struct EvalRow {
    /// Swarm size.
    pub n_uavs: usize,
    /// The teacher's metrics.
    pub teacher: Metrics,
    /// The student's metrics.
    pub student: Metrics,
}

/// One loss of the comparison.
#[derive(Clone, Debug, PartialEq)]
pub struct CompareRow {
    /// The loss.
    pub loss: DistillLoss,
    /// Held-out agreement.
    pub agreement: f64,
    /// (N, success, success ratio to the teacher) per swarm size.
    pub success: Vec<(usize, f64, Option<f64>)>,
}

/// Everything the report shows.
#[derive(Clone, Debug)]
pub struct ReportInput<'a> {
    /// The run's config.
    pub cfg: &'a DistillConfig,
    /// Where the teacher came from.
    pub teacher_name: &'a str,
    /// Teacher and student parameter counts.
    pub params: (usize, usize),
    /// Teacher and student file sizes, bytes.
    pub bytes: (usize, usize),
    /// Everything collected.
    pub collected: CollectStats,
    /// Training and held-out samples kept.
    pub samples_kept: (usize, usize),
    /// Per-round figures.
    pub rounds: &'a [RoundRow],
    /// Final held-out figures.
    pub held_out: &'a HeldOutStats,
    /// True when nothing was held out and `held_out` is on the training set.
    pub held_out_is_train: bool,
    /// Final training-set figures.
    pub train: &'a HeldOutStats,
    /// Sim metrics per N.
    pub eval: &'a [EvalRow],
    /// Loss comparison (empty when not run).
    pub compare: &'a [CompareRow],
    /// The choice between the DAgger student and the final fit (with a final fit only).
    pub selection: Option<&'a Selection>,
}

fn pct(p: &Proportion) -> String {
    format!(
        "{:.1}% [{:.1}, {:.1}]",
        100.0 * p.value,
        100.0 * p.low,
        100.0 * p.high
    )
}

fn ratio_cell(r: Option<f64>) -> String {
    match r {
        Some(r) if r >= TARGET_SUCCESS_RATIO => format!("{r:.3} ✓"),
        Some(r) => format!("{r:.3} ✗"),
        None => "n/a (teacher 0%)".into(),
    }
}

/// The final-fit section: validation success of the teacher and every candidate per N.
fn write_selection(s: &mut String, sel: &Selection, ff: &FinalFit, lr: f32) {
    let start = match (ff.start, ff.candidates) {
        (FitStart::Fresh, 1) => {
            "a fresh student (same initial weights and shuffling seed)".to_owned()
        }
        (FitStart::Fresh, k) => format!(
            "{k} fresh students (#0 the run's initial weights and shuffling seed, #k those of \
             seed `candidate_seed(seed, k)`)"
        ),
        (FitStart::Dagger, 1) => "the DAgger student, with a fresh Adam state,".to_owned(),
        (FitStart::Dagger, k) => format!(
            "{k} copies of the DAgger student (fresh Adam states, #k shuffling with seed \
             `candidate_seed(seed, k)`)"
        ),
    };
    let mut schedule = match ff.lr_end {
        Some(end) => format!("the learning rate falling linearly from {lr} to {end}"),
        None => format!("learning rate {lr}"),
    };
    if ff.weighting == super::loss::SampleWeighting::QRange {
        schedule.push_str(
            ", each sample weighted by the spread of the teacher's Q-values (max − min over \
             the actions, normalised to mean 1 per batch)",
        );
    }
    let every = if ff.candidates == 1 {
        "Both"
    } else {
        "They and the DAgger student"
    };
    let _ = writeln!(
        s,
        "\n## Final fit and the choice of the student\n\nAfter the rounds, {start} trained \
         for {} epochs on the final training set with the {} loss, {schedule}. {every} flew \
         {} validation worlds per N (seeds from {}, never the benchmark's); the one with the \
         highest worst success ratio to the teacher is `student.dsr` (the earliest on a \
         tie). Cells: validation success (ratio to the teacher).\n",
        ff.epochs,
        ff.loss,
        sel.episodes,
        crate::env::FIRST_VALIDATION_SEED
    );
    let mut head = String::from("| N | teacher |");
    let mut rule = String::from("|---|---|");
    for name in &sel.names {
        let _ = write!(head, " {name} |");
        rule.push_str("---|");
    }
    let _ = writeln!(s, "{head}\n{rule}");
    for row in &sel.rows {
        let _ = write!(s, "| {} | {:.1}% |", row.n_uavs, 100.0 * row.teacher);
        for &succ in &row.candidates {
            let ratio = if row.teacher > 0.0 {
                format!("{:.3}", succ / row.teacher)
            } else {
                "n/a".into()
            };
            let _ = write!(s, " {:.1}% ({ratio}) |", 100.0 * succ);
        }
        s.push('\n');
    }
    let _ = write!(s, "| worst ratio | |");
    for &score in &sel.scores {
        let _ = write!(s, " {score:.3} |");
    }
    let _ = writeln!(
        s,
        "\n\nChosen: **{}**; the sections below are the chosen student's (the round table is \
         the DAgger student's).",
        sel.names.get(sel.chosen).map_or("?", String::as_str)
    );
}

/// The report as Markdown.
pub fn write_report(r: &ReportInput<'_>) -> String {
    let c = r.cfg;
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(s, "# Distillation report: {}\n", c.run_name());
    let _ = writeln!(
        s,
        "Teacher `{}` distilled into a d {} / {} heads / MLP {:?} student with the **{}** loss \
         (τ = {}), {} DAgger rounds (β = {}^round) of {} env steps per swarm size at N = {:?} \
         on `{}`, {} epochs per round, batch {}, Adam lr {}, grad clip {}, seed {}. Training \
         seeds ≥ 1,000,000; evaluation seeds 0 to {} through the runtime's `Model::decide`.\n",
        r.teacher_name,
        c.student.d_model,
        c.student.n_heads,
        c.student.mlp_hidden,
        c.loss,
        c.tau,
        c.rounds,
        c.beta_decay,
        c.steps_per_round,
        c.uavs,
        c.scenario.name(),
        c.epochs_per_round,
        c.batch_size,
        c.lr,
        c.grad_clip_norm,
        c.seed,
        c.eval_episodes.saturating_sub(1),
    );
    let _ = writeln!(s, "## Size\n\n| | parameters | file bytes |\n|---|---|---|");
    let _ = writeln!(s, "| teacher | {} | {} |", r.params.0, r.bytes.0);
    let _ = writeln!(s, "| student | {} | {} |", r.params.1, r.bytes.1);
    let _ = writeln!(
        s,
        "\nCompression: {:.1}× fewer parameters.\n",
        r.params.0 as f64 / r.params.1.max(1) as f64
    );

    let k = &r.collected;
    let _ = writeln!(
        s,
        "## Data\n\n{} episodes, {} env steps, {} samples collected ({} teacher and {} student \
         decisions, {} UAV steps skipped as unusable input); kept {} training and {} held-out \
         samples ({}, held-out split by episode, {:.0}%).\n",
        k.episodes,
        k.env_steps,
        k.samples,
        k.teacher_actions,
        k.student_actions,
        k.skipped,
        r.samples_kept.0,
        r.samples_kept.1,
        if c.per_size_capacity {
            format!(
                "one reservoir of capacity {} per swarm size",
                c.dataset_capacity / c.uavs.len().max(1)
            )
        } else {
            format!("reservoir of capacity {}", c.dataset_capacity)
        },
        100.0 * c.holdout_fraction
    );
    let _ = writeln!(
        s,
        "| round | β | samples | student-flown | training set | loss | agreement |\n|---|---|---|---|---|---|---|"
    );
    for x in r.rounds {
        let _ = writeln!(
            s,
            "| {} | {:.3} | {} | {:.1}% | {} | {:.4} | {:.1}% |",
            x.round,
            x.beta,
            x.samples,
            100.0 * x.student_share,
            x.dataset_size,
            x.loss,
            100.0 * x.agreement
        );
    }

    if let (Some(sel), Some(ff)) = (r.selection, &c.final_fit) {
        write_selection(&mut s, sel, ff, c.lr);
    }

    let split = if r.held_out_is_train {
        "training set (nothing was held out)"
    } else {
        "held-out episodes"
    };
    let _ = writeln!(
        s,
        "\n## Action agreement\n\nShare of samples where the student's greedy action is the \
         teacher's: **{:.1}%** on the {split} ({} samples), {:.1}% on the training set ({} \
         samples); chance is {:.1}%.\n",
        100.0 * r.held_out.agreement,
        r.held_out.samples,
        100.0 * r.train.agreement,
        r.train.samples,
        100.0 / r.cfg.student.action_set.len() as f64
    );
    if !r.held_out.per_n.is_empty() {
        let _ = writeln!(s, "| N | agreement | samples |\n|---|---|---|");
        for (n, a, cnt) in &r.held_out.per_n {
            let _ = writeln!(s, "| {n} | {:.1}% | {cnt} |", 100.0 * a);
        }
        s.push('\n');
    }

    let _ = writeln!(s, "## Sim metrics (Wilson 95% intervals)\n");
    if r.eval.is_empty() {
        let _ = writeln!(s, "Not evaluated (eval_episodes = 0).\n");
    } else {
        let _ = writeln!(
            s,
            "{} episodes per N. Target: student/teacher success ratio ≥ {TARGET_SUCCESS_RATIO}.\n",
            c.eval_episodes
        );
        let _ = writeln!(
            s,
            "| N | teacher success | student success | ratio | teacher uav_uav_safe | student uav_uav_safe | teacher uav_obstacle_safe | student uav_obstacle_safe |\n|---|---|---|---|---|---|---|---|"
        );
        for e in r.eval {
            let ratio = super::eval::ratio(&e.student, &e.teacher);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                e.n_uavs,
                pct(&e.teacher.success),
                pct(&e.student.success),
                ratio_cell(ratio),
                pct(&e.teacher.uav_uav_safe),
                pct(&e.student.uav_uav_safe),
                pct(&e.teacher.uav_obstacle_safe),
                pct(&e.student.uav_obstacle_safe),
            );
        }
        s.push('\n');
    }

    if !r.compare.is_empty() {
        let _ = writeln!(
            s,
            "## Loss comparison\n\nOne fresh student per loss, same initial weights, same \
             shuffling seed, trained for {} epochs on the same final dataset (collected by the \
             {} run above). Cells: success (ratio to the teacher).\n",
            c.rounds * c.epochs_per_round,
            c.loss
        );
        let mut head = String::from("| loss | agreement |");
        let mut rule = String::from("|---|---|");
        if let Some(first) = r.compare.first() {
            for (n, _, _) in &first.success {
                let _ = write!(head, " N = {n} |");
                rule.push_str("---|");
            }
        }
        let _ = writeln!(s, "{head}\n{rule}");
        for row in r.compare {
            let _ = write!(s, "| {} | {:.1}% |", row.loss, 100.0 * row.agreement);
            for (_, succ, ratio) in &row.success {
                let rs = ratio.map_or("n/a".into(), |x| format!("{x:.3}"));
                let _ = write!(s, " {:.1}% ({rs}) |", 100.0 * succ);
            }
            s.push('\n');
        }
    }
    s
}
