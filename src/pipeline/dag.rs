//! The pipeline's work as a graph of steps, one definition for every executor: the local
//! one ([`super::runs::run_all`] on threads) and the planned one (`--plan` writes the graph,
//! another engine runs each step as `dsrnet pipeline --step <id>`, `--report-only` merges).
//!
//! ```text
//! teacher ──┬── distill
//!           └── transfer n1 seed s ── transfer n2 seed s ── …     (one chain per seed)
//! scratch n seed s                                                  (no dependencies)
//! ```
//!
//! With `[pick_teacher]` the distillation waits instead for the pick, which waits for every
//! transfer run at the last size and writes `models/teacher.dsr`:
//!
//! ```text
//! transfer n_last seed 0, 1, … ── pick_teacher ── distill
//! ```
//!
//! List order is the local executor's priority: the teacher first, the distillation as soon
//! as the teacher is done, transfer chains before scratch runs (they are the longest paths).
//! The benchmark evaluation and the report follow every step (`--report-only`).

use std::path::{Path, PathBuf};

use super::runs::RunSpec;
use super::Plan;

/// One step of the pipeline.
#[derive(Clone, Debug)]
pub struct Step<'a> {
    /// Stable id, also the argument of `--step`: the run directory's name (`teacher_n4`,
    /// `transfer_n8_seed0`, `scratch_n8_seed0`) or `distill`.
    pub id: String,
    /// Display name, the key of the step's wall time in `task_times.json` and the report.
    pub name: String,
    /// What it does.
    pub work: Work<'a>,
    /// Indices of the steps it needs first.
    pub deps: Vec<usize>,
}

/// What a step does.
#[derive(Clone, Copy, Debug)]
pub enum Work<'a> {
    /// The teacher's training run; its best snapshot becomes `models/teacher.dsr` when it
    /// `ships` (no `[pick_teacher]`).
    Teacher {
        /// The run.
        spec: &'a RunSpec,
        /// Whether its best snapshot is the shipped teacher.
        ships: bool,
    },
    /// A transfer or scratch run of the study.
    Train(&'a RunSpec),
    /// The choice of `models/teacher.dsr` among these transfer runs' best and final states
    /// on validation seeds (`[pick_teacher]`).
    Pick(&'a [RunSpec]),
    /// The distillation of `models/teacher.dsr` into `models/student.dsr`.
    Distill,
}

/// The pick's folder in a report folder: its validation table and decision.
pub fn pick_dir(out: &Path) -> PathBuf {
    out.join("pick")
}

/// The shipped teacher in a report folder.
pub fn teacher_model(out: &Path) -> PathBuf {
    out.join("models/teacher.dsr")
}

/// The shipped student in a report folder.
pub fn student_model(out: &Path) -> PathBuf {
    out.join("models/student.dsr")
}

/// The distillation's run directory in a report folder.
pub fn distill_dir(out: &Path) -> PathBuf {
    out.join("distill")
}

fn id_of(spec: &RunSpec) -> String {
    spec.dir
        .file_name()
        .map_or_else(|| spec.name.clone(), |s| s.to_string_lossy().into_owned())
}

/// The id of the pick step.
pub const PICK_STEP: &str = "pick_teacher";

/// The steps of `plan`, in priority order; with `pick` the shipped teacher is picked among
/// the last size's transfer runs (and the plan must have a transfer size).
pub fn steps(plan: &Plan, pick: bool) -> Vec<Step<'_>> {
    let distill = |dep: usize| Step {
        id: "distill".into(),
        name: "distill".into(),
        work: Work::Distill,
        deps: vec![dep],
    };
    let mut steps = vec![Step {
        id: id_of(&plan.teacher),
        name: plan.teacher.name.clone(),
        work: Work::Teacher {
            spec: &plan.teacher,
            ships: !pick,
        },
        deps: vec![],
    }];
    if !pick {
        steps.push(distill(0));
    }
    // A transfer run depends on the run whose best snapshot it starts from.
    let mut index_of_dir = std::collections::HashMap::new();
    index_of_dir.insert(plan.teacher.dir.as_path(), 0);
    for (_, _, transfer, _) in &plan.study {
        for spec in transfer {
            let source = spec.from.as_deref().and_then(Path::parent);
            let deps = match source.and_then(|d| index_of_dir.get(d)) {
                Some(&i) => vec![i],
                None => vec![0],
            };
            index_of_dir.insert(spec.dir.as_path(), steps.len());
            steps.push(Step {
                id: id_of(spec),
                name: spec.name.clone(),
                work: Work::Train(spec),
                deps,
            });
        }
    }
    if let Some((_, _, last, _)) = plan.study.last().filter(|_| pick) {
        let deps = last
            .iter()
            .map(|spec| index_of_dir[spec.dir.as_path()])
            .collect();
        steps.push(Step {
            id: PICK_STEP.into(),
            name: "pick teacher".into(),
            work: Work::Pick(last),
            deps,
        });
        // The distillation reads what the pick writes; it stays after its dependency, so the
        // list remains a topological order (slurm.sh submits in list order).
        steps.push(distill(steps.len() - 1));
    }
    for (_, _, _, scratch) in &plan.study {
        for spec in scratch {
            steps.push(Step {
                id: id_of(spec),
                name: spec.name.clone(),
                work: Work::Train(spec),
                deps: vec![],
            });
        }
    }
    steps
}

impl Step<'_> {
    /// Files and folders the step reads (besides the pipeline config).
    pub fn inputs(&self, out: &Path) -> Vec<PathBuf> {
        match self.work {
            Work::Teacher { spec, .. } | Work::Train(spec) => spec.from.iter().cloned().collect(),
            Work::Pick(runs) => runs.iter().map(|r| r.dir.clone()).collect(),
            Work::Distill => vec![teacher_model(out)],
        }
    }

    /// Files and folders the step writes.
    pub fn outputs(&self, out: &Path) -> Vec<PathBuf> {
        match self.work {
            Work::Teacher { spec, ships: true } => vec![spec.dir.clone(), teacher_model(out)],
            Work::Teacher { spec, ships: false } | Work::Train(spec) => vec![spec.dir.clone()],
            Work::Pick(_) => vec![pick_dir(out), teacher_model(out)],
            Work::Distill => vec![distill_dir(out), student_model(out)],
        }
    }

    /// The file whose presence means the step has finished.
    pub fn done_marker(&self, out: &Path) -> PathBuf {
        match self.work {
            Work::Teacher { ships: true, .. } | Work::Pick(_) => teacher_model(out),
            Work::Teacher { spec, ships: false } | Work::Train(spec) => {
                spec.dir.join(dsrnet_trainer::train::MODEL_FILE)
            }
            Work::Distill => student_model(out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::{config, plan, PipelineConfig};

    #[test]
    fn transfer_chains_follow_their_seed_and_scratch_runs_wait_for_nothing() {
        let cfg = PipelineConfig::from_toml_str(config::QUICK_TOML).unwrap();
        let p = plan(&cfg, Path::new("out")).unwrap();
        let steps = steps(&p, false);
        let ids: Vec<&str> = steps.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "teacher_n2",
                "distill",
                "transfer_n3_seed0",
                "transfer_n3_seed1",
                "transfer_n4_seed0",
                "scratch_n3_seed0",
                "scratch_n3_seed1",
                "scratch_n4_seed0"
            ]
        );
        let deps = |id: &str| {
            let s = steps.iter().find(|s| s.id == id).unwrap();
            s.deps
                .iter()
                .map(|&d| steps[d].id.as_str())
                .collect::<Vec<_>>()
        };
        assert_eq!(deps("distill"), ["teacher_n2"]);
        assert_eq!(deps("transfer_n3_seed1"), ["teacher_n2"]);
        assert_eq!(deps("transfer_n4_seed0"), ["transfer_n3_seed0"]);
        assert!(deps("scratch_n4_seed0").is_empty());
        // Every dependency comes earlier in the list: the list is a topological order.
        for (i, s) in steps.iter().enumerate() {
            assert!(s.deps.iter().all(|&d| d < i), "{}", s.id);
        }
        assert_eq!(
            steps[4].inputs(Path::new("out")),
            [Path::new("out/runs/transfer_n3_seed0/best.bin")]
        );
    }

    #[test]
    fn a_picked_teacher_waits_for_the_last_size_and_the_distillation_for_the_pick() {
        let mut cfg = PipelineConfig::from_toml_str(config::QUICK_TOML).unwrap();
        cfg.transfer.scratch = false;
        cfg.pick_teacher = Some(config::PickTeacher {
            uavs: vec![4],
            episodes: 2,
        });
        let p = plan(&cfg, Path::new("out")).unwrap();
        let steps = steps(&p, true);
        let ids: Vec<&str> = steps.iter().map(|s| s.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "teacher_n2",
                "transfer_n3_seed0",
                "transfer_n3_seed1",
                "transfer_n4_seed0",
                PICK_STEP,
                "distill"
            ]
        );
        assert_eq!(steps[4].deps, [3]);
        assert_eq!(steps[5].deps, [4]);
        for (i, s) in steps.iter().enumerate() {
            assert!(s.deps.iter().all(|&d| d < i), "{}", s.id);
        }
        // The teacher run no longer writes the shipped teacher; the pick does.
        let out = Path::new("out");
        assert_eq!(
            steps[0].done_marker(out),
            Path::new("out/runs/teacher_n2/model.dsr")
        );
        assert!(!steps[0].outputs(out).contains(&teacher_model(out)));
        assert_eq!(steps[4].done_marker(out), teacher_model(out));
    }
}
