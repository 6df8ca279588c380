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
use isolate::planner::{PlannedPush, Planner, PlannerConfig, PlannerKind, PlannerSpec};
use isolate::render::{Lighting, View};
use isolate::scene::generate::{paper_config, random_scene, Pattern, PAPER_SEED};
use isolate::scene::{Rect, Scene};
use isolate::vision::{Perceiver, Perception, Region, Thresholds};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};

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

fn parse_scene(json: &str) -> PyResult<Scene> {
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
    fn executable(&self, start: (f32, f32), end: (f32, f32), speed_m_per_s: Option<f32>) -> bool {
        let speed = speed_m_per_s.unwrap_or(PlannerConfig::default().push_speed_m_per_s);
        let push = isolate::physics::Push::new(start.into(), end.into()).with_speed(speed);
        isolate::planner::executable(&self.inner.robot, &push)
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

/// A planner written in Python: a callable `f(perception) -> push or None`. A class is
/// instantiated once per episode (so it may keep state); any other callable is called as
/// it is. A push is `(start, end)` or `(start, end, target)` (world x, y pairs, metres; the
/// target, the point it is sent for, defaults to the start) or a dict with `start`, `end`
/// and optionally `target`, `speed_m_per_s`, `reason`.
struct PyPlanner {
    call: Py<PyAny>,
    config: PlannerConfig,
    error: Arc<Mutex<Option<String>>>,
}

fn point(v: &Bound<'_, PyAny>, what: &str) -> PyResult<glam::Vec2> {
    let (x, y): (f32, f32) = v.extract().map_err(|_| {
        PyValueError::new_err(format!(
            "the planner's {what} must be a pair of numbers (x, y) in metres"
        ))
    })?;
    if !(x.is_finite() && y.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "the planner's {what} is not finite: ({x}, {y})"
        )));
    }
    Ok(glam::Vec2::new(x, y))
}

fn parse_push(v: &Bound<'_, PyAny>, config: &PlannerConfig) -> PyResult<Option<PlannedPush>> {
    if v.is_none() {
        return Ok(None);
    }
    let (start, end, target, speed, reason) = if let Ok(d) = v.cast::<PyDict>() {
        let get = |k: &str| -> PyResult<Option<Bound<'_, PyAny>>> { d.get_item(k) };
        let start = point(
            &get("start")?
                .ok_or_else(|| PyValueError::new_err("the planner's push has no \"start\""))?,
            "start",
        )?;
        let end = point(
            &get("end")?
                .ok_or_else(|| PyValueError::new_err("the planner's push has no \"end\""))?,
            "end",
        )?;
        let target = match get("target")? {
            Some(t) if !t.is_none() => point(&t, "target")?,
            _ => start,
        };
        let speed = match get("speed_m_per_s")? {
            Some(s) if !s.is_none() => s.extract::<f32>()?,
            _ => config.push_speed_m_per_s,
        };
        let reason = match get("reason")? {
            Some(r) if !r.is_none() => r.extract::<String>()?,
            _ => "python planner".to_string(),
        };
        (start, end, target, speed, reason)
    } else {
        let t = v
            .cast::<PyTuple>()
            .map(|t| t.to_owned())
            .or_else(|_| {
                v.extract::<Vec<Bound<'_, PyAny>>>()
                    .and_then(|items| PyTuple::new(v.py(), items))
            })
            .map_err(|_| {
                PyValueError::new_err(
                    "the planner must return None, (start, end), (start, end, target) or a dict",
                )
            })?;
        if !(2..=3).contains(&t.len()) {
            return Err(PyValueError::new_err(format!(
                "the planner returned {} items: expected (start, end) or (start, end, target)",
                t.len()
            )));
        }
        let start = point(&t.get_item(0)?, "start")?;
        let end = point(&t.get_item(1)?, "end")?;
        let target = if t.len() == 3 {
            point(&t.get_item(2)?, "target")?
        } else {
            start
        };
        (
            start,
            end,
            target,
            config.push_speed_m_per_s,
            "python planner".to_string(),
        )
    };
    if !(speed.is_finite() && speed > 0.0) {
        return Err(PyValueError::new_err(format!(
            "the planner's speed_m_per_s must be positive, not {speed}"
        )));
    }
    Ok(Some(PlannedPush {
        push: isolate::physics::Push::new(start, end).with_speed(speed),
        target_m: target.to_array(),
        reason,
    }))
}

impl Planner for PyPlanner {
    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush> {
        Python::attach(|py| {
            let result = (|| -> PyResult<Option<PlannedPush>> {
                let p = Py::new(
                    py,
                    PyPerception {
                        inner: perception.clone(),
                    },
                )?;
                let out = self.call.bind(py).call1((p,))?;
                parse_push(&out, &self.config)
            })();
            match result {
                Ok(push) => push,
                Err(e) => {
                    // The episode stops (given up); the run reports the error.
                    lock(&self.error).get_or_insert_with(|| e.to_string());
                    None
                }
            }
        })
    }
}

fn planner_spec(p: &Bound<'_, PyAny>, error: Arc<Mutex<Option<String>>>) -> PyResult<PlannerSpec> {
    if let Ok(name) = p.extract::<String>() {
        return match name.as_str() {
            "paper" => Ok(PlannerKind::Paper.into()),
            "naive" => Ok(PlannerKind::Naive.into()),
            "lookahead" => Ok(PlannerKind::Lookahead.into()),
            other => Err(PyValueError::new_err(format!(
                "planner {other:?}: the built-in planners are \"paper\", \"naive\" and \"lookahead\"; or give a callable"
            ))),
        };
    }
    if !p.is_callable() {
        return Err(PyValueError::new_err(
            "a planner is a name or a callable taking a Perception",
        ));
    }
    let is_class = p.is_instance_of::<PyType>();
    let name: String = p
        .getattr("__name__")
        .and_then(|n| n.extract())
        .unwrap_or_else(|_| "python".to_string());
    let obj: Py<PyAny> = p.clone().unbind();
    Ok(PlannerSpec::boxed(name, move |config| {
        let call = Python::attach(|py| {
            if is_class {
                obj.bind(py).call0().map(Bound::unbind)
            } else {
                Ok(obj.clone_ref(py))
            }
        });
        match call {
            Ok(call) => Box::new(PyPlanner {
                call,
                config: config.clone(),
                error: error.clone(),
            }),
            Err(e) => {
                lock(&error).get_or_insert_with(|| format!("making the planner: {e}"));
                Box::new(GiveUp)
            }
        }
    }))
}

/// Stands in for a Python planner whose class could not be made: no push.
struct GiveUp;

impl Planner for GiveUp {
    fn plan(&mut self, _: &Perception) -> Option<PlannedPush> {
        None
    }
}

/// Runs planners (names of the built-in ones, or Python callables) on scenes (JSON texts),
/// in parallel, and returns the JSON text `isolate run --json` prints.
#[pyfunction]
#[pyo3(signature = (scenes, planners, lost_policy = "remove", adapter = "auto"))]
fn run(
    py: Python<'_>,
    scenes: Vec<String>,
    planners: Vec<Bound<'_, PyAny>>,
    lost_policy: &str,
    adapter: &str,
) -> PyResult<String> {
    let (scenes, specs, error, policy) = episodes_of(&scenes, &planners, lost_policy)?;
    let ctx = context(adapter)?;
    let (report, failed) = py.detach(|| {
        isolate::report::run_planners(&ctx, &scenes, &specs, |c| c.lost_policy = policy)
    });
    planner_error(&error)?;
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
    let (scenes, specs, error, policy) = episodes_of(&scenes, &planners, lost_policy)?;
    let ctx = context(adapter)?;
    let report = py.detach(|| {
        isolate::report::planners::bench_planners(&ctx, &scenes, &specs, |c| c.lost_policy = policy)
    });
    planner_error(&error)?;
    if !report.failed.is_empty() {
        return Err(PyRuntimeError::new_err(report.failed.join("; ")));
    }
    serde_json::to_string(&report).map_err(runtime)
}

type PlannerError = Arc<Mutex<Option<String>>>;

/// The scenes, planner specs, the slot a Python planner's error lands in, and the lost
/// policy of a run from Python.
fn episodes_of(
    scenes: &[String],
    planners: &[Bound<'_, PyAny>],
    lost_policy: &str,
) -> PyResult<(Vec<Scene>, Vec<PlannerSpec>, PlannerError, LostPolicy)> {
    let policy = self::lost_policy(lost_policy)?;
    let scenes: Vec<Scene> = scenes
        .iter()
        .map(|s| parse_scene(s))
        .collect::<PyResult<_>>()?;
    let error = Arc::new(Mutex::new(None));
    let specs: Vec<PlannerSpec> = planners
        .iter()
        .map(|p| planner_spec(p, error.clone()))
        .collect::<PyResult<_>>()?;
    Ok((scenes, specs, error, policy))
}

fn planner_error(error: &PlannerError) -> PyResult<()> {
    match lock(error).take() {
        Some(e) => Err(PyRuntimeError::new_err(format!(
            "a Python planner failed: {e}"
        ))),
        None => Ok(()),
    }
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
        self.env.reset(scene)?;
        self.views = self.env.take_views();
        Ok(())
    }

    fn step(&mut self, action: [f32; 4]) -> Result<Stepped, EpisodeError> {
        let plan = action_push(&self.env.workspace()?, action, &self.config);
        let (_, out) = self.env.step(plan)?;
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
        py.detach(|| st.reset(&scene)).map_err(runtime)?;
        s.observation(py)
    }

    /// Pushes along a normalised action `[x0, y0, x1, y1]` (-1..1 across the effective
    /// workspace); returns `(observation, reward, terminated, truncated, info)`.
    fn step<'py>(&self, py: Python<'py>, action: [f32; 4]) -> PyResult<StepTuple<'py>> {
        let mut s = lock(&self.state);
        let st: &mut EnvState = &mut s;
        let stepped = py.detach(|| st.step(action)).map_err(runtime)?;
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

/// A PNG as a numpy array: `uint8 [H, W, 3]` (RGB), `[H, W, 4]` (RGBA), `uint16 [H, W]`
/// (16-bit grey: the IDs and depth images) or `uint8 [H, W]`.
#[pyfunction]
fn read_png<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let img = py
        .detach(|| image::open(&path))
        .map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    Ok(match img {
        image::DynamicImage::ImageRgb8(b) => PyArray1::from_vec(py, b.into_raw())
            .reshape([h, w, 3])?
            .into_any(),
        image::DynamicImage::ImageRgba8(b) => PyArray1::from_vec(py, b.into_raw())
            .reshape([h, w, 4])?
            .into_any(),
        image::DynamicImage::ImageLuma16(b) => PyArray1::from_vec(py, b.into_raw())
            .reshape([h, w])?
            .into_any(),
        image::DynamicImage::ImageLuma8(b) => PyArray1::from_vec(py, b.into_raw())
            .reshape([h, w])?
            .into_any(),
        other => PyArray1::from_vec(py, other.to_rgb8().into_raw())
            .reshape([h, w, 3])?
            .into_any(),
    })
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
    m.add_function(wrap_pyfunction!(read_png, m)?)?;
    m.add("REGION_COLUMNS", REGION_COLUMNS)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
