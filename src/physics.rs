//! The rapier3d world: a fixed table top, dynamic bricks and a kinematic pusher.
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

use std::sync::Mutex;

use glam::{Quat, Vec2, Vec3};
use rapier3d::prelude::*;

use crate::scene::{BrickSpec, Role, Scene, Workspace};

/// Tunable parameters of the simulation.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PhysicsConfig {
    /// Fixed time step in seconds.
    pub dt_s: f32,
    /// Solver iterations per step.
    pub solver_iterations: usize,
    /// rapier's `length_unit`: the typical size of a dynamic body, metres.
    pub length_unit_m: f32,
    /// Coulomb friction of bricks and table (ABS on a laminate table).
    pub friction: f32,
    /// Restitution of bricks and table.
    pub restitution: f32,
    /// Most simulated time spent settling before giving up waiting for sleep, seconds.
    pub settle_cap_s: f32,
    /// Pusher size: along the push, across it (width), and height; metres.
    pub pusher_size_m: [f32; 3],
    /// Height of the pusher's underside when travelling above the bricks, metres.
    pub pusher_travel_height_m: f32,
    /// Speed of lowering and lifting the pusher, metres per second.
    pub pusher_vertical_speed_m_per_s: f32,
    /// Natural frequency of rapier's soft contacts between bodies, Hz (rapier: 30); twice
    /// this against the table.
    pub contact_natural_frequency: f32,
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
            pusher_size_m: [0.02, 0.05, 0.03],
            // Above a stack of three 19 mm bricks (57 mm) with a margin.
            pusher_travel_height_m: 0.07,
            pusher_vertical_speed_m_per_s: 0.1,
            contact_natural_frequency: 240.0,
        }
    }
}

/// Default sweep speed of a push, metres per second.
pub const DEFAULT_PUSH_SPEED_M_PER_S: f32 = 0.05;

/// A straight push on the table plane, in the world frame.
///
/// Start and end may lie beyond the table edge; the pusher is lowered at `start`, swept
/// to `end` at `speed_m_per_s` and lifted there.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Push {
    /// Where the pusher is lowered, world frame, metres.
    pub start_in_world: Vec2,
    /// Where the sweep ends, world frame, metres.
    pub end_in_world: Vec2,
    /// Sweep speed, metres per second.
    pub speed_m_per_s: f32,
    /// Height of the pusher's underside above the table while it sweeps, metres: 2 mm
    /// sweeps everything; one brick height plus 2 mm pushes only what stands on a brick.
    #[serde(default = "default_push_height_m")]
    pub height_m: f32,
}

/// Default sweep height of the pusher's underside, metres.
pub const DEFAULT_PUSH_HEIGHT_M: f32 = 0.002;

fn default_push_height_m() -> f32 {
    DEFAULT_PUSH_HEIGHT_M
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

    /// The same push with the pusher's underside at `height_m` above the table.
    pub fn at_height(self, height_m: f32) -> Self {
        Self { height_m, ..self }
    }

    /// Length of the sweep in metres.
    pub fn length_m(&self) -> f32 {
        self.start_in_world.distance(self.end_in_world)
    }

    fn check(&self) -> Result<(), PhysicsError> {
        let finite = self.start_in_world.is_finite() && self.end_in_world.is_finite();
        if !finite {
            return Err(PhysicsError::InvalidPush(format!(
                "start {} and end {} must be finite",
                self.start_in_world, self.end_in_world
            )));
        }
        if !(self.speed_m_per_s.is_finite() && self.speed_m_per_s > 0.0) {
            return Err(PhysicsError::InvalidPush(format!(
                "speed {} m/s must be positive",
                self.speed_m_per_s
            )));
        }
        if !(self.height_m.is_finite() && (0.0..=0.2).contains(&self.height_m)) {
            return Err(PhysicsError::InvalidPush(format!(
                "sweep height {} m must be in 0-0.2 m",
                self.height_m
            )));
        }
        if self.length_m() < 1e-4 {
            return Err(PhysicsError::InvalidPush(format!(
                "start and end coincide at {}",
                self.start_in_world
            )));
        }
        Ok(())
    }
}

/// Errors of the physics stage.
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    /// A push that cannot be executed (not finite, zero length, speed not positive).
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

/// What one push did, from rapier's contact events and the bricks' heights.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PushOutcome {
    /// Bricks the pusher itself touched, by scene index, ascending.
    pub touched: Vec<usize>,
    /// Bricks that left the scene (fell below the table top), in the order they left.
    pub left: Vec<LeftScene>,
    /// Simulated seconds the push took, settling included.
    pub sim_time_s: f32,
    /// Physics steps taken.
    pub steps: u64,
}

/// A brick that fell off the table.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LeftScene {
    /// Scene index of the brick.
    pub brick: usize,
    /// Its role.
    pub role: Role,
    /// Simulated time since the start of the push when it was found below the table top.
    pub at_s: f32,
}

/// The result of settling.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SettleReport {
    /// Simulated seconds until every brick slept (or the cap).
    pub sim_time_s: f32,
    /// Steps taken.
    pub steps: u64,
    /// Whether every brick fell asleep before the cap.
    pub all_asleep: bool,
}

/// The pose of one brick still in the scene: what the renderer and metrics read.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BrickPose {
    /// Scene index.
    pub index: usize,
    /// Role.
    pub role: Role,
    /// Colour, RGB 0..1.
    pub colour: [f32; 3],
    /// Centre of the brick's box in the world frame, metres.
    pub p_in_world: Vec3,
    /// Orientation: rotation from brick frame to world frame.
    pub world_from_brick: Quat,
}

/// A plain copy of the bricks' poses: the renderer's input.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Snapshot {
    /// The workspace (table top).
    pub workspace: [[f32; 2]; 2],
    /// Brick size in metres.
    pub brick_size_m: [f32; 3],
    /// The bricks still on the table, by ascending index.
    pub bricks: Vec<BrickPose>,
}

struct BrickBody {
    role: Role,
    colour: [f32; 3],
    body: Option<RigidBodyHandle>,
}

/// Collects the pusher's contact starts during a step.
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

/// The simulated table top with its bricks and the pusher.
pub struct World {
    config: PhysicsConfig,
    rapier: PhysicsWorld,
    workspace: Workspace,
    brick: BrickSpec,
    bricks: Vec<BrickBody>,
    pusher: RigidBodyHandle,
    pusher_collider: ColliderHandle,
    contacts: ContactLog,
    time_s: f64,
    steps: u64,
}

/// Where the pusher waits between pushes: far above the table.
const PUSHER_PARK_Z_M: f32 = 1.0;

impl World {
    /// Builds the world for a scene with the given parameters; bricks are placed, not yet
    /// settled (see [`World::settle`]).
    pub fn new(scene: &Scene, config: PhysicsConfig) -> World {
        let mut rapier = PhysicsWorld::new();
        rapier.gravity = Vec3::new(0.0, 0.0, -9.81);
        let ip = &mut rapier.integration_parameters;
        ip.dt = config.dt_s;
        ip.length_unit = config.length_unit_m;
        ip.num_solver_iterations = config.solver_iterations;
        ip.contact_softness.natural_frequency = config.contact_natural_frequency;
        ip.static_contact_softness.natural_frequency = 2.0 * config.contact_natural_frequency;

        let ws = scene.workspace;
        let [cx, cy] = ws.centre_m();
        let [w, d] = ws.size_m();
        // The table top is exactly the workspace; 5 cm thick so nothing falls through it.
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

        let size = scene.brick.size_m.map(|s| s as f32);
        let mut bricks = Vec::with_capacity(scene.bricks.len());
        for (i, b) in scene.bricks.iter().enumerate() {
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
            bricks.push(BrickBody {
                role: b.role,
                colour: b.colour_or_default().map(|c| c as f32),
                body: Some(handle),
            });
        }

        let [pl, pw, ph] = config.pusher_size_m;
        let (pusher, pusher_collider) = rapier.insert(
            RigidBodyBuilder::kinematic_position_based().translation(Vec3::new(
                0.0,
                0.0,
                PUSHER_PARK_Z_M,
            )),
            ColliderBuilder::cuboid(0.5 * pl, 0.5 * pw, 0.5 * ph)
                .friction(config.friction)
                .restitution(config.restitution)
                .active_events(ActiveEvents::COLLISION_EVENTS),
        );

        World {
            config,
            rapier,
            workspace: ws,
            brick: scene.brick,
            bricks,
            pusher,
            pusher_collider,
            contacts: ContactLog::default(),
            time_s: 0.0,
            steps: 0,
        }
    }

    /// Builds the world and settles it: the state everything later starts from.
    pub fn settled(scene: &Scene, config: PhysicsConfig) -> (World, SettleReport) {
        let mut world = World::new(scene, config);
        let report = world.settle();
        (world, report)
    }

    /// The parameters in use.
    pub fn config(&self) -> &PhysicsConfig {
        &self.config
    }

    /// The workspace.
    pub fn workspace(&self) -> Workspace {
        self.workspace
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

    /// Steps until every brick sleeps, or `settle_cap_s` passes. Bricks that fall off on
    /// the way are taken out.
    pub fn settle(&mut self) -> SettleReport {
        let start_steps = self.steps;
        let all_asleep = self.settle_collecting(self.time_s, &mut Vec::new());
        let steps = self.steps - start_steps;
        SettleReport {
            sim_time_s: steps as f32 * self.config.dt_s,
            steps,
            all_asleep,
        }
    }

    /// Steps until every brick sleeps or the cap, adding the bricks that fall to `left`
    /// (times from `since_s`); returns whether all fell asleep.
    fn settle_collecting(&mut self, since_s: f64, left: &mut Vec<LeftScene>) -> bool {
        let cap_steps = (self.config.settle_cap_s / self.config.dt_s).ceil() as u64;
        for _ in 0..cap_steps {
            self.step(since_s, left);
            if self.all_asleep() {
                return true;
            }
        }
        false
    }

    /// Steps the world for `duration_s` with the pusher parked; returns the bricks that
    /// fell off meanwhile.
    pub fn wait(&mut self, duration_s: f32) -> Vec<LeftScene> {
        let start_s = self.time_s;
        let mut left = Vec::new();
        let n = (duration_s.max(0.0) / self.config.dt_s).round() as u64;
        for _ in 0..n {
            self.step(start_s, &mut left);
        }
        left
    }

    fn all_asleep(&self) -> bool {
        self.bricks
            .iter()
            .filter_map(|b| b.body)
            .all(|h| self.rapier.bodies.get(h).is_none_or(|b| b.is_sleeping()))
    }

    /// One physics step: drain contact starts, take out bricks below the table.
    fn step(&mut self, push_start_s: f64, left: &mut Vec<LeftScene>) -> Vec<usize> {
        self.rapier.step_with_events(&(), &self.contacts);
        self.steps += 1;
        self.time_s += self.config.dt_s as f64;
        let mut touched = Vec::new();
        if let Ok(mut started) = self.contacts.started.lock() {
            for (a, b) in started.drain(..) {
                let other = if a == self.pusher_collider {
                    b
                } else if b == self.pusher_collider {
                    a
                } else {
                    continue;
                };
                if let Some(c) = self.rapier.colliders.get(other) {
                    if c.user_data >= BRICK_TAG {
                        touched.push((c.user_data - BRICK_TAG) as usize);
                    }
                }
            }
        }
        let below_z_m = -(self.brick.size_m[2] as f32);
        for i in 0..self.bricks.len() {
            let Some(h) = self.bricks[i].body else {
                continue;
            };
            let fell = self
                .rapier
                .bodies
                .get(h)
                .is_none_or(|b| b.translation().z < below_z_m);
            if fell {
                self.rapier.remove_body_with_colliders(h, true);
                self.bricks[i].body = None;
                left.push(LeftScene {
                    brick: i,
                    role: self.bricks[i].role,
                    at_s: (self.time_s - push_start_s) as f32,
                });
            }
        }
        touched
    }

    fn pusher_pose(&self, p_in_world: Vec3, yaw_rad: f32) -> Pose {
        Pose::from_parts(p_in_world, Quat::from_rotation_z(yaw_rad))
    }

    /// Moves the kinematic pusher in a straight line at `speed`, stepping the world.
    fn move_pusher(
        &mut self,
        from: Vec3,
        to: Vec3,
        speed_m_per_s: f32,
        yaw_rad: f32,
        push_start_s: f64,
        outcome: &mut PushOutcome,
    ) {
        let distance_m = from.distance(to);
        let n = ((distance_m / (speed_m_per_s * self.config.dt_s)).ceil() as u64).max(1);
        for k in 1..=n {
            let p = from.lerp(to, k as f32 / n as f32);
            let pose = self.pusher_pose(p, yaw_rad);
            if let Some(body) = self.rapier.bodies.get_mut(self.pusher) {
                body.set_next_kinematic_position(pose);
            }
            let touched = self.step(push_start_s, &mut outcome.left);
            outcome.touched.extend(touched);
        }
    }

    fn teleport_pusher(&mut self, p_in_world: Vec3, yaw_rad: f32) {
        let pose = self.pusher_pose(p_in_world, yaw_rad);
        if let Some(body) = self.rapier.bodies.get_mut(self.pusher) {
            body.set_position(pose, true);
            body.set_next_kinematic_position(pose);
        }
    }

    /// Executes a push: the pusher appears above the start, is lowered, sweeps to the end,
    /// is lifted, and the scene settles.
    pub fn execute(&mut self, push: &Push) -> Result<PushOutcome, PhysicsError> {
        push.check()?;
        let push_start_s = self.time_s;
        let start_steps = self.steps;
        let mut outcome = PushOutcome::default();
        let dir = (push.end_in_world - push.start_in_world).normalize();
        // The pusher's long side (its width) lies across the push.
        let yaw_rad = dir.y.atan2(dir.x);
        let half_h = 0.5 * self.config.pusher_size_m[2];
        let low_z = push.height_m + half_h;
        let high_z = self.config.pusher_travel_height_m + half_h;
        let v = self.config.pusher_vertical_speed_m_per_s;
        let s = push.start_in_world;
        let e = push.end_in_world;
        let above_start = Vec3::new(s.x, s.y, high_z);
        self.teleport_pusher(above_start, yaw_rad);
        let down = Vec3::new(s.x, s.y, low_z);
        self.move_pusher(above_start, down, v, yaw_rad, push_start_s, &mut outcome);
        let end = Vec3::new(e.x, e.y, low_z);
        self.move_pusher(
            down,
            end,
            push.speed_m_per_s,
            yaw_rad,
            push_start_s,
            &mut outcome,
        );
        let up = Vec3::new(e.x, e.y, high_z);
        self.move_pusher(end, up, v, yaw_rad, push_start_s, &mut outcome);
        self.teleport_pusher(Vec3::new(0.0, 0.0, PUSHER_PARK_Z_M), 0.0);
        // Settle, still collecting bricks that fall.
        self.settle_collecting(push_start_s, &mut outcome.left);
        outcome.touched.sort_unstable();
        outcome.touched.dedup();
        outcome.steps = self.steps - start_steps;
        outcome.sim_time_s = (self.time_s - push_start_s) as f32;
        Ok(outcome)
    }

    /// Only the horizontal sweep of a push: the pusher appears at the start already
    /// lowered and moves to the end; no lifting or settling. What `isolate bench physics`
    /// times.
    pub fn sweep(&mut self, push: &Push) -> Result<PushOutcome, PhysicsError> {
        push.check()?;
        let push_start_s = self.time_s;
        let start_steps = self.steps;
        let mut outcome = PushOutcome::default();
        let dir = (push.end_in_world - push.start_in_world).normalize();
        let yaw_rad = dir.y.atan2(dir.x);
        let low_z = push.height_m + 0.5 * self.config.pusher_size_m[2];
        let (s, e) = (push.start_in_world, push.end_in_world);
        let from = Vec3::new(s.x, s.y, low_z);
        self.teleport_pusher(from, yaw_rad);
        let to = Vec3::new(e.x, e.y, low_z);
        self.move_pusher(
            from,
            to,
            push.speed_m_per_s,
            yaw_rad,
            push_start_s,
            &mut outcome,
        );
        outcome.touched.sort_unstable();
        outcome.touched.dedup();
        outcome.steps = self.steps - start_steps;
        outcome.sim_time_s = (self.time_s - push_start_s) as f32;
        Ok(outcome)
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

    /// The poses of the bricks still in the scene.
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
                })
            })
            .collect();
        let ws = self.workspace;
        Snapshot {
            workspace: [
                [ws.x_m[0] as f32, ws.x_m[1] as f32],
                [ws.y_m[0] as f32, ws.y_m[1] as f32],
            ],
            brick_size_m: self.brick.size_m.map(|s| s as f32),
            bricks,
        }
    }
}

impl Snapshot {
    /// The workspace (table top) as the scene describes it, metres.
    pub fn workspace_m(&self) -> Workspace {
        let [x, y] = self.workspace;
        Workspace {
            x_m: [x[0] as f64, x[1] as f64],
            y_m: [y[0] as f64, y[1] as f64],
        }
    }

    /// The pose of brick `index`, if it is still in the scene.
    pub fn brick(&self, index: usize) -> Option<&BrickPose> {
        self.bricks.iter().find(|b| b.index == index)
    }

    /// Number of bricks of a role still in the scene.
    pub fn count(&self, role: Role) -> usize {
        self.bricks.iter().filter(|b| b.role == role).count()
    }

    /// Stack level of each brick from its height (0 on the table), by position in `bricks`.
    pub fn levels(&self) -> Vec<u32> {
        let sz = self.brick_size_m[2];
        self.bricks
            .iter()
            .map(|b| ((b.p_in_world.z / sz) - 0.5).round().max(0.0) as u32)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_pushes_are_rejected() {
        let p = |s: Vec2, e: Vec2, v: f32| Push::new(s, e).with_speed(v);
        assert!(p(Vec2::ZERO, Vec2::X, 0.0).check().is_err());
        assert!(p(Vec2::ZERO, Vec2::X, f32::NAN).check().is_err());
        assert!(p(Vec2::ZERO, Vec2::ZERO, 0.05).check().is_err());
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
}
