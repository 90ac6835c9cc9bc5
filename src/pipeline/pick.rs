//! The `[pick_teacher]` step: which fine-tuned transfer run ships as `models/teacher.dsr`,
//! chosen on validation seeds only.
//!
//! The candidates are every transfer run at the curriculum's last size, each twice: its best
//! validation snapshot (`best.dsr`) and its final state (`model.dsr`). Each flies the same
//! validation episodes (seeds from [`FIRST_VALIDATION_SEED`]) at every size of the pick, and
//!
//! ```text
//! pick = argmax over candidates c of  mean over N ∈ uavs of success(c, N)
//! ```
//!
//! with ties going to the earlier candidate (lower seed, then best before final). The step
//! writes `pick/metrics.csv` (every candidate at every size, with intervals), `pick/pick.json`
//! (the decision, read back by the cards and the report) and copies the pick to
//! `models/teacher.dsr` last, which marks the step done.

use std::path::Path;
use std::time::Instant;

use anyhow::Context;
use dsrnet_sim::ScenarioConfig;
use dsrnet_trainer::best::BEST_MODEL_FILE;
use dsrnet_trainer::env::FIRST_VALIDATION_SEED;
use dsrnet_trainer::progress::Silent;
use dsrnet_trainer::train::MODEL_FILE;
use serde::{Deserialize, Serialize};

use super::config::PickTeacher;
use super::dag::{pick_dir, teacher_model};
use super::runs::RunSpec;
use crate::benchmark::{self, Benchmark};

/// The decision file in the pick's folder.
pub const PICK_FILE: &str = "pick.json";

/// Which state of a run a candidate is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Snapshot {
    /// `best.dsr`: the run's best validation snapshot.
    Best,
    /// `model.dsr`: the run's final state.
    Final,
}

impl Snapshot {
    /// The file of this state in a run directory.
    pub fn file(self) -> &'static str {
        match self {
            Snapshot::Best => BEST_MODEL_FILE,
            Snapshot::Final => MODEL_FILE,
        }
    }

    /// How the report and the cards name it.
    pub fn describe(self) -> &'static str {
        match self {
            Snapshot::Best => "best validation snapshot",
            Snapshot::Final => "final state",
        }
    }
}

/// One candidate's validation figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Its run directory's name (`transfer_n16_seed1`).
    pub run: String,
    /// Which of the run's states.
    pub snapshot: Snapshot,
    /// Success with its Wilson 95 % interval per size, in the pick's size order:
    /// (N, success, low, high).
    pub success: Vec<(usize, f64, f64, f64)>,
    /// Mean success over the sizes: what the pick maximises.
    pub mean_success: f64,
}

/// What the pick step decided, as `pick/pick.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PickRecord {
    /// Swarm sizes flown.
    pub uavs: Vec<usize>,
    /// Episodes per candidate and size.
    pub episodes: u64,
    /// The first validation seed.
    pub first_seed: u64,
    /// Every candidate, in the tie order.
    pub candidates: Vec<Candidate>,
    /// Index of the pick in `candidates`.
    pub picked: usize,
}

impl PickRecord {
    /// The picked candidate.
    pub fn pick(&self) -> &Candidate {
        &self.candidates[self.picked]
    }

    /// Reads `out/pick/pick.json`.
    pub fn load(out: &Path) -> anyhow::Result<PickRecord> {
        let path = pick_dir(out).join(PICK_FILE);
        let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_slice(&bytes)
            .with_context(|| format!("{} is not a pick record", path.display()))
    }
}

/// Index of the candidate with the highest mean success, the earliest among equals (`None`
/// without candidates).
pub fn choose(candidates: &[Candidate]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (i, c) in candidates.iter().enumerate() {
        if best.is_none_or(|b| c.mean_success > candidates[b].mean_success) {
            best = Some(i);
        }
    }
    best
}

/// Runs the pick over `runs` (the last size's transfer runs); its wall time in seconds, or
/// `None` when `models/teacher.dsr` is already there.
pub fn run(rule: &PickTeacher, out: &Path, runs: &[RunSpec]) -> anyhow::Result<Option<f64>> {
    let shipped = teacher_model(out);
    if shipped.exists() {
        return Ok(None);
    }
    let t0 = Instant::now();
    let mut slots = Vec::new();
    let mut contenders = Vec::new();
    for spec in runs {
        let run = spec
            .dir
            .file_name()
            .map_or_else(|| spec.name.clone(), |s| s.to_string_lossy().into_owned());
        for snapshot in [Snapshot::Best, Snapshot::Final] {
            let path = spec.dir.join(snapshot.file());
            let name = format!("{run}/{}", snapshot.file().trim_end_matches(".dsr"));
            contenders.push(benchmark::model_contender(name, &path)?);
            slots.push((run.clone(), snapshot, path));
        }
    }
    let plan = Benchmark {
        scenario: ScenarioConfig::pathway_v1(),
        uavs: rule.uavs.clone(),
        episodes: rule.episodes,
        first_seed: FIRST_VALIDATION_SEED,
        out: pick_dir(out),
        render: false,
        crashes: false,
    };
    let results = benchmark::run(&plan, &contenders, &Silent)?;
    let candidates: Vec<Candidate> = slots
        .iter()
        .zip(&contenders)
        .map(|((run, snapshot, _), c)| {
            let success: Vec<(usize, f64, f64, f64)> = results
                .iter()
                .filter(|(name, _)| *name == c.name)
                .map(|(_, m)| (m.n_uavs, m.success.value, m.success.low, m.success.high))
                .collect();
            let mean_success =
                success.iter().map(|s| s.1).sum::<f64>() / success.len().max(1) as f64;
            Candidate {
                run: run.clone(),
                snapshot: *snapshot,
                success,
                mean_success,
            }
        })
        .collect();
    let picked = choose(&candidates).context("the pick has no candidates")?;
    let record = PickRecord {
        uavs: rule.uavs.clone(),
        episodes: rule.episodes,
        first_seed: FIRST_VALIDATION_SEED,
        candidates,
        picked,
    };
    let path = pick_dir(out).join(PICK_FILE);
    std::fs::write(&path, serde_json::to_vec_pretty(&record)?)
        .with_context(|| format!("writing {}", path.display()))?;
    let from = &slots[picked].2;
    std::fs::copy(from, &shipped)
        .with_context(|| format!("copying {} to {}", from.display(), shipped.display()))?;
    Ok(Some(t0.elapsed().as_secs_f64()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cand(run: &str, snapshot: Snapshot, mean_success: f64) -> Candidate {
        Candidate {
            run: run.into(),
            snapshot,
            success: vec![],
            mean_success,
        }
    }

    #[test]
    fn the_highest_mean_wins_and_ties_go_to_the_earlier_candidate() {
        let c = [
            cand("s0", Snapshot::Best, 0.90),
            cand("s0", Snapshot::Final, 0.95),
            cand("s1", Snapshot::Best, 0.95),
            cand("s1", Snapshot::Final, 0.93),
        ];
        assert_eq!(choose(&c), Some(1));
        assert_eq!(choose(&c[2..]), Some(0));
        assert_eq!(choose(&[]), None);
    }

    #[test]
    fn a_record_survives_its_file_and_a_corrupt_one_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::create_dir_all(pick_dir(dir.path())).unwrap();
        let record = PickRecord {
            uavs: vec![16, 32],
            episodes: 500,
            first_seed: FIRST_VALIDATION_SEED,
            candidates: vec![Candidate {
                run: "transfer_n16_seed0".into(),
                snapshot: Snapshot::Best,
                success: vec![(16, 0.9, 0.89, 0.91), (32, 0.8, 0.79, 0.81)],
                mean_success: 0.85,
            }],
            picked: 0,
        };
        let path = pick_dir(dir.path()).join(PICK_FILE);
        std::fs::write(&path, serde_json::to_vec(&record).unwrap()).unwrap();
        assert_eq!(PickRecord::load(dir.path()).unwrap(), record);
        std::fs::write(&path, b"{\"uavs\": [16").unwrap();
        let err = PickRecord::load(dir.path()).unwrap_err();
        assert!(format!("{err:#}").contains("not a pick record"), "{err:#}");
    }
}
