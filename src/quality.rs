//! Image quality of the object of interest, from the ID images of the evaluation cameras:
//! the paper isolates the object "for the purpose of obtaining a better-quality training
//! image"; this measures that quality.
//!
//! For each camera: `visibility` is the object's visible pixels over its pixels when drawn
//! alone (an extra render with only it in the scene); `clutter` is the share of the pixels
//! in a ring around its projected box (the box grown by half its width and height on every
//! side, minus the box) that show noise bricks; `in_view` says it is on the table and its
//! whole projection lies inside the image; `score = visibility * (1 - clutter)`. An
//! episode's quality is the mean score over `eval-1..3`.

use crate::gpu::{GpuContext, GpuError};
use crate::render::{InstanceBits, Renderer, View, ViewSet, ID_FIRST_BRICK};
use crate::scene::snapshot::Snapshot;
use crate::scene::Role;

/// One camera's figures.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ViewQuality {
    /// Camera name.
    pub camera: String,
    /// Visible share of the object of interest, 0..1.
    pub visibility: f64,
    /// Share of the ring around it that shows noise, 0..1.
    pub clutter: f64,
    /// On the table and wholly inside the image.
    pub in_view: bool,
    /// visibility x (1 - clutter).
    pub score: f64,
}

/// All cameras' figures and the episode-level score.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Quality {
    /// Per camera, in render order (top first).
    pub cameras: Vec<ViewQuality>,
    /// Mean score over the evaluation cameras.
    pub score: f64,
}

impl Quality {
    /// The quality of no views: no camera scored, score 0.
    pub(crate) fn none() -> Quality {
        Quality {
            cameras: Vec::new(),
            score: 0.0,
        }
    }
}

/// The figures of one view, given the pixels the object covers when nothing hides it
/// (`mask`, row-major like the view's images).
fn view_quality_of_mask(
    view: &View,
    mask: &[bool],
    interest: usize,
    noise_ids: &dyn Fn(u32) -> bool,
) -> ViewQuality {
    let id = ID_FIRST_BRICK + interest as u32;
    let (w, h) = (view.camera.width_px as i64, view.camera.height_px as i64);
    let full = mask.iter().filter(|&&m| m).count();
    let visible = view.ids.iter().filter(|&&i| i == id).count();
    let name = view.camera.name.clone();
    if full == 0 {
        return ViewQuality {
            camera: name,
            visibility: 0.0,
            clutter: 0.0,
            in_view: false,
            score: 0.0,
        };
    }
    let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
    for (k, &covered) in mask.iter().enumerate() {
        if covered {
            let (x, y) = (k as i64 % w, k as i64 / w);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
    }
    let in_view = x0 > 0 && y0 > 0 && x1 < w - 1 && y1 < h - 1;
    let (gx, gy) = ((x1 - x0 + 1) / 2, (y1 - y0 + 1) / 2);
    let (mut ring, mut noisy) = (0usize, 0usize);
    for y in (y0 - gy).max(0)..=(y1 + gy).min(h - 1) {
        for x in (x0 - gx).max(0)..=(x1 + gx).min(w - 1) {
            if x >= x0 && x <= x1 && y >= y0 && y <= y1 {
                continue;
            }
            ring += 1;
            if noise_ids(view.ids[(y * w + x) as usize]) {
                noisy += 1;
            }
        }
    }
    let visibility = (visible as f64 / full as f64).min(1.0);
    let clutter = if ring == 0 {
        0.0
    } else {
        noisy as f64 / ring as f64
    };
    ViewQuality {
        camera: name,
        visibility,
        clutter,
        in_view,
        score: visibility * (1.0 - clutter),
    }
}

/// Scores `views` (rendered from `snapshot`) by rendering the object of interest alone.
pub fn score(
    ctx: &GpuContext,
    renderer: &mut Renderer,
    snapshot: &Snapshot,
    views: &ViewSet,
    interest: usize,
) -> Result<Quality, GpuError> {
    let alone_snapshot = Snapshot {
        bricks: snapshot
            .bricks
            .iter()
            .filter(|b| b.index == interest)
            .cloned()
            .collect(),
        ..snapshot.clone()
    };
    let cameras: Vec<_> = views.views.iter().map(|v| v.camera.clone()).collect();
    let alone = renderer.render_with_cameras(ctx, &alone_snapshot, &cameras)?;
    let id = ID_FIRST_BRICK + interest as u32;
    let masks: Vec<Vec<bool>> = alone
        .views
        .iter()
        .map(|a| a.ids.iter().map(|&i| i == id).collect())
        .collect();
    Ok(quality_of_masks(snapshot, views, &masks, interest))
}

/// Scores `views` (rendered from `snapshot`) with the object of interest's amodal masks in
/// the same views (from [`Renderer::render_with_amodal`]) in place of a render of it
/// alone: no render at all. The mask is the object with nothing in front of it, the robot
/// included.
pub(crate) fn score_with_amodal(
    snapshot: &Snapshot,
    views: &ViewSet,
    amodal: &[InstanceBits],
    interest: usize,
) -> Quality {
    let masks: Vec<Vec<bool>> = amodal.iter().map(|a| a.brick_mask(interest)).collect();
    quality_of_masks(snapshot, views, &masks, interest)
}

/// The quality of `views` given the object of interest's unhidden pixels in each.
fn quality_of_masks(
    snapshot: &Snapshot,
    views: &ViewSet,
    masks: &[Vec<bool>],
    interest: usize,
) -> Quality {
    let is_noise = |id: u32| {
        id >= ID_FIRST_BRICK
            && snapshot
                .brick((id - ID_FIRST_BRICK) as usize)
                .is_some_and(|b| b.role == Role::Noise)
    };
    let cameras: Vec<ViewQuality> = views
        .views
        .iter()
        .zip(masks)
        .map(|(v, m)| view_quality_of_mask(v, m, interest, &is_noise))
        .collect();
    let eval: Vec<f64> = cameras
        .iter()
        .filter(|c| c.camera.starts_with("eval"))
        .map(|c| c.score)
        .collect();
    let score = if eval.is_empty() {
        0.0
    } else {
        eval.iter().sum::<f64>() / eval.len() as f64
    };
    Quality { cameras, score }
}
