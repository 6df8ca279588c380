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

mod push;
mod timing;

pub use push::PushSettings;
pub(crate) use push::{PushMotion, PushRefusal};
pub(crate) use timing::{joint_segment, line_segment, PathTiming, Segment};
pub use timing::{MotionLimits, Phase};

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use super::timing::Trapezoid;
    use super::*;
    use crate::robot::{Placement, Youbot};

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
