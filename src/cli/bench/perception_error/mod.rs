//! The perception's error, measured (`isolate bench perception-error`): every brick the
//! top view's segmentation estimates (centre, yaw, stack height and levels) against the
//! ground truth of the settled scene, and each region's brick count against the bricks
//! inside it, by distance from the top camera and by crowding. These are the errors the
//! lookahead's worst case has to cover.
//!
//! Ground truth is taken per column: the bricks whose centres lie within
//! [`COLUMN_RADIUS_M`] of each other on the table plane are one stack, seen from above as
//! its top brick (its centre and yaw, the height of its studs' tops, which is what the
//! depth sees, and the stack's brick count). Columns and
//! estimates are paired greedily, nearest first, up to [`MATCH_RADIUS_M`]; a column left
//! unpaired is missed, an estimate left unpaired is spurious. Distractors, which the
//! perception does not look for, are left out.

use glam::Vec2;

use isolate::gpu::GpuContext;
use isolate::physics::{PhysicsConfig, World};
use isolate::scene::{Role, Scene};
use isolate::vision::{Perceiver, Perception, VisionError};

mod show;

/// Bricks whose centres are this close on the table plane are one stack, metres.
pub const COLUMN_RADIUS_M: f32 = 0.008;
/// The farthest an estimate may be from a column's centre to be paired with it, metres
/// (three quarters of a 2x2 brick's side: a neighbour's centre is at least a side away).
pub const MATCH_RADIUS_M: f32 = 0.024;
/// A column's neighbours are the other columns within this distance, metres (a 2x2
/// brick's side and a quarter: touching bricks and gaps of a few millimetres).
pub const NEIGHBOUR_RADIUS_M: f32 = 0.040;

/// Why the measurement stopped.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionErrorError {
    /// The perceiver could not be made or failed.
    #[error("perceiving {scene}")]
    Vision {
        /// The scene.
        scene: String,
        /// The cause.
        #[source]
        source: Box<VisionError>,
    },
    /// No scene given.
    #[error("no scene to measure")]
    NoScenes,
}

/// One column and the estimate paired with it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BrickError {
    /// The scene.
    pub scene: String,
    /// Whether the column's top brick is the object of interest.
    pub interest: bool,
    /// Distance from the top camera's eye to the column's top, metres.
    pub(crate) camera_distance_m: f32,
    /// Other columns within [`NEIGHBOUR_RADIUS_M`].
    pub neighbours: usize,
    /// Distance between the estimate's centre and the column's on the table plane, mm.
    pub centre_mm: f32,
    /// The estimate's yaw less the top brick's, folded into -45..45 degrees (a 2x2
    /// footprint repeats every 90).
    pub yaw_deg: f32,
    /// The estimate's top height less the column's (the top of its studs), mm.
    pub height_mm: f32,
    /// Bricks in the column.
    pub(crate) levels_true: u32,
    /// Bricks the estimate says are stacked there.
    pub(crate) levels_seen: u32,
    /// Estimates in the estimate's region (1: a region of one footprint).
    pub(crate) region_bricks: usize,
    /// The column's top brick's shape ("2x2", "2x4", or its sides in mm).
    pub(crate) shape_true: String,
    /// The shape the estimate was fitted with.
    pub(crate) shape_seen: String,
}

/// A footprint's name: "2xN" for a row of standard footprints (`standard_m` wide, to
/// 3 mm), else its sides in millimetres ("32x16 mm").
pub(crate) fn shape_name(footprint_m: [f32; 2], standard_m: f32) -> String {
    let (long, short) = (
        footprint_m[0].max(footprint_m[1]),
        footprint_m[0].min(footprint_m[1]),
    );
    let units = (long / standard_m).round();
    if (short - standard_m).abs() <= 0.003
        && units >= 1.0
        && (long - units * standard_m).abs() <= 0.003 * units
    {
        format!("2x{}", 2 * units as u32)
    } else {
        format!("{:.0}x{:.0} mm", long * 1000.0, short * 1000.0)
    }
}

/// Quantiles of an error's size (absolute values).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Quantiles {
    /// Median.
    pub median: f64,
    /// 90th percentile.
    pub(crate) p90: f64,
    /// 99th percentile.
    pub(crate) p99: f64,
    /// Largest.
    pub max: f64,
}

impl Quantiles {
    fn of(values: &[f64]) -> Quantiles {
        let mut v: Vec<f64> = values.iter().map(|x| x.abs()).collect();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            if v.is_empty() {
                f64::NAN
            } else {
                v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
            }
        };
        Quantiles {
            median: q(0.5),
            p90: q(0.9),
            p99: q(0.99),
            max: q(1.0),
        }
    }
}

/// The errors of one group of columns (all, a distance band, a crowding class).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ErrorGroup {
    /// What the group is ("all", "0.5-0.6 m", "3+ neighbours").
    pub group: String,
    /// Columns paired with an estimate.
    pub paired: usize,
    /// Columns no estimate was paired with.
    pub missed: usize,
    /// Centre error, mm.
    pub centre_mm: Quantiles,
    /// Yaw error, degrees.
    pub yaw_deg: Quantiles,
    /// Top height error, mm.
    pub height_mm: Quantiles,
    /// Share of paired columns whose brick count the estimate has right, percent.
    pub levels_right_pct: f64,
}

/// Each region's brick count against the bricks whose centres lie inside its outline.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CountErrors {
    /// Regions measured.
    pub regions: usize,
    /// Share whose count is exact, percent.
    pub exact_pct: f64,
    /// Share counting fewer bricks than there are, percent.
    pub(crate) under_pct: f64,
    /// Share counting more, percent.
    pub(crate) over_pct: f64,
    /// By the true count: `(true bricks, regions, exact percent)` for 1, 2, 3 and 4 or more.
    pub(crate) by_true_count: Vec<(String, usize, f64)>,
}

/// What `isolate bench perception-error` reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PerceptionErrorReport {
    /// Scenes measured.
    pub scenes: usize,
    /// Top view size, pixels.
    pub size_px: u32,
    /// Estimates paired with no column.
    pub(crate) spurious: usize,
    /// Every column.
    pub all: ErrorGroup,
    /// By distance from the top camera.
    pub(crate) by_distance: Vec<ErrorGroup>,
    /// By crowding.
    pub(crate) by_neighbours: Vec<ErrorGroup>,
    /// By the size of the region the estimate came from (a missed column is in none).
    pub(crate) by_region: Vec<ErrorGroup>,
    /// The regions' counts.
    pub counts: CountErrors,
    /// By the true shape of the paired columns' top bricks: `(shape, paired, percent seen
    /// as that shape)`.
    pub shapes: Vec<(String, usize, f64)>,
    /// Every paired column (for the plot).
    #[serde(skip)]
    pub pairs: Vec<BrickError>,
}

/// A stack of ground-truth bricks seen from above.
struct Column {
    centre_m: Vec2,
    yaw_deg: f32,
    /// The top brick's footprint, metres.
    footprint_m: [f32; 2],
    top_m: f32,
    levels: u32,
    interest: bool,
    camera_distance_m: f32,
}

/// Folds an angle difference into -45..45 degrees.
fn fold_90(deg: f32) -> f32 {
    (deg + 45.0).rem_euclid(90.0) - 45.0
}

/// Folds an angle difference into -90..90 degrees (a 2x4's footprint repeats every 180).
fn fold_180(deg: f32) -> f32 {
    (deg + 90.0).rem_euclid(180.0) - 90.0
}

/// Measures the perception on `scenes` (each settled first), with a top view of `size_px`.
pub fn perception_error(
    ctx: &GpuContext,
    scenes: &[Scene],
    size_px: u32,
) -> Result<PerceptionErrorReport, PerceptionErrorError> {
    if scenes.is_empty() {
        return Err(PerceptionErrorError::NoScenes);
    }
    let vision = |scene: &Scene| {
        let name = scene.name.clone();
        move |source| PerceptionErrorError::Vision {
            scene: name,
            source: Box::new(source),
        }
    };
    let mut perceiver = Perceiver::new(
        ctx,
        size_px,
        isolate::render::Lighting::default(),
        isolate::vision::Thresholds::default(),
    )
    .map_err(vision(&scenes[0]))?;
    let mut pairs = Vec::new();
    let mut missed_columns = Vec::new();
    let mut spurious = 0;
    let mut counts: Vec<(usize, usize)> = Vec::new();
    for scene in scenes {
        let (world, _) = World::settled(scene, PhysicsConfig::default());
        let snapshot = world.snapshot();
        let (perception, _) = perceiver.perceive(ctx, &snapshot).map_err(vision(scene))?;
        let eye = perceiver.top_camera(&snapshot.workspace_m()).eye_in_world();
        let columns = columns_of(&snapshot, eye);
        let standard_m = snapshot.brick_size_m[0].min(snapshot.brick_size_m[1]);
        let (scene_pairs, missed, extra) = pair(&scene.name, &columns, &perception, standard_m);
        pairs.extend(scene_pairs);
        missed_columns.extend(missed);
        spurious += extra;
        counts.extend(region_counts(&snapshot, &perception));
    }
    // A group keeps the pairs `keep` takes (by distance, neighbours and region size) and
    // the missed columns it takes with no region (0).
    let group = |name: &str, keep: &dyn Fn(f32, usize, usize) -> bool| {
        let p: Vec<&BrickError> = pairs
            .iter()
            .filter(|e| keep(e.camera_distance_m, e.neighbours, e.region_bricks))
            .collect();
        let missed = missed_columns
            .iter()
            .filter(|(d, n)| keep(*d, *n, 0))
            .count();
        let f = |get: &dyn Fn(&BrickError) -> f32| {
            Quantiles::of(&p.iter().map(|e| f64::from(get(e))).collect::<Vec<_>>())
        };
        ErrorGroup {
            group: name.to_string(),
            paired: p.len(),
            missed,
            centre_mm: f(&|e| e.centre_mm),
            yaw_deg: f(&|e| e.yaw_deg),
            height_mm: f(&|e| e.height_mm),
            levels_right_pct: if p.is_empty() {
                f64::NAN
            } else {
                100.0 * p.iter().filter(|e| e.levels_seen == e.levels_true).count() as f64
                    / p.len() as f64
            },
        }
    };
    let all = group("all", &|_, _, _| true);
    let (near, far) = pairs
        .iter()
        .map(|e| e.camera_distance_m)
        .chain(missed_columns.iter().map(|(d, _)| *d))
        .fold((f32::INFINITY, 0f32), |(lo, hi), d| (lo.min(d), hi.max(d)));
    let bands = 4;
    let step = ((far - near) / bands as f32).max(1e-3);
    let by_distance = (0..bands)
        .map(|b| {
            let lo = near + step * b as f32;
            let hi = if b + 1 == bands {
                f32::INFINITY
            } else {
                lo + step
            };
            let name = format!("{:.2}-{:.2} m", lo, (lo + step));
            group(&name, &move |d, _, _| d >= lo && d < hi)
        })
        .collect();
    let by_neighbours = [
        ("alone (0 neighbours)", 0..1),
        ("1-2 neighbours", 1..3),
        ("3+ neighbours", 3..usize::MAX),
    ]
    .into_iter()
    .map(|(name, r)| group(name, &move |_, n, _| r.contains(&n)))
    .collect();
    let by_region = [
        ("in a region of 1 footprint", 1..2),
        ("in a region of 2-3", 2..4),
        ("in a region of 4+", 4..usize::MAX),
    ]
    .into_iter()
    .map(|(name, r)| group(name, &move |_, _, k| r.contains(&k)))
    .collect();
    Ok(PerceptionErrorReport {
        scenes: scenes.len(),
        size_px,
        spurious,
        all,
        by_distance,
        by_neighbours,
        by_region,
        counts: count_errors(&counts),
        shapes: shape_accuracy(&pairs),
        pairs,
    })
}

/// The scene's columns: bricks (not distractors) grouped by their centres on the table
/// plane, each seen as its top brick.
fn columns_of(
    snapshot: &isolate::scene::snapshot::Snapshot,
    eye_in_world: glam::Vec3,
) -> Vec<Column> {
    let mut bricks: Vec<&isolate::scene::snapshot::BrickPose> = snapshot
        .bricks
        .iter()
        .filter(|b| b.role != Role::Distractor)
        .collect();
    // Highest first: each column is founded by its top brick.
    bricks.sort_by(|a, b| b.p_in_world.z.total_cmp(&a.p_in_world.z));
    let mut columns: Vec<Column> = Vec::new();
    for b in bricks {
        let xy = b.p_in_world.truncate();
        let size = b.size_or(snapshot.brick_size_m);
        if let Some(c) = columns
            .iter_mut()
            .find(|c| c.centre_m.distance(xy) < COLUMN_RADIUS_M)
        {
            c.levels += 1;
            continue;
        }
        let x_axis = b.world_from_brick * glam::Vec3::X;
        // The top of its studs, which is what the top camera's depth sees.
        let top = b.p_in_world.z + (0.5 + isolate::render::mesh::STUD_HEIGHT) * size.z;
        columns.push(Column {
            centre_m: xy,
            yaw_deg: x_axis.y.atan2(x_axis.x).to_degrees(),
            footprint_m: [size.x, size.y],
            top_m: top,
            levels: 1,
            interest: b.role == Role::Interest,
            camera_distance_m: eye_in_world.distance(xy.extend(top)),
        });
    }
    columns
}

/// Pairs columns with the perception's estimates, nearest first: the pairs, the missed
/// columns as `(camera distance, neighbours)`, and how many estimates were left over.
fn pair(
    scene: &str,
    columns: &[Column],
    perception: &Perception,
    standard_m: f32,
) -> (Vec<BrickError>, Vec<(f32, usize)>, usize) {
    // Each estimate with the number of bricks its region holds.
    let estimates: Vec<(&isolate::vision::BrickEstimate, usize)> = perception
        .interest
        .iter()
        .chain(perception.noise.iter())
        .flat_map(|r| r.bricks.iter().map(|b| (b, r.bricks.len())))
        .collect();
    let neighbours = |i: usize| {
        columns
            .iter()
            .enumerate()
            .filter(|(j, c)| {
                *j != i && c.centre_m.distance(columns[i].centre_m) < NEIGHBOUR_RADIUS_M
            })
            .count()
    };
    let mut candidates: Vec<(f32, usize, usize)> = Vec::new();
    for (i, c) in columns.iter().enumerate() {
        for (j, (e, _)) in estimates.iter().enumerate() {
            let d = c.centre_m.distance(Vec2::from(e.centroid_m));
            if d < MATCH_RADIUS_M {
                candidates.push((d, i, j));
            }
        }
    }
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut column_used = vec![false; columns.len()];
    let mut estimate_used = vec![false; estimates.len()];
    let mut pairs = Vec::new();
    for (d, i, j) in candidates {
        if column_used[i] || estimate_used[j] {
            continue;
        }
        column_used[i] = true;
        estimate_used[j] = true;
        let (c, (e, region_bricks)) = (&columns[i], estimates[j]);
        let (shape_true, shape_seen) = (
            shape_name(c.footprint_m, standard_m),
            shape_name(e.size_m, standard_m),
        );
        let oblong = |f: [f32; 2]| (f[0] - f[1]).abs() > 0.003;
        pairs.push(BrickError {
            scene: scene.to_string(),
            interest: c.interest,
            camera_distance_m: c.camera_distance_m,
            neighbours: neighbours(i),
            centre_mm: d * 1000.0,
            // Both oblong: the long sides' directions, which repeat every 180 degrees.
            yaw_deg: if oblong(c.footprint_m) && oblong(e.size_m) {
                fold_180(e.yaw_deg - c.yaw_deg)
            } else {
                fold_90(e.yaw_deg - c.yaw_deg)
            },
            height_mm: (e.top_height_m - c.top_m) * 1000.0,
            levels_true: c.levels,
            levels_seen: e.levels,
            region_bricks,
            shape_true,
            shape_seen,
        });
    }
    let missed = (0..columns.len())
        .filter(|&i| !column_used[i])
        .map(|i| (columns[i].camera_distance_m, neighbours(i)))
        .collect();
    let spurious = estimate_used.iter().filter(|u| !**u).count();
    (pairs, missed, spurious)
}

/// By true shape, the paired columns and the share seen as that shape (most paired first).
fn shape_accuracy(pairs: &[BrickError]) -> Vec<(String, usize, f64)> {
    let mut by: std::collections::BTreeMap<&str, (usize, usize)> = Default::default();
    for p in pairs {
        let e = by.entry(p.shape_true.as_str()).or_default();
        e.0 += 1;
        e.1 += usize::from(p.shape_seen == p.shape_true);
    }
    let mut out: Vec<(String, usize, f64)> = by
        .into_iter()
        .map(|(k, (n, right))| (k.to_string(), n, 100.0 * right as f64 / n as f64))
        .collect();
    out.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    out
}

/// Whether `p` lies inside the convex, counter-clockwise polygon `outline`.
fn inside(outline: &[[f32; 2]], p: Vec2) -> bool {
    outline.len() >= 3
        && (0..outline.len()).all(|k| {
            let a = Vec2::from(outline[k]);
            let b = Vec2::from(outline[(k + 1) % outline.len()]);
            (b - a).perp_dot(p - a) >= 0.0
        })
}

/// Each region's `(estimated bricks, bricks whose centre lies inside its outline)`.
fn region_counts(
    snapshot: &isolate::scene::snapshot::Snapshot,
    perception: &Perception,
) -> Vec<(usize, usize)> {
    perception
        .interest
        .iter()
        .chain(perception.noise.iter())
        .map(|r| {
            let truth = snapshot
                .bricks
                .iter()
                .filter(|b| {
                    b.role != Role::Distractor && inside(&r.outline_m, b.p_in_world.truncate())
                })
                .count();
            (r.bricks_estimate, truth)
        })
        .filter(|(_, truth)| *truth > 0)
        .collect()
}

fn count_errors(counts: &[(usize, usize)]) -> CountErrors {
    let pct = |n: usize, of: usize| {
        if of == 0 {
            f64::NAN
        } else {
            100.0 * n as f64 / of as f64
        }
    };
    let n = counts.len();
    let by_true_count = [(1, 2), (2, 3), (3, 4), (4, usize::MAX)]
        .into_iter()
        .map(|(lo, hi)| {
            let of: Vec<&(usize, usize)> = counts
                .iter()
                .filter(|(_, t)| (lo..hi).contains(t))
                .collect();
            let exact = of.iter().filter(|(e, t)| e == t).count();
            let name = if hi == usize::MAX {
                format!("{lo}+")
            } else {
                lo.to_string()
            };
            (name, of.len(), pct(exact, of.len()))
        })
        .collect();
    CountErrors {
        regions: n,
        exact_pct: pct(counts.iter().filter(|(e, t)| e == t).count(), n),
        under_pct: pct(counts.iter().filter(|(e, t)| e < t).count(), n),
        over_pct: pct(counts.iter().filter(|(e, t)| e > t).count(), n),
        by_true_count,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use isolate::gpu::AdapterChoice;
    use isolate::scene::generate::{paper_config, PAPER_SEED};

    #[test]
    fn angles_fold_into_a_quarter_turn_and_quantiles_take_sizes() {
        assert_eq!(fold_90(89.0), -1.0);
        assert_eq!(fold_90(-46.0), 44.0);
        assert!((fold_90(180.5) - 0.5).abs() < 1e-4);
        let q = Quantiles::of(&[-3.0, 1.0, 2.0, 10.0]);
        assert_eq!((q.median, q.p90, q.max), (2.0, 10.0, 10.0));
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        assert!(inside(&square, Vec2::new(0.5, 0.5)));
        assert!(!inside(&square, Vec2::new(1.5, 0.5)));
    }

    /// The perception's measured error on the ten paper configurations: nearly every stack is
    /// found, centres within a few millimetres, stack heights and levels right, and the plot
    /// drawn.
    #[test]
    #[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
    fn the_perception_error_is_measured_against_the_settled_scene() {
        let ctx = GpuContext::new(AdapterChoice::Auto).expect(
            "a GPU adapter (build the tests with ISOLATE_GPU_TESTS=skip to ignore the GPU tests)",
        );
        let scenes: Vec<Scene> = (1..=10)
            .map(|k| paper_config(k, PAPER_SEED).unwrap())
            .collect();
        let r = perception_error(&ctx, &scenes, 128).unwrap();
        assert_eq!(r.scenes, 10);
        let bricks: usize = scenes
            .iter()
            .map(|s| {
                s.bricks
                    .iter()
                    .filter(|b| b.role != Role::Distractor)
                    .count()
            })
            .sum();
        assert!(r.all.paired + r.all.missed <= bricks, "{r:?}");
        assert!(r.all.missed * 20 <= r.all.paired, "{}", r.table());
        assert!(r.all.centre_mm.median < 2.0, "{}", r.table());
        assert!(r.all.yaw_deg.median < 5.0, "{}", r.table());
        assert!(r.all.height_mm.median.abs() < 2.0, "{}", r.table());
        assert!(r.all.levels_right_pct > 90.0, "{}", r.table());
        assert!(
            r.counts.regions > 0 && r.counts.exact_pct > 80.0,
            "{}",
            r.table()
        );
        assert_eq!(
            r.pairs.len(),
            r.all.paired,
            "every paired column is kept for the plot"
        );
        let picture = r.plot().unwrap();
        assert_eq!(picture.dimensions(), (1000, 440));
        assert!(perception_error(&ctx, &[], 128).is_err());
    }
}
