//! A push as a planner asks for it, and what the arm and the physics made of it.

use glam::Vec2;

use crate::robot::motion::Phase;
use crate::robot::Part;
use crate::scene::Role;

/// Default sweep speed of a push, metres per second.
pub(crate) const DEFAULT_PUSH_SPEED_M_PER_S: f32 = 0.05;
/// The slowest push: a fifth of the default (slower ones would take minutes of simulation,
/// and the arm's own motion is timed at its joints' speeds anyway).
pub const MIN_PUSH_SPEED_M_PER_S: f32 = 0.01;
/// How far from the world origin a push's points may be, metres: beyond any table (the
/// scene format puts a table's centre within 5 m of the origin and its sides within 2 m).
pub const MAX_PUSH_COORDINATE_M: f32 = 8.0;
/// A push shorter than this sweeps nothing: the arm reaches towards its start and back.
pub(crate) const MIN_SWEEP_M: f32 = 1e-4;

/// Default height of the gripper's tip above the table while it sweeps, metres.
pub(crate) const DEFAULT_PUSH_HEIGHT_M: f32 = crate::scene::PUSH_HEIGHT_M as f32;

fn default_push_height_m() -> f32 {
    DEFAULT_PUSH_HEIGHT_M
}

/// A straight push on the table plane, in the world frame.
///
/// The arm lowers the closed gripper onto `start`, sweeps it to `end` at `speed_m_per_s`
/// with its tip `height_m` above the table and the fingers' width across the line, and
/// lifts it there. A line that leaves the arm's reach is cut to its reachable part.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Push {
    /// Where the gripper is lowered, world frame, metres.
    pub start_in_world: Vec2,
    /// Where the sweep ends, world frame, metres.
    pub end_in_world: Vec2,
    /// Sweep speed, metres per second.
    pub speed_m_per_s: f32,
    /// Height of the gripper's tip above the table while it sweeps, metres: 2 mm sweeps
    /// everything; one brick height plus 3 mm pushes only what stands on a brick.
    #[serde(default = "default_push_height_m")]
    pub height_m: f32,
}

impl Push {
    /// A push at the default speed and height.
    pub fn new(start_in_world: Vec2, end_in_world: Vec2) -> Self {
        Self {
            start_in_world,
            end_in_world,
            speed_m_per_s: DEFAULT_PUSH_SPEED_M_PER_S,
            height_m: DEFAULT_PUSH_HEIGHT_M,
        }
    }

    /// The same push at another sweep speed.
    pub fn with_speed(self, speed_m_per_s: f32) -> Self {
        Self {
            speed_m_per_s,
            ..self
        }
    }

    /// The same push with the gripper's tip at `height_m` above the table.
    pub fn at_height(self, height_m: f32) -> Self {
        Self { height_m, ..self }
    }

    /// Length of the sweep in metres.
    pub fn length_m(&self) -> f32 {
        self.start_in_world.distance(self.end_in_world)
    }

    /// Unit direction from start to end.
    pub(crate) fn direction(&self) -> Vec2 {
        (self.end_in_world - self.start_in_world).normalize_or_zero()
    }

    pub(crate) fn check(&self) -> Result<(), PhysicsError> {
        let finite = self.start_in_world.is_finite() && self.end_in_world.is_finite();
        if !finite {
            return Err(PhysicsError::InvalidPush(format!(
                "start {} and end {} must be finite",
                self.start_in_world, self.end_in_world
            )));
        }
        let far = |p: Vec2| p.abs().max_element() > MAX_PUSH_COORDINATE_M;
        if far(self.start_in_world) || far(self.end_in_world) {
            return Err(PhysicsError::InvalidPush(format!(
                "start {} and end {} must lie within {MAX_PUSH_COORDINATE_M} m of the world origin (beyond any table)",
                self.start_in_world, self.end_in_world
            )));
        }
        if !(self.speed_m_per_s.is_finite() && self.speed_m_per_s >= MIN_PUSH_SPEED_M_PER_S) {
            return Err(PhysicsError::InvalidPush(format!(
                "speed {} m/s must be at least {MIN_PUSH_SPEED_M_PER_S} m/s",
                self.speed_m_per_s
            )));
        }
        if !(self.height_m.is_finite() && (0.0..=0.2).contains(&self.height_m)) {
            return Err(PhysicsError::InvalidPush(format!(
                "sweep height {} m must be in 0-0.2 m",
                self.height_m
            )));
        }
        Ok(())
    }

    /// Whether the push is too short to sweep anything ([`MIN_SWEEP_M`]): start and end
    /// coincide.
    pub(crate) fn is_degenerate(&self) -> bool {
        self.length_m() < MIN_SWEEP_M
    }
}

/// Errors of the physics stage.
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    /// A push that cannot be executed (not finite, too far, too slow).
    #[error("invalid push: {0}")]
    InvalidPush(String),
    /// A brick index that is not in the scene.
    #[error("brick {index} does not exist (the scene has {count} bricks)")]
    NoSuchBrick {
        /// The index asked for.
        index: usize,
        /// How many bricks there are.
        count: usize,
    },
}

/// The first contact of one robot part with one brick during a motion.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Contact {
    /// Scene index of the brick.
    pub brick: usize,
    /// Its role.
    pub role: Role,
    /// The part that touched it.
    pub part: Part,
    /// The phase of the push it happened in.
    pub phase: Phase,
    /// Simulated seconds since the start of the push.
    pub(crate) at_s: f32,
}

/// The swept line and the timing of a push the arm carried out.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ArmMotion {
    /// The line actually swept (the planned one, or its reachable part), world frame, m.
    pub swept_from_m: [f32; 2],
    /// Its end.
    pub swept_to_m: [f32; 2],
    /// Whether the planned line was cut to its reachable part.
    pub cut_by_reach: bool,
    /// Robot seconds of the joint trajectories: approach, lower, sweep, lift, return.
    pub duration_s: f64,
    /// The same per phase, in [`Phase::ALL`] order.
    pub phase_s: [f64; 5],
}

/// What one push did, from rapier's contact events and the bricks' positions.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct PushOutcome {
    /// Bricks any part of the robot touched, by scene index, ascending.
    pub touched: Vec<usize>,
    /// Each part's first contact with each brick, in the order they happened.
    pub contacts: Vec<Contact>,
    /// Bricks that left the scene (out of the effective workspace, or off the table), in
    /// the order they left.
    pub left: Vec<LeftScene>,
    /// Simulated seconds the push took, settling included.
    pub sim_time_s: f32,
    /// Physics steps taken.
    pub steps: u64,
    /// The arm's motion: the push, or for a refused push the attempt towards it (approach
    /// and return, nothing swept); `None` when the arm did not move at all.
    pub motion: Option<ArmMotion>,
    /// Why the arm did not carry the push out (no part of the line within its reach); the
    /// motion is then the attempt.
    pub refused: Option<String>,
}

impl PushOutcome {
    /// Whether the gripper (palm or fingers) touched a brick of `role`.
    pub fn gripper_touched(&self, role: Role) -> bool {
        self.contacts
            .iter()
            .any(|c| c.role == role && c.part.is_gripper())
    }

    /// The parts that touched anything, each once, in [`crate::robot::PARTS`] order.
    pub(crate) fn touched_by(&self) -> Vec<Part> {
        let mut parts: Vec<Part> = self.contacts.iter().map(|c| c.part).collect();
        parts.sort_unstable();
        parts.dedup();
        parts
    }
}

/// A brick that left the scene.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LeftScene {
    /// Scene index of the brick.
    pub brick: usize,
    /// Its role.
    pub role: Role,
    /// Simulated time since the start of the push when its centre was found outside the
    /// effective workspace (or below the table top).
    pub(crate) at_s: f32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::physics::{FreeMotion, PhysicsConfig, World};
    use crate::scene::generate::{paper_config, PAPER_SEED};

    #[test]
    fn invalid_pushes_are_rejected() {
        let p = |s: Vec2, e: Vec2, v: f32| Push::new(s, e).with_speed(v);
        assert!(p(Vec2::ZERO, Vec2::X, 0.0).check().is_err());
        assert!(p(Vec2::ZERO, Vec2::X, f32::NAN).check().is_err());
        assert!(p(Vec2::ZERO, Vec2::X, 0.009).check().is_err());
        assert!(p(Vec2::ZERO, Vec2::ZERO, 0.05).check().is_ok());
        assert!(p(Vec2::ZERO, Vec2::ZERO, 0.05).is_degenerate());
        assert!(p(Vec2::ZERO, Vec2::splat(1e7), 0.05).check().is_err());
        assert!(p(Vec2::new(f32::INFINITY, 0.0), Vec2::X, 0.05)
            .check()
            .is_err());
        assert!(p(Vec2::ZERO, Vec2::X, 0.05).check().is_ok());
        assert!(p(Vec2::ZERO, Vec2::X, 0.05)
            .at_height(-0.01)
            .check()
            .is_err());
        assert!(p(Vec2::ZERO, Vec2::X, 0.05)
            .at_height(f32::NAN)
            .check()
            .is_err());
    }

    /// A motion planned once, its steps' arm poses prepared once, and carried out in several
    /// worlds (as the lookahead's proxy does) steps each exactly as `execute` would, bit for
    /// bit, in a world of the default settings and in one that puts the arm through free air.
    #[test]
    fn a_motion_planned_and_prepared_once_steps_as_execute_does() {
        for free_motion in [FreeMotion::Stepped, FreeMotion::Glided, FreeMotion::Put] {
            let config = PhysicsConfig {
                free_motion,
                ..PhysicsConfig::default()
            };
            let (original, _) = World::settled(&paper_config(4, PAPER_SEED).unwrap(), config);
            let push = Push::new(Vec2::new(-0.15, 0.0), Vec2::new(0.1, 0.0));
            let mut planned = original.plan_motion(&push).unwrap();
            original.prepare_steps(&mut planned);
            let mut fresh = original.duplicate();
            let expected = fresh.execute(&push).unwrap();
            for _ in 0..2 {
                let mut w = original.duplicate();
                let got = w.execute_planned(&planned).unwrap();
                assert_eq!(
                    format!("{got:?}"),
                    format!("{expected:?}"),
                    "{free_motion:?}"
                );
                assert_eq!(w.snapshot(), fresh.snapshot(), "{free_motion:?}");
            }
        }
    }
}
