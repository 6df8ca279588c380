//! A push as five segments: the plan, its refusals, and the lowering near the edge of
//! the reach.

use glam::{DVec2, DVec3};

use crate::robot::ik::IkError;
use crate::robot::{JointAngles, Youbot};

use super::timing::{joint_segment, line_segment, MotionLimits, Phase, Segment};

/// Heights and speeds of a push's motion.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PushSettings {
    /// Height of the gripper's tip above the table while travelling to and from a push,
    /// metres: above a stack of three 19 mm bricks with 23 mm to spare.
    pub(crate) travel_height_m: f64,
    /// Lowering and lifting speed, m/s.
    pub(crate) vertical_speed_m_per_s: f64,
    /// Sweeps shorter than this after cutting to the reach are refused, metres.
    pub(crate) min_sweep_m: f64,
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
pub(crate) struct PushMotion {
    /// The segments in order, with their phase.
    pub(crate) segments: Vec<(Phase, Segment)>,
    /// The swept line's start and end on the table plane, world frame, metres.
    pub(crate) swept_m: [DVec2; 2],
    /// Whether the line asked for was cut to its reachable part.
    pub cut_by_reach: bool,
}

impl PushMotion {
    /// Robot seconds of the whole motion.
    pub(crate) fn duration_s(&self) -> f64 {
        self.segments.iter().map(|(_, s)| s.duration_s()).sum()
    }

    /// Robot seconds of one phase.
    pub(crate) fn phase_s(&self, phase: Phase) -> f64 {
        self.segments
            .iter()
            .filter(|(p, _)| *p == phase)
            .map(|(_, s)| s.duration_s())
            .sum()
    }
}

/// Why a push was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub(crate) enum PushRefusal {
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
    pub(crate) fn plan_push(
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
    pub(crate) fn plan_reach_toward(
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
