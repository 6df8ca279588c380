//! Motions and their time: what robot time comes from.
//!
//! A push is five segments: *approach* (joint space, from the home pose to the gripper
//! above the start at travel height), *lower* (a vertical line down to push height), *sweep*
//! (the planned line at push height), *lift* (up to travel height) and *return* (joint space,
//! back home), each from rest to rest:
//! - joint space: every joint moves in proportion and finishes together, on a trapezoidal
//!   velocity profile whose top speed is the slowest joint's figure (pi/2 rad/s over its
//!   travel) and whose acceleration is [`MotionLimits::joint_accel_rad_per_s2`] over it;
//! - Cartesian lines: the tool centre point moves at the requested speed, accelerating and
//!   braking at [`MotionLimits::tcp_accel_m_per_s2`], and slower over each millimetre where a
//!   joint would otherwise pass its speed limit (near the edge of the reach, where the arm is
//!   stretched, its elbow turns fast for little travel): a speed limit per millimetre, then
//!   a forward and a backward pass that keep the acceleration within bounds.
//!
//! Where the gripper cannot be lowered straight down onto a start near the edge of the
//! reach (the reach shrinks with height), it is lowered along a line from the nearest point
//! above it that it reaches at travel height, pulled towards joint 1; lifting is the same
//! backwards.

use glam::{DVec2, DVec3};

use super::ik::IkError;
use super::{JointAngles, Youbot, JOINTS};

/// Acceleration limits (speed limits are the joints' own figures).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MotionLimits {
    /// Every joint's acceleration limit, rad/s^2 (ours: the figures give none; 2 rad/s^2
    /// reaches a joint's top speed in 0.8 s).
    pub joint_accel_rad_per_s2: f64,
    /// The tool centre point's acceleration on Cartesian lines, m/s^2 (ours).
    pub tcp_accel_m_per_s2: f64,
}

impl Default for MotionLimits {
    fn default() -> Self {
        Self {
            joint_accel_rad_per_s2: 2.0,
            tcp_accel_m_per_s2: 0.5,
        }
    }
}

/// A trapezoidal (or, when too short to reach top speed, triangular) velocity profile
/// over a distance, from rest to rest.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Trapezoid {
    /// Distance covered.
    pub distance: f64,
    /// Top speed.
    pub v_max: f64,
    /// Acceleration (and deceleration).
    pub a_max: f64,
}

impl Trapezoid {
    /// The peak speed actually reached.
    fn v_peak(&self) -> f64 {
        self.v_max.min((self.distance * self.a_max).sqrt())
    }

    /// Total time, seconds.
    pub fn duration_s(&self) -> f64 {
        if self.distance <= 0.0 {
            return 0.0;
        }
        let v = self.v_peak();
        let ramp_t = v / self.a_max;
        let ramp_d = 0.5 * v * ramp_t;
        2.0 * ramp_t + (self.distance - 2.0 * ramp_d).max(0.0) / v
    }

    /// Distance covered at time `t_s` (clamped to the profile).
    pub fn position(&self, t_s: f64) -> f64 {
        if self.distance <= 0.0 {
            return 0.0;
        }
        let total = self.duration_s();
        let t = t_s.clamp(0.0, total);
        let v = self.v_peak();
        let ramp_t = v / self.a_max;
        let ramp_d = 0.5 * v * ramp_t;
        if t < ramp_t {
            0.5 * self.a_max * t * t
        } else if t > total - ramp_t {
            let r = total - t;
            self.distance - 0.5 * self.a_max * r * r
        } else {
            ramp_d + v * (t - ramp_t)
        }
    }
}

/// The part of a push a segment belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    /// Home to above the start (joint space).
    Approach,
    /// Down to push height.
    Lower,
    /// The push itself.
    Sweep,
    /// Up to travel height.
    Lift,
    /// Back home (joint space).
    Return,
}

impl Phase {
    /// All phases in order.
    pub const ALL: [Phase; 5] = [
        Phase::Approach,
        Phase::Lower,
        Phase::Sweep,
        Phase::Lift,
        Phase::Return,
    ];
}

/// One segment of a motion.
#[derive(Clone, Debug, PartialEq)]
pub enum Segment {
    /// Every joint from one pose to another in proportion.
    Joints {
        /// Start pose.
        from: JointAngles,
        /// End pose.
        to: JointAngles,
        /// Profile of `s` from 0 to 1.
        profile: Trapezoid,
    },
    /// The tool centre point along a straight line, gripper down, palm's x at `yaw_rad`.
    Line {
        /// Start, world frame, metres.
        from: DVec3,
        /// End, world frame, metres.
        to: DVec3,
        /// Palm's x axis, radians from world +x.
        yaw_rad: f64,
        /// When the tool centre point passes each millimetre of the line.
        timing: PathTiming,
        /// The pose at the start (continuity for the inverse kinematics).
        start_pose: JointAngles,
    },
}

/// When a path's equally spaced samples are passed: `times_s[k]` at `s = k / n`.
#[derive(Clone, Debug, PartialEq)]
pub struct PathTiming {
    /// Cumulative seconds at each sample, from 0.
    pub times_s: Vec<f64>,
}

impl PathTiming {
    /// The same speed all along: `duration_s` over `n` intervals.
    pub fn uniform(n: usize, duration_s: f64) -> PathTiming {
        let n = n.max(1);
        PathTiming {
            times_s: (0..=n).map(|k| duration_s * k as f64 / n as f64).collect(),
        }
    }

    /// From rest to rest over `n` intervals of `ds_m`, each no faster than its cap (m/s),
    /// accelerating and braking at no more than `accel_m_per_s2`.
    pub fn limited(caps_m_per_s: &[f64], ds_m: f64, accel_m_per_s2: f64) -> PathTiming {
        let n = caps_m_per_s.len().max(1);
        let cap = |k: usize| caps_m_per_s.get(k).copied().unwrap_or(0.0);
        // Speeds at the samples: at rest at both ends, within the caps on either side.
        let mut v = vec![0.0f64; n + 1];
        for (k, vk) in v.iter_mut().enumerate().take(n).skip(1) {
            *vk = cap(k - 1).min(cap(k));
        }
        let step = 2.0 * accel_m_per_s2 * ds_m;
        for k in 1..=n {
            v[k] = v[k].min((v[k - 1] * v[k - 1] + step).sqrt());
        }
        for k in (0..n).rev() {
            v[k] = v[k].min((v[k + 1] * v[k + 1] + step).sqrt());
        }
        let mut times_s = Vec::with_capacity(n + 1);
        let mut t = 0.0;
        times_s.push(t);
        for k in 0..n {
            let mean = 0.5 * (v[k] + v[k + 1]);
            t += if mean > 0.0 {
                ds_m / mean
            } else {
                2.0 * (ds_m / accel_m_per_s2).sqrt()
            };
            times_s.push(t);
        }
        PathTiming { times_s }
    }

    /// Total seconds.
    pub fn duration_s(&self) -> f64 {
        self.times_s.last().copied().unwrap_or(0.0)
    }

    /// The path parameter `s` (0 to 1) at `t_s`.
    pub fn s_at(&self, t_s: f64) -> f64 {
        let n = self.times_s.len().saturating_sub(1);
        if n == 0 || t_s >= self.duration_s() {
            return 1.0;
        }
        if t_s <= 0.0 {
            return 0.0;
        }
        let k = self.times_s.partition_point(|&x| x <= t_s).clamp(1, n);
        let (t0, t1) = (self.times_s[k - 1], self.times_s[k]);
        let f = if t1 > t0 { (t_s - t0) / (t1 - t0) } else { 1.0 };
        ((k - 1) as f64 + f) / n as f64
    }
}

impl Segment {
    /// Its duration, seconds.
    pub fn duration_s(&self) -> f64 {
        match self {
            Segment::Joints { profile, .. } => profile.duration_s(),
            Segment::Line { timing, .. } => timing.duration_s(),
        }
    }

    /// The pose at `t_s` into the segment; `previous` (the pose a step before) keeps the
    /// inverse kinematics on the same branch.
    pub fn pose_at(&self, robot: &Youbot, t_s: f64, previous: &JointAngles) -> JointAngles {
        match self {
            Segment::Joints { from, to, profile } => {
                let s = profile.position(t_s);
                if s >= profile.distance {
                    return *to;
                }
                let mut q = from.0;
                for (k, v) in q.iter_mut().enumerate() {
                    *v += s * (to.0[k] - from.0[k]);
                }
                JointAngles(q)
            }
            Segment::Line {
                from,
                to,
                yaw_rad,
                timing,
                start_pose,
            } => {
                let s = timing.s_at(t_s);
                let p = from.lerp(*to, s);
                let near = if s == 0.0 { start_pose } else { previous };
                // The line was checked when planned; fall back to the previous pose if a
                // rounding at its very end still fails.
                robot.ik_push(p, *yaw_rad, Some(near)).unwrap_or(*previous)
            }
        }
    }

    /// The pose at its end.
    pub fn end_pose(&self, robot: &Youbot) -> JointAngles {
        match self {
            Segment::Joints { to, .. } => *to,
            Segment::Line {
                to,
                yaw_rad,
                start_pose,
                from,
                ..
            } => {
                // Walk the line for continuity, as the physics does.
                let n = ((from.distance(*to) / 0.001).ceil() as usize).max(1);
                let mut q = *start_pose;
                for k in 1..=n {
                    let p = from.lerp(*to, k as f64 / n as f64);
                    q = robot.ik_push(p, *yaw_rad, Some(&q)).unwrap_or(q);
                }
                q
            }
        }
    }
}

/// A joint-space segment between two poses.
pub fn joint_segment(from: JointAngles, to: JointAngles, limits: &MotionLimits) -> Segment {
    // Over s in 0..1 joint k moves |dq_k|: the slowest joint sets the pace.
    let mut v = f64::INFINITY;
    let mut a = f64::INFINITY;
    for (k, j) in JOINTS.iter().enumerate() {
        let d = (to.0[k] - from.0[k]).abs();
        if d > 1e-12 {
            v = v.min(j.max_speed_rad_per_s / d);
            a = a.min(limits.joint_accel_rad_per_s2 / d);
        }
    }
    let moving = v.is_finite();
    Segment::Joints {
        from,
        to,
        profile: Trapezoid {
            distance: if moving { 1.0 } else { 0.0 },
            v_max: if moving { v } else { 1.0 },
            a_max: if moving { a } else { 1.0 },
        },
    }
}

/// A Cartesian segment along `from`-`to` at `speed_m_per_s`, starting from `start_pose`;
/// fails where a point of the line cannot be reached. Returns the pose at its end too.
pub fn line_segment(
    robot: &Youbot,
    from: DVec3,
    to: DVec3,
    yaw_rad: f64,
    speed_m_per_s: f64,
    start_pose: JointAngles,
    limits: &MotionLimits,
) -> Result<(Segment, JointAngles), IkError> {
    let length = from.distance(to);
    let n = ((length / 0.001).ceil() as usize).max(1);
    let ds = length / n as f64;
    let mut q = start_pose;
    let mut caps = Vec::with_capacity(n);
    for k in 1..=n {
        let p = from.lerp(to, k as f64 / n as f64);
        let next = robot.ik_push(p, yaw_rad, Some(&q))?;
        // The fastest the tool centre point may cross this millimetre: the asked speed,
        // unless a joint would turn faster than its limit.
        let mut cap = speed_m_per_s;
        for (j, joint) in JOINTS.iter().enumerate() {
            let dq = (next.0[j] - q.0[j]).abs();
            if dq > 1e-12 {
                cap = cap.min(joint.max_speed_rad_per_s * ds / dq);
            }
        }
        caps.push(cap);
        q = next;
    }
    let timing = if length > 0.0 {
        PathTiming::limited(&caps, ds, limits.tcp_accel_m_per_s2)
    } else {
        PathTiming::uniform(1, 0.0)
    };
    Ok((
        Segment::Line {
            from,
            to,
            yaw_rad,
            timing,
            start_pose,
        },
        q,
    ))
}

/// Heights and speeds of a push's motion.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PushSettings {
    /// Height of the gripper's tip above the table while travelling to and from a push,
    /// metres: above a stack of three 19 mm bricks with 23 mm to spare.
    pub travel_height_m: f64,
    /// Lowering and lifting speed, m/s.
    pub vertical_speed_m_per_s: f64,
    /// Sweeps shorter than this after cutting to the reach are refused, metres.
    pub min_sweep_m: f64,
    /// Acceleration limits.
    pub limits: MotionLimits,
}

impl Default for PushSettings {
    fn default() -> Self {
        Self {
            travel_height_m: 0.08,
            vertical_speed_m_per_s: 0.05,
            min_sweep_m: 0.005,
            limits: MotionLimits::default(),
        }
    }
}

/// A push planned for the arm: its segments and the line actually swept.
#[derive(Clone, Debug, PartialEq)]
pub struct PushMotion {
    /// The segments in order, with their phase.
    pub segments: Vec<(Phase, Segment)>,
    /// The swept line's start and end on the table plane, world frame, metres.
    pub swept_m: [DVec2; 2],
    /// Whether the line asked for was cut to its reachable part.
    pub cut_by_reach: bool,
}

impl PushMotion {
    /// Robot seconds of the whole motion.
    pub fn duration_s(&self) -> f64 {
        self.segments.iter().map(|(_, s)| s.duration_s()).sum()
    }

    /// Robot seconds of one phase.
    pub fn phase_s(&self, phase: Phase) -> f64 {
        self.segments
            .iter()
            .filter(|(p, _)| *p == phase)
            .map(|(_, s)| s.duration_s())
            .sum()
    }
}

/// Why a push was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PushRefusal {
    /// No usable part of the line lies in the reach.
    #[error("no part of the line from ({:.3}, {:.3}) to ({:.3}, {:.3}) m at {height_m:.3} m is within the arm's reach{}", from[0], from[1], to[0], to[1], reason.as_ref().map(|r| format!(" ({r})")).unwrap_or_default())]
    OutOfReach {
        /// Requested start.
        from: [f64; 2],
        /// Requested end.
        to: [f64; 2],
        /// Push height.
        height_m: f64,
        /// Why the start cannot be reached.
        reason: Option<IkError>,
    },
    /// The reachable part is shorter than the smallest sweep.
    #[error("only {length_m:.4} m of the line lies within the arm's reach (at least {min_m} m is swept)")]
    TooShort {
        /// Reachable length.
        length_m: f64,
        /// The smallest sweep.
        min_m: f64,
    },
    /// The gripper cannot come down onto the start, or go up from the end.
    #[error("the gripper cannot {what}: {reason}")]
    NoWayDown {
        /// "be lowered onto the start" or "be lifted from the end".
        what: &'static str,
        /// Why.
        reason: IkError,
    },
}

/// The point above `p` at travel height that the gripper reaches, pulled towards joint 1
/// in 2 mm steps up to 15 cm.
fn above(robot: &Youbot, p: DVec2, height_m: f64, yaw_rad: f64) -> Result<DVec3, IkError> {
    let j1 = DVec2::from(robot.joint1_axis_in_world());
    let towards = (j1 - p).normalize_or_zero();
    let mut last = None;
    for k in 0..=75 {
        let q = p + towards * (0.002 * k as f64);
        let at = DVec3::new(q.x, q.y, height_m);
        match robot.ik_push(at, yaw_rad, None) {
            Ok(_) => return Ok(at),
            Err(e) => last = Some(e),
        }
    }
    Err(last.unwrap_or(IkError::TooFar {
        distance_m: f64::INFINITY,
        max_m: 0.29,
    }))
}

impl Youbot {
    /// Plans a push from pose `from` (the home pose, normally): the line `start`-`end` on
    /// the table plane at `height_m`, swept at `speed_m_per_s` with the palm's x axis along
    /// it, cut to its reachable part; returns home at the end.
    pub fn plan_push(
        &self,
        from: JointAngles,
        start: DVec2,
        end: DVec2,
        height_m: f64,
        speed_m_per_s: f64,
        settings: &PushSettings,
    ) -> Result<PushMotion, PushRefusal> {
        let limits = &settings.limits;
        let [t0, t1] = self
            .reachable_part(start.to_array(), end.to_array(), height_m)
            .ok_or_else(|| PushRefusal::OutOfReach {
                from: start.to_array(),
                to: end.to_array(),
                height_m,
                reason: self.unreachable_reason(start.to_array(), height_m),
            })?;
        let (s, e) = (start.lerp(end, t0), start.lerp(end, t1));
        let length = s.distance(e);
        if length < settings.min_sweep_m {
            return Err(PushRefusal::TooShort {
                length_m: length,
                min_m: settings.min_sweep_m,
            });
        }
        let cut_by_reach = t0 > 0.0 || t1 < 1.0;
        let d = e - s;
        let yaw = d.y.atan2(d.x);
        let low = |p: DVec2| DVec3::new(p.x, p.y, height_m);
        let travel = settings.travel_height_m.max(height_m);
        let down_from = above(self, s, travel, yaw).map_err(|reason| PushRefusal::NoWayDown {
            what: "be lowered onto the start",
            reason,
        })?;
        let up_to = above(self, e, travel, yaw).map_err(|reason| PushRefusal::NoWayDown {
            what: "be lifted from the end",
            reason,
        })?;
        let pre = self
            .ik_push(down_from, yaw, Some(&from))
            .map_err(|reason| PushRefusal::NoWayDown {
                what: "be lowered onto the start",
                reason,
            })?;
        let mut segments = vec![(Phase::Approach, joint_segment(from, pre, limits))];
        let lower_err = |reason| PushRefusal::NoWayDown {
            what: "be lowered onto the start",
            reason,
        };
        let (lower, at_start) = line_segment(
            self,
            down_from,
            low(s),
            yaw,
            settings.vertical_speed_m_per_s,
            pre,
            limits,
        )
        .map_err(lower_err)?;
        segments.push((Phase::Lower, lower));
        let (sweep, at_end) =
            line_segment(self, low(s), low(e), yaw, speed_m_per_s, at_start, limits).map_err(
                |reason| PushRefusal::OutOfReach {
                    from: s.to_array(),
                    to: e.to_array(),
                    height_m,
                    reason: Some(reason),
                },
            )?;
        segments.push((Phase::Sweep, sweep));
        let (lift, post) = line_segment(
            self,
            low(e),
            up_to,
            yaw,
            settings.vertical_speed_m_per_s,
            at_end,
            limits,
        )
        .map_err(|reason| PushRefusal::NoWayDown {
            what: "be lifted from the end",
            reason,
        })?;
        segments.push((Phase::Lift, lift));
        segments.push((Phase::Return, joint_segment(post, from, limits)));
        Ok(PushMotion {
            segments,
            swept_m: [s, e],
            cut_by_reach,
        })
    }

    /// Plans the attempt at a target out of reach (the paper's lost object: "the gripper
    /// moves to the noise object however it fails to come in contact"): from pose `from`
    /// the arm moves, in joint space, to above the point nearest `target` that the gripper
    /// reaches at travel height (on the line from joint 1 to the target), the gripper
    /// pointing at it, and back. Nothing is swept: `swept_m` is that point twice, and
    /// `cut_by_reach` is true.
    pub fn plan_reach_toward(
        &self,
        from: JointAngles,
        target: DVec2,
        settings: &PushSettings,
    ) -> Result<PushMotion, PushRefusal> {
        let limits = &settings.limits;
        let j1 = DVec2::from(self.joint1_axis_in_world());
        let d = target - j1;
        let yaw = d.y.atan2(d.x);
        let no_way = |reason| PushRefusal::NoWayDown {
            what: "reach towards the target",
            reason,
        };
        let at = above(self, target, settings.travel_height_m, yaw).map_err(no_way)?;
        let pre = self.ik_push(at, yaw, Some(&from)).map_err(no_way)?;
        let q = DVec2::new(at.x, at.y);
        Ok(PushMotion {
            segments: vec![
                (Phase::Approach, joint_segment(from, pre, limits)),
                (Phase::Return, joint_segment(pre, from, limits)),
            ],
            swept_m: [q, q],
            cut_by_reach: true,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::Placement;

    #[test]
    fn a_trapezoid_adds_up() {
        // 2 rad at 1 rad/s top speed and 2 rad/s^2: 0.5 s up, 1.5 s cruising, 0.5 s down.
        let t = Trapezoid {
            distance: 2.0,
            v_max: 1.0,
            a_max: 2.0,
        };
        assert!((t.duration_s() - 2.5).abs() < 1e-12);
        assert!((t.position(0.5) - 0.25).abs() < 1e-12);
        assert!((t.position(2.5) - 2.0).abs() < 1e-12);
        // Too short to reach top speed: a triangle, 2 sqrt(d / a).
        let t = Trapezoid {
            distance: 0.18,
            v_max: 1.0,
            a_max: 2.0,
        };
        assert!((t.duration_s() - 2.0 * (0.18f64 / 2.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_limited_path_slows_only_where_capped() {
        // 100 mm at 0.05 m/s, but 10 mm in the middle capped at 0.01 m/s.
        let mut caps = vec![0.05; 100];
        for c in &mut caps[45..55] {
            *c = 0.01;
        }
        let t = PathTiming::limited(&caps, 0.001, 0.5);
        // 90 mm at 0.05 and 10 mm at 0.01 is 2.8 s, plus the ramps (about 0.1 s at the
        // ends, a few hundredths for the slow-down and the speed-up).
        let d = t.duration_s();
        assert!((2.85..3.0).contains(&d), "{d}");
        assert_eq!(t.s_at(0.0), 0.0);
        assert_eq!(t.s_at(d), 1.0);
        assert!((t.s_at(0.5 * d) - 0.5).abs() < 0.02);
    }

    #[test]
    fn a_joint_move_is_paced_by_its_largest_joint() {
        let limits = MotionLimits::default();
        let from = crate::robot::CANDLE;
        let mut to = from;
        to.0[2] -= 1.2; // joint 3 by 1.2 rad
        to.0[0] += 0.3;
        let seg = joint_segment(from, to, &limits);
        // Joint 3 alone: pi/2 rad/s, 2 rad/s^2 over 1.2 rad: peak sqrt(2.4) = 1.549 < pi/2,
        // a triangle of 2 sqrt(1.2 / 2) s.
        let expected = 2.0 * (1.2f64 / 2.0).sqrt();
        assert!(
            (seg.duration_s() - expected).abs() < 1e-9,
            "{}",
            seg.duration_s()
        );
    }

    #[test]
    fn a_push_plans_all_five_phases_and_times_the_sweep_by_its_speed() {
        let robot = Youbot::new(Placement::PAPER);
        let home = robot.home_pose();
        let m = robot
            .plan_push(
                home,
                DVec2::new(-0.1, 0.0),
                DVec2::new(0.1, 0.0),
                0.002,
                0.05,
                &PushSettings::default(),
            )
            .unwrap();
        assert!(!m.cut_by_reach);
        let phases: Vec<Phase> = m.segments.iter().map(|(p, _)| *p).collect();
        assert_eq!(phases, Phase::ALL);
        // 0.2 m at 0.05 m/s: 4 s cruising plus 0.1 s for the ramps at 0.5 m/s^2.
        let sweep = m.phase_s(Phase::Sweep);
        assert!((sweep - 4.1).abs() < 0.002, "{sweep}");
        // Lowering 78 mm at 0.05 m/s, ramps slowed by the joints' acceleration limit.
        let lower = m.phase_s(Phase::Lower);
        assert!(
            (0.078 / 0.05 + 0.1..0.078 / 0.05 + 0.3).contains(&lower),
            "{lower}"
        );
        assert!(m.phase_s(Phase::Approach) > 0.3);
        // No phase is slowed to a crawl: the whole push takes seconds, not minutes.
        assert!(m.duration_s() < 15.0, "{}", m.duration_s());
        // Back home exactly.
        let (_, last) = m.segments.last().unwrap();
        assert_eq!(last.end_pose(&robot), home);
    }

    #[test]
    fn pushes_out_of_reach_are_cut_or_refused_with_a_reason() {
        let robot = Youbot::new(Placement::PAPER);
        let home = robot.home_pose();
        let s = PushSettings::default();
        let (x, y) = robot.effective_workspace(0.002);
        let yy = y[1] - 0.02;
        let m = robot
            .plan_push(
                home,
                DVec2::new(x[0], yy),
                DVec2::new(x[1], yy),
                0.002,
                0.05,
                &s,
            )
            .unwrap();
        assert!(m.cut_by_reach);
        assert!(m.swept_m[0].x > x[0] + 0.05 && m.swept_m[1].x < x[1] - 0.05);
        // Cut at the edge of the reach, where the arm is stretched: still seconds.
        let sweep = m.phase_s(Phase::Sweep);
        let length = m.swept_m[0].distance(m.swept_m[1]);
        assert!(sweep < length / 0.05 + 3.0, "{sweep} s for {length} m");
        let e = robot
            .plan_push(
                home,
                DVec2::new(0.5, 0.5),
                DVec2::new(0.6, 0.5),
                0.002,
                0.05,
                &s,
            )
            .unwrap_err();
        assert!(e.to_string().contains("within the arm's reach"), "{e}");
    }
}
