//! Writing views to disk: colour PNG, 16-bit instance-ID PNG, 16-bit depth PNG in
//! millimetres, and the cameras as JSON. Every file is written atomically.

use std::path::{Path, PathBuf};

use image::{ImageBuffer, Luma, Rgb};

use super::{Camera, View, ViewSet};
use crate::fsutil::OutputDir;

/// A file that could not be encoded or written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// Encoding an image failed.
    #[error("{}: encoding failed", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] crate::fsutil::OutputError),
    /// `cameras.json` could not be serialised.
    #[error(transparent)]
    Json(#[from] crate::fsutil::JsonError),
}

/// The files `write_view_set` makes for `cameras`, in order.
pub fn file_names(cameras: &[&str]) -> Vec<String> {
    let mut names = Vec::new();
    for c in cameras {
        names.push(format!("{c}.png"));
        names.push(format!("{c}-ids.png"));
        names.push(format!("{c}-depth.png"));
    }
    names.push("cameras.json".to_string());
    names
}

/// PNG bytes of a view's colour image, RGB (the alpha the renderer keeps is always opaque,
/// and training code expects three channels).
pub(crate) fn colour_png(view: &View) -> Result<Vec<u8>, image::ImageError> {
    let c = &view.camera;
    let img: ImageBuffer<Rgb<u8>, _> =
        ImageBuffer::from_raw(c.width_px, c.height_px, rgb8(view)).ok_or_else(|| size_error(c))?;
    encode(img)
}

/// A view's colour as tight RGB bytes (its alpha dropped).
fn rgb8(view: &View) -> Vec<u8> {
    view.colour_rgba8
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect()
}

/// PNG bytes of a view's colour image after a JPEG round trip at `quality` (1-100): what a
/// camera that saves JPEGs would have written, its blocks and ringing, kept in a PNG so
/// that the dataset's layout does not change.
pub(crate) fn colour_png_via_jpeg(view: &View, quality: u8) -> Result<Vec<u8>, image::ImageError> {
    let c = &view.camera;
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, quality.clamp(1, 100)).encode(
        &rgb8(view),
        c.width_px,
        c.height_px,
        image::ExtendedColorType::Rgb8,
    )?;
    let decoded = image::load_from_memory_with_format(&jpeg, image::ImageFormat::Jpeg)?;
    encode(decoded.to_rgb8())
}

/// PNG bytes of the ID image, 16-bit grey (IDs above 65535 saturate).
pub(crate) fn ids_png(view: &View) -> Result<Vec<u8>, image::ImageError> {
    let c = &view.camera;
    let data: Vec<u16> = view
        .ids
        .iter()
        .map(|&i| i.min(u16::MAX as u32) as u16)
        .collect();
    let img: ImageBuffer<Luma<u16>, _> =
        ImageBuffer::from_raw(c.width_px, c.height_px, data).ok_or_else(|| size_error(c))?;
    encode(img)
}

/// PNG bytes of the depth image: 16-bit grey, millimetres, 0 where nothing was drawn.
pub(crate) fn depth_png(view: &View) -> Result<Vec<u8>, image::ImageError> {
    let c = &view.camera;
    let data: Vec<u16> = view
        .depth_m
        .iter()
        .map(|&d| (d * 1000.0).round().clamp(0.0, u16::MAX as f32) as u16)
        .collect();
    let img: ImageBuffer<Luma<u16>, _> =
        ImageBuffer::from_raw(c.width_px, c.height_px, data).ok_or_else(|| size_error(c))?;
    encode(img)
}

fn size_error(_c: &Camera) -> image::ImageError {
    image::ImageError::Parameter(image::error::ParameterError::from_kind(
        image::error::ParameterErrorKind::DimensionMismatch,
    ))
}

/// PNG bytes of any image buffer (the one place the program encodes PNGs), with the
/// `image` crate's default settings: its fastest deflate. Measured on a dataset's 312 images
/// (colour, 16-bit IDs and depth, 128 px): 0.06 ms an image for 1,093 kB; zlib level 3 would
/// take 0.58 ms for 832 kB (-24 %), "balanced" 1.0 ms for 793 kB. Encoding is then about
/// 0.2 % of a dataset image's time on lavapipe, so the speed is kept.
pub fn encode<P, C>(img: ImageBuffer<P, C>) -> Result<Vec<u8>, image::ImageError>
where
    P: image::Pixel + image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )?;
    Ok(bytes)
}

/// Writes every view's three PNGs and `cameras.json` into the output folder `out`.
pub fn write_view_set(out: &OutputDir, set: &ViewSet) -> Result<Vec<PathBuf>, WriteError> {
    let mut written = Vec::new();
    let mut put = |name: String, bytes: Result<Vec<u8>, image::ImageError>| {
        let bytes = bytes.map_err(|source| WriteError::Encode {
            path: out.path().join(&name),
            source,
        })?;
        written.push(out.write(Path::new(&name), &bytes)?);
        Ok::<(), WriteError>(())
    };
    for v in &set.views {
        let name = &v.camera.name;
        put(format!("{name}.png"), colour_png(v))?;
        put(format!("{name}-ids.png"), ids_png(v))?;
        put(format!("{name}-depth.png"), depth_png(v))?;
    }
    let cameras: Vec<&Camera> = set.views.iter().map(|v| &v.camera).collect();
    let json = serde_json::json!({
        "format": "isolate-cameras/1",
        "convention": "world_from_camera maps OpenCV camera coordinates (x right, y down, z forward) to the world frame (table top z = 0, x right, y away from the robot, z up), row-major; K is in pixels with the origin at the top-left corner of the top-left pixel",
        "cameras": cameras,
    });
    let bytes = crate::fsutil::json::pretty("cameras.json", &json)?;
    put("cameras.json".to_string(), Ok(bytes))?;
    Ok(written)
}
