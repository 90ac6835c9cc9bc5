//! Evaluating a `.dsr` policy exactly as it flies: every UAV decides through the runtime's
//! `Model::decide` on its own observation.

use std::ops::Range;

use dsrnet_runtime::{Action, Model, Observation, Scratch};
use dsrnet_sim::{evaluate_seeds, DiscreteController, Metrics, ScenarioConfig};

/// Student success over teacher success (`None` when the teacher never succeeds).
pub fn ratio(student: &Metrics, teacher: &Metrics) -> Option<f64> {
    (teacher.success.value > 0.0).then(|| student.success.value / teacher.success.value)
}

/// The benchmark metrics of the model in `bytes` at `n_uavs` over the evaluation seeds
/// `0..episodes`; `on_episode` is called after each episode (progress).
pub fn evaluate_dsr(
    bytes: &[u8],
    scenario: &ScenarioConfig,
    n_uavs: usize,
    episodes: u64,
    on_episode: impl FnMut(),
) -> anyhow::Result<Metrics> {
    evaluate_dsr_seeds(bytes, scenario, n_uavs, 0..episodes, on_episode)
}

/// [`evaluate_dsr`] over any seed range (validation worlds for model selection).
pub fn evaluate_dsr_seeds(
    bytes: &[u8],
    scenario: &ScenarioConfig,
    n_uavs: usize,
    seeds: Range<u64>,
    mut on_episode: impl FnMut(),
) -> anyhow::Result<Metrics> {
    let model = Model::from_bytes_owned(bytes).map_err(|e| anyhow::anyhow!("{e}"))?;
    let mut scratch = Box::new(Scratch::new());
    let policy = move |obs: &Observation<'_>| -> Action { model.decide(obs, &mut scratch).action };
    let mut controller = DiscreteController::new(policy);
    Ok(evaluate_seeds(
        &mut controller,
        scenario,
        n_uavs,
        seeds,
        |_| on_episode(),
    )?)
}
