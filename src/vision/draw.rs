//! Pictures of what the planner sees: the label image in legend colours, and the regions
//! drawn over the top view.

use image::{Rgb, RgbImage};

use super::{Label, LabelImage, Perception};

/// Legend colour of each label in `labels.png`.
pub fn legend(label: Label) -> [u8; 3] {
    match label {
        Label::Background => [40, 40, 40],
        Label::Interest => [40, 220, 60],
        Label::Noise => [40, 90, 255],
    }
}

/// The label image in legend colours.
pub fn labels_image(labels: &LabelImage) -> RgbImage {
    let s = labels.size_px;
    RgbImage::from_fn(s, s, |x, y| Rgb(legend(labels.at(x, y))))
}

/// The top view scaled by `scale`, with each region's box (yellow for noise, white for
/// the object of interest), centroid (red cross) and per-brick estimates (magenta dots).
pub fn overlay(top_rgba: &[u8], size_px: u32, perception: &Perception, scale: u32) -> RgbImage {
    let s = size_px * scale;
    let mut img = RgbImage::from_fn(s, s, |x, y| {
        let i = (((y / scale) * size_px + x / scale) * 4) as usize;
        Rgb([top_rgba[i], top_rgba[i + 1], top_rgba[i + 2]])
    });
    let to_px = |c: [f32; 2]| (c[0] * scale as f32, c[1] * scale as f32);
    let regions = perception.interest.iter().chain(&perception.noise);
    for r in regions {
        let colour = if r.label == Label::Interest {
            [255, 255, 255]
        } else {
            [255, 220, 0]
        };
        let [x0, y0, x1, y1] = r.bbox_px.map(|v| v * scale);
        rect(&mut img, x0, y0, x1 + scale - 1, y1 + scale - 1, colour);
        let (cx, cy) = to_px(r.centroid_px);
        cross(&mut img, cx as i64, cy as i64, 3, [255, 0, 0]);
    }
    for r in &perception.noise {
        if r.bricks.len() < 2 {
            continue;
        }
        for b in &r.bricks {
            let (x, y) = to_px(b.centroid_px);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    put(&mut img, x as i64 + dx, y as i64 + dy, [255, 0, 255]);
                }
            }
        }
    }
    img
}

fn put(img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as u32) < img.width() && (y as u32) < img.height() {
        img.put_pixel(x as u32, y as u32, Rgb(c));
    }
}

fn rect(img: &mut RgbImage, x0: u32, y0: u32, x1: u32, y1: u32, c: [u8; 3]) {
    for x in x0..=x1 {
        put(img, x as i64, y0 as i64, c);
        put(img, x as i64, y1 as i64, c);
    }
    for y in y0..=y1 {
        put(img, x0 as i64, y as i64, c);
        put(img, x1 as i64, y as i64, c);
    }
}

fn cross(img: &mut RgbImage, x: i64, y: i64, r: i64, c: [u8; 3]) {
    for d in -r..=r {
        put(img, x + d, y, c);
        put(img, x, y + d, c);
    }
}
