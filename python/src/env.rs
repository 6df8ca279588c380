//! The environments: one world (`Env`) or N stepped in parallel threads (`VecEnv`).

use std::sync::Mutex;

use isolate::episode::{action_push, Env, EnvConfig, EpisodeError};
use isolate::planner::PlannerConfig;
use isolate::render::{Lighting, View};
use isolate::scene::Scene;
use isolate::vision::{Perceiver, Thresholds};
use numpy::PyArray1;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::context::{context, lock_env, parse_scene, runtime, RsEnv, StepTuple};
use crate::convert::{rect_py, regions_array, serde_py, to_py, view_py, PyPerception};

use super::settings::EnvSettings;

/// The metrics as JSON without the wall time (which alone would differ between two runs of
/// the same seed and actions).
pub(crate) fn metrics_without_wall_time(
    m: &isolate::metrics::EpisodeMetrics,
) -> Result<serde_json::Value, isolate::fsutil::JsonError> {
    let mut v = isolate::fsutil::json::value("the episode's metrics", m)?;
    if let Some(o) = v.as_object_mut() {
        o.remove("wall_time_s");
    }
    Ok(v)
}

pub(crate) struct EnvState {
    pub(crate) env: RsEnv,
    config: PlannerConfig,
    /// The last observation's views, until they are handed to Python.
    views: Vec<View>,
    /// Whether the observation hands the views to Python (they are rendered for a
    /// recording either way).
    hand_views: bool,
    /// How the episode ended (`terminated` or `truncated`), until the next reset.
    over: Option<&'static str>,
    /// `record=DIR`: the episode under way, recorded.
    recording: Option<Recording>,
}

/// The recording of one environment's episodes: a file per episode in `dir`.
struct Recording {
    dir: std::path::PathBuf,
    /// The environment's index (0 for `Env`; its place in a `VecEnv`).
    env_index: usize,
    /// The states of the episode under way (empty once written).
    states: Vec<isolate::episode::RecordedState>,
}

/// An engine error, or a recording's.
#[derive(Debug)]
pub(crate) enum EnvError {
    Episode(EpisodeError),
    Record(String),
    Json(isolate::fsutil::JsonError),
}

impl From<isolate::fsutil::JsonError> for EnvError {
    fn from(e: isolate::fsutil::JsonError) -> Self {
        EnvError::Json(e)
    }
}

impl From<EpisodeError> for EnvError {
    fn from(e: EpisodeError) -> Self {
        EnvError::Episode(e)
    }
}

impl std::fmt::Display for EnvError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EnvError::Episode(e) => isolate::error::Chain(e).fmt(f),
            EnvError::Record(e) => f.write_str(e),
            EnvError::Json(e) => isolate::error::Chain(e).fmt(f),
        }
    }
}

/// An environment's error as a Python exception.
pub(crate) fn env_error(e: EnvError) -> PyErr {
    match e {
        EnvError::Episode(e) => episode_error(e),
        EnvError::Record(e) => PyRuntimeError::new_err(e),
        EnvError::Json(e) => runtime(e),
    }
}

impl Recording {
    /// Writes the episode under way (if it has a state) and starts afresh.
    fn write(&mut self, env: &RsEnv) -> Result<(), EnvError> {
        if self.states.is_empty() {
            return Ok(());
        }
        let states = std::mem::take(&mut self.states);
        let failed =
            |what: String| EnvError::Record(format!("record={}: {what}", self.dir.display()));
        let log = isolate::record::EpisodeLog {
            scene: env.scene_name().unwrap_or("scene"),
            planner: "policy",
            states: &states,
            manipulations: env.manipulations(),
        };
        let writer = isolate::record::RrdWriter::new()
            .map_err(|e| failed(isolate::error::chain_text(&e)))?;
        writer
            .add(0, &log)
            .map_err(|e| failed(isolate::error::chain_text(&e)))?;
        let bytes = writer
            .finish()
            .map_err(|e| failed(isolate::error::chain_text(&e)))?;
        std::fs::create_dir_all(&self.dir).map_err(|e| failed(isolate::error::chain_text(&e)))?;
        // Never over an earlier recording, this process's or another's: the number after
        // the highest in the folder, and the next one if another writer took it meanwhile.
        let mut number = self
            .highest_number()
            .map_err(|e| failed(isolate::error::chain_text(&e)))?
            + 1;
        loop {
            let path = self.dir.join(self.file_name(number));
            match isolate::fsutil::write_new(&path, &bytes) {
                Ok(()) => break,
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => number += 1,
                Err(e) => return Err(failed(format!("{}: {e}", path.display()))),
            }
        }
        Ok(())
    }

    /// The file name of this environment's recording `number`.
    fn file_name(&self, number: u64) -> String {
        format!("env{}-episode{number:05}.rrd", self.env_index)
    }

    /// The highest number of this environment's recordings in the folder (0 for none).
    fn highest_number(&self) -> std::io::Result<u64> {
        let prefix = format!("env{}-episode", self.env_index);
        let mut highest = 0;
        for entry in std::fs::read_dir(&self.dir)? {
            let name = entry?.file_name();
            let number = name
                .to_str()
                .and_then(|n| n.strip_prefix(&prefix))
                .and_then(|n| n.strip_suffix(".rrd"))
                .and_then(|n| n.parse::<u64>().ok());
            if let Some(n) = number {
                highest = highest.max(n);
            }
        }
        Ok(highest)
    }

    /// Keeps the environment's current state.
    fn keep(&mut self, env: &RsEnv) -> Result<(), EnvError> {
        self.states.push(isolate::episode::RecordedState::of(env)?);
        Ok(())
    }
}

/// An engine error as a Python exception: `ValueError` for an action that is not a push.
pub(crate) fn episode_error(e: EpisodeError) -> PyErr {
    match e {
        EpisodeError::InvalidAction(_) => PyValueError::new_err(isolate::error::chain_text(&e)),
        other => runtime(other),
    }
}

pub(crate) fn make_env(
    settings: &EnvSettings,
    observe_views: bool,
    env_index: usize,
) -> PyResult<EnvState> {
    let ctx = context(&settings.adapter)?;
    let perceiver = Perceiver::new(
        &ctx,
        settings.size,
        Lighting::default(),
        Thresholds::default(),
    )
    .map_err(runtime)?;
    let config = EnvConfig {
        observe_views: observe_views || settings.record.is_some(),
        ..settings.env.clone()
    };
    Ok(EnvState {
        env: Env::new(ctx, Box::new(perceiver), config),
        config: PlannerConfig::default(),
        views: Vec::new(),
        hand_views: observe_views,
        over: None,
        recording: settings.record.as_ref().map(|dir| Recording {
            dir: dir.into(),
            env_index,
            states: Vec::new(),
        }),
    })
}

/// What a step returns before it is turned into Python objects (built with the GIL
/// released).
pub(crate) struct Stepped {
    reward: f64,
    terminated: bool,
    truncated: bool,
    info: serde_json::Value,
}

impl EnvState {
    fn reset(&mut self, scene: &Scene) -> Result<(), EnvError> {
        self.over = None;
        // An episode cut short by this reset is recorded as far as it went.
        if let Some(r) = &mut self.recording {
            r.write(&self.env)?;
        }
        self.env.reset(scene)?;
        if let Some(r) = &mut self.recording {
            r.keep(&self.env)?;
        }
        self.take_views();
        Ok(())
    }

    /// The environment's views of the current state, for the observation (when it hands
    /// them out).
    fn take_views(&mut self) {
        let views = self.env.take_views();
        self.views = if self.hand_views { views } else { Vec::new() };
    }

    /// Refuses a step after the episode ended (gymnasium leaves it undefined; no reward is
    /// paid after the end).
    fn check_running(&self) -> PyResult<()> {
        match self.over {
            Some(how) => Err(PyRuntimeError::new_err(format!(
                "the episode is over ({how}): call reset() before step()"
            ))),
            None => Ok(()),
        }
    }

    fn step(&mut self, action: [f32; 4]) -> Result<Stepped, EnvError> {
        let plan = action_push(&self.env.workspace()?, action, &self.config)?;
        let (_, out) = self.env.step(plan)?;
        self.over = if out.terminated {
            Some("terminated")
        } else if out.truncated {
            Some("truncated")
        } else {
            None
        };
        let m = &out.manipulation;
        let info = serde_json::json!({
            "kind": m.kind,
            "noise_removed": out.noise_removed,
            "noise_in_scene": out.noise_in_scene,
            "touched": m.outcome.touched,
            "interest_moved": m.events.touched_interest,
            "interest_lost": m.events.interest_left,
            // -1: none (a number either way, so that a vector environment can batch it).
            "removed_by_hand": m.removed_by_hand.map_or(-1, |i| i as i64),
            "robot_time_s": m.events.robot_time_s,
            "start_m": m.planned.push.start_in_world.to_array(),
            "end_m": m.planned.push.end_in_world.to_array(),
            "target_m": m.planned.target_m,
            "metrics": metrics_without_wall_time(&self.env.metrics()?)?,
        });
        let stepped = Stepped {
            reward: out.reward,
            terminated: out.terminated,
            truncated: out.truncated,
            info,
        };
        if let Some(r) = &mut self.recording {
            r.keep(&self.env)?;
            if self.over.is_some() {
                r.write(&self.env)?;
            }
        }
        self.take_views();
        Ok(stepped)
    }

    fn observation<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let views = PyList::empty(py);
        for v in std::mem::take(&mut self.views) {
            views.append(view_py(py, v)?)?;
        }
        d.set_item("views", views)?;
        let obs = self.env.observation().map_err(runtime)?;
        d.set_item("regions", regions_array(py, obs.perception)?)?;
        let joints: Vec<f64> = obs.robot.map(|r| r.joints.0.to_vec()).unwrap_or_default();
        d.set_item("robot_joints_rad", PyArray1::from_vec(py, joints))?;
        Ok(d)
    }
}

/// One environment: a world, its perceiver and the GPU context the process shares.
#[pyclass(name = "Env", module = "isolate._isolate")]
pub(crate) struct PyEnv {
    state: Mutex<EnvState>,
}

#[pymethods]
impl PyEnv {
    /// An environment made from its settings; `observe_views=False` leaves the four views
    /// out of the observation (the perception is there either way).
    #[new]
    #[pyo3(signature = (settings, observe_views = true))]
    fn new(settings: PyRef<'_, EnvSettings>, observe_views: bool) -> PyResult<Self> {
        Ok(PyEnv {
            state: Mutex::new(make_env(&settings, observe_views, 0)?),
        })
    }

    /// Starts an episode on a scene (its JSON text); returns the observation.
    fn reset<'py>(&self, py: Python<'py>, scene_json: &str) -> PyResult<Bound<'py, PyDict>> {
        let scene = parse_scene(scene_json)?;
        let mut s = lock_env(py, &self.state);
        let st: &mut EnvState = &mut s;
        py.detach(|| st.reset(&scene)).map_err(env_error)?;
        s.observation(py)
    }

    /// Pushes along a normalised action `[x0, y0, x1, y1]` (-1..1 across the effective
    /// workspace); returns `(observation, reward, terminated, truncated, info)`.
    fn step<'py>(&self, py: Python<'py>, action: [f32; 4]) -> PyResult<StepTuple<'py>> {
        let mut s = lock_env(py, &self.state);
        s.check_running()?;
        let st: &mut EnvState = &mut s;
        let stepped = py.detach(|| st.step(action)).map_err(env_error)?;
        let obs = s.observation(py)?;
        Ok((
            obs,
            stepped.reward,
            stepped.terminated,
            stepped.truncated,
            to_py(py, &stepped.info)?,
        ))
    }

    /// The effective workspace of the episode under way.
    fn workspace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = lock_env(py, &self.state);
        rect_py(py, &s.env.workspace().map_err(runtime)?)
    }

    /// The current perception (what the planners see).
    fn perception(&self, py: Python<'_>) -> PyResult<PyPerception> {
        let s = lock_env(py, &self.state);
        Ok(PyPerception {
            inner: s.env.observation().map_err(runtime)?.perception.clone(),
        })
    }

    /// The paper's metrics of the episode so far.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = lock_env(py, &self.state);
        serde_py(py, &s.env.metrics().map_err(runtime)?)
    }

    /// The push cap of the episode.
    fn cap(&self, py: Python<'_>) -> usize {
        lock_env(py, &self.state).env.cap()
    }

    /// The name of the adapter rendering.
    fn adapter(&self, py: Python<'_>) -> String {
        lock_env(py, &self.state).env.ctx().summary().name
    }
}

/// N environments stepped in parallel threads over one GPU context.
#[pyclass(name = "VecEnv", module = "isolate._isolate")]
pub(crate) struct PyVecEnv {
    states: Mutex<Vec<EnvState>>,
}

#[pymethods]
impl PyVecEnv {
    /// `num_envs` environments made from the same settings.
    #[new]
    #[pyo3(signature = (num_envs, settings, observe_views = true))]
    fn new(
        num_envs: usize,
        settings: PyRef<'_, EnvSettings>,
        observe_views: bool,
    ) -> PyResult<Self> {
        if !(1..=256).contains(&num_envs) {
            return Err(PyValueError::new_err(format!(
                "num_envs {num_envs}: 1 to 256"
            )));
        }
        let states = (0..num_envs)
            .map(|i| make_env(&settings, observe_views, i))
            .collect::<PyResult<_>>()?;
        Ok(PyVecEnv {
            states: Mutex::new(states),
        })
    }

    /// Resets the environments given a scene (JSON text; None leaves one as it is), in
    /// parallel; returns the observation of each one reset (None for the others).
    fn reset<'py>(
        &self,
        py: Python<'py>,
        scenes: Vec<Option<String>>,
    ) -> PyResult<Vec<Option<Bound<'py, PyDict>>>> {
        let mut states = lock_env(py, &self.states);
        if scenes.len() != states.len() {
            return Err(PyValueError::new_err(format!(
                "{} scenes for {} environments",
                scenes.len(),
                states.len()
            )));
        }
        let parsed: Vec<Option<Scene>> = scenes
            .iter()
            .map(|s| s.as_deref().map(parse_scene).transpose())
            .collect::<PyResult<_>>()?;
        let all: &mut Vec<EnvState> = &mut states;
        py.detach(|| {
            std::thread::scope(|scope| {
                let handles: Vec<_> = all
                    .iter_mut()
                    .zip(&parsed)
                    .filter_map(|(s, scene)| {
                        scene
                            .as_ref()
                            .map(|scene| scope.spawn(move || s.reset(scene)))
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| {
                        h.join()
                            .map_err(|_| "a reset panicked".to_string())?
                            .map_err(|e| e.to_string())
                    })
                    .collect::<Result<Vec<()>, String>>()
            })
        })
        .map_err(PyRuntimeError::new_err)?;
        states
            .iter_mut()
            .zip(&parsed)
            .map(|(s, scene)| scene.as_ref().map(|_| s.observation(py)).transpose())
            .collect()
    }

    /// Steps the environments given an action (None leaves one as it is), in parallel;
    /// returns `(observation, reward, terminated, truncated, info)` or None for each.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: Vec<Option<[f32; 4]>>,
    ) -> PyResult<Vec<Option<StepTuple<'py>>>> {
        let mut states = lock_env(py, &self.states);
        if actions.len() != states.len() {
            return Err(PyValueError::new_err(format!(
                "{} actions for {} environments",
                actions.len(),
                states.len()
            )));
        }
        for (i, (s, a)) in states.iter().zip(&actions).enumerate() {
            if let Some(a) = a {
                if let Some(k) = a.iter().position(|x| !x.is_finite()) {
                    return Err(PyValueError::new_err(format!(
                        "environment {i}: invalid action: action[{k}] is {}: every number of an action must be finite (-1 to 1)",
                        a[k]
                    )));
                }
                s.check_running()
                    .map_err(|e| PyRuntimeError::new_err(format!("environment {i}: {e}")))?;
            }
        }
        let all: &mut Vec<EnvState> = &mut states;
        let stepped: Vec<Option<Stepped>> = py
            .detach(|| {
                std::thread::scope(|scope| {
                    let handles: Vec<_> = all
                        .iter_mut()
                        .zip(&actions)
                        .map(|(s, a)| a.map(|a| scope.spawn(move || s.step(a))))
                        .collect();
                    handles
                        .into_iter()
                        .map(|h| {
                            h.map(|h| {
                                h.join()
                                    .map_err(|_| "a step panicked".to_string())?
                                    .map_err(|e| e.to_string())
                            })
                            .transpose()
                        })
                        .collect::<Result<Vec<_>, String>>()
                })
            })
            .map_err(PyRuntimeError::new_err)?;
        states
            .iter_mut()
            .zip(stepped)
            .map(|(s, st)| {
                st.map(|st| -> PyResult<_> {
                    Ok((
                        s.observation(py)?,
                        st.reward,
                        st.terminated,
                        st.truncated,
                        to_py(py, &st.info)?,
                    ))
                })
                .transpose()
            })
            .collect()
    }

    /// The effective workspace of environment `i`.
    fn workspace<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Bound<'py, PyDict>> {
        let states = lock_env(py, &self.states);
        let s = states
            .get(i)
            .ok_or_else(|| PyValueError::new_err(format!("no environment {i}")))?;
        rect_py(py, &s.env.workspace().map_err(runtime)?)
    }
}
