//! `dsrnet pipeline --plan <dir>`: the step graph ([`super::dag`]) as files another engine
//! runs, so that a cluster spreads the runs over its machines while the pipeline's logic
//! stays here.
//!
//! * `plan.json` ([`PLAN_FORMAT`]): every step in a topological order with the command that
//!   runs it (`dsrnet pipeline … --step <id>`, the last one `--report-only`), its
//!   dependencies, the cores to reserve, what it reads and what it writes. Paths are
//!   absolute: every machine must see the report folder at the same path (a shared file
//!   system). `tools/ray_pipeline.py` submits it to Ray.
//! * `slurm.sh`: the same steps as Slurm array jobs, one array per wave (a wave holds the
//!   steps whose dependencies are all in earlier waves, and starts when the wave before it
//!   has succeeded); `bash slurm.sh` on a login node submits them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde::Serialize;

use super::dag::{Step, Work};
use super::PipelineConfig;

/// The `format` field of `plan.json`; changes when its meaning does.
pub const PLAN_FORMAT: &str = "dsrnet-pipeline-plan/1";

/// The id of the last step, the benchmark evaluation and the report.
pub const REPORT_STEP: &str = "report";

/// `plan.json`.
#[derive(Debug, Serialize)]
struct PlanFile {
    format: &'static str,
    /// The report folder every step reads and writes.
    out: PathBuf,
    /// The steps, each after its dependencies.
    steps: Vec<PlannedStep>,
}

/// One step of `plan.json`.
#[derive(Debug, Serialize)]
struct PlannedStep {
    /// Step id (`--step <id>`).
    id: String,
    /// Its name in the report's task table.
    name: String,
    /// `teacher`, `train`, `pick`, `distill` or `report`.
    kind: &'static str,
    /// The command; argv[0] is `dsrnet`, to be replaced by the binary's path.
    argv: Vec<String>,
    /// Ids of the steps that must have succeeded first.
    deps: Vec<String>,
    /// Cores to reserve.
    num_cpus: u32,
    /// Files and folders it reads (besides the config).
    inputs: Vec<PathBuf>,
    /// Files and folders it writes.
    outputs: Vec<PathBuf>,
}

/// What the plan's commands need to rebuild the same pipeline.
pub struct Invocation<'a> {
    /// The config, resolved.
    pub cfg: &'a PipelineConfig,
    /// Whether it is the built-in `--quick` config (the steps pass `--quick`; otherwise
    /// `--config <out>/pipeline.toml`, the copy written next to the runs).
    pub quick: bool,
    /// The report folder, absolute.
    pub out: &'a Path,
}

impl Invocation<'_> {
    /// `dsrnet pipeline` with the config, jobs and report folder of this pipeline.
    fn base_argv(&self) -> Vec<String> {
        let mut argv: Vec<String> = vec!["dsrnet".into(), "pipeline".into()];
        if self.quick {
            argv.push("--quick".into());
        } else {
            argv.push("--config".into());
            argv.push(self.out.join("pipeline.toml").display().to_string());
        }
        argv.extend([
            "--jobs".into(),
            self.cfg.jobs.to_string(),
            "--out".into(),
            self.out.display().to_string(),
        ]);
        argv
    }
}

/// Writes `dir/plan.json` and `dir/slurm.sh` for `steps`; returns their paths.
pub fn write(inv: &Invocation<'_>, steps: &[Step<'_>], dir: &Path) -> anyhow::Result<[PathBuf; 2]> {
    let out = inv.out;
    let mut planned: Vec<PlannedStep> = steps
        .iter()
        .map(|s| {
            let (kind, num_cpus) = match s.work {
                Work::Teacher { .. } => ("teacher", inv.cfg.cpus_per_run),
                Work::Train(_) => ("train", inv.cfg.cpus_per_run),
                // The validation episodes run one after the other.
                Work::Pick(_) => ("pick", 1),
                // The distillation's final fits run on `jobs` threads.
                Work::Distill => ("distill", inv.cfg.jobs as u32),
            };
            let mut argv = inv.base_argv();
            argv.extend(["--step".into(), s.id.clone()]);
            PlannedStep {
                id: s.id.clone(),
                name: s.name.clone(),
                kind,
                argv,
                deps: s.deps.iter().map(|&d| steps[d].id.clone()).collect(),
                num_cpus,
                inputs: s.inputs(out),
                outputs: s.outputs(out),
            }
        })
        .collect();
    let mut argv = inv.base_argv();
    argv.push("--report-only".into());
    planned.push(PlannedStep {
        id: REPORT_STEP.into(),
        name: "benchmark evaluation and report".into(),
        kind: "report",
        argv,
        deps: steps.iter().map(|s| s.id.clone()).collect(),
        // The benchmark evaluation runs its episodes one after the other.
        num_cpus: 1,
        inputs: steps.iter().flat_map(|s| s.outputs(out)).collect(),
        outputs: ["report.md", "eval", "models", "task_times.json"]
            .iter()
            .map(|f| out.join(f))
            .collect(),
    });
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let json = dir.join("plan.json");
    let file = PlanFile {
        format: PLAN_FORMAT,
        out: out.to_path_buf(),
        steps: planned,
    };
    std::fs::write(&json, serde_json::to_string_pretty(&file)? + "\n")
        .with_context(|| format!("writing {}", json.display()))?;
    let slurm = dir.join("slurm.sh");
    std::fs::write(&slurm, slurm_script(&file.steps))
        .with_context(|| format!("writing {}", slurm.display()))?;
    Ok([json, slurm])
}

/// Wave of each step: 0 without dependencies, else one more than its latest dependency's.
fn waves(steps: &[PlannedStep]) -> Vec<usize> {
    let mut wave: Vec<usize> = Vec::with_capacity(steps.len());
    for s in steps {
        let w = s
            .deps
            .iter()
            .filter_map(|d| steps.iter().position(|t| &t.id == d))
            .map(|i| wave[i] + 1)
            .max()
            .unwrap_or(0);
        wave.push(w);
    }
    wave
}

/// A single-quoted shell word.
fn quote(word: &str) -> String {
    format!("'{}'", word.replace('\'', r"'\''"))
}

fn slurm_script(steps: &[PlannedStep]) -> String {
    let wave = waves(steps);
    let n_waves = wave.iter().max().map_or(0, |w| w + 1);
    let mut sh = String::new();
    sh.push_str(
        "#!/usr/bin/env bash\n\
         # Generated by `dsrnet pipeline --plan`: the pipeline's steps as Slurm array jobs,\n\
         # one array per wave, each wave after the one before has succeeded. Submit from a\n\
         # login node with `bash slurm.sh`; DSRNET names the binary (default `dsrnet` on\n\
         # PATH), extra sbatch flags go in SBATCH_FLAGS (e.g. \"--partition=cpu --time=4:00:00\").\n\
         # --requeue: a step whose node fails runs again and resumes from its checkpoint.\n\
         set -euo pipefail\n\
         DSRNET=${DSRNET:-dsrnet}\n\n\
         if [ \"${1:-}\" = step ]; then\n\
         \x20 # Inside an array task: run the step at (wave, array index).\n\
         \x20 case \"$2:$SLURM_ARRAY_TASK_ID\" in\n",
    );
    for w in 0..n_waves {
        for (k, s) in steps
            .iter()
            .zip(&wave)
            .filter(|(_, &x)| x == w)
            .map(|(s, _)| s)
            .enumerate()
        {
            let args: Vec<String> = s.argv[1..].iter().map(|a| quote(a)).collect();
            let _ = writeln!(
                sh,
                "    {w}:{k}) exec \"$DSRNET\" {} ;; # {}",
                args.join(" "),
                s.id
            );
        }
    }
    sh.push_str(
        "    *) echo \"no step at wave $2, index $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;\n  esac\nfi\n\n\
         script=$(readlink -f \"$0\")\nprev=\"\"\n",
    );
    for w in 0..n_waves {
        let members: Vec<&PlannedStep> = steps
            .iter()
            .zip(&wave)
            .filter(|(_, &x)| x == w)
            .map(|(s, _)| s)
            .collect();
        let cpus = members.iter().map(|s| s.num_cpus).max().unwrap_or(1);
        let _ = writeln!(
            sh,
            "# wave {w}: {}\nprev=$(sbatch --parsable --requeue --job-name=dsrnet-wave{w} \
             --array=0-{} --cpus-per-task={cpus} ${{prev:+--dependency=afterok:$prev}} \
             ${{SBATCH_FLAGS:-}} --wrap=\"bash $script step {w}\")\necho \"wave {w}: job $prev\"",
            members
                .iter()
                .map(|s| s.id.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            members.len() - 1
        );
    }
    sh
}

#[cfg(test)]
mod tests {
    use super::*;

    fn step(id: &str, deps: &[&str]) -> PlannedStep {
        PlannedStep {
            id: id.into(),
            name: id.into(),
            kind: "train",
            argv: vec![
                "dsrnet".into(),
                "pipeline".into(),
                "--step".into(),
                id.into(),
            ],
            deps: deps.iter().map(|d| d.to_string()).collect(),
            num_cpus: 2,
            inputs: vec![],
            outputs: vec![],
        }
    }

    #[test]
    fn a_wave_starts_after_every_dependency_of_its_steps() {
        let steps = [
            step("teacher", &[]),
            step("distill", &["teacher"]),
            step("t8", &["teacher"]),
            step("t16", &["t8"]),
            step("s8", &[]),
            step("report", &["teacher", "distill", "t8", "t16", "s8"]),
        ];
        assert_eq!(waves(&steps), [0, 1, 1, 2, 0, 3]);
        let sh = slurm_script(&steps);
        assert!(
            sh.contains("1:1) exec \"$DSRNET\" 'pipeline' '--step' 't8' ;;"),
            "{sh}"
        );
        assert!(sh.contains("--array=0-1 --cpus-per-task=2"), "{sh}");
        assert_eq!(sh.matches("sbatch --parsable").count(), 4);
        assert_eq!(quote("it's"), r"'it'\''s'");
    }
}
