//! Files read from Python, through the engine's reader: regular files only (a FIFO or a
//! device is refused at once, never read), each kind within its size limit, errors naming
//! the file.

use std::path::PathBuf;

use isolate::error::chain_text;
use isolate::fsutil::read::{Limit, COCO_FILE, SAMPLE_FILE, SCENE_FILE};
use isolate::fsutil::ReadError;
use isolate::scene::{Scene, SceneError};
use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyValueError};
use pyo3::prelude::*;

/// A read error as the exception Python users expect: `FileNotFoundError`, `OSError`, or
/// `ValueError` for a file that is not one the program reads (a FIFO, a device, too large).
pub fn read_error(e: ReadError) -> PyErr {
    match &e {
        ReadError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(chain_text(&e))
        }
        ReadError::Io { .. } => PyOSError::new_err(chain_text(&e)),
        _ => PyValueError::new_err(chain_text(&e)),
    }
}

/// A scene error as a Python exception.
pub fn scene_error(e: SceneError) -> PyErr {
    match e {
        SceneError::Read(r) => read_error(r),
        other => PyValueError::new_err(chain_text(&other)),
    }
}

fn limit(kind: &str) -> PyResult<Limit> {
    match kind {
        "scene" => Ok(SCENE_FILE),
        "coco" => Ok(COCO_FILE),
        "sample" => Ok(SAMPLE_FILE),
        other => Err(PyValueError::new_err(format!(
            "file kind {other:?}: expected \"scene\", \"coco\" or \"sample\""
        ))),
    }
}

/// A scene file's JSON text, checked: read as `isolate run --scene` reads it (a regular
/// file of at most 1 MiB), every problem named with the file's path.
#[pyfunction]
pub fn load_scene_json(py: Python<'_>, path: PathBuf) -> PyResult<String> {
    let scene = py.detach(|| Scene::load(&path)).map_err(scene_error)?;
    Ok(scene.to_json_string())
}

/// The bytes of a file of `kind` (`"scene"`, `"coco"`, `"sample"`), read within its limit.
/// The Python `bytes` object is allocated fallibly: a file too large for the memory left is
/// a `MemoryError` naming it, not a panic.
#[pyfunction]
pub fn read_file<'py>(
    py: Python<'py>,
    path: PathBuf,
    kind: &str,
) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
    let limit = limit(kind)?;
    let bytes = py
        .detach(|| isolate::fsutil::read_file(&path, limit))
        .map_err(read_error)?;
    pyo3::types::PyBytes::new_with(py, bytes.len(), |buf| {
        buf.copy_from_slice(&bytes);
        Ok(())
    })
    .map_err(|_| {
        pyo3::exceptions::PyMemoryError::new_err(format!(
            "{}: {} bytes read, but no memory is left for them as a Python bytes object",
            path.display(),
            bytes.len()
        ))
    })
}

/// A PNG as a numpy array: `uint8 [H, W, 3]` (RGB), `[H, W, 4]` (RGBA), `uint16 [H, W]`
/// (16-bit grey: the IDs and depth images) or `uint8 [H, W]`. Read as a dataset sample file
/// (a regular file of at most 16 MiB).
#[pyfunction]
pub fn read_png<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let img = py.detach(|| -> PyResult<image::DynamicImage> {
        let bytes = isolate::fsutil::read_file(&path, SAMPLE_FILE).map_err(read_error)?;
        image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
            .map_err(|e| PyValueError::new_err(format!("{}: {e}", path.display())))
    })?;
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
