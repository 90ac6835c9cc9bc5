//! `_dsrnet.Env`: the sim's [`Env`] seen from Python, arrays in and out.
//!
//! `dsrnet.PathwayEnv` (Python) builds the PettingZoo API on top: agents, spaces, dicts.
//! This layer only moves data: actions through [`Env::step`] (so through
//! `Action::velocity_command`, as on the UAV), observations through the runtime's
//! `featurize`, and the sim's per-UAV events, global state and renders back.

use dsrnet_runtime::{featurize, Action, ActionSet, EntityKind, Features};
use dsrnet_sim::render::Trajectory;
use dsrnet_sim::{
    Env, EpisodeStats, Preset, ScenarioConfig, UavEvent, UavOutcome, UavStatus, GLOBAL_STATE_DIM,
};
use numpy::prelude::*;
use numpy::{PyArray1, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::batch::FeatureBatch;

/// A named per-UAV yes/no read off a sim record, returned as one bool array per name.
type Flag<T> = (&'static str, fn(&T) -> bool);

/// The config of the scenario called `name`: the sim's presets ([`Preset`]), the one
/// place names are defined.
pub fn scenario_config(name: &str) -> PyResult<ScenarioConfig> {
    Preset::from_name(name).map(Preset::config).ok_or_else(|| {
        PyValueError::new_err(format!(
            "unknown scenario '{name}'; supported scenarios are {}",
            Preset::names()
        ))
    })
}

/// A sim env for `n_uavs` UAVs, the sim's error as a `ValueError`.
pub fn build_env(scenario: &str, n_uavs: usize) -> PyResult<Env> {
    Env::new(scenario_config(scenario)?, n_uavs).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The featurized observations of UAVs `indices`, as a batch dict.
pub fn feature_batch<'py>(
    py: Python<'py>,
    env: &Env,
    indices: impl ExactSizeIterator<Item = usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut batch = FeatureBatch::with_capacity(indices.len());
    let mut f = Features::default();
    for i in indices {
        featurize(&env.observation(i), &mut f).map_err(|reason| {
            PyRuntimeError::new_err(format!(
                "UAV {i}'s observation cannot be featurized: {reason}"
            ))
        })?;
        batch.push(&f);
    }
    batch.into_dict(py)
}

/// The action set a Python caller names by its version (`1` or `2`), or a `ValueError`.
pub fn action_set(version: u16) -> PyResult<ActionSet> {
    ActionSet::try_from(version).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// `actions` (any integer sequence) as one [`Action`] of `set` per UAV, checked.
pub fn read_actions(actions: &Bound<'_, PyAny>, n: usize, set: ActionSet) -> PyResult<Vec<Action>> {
    let py = actions.py();
    let arr = py
        .import("numpy")?
        .call_method1("ascontiguousarray", (actions, "int64"))
        .map_err(|e| PyValueError::new_err(format!("actions must be integers: {e}")))?;
    let arr: PyReadonlyArray1<'_, i64> = arr.extract().map_err(|_| {
        PyValueError::new_err(format!("actions must be a 1-D array of {n} integers"))
    })?;
    let values = arr
        .as_slice()
        .map_err(|e| PyValueError::new_err(format!("actions: {e}")))?;
    if values.len() != n {
        return Err(PyValueError::new_err(format!(
            "got {} actions for {n} UAVs; one action per UAV is required",
            values.len()
        )));
    }
    values
        .iter()
        .enumerate()
        .map(|(i, &a)| {
            usize::try_from(a)
                .ok()
                .and_then(|a| set.action(a))
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "action {a} of UAV {i} is outside 0..{} (action set {set})",
                        set.len()
                    ))
                })
        })
        .collect()
}

/// The `pathway` world with `n_uavs` UAVs (`_dsrnet.Env`).
#[pyclass(module = "dsrnet._dsrnet", name = "Env")]
#[derive(Debug)]
pub struct PyEnv {
    env: Env,
    scenario: String,
    /// The episode so far, when recording (for `render`).
    trajectory: Option<Trajectory>,
    record: bool,
    /// The actions `step` accepts.
    action_set: ActionSet,
}

#[pymethods]
impl PyEnv {
    /// Builds the world (seed 0); `record` keeps every frame for `render_svg` / `render_json`;
    /// `step` takes actions of `action_set` (1: 9 actions, 2: 17 with the half-speed ones).
    #[new]
    #[pyo3(signature = (n_uavs, scenario = "pathway-v1", record = false, action_set = 1))]
    fn new(n_uavs: usize, scenario: &str, record: bool, action_set: u16) -> PyResult<Self> {
        let action_set = self::action_set(action_set)?;
        let env = build_env(scenario, n_uavs)?;
        let trajectory = record.then(|| {
            let mut t = Trajectory::new(&env);
            t.record(&env);
            t
        });
        Ok(PyEnv {
            env,
            scenario: scenario.to_string(),
            trajectory,
            record,
            action_set,
        })
    }

    /// Starts the episode of `seed` (the same seed gives the same world as in Rust).
    fn reset(&mut self, seed: u64) {
        self.env.reset(seed);
        if self.record {
            let mut t = Trajectory::new(&self.env);
            t.record(&self.env);
            self.trajectory = Some(t);
        }
    }

    /// One step with one discrete action per UAV (ignored for UAVs not flying). Returns the
    /// per-UAV `rewards`, `arrived`, `uav_collision`, `obstacle_collision` arrays and
    /// `team_reward`, `done`, `timed_out`.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let actions = read_actions(actions, self.env.n_uavs(), self.action_set)?;
        let out = self.env.step(&actions);
        if let Some(t) = &mut self.trajectory {
            t.record(&self.env);
        }
        let d = PyDict::new(py);
        let events = &out.events;
        d.set_item(
            "rewards",
            PyArray1::from_iter(py, events.iter().map(|e| e.reward)),
        )?;
        let flags: [Flag<UavEvent>; 3] = [
            ("arrived", |e| e.arrived),
            ("uav_collision", |e| e.uav_collision),
            ("obstacle_collision", |e| e.obstacle_collision),
        ];
        for (key, flag) in flags {
            d.set_item(key, PyArray1::from_iter(py, events.iter().map(flag)))?;
        }
        d.set_item("team_reward", out.team_reward)?;
        d.set_item("done", out.done)?;
        d.set_item("timed_out", out.timed_out)?;
        Ok(d)
    }

    /// Every UAV's featurized observation as a batch dict (`own`, `entities`, `kind`,
    /// `mask`), UAV order.
    fn features<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        feature_batch(py, &self.env, 0..self.env.n_uavs())
    }

    /// The raw sensed entities of every UAV, concatenated: `counts (N,)` and, per entity,
    /// `kind (M,)` (0 UAV, 1 obstacle), `rel_pos_m (M, 3)`, `rel_vel_mps (M, 3)`,
    /// `radius_m (M,)`; UAV `i`'s are rows `sum(counts[:i]) ..` of each.
    fn raw_entities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.env.n_uavs();
        let mut counts = Vec::with_capacity(n);
        let (mut kind, mut pos, mut vel, mut radius) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            let obs = self.env.observation(i);
            counts.push(obs.entities.len() as i64);
            for e in obs.entities {
                kind.push(i8::from(e.kind == EntityKind::Obstacle));
                pos.extend_from_slice(&e.rel_pos_m);
                vel.extend_from_slice(&e.rel_vel_mps);
                radius.push(e.radius_m);
            }
        }
        let m = kind.len();
        let d = PyDict::new(py);
        d.set_item("counts", PyArray1::from_vec(py, counts))?;
        d.set_item("kind", PyArray1::from_vec(py, kind))?;
        d.set_item("rel_pos_m", PyArray1::from_vec(py, pos).reshape([m, 3])?)?;
        d.set_item("rel_vel_mps", PyArray1::from_vec(py, vel).reshape([m, 3])?)?;
        d.set_item("radius_m", PyArray1::from_vec(py, radius))?;
        Ok(d)
    }

    /// Every UAV's raw own state: `vel_mps (N, 3)`, `goal_rel_m (N, 3)`,
    /// `wall_clearance_m (N, 6)`, `radius_m (N,)`.
    fn own_states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let n = self.env.n_uavs();
        let own: Vec<_> = (0..n).map(|i| self.env.own_state(i)).collect();
        let flat = |f: &dyn Fn(&dsrnet_runtime::OwnState) -> Vec<f32>| -> Vec<f32> {
            own.iter().flat_map(f).collect()
        };
        let d = PyDict::new(py);
        d.set_item(
            "vel_mps",
            PyArray1::from_vec(py, flat(&|o| o.vel_mps.to_vec())).reshape([n, 3])?,
        )?;
        d.set_item(
            "goal_rel_m",
            PyArray1::from_vec(py, flat(&|o| o.goal_rel_m.to_vec())).reshape([n, 3])?,
        )?;
        d.set_item(
            "wall_clearance_m",
            PyArray1::from_vec(py, flat(&|o| o.wall_clearance_m.to_vec())).reshape([n, 6])?,
        )?;
        d.set_item(
            "radius_m",
            PyArray1::from_vec(py, flat(&|o| vec![o.radius_m])),
        )?;
        Ok(d)
    }

    /// The mixer's global state, one row per UAV `(N, 10)` (`Env::global_state`).
    fn global_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let n = self.env.n_uavs();
        let flat: Vec<f32> = (0..n).flat_map(|i| self.env.global_state(i)).collect();
        Ok(PyArray1::from_vec(py, flat)
            .reshape([n, GLOBAL_STATE_DIM])?
            .into_any())
    }

    /// Which UAVs are flying `(N,)`.
    fn alive<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_slice(py, self.env.alive())
    }

    /// How the current episode went so far: `seed`, `steps`, `done`, `timed_out`, and per
    /// UAV `status` (`"flying"`, `"arrived"`, `"crashed"`), `uav_collision`,
    /// `obstacle_collision`, `time_to_goal_s` (NaN unless arrived), `intruder` (flies
    /// straight whatever its action, left out of the metrics), plus `min_separation_m`.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let stats = EpisodeStats::from_env(&self.env);
        // Every UAV, intruders included, so each array lines up with `status`.
        let u: Vec<UavOutcome> = (0..self.env.n_uavs())
            .map(|i| UavOutcome::from_env(&self.env, i))
            .collect();
        let d = PyDict::new(py);
        d.set_item("seed", stats.seed)?;
        d.set_item("steps", stats.steps)?;
        d.set_item("done", self.env.is_done())?;
        d.set_item("timed_out", self.env.timed_out())?;
        let status: Vec<&str> = self
            .env
            .records()
            .iter()
            .map(|r| match r.status {
                UavStatus::Flying => "flying",
                UavStatus::Arrived => "arrived",
                UavStatus::Crashed => "crashed",
            })
            .collect();
        d.set_item("status", status)?;
        d.set_item("intruder", PyArray1::from_slice(py, self.env.intruders()))?;
        let flags: [Flag<UavOutcome>; 2] = [
            ("uav_collision", |o| o.uav_collision),
            ("obstacle_collision", |o| o.obstacle_collision),
        ];
        for (key, flag) in flags {
            d.set_item(key, PyArray1::from_iter(py, u.iter().map(flag)))?;
        }
        d.set_item(
            "time_to_goal_s",
            PyArray1::from_iter(py, u.iter().map(|o| o.time_to_goal_s.unwrap_or(f32::NAN))),
        )?;
        d.set_item("min_separation_m", stats.min_separation_m)?;
        Ok(d)
    }

    /// The episode so far as the sim's trajectory JSON (the format `dsrnet eval --render`
    /// writes). Needs `record=True`.
    fn render_json(&self) -> PyResult<String> {
        let t = self.recorded()?;
        let file = tempfile::NamedTempFile::new()
            .map_err(|e| PyRuntimeError::new_err(format!("cannot make a temporary file: {e}")))?;
        t.write_json(file.path())
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        read_back(&file)
    }

    /// The episode so far as the sim's SVG picture (top and side views). Needs
    /// `record=True`.
    fn render_svg(&self) -> PyResult<String> {
        let t = self.recorded()?;
        let file = tempfile::Builder::new()
            .suffix(".svg")
            .tempfile()
            .map_err(|e| PyRuntimeError::new_err(format!("cannot make a temporary file: {e}")))?;
        t.write_svg(file.path())
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        read_back(&file)
    }

    /// Number of UAVs.
    /// The version of the action set `step` takes (1 or 2).
    #[getter]
    fn action_set(&self) -> u16 {
        self.action_set.version()
    }

    /// Number of actions `step` takes: 9 (set 1) or 17 (set 2).
    #[getter]
    fn n_actions(&self) -> usize {
        self.action_set.len()
    }

    #[getter]
    fn n_uavs(&self) -> usize {
        self.env.n_uavs()
    }

    /// Steps taken in this episode.
    #[getter]
    fn step_count(&self) -> u32 {
        self.env.step_count()
    }

    /// Seed of this episode.
    #[getter]
    fn seed(&self) -> u64 {
        self.env.seed()
    }

    /// The step limit (episodes are truncated there).
    #[getter]
    fn max_steps(&self) -> u32 {
        self.env.config().max_steps
    }

    /// Whether the episode is over.
    #[getter]
    fn done(&self) -> bool {
        self.env.is_done()
    }

    /// The scenario name.
    #[getter]
    fn scenario(&self) -> &str {
        &self.scenario
    }

    fn __repr__(&self) -> String {
        format!(
            "Env(n_uavs={}, scenario='{}', seed={}, step={})",
            self.env.n_uavs(),
            self.scenario,
            self.env.seed(),
            self.env.step_count()
        )
    }
}

impl PyEnv {
    fn recorded(&self) -> PyResult<&Trajectory> {
        self.trajectory.as_ref().ok_or_else(|| {
            PyRuntimeError::new_err(
                "nothing recorded: build the env with record=True (render_mode)",
            )
        })
    }
}

fn read_back(file: &tempfile::NamedTempFile) -> PyResult<String> {
    std::fs::read_to_string(file.path())
        .map_err(|e| PyRuntimeError::new_err(format!("cannot read the render back: {e}")))
}
