//! `dsrnet.evaluate`: the benchmark metrics (Wilson 95 % intervals) of any controller.
//!
//! Three kinds of controller, all flown on the evaluation seeds `first_seed ..
//! first_seed + episodes` exactly as `dsrnet eval` flies them:
//! - a `dsrnet.Policy`: `Model::decide` per UAV on the raw observations (the Rust path),
//!   with `guard=True` followed by the runtime's boundary guard, as `dsrnet eval --guard`;
//! - `"orca"` or `"straight"`: the sim's baselines;
//! - a Python callable `f(obs_batch) -> actions`: called once per step with the batch of
//!   the flying UAVs (UAV order), its actions flown through `Env::step`.

use dsrnet_runtime::{Action, ActionSet};
use dsrnet_sim::baselines::Baseline;
use dsrnet_sim::{
    evaluate_seeds, DiscreteController, Env, EpisodeStats, Metrics, MetricsAccumulator, Proportion,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::env::{action_set, build_env, feature_batch, read_actions, scenario_config};
use crate::policy::PyPolicy;

fn proportion<'py>(py: Python<'py>, p: &Proportion) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("value", p.value)?;
    d.set_item("low", p.low)?;
    d.set_item("high", p.high)?;
    d.set_item("successes", p.successes)?;
    d.set_item("trials", p.trials)?;
    Ok(d)
}

/// [`Metrics`] as a dict, with the `dsrnet eval` CSV row (`scenario,` + `Metrics::csv_row`).
fn metrics_dict<'py>(
    py: Python<'py>,
    m: &Metrics,
    name: &str,
    scenario: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("controller", name)?;
    d.set_item("scenario", scenario)?;
    d.set_item("n_uavs", m.n_uavs)?;
    d.set_item("episodes", m.episodes)?;
    for (key, p) in [
        ("uav_uav_safe", &m.uav_uav_safe),
        ("uav_obstacle_safe", &m.uav_obstacle_safe),
        ("success", &m.success),
        ("episode_success", &m.episode_success),
        ("arrived", &m.arrived),
        ("timeout", &m.timeout),
    ] {
        d.set_item(key, proportion(py, p)?)?;
    }
    d.set_item("mean_time_to_goal_s", m.mean_time_to_goal_s)?;
    d.set_item("mean_min_separation_m", m.mean_min_separation_m)?;
    d.set_item("min_separation_m", m.min_separation_m)?;
    d.set_item("csv_row", format!("{scenario},{}", m.csv_row(name)))?;
    Ok(d)
}

/// Flies a Python callable: once per step it gets the flying UAVs' batch and returns their
/// actions; everything else is `run_episode`'s loop.
fn evaluate_callable(
    f: &Bound<'_, PyAny>,
    env: &mut Env,
    seeds: std::ops::Range<u64>,
    set: ActionSet,
) -> PyResult<Metrics> {
    let py = f.py();
    let n = env.n_uavs();
    let mut acc = MetricsAccumulator::new(n);
    let mut actions = vec![Action::Hover; n];
    for seed in seeds {
        env.reset(seed);
        while !env.is_done() {
            let flying: Vec<usize> = (0..n).filter(|&i| env.alive()[i]).collect();
            let batch = feature_batch(py, env, flying.iter().copied())?;
            let chosen = read_actions(&f.call1((batch,))?, flying.len(), set).map_err(|e| {
                PyValueError::new_err(format!(
                    "the controller's answer for {} flying UAVs at step {} of seed {seed}: {e}",
                    flying.len(),
                    env.step_count()
                ))
            })?;
            actions.iter_mut().for_each(|a| *a = Action::Hover);
            for (&i, a) in flying.iter().zip(chosen) {
                actions[i] = a;
            }
            env.step(&actions);
        }
        acc.add(&EpisodeStats::from_env(env));
    }
    Ok(acc.finish())
}

/// Evaluates `controller` (a `Policy`, `"orca"`, `"straight"` or a callable) at `n_uavs`
/// UAVs over `episodes` seeds from `first_seed`; returns the metrics dict. A callable's
/// answers are actions of `action_set` (default 1; a policy flies its own set, which
/// `action_set` must then be if given). `guard` flies a policy's decisions through the
/// runtime's boundary guard for the scenario's dynamics (a policy only).
#[pyfunction]
#[pyo3(signature = (controller, n_uavs, episodes, scenario = "pathway-v1", first_seed = 0, name = None, action_set = None, guard = false))]
#[allow(clippy::too_many_arguments)] // Python keyword arguments, not a Rust API
pub fn evaluate<'py>(
    py: Python<'py>,
    controller: &Bound<'py, PyAny>,
    n_uavs: usize,
    episodes: u64,
    scenario: &str,
    first_seed: u64,
    name: Option<String>,
    action_set: Option<u16>,
    guard: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let set = action_set.map(self::action_set).transpose()?;
    let is_policy = controller.extract::<PyRef<'_, PyPolicy>>().is_ok();
    if guard && !is_policy {
        return Err(PyValueError::new_err(
            "guard=True guards a dsrnet.Policy's decisions; the controller is not one",
        ));
    }
    if episodes == 0 {
        return Err(PyValueError::new_err("episodes must be at least 1"));
    }
    let config = scenario_config(scenario)?;
    let mut env = build_env(scenario, n_uavs)?;
    let seeds = first_seed
        ..first_seed.checked_add(episodes).ok_or_else(|| {
            PyValueError::new_err("first_seed + episodes overflows the seed range")
        })?;
    let sim_err = |e: dsrnet_sim::SimError| PyValueError::new_err(e.to_string());
    let (metrics, default_name) =
        if let Ok(mut policy) = controller.extract::<PyRefMut<'_, PyPolicy>>() {
            let p = &mut *policy;
            let own = p.model.action_set();
            if set.is_some_and(|s| s != own) {
                return Err(PyValueError::new_err(format!(
                    "action_set: expected the policy's, {own}, found {}",
                    set.map_or(0, |s| s.version())
                )));
            }
            let (model, scratch) = (&p.model, &mut p.scratch);
            let boundary = guard.then(|| config.boundary_guard());
            let mut ctl = DiscreteController::new(|obs: &dsrnet_runtime::Observation<'_>| {
                let d = model.decide(obs, scratch);
                match &boundary {
                    Some(g) => g.choose(&d, &obs.own).action,
                    None => d.action,
                }
            });
            let m = evaluate_seeds(&mut ctl, &config, n_uavs, seeds, |_| {}).map_err(sim_err)?;
            let label = if guard { "policy+guard" } else { "policy" };
            (m, label.to_string())
        } else if let Ok(label) = controller.extract::<String>() {
            let baseline = Baseline::ALL
                .into_iter()
                .find(|b| b.name() == label)
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "unknown baseline '{label}'; the baselines are 'straight' and 'orca'"
                    ))
                })?;
            let mut ctl = baseline.controller();
            let m = evaluate_seeds(&mut ctl, &config, n_uavs, seeds, |_| {}).map_err(sim_err)?;
            (m, label)
        } else if controller.is_callable() {
            (
                evaluate_callable(controller, &mut env, seeds, set.unwrap_or_default())?,
                "callable".to_string(),
            )
        } else {
            return Err(PyTypeError::new_err(
                "controller must be a dsrnet.Policy, 'orca', 'straight' or a callable \
             obs_batch -> actions",
            ));
        };
    metrics_dict(py, &metrics, &name.unwrap_or(default_name), scenario)
}
