//! What the lookahead believes of the bricks and the object of interest, and the plane
//! geometry its checks use: oriented footprints, not discs.

use glam::Vec2;

use crate::physics::Push;
use crate::vision::Perception;

/// A brick estimate as the lookahead uses it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Estimate {
    /// Footprint centre, world frame, metres.
    pub at: Vec2,
    /// Bricks stacked there.
    pub levels: u32,
    /// Footprint rotation about z, degrees: of its own x axis, along `size_m.x` (modulo
    /// 90 for a square footprint).
    pub yaw_deg: f32,
    /// Footprint `[along its x, along its y]`, metres (a 2x4's long side first).
    pub size_m: Vec2,
    /// Its region touches the object of interest in the top view.
    pub touches_interest: bool,
}

/// What the planner believes of the object of interest.
#[derive(Clone, Debug)]
pub(super) struct InterestBelief {
    /// Where it is (seen, or believed under whatever stands there), world frame, metres.
    pub at: Vec2,
    /// Rotation of its footprint, degrees.
    pub yaw_deg: f32,
    /// Seen whole enough in this perception to place it (else hidden, believed under a
    /// stack at `at`).
    pub visible: bool,
    /// Height of its top above the table, metres.
    pub top_height_m: f32,
    /// Footprints a push at the table must keep clear of, counter-clockwise polygons: its
    /// outline when seen; when hidden, a disc of a brick's half diagonal around every place
    /// it may hide.
    pub(crate) footprints: Vec<Vec<Vec2>>,
}

/// A polygon approximating a disc of `radius_m` around `at` (16 sides, circumscribed).
pub(super) fn disc(at: Vec2, radius_m: f32) -> Vec<Vec2> {
    let r = radius_m / (std::f32::consts::PI / 16.0).cos();
    (0..16)
        .map(|k| {
            let a = k as f32 * std::f32::consts::TAU / 16.0;
            at + r * Vec2::new(a.cos(), a.sin())
        })
        .collect()
}

/// A `side_m` square footprint at `at` rotated by `yaw_deg`, counter-clockwise.
#[cfg(test)]
pub(super) fn square(at: Vec2, side_m: f32, yaw_deg: f32) -> Vec<Vec2> {
    let (s, c) = yaw_deg.to_radians().sin_cos();
    let (u, v) = (
        Vec2::new(c, s) * 0.5 * side_m,
        Vec2::new(-s, c) * 0.5 * side_m,
    );
    vec![at - u - v, at + u - v, at + u + v, at - u + v]
}

/// Half the extent across a push along `dir` of a brick of footprint `size_m` (along its
/// own x and y) turned by `yaw_deg`: how far it reaches sideways from its centre.
pub(super) fn half_extent_across(size_m: Vec2, yaw_deg: f32, dir: Vec2) -> f32 {
    let rel = yaw_deg.to_radians() - dir.y.atan2(dir.x);
    if size_m.x == size_m.y {
        0.5 * size_m.x * (rel.cos().abs() + rel.sin().abs())
    } else {
        0.5 * (size_m.x * rel.sin().abs() + size_m.y * rel.cos().abs())
    }
}

/// Half the extent along a push along `dir` of a brick of footprint `size_m` turned by
/// `yaw_deg`: how far it reaches ahead of (and behind) its centre.
pub(super) fn half_extent_along(size_m: Vec2, yaw_deg: f32, dir: Vec2) -> f32 {
    half_extent_across(size_m, yaw_deg, dir.perp())
}

/// Distance from `p` to the segment `a`-`b`.
pub(crate) fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let d = b - a;
    let len2 = d.length_squared();
    if len2 < 1e-12 {
        return p.distance(a);
    }
    let t = ((p - a).dot(d) / len2).clamp(0.0, 1.0);
    p.distance(a + d * t)
}

/// Whether `p` lies inside the convex, counter-clockwise polygon `poly`.
fn inside_convex(p: Vec2, poly: &[Vec2]) -> bool {
    poly.len() >= 3
        && (0..poly.len()).all(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            (b - a).perp_dot(p - a) >= 0.0
        })
}

/// Whether the segments `a`-`b` and `c`-`d` cross.
fn segments_cross(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let side = |p: Vec2, q: Vec2, r: Vec2| (q - p).perp_dot(r - p);
    let (d1, d2) = (side(c, d, a), side(c, d, b));
    let (d3, d4) = (side(a, b, c), side(a, b, d));
    d1 * d2 < 0.0 && d3 * d4 < 0.0
}

/// Distance between the segment `a`-`b` and the convex polygon `poly` (0 where they meet).
pub(super) fn segment_polygon_distance(a: Vec2, b: Vec2, poly: &[Vec2]) -> f32 {
    if poly.is_empty() {
        return f32::INFINITY;
    }
    if inside_convex(a, poly) || inside_convex(b, poly) {
        return 0.0;
    }
    let n = poly.len();
    let mut best = f32::INFINITY;
    for i in 0..n {
        let (c, d) = (poly[i], poly[(i + 1) % n]);
        if n >= 2 && segments_cross(a, b, c, d) {
            return 0.0;
        }
        best = best
            .min(distance_to_segment(c, a, b))
            .min(distance_to_segment(a, c, d))
            .min(distance_to_segment(b, c, d));
    }
    best
}

/// The line the fingers sweep: the push line grown by half the pusher's length at either
/// end (the fingers reach that far ahead of and behind the gripper's centre).
pub(super) fn swept_line(push: &Push, pusher_length_m: f32) -> (Vec2, Vec2) {
    let d = push.direction();
    (
        push.start_in_world - d * 0.5 * pusher_length_m,
        push.end_in_world + d * 0.5 * pusher_length_m,
    )
}

/// The brick estimates of a perception, each stack level counted once in `levels`.
pub(super) fn estimates(perception: &Perception) -> Vec<Estimate> {
    perception
        .noise
        .iter()
        .flat_map(|r| {
            r.bricks.iter().map(|b| Estimate {
                at: Vec2::from(b.centroid_m),
                levels: b.levels.max(1),
                yaw_deg: b.yaw_deg,
                size_m: Vec2::from(b.size_m),
                touches_interest: r.touches_interest,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance() {
        let d = distance_to_segment(
            Vec2::new(0.0, 1.0),
            Vec2::new(-1.0, 0.0),
            Vec2::new(1.0, 0.0),
        );
        assert!((d - 1.0).abs() < 1e-6);
        let d = distance_to_segment(
            Vec2::new(3.0, 0.0),
            Vec2::new(-1.0, 0.0),
            Vec2::new(1.0, 0.0),
        );
        assert!((d - 2.0).abs() < 1e-6);
    }

    #[test]
    fn segment_to_polygon() {
        let sq = square(Vec2::ZERO, 0.032, 0.0);
        // Passing 10 mm above the top edge.
        let d = segment_polygon_distance(Vec2::new(-0.1, 0.026), Vec2::new(0.1, 0.026), &sq);
        assert!((d - 0.010).abs() < 1e-6, "{d}");
        // Through it, and ending inside it.
        assert_eq!(
            segment_polygon_distance(Vec2::new(-0.1, 0.0), Vec2::new(0.1, 0.0), &sq),
            0.0
        );
        assert_eq!(
            segment_polygon_distance(Vec2::new(-0.1, 0.0), Vec2::new(0.0, 0.0), &sq),
            0.0
        );
        // Turned 45 degrees the corner reaches 22.6 mm: a line at 26 mm clears it by 3.4.
        let diamond = square(Vec2::ZERO, 0.032, 45.0);
        let d = segment_polygon_distance(Vec2::new(-0.1, 0.026), Vec2::new(0.1, 0.026), &diamond);
        assert!(
            (d - (0.026 - 0.016 * std::f32::consts::SQRT_2)).abs() < 1e-6,
            "{d}"
        );
        // A disc's polygon is never inside the disc.
        let c = disc(Vec2::ZERO, 0.02);
        assert!(c.iter().all(|p| p.length() >= 0.02 - 1e-6));
    }

    #[test]
    fn extents_across_a_push() {
        let e = half_extent_across(Vec2::splat(0.032), 0.0, Vec2::X);
        assert!((e - 0.016).abs() < 1e-6);
        let e = half_extent_across(Vec2::splat(0.032), 45.0, Vec2::X);
        assert!((e - 0.016 * std::f32::consts::SQRT_2).abs() < 1e-6);
        let e = half_extent_across(Vec2::splat(0.032), 90.0, Vec2::Y);
        assert!((e - 0.016).abs() < 1e-5);
        // A 2x4 lying along x: 16 mm across a push along x, 32 ahead; turned, the other way.
        let long = Vec2::new(0.064, 0.032);
        assert!((half_extent_across(long, 0.0, Vec2::X) - 0.016).abs() < 1e-6);
        assert!((half_extent_along(long, 0.0, Vec2::X) - 0.032).abs() < 1e-6);
        assert!((half_extent_across(long, 90.0, Vec2::X) - 0.032).abs() < 1e-5);
        assert!((half_extent_along(long, 90.0, Vec2::NEG_Y) - 0.032).abs() < 1e-5);
    }
}
