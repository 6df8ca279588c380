//! The pictures of a run's report: an episode's top view before each push with the push
//! drawn (as the frames of its GIF and as one PNG a push for `report.html`), the final views
//! side by side, and the contact sheet of every episode's final views, labelled.

use image::{Rgb, RgbImage, RgbaImage};
use plotters::prelude::*;

use super::DrawError;
use crate::episode::EpisodeResult;
use crate::planner::PlannedPush;
use crate::render::ViewSet;
use crate::scene::camera::Camera;

/// The most episodes the contact sheet `final-views.png` shows (the first by scene, then
/// planner); every episode's final views are in `episodes/<scene>-<planner>-final.png`.
pub(crate) const SHEET_MAX_EPISODES: usize = 40;

/// The file (in `episodes/`) of push `order`'s picture (1-based) of episode `stem`
/// (`<scene>-<planner>`): the top view before it with the push drawn.
pub(crate) fn push_picture(stem: &str, order: usize) -> String {
    format!("{stem}-push-{order:02}.png")
}

/// The colour images of a view set, side by side, `gap` white pixels apart.
pub(crate) fn strip(views: &ViewSet, gap: u32) -> RgbImage {
    let s = views.views.first().map_or(1, |v| v.camera.width_px);
    let mut img = RgbImage::from_pixel(
        views.views.len().max(1) as u32 * (s + gap) - gap,
        s,
        Rgb([255, 255, 255]),
    );
    for (col, v) in views.views.iter().enumerate() {
        let x0 = col as u32 * (s + gap);
        for y in 0..s {
            for x in 0..s {
                let i = ((y * s + x) * 4) as usize;
                let c = &v.colour_rgba8[i..i + 3];
                img.put_pixel(x0 + x, y, Rgb([c[0], c[1], c[2]]));
            }
        }
    }
    img
}

/// Draws a line from `a` to `b` (pixels) on an RGBA frame.
fn line(frame: &mut RgbaImage, a: glam::Vec2, b: glam::Vec2, c: [u8; 4]) {
    let n = (a.distance(b).ceil() as usize).max(1);
    for i in 0..=n {
        let p = a.lerp(b, i as f32 / n as f32);
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (x, y) = (p.x as i64 + dx, p.y as i64 + dy);
            if x >= 0 && y >= 0 && (x as u32) < frame.width() && (y as u32) < frame.height() {
                frame.put_pixel(x as u32, y as u32, image::Rgba(c));
            }
        }
    }
}

/// How an episode's top view is cut and scaled for its pictures: the rows that show the
/// effective workspace (the square view reaches well past its far border), `scale` times.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TopCrop<'a> {
    camera: &'a Camera,
    row0: u32,
    scale: u32,
}

impl<'a> TopCrop<'a> {
    /// The crop of episode `e`'s top camera.
    pub(crate) fn of(e: &'a EpisodeResult, scale: u32) -> Option<TopCrop<'a>> {
        let camera = &e.initial_views.views.first()?.camera;
        let s = camera.width_px;
        let ws = e.workspace;
        let far = glam::Vec3::new(ws.centre_m()[0] as f32, ws.y_m[1] as f32 + 0.02, 0.0);
        let row0 = camera
            .project(far)
            .map_or(0, |uv| (uv.y.floor().max(0.0) as u32).min(s - 1));
        Some(TopCrop {
            camera,
            row0,
            scale,
        })
    }

    /// A top view (RGBA8, the camera's size) cut and scaled, with `plan` drawn as a red
    /// arrow from a yellow start.
    pub(crate) fn frame(&self, rgba: &[u8], plan: Option<&PlannedPush>) -> RgbaImage {
        let (s, scale, row0) = (self.camera.width_px, self.scale, self.row0);
        let rows = s - row0;
        let mut frame = RgbaImage::from_fn(s * scale, rows * scale, |x, y| {
            let i = (((row0 + y / scale) * s + x / scale) * 4) as usize;
            image::Rgba([rgba[i], rgba[i + 1], rgba[i + 2], 255])
        });
        if let Some(plan) = plan {
            let to_px = |p: glam::Vec2| {
                self.camera
                    .project(p.extend(0.0))
                    .map(|uv| (uv - glam::Vec2::new(0.0, row0 as f32)) * scale as f32)
                    .unwrap_or(glam::Vec2::ZERO)
            };
            let (a, b) = (
                to_px(plan.push.start_in_world),
                to_px(plan.push.end_in_world),
            );
            let red = [230, 30, 30, 255];
            line(&mut frame, a, b, red);
            let dir = (b - a).normalize_or_zero();
            let side = glam::Vec2::new(-dir.y, dir.x);
            let head = 4.0 * scale as f32;
            line(&mut frame, b, b - dir * head + side * head * 0.6, red);
            line(&mut frame, b, b - dir * head - side * head * 0.6, red);
            for r in 0..(scale + 1) {
                let r = glam::Vec2::splat(r as f32);
                line(&mut frame, a - r, a + r, [255, 255, 0, 255]);
            }
        }
        frame
    }
}

/// The animated top view of an episode, 3 x: each push's frame shown 0.7 s, the final
/// state 1.5 s.
pub(crate) fn episode_gif(e: &EpisodeResult) -> Result<Vec<u8>, image::ImageError> {
    let mut bytes = Vec::new();
    let Some(crop) = TopCrop::of(e, 3) else {
        return Ok(bytes);
    };
    {
        let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(&mut bytes, 10);
        encoder.set_repeat(image::codecs::gif::Repeat::Infinite)?;
        for (rgba, plan) in &e.frames {
            let frame = crop.frame(rgba, plan.as_ref());
            let delay =
                image::Delay::from_numer_denom_ms(if plan.is_some() { 700 } else { 1500 }, 1);
            encoder.encode_frame(image::Frame::from_parts(frame, 0, 0, delay))?;
        }
    }
    Ok(bytes)
}

/// Width of the contact sheet's label column, pixels.
const LABEL_W: u32 = 150;

/// A grid: one row per episode, its label (scene above planner) then its final views side
/// by side; `text` false leaves the labels out (no font).
pub(crate) fn contact_sheet(
    rows: &[(String, String, RgbImage)],
    text: bool,
) -> Result<RgbImage, DrawError> {
    let gap = 2;
    let strip_w = rows.first().map_or(128, |(_, _, s)| s.width());
    let row_h = rows.first().map_or(128, |(_, _, s)| s.height()) + gap;
    let (w, h) = (LABEL_W + strip_w, (rows.len().max(1) as u32) * row_h);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    if text {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        for (row, (scene, planner, _)) in rows.iter().enumerate() {
            let y = (row as u32 * row_h + row_h / 2) as i32;
            root.draw(&Text::new(scene.clone(), (6, y - 18), ("sans-serif", 16)))?;
            root.draw(&Text::new(
                planner.clone(),
                (6, y + 2),
                ("sans-serif", 16).into_font().color(&RGBColor(90, 90, 90)),
            ))?;
        }
        root.present()?;
    }
    let mut img = RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| DrawError::from("the sheet buffer has the wrong size"))?;
    for (row, (_, _, s)) in rows.iter().enumerate() {
        image::imageops::replace(
            &mut img,
            s,
            i64::from(LABEL_W),
            i64::from(row as u32 * row_h),
        );
    }
    Ok(img)
}
