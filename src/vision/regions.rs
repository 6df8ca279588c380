//! Regions: connected components of the interest and noise labels, their geometry on the
//! table plane, and per-brick estimates inside regions that hold several bricks (the
//! paper's Fig. 7 failure, "a cluster of loosely positioned objects as a singular large
//! object").

use glam::Vec2;

use super::shapes::Shapes;
use super::{Label, LabelImage};
use crate::robot::Youbot;
use crate::scene::camera::Camera;
use crate::scene::{BrickSpec, Rect};
use maker::{components, RegionMaker};

mod maker;

/// Region centroids are unprojected onto the plane at this many brick heights above the
/// table. The top camera sees a brick's top face and the side faces turned towards it, so
/// the centroid of its silhouette lies below the top face; on the ten configurations the
/// worst centroid error of lone bricks is 1.3 mm at 0.6 brick heights, 3.0 mm at the top face.
pub(crate) const SILHOUETTE_HEIGHT: f32 = 0.6;

/// Components smaller than this many pixels are specks, not bricks.
pub(crate) const MIN_REGION_PX: usize = 4;

/// One brick's estimated place inside a region.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BrickEstimate {
    /// Centre in the top view, pixels.
    pub centroid_px: [f32; 2],
    /// Centre on the table plane (world frame x, y), metres.
    pub centroid_m: [f32; 2],
    /// Pixels assigned to this brick.
    pub area_px: usize,
    /// Height of the top of what it shows above the table, metres (from depth; 0 when
    /// there was no depth).
    pub top_height_m: f32,
    /// Bricks stacked there, from that height (1 on the table).
    pub levels: u32,
    /// Rotation about z of its footprint, degrees in 0-90 (a 2x2 brick's square repeats
    /// every 90 degrees): the angle of the smallest rectangle around its pixels on the
    /// table plane. At 128 pixels a brick is 6-7 pixels wide, so this is good to a few
    /// degrees for a lone brick and rougher inside clusters. For a brick of several
    /// footprints (a 2x4) the direction of its long side, degrees in 0-180.
    pub yaw_deg: f32,
    /// Its footprint `[along yaw_deg, across]`, metres: the standard brick's, or the
    /// declared shape it was fitted with (the crate-private `shapes`).
    pub size_m: [f32; 2],
}

/// One connected region of a label in the top view.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Region {
    /// Interest or noise.
    pub label: Label,
    /// Pixel count.
    pub area_px: usize,
    /// Mean pixel centre (x right, y down), pixels.
    pub centroid_px: [f32; 2],
    /// Bounding box `[x_min, y_min, x_max, y_max]`, inclusive, pixels.
    pub bbox_px: [u32; 4],
    /// Centroid unprojected onto the plane at brick-top height, world frame, metres.
    pub centroid_m: [f32; 2],
    /// Extent of the region on that plane along world x and y, metres.
    pub extent_m: [f32; 2],
    /// How many bricks the region is estimated to hold: footprints from its area, each
    /// counted as many times as the depth says bricks are stacked there.
    pub bricks_estimate: usize,
    /// Height of the region's top above the table, metres (from depth; 0 without depth).
    pub top_height_m: f32,
    /// Whether it touches the object of interest in the image (8-neighbourhood).
    pub touches_interest: bool,
    /// Per-brick estimates: one entry per estimated brick.
    pub bricks: Vec<BrickEstimate>,
    /// Its pixels, as indices `y * size + x` into the label image.
    #[serde(skip)]
    pub pixels: Vec<u32>,
    /// Its outline on the table plane: the convex hull of its pixels' corners unprojected
    /// onto the centroid plane, counter-clockwise, world frame, metres.
    pub outline_m: Vec<[f32; 2]>,
}

/// Everything the planner knows: what the top camera showed, segmented.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Perception {
    /// The object of interest (all its pixels, even when split by an occluder), if seen.
    pub interest: Option<Region>,
    /// Noise regions, largest first.
    pub noise: Vec<Region>,
    /// The effective workspace: the noise in it is what the planner must clear.
    #[serde(skip)]
    pub workspace: Rect,
    /// The table top (the workspace is the part of it the arm reaches).
    #[serde(skip)]
    pub table: Rect,
    /// The robot that will push: its placement and reach (the planner's own body, which it
    /// knows without looking).
    #[serde(skip)]
    pub robot: Youbot,
    /// Pixel area of one unoccluded brick top in this view.
    pub brick_area_px: f32,
}

impl Perception {
    /// Whether the planner sees no noise left on the table.
    pub fn is_clear(&self) -> bool {
        self.noise.is_empty()
    }

    /// Noise bricks seen, summed over the regions' estimates.
    pub fn noise_bricks_estimate(&self) -> usize {
        self.noise.iter().map(|r| r.bricks_estimate).sum()
    }
}

/// Pixel area of the silhouette of a box of `brick`'s footprint and `height_m` standing
/// (axis-aligned) with its footprint's centre at `at_in_world` on the table, seen from
/// `top`: its top face and the side faces turned towards the camera, the convex hull of
/// its eight projected corners. Off the camera's axis a brick shows more than its top.
pub(crate) fn silhouette_px(
    top: &Camera,
    brick: &BrickSpec,
    at_in_world: Vec2,
    height_m: f32,
) -> f32 {
    let (hx, hy) = (0.5 * brick.size_m[0] as f32, 0.5 * brick.size_m[1] as f32);
    let mut pts: Vec<Vec2> = Vec::with_capacity(8);
    for z in [0.0, height_m] {
        for (dx, dy) in [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)] {
            if let Some(uv) =
                top.project(glam::Vec3::new(at_in_world.x + dx, at_in_world.y + dy, z))
            {
                pts.push(uv);
            }
        }
    }
    convex_hull_area(&mut pts)
}

/// Area of the convex hull of `pts` (Andrew's monotone chain; the points are reordered).
fn convex_hull_area(pts: &mut [Vec2]) -> f32 {
    let hull = convex_hull(pts);
    if hull.len() < 3 {
        return 0.0;
    }
    let n = hull.len();
    0.5 * (0..n)
        .map(|i| hull[i].perp_dot(hull[(i + 1) % n]))
        .sum::<f32>()
        .abs()
}

/// Pixel area of one brick top seen from `top` on its optical axis.
pub(crate) fn brick_area_px(top: &Camera, brick: &BrickSpec) -> f32 {
    let depth_m = top.eye_in_world().z - brick.size_m[2] as f32;
    let side_px = top.k[0][0] * brick.size_m[0] as f32 / depth_m;
    let side_py = top.k[1][1] * brick.size_m[1] as f32 / depth_m;
    side_px * side_py
}

/// Finds the regions of a label image taken by `top`.
/// Noise regions are fitted with the footprints of `shapes` (see the crate-private `shapes`).
pub(crate) fn find_regions(
    labels: &LabelImage,
    top: &Camera,
    workspace: &Rect,
    table: &Rect,
    robot: &Youbot,
    shapes: &Shapes,
) -> Perception {
    let brick = BrickSpec {
        size_m: shapes.standard_m.map(f64::from),
        ..BrickSpec::default()
    };
    let size = labels.size_px as usize;
    let (interest_pixels, noise) = components(labels);
    let maker = RegionMaker {
        labels,
        top,
        rays: top.rays(),
        shapes,
        size,
        plane_z_m: SILHOUETTE_HEIGHT * brick.size_m[2] as f32,
        area1: brick_area_px(top, &brick),
        interest_bbox: bbox_of(&interest_pixels, size),
        brick,
    };
    let interest = (!interest_pixels.is_empty()).then(|| {
        let mut r = maker.region(Label::Interest, &interest_pixels, false);
        r.bricks_estimate = 1;
        r
    });
    let mut noise: Vec<Region> = noise
        .iter()
        .map(|p| maker.region(Label::Noise, p, true))
        .collect();
    noise.sort_by(|a, b| b.area_px.cmp(&a.area_px).then(a.bbox_px.cmp(&b.bbox_px)));
    Perception {
        interest,
        noise,
        workspace: *workspace,
        table: *table,
        robot: *robot,
        brick_area_px: maker.area1,
    }
}

/// The convex hull of the corners of `pixels` (indices into a `size`-wide image), each
/// corner unprojected by `to_m`, counter-clockwise on the table plane.
fn outline_of(pixels: &[usize], size: usize, to_m: &dyn Fn(Vec2) -> [f32; 2]) -> Vec<[f32; 2]> {
    // The hull of the pixel squares is the hull of their corners; corners of interior
    // pixels never lie on it, so only each row's first and last pixel contribute.
    // Each row's first and last pixel, `None` for a row without pixels, over the rows of
    // the pixels' box (a component's pixels are listed in no row order).
    let Some([_, y_first, _, y_last]) = bbox_of(pixels, size) else {
        return Vec::new();
    };
    let y_first = y_first as usize;
    let mut rows: Vec<Option<(usize, usize)>> = vec![None; y_last as usize - y_first + 1];
    for &p in pixels {
        let (x, y) = (p % size, p / size - y_first);
        let e = rows[y].get_or_insert((x, x));
        e.0 = e.0.min(x);
        e.1 = e.1.max(x);
    }
    let mut pts: Vec<Vec2> = Vec::with_capacity(rows.len() * 4);
    let spans = rows.iter().enumerate();
    for (y, (x0, x1)) in spans.filter_map(|(k, span)| span.map(|s| (y_first + k, s))) {
        for (x, y) in [(x0, y), (x0, y + 1), (x1 + 1, y), (x1 + 1, y + 1)] {
            let m = to_m(Vec2::new(x as f32, y as f32));
            if m[0].is_finite() && m[1].is_finite() {
                pts.push(Vec2::from(m));
            }
        }
    }
    convex_hull(&mut pts).iter().map(Vec2::to_array).collect()
}

/// The convex hull of `pts`, counter-clockwise (Andrew's monotone chain); fewer than three
/// distinct points come back as they are.
pub(crate) fn convex_hull(pts: &mut [Vec2]) -> Vec<Vec2> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    let mut uniq: Vec<Vec2> = Vec::with_capacity(pts.len());
    for &p in pts.iter() {
        if uniq.last() != Some(&p) {
            uniq.push(p);
        }
    }
    if uniq.len() < 3 {
        return uniq;
    }
    let cross = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<Vec2> = Vec::with_capacity(2 * uniq.len());
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vec2>> = if pass == 0 {
            Box::new(uniq.iter())
        } else {
            Box::new(uniq.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// The rotation (degrees in 0-90) of the smallest-area rectangle around `outline`, tried
/// every degree (as the shape fit does); 0 for fewer than three points.
pub(crate) fn footprint_yaw_deg(outline: &[[f32; 2]]) -> f32 {
    super::shapes::min_area_rect(outline).map_or(0.0, |r| r.long_yaw_deg % 90.0)
}

/// The bounding box `[x_min, y_min, x_max, y_max]` of pixel indices in a `size`-wide image.
fn bbox_of(pixels: &[usize], size: usize) -> Option<[u32; 4]> {
    (!pixels.is_empty()).then(|| {
        pixels.iter().fold([u32::MAX, u32::MAX, 0, 0], |b, &p| {
            let (x, y) = ((p % size) as u32, (p / size) as u32);
            [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)]
        })
    })
}

/// The mean pixel centre of `pixels` (indices into a `size`-wide image).
fn mean_px(pixels: &[usize], size: usize) -> Vec2 {
    let mut sum = Vec2::ZERO;
    for &p in pixels {
        sum += Vec2::new((p % size) as f32 + 0.5, (p / size) as f32 + 0.5);
    }
    sum / pixels.len().max(1) as f32
}

/// k-means on pixel centres, seeded by farthest-point sampling (deterministic); returns
/// each cluster's centroid (pixels) and its pixels.
fn split_into_bricks(pixels: &[usize], size: usize, k: usize) -> Vec<(Vec2, Vec<usize>)> {
    let pts: Vec<Vec2> = pixels
        .iter()
        .map(|&p| Vec2::new((p % size) as f32 + 0.5, (p / size) as f32 + 0.5))
        .collect();
    let mean = pts.iter().copied().sum::<Vec2>() / pts.len() as f32;
    let farthest_from = |centres: &[Vec2]| -> Vec2 {
        let mut best = pts[0];
        let mut best_d = -1.0;
        for &p in &pts {
            let d = centres
                .iter()
                .map(|c| p.distance_squared(*c))
                .fold(f32::INFINITY, f32::min);
            if d > best_d {
                best_d = d;
                best = p;
            }
        }
        best
    };
    let mut centres = vec![farthest_from(&[mean])];
    while centres.len() < k {
        let next = farthest_from(&centres);
        centres.push(next);
    }
    let mut assign = vec![usize::MAX; pts.len()];
    for _ in 0..15 {
        let mut changed = false;
        for (i, p) in pts.iter().enumerate() {
            let nearest = (0..k)
                .min_by(|&a, &b| {
                    p.distance_squared(centres[a])
                        .total_cmp(&p.distance_squared(centres[b]))
                })
                .unwrap_or(0);
            changed |= nearest != assign[i];
            assign[i] = nearest;
        }
        // Unchanged assignments give unchanged centres: a fixed point.
        if !changed {
            break;
        }
        let mut sums = vec![Vec2::ZERO; k];
        let mut counts = vec![0usize; k];
        for (i, p) in pts.iter().enumerate() {
            sums[assign[i]] += *p;
            counts[assign[i]] += 1;
        }
        for c in 0..k {
            if counts[c] > 0 {
                centres[c] = sums[c] / counts[c] as f32;
            }
        }
    }
    let mut members = vec![Vec::new(); k];
    for (i, a) in assign.iter().enumerate() {
        members[*a].push(pixels[i]);
    }
    centres
        .into_iter()
        .zip(members)
        .filter(|(_, m)| !m.is_empty())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::camera::rig;

    fn standard() -> Shapes {
        Shapes::standard(crate::scene::DEFAULT_BRICK_SIZE_M.map(|v| v as f32))
    }

    fn square() -> (Rect, Youbot) {
        (
            Rect {
                x_m: [-0.15, 0.15],
                y_m: [-0.15, 0.15],
            },
            Youbot::new(crate::robot::Placement::PAPER),
        )
    }

    fn image(size: u32, paint: &[(u32, u32, u32, u32, Label)]) -> LabelImage {
        let mut labels = vec![Label::Background; (size * size) as usize];
        for &(x0, y0, x1, y1, l) in paint {
            for y in y0..y1 {
                for x in x0..x1 {
                    labels[(y * size + x) as usize] = l;
                }
            }
        }
        LabelImage::from_labels(size, labels)
    }

    #[test]
    fn a_square_region_has_its_geometry() {
        let (ws, robot) = square();
        let top = rig(&ws, 128).swap_remove(0);
        let img = image(
            128,
            &[
                (60, 60, 68, 68, Label::Interest),
                (90, 20, 102, 32, Label::Noise),
            ],
        );
        let p = find_regions(&img, &top, &ws, &ws, &robot, &standard());
        let i = p.interest.unwrap();
        assert_eq!(i.area_px, 64);
        assert_eq!(i.centroid_px, [64.0, 64.0]);
        // The image's centre is the top view's centre on the table.
        let centre = crate::scene::camera::top_view_on_table(&ws).0;
        assert!(
            (glam::Vec2::from(i.centroid_m) - centre).length() < 1e-4,
            "{i:?}"
        );
        assert_eq!(p.noise.len(), 1);
        let n = &p.noise[0];
        assert_eq!(n.bbox_px, [90, 20, 101, 31]);
        assert!(
            n.centroid_m[0] > 0.0 && n.centroid_m[1] > 0.0,
            "+x right, +y up"
        );
        assert!(!n.touches_interest);
        assert!((n.extent_m[0] - 12.0 * 0.032 / p.brick_area_px.sqrt()).abs() < 0.002);
    }

    #[test]
    fn two_bricks_in_one_region_are_split() {
        let (ws, robot) = square();
        let top = rig(&ws, 128).swap_remove(0);
        let a = brick_area_px(&top, &BrickSpec::default()).sqrt().round() as u32;
        let img = image(
            128,
            &[
                (20, 20, 20 + 2 * a, 20 + a, Label::Noise),
                (20 + 2 * a, 20, 22 + 2 * a, 22, Label::Interest),
            ],
        );
        let p = find_regions(&img, &top, &ws, &ws, &robot, &standard());
        let n = &p.noise[0];
        assert_eq!(n.bricks_estimate, 2);
        assert_eq!(n.bricks.len(), 2);
        let d = (n.bricks[0].centroid_m[0] - n.bricks[1].centroid_m[0]).abs();
        assert!((d - 0.032).abs() < 0.004, "split centres {d} m apart");
        assert!(n.touches_interest);
    }

    #[test]
    fn a_silhouette_off_the_axis_is_larger_than_on_it() {
        let (ws, _) = square();
        let top = rig(&ws, 128).swap_remove(0);
        let b = BrickSpec::default();
        let centre = crate::scene::camera::top_view_on_table(&ws).0;
        let on_axis = silhouette_px(&top, &b, centre, 0.019);
        // On the axis only the top face shows (the bottom, farther, is inside it).
        assert!(
            (on_axis / brick_area_px(&top, &b) - 1.0).abs() < 0.01,
            "{on_axis}"
        );
        let off = silhouette_px(&top, &b, centre + Vec2::new(0.12, 0.12), 0.019);
        assert!(off > 1.1 * on_axis, "{off} vs {on_axis}");
        let stack = silhouette_px(&top, &b, centre + Vec2::new(0.12, 0.12), 0.038);
        assert!(stack > off, "{stack} vs {off}");
    }

    #[test]
    fn specks_are_ignored() {
        let (ws, robot) = square();
        let top = rig(&ws, 128).swap_remove(0);
        let img = image(128, &[(5, 5, 6, 8, Label::Noise)]);
        assert!(find_regions(&img, &top, &ws, &ws, &robot, &standard()).is_clear());
    }
}
