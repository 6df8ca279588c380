//! The robot in the rapier world: the base and the arm's mount as fixed bodies, arm links
//! 1-5 as kinematic bodies moved to the forward kinematics of the joint trajectory every
//! step, each part a collider (boxes and cylinders from [`crate::robot::Part::shape`]) whose
//! contacts with bricks are recorded with the part's name.

use glam::{DAffine3, DQuat, DVec3, Quat, Vec3};
use rapier3d::prelude::*;

use super::{Contact, FreeMotion, PhysicsConfig, PhysicsError, Push, PushOutcome, World};
use crate::physics::ArmMotion;
use crate::robot::motion::{
    joint_segment, line_segment, PathTiming, Phase, PushMotion, PushRefusal, Segment,
};
use crate::robot::{JointAngles, Shape, Youbot, PARTS};

/// Frames with bodies: the base, arm link 0 (both fixed) and arm links 1-5 (kinematic);
/// the palm and the fingers are colliders on link 5's body.
const BODY_FRAMES: usize = 7;

#[derive(Clone)]
pub(super) struct Arm {
    pub robot: Youbot,
    pub pose: JointAngles,
    bodies: [RigidBodyHandle; BODY_FRAMES],
}

fn pose_of(frame: &DAffine3) -> Pose {
    let rotation = DQuat::from_mat3(&frame.matrix3).normalize();
    let t = frame.translation;
    Pose::from_parts(
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        Quat::from_xyzw(
            rotation.x as f32,
            rotation.y as f32,
            rotation.z as f32,
            rotation.w as f32,
        )
        .normalize(),
    )
}

impl Arm {
    /// Inserts the robot at home into `rapier`; part `i`'s collider carries `tag + i`.
    pub(crate) fn insert(
        rapier: &mut PhysicsWorld,
        robot: Youbot,
        config: &PhysicsConfig,
        tag: u128,
    ) -> Arm {
        let pose = robot.home_pose();
        let frames = robot.link_frames(&pose);
        let bodies: [RigidBodyHandle; BODY_FRAMES] = std::array::from_fn(|f| {
            let builder = if f < 2 {
                RigidBodyBuilder::fixed()
            } else {
                RigidBodyBuilder::kinematic_position_based()
            };
            rapier.insert_body(builder.pose(pose_of(&frames[f])))
        });
        for (i, part) in PARTS.iter().enumerate() {
            let (shape, offset, rotation) = part.shape();
            let (builder, shape_rotation) = match shape {
                Shape::Box { half_m } => (
                    ColliderBuilder::cuboid(half_m[0] as f32, half_m[1] as f32, half_m[2] as f32),
                    rotation,
                ),
                // rapier's cylinders stand along their y axis; ours along z.
                Shape::Cylinder {
                    radius_m,
                    half_length_m,
                } => (
                    ColliderBuilder::cylinder(half_length_m as f32, radius_m as f32),
                    rotation * DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2),
                ),
            };
            let local = pose_of(&DAffine3::from_rotation_translation(shape_rotation, offset));
            rapier.insert_collider(
                builder
                    .position(local)
                    .friction(config.friction)
                    .restitution(config.restitution)
                    .user_data(tag + i as u128)
                    .active_events(ActiveEvents::COLLISION_EVENTS),
                Some(bodies[part.frame()]),
            );
        }
        Arm {
            robot,
            pose,
            bodies,
        }
    }

    /// Sets the kinematic targets of links 1-5 for the next step (`teleport`: also moves
    /// them there now, with no velocity).
    fn drive(&mut self, rapier: &mut PhysicsWorld, q: &JointAngles, teleport: bool) {
        let step = self.step_to(q);
        self.drive_to(rapier, &step, teleport);
    }

    /// The joint pose `q` with the poses of links 1-5's bodies there.
    fn step_to(&self, q: &JointAngles) -> ArmStep {
        let frames = self.robot.link_frames(q);
        ArmStep {
            q: *q,
            bodies: std::array::from_fn(|k| pose_of(&frames[k + 2])),
        }
    }

    /// As [`Arm::drive`], to a pose [`Arm::step_to`] computed (perhaps for another world).
    fn drive_to(&mut self, rapier: &mut PhysicsWorld, step: &ArmStep, teleport: bool) {
        for (pose, handle) in step.bodies.iter().zip(&self.bodies[2..]) {
            if let Some(body) = rapier.bodies.get_mut(*handle) {
                if teleport {
                    body.set_position(*pose, true);
                }
                body.set_next_kinematic_position(*pose);
            }
        }
        self.pose = step.q;
    }
}

/// One step of the arm's motion: its joints and links 1-5's body poses.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct ArmStep {
    q: JointAngles,
    bodies: [Pose; BODY_FRAMES - 2],
}

/// Every step of a planned motion in a world of one step length and free-motion setting:
/// the arm's poses, computed once for the many worlds a planner carries the motion out in.
#[derive(Debug, PartialEq)]
struct PreparedSteps {
    dt_s: f32,
    free_motion: FreeMotion,
    /// Per segment, the poses of its steps (one for a move put rather than stepped).
    segments: Vec<Vec<ArmStep>>,
}

/// A push's arm motion planned from one arm pose ([`World::plan_motion`]).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PlannedMotion {
    from: JointAngles,
    motion: Option<PushMotion>,
    refused: Option<String>,
    steps: Option<std::sync::Arc<PreparedSteps>>,
}

impl PlannedMotion {
    /// Robot seconds of the motion (0 when the arm cannot move at all).
    pub(crate) fn duration_s(&self) -> f64 {
        self.motion.as_ref().map_or(0.0, |m| m.duration_s())
    }

    /// Why the push was refused (the motion is then the attempt towards it).
    pub(crate) fn refused(&self) -> Option<&str> {
        self.refused.as_deref()
    }
}

/// What a joint-space move of the arm did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MoveOutcome {
    /// Each part's first contact with each brick.
    pub contacts: Vec<Contact>,
    /// Bricks that left the scene meanwhile.
    pub left: Vec<super::LeftScene>,
    /// Robot seconds of the move (its trajectory's duration).
    pub duration_s: f64,
    /// Physics steps taken.
    pub steps: u64,
}

/// The clearance from every brick's bounding box under which the arm's motion is stepped,
/// not glided or put ([`FreeMotion`]), metres.
const CLEAR_AIR_M: f32 = 0.002;

/// A segment to step through: the segment, the push's start time (simulated seconds) and,
/// when prepared, the arm's pose at each of its steps.
type SegmentRun<'s> = (&'s Segment, f64, Option<&'s [ArmStep]>);
type Lefts = Vec<super::LeftScene>;

impl World {
    /// Steps the world through one segment of a motion, the arm following it.
    fn run_segment(
        &mut self,
        segment: &Segment,
        phase: Phase,
        since_s: f64,
        prepared: Option<&[ArmStep]>,
        contacts: &mut Vec<Contact>,
        left: &mut Vec<super::LeftScene>,
    ) {
        let duration = segment.duration_s();
        if duration <= 0.0 {
            return;
        }
        let (t0, steps0) = (std::time::Instant::now(), self.steps);
        let run = (segment, since_s, prepared);
        match phase {
            Phase::Approach => self.stepped_approach(run, contacts, left),
            Phase::Lower => self.stepped_lower(run, contacts, left),
            Phase::Sweep => self.stepped_sweep(run, contacts, left),
            Phase::Lift => self.stepped_lift(run, contacts, left),
            Phase::Return => self.stepped_return(run, contacts, left),
        }
        let k = Phase::ALL.iter().position(|p| *p == phase).unwrap_or(0);
        self.profile.phase_wall_s[k] += t0.elapsed().as_secs_f64();
        self.profile.phase_steps[k] += self.steps - steps0;
    }

    // One function a phase, never inlined, so that an instruction profile
    // (scripts/instructions.py) tells the phases apart by name.
    #[inline(never)]
    fn stepped_approach(&mut self, run: SegmentRun, c: &mut Vec<Contact>, l: &mut Lefts) {
        self.run_segment_steps(run, Phase::Approach, c, l);
    }

    #[inline(never)]
    fn stepped_lower(&mut self, run: SegmentRun, c: &mut Vec<Contact>, l: &mut Lefts) {
        self.run_segment_steps(run, Phase::Lower, c, l);
    }

    #[inline(never)]
    fn stepped_sweep(&mut self, run: SegmentRun, c: &mut Vec<Contact>, l: &mut Lefts) {
        self.run_segment_steps(run, Phase::Sweep, c, l);
    }

    #[inline(never)]
    fn stepped_lift(&mut self, run: SegmentRun, c: &mut Vec<Contact>, l: &mut Lefts) {
        self.run_segment_steps(run, Phase::Lift, c, l);
    }

    #[inline(never)]
    fn stepped_return(&mut self, run: SegmentRun, c: &mut Vec<Contact>, l: &mut Lefts) {
        self.run_segment_steps(run, Phase::Return, c, l);
    }

    fn run_segment_steps(
        &mut self,
        run: SegmentRun,
        phase: Phase,
        contacts: &mut Vec<Contact>,
        left: &mut Vec<super::LeftScene>,
    ) {
        let (segment, since_s, prepared) = run;
        let computed;
        let steps = match prepared {
            Some(steps) => steps,
            None => {
                computed = self.segment_steps(phase, segment, &self.arm.pose);
                &computed
            }
        };
        if self.puts(phase) {
            if let Some(step) = steps.first() {
                self.arm.drive_to(&mut self.rapier, step, true);
            }
            self.trace_step(Some(phase));
            return;
        }
        // Clear air moves nothing: a proxy puts a lowering or lift there, as its approach;
        // the real world glides any free-air segment. (Not the sweep's clear start: put
        // there, the proxy's predictions changed enough to miss the lookahead's floor on
        // the test seeds; see docs/benchmarks.md.)
        let through_air = match self.config.free_motion {
            FreeMotion::Stepped => false,
            FreeMotion::Put => matches!(phase, Phase::Lower | Phase::Lift),
            FreeMotion::Glided => phase != Phase::Sweep,
        };
        let mut steps = steps;
        if through_air {
            let clear = self.clear_steps(steps, CLEAR_AIR_M);
            if self.config.free_motion == FreeMotion::Glided {
                // As far as the arm keeps clear (a lowering, say, until the fingers near a
                // brick), then stepped.
                self.glide(&steps[..clear], phase);
                steps = &steps[clear..];
            } else if clear == steps.len() {
                if let Some(step) = steps.last() {
                    self.arm.drive_to(&mut self.rapier, step, true);
                }
                self.trace_step(Some(phase));
                return;
            }
        }
        for step in steps {
            self.arm.drive_to(&mut self.rapier, step, false);
            let touched = self.step(since_s, left);
            self.trace_step(Some(phase));
            if self.watch_tripped() {
                return;
            }
            for (part, brick) in touched {
                let part = PARTS[part];
                if !contacts.iter().any(|c| c.part == part && c.brick == brick) {
                    contacts.push(Contact {
                        brick,
                        role: self.bricks[brick].role,
                        part,
                        phase,
                        at_s: (self.time_s - since_s) as f32,
                    });
                }
            }
        }
    }

    fn finish(&self, mut outcome: PushOutcome, start_s: f64, start_steps: u64) -> PushOutcome {
        outcome.touched = outcome.contacts.iter().map(|c| c.brick).collect();
        outcome.touched.sort_unstable();
        outcome.touched.dedup();
        outcome.steps = self.steps - start_steps;
        outcome.sim_time_s = (self.time_s - start_s) as f32;
        outcome
    }

    /// Executes a push with the arm: from home it moves (joint space) to above the start,
    /// lowers the gripper, sweeps the line (cut to its reachable part), lifts the gripper,
    /// returns home, and the scene settles. A push with no usable part within the reach is
    /// refused (the outcome says why; so is one whose start and end coincide), and the arm instead moves to above the point of its
    /// reach nearest the line and back (`Youbot::plan_reach_toward`): an
    /// attempt that sweeps nothing, with its motion and time; only when even that cannot
    /// be planned does the arm stay home.
    pub fn execute(&mut self, push: &Push) -> Result<PushOutcome, PhysicsError> {
        let planned = self.plan_motion(push)?;
        self.execute_planned(&planned)
    }

    /// The arm's motion for `push` from its pose now, without moving anything: what
    /// [`World::execute`] would carry out (the push, or a refused push's attempt). It
    /// depends only on the arm's pose and the push, so a planner simulating one push in many
    /// worlds plans it once and hands the plan to [`World::execute_planned`] in each.
    pub(crate) fn plan_motion(&self, push: &Push) -> Result<PlannedMotion, PhysicsError> {
        self.plan_motion_given(push, None)
    }

    /// [`World::plan_motion`] given, in `known`, what
    /// [`crate::robot::Youbot::plan_push`] returns for `push` from this world's arm pose
    /// with its push settings ([`PhysicsConfig::push`]), by a caller that planned it
    /// already: the same plan without planning the arm's path again (`None`: planned here).
    pub(crate) fn plan_motion_given(
        &self,
        push: &Push,
        known: Option<Result<PushMotion, PushRefusal>>,
    ) -> Result<PlannedMotion, PhysicsError> {
        push.check()?;
        let plan = if push.is_degenerate() {
            Err(format!(
                "start and end coincide at {}: nothing to sweep",
                push.start_in_world
            ))
        } else {
            known
                .unwrap_or_else(|| {
                    self.arm.robot.plan_push(
                        self.arm.pose,
                        push.start_in_world.as_dvec2(),
                        push.end_in_world.as_dvec2(),
                        push.height_m as f64,
                        push.speed_m_per_s as f64,
                        &self.config.push,
                    )
                })
                .map_err(|refusal| refusal.to_string())
        };
        // Refused, the arm still goes as far towards the push as it reaches and back (the
        // paper's lost object is an attempt that fails to touch, not no motion at all):
        // towards the point of the line nearest joint 1.
        let (motion, refused) = match plan {
            Ok(motion) => (Some(motion), None),
            Err(mut refusal) => {
                let j1 = glam::DVec2::from(self.arm.robot.joint1_axis_in_world());
                let (a, b) = (push.start_in_world.as_dvec2(), push.end_in_world.as_dvec2());
                let ab = b - a;
                let t = ((j1 - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
                match self
                    .arm
                    .robot
                    .plan_reach_toward(self.arm.pose, a + ab * t, &self.config.push)
                {
                    Ok(motion) => (Some(motion), Some(refusal)),
                    Err(e) => {
                        refusal.push_str(&format!(
                            "; and the arm cannot reach towards it either: {}",
                            crate::error::Chain(&e)
                        ));
                        (None, Some(refusal))
                    }
                }
            }
        };
        Ok(PlannedMotion {
            from: self.arm.pose,
            motion,
            refused,
            steps: None,
        })
    }

    /// Computes every step's arm pose of `planned` as this world would step it (its step
    /// length, its free motion), once: [`World::execute_planned`] then takes them from the
    /// plan in any world of the same settings, which steps exactly as it would have.
    pub(crate) fn prepare_steps(&self, planned: &mut PlannedMotion) {
        let Some(motion) = &planned.motion else {
            return;
        };
        let mut q = planned.from;
        let mut segments = Vec::with_capacity(motion.segments.len());
        for (phase, segment) in &motion.segments {
            let steps = if segment.duration_s() > 0.0 {
                self.segment_steps(*phase, segment, &q)
            } else {
                Vec::new()
            };
            if let Some(last) = steps.last() {
                q = last.q;
            }
            segments.push(steps);
        }
        planned.steps = Some(std::sync::Arc::new(PreparedSteps {
            dt_s: self.config.dt_s,
            free_motion: self.config.free_motion,
            segments,
        }));
    }

    /// Carries the arm through `steps` of clear air without stepping the physics: the clock
    /// and any trace follow the arm step by step, as stepping would have; the arm's bodies
    /// are put at the last step's pose (nothing they passed could have moved).
    fn glide(&mut self, steps: &[ArmStep], phase: Phase) {
        for step in steps {
            self.arm.pose = step.q;
            self.time_s += self.config.dt_s as f64;
            self.trace_step(Some(phase));
        }
        if let Some(step) = steps.last() {
            self.arm.drive_to(&mut self.rapier, step, true);
        }
    }

    /// How many of `steps`, from the first, move nothing: none unless every brick sleeps;
    /// else those through which the arm's moving parts keep `margin_m` clear of every
    /// brick's bounding box from their poses now (each part's box swept from one step's
    /// pose to the next).
    fn clear_steps(&self, steps: &[ArmStep], margin_m: f32) -> usize {
        use rapier3d::parry::bounding_volume::BoundingVolume;
        let mut bricks = Vec::with_capacity(self.bricks.len());
        for handle in self.bricks.iter().filter_map(|b| b.body) {
            let Some(body) = self.rapier.bodies.get(handle) else {
                continue;
            };
            if !body.is_sleeping() {
                return 0;
            }
            for c in body.colliders() {
                if let Some(collider) = self.rapier.colliders.get(*c) {
                    bricks.push(collider.compute_aabb().loosened(margin_m));
                }
            }
        }
        let mut clear = steps.len();
        for (k, handle) in self.arm.bodies[2..].iter().enumerate() {
            let Some(body) = self.rapier.bodies.get(*handle) else {
                continue;
            };
            for c in body.colliders() {
                let Some(collider) = self.rapier.colliders.get(*c) else {
                    continue;
                };
                let in_body = collider.position_wrt_parent().copied().unwrap_or_default();
                // From the body's pose (a collider's own follows it only at the next step).
                let mut last = collider.shape().compute_aabb(&(*body.position() * in_body));
                for (i, step) in steps[..clear].iter().enumerate() {
                    let now = collider.shape().compute_aabb(&(step.bodies[k] * in_body));
                    if bricks.iter().any(|b| b.intersects(&last.merged(&now))) {
                        clear = i;
                        break;
                    }
                    last = now;
                }
            }
        }
        clear
    }

    /// Whether this world puts the arm at the end of a `phase` segment instead of
    /// stepping it there (a proxy's free-air approach and return).
    fn puts(&self, phase: Phase) -> bool {
        self.config.free_motion == FreeMotion::Put
            && matches!(phase, Phase::Approach | Phase::Return)
    }

    /// The arm's pose at each step of `segment` (of positive duration) from joint pose
    /// `from`: one, at its end, where the world [`World::puts`] the arm.
    fn segment_steps(&self, phase: Phase, segment: &Segment, from: &JointAngles) -> Vec<ArmStep> {
        let (robot, duration) = (&self.arm.robot, segment.duration_s());
        let mut q = *from;
        if self.puts(phase) {
            q = segment.pose_at(robot, duration, &q);
            return vec![self.arm.step_to(&q)];
        }
        let n = ((duration / self.config.dt_s as f64).ceil() as u64).max(1);
        (1..=n)
            .map(|k| {
                q = segment.pose_at(robot, duration * k as f64 / n as f64, &q);
                self.arm.step_to(&q)
            })
            .collect()
    }

    /// Carries out a motion [`World::plan_motion`] planned (in this world or another whose
    /// arm stood where this one stands), then lets the scene settle: what
    /// [`World::execute`] does after planning.
    pub(crate) fn execute_planned(
        &mut self,
        planned: &PlannedMotion,
    ) -> Result<PushOutcome, PhysicsError> {
        if planned.from != self.arm.pose {
            return Err(PhysicsError::InvalidPush(
                "the motion was planned from another arm pose than this world's".into(),
            ));
        }
        let start_s = self.time_s;
        let start_steps = self.steps;
        let mut outcome = PushOutcome {
            refused: planned.refused.clone(),
            ..PushOutcome::default()
        };
        if let Some(motion) = &planned.motion {
            let (mut contacts, mut left) = (Vec::new(), Vec::new());
            let prepared = planned
                .steps
                .as_deref()
                .filter(|p| p.dt_s == self.config.dt_s && p.free_motion == self.config.free_motion);
            for (i, (phase, segment)) in motion.segments.iter().enumerate() {
                if self.watch_tripped() {
                    break;
                }
                let steps = prepared.and_then(|p| p.segments.get(i)).map(Vec::as_slice);
                self.run_segment(segment, *phase, start_s, steps, &mut contacts, &mut left);
            }
            outcome.contacts = contacts;
            outcome.left = left;
            let [a, b] = motion.swept_m;
            outcome.motion = Some(ArmMotion {
                swept_from_m: [a.x as f32, a.y as f32],
                swept_to_m: [b.x as f32, b.y as f32],
                cut_by_reach: motion.cut_by_reach,
                duration_s: motion.duration_s(),
                phase_s: Phase::ALL.map(|p| motion.phase_s(p)),
            });
        }
        // Settle, still collecting bricks that leave (not after a watched brick moved: the
        // push is abandoned there).
        if !self.watch_tripped() {
            self.settle_collecting(start_s, &mut outcome.left);
        }
        Ok(self.finish(outcome, start_s, start_steps))
    }

    /// Only the horizontal sweep of a push, for benchmarks: the arm is put (not moved) into
    /// the push pose at the start, then carries the gripper along the line at constant
    /// speed, as a position-controlled pusher would; no lowering, lifting or settling. The
    /// whole line must lie within the reach.
    pub fn sweep(&mut self, push: &Push) -> Result<PushOutcome, PhysicsError> {
        push.check()?;
        if push.is_degenerate() {
            return Err(PhysicsError::InvalidPush(format!(
                "start and end coincide at {}: nothing to sweep",
                push.start_in_world
            )));
        }
        let start_s = self.time_s;
        let start_steps = self.steps;
        let d = push.direction();
        let yaw = (d.y as f64).atan2(d.x as f64);
        let at = |p: glam::Vec2| DVec3::new(p.x as f64, p.y as f64, push.height_m as f64);
        let from = at(push.start_in_world);
        let out_of_reach = |e: crate::robot::ik::IkError| {
            PhysicsError::InvalidPush(format!(
                "sweep out of the arm's reach: {}",
                crate::error::Chain(&e)
            ))
        };
        let q0 = self
            .arm
            .robot
            .ik_push(from, yaw, Some(&self.arm.pose))
            .map_err(out_of_reach)?;
        let (segment, _) = line_segment(
            &self.arm.robot,
            from,
            at(push.end_in_world),
            yaw,
            push.speed_m_per_s as f64,
            q0,
            &self.config.push.limits,
        )
        .map_err(out_of_reach)?;
        // Constant speed from the first step: no acceleration ramps, no slowing.
        let segment = match segment {
            Segment::Line {
                from,
                to,
                yaw_rad,
                start_pose,
                timing,
            } => Segment::Line {
                from,
                to,
                yaw_rad,
                start_pose,
                timing: PathTiming::uniform(
                    timing.times_s.len() - 1,
                    push.length_m() as f64 / push.speed_m_per_s as f64,
                ),
            },
            other => other,
        };
        self.arm.drive(&mut self.rapier, &q0, true);
        let mut outcome = PushOutcome::default();
        let (mut contacts, mut left) = (Vec::new(), Vec::new());
        self.run_segment(
            &segment,
            Phase::Sweep,
            start_s,
            None,
            &mut contacts,
            &mut left,
        );
        outcome.contacts = contacts;
        outcome.left = left;
        Ok(self.finish(outcome, start_s, start_steps))
    }

    /// Moves the arm in joint space from its pose to `to` (every joint in proportion, the
    /// slowest setting the pace), stepping the world: whatever a link passes through is
    /// pushed and recorded.
    pub fn move_joints(&mut self, to: JointAngles) -> MoveOutcome {
        let start_s = self.time_s;
        let start_steps = self.steps;
        let segment = joint_segment(self.arm.pose, to, &self.config.push.limits);
        let (mut contacts, mut left) = (Vec::new(), Vec::new());
        self.run_segment(
            &segment,
            Phase::Approach,
            start_s,
            None,
            &mut contacts,
            &mut left,
        );
        MoveOutcome {
            contacts,
            left,
            duration_s: segment.duration_s(),
            steps: self.steps - start_steps,
        }
    }
}
