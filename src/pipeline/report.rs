//! The pipeline's `report.md`: teacher, transfer study (jumpstart, env steps to the
//! threshold, final success, curves), distillation (student/teacher success ratio per N) and
//! the benchmark table, with the wall time of every task.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use dsrnet_sim::Metrics;
use dsrnet_trainer::best::BestSnapshot;

use super::curves::{plot_curves, Curve, Spread};
use super::{PipelineConfig, Plan};

/// What the report is made of.
pub struct Input<'a> {
    /// The config that ran.
    pub cfg: &'a PipelineConfig,
    /// Report folder.
    pub out: &'a Path,
    /// The runs.
    pub plan: &'a Plan,
    /// (task, wall seconds or `None` when it was already done).
    pub task_times: Vec<(String, Option<f64>)>,
    /// (policy, metrics) per policy × N from the final evaluation.
    pub results: &'a [(String, Metrics)],
    /// Wall time of this invocation.
    pub wall_s: f64,
    /// Whether these are the `--quick` budgets.
    pub quick: bool,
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
fn steps_list(curves: &[Curve], threshold: f64, budget: u64) -> String {
    curves
        .iter()
        .map(|c| match c.steps_to(threshold) {
            Some(t) => steps(t),
            None => format!(">{}", steps(budget)),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Mean env steps to the threshold, when every seed reached it.
fn mean_steps(curves: &[Curve], threshold: f64) -> Option<f64> {
    let v: Option<Vec<f64>> = curves
        .iter()
        .map(|c| c.steps_to(threshold).map(|t| t as f64))
        .collect();
    v.filter(|v| !v.is_empty())
        .map(|v| v.iter().sum::<f64>() / v.len() as f64)
}

fn find<'a>(results: &'a [(String, Metrics)], name: &str, n: usize) -> Option<&'a Metrics> {
    results
        .iter()
        .find(|(p, m)| p == name && m.n_uavs == n)
        .map(|(_, m)| m)
}

/// Writes `out/report.md` (and the curve plots); returns its path.
pub fn write(r: &Input<'_>) -> anyhow::Result<PathBuf> {
    let cfg = r.cfg;
    let t = &cfg.transfer;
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

    // Teacher.
    let teacher = &r.plan.teacher;
    let tcurve = Curve::read(&teacher.dir)?;
    let best = BestSnapshot::load(&teacher.dir)?;
    let _ = writeln!(md, "## Teacher ({} UAVs)\n", teacher.cfg.n_uavs);
    let _ = writeln!(
        md,
        "{:?} learner, {} env steps, seed {}. Greedy validation success (seeds 900,000+, {} \
         episodes per point) over training: ![teacher curve](curves_teacher.svg)\n",
        teacher.cfg.learner,
        teacher.cfg.total_env_steps,
        teacher.cfg.seed,
        teacher.cfg.eval_episodes
    );
    plot_curves(
        &r.out.join("curves_teacher.svg"),
        &format!("pathway-v1: {}-UAV teacher", teacher.cfg.n_uavs),
        &[("teacher", std::slice::from_ref(&tcurve))],
        teacher.cfg.eval_every_steps,
        t.threshold,
    )?;
    if let Some(b) = best {
        let _ = writeln!(
            md,
            "Shipped snapshot (`models/teacher.dsr`): the best validation success, {:.3} \
             [{:.3}, {:.3}] at {} env steps; final validation success {:.3}. Env steps to {}: {}.\n",
            b.success,
            b.success_lo,
            b.success_hi,
            b.env_steps,
            tcurve.final_success(),
            t.threshold,
            tcurve
                .steps_to(t.threshold)
                .map_or("not reached".into(), |s| s.to_string())
        );
    }

    // Transfer study.
    let _ = writeln!(md, "## Transfer vs scratch\n");
    let first = r
        .plan
        .study
        .first()
        .and_then(|(_, _, tr, sc)| tr.first().zip(sc.first()));
    let (explore, warmup) = first.map_or((String::new(), 0), |(tr, sc)| {
        let (tr, sc) = (&tr.cfg, &sc.cfg);
        let explore = if tr.epsilon_start == sc.epsilon_start {
            String::new()
        } else {
            format!(
                ", except that the transfer run's exploration starts at ε = {} instead of the \
                 scratch run's {} (its policy already flies; both anneal to {} over the same \
                 steps)",
                tr.epsilon_start, sc.epsilon_start, sc.epsilon_end
            )
        };
        let explore = if tr.freeze_agent_updates > 0 {
            format!(
                "{explore}; in its first {} updates only the mixer learns (the agent network \
                 is held at the transferred weights)",
                tr.freeze_agent_updates
            )
        } else {
            explore
        };
        (explore, sc.lr_warmup_updates)
    });
    let warmup = if warmup == 0 {
        String::new()
    } else {
        format!(
            " Both arms ramp the learning rate up over their first {warmup} updates (a fresh \
             RMSprop state would otherwise take steps of up to 10× lr)."
        )
    };
    let _ = writeln!(
        md,
        "Each transfer run starts from the agent and mixer of the best validation snapshot \
         of the run one size smaller with the same seed (the first from the teacher's) with a \
         fresh optimizer, replay and ε schedule; its scratch twin has the same config and seed \
         and random weights{explore}.{warmup} Jumpstart = validation success at step 0. Steps \
         to {th} = env steps of the first validation evaluation at ≥ {th} (`>budget` when never \
         reached).\n",
        th = t.threshold
    );
    let _ = writeln!(
        md,
        "| N | arm | seeds | jumpstart | env steps to {} | final success |\n|---|---|---|---|---|---|",
        t.threshold
    );
    let mut ratios = Vec::new();
    for (k, (n, from_n, transfer, scratch)) in r.plan.study.iter().enumerate() {
        let tc: Vec<Curve> = transfer
            .iter()
            .map(|s| Curve::read(&s.dir))
            .collect::<anyhow::Result<_>>()?;
        let sc: Vec<Curve> = scratch
            .iter()
            .map(|s| Curve::read(&s.dir))
            .collect::<anyhow::Result<_>>()?;
        for (arm, curves) in [("transfer", &tc), ("scratch", &sc)] {
            let js: Vec<f64> = curves.iter().map(Curve::jumpstart).collect();
            let fin: Vec<f64> = curves.iter().map(Curve::final_success).collect();
            let _ = writeln!(
                md,
                "| {n} | {arm}{} | {} | {} | {} | {} |",
                if arm == "transfer" {
                    format!(" from {from_n}")
                } else {
                    String::new()
                },
                curves.len(),
                spread(Spread::of(&js)),
                steps_list(curves, t.threshold, t.steps[k]),
                spread(Spread::of(&fin))
            );
        }
        ratios.push((
            *n,
            mean_steps(&tc, t.threshold),
            mean_steps(&sc, t.threshold),
            t.steps[k],
        ));
        plot_curves(
            &r.out.join(format!("curves_n{n}.svg")),
            &format!(
                "pathway-v1, {n} UAVs: transfer from {from_n} vs scratch ({} / {} seeds)",
                tc.len(),
                sc.len()
            ),
            &[("transfer", &tc), ("scratch", &sc)],
            t.eval_every_steps[k],
            t.threshold,
        )
        .context("drawing the learning curves")?;
    }
    let _ = writeln!(md);
    for (n, tr, sc, budget) in &ratios {
        let line = match (tr, sc) {
            (Some(a), Some(b)) if *b > 0.0 => format!(
                "N = {n}: transfer needed {:.0} env steps to {}, scratch {:.0}: ratio {:.2}.",
                a,
                t.threshold,
                b,
                a / b
            ),
            (Some(a), None) if *a == 0.0 => format!(
                "N = {n}: transfer started at or above {} (its jumpstart) on every seed; \
                 scratch did not reach it within {budget} env steps on every seed.",
                t.threshold
            ),
            (Some(a), None) => format!(
                "N = {n}: transfer reached {} after {:.0} env steps (mean over seeds); scratch \
                 did not within {budget} on every seed, so the ratio is below {:.2}.",
                t.threshold,
                a,
                a / *budget as f64
            ),
            (None, _) => format!(
                "N = {n}: transfer did not reach {} within {budget} env steps on every seed.",
                t.threshold
            ),
            (Some(a), Some(_)) => format!("N = {n}: both reached it at once ({a:.0})."),
        };
        let _ = writeln!(md, "- {line}");
    }
    let th = t.threshold;
    let measured = match ratios.iter().find(|(n, ..)| *n == 16) {
        Some((_, Some(a), Some(b), _)) if *b > 0.0 => format!(
            "measured here: transfer needed {:.0} % of scratch's env steps to {th}",
            100.0 * a / b
        ),
        Some((_, Some(a), None, budget)) if *a == 0.0 => format!(
            "measured here: transfer started at or above {th} (0 env steps) and scratch did not \
             reach it within its {budget}, so the claim holds or is exceeded, but the scratch \
             figure it is a share of lies beyond this budget"
        ),
        Some((_, Some(a), None, budget)) => format!(
            "measured here: transfer {a:.0} env steps, scratch not within its {budget}, so the \
             share is below {:.0} % — the claim holds or is exceeded, but the scratch figure it \
             is a share of lies beyond this budget",
            100.0 * a / *budget as f64
        ),
        Some((_, None, _, budget)) => format!(
            "measured here: transfer did not reach {th} within {budget} env steps, so the claim \
             is not reproduced"
        ),
        _ => "not measured here (no 16-UAV stage)".into(),
    };
    let _ = writeln!(
        md,
        "\nThe paper's claim at 16 UAVs: transfer reached 0.8 in 20 % of the steps scratch \
         needed; {measured}. Curves: {}.\n",
        r.plan
            .study
            .iter()
            .map(|(n, ..)| format!("![N = {n}](curves_n{n}.svg)"))
            .collect::<Vec<_>>()
            .join(" ")
    );

    // Distillation.
    let _ = writeln!(md, "## Distillation\n");
    let _ = writeln!(
        md,
        "Student (d {}, {} heads, MLP {:?}) distilled with the {} loss (τ = {}) over \
         {:?} UAVs{}; loss comparison, action agreement and DAgger details in \
         [distill/report.md](distill/report.md). Success kept, from the benchmark evaluation \
         below (target ≥ 0.98 at every N):\n",
        cfg.distill.student.d_model,
        cfg.distill.student.n_heads,
        cfg.distill.student.mlp_hidden,
        cfg.distill.loss.name(),
        cfg.distill.tau,
        cfg.distill.uavs,
        cfg.distill
            .final_fit
            .as_ref()
            .map_or(String::new(), |f| format!(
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
    for &n in &cfg.eval.uavs {
        if let (Some(tm), Some(sm)) = (find(r.results, "teacher", n), find(r.results, "student", n))
        {
            let ratio = if tm.success.value > 0.0 {
                format!("{:.3}", sm.success.value / tm.success.value)
            } else {
                "–".into()
            };
            let _ = writeln!(
                md,
                "| {n} | {:.3} | {:.3} | {ratio} |",
                tm.success.value, sm.success.value
            );
        }
    }

    // Benchmark.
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
        crate::benchmark::table("pathway-v1", r.results)
    );
    let _ = writeln!(
        md,
        "![success](eval/success.svg) ![uav_uav_safe](eval/uav_uav_safe.svg) \
         ![uav_obstacle_safe](eval/uav_obstacle_safe.svg)\n\nCSV: `eval/metrics.csv`.\n"
    );

    let _ = writeln!(md, "## Tasks\n\n| task | wall time |\n|---|---|");
    for (name, time) in &r.task_times {
        let _ = writeln!(
            md,
            "| {name} | {} |",
            time.map_or("reused".into(), |s| format!("{s:.0} s"))
        );
    }
    let path = r.out.join("report.md");
    std::fs::write(&path, md).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}
