//! The rapier3d world: a fixed table top, dynamic bricks and the youBot, whose base is fixed
//! and whose links are kinematic bodies that follow the arm's joint trajectories.
//!
//! World frame as in the scene format: the table top is z = 0, x right, y forward, z up,
//! metres and seconds throughout. The world owns the simulation state; everything else
//! (renderer, metrics) reads [`World::snapshot`].
//!
//! Parameter choice (see [`PhysicsConfig::default`]): bricks are 32 mm, so rapier's
//! `length_unit` is set to the brick width. That scales its allowed penetration
//! (0.16 mm), prediction distance (0.64 mm) and sleep threshold (1.6 mm/s) to the size
//! of the bodies; with the default of 1 m they would be 30 times too loose and the scene
//! would creep instead of settling. The step and iterations were chosen by the stability
//! tests in `tests/physics.rs` and the `isolate bench physics` figures.
//!
//! A brick is out of the scene, and taken out of the world, as soon as its centre leaves
//! the effective workspace (or falls below the table top): the paper's "removed from the
//! scene". Bricks placed outside the effective workspace are out from the first step.

mod arm;
mod push;
mod trace;

use std::sync::Mutex;

use glam::Vec3;
use rapier3d::prelude::*;

pub use arm::MoveOutcome;
pub(crate) use arm::PlannedMotion;
pub(crate) use push::DEFAULT_PUSH_SPEED_M_PER_S;
pub use push::{
    ArmMotion, Contact, LeftScene, PhysicsError, Push, PushOutcome, MAX_PUSH_COORDINATE_M,
    MIN_PUSH_SPEED_M_PER_S,
};
pub use trace::TraceStep;

use crate::robot::motion::PushSettings;
use crate::robot::{JointAngles, Youbot};
use crate::scene::snapshot::{BrickPose, RobotState, Snapshot};
use crate::scene::{BrickSpec, Rect, Role, Scene};

/// Tunable parameters of the simulation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhysicsConfig {
    /// Fixed time step in seconds.
    pub dt_s: f32,
    /// Solver iterations per step.
    pub solver_iterations: usize,
    /// rapier's `length_unit`: the typical size of a dynamic body, metres.
    pub length_unit_m: f32,
    /// Coulomb friction of bricks, table and robot (ABS on a laminate table).
    pub friction: f32,
    /// Restitution of bricks, table and robot.
    pub restitution: f32,
    /// Most simulated time spent settling before giving up waiting for sleep, seconds.
    pub settle_cap_s: f32,
    /// Natural frequency of rapier's soft contacts between bodies, Hz (rapier: 30); twice
    /// this against the table.
    pub contact_natural_frequency: f32,
    /// Heights, speeds and acceleration limits of the arm's motions.
    pub push: PushSettings,
    /// How the arm moves where it can move nothing ([`FreeMotion`]).
    #[serde(default)]
    pub free_motion: FreeMotion,
    /// How long a brick must stay below rapier's sleep speed (0.05 `length_unit_m` a
    /// second, 1.6 mm/s) before it falls asleep, seconds (rapier's default, 0.5, unless a
    /// planner's proxy world wants its bricks at rest sooner).
    #[serde(default = "default_time_until_sleep_s")]
    pub time_until_sleep_s: f32,
}

fn default_time_until_sleep_s() -> f32 {
    RigidBodyActivation::default_time_until_sleep()
}

/// How a world moves the arm through clear air: a segment of a push's motion (the approach,
/// the lowering, the lift or the return) during which every brick sleeps and each moving
/// part of the arm keeps 2 mm clear of every brick's bounding box (each part's box swept
/// from one step's pose to the next), so that stepping the physics could move nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FreeMotion {
    /// Every step of every segment simulated: the reference the others are tested against.
    Stepped,
    /// The default: a segment through clear air is glided: the arm follows it step by step,
    /// the clock and any trace with it, without stepping the physics; the bricks, the
    /// contacts and the clock end as stepped, only fewer physics steps are taken.
    #[default]
    Glided,
    /// A planner's proxy world: the approach and return are put at their end, always (the
    /// arm travels above the bricks, and only the lowering, the sweep and the lift change
    /// them enough to rank pushes by), and so are a lowering and lift through clear air;
    /// the clock does not count what is put.
    Put,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        Self {
            dt_s: 1.0 / 120.0,
            solver_iterations: 4,
            length_unit_m: 0.032,
            friction: 0.4,
            restitution: 0.0,
            settle_cap_s: 4.0,
            contact_natural_frequency: 240.0,
            push: PushSettings::default(),
            free_motion: FreeMotion::default(),
            time_until_sleep_s: default_time_until_sleep_s(),
        }
    }
}

/// The result of settling.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SettleReport {
    /// Simulated seconds until every brick slept (or the cap).
    pub sim_time_s: f32,
    /// Steps taken.
    pub steps: u64,
    /// Whether every brick fell asleep before the cap.
    pub all_asleep: bool,
    /// The bricks out of the scene after settling: placed outside the effective workspace,
    /// or thrown out of it (or off the table) by the settling.
    pub left: Vec<LeftScene>,
}

impl SettleReport {
    /// What a user should hear about the settling of `scene` (empty when nothing is
    /// suspicious): bricks placed outside the effective workspace, bricks the settling threw
    /// out (overlapping or stacked too high), a scene that did not come to rest.
    pub(crate) fn warnings(&self, scene: &Scene) -> Vec<String> {
        let outside: Vec<usize> = scene.outside_workspace();
        let thrown: Vec<usize> = self
            .left
            .iter()
            .map(|l| l.brick)
            .filter(|b| !outside.contains(b))
            .collect();
        let list = |v: &[usize]| {
            let mut s: Vec<String> = v.iter().take(8).map(|b| b.to_string()).collect();
            if v.len() > 8 {
                s.push(format!("... {} more", v.len() - 8));
            }
            s.join(", ")
        };
        let mut w = Vec::new();
        if !outside.is_empty() {
            w.push(format!(
                "{} of {} bricks start outside the effective workspace and are out of the scene from the start (bricks {})",
                outside.len(),
                scene.bricks.len(),
                list(&outside)
            ));
        }
        if !thrown.is_empty() {
            w.push(format!(
                "settling threw {} of {} bricks out of the effective workspace before the first push (bricks {}): they overlap or are stacked where they cannot rest",
                thrown.len(),
                scene.bricks.len(),
                list(&thrown)
            ));
        }
        if !self.all_asleep {
            w.push(format!(
                "the scene had not come to rest after {:.1} s of settling",
                self.sim_time_s
            ));
        }
        w
    }
}

#[derive(Clone)]
struct BrickBody {
    role: Role,
    colour: [f32; 3],
    body: Option<RigidBodyHandle>,
    /// Its size when not the scene's brick.
    size_m: Option<Vec3>,
}

/// Collects contact starts during a step.
#[derive(Default)]
struct ContactLog {
    started: Mutex<Vec<(ColliderHandle, ColliderHandle)>>,
}

impl EventHandler for ContactLog {
    fn handle_collision_event(
        &self,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        event: CollisionEvent,
        _contact_pair: Option<&ContactPair>,
    ) {
        if let CollisionEvent::Started(a, b, _) = event {
            if let Ok(mut v) = self.started.lock() {
                v.push((a, b));
            }
        }
    }

    fn handle_contact_force_event(
        &self,
        _dt: Real,
        _bodies: &RigidBodySet,
        _colliders: &ColliderSet,
        _contact_pair: &ContactPair,
        _total_force_magnitude: Real,
    ) {
    }

    fn handle_soft_body_tear_event(&self, _soft_bodies: &SoftBodySet, _event: &SoftBodyTearEvent) {}
}

/// Collider `user_data` tag: bricks store `BRICK_TAG + index`.
const BRICK_TAG: u128 = 1 << 64;
/// Collider `user_data` tag: robot parts store `ROBOT_TAG + index in PARTS`.
const ROBOT_TAG: u128 = 1 << 65;

/// What a collider is, from its tag.
enum Tagged {
    Brick(usize),
    Robot(usize),
    Other,
}

fn tagged(user_data: u128) -> Tagged {
    if user_data >= ROBOT_TAG {
        Tagged::Robot((user_data - ROBOT_TAG) as usize)
    } else if user_data >= BRICK_TAG {
        Tagged::Brick((user_data - BRICK_TAG) as usize)
    } else {
        Tagged::Other
    }
}

/// The simulated table top with its bricks and the robot.
pub struct World {
    config: PhysicsConfig,
    rapier: PhysicsWorld,
    workspace: Rect,
    table: Rect,
    brick: BrickSpec,
    bricks: Vec<BrickBody>,
    arm: arm::Arm,
    contacts: ContactLog,
    time_s: f64,
    steps: u64,
    profile: PhysicsProfile,
    trace: Option<trace::Trace>,
    watch: Option<Watch>,
}

/// A brick watched during pushes: once it moves farther than `limit_m` from where it was
/// (or leaves the scene), the world stops stepping the push ([`World::watch_brick`]).
#[derive(Clone, Copy, Debug)]
struct Watch {
    brick: usize,
    from: Vec3,
    limit_m: f32,
    tripped: bool,
}

/// Where a world's wall time went since it was built: the arm's five phases (in
/// [`crate::robot::motion::Phase::ALL`] order) and the settling after a push or a build,
/// with the steps taken in each (a phase moved without stepping, as the lookahead's proxies
/// move the arm through free air, counts its time and no step).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct PhysicsProfile {
    /// Wall seconds by phase.
    pub phase_wall_s: [f64; 5],
    /// Steps by phase.
    pub phase_steps: [u64; 5],
    /// Wall seconds settling (after each push, and the build's).
    pub settle_wall_s: f64,
    /// Steps settling.
    pub settle_steps: u64,
}

impl PhysicsProfile {
    /// Adds another profile's figures to these.
    pub fn add(&mut self, other: &PhysicsProfile) {
        for k in 0..5 {
            self.phase_wall_s[k] += other.phase_wall_s[k];
            self.phase_steps[k] += other.phase_steps[k];
        }
        self.settle_wall_s += other.settle_wall_s;
        self.settle_steps += other.settle_steps;
    }

    /// What was added to `earlier` (this world's profile then) to make these figures.
    pub fn since(&self, earlier: &PhysicsProfile) -> PhysicsProfile {
        PhysicsProfile {
            phase_wall_s: std::array::from_fn(|k| self.phase_wall_s[k] - earlier.phase_wall_s[k]),
            phase_steps: std::array::from_fn(|k| {
                self.phase_steps[k].saturating_sub(earlier.phase_steps[k])
            }),
            settle_wall_s: self.settle_wall_s - earlier.settle_wall_s,
            settle_steps: self.settle_steps.saturating_sub(earlier.settle_steps),
        }
    }

    /// All the wall seconds.
    pub fn wall_s(&self) -> f64 {
        self.phase_wall_s.iter().sum::<f64>() + self.settle_wall_s
    }
}

/// A contact reported by [`World::step`]: a robot part (index in `PARTS`) and a brick.
type PartContact = (usize, usize);

impl World {
    /// Builds the world for a scene with the given parameters; bricks are placed, not yet
    /// settled (see [`World::settle`]); the arm is at home.
    pub fn new(scene: &Scene, config: PhysicsConfig) -> World {
        let mut rapier = PhysicsWorld::new();
        rapier.gravity = Vec3::new(0.0, 0.0, -9.81);
        let ip = &mut rapier.integration_parameters;
        ip.dt = config.dt_s;
        ip.length_unit = config.length_unit_m;
        ip.num_solver_iterations = config.solver_iterations;
        ip.contact_softness.natural_frequency = config.contact_natural_frequency;
        ip.static_contact_softness.natural_frequency = 2.0 * config.contact_natural_frequency;

        let table = scene.table;
        let [cx, cy] = table.centre_m();
        let [w, d] = table.size_m();
        // 5 cm thick so nothing falls through it.
        let table_thickness_m = 0.05;
        rapier.insert(
            RigidBodyBuilder::fixed().translation(Vec3::new(
                cx as f32,
                cy as f32,
                -0.5 * table_thickness_m,
            )),
            ColliderBuilder::cuboid(0.5 * w as f32, 0.5 * d as f32, 0.5 * table_thickness_m)
                .friction(config.friction)
                .restitution(config.restitution),
        );

        let mut bricks = Vec::with_capacity(scene.bricks.len());
        for (i, b) in scene.bricks.iter().enumerate() {
            let size = b.size_or(&scene.brick).map(|s| s as f32);
            // Level n starts just above n bricks (0.5 mm apart) and drops onto what is below.
            let z = (b.level as f32 + 0.5) * size[2] + b.level as f32 * 0.0005;
            let rotation = Vec3::new(0.0, 0.0, (b.yaw_deg as f32).to_radians());
            let body = RigidBodyBuilder::dynamic()
                .translation(Vec3::new(b.x_m as f32, b.y_m as f32, z))
                .rotation(rotation)
                .ccd_enabled(true);
            let collider = ColliderBuilder::cuboid(0.5 * size[0], 0.5 * size[1], 0.5 * size[2])
                .mass(scene.brick.mass_kg as f32)
                .friction(config.friction)
                .restitution(config.restitution)
                .user_data(BRICK_TAG + i as u128);
            let (handle, _) = rapier.insert(body, collider);
            if let Some(body) = rapier.bodies.get_mut(handle) {
                body.activation_mut().time_until_sleep = config.time_until_sleep_s;
            }
            bricks.push(BrickBody {
                role: b.role,
                colour: b.colour_or_default().map(|c| c as f32),
                body: Some(handle),
                size_m: b.size_m.map(|s| Vec3::from(s.map(|v| v as f32))),
            });
        }
        let arm = arm::Arm::insert(&mut rapier, scene.youbot(), &config, ROBOT_TAG);
        World {
            workspace: scene.effective_workspace().unwrap_or(table),
            table,
            config,
            rapier,
            brick: scene.brick,
            bricks,
            arm,
            contacts: ContactLog::default(),
            time_s: 0.0,
            steps: 0,
            profile: PhysicsProfile::default(),
            trace: None,
            watch: None,
        }
    }

    /// A copy of this world that steps on exactly as this one would: every body, collider,
    /// contact and island copied (the solver's warm starts live in the contacts), the
    /// pipelines' scratch made anew. Cheaper than building and settling the same scene again.
    pub fn duplicate(&self) -> World {
        let r = &self.rapier;
        World {
            config: self.config.clone(),
            rapier: PhysicsWorld {
                gravity: r.gravity,
                integration_parameters: r.integration_parameters,
                physics_pipeline: PhysicsPipeline::new(),
                collision_pipeline: CollisionPipeline::new(),
                islands: r.islands.clone(),
                broad_phase: r.broad_phase.clone(),
                narrow_phase: r.narrow_phase.clone(),
                bodies: r.bodies.clone(),
                colliders: r.colliders.clone(),
                impulse_joints: r.impulse_joints.clone(),
                multibody_joints: r.multibody_joints.clone(),
                soft_bodies: r.soft_bodies.clone(),
                ccd_solver: r.ccd_solver.clone(),
            },
            workspace: self.workspace,
            table: self.table,
            brick: self.brick,
            bricks: self.bricks.clone(),
            arm: self.arm.clone(),
            contacts: ContactLog::default(),
            time_s: self.time_s,
            steps: self.steps,
            profile: self.profile,
            trace: None,
            watch: None,
        }
    }

    /// Watches brick `index` from now on: as soon as its centre is more than `limit_m` from
    /// where it is now on the table plane (or out of the scene), the push being stepped stops where it is, without
    /// settling, and [`World::watch_tripped`] says so. A planner that discards any push
    /// moving that brick so far need not simulate the rest. Returns whether the brick is in
    /// the scene.
    pub(crate) fn watch_brick(&mut self, index: usize, limit_m: f32) -> bool {
        self.watch = self.brick_position(index).map(|from| Watch {
            brick: index,
            from,
            limit_m,
            tripped: false,
        });
        self.watch.is_some()
    }

    /// Whether the brick of [`World::watch_brick`] has moved past its limit.
    pub(crate) fn watch_tripped(&self) -> bool {
        self.watch.is_some_and(|w| w.tripped)
    }

    /// Where this world's wall time went since it was built.
    pub fn profile(&self) -> PhysicsProfile {
        self.profile
    }

    /// Builds the world and settles it: the state everything later starts from.
    pub fn settled(scene: &Scene, config: PhysicsConfig) -> (World, SettleReport) {
        let mut world = World::new(scene, config);
        let report = world.settle();
        (world, report)
    }

    /// The parameters in use.
    pub(crate) fn config(&self) -> &PhysicsConfig {
        &self.config
    }

    /// The effective workspace.
    pub fn workspace(&self) -> Rect {
        self.workspace
    }

    /// The table top.
    pub fn table(&self) -> Rect {
        self.table
    }

    /// Changes the rectangle a brick leaves the scene by (the effective workspace by
    /// default): a planner's proxy world counts a brick out only well past the border.
    pub(crate) fn set_workspace(&mut self, workspace: Rect) {
        self.workspace = workspace;
    }

    /// The robot's kinematic model.
    pub fn robot(&self) -> &Youbot {
        &self.arm.robot
    }

    /// The arm's joint angles now.
    pub fn arm_pose(&self) -> JointAngles {
        self.arm.pose
    }

    /// Simulated seconds since the world was built.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Steps taken since the world was built.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Number of bricks the scene started with (indices stay valid after removals).
    pub fn brick_count(&self) -> usize {
        self.bricks.len()
    }

    /// Whether brick `index` is still in the scene.
    pub fn is_in_scene(&self, index: usize) -> bool {
        self.bricks.get(index).is_some_and(|b| b.body.is_some())
    }

    /// The centre of brick `index` on the table plane, if it is still in the scene.
    pub fn brick_position(&self, index: usize) -> Option<Vec3> {
        let h = self.bricks.get(index)?.body?;
        Some(self.rapier.bodies.get(h)?.translation())
    }

    /// Steps until every brick sleeps, or `settle_cap_s` passes. Bricks that leave the
    /// scene on the way are taken out.
    pub fn settle(&mut self) -> SettleReport {
        let start_steps = self.steps;
        let mut left = Vec::new();
        let all_asleep = self.settle_collecting(self.time_s, &mut left);
        let steps = self.steps - start_steps;
        SettleReport {
            sim_time_s: steps as f32 * self.config.dt_s,
            steps,
            all_asleep,
            left,
        }
    }

    /// Steps until every brick sleeps or the cap, adding the bricks that leave to `left`
    /// (times from `since_s`); returns whether all fell asleep. (Never inlined: an
    /// instruction profile names it.)
    #[inline(never)]
    fn settle_collecting(&mut self, since_s: f64, left: &mut Vec<LeftScene>) -> bool {
        let (t0, steps0) = (std::time::Instant::now(), self.steps);
        let cap_steps = (self.config.settle_cap_s / self.config.dt_s).ceil() as u64;
        let mut asleep = false;
        for _ in 0..cap_steps {
            self.step(since_s, left);
            self.trace_step(None);
            if self.watch_tripped() {
                break;
            }
            if self.all_asleep() {
                asleep = true;
                break;
            }
        }
        self.profile.settle_wall_s += t0.elapsed().as_secs_f64();
        self.profile.settle_steps += self.steps - steps0;
        asleep
    }

    /// Steps the world for `duration_s` with the arm still; returns the bricks that left
    /// meanwhile.
    pub fn wait(&mut self, duration_s: f32) -> Vec<LeftScene> {
        let start_s = self.time_s;
        let mut left = Vec::new();
        let n = (duration_s.max(0.0) / self.config.dt_s).round() as u64;
        for _ in 0..n {
            self.step(start_s, &mut left);
            self.trace_step(None);
        }
        left
    }

    fn all_asleep(&self) -> bool {
        self.bricks
            .iter()
            .filter_map(|b| b.body)
            .all(|h| self.rapier.bodies.get(h).is_none_or(|b| b.is_sleeping()))
    }

    /// One physics step: drain contact starts between robot parts and bricks, take out the
    /// bricks that left the effective workspace or fell below the table. (Never inlined:
    /// an instruction profile counts its calls.)
    #[inline(never)]
    fn step(&mut self, push_start_s: f64, left: &mut Vec<LeftScene>) -> Vec<PartContact> {
        self.rapier.step_with_events(&(), &self.contacts);
        self.steps += 1;
        self.time_s += self.config.dt_s as f64;
        let mut touched = Vec::new();
        if let Ok(mut started) = self.contacts.started.lock() {
            for (a, b) in started.drain(..) {
                let tag = |h: ColliderHandle| {
                    self.rapier
                        .colliders
                        .get(h)
                        .map_or(Tagged::Other, |c| tagged(c.user_data))
                };
                match (tag(a), tag(b)) {
                    (Tagged::Robot(part), Tagged::Brick(brick))
                    | (Tagged::Brick(brick), Tagged::Robot(part)) => touched.push((part, brick)),
                    _ => {}
                }
            }
        }
        let below_z_m = -(self.brick.size_m[2] as f32);
        let ws = self.workspace;
        for i in 0..self.bricks.len() {
            let Some(h) = self.bricks[i].body else {
                continue;
            };
            let gone = self.rapier.bodies.get(h).is_none_or(|b| {
                let p = b.translation();
                p.z < below_z_m || !ws.contains(p.x as f64, p.y as f64)
            });
            if gone {
                self.rapier.remove_body_with_colliders(h, true);
                self.bricks[i].body = None;
                left.push(LeftScene {
                    brick: i,
                    role: self.bricks[i].role,
                    at_s: (self.time_s - push_start_s) as f32,
                });
            }
        }
        if let Some(w) = self.watch {
            let moved = self
                .brick_position(w.brick)
                .is_none_or(|p| p.truncate().distance(w.from.truncate()) > w.limit_m);
            if moved {
                self.watch = Some(Watch { tripped: true, ..w });
            }
        }
        touched
    }

    /// Takes brick `index` out of the scene by hand (the paper's "removed manually").
    /// Returns whether it was still there.
    pub fn remove_brick(&mut self, index: usize) -> Result<bool, PhysicsError> {
        let count = self.bricks.len();
        let brick = self
            .bricks
            .get_mut(index)
            .ok_or(PhysicsError::NoSuchBrick { index, count })?;
        match brick.body.take() {
            Some(h) => {
                self.rapier.remove_body_with_colliders(h, true);
                // Whatever rested on it must fall.
                self.rapier.wake_up_all(true);
                Ok(true)
            }
            None => Ok(false),
        }
    }

    /// The poses of the bricks still in the scene, and the robot's.
    pub fn snapshot(&self) -> Snapshot {
        let bricks = self
            .bricks
            .iter()
            .enumerate()
            .filter_map(|(index, b)| {
                let body = self.rapier.bodies.get(b.body?)?;
                Some(BrickPose {
                    index,
                    role: b.role,
                    colour: b.colour,
                    p_in_world: body.translation(),
                    world_from_brick: *body.rotation(),
                    size_m: b.size_m,
                })
            })
            .collect();
        let rect = |r: Rect| {
            [
                [r.x_m[0] as f32, r.x_m[1] as f32],
                [r.y_m[0] as f32, r.y_m[1] as f32],
            ]
        };
        Snapshot {
            workspace: rect(self.workspace),
            table: rect(self.table),
            brick_size_m: self.brick.size_m.map(|s| s as f32),
            bricks,
            robot: Some(RobotState {
                placement: self.arm.robot.placement(),
                joints: self.arm.pose,
            }),
        }
    }
}
