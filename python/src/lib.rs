//! `isolate._isolate`: the Rust side of the Python package. The Python modules next to it
//! (`isolate/env.py`, `isolate/vector.py`, ...) build the gymnasium environments, the
//! planner interface and the dataset reader on top of it.
//!
//! Images cross into numpy without a copy: each view's buffers move into the arrays that
//! hold them. Physics and rendering run with the GIL released; a planner written in Python
//! takes it back only while it is called.

use isolate::episode::LostPolicy;
use isolate::planner::{PlannerConfig, PlannerSpec};
use isolate::scene::generate::{paper_config, random_scene, Pattern, PAPER_SEED};
use isolate::scene::Scene;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

mod context;
mod convert;
mod env;
mod files;
mod planner;
mod settings;
mod steps;

use context::{context, lock, lost_policy, parse_scene, runtime};
use convert::{serde_py, PyPerception, REGION_COLUMNS};
use env::{make_env, PyEnv, PyVecEnv};
use planner::{planner_spec, RunGuard};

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
            c.env.lost_policy = policy;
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
            c.env.lost_policy = policy;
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
    if scenes.is_empty() {
        return Err(PyValueError::new_err(
            "no scene to run: give scene texts, paths, \"paper-NN\" or a folder",
        ));
    }
    if planners.is_empty() {
        return Err(PyValueError::new_err(
            "no planner to run: give a name (\"paper\", \"naive\", \"lookahead\"), a callable or a list of them",
        ));
    }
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
        .map_err(|e| PyValueError::new_err(isolate::error::chain_text(&e)))?
        .to_json_string())
}

/// The paper's configuration `kind` (1-10) as JSON text.
#[pyfunction]
#[pyo3(signature = (kind, seed = PAPER_SEED))]
fn paper_scene_json(kind: u8, seed: u64) -> PyResult<String> {
    Ok(paper_config(kind, seed)
        .map_err(|e| PyValueError::new_err(isolate::error::chain_text(&e)))?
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
fn bench_rust_steps<'py>(
    py: Python<'py>,
    scenes: Vec<String>,
    actions: Vec<[f32; 4]>,
    settings: PyRef<'_, settings::EnvSettings>,
) -> PyResult<Bound<'py, PyAny>> {
    let scenes: Vec<Scene> = scenes
        .iter()
        .map(|s| parse_scene(s))
        .collect::<PyResult<_>>()?;
    let mut s = make_env(&settings, true, 0)?;
    let report = py
        .detach(|| steps::env_steps(&mut s.env, &scenes, &actions))
        .map_err(runtime)?;
    serde_py(py, &report)
}

#[pymodule]
fn _isolate(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<settings::EnvSettings>()?;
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
    // Whether `record=` works: the extension was built with the `rerun` feature.
    m.add("RERUN", isolate::record::RrdWriter::available())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
