//! The GPU context every environment of the process shares, and small helpers.

use std::path::Path;
use std::sync::{Arc, Mutex, MutexGuard, OnceLock};

use isolate::episode::{Env, LostPolicy};
use isolate::gpu::{AdapterChoice, GpuContext};
use isolate::scene::Scene;
use isolate::vision::Perceiver;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub(crate) type RsEnv = Env<Arc<GpuContext>, Box<Perceiver>>;
pub(crate) type Contexts = Mutex<Vec<(AdapterChoice, Arc<GpuContext>)>>;
/// `(observation, reward, terminated, truncated, info)`.
pub(crate) type StepTuple<'py> = (Bound<'py, PyDict>, f64, bool, bool, Bound<'py, PyAny>);

/// One GPU context per adapter choice, shared by every environment of the process.
pub(crate) fn context(adapter: &str) -> PyResult<Arc<GpuContext>> {
    static CONTEXTS: OnceLock<Contexts> = OnceLock::new();
    let choice = adapter_choice(adapter)?;
    let mut all = CONTEXTS
        .get_or_init(|| Mutex::new(Vec::new()))
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((_, ctx)) = all.iter().find(|(c, _)| *c == choice) {
        return Ok(ctx.clone());
    }
    let ctx = Arc::new(GpuContext::new(choice).map_err(runtime)?);
    all.push((choice, ctx.clone()));
    Ok(ctx)
}

/// An adapter choice by its name.
pub(crate) fn adapter_choice(adapter: &str) -> PyResult<AdapterChoice> {
    match adapter {
        "auto" => Ok(AdapterChoice::Auto),
        "gpu" => Ok(AdapterChoice::Gpu),
        "software" => Ok(AdapterChoice::Software),
        other => Err(PyValueError::new_err(format!(
            "adapter {other:?}: expected \"auto\", \"gpu\" or \"software\""
        ))),
    }
}

/// An error and its causes ([`isolate::error::Chain`]) as a Python `RuntimeError`.
pub(crate) fn runtime(e: impl std::error::Error + 'static) -> PyErr {
    PyRuntimeError::new_err(isolate::error::chain_text(&e))
}

pub(crate) fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Locks an environment's mutex from a thread that holds the GIL, releasing the GIL while it
/// waits: two Python threads stepping one environment take turns, where waiting with the
/// GIL held would deadlock against the holder, which needs the GIL to build its
/// observation.
pub(crate) fn lock_env<'a, T>(py: Python<'_>, m: &'a Mutex<T>) -> MutexGuard<'a, T> {
    use pyo3::sync::MutexExt;
    m.lock_py_attached(py)
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// A scene from its JSON text (at most a scene file's 1 MiB).
pub(crate) fn parse_scene(json: &str) -> PyResult<Scene> {
    let max = isolate::scene::MAX_FILE_BYTES;
    if json.len() as u64 > max {
        return Err(PyValueError::new_err(format!(
            "<scene from Python>: {} bytes of scene text, more than a scene file may hold ({max} bytes)",
            json.len()
        )));
    }
    Scene::from_json_str(json, Path::new("<scene from Python>"))
        .map_err(|e| PyValueError::new_err(isolate::error::chain_text(&e)))
}

pub(crate) fn lost_policy(s: &str) -> PyResult<LostPolicy> {
    match s {
        "remove" => Ok(LostPolicy::Remove),
        "keep" => Ok(LostPolicy::Keep),
        other => Err(PyValueError::new_err(format!(
            "lost_policy {other:?}: expected \"remove\" or \"keep\""
        ))),
    }
}
