//! Engine values as Python objects: JSON as dicts, views and regions as numpy arrays, the
//! perception as a class.

use isolate::planner::PlannerConfig;
use isolate::render::View;
use isolate::scene::Rect;
use isolate::vision::{Perception, Region};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::context::runtime;
use crate::planner;

/// A serde value as the Python object json.loads would give (numbers exact: an f32
/// becomes the float of the same value).
pub(crate) fn to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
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

pub(crate) fn serde_py<'py>(
    py: Python<'py>,
    v: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    let value = serde_json::to_value(v).map_err(runtime)?;
    to_py(py, &value)
}

pub(crate) fn rect_py<'py>(py: Python<'py>, r: &Rect) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("x_m", (r.x_m[0], r.x_m[1]))?;
    d.set_item("y_m", (r.y_m[0], r.y_m[1]))?;
    Ok(d)
}

/// A view's buffers as numpy arrays, moved (not copied): colour `uint8 [H, W, 4]` (RGBA;
/// Python slices off alpha as a view), IDs `uint32 [H, W]`, depth `float32 [H, W]` (metres
/// along the optical axis, 0 where nothing was drawn).
pub(crate) fn view_py<'py>(py: Python<'py>, v: View) -> PyResult<Bound<'py, PyDict>> {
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
pub(crate) const REGION_COLUMNS: usize = 8;

pub(crate) fn regions_array<'py>(py: Python<'py>, p: &Perception) -> PyResult<Bound<'py, PyAny>> {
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
pub(crate) struct PyPerception {
    pub(crate) inner: Perception,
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
    /// `top_height_m`, `levels`, `yaw_deg`, `size_m`: the footprint fitted, a 2x4's long
    /// side first along `yaw_deg`).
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
