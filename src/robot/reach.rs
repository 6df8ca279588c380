//! Reach: where the gripper can push, the effective workspace derived from it, and lines
//! cut to their reachable part.
//!
//! A point is *reachable* at a height when the push pose there (gripper straight down) has
//! a solution inside every joint's limits that keeps the gripper clear of the base, in some
//! orientation of the palm (the fingers sit 4 mm off joint 5's axis, and joint 5's range
//! has a 25 degree gap, so how far the gripper reaches depends a little on its yaw). At
//! push height this is an annulus about joint 1's axis (0.12 to 0.32 m at the default mount
//! height), cut off in front of the base.
//!
//! The effective workspace is the paper's rectangle: `y_border_min` and `y_border_max` are
//! the nearest and farthest extensions of the arm over the table straight ahead of joint 1
//! at push height (the nearest is the table's edge, which stops short of the base so that
//! bricks pushed towards the robot fall off it), and `x_border_min` and `x_border_max` the
//! left-most and right-most extensions along the line through the rectangle's centre. Its
//! far corners lie outside the reach: a brick there is in the workspace but out of the
//! gripper's range, as the paper describes.

use glam::{DVec2, DVec3};

use super::ik::IkError;
#[cfg(test)]
use super::Placement;
use super::Youbot;

/// An axis-aligned rectangle on the table: `[x_min, x_max]`, `[y_min, y_max]`, world frame,
/// metres.
pub type Rect = ([f64; 2], [f64; 2]);

/// Bisection steps on a 0.5 m interval: resolution under a micrometre.
const BISECTIONS: usize = 40;

impl Youbot {
    /// Whether the gripper can push at `p_in_world` (table plane x, y) with its tip
    /// `height_m` above the table, in some orientation of the palm.
    pub fn reachable(&self, p_in_world: [f64; 2], height_m: f64) -> bool {
        // `unreachable_reason`'s question, answered as its `is_none` would be.
        let (p, yaws) = self.palm_yaws_at(p_in_world, height_m);
        yaws.into_iter().any(|yaw| self.push_pose_exists(p, yaw))
    }

    /// The push pose's point at `p_in_world` and `height_m`, and the palm's yaws that
    /// decide whether it is reachable: radial and tangential from joint 1 (the solver tries
    /// each yaw and the yaw plus 180 degrees, so these cover the four ways the fingers'
    /// 4 mm offset can point).
    fn palm_yaws_at(&self, p_in_world: [f64; 2], height_m: f64) -> (DVec3, [f64; 2]) {
        let [jx, jy] = self.joint1_axis_in_world();
        let radial = (p_in_world[1] - jy).atan2(p_in_world[0] - jx);
        let p = DVec3::new(p_in_world[0], p_in_world[1], height_m);
        (p, [radial, radial + std::f64::consts::FRAC_PI_2])
    }

    /// Why the gripper cannot push at `p_in_world` and `height_m` in any orientation of the
    /// palm, if it cannot (the reason for the palm's x axis pointing away from joint 1).
    pub(crate) fn unreachable_reason(
        &self,
        p_in_world: [f64; 2],
        height_m: f64,
    ) -> Option<IkError> {
        let (p, yaws) = self.palm_yaws_at(p_in_world, height_m);
        let mut first = None;
        for yaw in yaws {
            match self.ik_push(p, yaw, None) {
                Ok(_) => return None,
                Err(e) => {
                    first.get_or_insert(e);
                }
            }
        }
        first
    }

    /// The effective workspace at push height `height_m` (see the module's doc).
    pub fn effective_workspace(&self, height_m: f64) -> Rect {
        self.effective_workspace_within(height_m, ([f64::MIN, f64::MAX], [f64::MIN, f64::MAX]))
    }

    /// The effective workspace over a table `bounds`: the extensions of the arm at push
    /// height `height_m` where there is table under the gripper. Straight ahead of joint 1
    /// the nearest and farthest points (the table's near edge, where the table ends before
    /// the arm's reach does), then left and right along the line through their middle.
    /// Empty ranges (min not below max) when the arm reaches no part of the table.
    pub(crate) fn effective_workspace_within(&self, height_m: f64, bounds: Rect) -> Rect {
        let [jx, jy] = self.joint1_axis_in_world();
        let (bx, by) = bounds;
        let ahead = |u: f64| self.reachable([jx, jy + u], height_m);
        // Straight ahead the reach is one interval; 0.2 m lies inside it at every mount
        // height the scene format allows.
        let inside = 0.2;
        let near = (jy + bisect(0.0, inside, |u| !ahead(u))).max(by[0]);
        let far = (jy + bisect(inside, 0.6, ahead)).min(by[1]);
        let centre_y = 0.5 * (near + far);
        let right = bisect(0.0, 0.6, |d| self.reachable([jx + d, centre_y], height_m));
        let left = bisect(0.0, 0.6, |d| self.reachable([jx - d, centre_y], height_m));
        let half_x = right.min(left);
        (
            [(jx - half_x).max(bx[0]), (jx + half_x).min(bx[1])],
            [near, far],
        )
    }

    /// The largest part of the line `start`-`end` (table plane) the gripper can follow at
    /// `height_m` with the palm's x axis along the line, as fractions `[t0, t1]` of it
    /// (within 0.05 mm); `None` when no point of it is reachable.
    pub(crate) fn reachable_part(
        &self,
        start: [f64; 2],
        end: [f64; 2],
        height_m: f64,
    ) -> Option<[f64; 2]> {
        let (a, b) = (DVec2::from(start), DVec2::from(end));
        let length = a.distance(b);
        let ok = self.line_sampler(start, end, height_m);
        // Samples every 2 mm, then the longest run of reachable samples, its ends refined.
        let n = ((length / 0.002).ceil() as usize).max(1);
        let mut best: Option<(usize, usize)> = None;
        let mut run: Option<usize> = None;
        for k in 0..=n {
            let reach = ok(k as f64 / n as f64);
            match (reach, run) {
                (true, None) => run = Some(k),
                (false, Some(s)) => {
                    if best.is_none_or(|(b0, b1)| k - 1 - s > b1 - b0) {
                        best = Some((s, k - 1));
                    }
                    run = None;
                }
                _ => {}
            }
        }
        if let Some(s) = run {
            if best.is_none_or(|(b0, b1)| n - s > b1 - b0) {
                best = Some((s, n));
            }
        }
        let (s0, s1) = best?;
        let step = 1.0 / n as f64;
        let t0 = if s0 == 0 {
            0.0
        } else {
            bisect(s0 as f64 * step, (s0 - 1) as f64 * step, &ok)
        };
        let t1 = if s1 == n {
            1.0
        } else {
            bisect(s1 as f64 * step, (s1 + 1) as f64 * step, &ok)
        };
        Some([t0, t1])
    }

    /// Whether the gripper reaches both ends of the line `start`-`end` at `height_m`, its
    /// palm along the line: the two samples of [`Youbot::reachable_part`] that decide
    /// whether the line is cut by the reach (where one fails, it is, or none is reachable).
    pub(crate) fn line_ends_reachable(
        &self,
        start: [f64; 2],
        end: [f64; 2],
        height_m: f64,
    ) -> bool {
        let ok = self.line_sampler(start, end, height_m);
        ok(0.0) && ok(1.0)
    }

    /// Whether the gripper reaches the point a fraction `t` along `start`-`end` at
    /// `height_m`, its palm along the line.
    fn line_sampler(
        &self,
        start: [f64; 2],
        end: [f64; 2],
        height_m: f64,
    ) -> impl Fn(f64) -> bool + '_ {
        let (a, b) = (DVec2::from(start), DVec2::from(end));
        let yaw = (b.y - a.y).atan2(b.x - a.x);
        move |t: f64| {
            let p = a.lerp(b, t);
            self.push_pose_exists(DVec3::new(p.x, p.y, height_m), yaw)
        }
    }

    /// The placement that puts the centre of the effective workspace (at push height
    /// `height_m`, over the table `table_in_front(placement)` puts in front of it) at the
    /// world origin, for a base facing +y with its mount `mount_height_m` above the table.
    #[cfg(test)]
    pub(crate) fn centred_placement(
        mount_height_m: f64,
        height_m: f64,
        table_in_front: impl Fn(&Placement) -> Rect,
    ) -> Placement {
        let at_origin = Placement {
            base_in_world_m: [0.0, 0.0],
            mount_height_m,
        };
        let (x, y) =
            Youbot::new(at_origin).effective_workspace_within(height_m, table_in_front(&at_origin));
        Placement {
            base_in_world_m: [-0.5 * (x[0] + x[1]), -0.5 * (y[0] + y[1])],
            mount_height_m,
        }
    }

    /// Samples of the reach at `height_m` over `area` on a grid of `step_m`: rows from
    /// `y_min` up, each cell's centre reachable or not. For pictures of the envelope.
    pub(crate) fn reach_grid(&self, area: Rect, height_m: f64, step_m: f64) -> Vec<Vec<bool>> {
        let (x, y) = area;
        let nx = ((x[1] - x[0]) / step_m).ceil().max(1.0) as usize;
        let ny = ((y[1] - y[0]) / step_m).ceil().max(1.0) as usize;
        (0..ny)
            .map(|j| {
                let py = y[0] + (j as f64 + 0.5) * step_m;
                (0..nx)
                    .map(|i| self.reachable([x[0] + (i as f64 + 0.5) * step_m, py], height_m))
                    .collect()
            })
            .collect()
    }
}

/// The boundary between `inside` (where `pred` holds) and `outside` (where it does not),
/// found by bisection; returns the last point known to satisfy `pred`.
fn bisect(inside: f64, outside: f64, pred: impl Fn(f64) -> bool) -> f64 {
    let (mut a, mut b) = (inside, outside);
    for _ in 0..BISECTIONS {
        let m = 0.5 * (a + b);
        if pred(m) {
            a = m;
        } else {
            b = m;
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::DEFAULT_MOUNT_HEIGHT_M;

    const PUSH_M: f64 = 0.002;

    /// The default table in front of a placement, as the scene has it.
    fn table(p: &Placement) -> Rect {
        let t = crate::scene::Rect::table_in_front_of(p);
        (t.x_m, t.y_m)
    }

    fn paper_workspace() -> Rect {
        Youbot::new(Placement::PAPER).effective_workspace_within(PUSH_M, table(&Placement::PAPER))
    }

    #[test]
    fn the_paper_placement_centres_the_workspace_on_the_origin() {
        let computed = Youbot::centred_placement(DEFAULT_MOUNT_HEIGHT_M, PUSH_M, table);
        let paper = Placement::PAPER;
        assert!(computed.base_in_world_m[0].abs() < 1e-9);
        assert!(
            (computed.base_in_world_m[1] - paper.base_in_world_m[1]).abs() <= 0.00005,
            "computed {:?}",
            computed.base_in_world_m
        );
        let (x, y) = paper_workspace();
        assert!(
            (x[0] + x[1]).abs() < 1e-6 && (y[0] + y[1]).abs() < 1e-4,
            "{x:?} {y:?}"
        );
    }

    #[test]
    fn borders_are_the_extensions_and_the_far_corners_are_out_of_reach() {
        let robot = Youbot::new(Placement::PAPER);
        let (x, y) = paper_workspace();
        let eps = 1e-4;
        // Each border's midpoint is reachable just inside and not just outside, but the
        // near one, the table's edge, where the arm reaches farther (over the gap between
        // table and base).
        for (inside, outside) in [
            ([x[0] + eps, 0.0], [x[0] - eps, 0.0]),
            ([x[1] - eps, 0.0], [x[1] + eps, 0.0]),
            ([0.0, y[1] - eps], [0.0, y[1] + eps]),
        ] {
            assert!(robot.reachable(inside, PUSH_M), "{inside:?}");
            assert!(!robot.reachable(outside, PUSH_M), "{outside:?}");
        }
        assert!(robot.reachable([0.0, y[0] - 0.01], PUSH_M));
        assert_eq!(y[0], table(&Placement::PAPER).1[0]);
        assert!(!robot.reachable([x[0] + 0.01, y[1] - 0.01], PUSH_M));
        assert!(!robot.reachable([x[1] - 0.01, y[1] - 0.01], PUSH_M));
        assert!(robot.reachable([x[1] - 0.01, y[0] + 0.01], PUSH_M));
        // Wider than deep: the youBot's reach is a crescent in front of it.
        assert!(x[1] - x[0] > 2.0 * (y[1] - y[0]), "{x:?} {y:?}");
    }

    #[test]
    fn a_line_is_cut_to_its_reachable_part() {
        let robot = Youbot::new(Placement::PAPER);
        let (x, y) = paper_workspace();
        // Along x near the far border: only the middle is reachable.
        let yy = y[1] - 0.02;
        let [t0, t1] = robot
            .reachable_part([x[0], yy], [x[1], yy], PUSH_M)
            .unwrap();
        assert!(t0 > 0.1 && t1 < 0.9 && t1 > t0, "{t0} {t1}");
        let at = |t: f64| [x[0] + t * (x[1] - x[0]), yy];
        let yaw = 0.0;
        let ik = |p: [f64; 2]| robot.ik_push(DVec3::new(p[0], p[1], PUSH_M), yaw, None);
        assert!(ik(at(t0 + 1e-4)).is_ok() && ik(at(t0 - 1e-3)).is_err());
        assert!(ik(at(t1 - 1e-4)).is_ok() && ik(at(t1 + 1e-3)).is_err());
        // Wholly reachable: untouched; wholly out of reach: none.
        assert_eq!(
            robot.reachable_part([-0.05, 0.0], [0.05, 0.0], PUSH_M),
            Some([0.0, 1.0])
        );
        assert_eq!(robot.reachable_part([0.5, 0.5], [0.6, 0.5], PUSH_M), None);
    }
}
