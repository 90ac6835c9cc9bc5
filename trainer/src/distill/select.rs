//! Choosing the shipped student among candidates (the DAgger student, the final fit) on
//! validation worlds: seeds from [`FIRST_VALIDATION_SEED`], never the benchmark's `0..E`, so
//! the choice cannot tune on the numbers that are reported.

use dsrnet_sim::ScenarioConfig;

use super::eval::evaluate_dsr_seeds;
use crate::controller::argmax;
use crate::env::FIRST_VALIDATION_SEED;

/// Validation success of the teacher and of every candidate at one swarm size.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectionRow {
    /// Swarm size.
    pub n_uavs: usize,
    /// The teacher's success on the validation worlds.
    pub teacher: f64,
    /// Each candidate's success, in candidate order.
    pub candidates: Vec<f64>,
}

/// The outcome of a selection.
#[derive(Clone, Debug, PartialEq)]
pub struct Selection {
    /// Candidate names, in order (e.g. "dagger", "final fit (kl)").
    pub names: Vec<String>,
    /// Validation episodes per swarm size.
    pub episodes: u64,
    /// One row per swarm size.
    pub rows: Vec<SelectionRow>,
    /// Each candidate's score: its worst success ratio to the teacher over the sizes.
    pub scores: Vec<f64>,
    /// Index of the chosen candidate.
    pub chosen: usize,
}

/// The worst success ratio to the teacher over the rows for candidate `c`; sizes where the
/// teacher never succeeds carry no information and are skipped (0 when every size is).
pub fn worst_ratio(rows: &[SelectionRow], c: usize) -> f64 {
    rows.iter()
        .filter(|r| r.teacher > 0.0)
        .map(|r| r.candidates[c] / r.teacher)
        .reduce(f64::min)
        .unwrap_or(0.0)
}

/// Flies the teacher and every candidate (`.dsr` bytes) on `episodes` validation worlds at
/// every size in `uavs`, through the runtime, and chooses the candidate with the best worst
/// ratio. `tick` is called after every episode (progress).
pub fn select(
    teacher: &[u8],
    candidates: &[(String, Vec<u8>)],
    scenario: &ScenarioConfig,
    uavs: &[usize],
    episodes: u64,
    mut tick: impl FnMut(),
) -> anyhow::Result<Selection> {
    let seeds = FIRST_VALIDATION_SEED..FIRST_VALIDATION_SEED + episodes;
    let mut rows = Vec::with_capacity(uavs.len());
    for &n in uavs {
        let teacher_m = evaluate_dsr_seeds(teacher, scenario, n, seeds.clone(), &mut tick)?;
        let mut success = Vec::with_capacity(candidates.len());
        for (_, bytes) in candidates {
            let m = evaluate_dsr_seeds(bytes, scenario, n, seeds.clone(), &mut tick)?;
            success.push(m.success.value);
        }
        rows.push(SelectionRow {
            n_uavs: n,
            teacher: teacher_m.success.value,
            candidates: success,
        });
    }
    let scores: Vec<f64> = (0..candidates.len())
        .map(|c| worst_ratio(&rows, c))
        .collect();
    Ok(Selection {
        names: candidates.iter().map(|(name, _)| name.clone()).collect(),
        episodes,
        // The highest score; the earliest candidate (the DAgger student) wins a tie.
        chosen: argmax(&scores),
        rows,
        scores,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(n_uavs: usize, teacher: f64, candidates: &[f64]) -> SelectionRow {
        SelectionRow {
            n_uavs,
            teacher,
            candidates: candidates.to_vec(),
        }
    }

    #[test]
    fn worst_ratio_takes_the_minimum_and_skips_sizes_the_teacher_never_solves() {
        let rows = [
            row(2, 1.0, &[0.99, 0.95]),
            row(8, 0.8, &[0.72, 0.8]),
            row(32, 0.0, &[0.0, 0.3]),
        ];
        assert!((worst_ratio(&rows, 0) - 0.9).abs() < 1e-12);
        assert!((worst_ratio(&rows, 1) - 0.95).abs() < 1e-12);
        assert_eq!(worst_ratio(&[row(4, 0.0, &[0.5])], 0), 0.0);
    }

    #[test]
    fn the_choice_prefers_the_higher_score_and_the_first_on_a_tie() {
        assert_eq!(argmax(&[0.9, 0.95]), 1);
        assert_eq!(argmax(&[0.95, 0.95]), 0);
        assert_eq!(argmax(&[0.97, 0.95, 0.96]), 0);
    }
}
