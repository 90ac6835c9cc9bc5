//! The pipeline's `report.md` and curve plots, rendered from a [`Summary`]: teacher,
//! transfer study (jumpstart, env steps to the threshold, final success, curves),
//! distillation (student/teacher success ratio per N) and the benchmark table, with the wall
//! time of every task. Nothing here reads a run: [`Summary::build`] did that once (the
//! model cards use the same summary).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use dsrnet_sim::{CrashTally, Metrics};

use super::curves::{plot_curves, Spread};
use super::pick::PickRecord;
use super::summary::{ArmSettings, SizeSummary, Summary, TeacherSummary};
use super::{ChainRule, PipelineConfig};

/// What the report is made of.
pub struct Input<'a> {
    /// The config that ran.
    pub cfg: &'a PipelineConfig,
    /// Report folder.
    pub out: &'a Path,
    /// The runs, reduced.
    pub summary: &'a Summary,
    /// (task, wall seconds or `None` when it was already done).
    pub task_times: Vec<(String, Option<f64>)>,
    /// (policy, metrics) per policy × N from the final evaluation.
    pub results: &'a [(String, Metrics)],
    /// (policy, what its crashed UAVs hit) per policy × N, from the same episodes.
    pub crashes: &'a [(String, CrashTally)],
    /// Wall time of this invocation.
    pub wall_s: f64,
    /// Whether these are the `--quick` budgets.
    pub quick: bool,
}

/// Writes `out/report.md` (and the curve plots); returns its path.
pub fn write(r: &Input<'_>) -> anyhow::Result<PathBuf> {
    let s = r.summary;
    plot_teacher(r.out, s)?;
    for size in &s.sizes {
        plot_size(r.out, size, s.threshold).context("drawing the learning curves")?;
    }
    let mut md = header(r);
    md += &teacher_section(&s.teacher, s.threshold, s.pick.is_none());
    md += &transfer_section(s);
    if let Some(p) = &s.pick {
        md += &pick_section(p);
    }
    md += &distill_section(r.cfg, s);
    md += &benchmark_section(r.cfg, r.results, r.crashes);
    md += &tasks_section(&r.task_times);
    let path = r.out.join("report.md");
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// `curves_teacher.svg`.
fn plot_teacher(out: &Path, s: &Summary) -> anyhow::Result<()> {
    let t = &s.teacher;
    plot_curves(
        &out.join("curves_teacher.svg"),
        &format!("pathway-v1: {}-UAV teacher", t.n_uavs),
        &[("teacher", std::slice::from_ref(&t.curve))],
        t.eval_every_steps,
        s.threshold,
    )
}

/// `curves_n<N>.svg`: transfer against scratch at one size.
fn plot_size(out: &Path, size: &SizeSummary, threshold: f64) -> anyhow::Result<()> {
    let n = size.n_uavs;
    plot_curves(
        &out.join(format!("curves_n{n}.svg")),
        &if size.scratch.curves.is_empty() {
            format!(
                "pathway-v1, {n} UAVs: transfer from {} ({} seeds)",
                size.from_n_uavs,
                size.transfer.curves.len()
            )
        } else {
            format!(
                "pathway-v1, {n} UAVs: transfer from {} vs scratch ({} / {} seeds)",
                size.from_n_uavs,
                size.transfer.curves.len(),
                size.scratch.curves.len()
            )
        },
        &[
            ("transfer", &size.transfer.curves),
            ("scratch", &size.scratch.curves),
        ],
        size.eval_every_steps,
        threshold,
    )
}

fn spread(s: Option<Spread>) -> String {
    s.map_or("–".into(), |s| {
        format!("{:.3} [{:.3}, {:.3}]", s.mean, s.min, s.max)
    })
}

/// Env steps, in thousands from 10k on.
fn steps(n: u64) -> String {
    if n >= 10_000 {
        format!("{:.1}k", n as f64 / 1000.0)
    } else {
        n.to_string()
    }
}

/// Env steps to the threshold per seed, e.g. `12.0k, 30.5k, >50.0k`.
fn steps_list(per_seed: &[Option<u64>], budget: u64) -> String {
    per_seed
        .iter()
        .map(|t| match t {
            Some(t) => steps(*t),
            None => format!(">{}", steps(budget)),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Title, the `--quick` warning and how this invocation ran.
fn header(r: &Input<'_>) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# dsrnet pipeline report (pathway-v1)\n");
    if r.quick {
        let _ = writeln!(
            md,
            "**`--quick` budgets: this checks that every stage runs; none of these numbers \
             says anything about the method.**\n"
        );
    }
    let _ = writeln!(
        md,
        "Config: `pipeline.toml` in this folder. This invocation took {:.0} s wall on {} \
         core(s); runs already finished by an earlier invocation were reused.\n",
        r.wall_s,
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    md
}

/// `ships`: the teacher run's best snapshot is `models/teacher.dsr` (no pick).
fn teacher_section(t: &TeacherSummary, threshold: f64, ships: bool) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## Teacher ({} UAVs)\n", t.n_uavs);
    let _ = writeln!(
        md,
        "{:?} learner, {} env steps, seed {}. Greedy validation success (seeds {}+, {} \
         episodes per point) over training: ![teacher curve](curves_teacher.svg)\n",
        t.learner,
        t.total_env_steps,
        t.seed,
        super::with_thousands(dsrnet_trainer::env::FIRST_VALIDATION_SEED),
        t.eval_episodes
    );
    if let Some(b) = &t.best {
        let _ = writeln!(
            md,
            "{}: the best validation success, {:.3} [{:.3}, {:.3}] at {} env steps; final \
             validation success {:.3}. Env steps to {}: {}.\n",
            if ships {
                "Shipped snapshot (`models/teacher.dsr`)"
            } else {
                "Best snapshot (the start of the transfer curriculum; a fine-tuned run ships, \
                 see \"Shipped teacher\")"
            },
            b.success,
            b.success_lo,
            b.success_hi,
            b.env_steps,
            t.final_success,
            threshold,
            t.steps_to_threshold
                .map_or("not reached".into(), |s| s.to_string())
        );
    }
    md
}

/// What differs between the arms, as clauses of the study's description.
fn arm_clauses(arms: Option<ArmSettings>) -> (String, String) {
    let Some(a) = arms else {
        return (String::new(), String::new());
    };
    let mut explore = if a.transfer_epsilon_start == a.scratch_epsilon_start {
        String::new()
    } else {
        format!(
            ", except that the transfer run's exploration starts at ε = {} instead of the \
             scratch run's {} (its policy already flies; both anneal to {} over the same \
             steps)",
            a.transfer_epsilon_start, a.scratch_epsilon_start, a.epsilon_end
        )
    };
    if a.transfer_freeze_agent_updates > 0 {
        explore = format!(
            "{explore}; in its first {} updates only the mixer learns (the agent network \
             is held at the transferred weights)",
            a.transfer_freeze_agent_updates
        );
    }
    let warmup = match a.lr_warmup_updates {
        0 => String::new(),
        w => format!(
            " Both arms ramp the learning rate up over their first {w} updates (a fresh \
             RMSprop state would otherwise take steps of up to 10× lr)."
        ),
    };
    (explore, warmup)
}

/// Which state of a run the next size starts from, as the report and the cards say it.
pub(super) fn chain_source(chain: ChainRule) -> &'static str {
    match chain {
        ChainRule::Best => "the best validation snapshot",
        ChainRule::BestAfterWarmup => {
            "the best validation snapshot after its learning-rate warm-up and agent freeze"
        }
        ChainRule::Final => "the last state",
    }
}

fn transfer_section(s: &Summary) -> String {
    let th = s.threshold;
    let (explore, warmup) = arm_clauses(s.arms);
    let source = chain_source(s.chain);
    let mut keys = String::new();
    if let Some(k) = &s.both_arms {
        let _ = write!(keys, " Both arms also set {k}.");
    }
    if let Some(k) = &s.transfer_arm {
        let _ = write!(keys, " The transfer arm alone sets {k}.");
    }
    if let Some(k) = &s.scratch_arm {
        let _ = write!(keys, " The scratch arm alone sets {k}.");
    }
    let mut md = String::new();
    let _ = writeln!(md, "## Transfer vs scratch\n");
    let _ = writeln!(
        md,
        "Each transfer run starts from the agent and mixer of {source} \
         of the run one size smaller with the same seed (the first from the teacher's) with a \
         fresh optimizer, replay and ε schedule; its scratch twin has the same config and seed \
         and random weights{explore}.{warmup}{keys} Jumpstart = validation success at step 0. \
         Steps to {th} = env steps of the first validation evaluation at ≥ {th} (`>budget` when \
         never reached).\n"
    );
    let _ = writeln!(
        md,
        "| N | arm | seeds | jumpstart | env steps to {th} | final success |\n|---|---|---|---|---|---|"
    );
    for size in &s.sizes {
        let from = format!(" from {}", size.from_n_uavs);
        for (arm, label, a) in [
            ("transfer", from.as_str(), &size.transfer),
            ("scratch", "", &size.scratch),
        ] {
            if a.curves.is_empty() {
                continue;
            }
            let _ = writeln!(
                md,
                "| {} | {arm}{label} | {} | {} | {} | {} |",
                size.n_uavs,
                a.curves.len(),
                spread(a.jumpstart),
                steps_list(&a.steps_to_threshold, size.budget_env_steps),
                spread(a.final_success)
            );
        }
    }
    let _ = writeln!(md);
    for size in &s.sizes {
        let _ = writeln!(md, "- {}", ratio_line(size, th));
    }
    let _ = writeln!(
        md,
        "\nThe claim published with the method, at 16 UAVs: transfer reached 0.8 in 20 % of the steps scratch \
         needed; {}. Curves: {}.\n",
        paper_claim(s.sizes.iter().find(|z| z.n_uavs == 16), th),
        s.sizes
            .iter()
            .map(|z| format!("![N = {n}](curves_n{n}.svg)", n = z.n_uavs))
            .collect::<Vec<_>>()
            .join(" ")
    );
    md
}

/// Transfer's mean env steps to θ against scratch's at one size.
fn ratio_line(size: &SizeSummary, th: f64) -> String {
    let (n, budget) = (size.n_uavs, size.budget_env_steps);
    if size.scratch.curves.is_empty() {
        return match size.transfer.mean_steps_to_threshold {
            Some(a) => format!(
                "N = {n}: transfer reached {th} after {a:.0} env steps (mean over seeds); no \
                 scratch arm in this pipeline (`transfer.scratch = false`)."
            ),
            None => format!(
                "N = {n}: transfer did not reach {th} within {budget} env steps on every seed; \
                 no scratch arm in this pipeline."
            ),
        };
    }
    match (
        size.transfer.mean_steps_to_threshold,
        size.scratch.mean_steps_to_threshold,
    ) {
        (Some(a), Some(b)) if b > 0.0 => format!(
            "N = {n}: transfer needed {a:.0} env steps to {th}, scratch {b:.0}: ratio {:.2}.",
            a / b
        ),
        (Some(0.0), None) => format!(
            "N = {n}: transfer started at or above {th} (its jumpstart) on every seed; \
             scratch did not reach it within {budget} env steps on every seed."
        ),
        (Some(a), None) => format!(
            "N = {n}: transfer reached {th} after {a:.0} env steps (mean over seeds); scratch \
             did not within {budget} on every seed, so the ratio is below {:.2}.",
            a / budget as f64
        ),
        (None, _) => {
            format!("N = {n}: transfer did not reach {th} within {budget} env steps on every seed.")
        }
        (Some(a), Some(_)) => format!("N = {n}: both reached it at once ({a:.0})."),
    }
}

/// What this study says about the published 16-UAV claim (`size`: the 16-UAV stage).
fn paper_claim(size: Option<&SizeSummary>, th: f64) -> String {
    let Some(size) = size else {
        return "not measured here (no 16-UAV stage)".into();
    };
    if size.scratch.curves.is_empty() {
        return "not measured by this pipeline (no scratch arm)".into();
    }
    let budget = size.budget_env_steps;
    match (
        size.transfer.mean_steps_to_threshold,
        size.scratch.mean_steps_to_threshold,
    ) {
        (Some(a), Some(b)) if b > 0.0 => format!(
            "measured here: transfer needed {:.0} % of scratch's env steps to {th}",
            100.0 * a / b
        ),
        (Some(0.0), None) => format!(
            "measured here: transfer started at or above {th} (0 env steps) and scratch did not \
             reach it within its {budget}, so the claim holds or is exceeded, but the scratch \
             figure it is a share of lies beyond this budget"
        ),
        (Some(a), None) => format!(
            "measured here: transfer {a:.0} env steps, scratch not within its {budget}, so the \
             share is below {:.0} % — the claim holds or is exceeded, but the scratch figure it \
             is a share of lies beyond this budget",
            100.0 * a / budget as f64
        ),
        (None, _) => format!(
            "measured here: transfer did not reach {th} within {budget} env steps, so the claim \
             is not reproduced"
        ),
        // Scratch reached θ at step 0: no share to state.
        (Some(_), Some(_)) => "not measured here (no 16-UAV stage)".into(),
    }
}

/// Which fine-tuned run ships as the teacher: every candidate's validation success.
fn pick_section(p: &PickRecord) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## Shipped teacher\n");
    let c = p.pick();
    let _ = writeln!(
        md,
        "`models/teacher.dsr` is the {} of `{}`: of the candidates below (every transfer run \
         at the last size, its best validation snapshot and its final state), the highest \
         mean success on {} validation episodes per size (seeds {}..{}, never the \
         benchmark's) at N = {:?}. The rule is the config's `[pick_teacher]`, fixed before \
         the runs. Success with Wilson 95 % intervals:\n",
        c.snapshot.describe(),
        c.run,
        p.episodes,
        super::with_thousands(p.first_seed),
        super::with_thousands(p.first_seed + p.episodes - 1),
        p.uavs
    );
    let sizes: String = p.uavs.iter().map(|n| format!(" N = {n} |")).collect();
    let rule: String = p.uavs.iter().map(|_| "---|").collect();
    let _ = writeln!(md, "| run | state |{sizes} mean |\n|---|---|{rule}---|");
    for (i, c) in p.candidates.iter().enumerate() {
        let cells: String = c
            .success
            .iter()
            .map(|(_, v, lo, hi)| format!(" {v:.3} [{lo:.3}, {hi:.3}] |"))
            .collect();
        let mark = if i == p.picked { " **(shipped)**" } else { "" };
        let _ = writeln!(
            md,
            "| {} | {}{mark} |{cells} {:.3} |",
            c.run,
            c.snapshot.describe(),
            c.mean_success
        );
    }
    let _ = writeln!(md, "\nCSV: `pick/metrics.csv`.\n");
    md
}

fn distill_section(cfg: &PipelineConfig, s: &Summary) -> String {
    let d = &cfg.distill;
    let mut md = String::new();
    let _ = writeln!(md, "## Distillation\n");
    let _ = writeln!(
        md,
        "Student (d {}, {} heads, MLP {:?}) distilled with the {} loss (τ = {}) over \
         {:?} UAVs{}; loss comparison, action agreement and DAgger details in \
         [distill/report.md](distill/report.md). Success kept, from the benchmark evaluation \
         below (target ≥ 0.98 at every N):\n",
        d.student.d_model,
        d.student.n_heads,
        d.student.mlp_hidden,
        d.loss.name(),
        d.tau,
        d.uavs,
        d.final_fit.as_ref().map_or(String::new(), |f| format!(
            ", then {} on the final dataset, the best of the fits and the DAgger student on \
             {} validation worlds per N shipped (its table in the distillation report)",
            f.describe(),
            f.selection_episodes
        ))
    );
    let _ = writeln!(
        md,
        "| N | teacher success | student success | ratio |\n|---|---|---|---|"
    );
    for row in &s.distill {
        let _ = writeln!(
            md,
            "| {} | {:.3} | {:.3} | {} |",
            row.n_uavs,
            row.teacher_success,
            row.student_success,
            row.ratio().map_or("–".into(), |r| format!("{r:.3}"))
        );
    }
    md
}

fn benchmark_section(
    cfg: &PipelineConfig,
    results: &[(String, Metrics)],
    crashes: &[(String, CrashTally)],
) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Benchmark: {} episodes per N (evaluation seeds 0 to {}), learned policies \
         through the runtime\n",
        cfg.eval.episodes,
        cfg.eval.episodes - 1
    );
    let _ = writeln!(
        md,
        "```text\n{}\n```\n",
        crate::benchmark::table("pathway-v1", results)
    );
    let _ = writeln!(
        md,
        "![success](eval/success.svg) ![uav_uav_safe](eval/uav_uav_safe.svg) \
         ![uav_obstacle_safe](eval/uav_obstacle_safe.svg)\n\nCSV: `eval/metrics.csv`.\n"
    );
    if !crashes.is_empty() {
        let _ = writeln!(
            md,
            "What the crashed UAVs hit, on the same episodes (`eval/crashes.csv`; a UAV that \
             hits a UAV and the world in one step counts in both):\n\n```text\n{}```\n",
            crate::benchmark::crash_table(crashes)
        );
    }
    md
}

fn tasks_section(task_times: &[(String, Option<f64>)]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "## Tasks\n\n| task | wall time |\n|---|---|");
    for (name, time) in task_times {
        let _ = writeln!(
            md,
            "| {name} | {} |",
            time.map_or("reused".into(), |s| format!("{s:.0} s"))
        );
    }
    md
}
