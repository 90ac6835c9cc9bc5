//! Evaluating a `.dsr` policy exactly as it flies: every UAV decides through the runtime's
//! `Model::decide` on its own observation, on the evaluation seeds `0..E`.

use dsrnet_runtime::{Action, Model, Observation, Scratch};
use dsrnet_sim::{evaluate_seeds, DiscreteController, Metrics, ScenarioConfig};

/// The benchmark metrics of the model in `bytes` at `n_uavs` over seeds `0..episodes`;
/// `on_episode` is called after each episode (progress).
pub fn evaluate_dsr(
    bytes: &[u8],
    scenario: &ScenarioConfig,
    n_uavs: usize,
    episodes: u64,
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
        0..episodes,
        |_| on_episode(),
    )?)
}
