//! From a label image's components to regions: the flood fill, and each region's
//! geometry, heights and bricks (a row of declared footprints, clusters, or one).

use glam::Vec2;

use super::super::shapes::Shapes;
use super::super::{Label, LabelImage};
use super::{
    bbox_of, footprint_yaw_deg, mean_px, outline_of, silhouette_px, split_into_bricks,
    BrickEstimate, Region, MIN_REGION_PX,
};
use crate::scene::camera::{Camera, Rays};
use crate::scene::BrickSpec;

/// The 8-connected components of a label image: the object of interest's pixels (all its
/// components together) and each noise component of at least `MIN_REGION_PX` pixels.
pub(super) fn components(labels: &LabelImage) -> (Vec<usize>, Vec<Vec<usize>>) {
    let size = labels.size_px as usize;
    let mut seen = vec![false; size * size];
    let mut interest_pixels: Vec<usize> = Vec::new();
    let mut noise = Vec::new();
    for start in 0..size * size {
        let label = labels.labels[start];
        if seen[start] || label == Label::Background {
            continue;
        }
        // Flood fill, 8-connected.
        let mut pixels = vec![start];
        seen[start] = true;
        let mut head = 0;
        while head < pixels.len() {
            let p = pixels[head];
            head += 1;
            let (x, y) = (p % size, p / size);
            for ny in y.saturating_sub(1)..=(y + 1).min(size - 1) {
                // q is the pixel index itself (pushed below), not only a subscript.
                #[allow(clippy::needless_range_loop)]
                for q in ny * size + x.saturating_sub(1)..=ny * size + (x + 1).min(size - 1) {
                    if !seen[q] && labels.labels[q] == label {
                        seen[q] = true;
                        pixels.push(q);
                    }
                }
            }
        }
        match label {
            Label::Interest => interest_pixels.extend(pixels),
            Label::Noise if pixels.len() >= MIN_REGION_PX => noise.push(pixels),
            _ => {}
        }
    }
    (interest_pixels, noise)
}

/// What turns a component's pixels into a [`Region`]: the label image (its heights), the
/// top camera, the shapes to fit, and what follows from them.
pub(super) struct RegionMaker<'a> {
    pub(super) labels: &'a LabelImage,
    pub(super) top: &'a Camera,
    /// The top camera's rays, its matrices inverted once.
    pub(super) rays: Rays,
    pub(super) shapes: &'a Shapes,
    /// The standard brick.
    pub(super) brick: BrickSpec,
    /// The label image's side, pixels.
    pub(super) size: usize,
    /// The plane pixels are unprojected onto (a brick's silhouette height), metres.
    pub(super) plane_z_m: f32,
    /// One brick top's area on the optical axis, pixels.
    pub(super) area1: f32,
    /// The object of interest's pixel box, if it is seen.
    pub(super) interest_bbox: Option<[u32; 4]>,
}

impl RegionMaker<'_> {
    /// A pixel position on the table plane (the silhouette plane), metres.
    fn to_m(&self, uv: Vec2) -> [f32; 2] {
        self.rays
            .onto_plane(uv, self.plane_z_m)
            .map_or([f32::NAN; 2], |p| [p.x, p.y])
    }

    fn outline(&self, pixels: &[usize]) -> Vec<[f32; 2]> {
        outline_of(pixels, self.size, &|uv| self.to_m(uv))
    }

    /// Whether a region with these pixels and box touches the object of interest.
    fn touches_interest(&self, pixels: &[usize], bbox: [u32; 4]) -> bool {
        let size = self.size;
        // Only a region whose box, grown by a pixel, meets the interest's box can touch it.
        let Some(ib) = self.interest_bbox else {
            return false;
        };
        if bbox[0] > ib[2] + 1 || ib[0] > bbox[2] + 1 || bbox[1] > ib[3] + 1 || ib[1] > bbox[3] + 1
        {
            return false;
        }
        pixels.iter().any(|&p| {
            let (x, y) = (p % size, p / size);
            (y.saturating_sub(1)..=(y + 1).min(size - 1)).any(|ny| {
                self.labels.labels
                    [ny * size + x.saturating_sub(1)..=ny * size + (x + 1).min(size - 1)]
                    .contains(&Label::Interest)
            })
        })
    }

    /// A percentile of a set of pixels' heights: the 80th is the top, robust to edge pixels.
    fn height_of(&self, pixels: &[usize], q: f32) -> f32 {
        if self.labels.height_m.is_empty() || pixels.is_empty() {
            return 0.0;
        }
        let mut h: Vec<f32> = pixels.iter().map(|&p| self.labels.height_m[p]).collect();
        let k = ((h.len() - 1) as f32 * q) as usize;
        *h.select_nth_unstable_by(k, f32::total_cmp).1
    }

    fn top_of(&self, pixels: &[usize]) -> f32 {
        self.height_of(pixels, 0.8)
    }

    /// The stack levels of a top at height `h`.
    fn levels_of(&self, h: f32) -> u32 {
        ((h / self.brick.size_m[2] as f32).round() as u32).max(1)
    }

    /// One brick of `units` footprints over `members`, centred on their mean pixel.
    fn estimate(&self, members: &[usize], units: u32, yaw_deg: f32) -> BrickEstimate {
        let c = mean_px(members, self.size);
        let h = self.top_of(members);
        let s = self.shapes.size_of(units);
        BrickEstimate {
            centroid_px: c.to_array(),
            centroid_m: self.to_m(c),
            area_px: members.len(),
            top_height_m: h,
            levels: self.levels_of(h),
            yaw_deg,
            size_m: [s[0], s[1]],
        }
    }

    /// The bricks of a region that is one row of declared footprints at one height, if it
    /// is one.
    fn row_bricks(&self, pixels: &[usize], outline: &[[f32; 2]]) -> Option<Vec<BrickEstimate>> {
        let size = self.size;
        let row = self.shapes.row_of(outline)?;
        let (pieces, members, units) =
            super::super::shapes::lay_row(&row, &self.shapes.split_row(row.units), pixels, &|p| {
                let centre = Vec2::new((p % size) as f32 + 0.5, (p / size) as f32 + 0.5);
                Vec2::from(self.to_m(centre))
            });
        // A row stands at one height: a stack in it is not a row of bricks.
        let level = |m: &Vec<usize>| self.levels_of(self.top_of(m));
        let flat = units
            .iter()
            .all(|u| !u.is_empty() && level(u) == level(&units[0]));
        flat.then(|| {
            pieces
                .iter()
                .zip(&members)
                .filter(|(_, m)| !m.is_empty())
                .map(|(&units, m)| {
                    let yaw = if units > 1 {
                        row.rect.long_yaw_deg
                    } else {
                        row.rect.long_yaw_deg % 90.0
                    };
                    self.estimate(m, units, yaw)
                })
                .collect::<Vec<_>>()
        })
    }

    /// The bricks of a region of `footprints` footprints split into clusters by k-means, the
    /// pairs whose union is a declared two-footprint shape merged.
    fn clustered_bricks(&self, pixels: &[usize], footprints: usize) -> Vec<BrickEstimate> {
        let clusters = split_into_bricks(pixels, self.size, footprints);
        let pairs = if self.shapes.size_of(2) == self.shapes.standard_m {
            Vec::new()
        } else {
            super::super::shapes::two_footprint_pairs(&clusters, self.shapes, &|m: &[usize]| {
                (self.outline(m), self.levels_of(self.top_of(m)))
            })
        };
        let mut out = Vec::with_capacity(clusters.len());
        let mut merged = vec![false; clusters.len()];
        for &(a, b, yaw) in &pairs {
            let union: Vec<usize> = clusters[a]
                .1
                .iter()
                .chain(&clusters[b].1)
                .copied()
                .collect();
            out.push(self.estimate(&union, 2, yaw));
            merged[a] = true;
            merged[b] = true;
        }
        for (k, (_, members)) in clusters.iter().enumerate() {
            if !merged[k] {
                out.push(self.estimate(members, 1, footprint_yaw_deg(&self.outline(members))));
            }
        }
        out
    }

    /// The region of `pixels`; with `split`, its bricks fitted (a row, clusters, or one).
    pub(super) fn region(&self, label: Label, pixels: &[usize], split: bool) -> Region {
        let size = self.size;
        let n = pixels.len() as f32;
        let (mut sx, mut sy) = (0.0f32, 0.0f32);
        for &p in pixels {
            sx += (p % size) as f32 + 0.5;
            sy += (p / size) as f32 + 0.5;
        }
        let bbox = bbox_of(pixels, size).unwrap_or([u32::MAX, u32::MAX, 0, 0]);
        let centroid_px = Vec2::new(sx / n, sy / n);
        let corner_a = self.to_m(Vec2::new(bbox[0] as f32, bbox[1] as f32));
        let corner_b = self.to_m(Vec2::new(bbox[2] as f32 + 1.0, bbox[3] as f32 + 1.0));
        // Footprints from the area (over the silhouette one footprint of the region's typical,
        // median, height would have there), then each footprint's stack height from depth.
        let whole_top_m = self.top_of(pixels);
        let at = self.to_m(centroid_px);
        let typical_m = self.height_of(pixels, 0.5).max(self.brick.size_m[2] as f32);
        let one = silhouette_px(self.top, &self.brick, Vec2::from(at), typical_m);
        let one = if one > 0.0 { one } else { self.area1 };
        let footprints = ((n / one).round() as usize).max(1);
        let outline = self.outline(pixels);
        let row_bricks = if split && footprints > 1 && !self.shapes.only_standard() {
            self.row_bricks(pixels, &outline)
        } else {
            None
        };
        let bricks: Vec<BrickEstimate> = if let Some(row) = row_bricks {
            row
        } else if split && footprints > 1 {
            self.clustered_bricks(pixels, footprints)
        } else {
            let mut only = self.estimate(pixels, 1, footprint_yaw_deg(&outline));
            only.centroid_px = centroid_px.to_array();
            only.centroid_m = self.to_m(centroid_px);
            only.top_height_m = whole_top_m;
            only.levels = self.levels_of(whole_top_m);
            vec![only]
        };
        let bricks_estimate = bricks
            .iter()
            .map(|b| b.levels as usize)
            .sum::<usize>()
            .max(1);
        Region {
            label,
            area_px: pixels.len(),
            centroid_px: centroid_px.to_array(),
            bbox_px: bbox,
            centroid_m: self.to_m(centroid_px),
            extent_m: [
                (corner_b[0] - corner_a[0]).abs(),
                (corner_b[1] - corner_a[1]).abs(),
            ],
            bricks_estimate,
            top_height_m: whole_top_m,
            touches_interest: label == Label::Noise && self.touches_interest(pixels, bbox),
            bricks,
            pixels: pixels.iter().map(|&p| p as u32).collect(),
            outline_m: outline,
        }
    }
}
