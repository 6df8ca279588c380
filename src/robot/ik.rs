//! Inverse kinematics of the push pose: the closed gripper pointing straight down, its tool
//! centre point at a given position and height, its palm's x axis (the fingers' width,
//! across which the fingers close) along a given yaw.
//!
//! The closed form: the palm's pose fixes joint 5's origin (the wrist); joint 1 turns the
//! vertical plane through joint 1's axis and the wrist (facing it, or facing away with the
//! arm bent back over the base); in that plane joints 2-4 are a planar chain of 0.155 m and
//! 0.135 m links to joint 4, whose link then points straight down, so joint 4's position
//! follows from the wrist's and the law of cosines gives joint 3 (elbow one way or the
//! other) and then joint 2; joint 4 makes the chain's angles sum to 180 degrees; joint 5
//! turns the palm to the yaw (the two fingers are alike, so the yaw and the yaw plus 180
//! degrees both serve). Of the candidates inside every joint's limits, the one nearest a
//! given pose wins (continuity along a motion), else a fixed preference.

use glam::DVec3;

use super::{JointAngles, Youbot, FINGER_SIZE_M, JOINTS, TCP_IN_PALM_M};

/// Link 2's length (joint 2 to joint 3), metres.
pub(crate) const LINK_2_M: f64 = 0.155;
/// Link 3's length (joint 3 to joint 4), metres.
pub(crate) const LINK_3_M: f64 = 0.135;

/// Smallest clearance kept between the gripper and the base, metres.
pub(crate) const BASE_CLEARANCE_M: f64 = 0.005;

/// Why a push pose cannot be reached.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IkError {
    /// The wrist would be farther from the shoulder than links 2 and 3 reach.
    #[error("out of reach: the wrist would be {distance_m:.3} m from the shoulder, links 2 and 3 reach {max_m:.3} m")]
    TooFar {
        /// Shoulder to joint 4, metres.
        distance_m: f64,
        /// Their sum, metres.
        max_m: f64,
    },
    /// A joint would leave its range.
    #[error(
        "{joint} would need {angle_deg:.1} degrees, outside its range {lo_deg:.1} to {hi_deg:.1}"
    )]
    JointLimit {
        /// The joint's name.
        joint: &'static str,
        /// The angle it would need, in its own convention, degrees (the representative
        /// nearest its range).
        angle_deg: f64,
        /// Its lower limit, degrees.
        lo_deg: f64,
        /// Its upper limit, degrees.
        hi_deg: f64,
    },
    /// The gripper would come too close to the base.
    #[error("the gripper would come within {clearance_m:.3} m of the base (it keeps {BASE_CLEARANCE_M} m)")]
    Base {
        /// Its clearance, metres (negative: inside the base).
        clearance_m: f64,
    },
}

/// `x.rem_euclid(TAU)`, bit for bit, without its `fmod` (a software routine here) for the
/// angles inverse kinematics meets, within two turns either side of zero; `fmod` for the
/// rest.
fn rem_turn(x: f64) -> f64 {
    let t = std::f64::consts::TAU;
    if (0.0..t).contains(&x) {
        x
    } else if x > -t && x < 0.0 {
        // `x % t` is `x` itself here, and `rem_euclid` adds one turn.
        x + t
    } else if (t..2.0 * t).contains(&x) {
        // `x % t` is `x - t`, exact (Sterbenz: x is within a factor of two of t).
        x - t
    } else {
        x.rem_euclid(t)
    }
}

fn wrap_pi(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let r = rem_turn(a + std::f64::consts::PI) - std::f64::consts::PI;
    if r <= -std::f64::consts::PI {
        r + t
    } else {
        r
    }
}

/// `q` moved by whole turns into the joint's range, or the violation (how far the nearest
/// representative is outside it, radians) with that representative.
fn into_range(q: f64, limits: [f64; 2]) -> Result<f64, (f64, f64)> {
    let t = std::f64::consts::TAU;
    let base = limits[0] + rem_turn(q - limits[0]);
    if base <= limits[1] + 1e-12 {
        return Ok(base.min(limits[1]));
    }
    // Outside: the nearer of the representatives just above the top and just below the bottom.
    let over = base - limits[1];
    let under = limits[0] - (base - t);
    if over <= under {
        Err((over, base))
    } else {
        Err((under, base - t))
    }
}

/// One solution of the push pose, with what the fixed preference ranks it by.
struct Solution {
    q: JointAngles,
    /// The arm bent back over the base (joint 1 facing away from the point).
    facing_away: bool,
    /// The elbow below the shoulder-wrist line.
    elbow_down: bool,
    /// The palm's yaw turned half a turn from the one asked.
    yaw_turned: bool,
}

impl Youbot {
    /// The joint angles that put the tool centre point at `tcp_in_world` with the gripper
    /// pointing straight down and the palm's x axis at `yaw_rad` (world frame, from +x
    /// towards +y), every joint inside its limits and the gripper clear of the base. Of
    /// several solutions the one nearest `near` wins; without `near`, the arm facing the
    /// point with its elbow up.
    pub fn ik_push(
        &self,
        tcp_in_world: DVec3,
        yaw_rad: f64,
        near: Option<&JointAngles>,
    ) -> Result<JointAngles, IkError> {
        self.check_base(tcp_in_world, yaw_rad)?;
        let mut best: Option<(f64, JointAngles)> = None;
        let mut failure: Option<(f64, IkError)> = None;
        let note_failure = |v: f64, e: &dyn Fn() -> IkError| {
            if failure.as_ref().is_none_or(|(w, _)| v < *w) {
                failure = Some((v, e()));
            }
        };
        self.push_solutions(tcp_in_world, yaw_rad, note_failure, |s| {
            let cost = match near {
                Some(n) => {
                    s.q.0
                        .iter()
                        .zip(&n.0)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>()
                }
                // Facing the point, elbow up (the elbow above the shoulder-wrist line), the
                // palm's yaw as asked, in that order.
                None => {
                    f64::from(s.facing_away) * 4.0
                        + f64::from(s.elbow_down) * 2.0
                        + f64::from(s.yaw_turned)
                }
            };
            if best.as_ref().is_none_or(|(b, _)| cost < *b) {
                best = Some((cost, s.q));
            }
            std::ops::ControlFlow::Continue(())
        });
        match (best, failure) {
            (Some((_, q)), _) => Ok(q),
            (None, Some((_, e))) => Err(e),
            (None, None) => Err(IkError::TooFar {
                distance_m: f64::INFINITY,
                max_m: LINK_2_M + LINK_3_M,
            }),
        }
    }

    /// Whether [`Youbot::ik_push`] finds a solution (the same answer, without choosing
    /// among the solutions or naming why there is none).
    pub(crate) fn push_pose_exists(&self, tcp_in_world: DVec3, yaw_rad: f64) -> bool {
        if self.check_base(tcp_in_world, yaw_rad).is_err() {
            return false;
        }
        let mut found = false;
        self.push_solutions(
            tcp_in_world,
            yaw_rad,
            |_, _| {},
            |_| {
                found = true;
                std::ops::ControlFlow::Break(())
            },
        );
        found
    }

    /// Hands every solution of the push pose inside the joints' limits to `solution` (until
    /// it breaks), and every candidate that fails to `failure`, with its violation (metres
    /// beyond the reach or radians beyond a limit) and, built on demand, the error.
    fn push_solutions(
        &self,
        tcp_in_world: DVec3,
        yaw_rad: f64,
        mut failure: impl FnMut(f64, &dyn Fn() -> IkError),
        mut solution: impl FnMut(Solution) -> std::ops::ControlFlow<()>,
    ) {
        for yaw in [yaw_rad, yaw_rad + std::f64::consts::PI] {
            let (sy, cy) = yaw.sin_cos();
            let offset = DVec3::new(
                TCP_IN_PALM_M[0] * cy,
                TCP_IN_PALM_M[0] * sy,
                -TCP_IN_PALM_M[2],
            );
            let wrist = self
                .link0_from_world()
                .transform_point3(tcp_in_world - offset);
            let dx = wrist.x - JOINTS[0].origin_xyz_m[0];
            let dy = wrist.y - JOINTS[0].origin_xyz_m[1];
            let theta = dy.atan2(dx);
            let r = dx.hypot(dy);
            for (plane, u) in [(theta, r), (theta + std::f64::consts::PI, -r)] {
                // In link 1's frame: x along the plane, z up from link 1's origin.
                let x5 = u;
                let z5 = wrist.z - JOINTS[0].origin_xyz_m[2];
                // Link 4 points straight down: joint 5's origin (x, z) in link 4 becomes (-x, -z).
                let j4 = (
                    x5 + JOINTS[4].origin_xyz_m[0],
                    z5 + JOINTS[4].origin_xyz_m[2],
                );
                let (sx, sz) = (JOINTS[1].origin_xyz_m[0], JOINTS[1].origin_xyz_m[2]);
                let (ex, ez) = (j4.0 - sx, j4.1 - sz);
                let d2 = ex * ex + ez * ez;
                let c =
                    (d2 - LINK_2_M * LINK_2_M - LINK_3_M * LINK_3_M) / (2.0 * LINK_2_M * LINK_3_M);
                if c > 1.0 {
                    let d = d2.sqrt();
                    failure(d - (LINK_2_M + LINK_3_M), &|| IkError::TooFar {
                        distance_m: d,
                        max_m: LINK_2_M + LINK_3_M,
                    });
                    continue;
                }
                let c = c.max(-1.0);
                let shoulder_to_wrist = ex.atan2(ez);
                let phi5 = std::f64::consts::FRAC_PI_2 + plane + std::f64::consts::PI - yaw;
                // The elbow's two solutions mirror each other: the angle, and the shoulder's
                // offset from the shoulder-wrist line, change sign (sin, atan2 in y and the
                // negation are odd, cos even: the same values as computing each anew).
                let elbow_up = c.acos();
                let (s3, c3) = elbow_up.sin_cos();
                let beta_up = (LINK_3_M * s3).atan2(LINK_2_M + LINK_3_M * c3);
                for elbow in [1.0, -1.0] {
                    let a3 = elbow * elbow_up;
                    let beta = elbow * beta_up;
                    let a2 = shoulder_to_wrist - beta;
                    let a4 = wrap_pi(std::f64::consts::PI - a2 - a3);
                    // Undo each joint's origin rotation: q = angle + offset (joint 1 and 5
                    // turn about -z).
                    let raw = [
                        JOINTS[0].origin_rpy_rad[2] - plane,
                        a2 - JOINTS[1].origin_rpy_rad[1],
                        a3 - JOINTS[2].origin_rpy_rad[1],
                        a4 - JOINTS[3].origin_rpy_rad[1],
                        JOINTS[4].origin_rpy_rad[2] - phi5,
                    ];
                    let mut q = [0.0; 5];
                    let mut ok = true;
                    for (k, (v, j)) in raw.iter().zip(&JOINTS).enumerate() {
                        match into_range(*v, j.limits_rad) {
                            Ok(v) => q[k] = v,
                            Err((violation, nearest)) => {
                                ok = false;
                                failure(violation, &|| IkError::JointLimit {
                                    joint: j.name,
                                    angle_deg: nearest.to_degrees(),
                                    lo_deg: j.limits_rad[0].to_degrees(),
                                    hi_deg: j.limits_rad[1].to_degrees(),
                                });
                                break;
                            }
                        }
                    }
                    if !ok {
                        continue;
                    }
                    let found = Solution {
                        q: JointAngles(q),
                        facing_away: u < 0.0,
                        elbow_down: elbow * ex.signum() < 0.0,
                        yaw_turned: yaw != yaw_rad,
                    };
                    if solution(found).is_break() {
                        return;
                    }
                }
            }
        }
    }

    /// Whether the closed fingers at `tcp_in_world` with yaw `yaw_rad` keep
    /// [`BASE_CLEARANCE_M`] from the base. The fingers' tips are the gripper's lowest
    /// point: with them above the base's top the base is out of the way.
    fn check_base(&self, tcp_in_world: DVec3, yaw_rad: f64) -> Result<(), IkError> {
        let top_z = self.placement().mount_height_m;
        if tcp_in_world.z >= top_z + BASE_CLEARANCE_M {
            return Ok(());
        }
        let ([x0, x1], [y0, y1]) = self.base_footprint_m();
        // The fingers' footprint: half extents along the palm's x and y, the fingers 2 x
        // 8 mm apart plus their thickness.
        let hx = 0.5 * FINGER_SIZE_M[0];
        let hy = super::FINGER_Y_M + 0.5 * FINGER_SIZE_M[1];
        let (s, c) = yaw_rad.sin_cos();
        let ex = hx * c.abs() + hy * s.abs();
        let ey = hx * s.abs() + hy * c.abs();
        let gap_x = (x0 - (tcp_in_world.x + ex)).max(tcp_in_world.x - ex - x1);
        let gap_y = (y0 - (tcp_in_world.y + ey)).max(tcp_in_world.y - ey - y1);
        let clearance = gap_x.max(gap_y);
        if clearance < BASE_CLEARANCE_M {
            return Err(IkError::Base {
                clearance_m: clearance,
            });
        }
        Ok(())
    }

    /// The home pose: the gripper pointing down 0.15 m above the table top, 0.10 m in front
    /// of joint 1's axis (over the base's front, behind the table's edge), the palm's x
    /// axis forward. The candle if that cannot be reached (a mount height far from the
    /// default).
    pub fn home_pose(&self) -> JointAngles {
        let [jx, jy] = self.joint1_axis_in_world();
        self.ik_push(
            DVec3::new(jx, jy + HOME_AHEAD_M, HOME_HEIGHT_M),
            std::f64::consts::FRAC_PI_2,
            None,
        )
        .unwrap_or(super::CANDLE)
    }
}

/// Height of the tool centre point above the table in the home pose, metres.
pub(crate) const HOME_HEIGHT_M: f64 = 0.15;
/// How far in front of joint 1's axis the tool centre point is in the home pose, metres.
pub(crate) const HOME_AHEAD_M: f64 = 0.10;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Placement;

    fn palm_points_down(robot: &Youbot, q: &JointAngles) -> f64 {
        let z = robot.world_from_palm(q).matrix3 * DVec3::Z;
        (z + DVec3::Z).length()
    }

    /// The elbow's mirrored solution is derived from the other one's angle, sine and
    /// shoulder offset by negation: that is the same as computing it anew only if sine
    /// and atan2 (in y) are odd and cosine even bit for bit, as they are here.
    #[test]
    fn the_mirrored_elbow_is_the_one_computed_anew() {
        for k in 0..=20_000 {
            let c = -1.0 + 2.0 * k as f64 / 20_000.0;
            let a3 = c.acos();
            let (s3, c3) = a3.sin_cos();
            let beta = (LINK_3_M * s3).atan2(LINK_2_M + LINK_3_M * c3);
            let mirrored = -a3;
            assert_eq!(mirrored.sin().to_bits(), (-s3).to_bits(), "sin at c = {c}");
            assert_eq!(mirrored.cos().to_bits(), c3.to_bits(), "cos at c = {c}");
            let anew = (LINK_3_M * mirrored.sin()).atan2(LINK_2_M + LINK_3_M * mirrored.cos());
            assert_eq!(
                anew.to_bits(),
                (-beta).to_bits(),
                "the shoulder offset at c = {c}"
            );
        }
    }

    #[test]
    fn round_trip_over_a_grid_of_push_poses() {
        let robot = Youbot::new(Placement::PAPER);
        let mut solved = 0;
        for ix in -24..=24 {
            for iy in -10..=10 {
                for (h, yaw) in [(0.002, 0.3), (0.022, -1.2), (0.041, 2.0), (0.08, 0.0)] {
                    let p = DVec3::new(ix as f64 * 0.01, iy as f64 * 0.01, h);
                    let Ok(q) = robot.ik_push(p, yaw, None) else {
                        continue;
                    };
                    solved += 1;
                    assert!(q.within_limits(1e-9), "{p}: {:?}", q.degrees());
                    let back = robot.tcp_in_world(&q);
                    assert!(back.distance(p) < 1e-4, "{p}: fk {back}");
                    assert!(palm_points_down(&robot, &q) < 1e-9);
                    // The palm's x axis lies along the yaw (or against it).
                    let x = robot.world_from_palm(&q).matrix3 * DVec3::X;
                    let along = x.x * yaw.cos() + x.y * yaw.sin();
                    assert!((along.abs() - 1.0).abs() < 1e-9, "{p}: palm x {x}");
                }
            }
        }
        assert!(solved > 1000, "only {solved} poses solved");
    }

    #[test]
    fn the_turn_remainder_is_rem_euclid_bit_for_bit() {
        let t = std::f64::consts::TAU;
        let mut edges = vec![
            0.0,
            -0.0,
            t,
            -t,
            2.0 * t,
            -2.0 * t,
            1e-300,
            -1e-300,
            7.0 * t,
        ];
        for e in [t, -t, 2.0 * t, -2.0 * t, 0.0] {
            edges.extend([e.next_up(), e.next_down()]);
        }
        let sweep = (0..200_000).map(|k| -30.0 + k as f64 * 3e-4 + 1e-7 * (k % 7) as f64);
        for x in edges.into_iter().chain(sweep) {
            assert_eq!(rem_turn(x).to_bits(), x.rem_euclid(t).to_bits(), "{x:e}");
        }
        assert!(rem_turn(f64::NAN).is_nan());
    }

    #[test]
    fn a_push_pose_exists_exactly_where_the_solver_finds_one() {
        let robot = Youbot::new(Placement::PAPER);
        let (mut found, mut not) = (0, 0);
        for ix in -40..=40 {
            for iy in -20..=20 {
                for (h, yaw) in [(0.002, 0.3), (0.022, -1.2), (0.041, 2.0), (0.2, 0.0)] {
                    let p = DVec3::new(ix as f64 * 0.008, iy as f64 * 0.008, h);
                    let exists = robot.push_pose_exists(p, yaw);
                    assert_eq!(exists, robot.ik_push(p, yaw, None).is_ok(), "{p} {yaw}");
                    if exists {
                        found += 1;
                    } else {
                        not += 1;
                    }
                }
            }
        }
        assert!(found > 1000 && not > 1000, "{found} found, {not} not");
    }

    #[test]
    fn refuses_just_beyond_the_reach_and_names_why() {
        let robot = Youbot::new(Placement::PAPER);
        let [jx, jy] = robot.joint1_axis_in_world();
        let at = |u: f64| DVec3::new(jx, jy + u, 0.002);
        assert!(robot.ik_push(at(0.30), 1.0, None).is_ok());
        let far = robot.ik_push(at(0.35), 1.0, None).unwrap_err();
        assert!(matches!(far, IkError::TooFar { .. }), "{far}");
        assert!(far.to_string().contains("out of reach"), "{far}");
        // Over the base: the gripper would hit it.
        let near = robot.ik_push(at(0.05), 1.0, None).unwrap_err();
        assert!(matches!(near, IkError::Base { .. }), "{near}");
        // High above the table the gripper cannot point down.
        let e = robot
            .ik_push(DVec3::new(jx, jy + 0.2, 0.2), 1.0, None)
            .unwrap_err();
        assert!(
            matches!(e, IkError::JointLimit { .. } | IkError::TooFar { .. }),
            "{e}"
        );
    }

    #[test]
    fn nearest_solution_follows_a_motion_without_jumps() {
        let robot = Youbot::new(Placement::PAPER);
        let mut q = robot
            .ik_push(DVec3::new(-0.15, 0.0, 0.002), 0.0, None)
            .unwrap();
        for k in 1..=300 {
            let p = DVec3::new(-0.15 + 0.001 * k as f64, 0.0, 0.002);
            let next = robot.ik_push(p, 0.0, Some(&q)).unwrap();
            assert!(next.max_abs_diff(&q) < 0.05, "{p}");
            q = next;
        }
    }

    #[test]
    fn home_is_reached_with_the_gripper_down() {
        let robot = Youbot::new(Placement::PAPER);
        let home = robot.home_pose();
        assert_ne!(home, crate::robot::CANDLE);
        let tcp = robot.tcp_in_world(&home);
        assert!((tcp.z - HOME_HEIGHT_M).abs() < 1e-9);
        assert!(palm_points_down(&robot, &home) < 1e-9);
    }
}
