//! `isolate._isolate`: the Rust side of the Python package. The Python modules next to it
//! (`isolate/env.py`, `isolate/vector.py`, ...) build the gymnasium environments, the
//! planner interface and the dataset reader on top of it.
//!
//! Images cross into numpy without a copy: each view's buffers move into the arrays that
//! hold them. Physics and rendering run with the GIL released; a planner written in Python
//! takes it back only while it is called.

use std::path::Path;
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

use isolate::episode::{action_push, Env, EnvConfig, EpisodeError, LostPolicy, RewardWeights};
use isolate::gpu::{AdapterChoice, GpuContext};
use isolate::planner::{PlannerConfig, PlannerSpec};
use isolate::render::{Lighting, View};
use isolate::scene::generate::{paper_config, random_scene, Pattern, PAPER_SEED};
use isolate::scene::{Rect, Scene};
use isolate::vision::{Perceiver, Perception, Region, Thresholds};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

mod files;
mod planner;

use planner::{planner_spec, RunGuard};

type RsEnv = Env<Arc<GpuContext>, Box<Perceiver>>;
type Contexts = Mutex<Vec<(AdapterChoice, Arc<GpuContext>)>>;
/// `(observation, reward, terminated, truncated, info)`.
type StepTuple<'py> = (Bound<'py, PyDict>, f64, bool, bool, Bound<'py, PyAny>);

/// One GPU context per adapter choice, shared by every environment of the process.
fn context(adapter: &str) -> PyResult<Arc<GpuContext>> {
    static CONTEXTS: OnceLock<Contexts> = OnceLock::new();
    let choice = match adapter {
        "auto" => AdapterChoice::Auto,
        "gpu" => AdapterChoice::Gpu,
        "software" => AdapterChoice::Software,
        other => {
            return Err(PyValueError::new_err(format!(
                "adapter {other:?}: expected \"auto\", \"gpu\" or \"software\""
            )))
        }
    };
    let mut all = CONTEXTS
        .get_or_init(|| Mutex::new(Vec::new()))
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((_, ctx)) = all.iter().find(|(c, _)| *c == choice) {
        return Ok(ctx.clone());
    }
    let ctx =
        Arc::new(GpuContext::new(choice).map_err(|e| PyRuntimeError::new_err(e.to_string()))?);
    all.push((choice, ctx.clone()));
    Ok(ctx)
}

fn runtime(e: impl std::fmt::Display) -> PyErr {
    PyRuntimeError::new_err(e.to_string())
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A scene from its JSON text (at most a scene file's 1 MiB).
fn parse_scene(json: &str) -> PyResult<Scene> {
    let max = isolate::scene::MAX_FILE_BYTES;
    if json.len() as u64 > max {
        return Err(PyValueError::new_err(format!(
            "<scene from Python>: {} bytes of scene text, more than a scene file may hold ({max} bytes)",
            json.len()
        )));
    }
    Scene::from_json_str(json, Path::new("<scene from Python>"))
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

fn lost_policy(s: &str) -> PyResult<LostPolicy> {
    match s {
        "remove" => Ok(LostPolicy::Remove),
        "keep" => Ok(LostPolicy::Keep),
        other => Err(PyValueError::new_err(format!(
            "lost_policy {other:?}: expected \"remove\" or \"keep\""
        ))),
    }
}

/// A serde value as the Python object json.loads would give (numbers exact: an f32
/// becomes the float of the same value).
fn to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    use serde_json::Value;
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => i.into_pyobject(py)?.into_any(),
            (None, Some(u)) => u.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(a) => {
            let items: Vec<Bound<'py, PyAny>> =
                a.iter().map(|x| to_py(py, x)).collect::<PyResult<_>>()?;
            PyList::new(py, items)?.into_any()
        }
        Value::Object(o) => {
            let d = PyDict::new(py);
            for (k, x) in o {
                d.set_item(k, to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

fn serde_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v).map_err(runtime)?;
    to_py(py, &value)
}

fn rect_py<'py>(py: Python<'py>, r: &Rect) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x_m", (r.x_m[0], r.x_m[1]))?;
    d.set_item("y_m", (r.y_m[0], r.y_m[1]))?;
    Ok(d)
}

/// A view's buffers as numpy arrays, moved (not copied): colour `uint8 [H, W, 4]` (RGBA;
/// Python slices off alpha as a view), IDs `uint32 [H, W]`, depth `float32 [H, W]` (metres
/// along the optical axis, 0 where nothing was drawn).
fn view_py<'py>(py: Python<'py>, v: View) -> PyResult<Bound<'py, PyDict>> {
    let (w, h) = (v.camera.width_px as usize, v.camera.height_px as usize);
    let d = PyDict::new(py);
    d.set_item("camera", v.camera.name.clone())?;
    d.set_item(
        "colour",
        PyArray1::from_vec(py, v.colour_rgba8).reshape([h, w, 4])?,
    )?;
    d.set_item("ids", PyArray1::from_vec(py, v.ids).reshape([h, w])?)?;
    d.set_item("depth", PyArray1::from_vec(py, v.depth_m).reshape([h, w])?)?;
    Ok(d)
}

/// Region rows: `[label (1 interest, 2 noise), centroid x, centroid y (world, m), area_px,
/// bricks_estimate, top_height_m, extent x, extent y (m)]`, the object of interest first.
const REGION_COLUMNS: usize = 8;

fn regions_array<'py>(py: Python<'py>, p: &Perception) -> PyResult<Bound<'py, PyAny>> {
    let rows: Vec<&Region> = p.interest.iter().chain(&p.noise).collect();
    let mut flat = Vec::with_capacity(rows.len() * REGION_COLUMNS);
    for (k, r) in rows.iter().enumerate() {
        let label = if k == 0 && p.interest.is_some() {
            1.0
        } else {
            2.0
        };
        flat.extend_from_slice(&[
            label,
            r.centroid_m[0],
            r.centroid_m[1],
            r.area_px as f32,
            r.bricks_estimate as f32,
            r.top_height_m,
            r.extent_m[0],
            r.extent_m[1],
        ]);
    }
    Ok(PyArray1::from_vec(py, flat)
        .reshape([rows.len(), REGION_COLUMNS])?
        .into_any())
}

/// What Python sees of a perception: its regions (as dicts), the workspace, and whether a
/// push is one the arm can carry out whole.
#[pyclass(name = "Perception", module = "isolate._isolate", frozen)]
struct PyPerception {
    inner: Perception,
}

#[pymethods]
impl PyPerception {
    /// The object of interest's region (a dict), or None when it is not seen.
    #[getter]
    fn interest<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        serde_py(py, &self.inner.interest)
    }

    /// The noise regions (dicts), largest first: `label`, `area_px`, `centroid_px`,
    /// `bbox_px`, `centroid_m` (world x, y), `extent_m`, `bricks_estimate`, `top_height_m`,
    /// `touches_interest`, `bricks` (per-brick estimates: `centroid_m`, `area_px`,
    /// `top_height_m`, `levels`).
    #[getter]
    fn noise<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        serde_py(py, &self.inner.noise)
    }

    /// The effective workspace: `{"x_m": (min, max), "y_m": (min, max)}`.
    #[getter]
    fn workspace<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        rect_py(py, &self.inner.workspace)
    }

    /// The table top: `{"x_m": (min, max), "y_m": (min, max)}` (a push's points must lie
    /// within 0.5 m of it).
    #[getter]
    fn table<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        rect_py(py, &self.inner.table)
    }

    /// Pixel area of one unoccluded brick top in the top view.
    #[getter]
    fn brick_area_px(&self) -> f32 {
        self.inner.brick_area_px
    }

    /// Whether it sees no noise.
    fn is_clear(&self) -> bool {
        self.inner.is_clear()
    }

    /// Whether the arm can carry out the push from `start` to `end` (world x, y, metres)
    /// whole, at the push height and `speed_m_per_s` (the planners' default when None).
    #[pyo3(signature = (start, end, speed_m_per_s = None))]
    fn executable(
        &self,
        start: &Bound<'_, PyAny>,
        end: &Bound<'_, PyAny>,
        speed_m_per_s: Option<f32>,
    ) -> PyResult<bool> {
        let speed = speed_m_per_s.unwrap_or(PlannerConfig::default().push_speed_m_per_s);
        let push = isolate::physics::Push::new(
            planner::point(start, "start")?,
            planner::point(end, "end")?,
        )
        .with_speed(speed);
        Ok(isolate::planner::executable(&self.inner.robot, &push))
    }

    fn __repr__(&self) -> String {
        format!(
            "Perception(interest={}, noise regions={})",
            if self.inner.interest.is_some() {
                "seen"
            } else {
                "not seen"
            },
            self.inner.noise.len()
        )
    }
}

/// Runs planners (names of the built-in ones, or Python callables) on scenes (JSON texts),
/// in parallel, and returns the JSON text `isolate run --json` prints. A planner's exception
/// (or Ctrl-C) stops the run and is raised as it was.
#[pyfunction]
#[pyo3(signature = (scenes, planners, lost_policy = "remove", adapter = "auto"))]
fn run(
    py: Python<'_>,
    scenes: Vec<String>,
    planners: Vec<Bound<'_, PyAny>>,
    lost_policy: &str,
    adapter: &str,
) -> PyResult<String> {
    let guard = RunGuard::default();
    let (scenes, specs, policy) = episodes_of(&scenes, &planners, lost_policy, &guard)?;
    let ctx = context(adapter)?;
    let cancel = guard.cancel_flag();
    let (report, failed) = guard.watch(py, || {
        isolate::report::run_planners(&ctx, &scenes, &specs, |c| {
            c.lost_policy = policy;
            c.cancel = Some(cancel.clone());
        })
    })?;
    guard.raise()?;
    if !failed.is_empty() {
        return Err(PyRuntimeError::new_err(failed.join("; ")));
    }
    serde_json::to_string(&report.json()).map_err(runtime)
}

/// Runs planners on scenes as `isolate bench planners` does and returns its JSON text:
/// per suite tier and family, isolated count with its Wilson interval and the paper's
/// figures, every episode, the planning time per push.
#[pyfunction]
#[pyo3(signature = (scenes, planners, lost_policy = "remove", adapter = "auto"))]
fn bench_planners(
    py: Python<'_>,
    scenes: Vec<String>,
    planners: Vec<Bound<'_, PyAny>>,
    lost_policy: &str,
    adapter: &str,
) -> PyResult<String> {
    let guard = RunGuard::default();
    let (scenes, specs, policy) = episodes_of(&scenes, &planners, lost_policy, &guard)?;
    let ctx = context(adapter)?;
    let cancel = guard.cancel_flag();
    let report = guard.watch(py, || {
        isolate::report::planners::bench_planners(&ctx, &scenes, &specs, |c| {
            c.lost_policy = policy;
            c.cancel = Some(cancel.clone());
        })
    })?;
    guard.raise()?;
    if !report.failed.is_empty() {
        return Err(PyRuntimeError::new_err(report.failed.join("; ")));
    }
    serde_json::to_string(&report).map_err(runtime)
}

/// The scenes, planner specs and the lost policy of a run from Python.
fn episodes_of(
    scenes: &[String],
    planners: &[Bound<'_, PyAny>],
    lost_policy: &str,
    guard: &RunGuard,
) -> PyResult<(Vec<Scene>, Vec<PlannerSpec>, LostPolicy)> {
    let policy = self::lost_policy(lost_policy)?;
    let scenes: Vec<Scene> = scenes
        .iter()
        .map(|s| parse_scene(s))
        .collect::<PyResult<_>>()?;
    let specs: Vec<PlannerSpec> = planners
        .iter()
        .map(|p| planner_spec(p, guard))
        .collect::<PyResult<_>>()?;
    Ok((scenes, specs, policy))
}

/// The metrics as JSON without the wall time (which alone would differ between two runs of
/// the same seed and actions).
fn metrics_without_wall_time(m: &isolate::metrics::EpisodeMetrics) -> serde_json::Value {
    let mut v = serde_json::to_value(m).unwrap_or_default();
    if let Some(o) = v.as_object_mut() {
        o.remove("wall_time_s");
    }
    v
}

struct EnvState {
    env: RsEnv,
    config: PlannerConfig,
    /// The last observation's views, until they are handed to Python.
    views: Vec<View>,
    /// How the episode ended (`terminated` or `truncated`), until the next reset.
    over: Option<&'static str>,
}

/// An engine error as a Python exception: `ValueError` for an action that is not a push.
fn episode_error(e: EpisodeError) -> PyErr {
    match e {
        EpisodeError::InvalidAction(_) => PyValueError::new_err(e.to_string()),
        other => runtime(other),
    }
}

fn make_env(
    size_px: u32,
    adapter: &str,
    observe_views: bool,
    cap_per_noise: usize,
    lost: &str,
    reward: Option<&Bound<'_, PyDict>>,
) -> PyResult<EnvState> {
    if !(32..=1024).contains(&size_px) {
        return Err(PyValueError::new_err(format!(
            "size_px {size_px}: 32 to 1024"
        )));
    }
    if cap_per_noise == 0 {
        return Err(PyValueError::new_err("cap_per_noise must be at least 1"));
    }
    let mut weights = RewardWeights::default();
    if let Some(r) = reward {
        for (k, v) in r.iter() {
            let k: String = k.extract()?;
            let v: f64 = v.extract()?;
            if !v.is_finite() {
                return Err(PyValueError::new_err(format!(
                    "reward weight {k} is not finite"
                )));
            }
            match k.as_str() {
                "per_noise_removed" => weights.per_noise_removed = v,
                "interest_moved" => weights.interest_moved = v,
                "interest_lost" => weights.interest_lost = v,
                "per_robot_second" => weights.per_robot_second = v,
                other => {
                    return Err(PyValueError::new_err(format!(
                        "reward weight {other:?}: expected per_noise_removed, interest_moved, interest_lost or per_robot_second"
                    )))
                }
            }
        }
    }
    let ctx = context(adapter)?;
    let perceiver = Perceiver::new(&ctx, size_px, Lighting::default(), Thresholds::default())
        .map_err(runtime)?;
    let config = EnvConfig {
        lost_policy: lost_policy(lost)?,
        cap_per_noise,
        observe_views,
        reward: weights,
        ..EnvConfig::default()
    };
    Ok(EnvState {
        env: Env::new(ctx, Box::new(perceiver), config),
        config: PlannerConfig::default(),
        views: Vec::new(),
        over: None,
    })
}

/// What a step returns before it is turned into Python objects (built with the GIL
/// released).
struct Stepped {
    reward: f64,
    terminated: bool,
    truncated: bool,
    info: serde_json::Value,
}

impl EnvState {
    fn reset(&mut self, scene: &Scene) -> Result<(), EpisodeError> {
        self.over = None;
        self.env.reset(scene)?;
        self.views = self.env.take_views();
        Ok(())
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

    fn step(&mut self, action: [f32; 4]) -> Result<Stepped, EpisodeError> {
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
            "metrics": metrics_without_wall_time(&self.env.metrics()?),
        });
        let stepped = Stepped {
            reward: out.reward,
            terminated: out.terminated,
            truncated: out.truncated,
            info,
        };
        self.views = self.env.take_views();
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
struct PyEnv {
    state: Mutex<EnvState>,
}

#[pymethods]
impl PyEnv {
    #[new]
    #[pyo3(signature = (size_px = 128, adapter = "auto", observe_views = true, cap_per_noise = 3, lost_policy = "remove", reward = None))]
    fn new(
        size_px: u32,
        adapter: &str,
        observe_views: bool,
        cap_per_noise: usize,
        lost_policy: &str,
        reward: Option<Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        Ok(PyEnv {
            state: Mutex::new(make_env(
                size_px,
                adapter,
                observe_views,
                cap_per_noise,
                lost_policy,
                reward.as_ref(),
            )?),
        })
    }

    /// Starts an episode on a scene (its JSON text); returns the observation.
    fn reset<'py>(&self, py: Python<'py>, scene_json: &str) -> PyResult<Bound<'py, PyDict>> {
        let scene = parse_scene(scene_json)?;
        let mut s = lock(&self.state);
        let st: &mut EnvState = &mut s;
        py.detach(|| st.reset(&scene)).map_err(episode_error)?;
        s.observation(py)
    }

    /// Pushes along a normalised action `[x0, y0, x1, y1]` (-1..1 across the effective
    /// workspace); returns `(observation, reward, terminated, truncated, info)`.
    fn step<'py>(&self, py: Python<'py>, action: [f32; 4]) -> PyResult<StepTuple<'py>> {
        let mut s = lock(&self.state);
        s.check_running()?;
        let st: &mut EnvState = &mut s;
        let stepped = py.detach(|| st.step(action)).map_err(episode_error)?;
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
        let s = lock(&self.state);
        rect_py(py, &s.env.workspace().map_err(runtime)?)
    }

    /// The current perception (what the planners see).
    fn perception(&self) -> PyResult<PyPerception> {
        let s = lock(&self.state);
        Ok(PyPerception {
            inner: s.env.observation().map_err(runtime)?.perception.clone(),
        })
    }

    /// The paper's metrics of the episode so far.
    fn metrics<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = lock(&self.state);
        serde_py(py, &s.env.metrics().map_err(runtime)?)
    }

    /// The push cap of the episode.
    fn cap(&self) -> usize {
        lock(&self.state).env.cap()
    }

    /// The name of the adapter rendering.
    fn adapter(&self) -> String {
        lock(&self.state).env.ctx().summary().name
    }
}

/// N environments stepped in parallel threads over one GPU context.
#[pyclass(name = "VecEnv", module = "isolate._isolate")]
struct PyVecEnv {
    states: Mutex<Vec<EnvState>>,
}

#[pymethods]
impl PyVecEnv {
    #[new]
    #[pyo3(signature = (num_envs, size_px = 128, adapter = "auto", observe_views = true, cap_per_noise = 3, lost_policy = "remove", reward = None))]
    fn new(
        num_envs: usize,
        size_px: u32,
        adapter: &str,
        observe_views: bool,
        cap_per_noise: usize,
        lost_policy: &str,
        reward: Option<Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        if !(1..=256).contains(&num_envs) {
            return Err(PyValueError::new_err(format!(
                "num_envs {num_envs}: 1 to 256"
            )));
        }
        let states = (0..num_envs)
            .map(|_| {
                make_env(
                    size_px,
                    adapter,
                    observe_views,
                    cap_per_noise,
                    lost_policy,
                    reward.as_ref(),
                )
            })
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
        let mut states = lock(&self.states);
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
        .map_err(runtime)?;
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
        let mut states = lock(&self.states);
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
            .map_err(runtime)?;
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
        let states = lock(&self.states);
        let s = states
            .get(i)
            .ok_or_else(|| PyValueError::new_err(format!("no environment {i}")))?;
        rect_py(py, &s.env.workspace().map_err(runtime)?)
    }
}

/// A random scene's JSON text: `count` bricks (2-40) in `pattern` ("uniform", "radial",
/// "clusters", "stacks").
#[pyfunction]
fn random_scene_json(seed: u64, count: usize, pattern: &str) -> PyResult<String> {
    let pattern = Pattern::ALL
        .into_iter()
        .find(|p| p.as_str() == pattern)
        .ok_or_else(|| {
            PyValueError::new_err(format!(
                "pattern {pattern:?}: expected uniform, radial, clusters or stacks"
            ))
        })?;
    Ok(random_scene(seed, count, pattern)
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .to_json_string())
}

/// The paper's configuration `kind` (1-10) as JSON text.
#[pyfunction]
#[pyo3(signature = (kind, seed = PAPER_SEED))]
fn paper_scene_json(kind: u8, seed: u64) -> PyResult<String> {
    Ok(paper_config(kind, seed)
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .to_json_string())
}

/// The planners' shared parameters (push speed, pusher and brick sizes) as a dict, each
/// number the f32 the Rust planners compute with.
#[pyfunction]
fn planner_config<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
    serde_py(py, &PlannerConfig::default())
}

/// Steps an environment from Rust with `actions` (normalised, as `Env.step` takes them)
/// over `scenes` (JSON texts, the next one after each episode that ends): the loop the
/// Python environment is measured against. Returns the figures as a dict.
#[pyfunction]
#[pyo3(signature = (scenes, actions, size_px = 128, adapter = "auto"))]
fn bench_rust_steps<'py>(
    py: Python<'py>,
    scenes: Vec<String>,
    actions: Vec<[f32; 4]>,
    size_px: u32,
    adapter: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let scenes: Vec<Scene> = scenes
        .iter()
        .map(|s| parse_scene(s))
        .collect::<PyResult<_>>()?;
    let mut s = make_env(size_px, adapter, true, 3, "remove", None)?;
    let report = py
        .detach(|| isolate::bench::env_steps(&mut s.env, &scenes, &actions))
        .map_err(runtime)?;
    serde_py(py, &report)
}

#[pymodule]
fn _isolate(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyEnv>()?;
    m.add_class::<PyVecEnv>()?;
    m.add_class::<PyPerception>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(bench_planners, m)?)?;
    m.add_function(wrap_pyfunction!(random_scene_json, m)?)?;
    m.add_function(wrap_pyfunction!(paper_scene_json, m)?)?;
    m.add_function(wrap_pyfunction!(planner_config, m)?)?;
    m.add_function(wrap_pyfunction!(bench_rust_steps, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_png, m)?)?;
    m.add_function(wrap_pyfunction!(files::read_file, m)?)?;
    m.add_function(wrap_pyfunction!(files::load_scene_json, m)?)?;
    m.add("MAX_REASON_CHARS", planner::MAX_REASON_CHARS)?;
    m.add("REGION_COLUMNS", REGION_COLUMNS)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
