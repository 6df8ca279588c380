//! Planners written in Python, and runs that Python can interrupt.
//!
//! A Python planner's push is checked before the arm moves: points finite and within
//! [`TABLE_MARGIN_M`] of the table (a push may sweep a brick off its edge), a speed of at least
//! [`MIN_PUSH_SPEED_M_PER_S`], a `reason` of at most [`MAX_REASON_CHARS`]. Whatever a
//! planner raises (a `ValueError` of these checks, its own exception, `KeyboardInterrupt`,
//! `SystemExit`) stops the run at the next push and is raised again, as it was, by the
//! call that started the run; so is a Ctrl-C (SIGINT) that arrives while the run is under
//! way, within a second (the run checks for signals every 20 ms and stops before the next
//! push).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use isolate::physics::{MAX_PUSH_COORDINATE_M, MIN_PUSH_SPEED_M_PER_S};
use isolate::planner::{PlannedPush, Planner, PlannerConfig, PlannerKind, PlannerSpec};
use isolate::scene::Rect;
use isolate::vision::Perception;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple, PyType};

use crate::{lock, PyPerception};

/// The longest `reason` a planner may give, in characters.
pub const MAX_REASON_CHARS: usize = 1000;
/// How far beyond the table's edge a push's points may be, metres: far enough to sweep a
/// brick off the edge, and no brick lies further.
pub const TABLE_MARGIN_M: f64 = 0.5;

/// A piece of Python work a run's worker thread hands to the thread that started the run.
type Call = Box<dyn FnOnce(Python<'_>) + Send>;

/// What stops a run early: the first error a Python planner raised (or a signal's), and the
/// flag every episode checks before its next push; and the queue of Python calls (a
/// planner's `plan`, a planner class made for an episode), which the run's own thread makes.
#[derive(Clone)]
pub struct RunGuard {
    error: Arc<Mutex<Option<PyErr>>>,
    cancel: Arc<AtomicBool>,
    calls: std::sync::mpsc::Sender<Call>,
    queue: Arc<Mutex<std::sync::mpsc::Receiver<Call>>>,
    /// Whether [`RunGuard::watch`] is taking calls (otherwise a call runs where it is made).
    watching: Arc<AtomicBool>,
}

impl Default for RunGuard {
    fn default() -> Self {
        let (calls, queue) = std::sync::mpsc::channel();
        RunGuard {
            error: Arc::default(),
            cancel: Arc::default(),
            calls,
            queue: Arc::new(Mutex::new(queue)),
            watching: Arc::default(),
        }
    }
}

impl RunGuard {
    /// Keeps `e` (the first one only) and stops the run.
    fn fail(&self, e: PyErr) {
        lock(&self.error).get_or_insert(e);
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// The flag the episodes check.
    pub fn cancel_flag(&self) -> Arc<AtomicBool> {
        self.cancel.clone()
    }

    fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// The error that stopped the run, raised as it was.
    pub fn raise(&self) -> PyResult<()> {
        match lock(&self.error).take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Runs Python code `f` for a worker thread of the run: on the thread that started the
    /// run (Python's main thread, where a Ctrl-C raises `KeyboardInterrupt` in the code
    /// running, even in a `while True: pass` or a `time.sleep`), which [`RunGuard::watch`]
    /// hands it to; where no run is watched, here.
    fn call<R: Send + 'static>(
        &self,
        f: impl FnOnce(Python<'_>) -> PyResult<R> + Send + 'static,
    ) -> PyResult<R> {
        if !self.watching.load(Ordering::Acquire) {
            return Python::attach(f);
        }
        let (reply, answer) = std::sync::mpsc::sync_channel(1);
        let call: Call = Box::new(move |py| {
            let _ = reply.send(f(py));
        });
        if self.calls.send(call).is_err() {
            return Err(PyRuntimeError::new_err(
                "the run stopped taking Python calls",
            ));
        }
        answer.recv().unwrap_or_else(|_| {
            Err(PyRuntimeError::new_err(
                "the run stopped before the Python call was made",
            ))
        })
    }

    /// Runs `work` on a thread of its own while this thread, holding the GIL only to do
    /// so, makes the run's Python calls and checks for signals (Ctrl-C) at least every
    /// 20 ms; a signal's exception stops the run ([`RunGuard::raise`] gives it).
    pub fn watch<T: Send>(&self, py: Python<'_>, work: impl FnOnce() -> T + Send) -> PyResult<T> {
        self.watching.store(true, Ordering::Release);
        let result = py.detach(|| {
            let queue = lock(&self.queue);
            std::thread::scope(|scope| {
                let handle = scope.spawn(work);
                while !handle.is_finished() {
                    let tick = std::time::Duration::from_millis(20);
                    if let Ok(call) = queue.recv_timeout(tick) {
                        Python::attach(call);
                    }
                    if let Err(e) = Python::attach(|py| py.check_signals()) {
                        self.fail(e);
                    }
                }
                handle
                    .join()
                    .map_err(|_| PyRuntimeError::new_err("a run panicked"))
            })
        });
        self.watching.store(false, Ordering::Release);
        result
    }
}

/// A planner written in Python: a callable `f(perception) -> push or None`. A class is
/// instantiated once per episode (so it may keep state); any other callable is called as
/// it is. A push is `(start, end)` or `(start, end, target)` (world x, y pairs, metres; the
/// target, the point it is sent for, defaults to the start; tuples, lists or numpy arrays)
/// or a dict with `start`, `end` and optionally `target`, `speed_m_per_s`, `reason`.
struct PyPlanner {
    call: Arc<Py<PyAny>>,
    config: Arc<PlannerConfig>,
    guard: RunGuard,
}

/// A point `(x, y)` in world metres: a pair of numbers (tuple, list, numpy array).
pub fn point(v: &Bound<'_, PyAny>, what: &str) -> PyResult<glam::Vec2> {
    let xy: Vec<f64> = v.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "the planner's {what} must be a pair of numbers (x, y) in metres, not {}",
            v.get_type()
                .name()
                .map_or("that".to_string(), |n| n.to_string())
        ))
    })?;
    let [x, y] = xy[..] else {
        return Err(PyValueError::new_err(format!(
            "the planner's {what} has {} numbers: a point is (x, y) in metres",
            xy.len()
        )));
    };
    if !(x.is_finite() && y.is_finite()) {
        return Err(PyValueError::new_err(format!(
            "the planner's {what} is not finite: ({x}, {y})"
        )));
    }
    let limit = f64::from(MAX_PUSH_COORDINATE_M);
    if x.abs() > limit || y.abs() > limit {
        return Err(PyValueError::new_err(format!(
            "the planner's {what} ({x}, {y}) is more than {limit} m from the world origin: beyond any table"
        )));
    }
    Ok(glam::Vec2::new(x as f32, y as f32))
}

fn speed_of(v: &Bound<'_, PyAny>) -> PyResult<f32> {
    let speed: f64 = v.extract().map_err(|_| {
        PyTypeError::new_err("the planner's speed_m_per_s must be a number (metres a second)")
    })?;
    if !(speed.is_finite() && speed >= f64::from(MIN_PUSH_SPEED_M_PER_S) && speed <= 10.0) {
        return Err(PyValueError::new_err(format!(
            "the planner's speed_m_per_s is {speed}: at least {MIN_PUSH_SPEED_M_PER_S} m/s (slower pushes would take minutes), at most 10 (the arm's joints cap it anyway)"
        )));
    }
    Ok(speed as f32)
}

fn reason_of(v: &Bound<'_, PyAny>) -> PyResult<String> {
    let reason: String = v
        .extract()
        .map_err(|_| PyTypeError::new_err("the planner's reason must be a str"))?;
    let n = reason.chars().count();
    if n > MAX_REASON_CHARS {
        return Err(PyValueError::new_err(format!(
            "the planner's reason is {n} characters: at most {MAX_REASON_CHARS} (it is stored with every push)"
        )));
    }
    Ok(reason)
}

/// Refuses a point more than [`TABLE_MARGIN_M`] beyond the table.
fn on_table(p: glam::Vec2, table: &Rect, what: &str) -> PyResult<()> {
    let m = TABLE_MARGIN_M;
    let (x, y) = (f64::from(p.x), f64::from(p.y));
    let inside = (table.x_m[0] - m..=table.x_m[1] + m).contains(&x)
        && (table.y_m[0] - m..=table.y_m[1] + m).contains(&y);
    if inside {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "the planner's {what} ({x}, {y}) is more than {m} m off the table (x {:?}, y {:?} m)",
            table.x_m, table.y_m
        )))
    }
}

/// A planner's answer as a push (`None`: nothing to push), checked against `table`.
pub fn parse_push(
    v: &Bound<'_, PyAny>,
    config: &PlannerConfig,
    table: &Rect,
) -> PyResult<Option<PlannedPush>> {
    let Some(planned) = parse_push_unchecked(v, config)? else {
        return Ok(None);
    };
    on_table(planned.push.start_in_world, table, "start")?;
    on_table(planned.push.end_in_world, table, "end")?;
    Ok(Some(planned))
}

fn parse_push_unchecked(
    v: &Bound<'_, PyAny>,
    config: &PlannerConfig,
) -> PyResult<Option<PlannedPush>> {
    if v.is_none() {
        return Ok(None);
    }
    let (start, end, target, speed, reason) = if let Ok(d) = v.cast::<PyDict>() {
        let get = |k: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
            Ok(d.get_item(k)?.filter(|x| !x.is_none()))
        };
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
        let target = get("target")?.map_or(Ok(start), |t| point(&t, "target"))?;
        let speed =
            get("speed_m_per_s")?.map_or(Ok(config.push_speed_m_per_s), |s| speed_of(&s))?;
        let reason = get("reason")?.map_or(Ok("python planner".to_string()), |r| reason_of(&r))?;
        for key in d.keys() {
            let key: String = key.extract().unwrap_or_default();
            if !["start", "end", "target", "speed_m_per_s", "reason"].contains(&key.as_str()) {
                return Err(PyValueError::new_err(format!(
                    "the planner's push has a key {key:?}: the keys are start, end, target, speed_m_per_s and reason"
                )));
            }
        }
        (start, end, target, speed, reason)
    } else {
        let items: Vec<Bound<'_, PyAny>> = if let Ok(t) = v.cast::<PyTuple>() {
            t.iter().collect()
        } else {
            v.extract().map_err(|_| {
                PyTypeError::new_err(
                    "the planner must return None, (start, end), (start, end, target) or a dict",
                )
            })?
        };
        if !(2..=3).contains(&items.len()) {
            return Err(PyValueError::new_err(format!(
                "the planner returned {} items: expected (start, end) or (start, end, target)",
                items.len()
            )));
        }
        let start = point(&items[0], "start")?;
        let end = point(&items[1], "end")?;
        let target = match items.get(2) {
            Some(t) => point(t, "target")?,
            None => start,
        };
        (
            start,
            end,
            target,
            config.push_speed_m_per_s,
            "python planner".to_string(),
        )
    };
    Ok(Some(PlannedPush {
        push: isolate::physics::Push::new(start, end).with_speed(speed),
        target_m: target.to_array(),
        reason,
    }))
}

impl Planner for PyPlanner {
    fn plan(&mut self, perception: &Perception) -> Option<PlannedPush> {
        if self.guard.cancelled() {
            return None;
        }
        let call = self.call.clone();
        let config = self.config.clone();
        let perception = perception.clone();
        let result = self.guard.call(move |py| {
            py.check_signals()?;
            let table = perception.table;
            let p = Py::new(py, PyPerception { inner: perception })?;
            let out = call.bind(py).call1((p,))?;
            parse_push(&out, &config, &table)
        });
        match result {
            Ok(push) => push,
            Err(e) => {
                // The run stops; the call that started it raises `e`.
                self.guard.fail(e);
                None
            }
        }
    }
}

/// A planner named (`"paper"`, `"naive"`, `"lookahead"`) or given as a callable.
pub fn planner_spec(p: &Bound<'_, PyAny>, guard: &RunGuard) -> PyResult<PlannerSpec> {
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
        return Err(PyTypeError::new_err(
            "a planner is a name or a callable taking a Perception",
        ));
    }
    let is_class = p.is_instance_of::<PyType>();
    let name: String = p
        .getattr("__name__")
        .and_then(|n| n.extract())
        .unwrap_or_else(|_| "python".to_string());
    let obj: Arc<Py<PyAny>> = Arc::new(p.clone().unbind());
    let guard = guard.clone();
    Ok(PlannerSpec::boxed(name, move |config| {
        let obj = obj.clone();
        let call = guard.call(move |py| {
            if is_class {
                obj.bind(py).call0().map(Bound::unbind)
            } else {
                Ok(obj.clone_ref(py))
            }
        });
        match call {
            Ok(call) => Box::new(PyPlanner {
                call: Arc::new(call),
                config: Arc::new(config.clone()),
                guard: guard.clone(),
            }),
            Err(e) => {
                guard.fail(e);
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
