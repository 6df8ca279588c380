//! Segments and their timing: trapezoids in joint space, lines with a speed limit per
//! millimetre, and the phases of a push.

use glam::DVec3;

use crate::robot::ik::IkError;
use crate::robot::{JointAngles, Youbot, JOINTS};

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
pub(crate) struct Trapezoid {
    /// Distance covered.
    pub distance: f64,
    /// Top speed.
    pub(crate) v_max: f64,
    /// Acceleration (and deceleration).
    pub a_max: f64,
}

impl Trapezoid {
    /// The peak speed actually reached.
    fn v_peak(&self) -> f64 {
        self.v_max.min((self.distance * self.a_max).sqrt())
    }

    /// Total time, seconds.
    pub(crate) fn duration_s(&self) -> f64 {
        if self.distance <= 0.0 {
            return 0.0;
        }
        let v = self.v_peak();
        let ramp_t = v / self.a_max;
        let ramp_d = 0.5 * v * ramp_t;
        2.0 * ramp_t + (self.distance - 2.0 * ramp_d).max(0.0) / v
    }

    /// Distance covered at time `t_s` (clamped to the profile).
    pub(crate) fn position(&self, t_s: f64) -> f64 {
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
pub(crate) enum Segment {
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
pub(crate) struct PathTiming {
    /// Cumulative seconds at each sample, from 0.
    pub(crate) times_s: Vec<f64>,
}

impl PathTiming {
    /// The same speed all along: `duration_s` over `n` intervals.
    pub(crate) fn uniform(n: usize, duration_s: f64) -> PathTiming {
        let n = n.max(1);
        PathTiming {
            times_s: (0..=n).map(|k| duration_s * k as f64 / n as f64).collect(),
        }
    }

    /// From rest to rest over `n` intervals of `ds_m`, each no faster than its cap (m/s),
    /// accelerating and braking at no more than `accel_m_per_s2`.
    pub(crate) fn limited(caps_m_per_s: &[f64], ds_m: f64, accel_m_per_s2: f64) -> PathTiming {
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
    pub(crate) fn duration_s(&self) -> f64 {
        self.times_s.last().copied().unwrap_or(0.0)
    }

    /// The path parameter `s` (0 to 1) at `t_s`.
    pub(crate) fn s_at(&self, t_s: f64) -> f64 {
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
    pub(crate) fn duration_s(&self) -> f64 {
        match self {
            Segment::Joints { profile, .. } => profile.duration_s(),
            Segment::Line { timing, .. } => timing.duration_s(),
        }
    }

    /// The pose at `t_s` into the segment; `previous` (the pose a step before) keeps the
    /// inverse kinematics on the same branch.
    pub(crate) fn pose_at(&self, robot: &Youbot, t_s: f64, previous: &JointAngles) -> JointAngles {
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
    #[cfg(test)]
    pub(crate) fn end_pose(&self, robot: &Youbot) -> JointAngles {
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
pub(crate) fn joint_segment(from: JointAngles, to: JointAngles, limits: &MotionLimits) -> Segment {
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
pub(crate) fn line_segment(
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
