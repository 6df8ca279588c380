//! The robot: a kinematic model of the KUKA youBot arm on its base, pushing with its closed
//! two-finger gripper, as in the paper's section 4.
//!
//! This module sits low in the layering: the physics and the renderer use it, it uses
//! neither (nor the scene format): glam only, in `f64`.
//!
//! - [`Youbot`]: the joint table (origins, axes, limits, speeds), the collision shapes of
//!   every part, forward kinematics of every link ([`Youbot::link_frames`],
//!   [`Youbot::part_poses`]);
//! - `ik` (private to the crate): the closed-form inverse kinematics of the push pose (gripper pointing straight
//!   down at a given position, height and yaw): joint 1 picks the vertical plane, joints 2-4
//!   are a planar chain, joint 5 the gripper's yaw; every joint is kept inside its limits;
//! - [`reach`]: the reachability test, the effective workspace derived from the reach at
//!   push height, and lines cut to their reachable part;
//! - [`motion`]: joint-space and Cartesian motions with trapezoidal velocity profiles under
//!   the joint speed limits, from which robot time comes.
//!
//! Why not the `k` crate over a URDF: the push pose has a closed-form solution that needs
//! only the joint table below, and the rest (forward kinematics, reach) is a dozen affine
//! products. `k` would bring nalgebra beside glam and a numeric solver we would not use.
//!
//! # Frames and figures
//! URDF conventions: each joint's origin is the child frame in the parent frame, `rpy` is
//! roll, pitch, yaw about fixed x, y, z. The figures come from the public ROS description of
//! the robot (`youbot_description`) and KUKA's specification; where that description gives
//! only a mesh (the gripper's palm and fingers, the base) the shapes here are stated
//! approximations. Joint angles are in the robot's own convention (`q`, radians), so a pose
//! here is a pose on the real arm.
//!
//! The world frame is the scene's: the table top is z = 0, x right, y away from the robot.
//! The base stands beside the table on its -y side, facing +y, with its arm's mount plane
//! (the base's top) [`Placement::mount_height_m`] above the table top.

pub(crate) mod ik;
pub mod motion;
pub mod reach;
pub mod urdf;

use glam::{DAffine3, DQuat, DVec3};

/// Degrees to radians in constants.
const fn deg(d: f64) -> f64 {
    d * std::f64::consts::PI / 180.0
}

/// One revolute joint of the arm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Joint {
    /// URDF name.
    pub name: &'static str,
    /// Child frame origin in the parent frame, metres.
    pub origin_xyz_m: [f64; 3],
    /// Child frame orientation in the parent frame (roll, pitch, yaw), radians.
    pub origin_rpy_rad: [f64; 3],
    /// Rotation axis in the child frame (a unit axis).
    pub axis: [f64; 3],
    /// Lower and upper limit of `q`, radians.
    pub limits_rad: [f64; 2],
    /// Largest speed, radians per second.
    pub max_speed_rad_per_s: f64,
}

/// The five arm joints, from `arm.urdf.xacro` and `limits.urdf.xacro`.
pub const JOINTS: [Joint; 5] = [
    Joint {
        name: "arm_joint_1",
        origin_xyz_m: [0.024, 0.0, 0.096],
        origin_rpy_rad: [0.0, 0.0, deg(170.0)],
        axis: [0.0, 0.0, -1.0],
        limits_rad: [0.0, deg(338.0)],
        max_speed_rad_per_s: std::f64::consts::FRAC_PI_2,
    },
    Joint {
        name: "arm_joint_2",
        origin_xyz_m: [0.033, 0.0, 0.019],
        origin_rpy_rad: [0.0, deg(-65.0), 0.0],
        axis: [0.0, 1.0, 0.0],
        limits_rad: [0.0, deg(155.0)],
        max_speed_rad_per_s: std::f64::consts::FRAC_PI_2,
    },
    Joint {
        name: "arm_joint_3",
        origin_xyz_m: [0.0, 0.0, 0.155],
        origin_rpy_rad: [0.0, deg(146.0), 0.0],
        axis: [0.0, 1.0, 0.0],
        limits_rad: [deg(-297.0), 0.0],
        max_speed_rad_per_s: std::f64::consts::FRAC_PI_2,
    },
    Joint {
        name: "arm_joint_4",
        origin_xyz_m: [0.0, 0.0, 0.135],
        origin_rpy_rad: [0.0, deg(-102.5), 0.0],
        axis: [0.0, 1.0, 0.0],
        limits_rad: [0.0, deg(205.0)],
        max_speed_rad_per_s: std::f64::consts::FRAC_PI_2,
    },
    Joint {
        name: "arm_joint_5",
        origin_xyz_m: [-0.002, 0.0, 0.130],
        origin_rpy_rad: [0.0, 0.0, deg(167.5)],
        axis: [0.0, 0.0, -1.0],
        limits_rad: [0.0, deg(335.0)],
        max_speed_rad_per_s: std::f64::consts::FRAC_PI_2,
    },
];

/// The arm's mount (`arm_link_0`) in the base frame (`base_link`), metres.
pub(crate) const MOUNT_IN_BASE_M: [f64; 3] = [0.143, 0.0, 0.046];
/// Base footprint and height (KUKA's specification, approximate), metres.
pub const BASE_SIZE_M: [f64; 3] = [0.58, 0.38, 0.14];
/// Finger roots in the palm frame (both fingers; y is +-`FINGER_Y_M`), metres.
pub(crate) const FINGER_ROOT_IN_PALM_M: [f64; 3] = [0.004, 0.0, 0.046];
/// Finger origins' offset across the palm (+ for the left finger), metres.
pub(crate) const FINGER_Y_M: f64 = 0.008;
/// A finger's size: width along the palm's x, thickness along its y, length along its z.
/// The description gives the fingers only as meshes; 0.02 x 0.05 m is the figures' "fair
/// approximation", the 0.01 m thickness ours.
pub(crate) const FINGER_SIZE_M: [f64; 3] = [0.02, 0.01, 0.05];
/// The tool centre point: between the closed fingers' tips, in the palm frame, metres.
pub(crate) const TCP_IN_PALM_M: [f64; 3] = [0.004, 0.0, 0.046 + 0.05];
/// Joint angles of the "candle" pose: every link straight up (each joint's origin rotation
/// undone).
pub(crate) const CANDLE: JointAngles =
    JointAngles([deg(170.0), deg(65.0), deg(-146.0), deg(102.5), deg(167.5)]);

/// The five arm joint angles `q`, radians, in the robot's convention.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointAngles(pub [f64; 5]);

impl JointAngles {
    /// Whether every joint is inside its limits (with `slack_rad` to spare at either end).
    pub fn within_limits(&self, slack_rad: f64) -> bool {
        self.0
            .iter()
            .zip(&JOINTS)
            .all(|(q, j)| *q >= j.limits_rad[0] - slack_rad && *q <= j.limits_rad[1] + slack_rad)
    }

    /// The largest absolute difference between two poses, radians.
    pub fn max_abs_diff(&self, other: &JointAngles) -> f64 {
        self.0
            .iter()
            .zip(&other.0)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
    }

    /// The angles in degrees.
    pub fn degrees(&self) -> [f64; 5] {
        self.0.map(f64::to_degrees)
    }
}

/// A part of the robot: the base, a link of the arm, or a part of the gripper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Part {
    /// The mobile base.
    Base,
    /// Arm links 0 (the mount) to 5 (the wrist).
    ArmLink(u8),
    /// The gripper's palm (between the wrist and the fingers).
    Palm,
    /// The left finger.
    FingerLeft,
    /// The right finger.
    FingerRight,
}

/// Every part, in a fixed order: the order of [`Youbot::part_poses`] and of the robot's
/// instance IDs.
pub const PARTS: [Part; 10] = [
    Part::Base,
    Part::ArmLink(0),
    Part::ArmLink(1),
    Part::ArmLink(2),
    Part::ArmLink(3),
    Part::ArmLink(4),
    Part::ArmLink(5),
    Part::Palm,
    Part::FingerLeft,
    Part::FingerRight,
];

impl Part {
    /// Its name, as in the URDF (`arm_link_3`, `gripper_finger_link_l`).
    pub fn name(self) -> &'static str {
        match self {
            Part::Base => "base_link",
            Part::ArmLink(0) => "arm_link_0",
            Part::ArmLink(1) => "arm_link_1",
            Part::ArmLink(2) => "arm_link_2",
            Part::ArmLink(3) => "arm_link_3",
            Part::ArmLink(4) => "arm_link_4",
            Part::ArmLink(_) => "arm_link_5",
            Part::Palm => "gripper_palm_link",
            Part::FingerLeft => "gripper_finger_link_l",
            Part::FingerRight => "gripper_finger_link_r",
        }
    }

    /// Index in [`PARTS`] (the recordings' class IDs; the tests').
    #[cfg(any(test, feature = "rerun"))]
    pub(crate) fn index(self) -> usize {
        PARTS.iter().position(|p| *p == self).unwrap_or(0)
    }

    /// Whether it is part of the gripper (palm or a finger): what the paper's metrics mean
    /// by "the gripper came in contact".
    pub fn is_gripper(self) -> bool {
        matches!(self, Part::Palm | Part::FingerLeft | Part::FingerRight)
    }

    /// Index into [`Youbot::link_frames`] of the frame the part's shape is given in: 0 the
    /// base, 1 + k arm link k (the palm and fingers: arm link 5's frame, 6).
    pub(crate) fn frame(self) -> usize {
        match self {
            Part::Base => 0,
            Part::ArmLink(k) => 1 + k as usize,
            Part::Palm | Part::FingerLeft | Part::FingerRight => 6,
        }
    }

    /// The collision (and drawn) shape and its pose in the part's link frame.
    pub fn shape(self) -> (Shape, DVec3, DQuat) {
        let at = |x, y, z| DVec3::new(x, y, z);
        let boxed = |sx: f64, sy: f64, sz: f64| Shape::Box {
            half_m: [0.5 * sx, 0.5 * sy, 0.5 * sz],
        };
        let [fx, fy, fz] = FINGER_SIZE_M;
        let finger_z = FINGER_ROOT_IN_PALM_M[2] + 0.5 * fz;
        match self {
            // The base's top is the mount plane, `MOUNT_IN_BASE_M[2]` above base_link.
            Part::Base => (
                boxed(BASE_SIZE_M[0], BASE_SIZE_M[1], BASE_SIZE_M[2]),
                at(0.0, 0.0, MOUNT_IN_BASE_M[2] - 0.5 * BASE_SIZE_M[2]),
                DQuat::IDENTITY,
            ),
            Part::ArmLink(0) => (
                Shape::Cylinder {
                    radius_m: 0.093,
                    half_length_m: 0.039,
                },
                DVec3::ZERO,
                DQuat::IDENTITY,
            ),
            Part::ArmLink(1) => (
                Shape::Cylinder {
                    radius_m: 0.080,
                    half_length_m: 0.051,
                },
                DVec3::ZERO,
                DQuat::IDENTITY,
            ),
            Part::ArmLink(2) => (
                boxed(0.074, 0.082, 0.222),
                at(0.0, -0.032, 0.078),
                DQuat::IDENTITY,
            ),
            Part::ArmLink(3) => (
                boxed(0.064, 0.054, 0.192),
                at(0.0, 0.028, 0.079),
                DQuat::IDENTITY,
            ),
            Part::ArmLink(4) => (
                boxed(0.058, 0.100, 0.118),
                at(0.0, -0.010, 0.029),
                DQuat::IDENTITY,
            ),
            Part::ArmLink(_) => (
                boxed(0.054, 0.096, 0.030),
                at(0.003, 0.0, -0.034),
                DQuat::IDENTITY,
            ),
            // Ours: the palm as one block from link 5's box down to the finger roots, with
            // link 5's footprint (the description gives the palm as a mesh only).
            Part::Palm => (
                boxed(0.054, 0.096, 0.065),
                at(0.003, 0.0, 0.0135),
                DQuat::IDENTITY,
            ),
            Part::FingerLeft => (
                boxed(fx, fy, fz),
                at(FINGER_ROOT_IN_PALM_M[0], FINGER_Y_M, finger_z),
                DQuat::IDENTITY,
            ),
            Part::FingerRight => (
                boxed(fx, fy, fz),
                at(FINGER_ROOT_IN_PALM_M[0], -FINGER_Y_M, finger_z),
                DQuat::IDENTITY,
            ),
        }
    }

    /// Its colour, linear RGB in 0..1: KUKA orange links, a grey base, a black gripper. No
    /// colour here falls in the segmentation's interest or noise hues.
    pub(crate) fn colour(self) -> [f32; 3] {
        match self {
            Part::Base => [0.22, 0.22, 0.23],
            Part::ArmLink(_) => [0.90, 0.36, 0.04],
            _ => [0.06, 0.06, 0.06],
        }
    }
}

/// A linear RGB channel (the renderer's, [`Part::colour`]'s) as sRGB, both in 0..1: what
/// viewers of a URDF or a recording display.
pub(crate) fn srgb_from_linear(linear: f32) -> f32 {
    let c = linear.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Parts serialize as their names.
impl serde::Serialize for Part {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl std::fmt::Display for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A collision (and drawn) shape, centred on its own frame's origin.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Shape {
    /// A box with these half extents along its frame's x, y, z, metres.
    Box {
        /// Half extents, metres.
        half_m: [f64; 3],
    },
    /// A cylinder about its frame's z axis.
    Cylinder {
        /// Radius, metres.
        radius_m: f64,
        /// Half its length along z, metres.
        half_length_m: f64,
    },
}

/// Where the robot stands: the base's centre on the floor plan, facing +y, and the height
/// of its arm's mount plane (the base's top) above the table top.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Placement {
    /// Centre of the base's footprint, world frame x and y, metres.
    pub base_in_world_m: [f64; 2],
    /// Height of the arm's mount plane above the table top, metres.
    pub mount_height_m: f64,
}

/// Height of the arm's mount plane above the table top by default, metres: the height at
/// which the arm reaches farthest with the gripper pointing down at push height (the
/// shoulder then sits level with the wrist of a push at full reach).
pub(crate) const DEFAULT_MOUNT_HEIGHT_M: f64 = 0.10;

impl Placement {
    /// The paper's setup: facing +y, with the centre of the effective workspace at the world
    /// origin ("coordinate 0,0 is located at the center of the effective workspace
    /// corresponding with the 0,0 position for the kuka youbot"). The base position is the
    /// one `Youbot::centred_placement` (a unit test's) computes, rounded to 0.1 mm; a test checks
    /// that the two agree.
    pub const PAPER: Placement = Placement {
        base_in_world_m: [0.0, -0.4083],
        mount_height_m: DEFAULT_MOUNT_HEIGHT_M,
    };
}

impl Default for Placement {
    fn default() -> Self {
        Placement::PAPER
    }
}

/// The pose of one part, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PartPose {
    /// Which part.
    pub part: Part,
    /// Its shape.
    pub shape: Shape,
    /// The shape's frame in the world: `p_in_world = world_from_shape * p_in_shape`.
    pub world_from_shape: DAffine3,
}

/// The youBot standing at a placement: its kinematic model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Youbot {
    placement: Placement,
    world_from_base: DAffine3,
    world_from_link0: DAffine3,
    link0_from_world: DAffine3,
}

/// Rotation of a URDF `rpy` origin: yaw about z, then pitch about y, then roll about x,
/// all fixed axes: `R = Rz(yaw) Ry(pitch) Rx(roll)`.
fn rpy(r: [f64; 3]) -> DQuat {
    DQuat::from_rotation_z(r[2]) * DQuat::from_rotation_y(r[1]) * DQuat::from_rotation_x(r[0])
}

/// Each joint's origin in its parent link (the joint at angle 0), computed once: the
/// forward kinematics runs at every step of every simulated push.
static JOINT_ORIGINS: std::sync::LazyLock<[DAffine3; JOINTS.len()]> =
    std::sync::LazyLock::new(|| {
        JOINTS.map(|joint| {
            DAffine3::from_rotation_translation(
                rpy(joint.origin_rpy_rad),
                DVec3::from(joint.origin_xyz_m),
            )
        })
    });

/// The pose of link k+1 in link k (joint `k`, 0-based) at joint angle `q`.
fn joint_transform(k: usize, q: f64) -> DAffine3 {
    JOINT_ORIGINS[k] * DAffine3::from_axis_angle(DVec3::from(JOINTS[k].axis), q)
}

impl Youbot {
    /// The robot at `placement`.
    pub fn new(placement: Placement) -> Youbot {
        let [bx, by] = placement.base_in_world_m;
        // The base's top (the mount plane) is mount_height above the table top.
        let base_z = placement.mount_height_m - MOUNT_IN_BASE_M[2];
        let world_from_base = DAffine3::from_rotation_translation(
            DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2),
            DVec3::new(bx, by, base_z),
        );
        let world_from_link0 = world_from_base * DAffine3::from_translation(MOUNT_IN_BASE_M.into());
        Youbot {
            placement,
            world_from_base,
            world_from_link0,
            link0_from_world: world_from_link0.inverse(),
        }
    }

    /// Where it stands.
    pub fn placement(&self) -> Placement {
        self.placement
    }

    /// The base frame (`base_link`) in the world.
    pub(crate) fn world_from_base(&self) -> DAffine3 {
        self.world_from_base
    }

    /// The mount frame (`arm_link_0`) in the world.
    pub fn world_from_link0(&self) -> DAffine3 {
        self.world_from_link0
    }

    /// The world in the mount frame.
    pub(crate) fn link0_from_world(&self) -> DAffine3 {
        self.link0_from_world
    }

    /// Joint 1's axis on the table plane, world frame x and y, metres.
    pub fn joint1_axis_in_world(&self) -> [f64; 2] {
        let p = self.world_from_link0.transform_point3(DVec3::new(
            JOINTS[0].origin_xyz_m[0],
            JOINTS[0].origin_xyz_m[1],
            0.0,
        ));
        [p.x, p.y]
    }

    /// The base's footprint on the floor plan: `[x_min, x_max]`, `[y_min, y_max]`, world
    /// frame, metres (the base faces +y, so its length lies along y).
    pub(crate) fn base_footprint_m(&self) -> ([f64; 2], [f64; 2]) {
        let [bx, by] = self.placement.base_in_world_m;
        let (hl, hw) = (0.5 * BASE_SIZE_M[0], 0.5 * BASE_SIZE_M[1]);
        ([bx - hw, bx + hw], [by - hl, by + hl])
    }

    /// Frames of the base (0), arm links 0-5 (1-6) and the palm (7, link 5's frame), world.
    pub fn link_frames(&self, q: &JointAngles) -> [DAffine3; 8] {
        let mut frames = [DAffine3::IDENTITY; 8];
        frames[0] = self.world_from_base;
        frames[1] = self.world_from_link0;
        for k in 0..JOINTS.len() {
            frames[k + 2] = frames[k + 1] * joint_transform(k, q.0[k]);
        }
        frames[7] = frames[6];
        frames
    }

    /// Every part's shape and its pose in the world, in [`PARTS`] order.
    pub fn part_poses(&self, q: &JointAngles) -> [PartPose; 10] {
        let frames = self.link_frames(q);
        PARTS.map(|part| {
            let (shape, offset, rotation) = part.shape();
            PartPose {
                part,
                shape,
                world_from_shape: frames[part.frame()]
                    * DAffine3::from_rotation_translation(rotation, offset),
            }
        })
    }

    /// The tool centre point (between the closed fingers' tips), world frame, metres.
    pub fn tcp_in_world(&self, q: &JointAngles) -> DVec3 {
        self.link_frames(q)[7].transform_point3(DVec3::from(TCP_IN_PALM_M))
    }

    /// The palm's frame in the world.
    pub fn world_from_palm(&self, q: &JointAngles) -> DAffine3 {
        self.link_frames(q)[7]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_candle_pose_stands_straight_up() {
        let robot = Youbot::new(Placement::PAPER);
        let frames = robot.link_frames(&CANDLE);
        // Every link frame's z axis is world z.
        for f in &frames[2..] {
            let z = f.matrix3 * DVec3::Z;
            assert!((z - DVec3::Z).length() < 1e-12, "{z}");
        }
        // Its tip height is the sum of the chain's offsets above the mount.
        let chain: f64 = JOINTS.iter().map(|j| j.origin_xyz_m[2]).sum::<f64>() + TCP_IN_PALM_M[2];
        let tcp = robot.tcp_in_world(&CANDLE);
        let mount_z = robot.world_from_link0().translation.z;
        assert!((tcp.z - mount_z - chain).abs() < 1e-12, "{tcp}");
        assert!((chain - 0.631).abs() < 1e-12);
        // Forward of joint 1's axis by the shoulder offset, minus joint 5's -2 mm and plus the
        // fingers' 4 mm.
        let [jx, jy] = robot.joint1_axis_in_world();
        assert!((tcp.x - jx).abs() < 1e-12);
        assert!(
            (tcp.y - jy - (0.033 - 0.002 + 0.004)).abs() < 1e-12,
            "{tcp}"
        );
    }

    #[test]
    fn joint_two_tips_the_arm_forward_in_its_plane() {
        // From the candle, +90 degrees on joint 2 lays the arm horizontally forward (+y).
        let robot = Youbot::new(Placement::PAPER);
        let mut q = CANDLE;
        q.0[1] += deg(90.0);
        let tcp = robot.tcp_in_world(&q);
        let shoulder = robot.link_frames(&q)[3].translation;
        let reach = 0.155 + 0.135 + 0.130 + TCP_IN_PALM_M[2];
        assert!(
            (tcp.y - shoulder.y - reach).abs() < 1e-9,
            "{tcp} {shoulder}"
        );
        // Joint 5's origin is 2 mm behind link 4's axis (up, here), the fingers 4 mm ahead of
        // the palm's (down).
        assert!(
            (tcp.z - shoulder.z - (0.002 - 0.004)).abs() < 1e-9,
            "{tcp} {shoulder}"
        );
        // Joint 1 turns the plane about -z: +90 degrees on q points the arm at +x.
        q.0[0] += deg(90.0);
        let tcp = robot.tcp_in_world(&q);
        let [jx, _] = robot.joint1_axis_in_world();
        assert!((tcp.x - jx - (0.033 + reach)).abs() < 1e-9, "{tcp}");
    }

    #[test]
    fn candle_is_inside_the_limits_and_parts_are_named_once() {
        assert!(CANDLE.within_limits(0.0));
        let mut names: Vec<_> = PARTS.iter().map(|p| p.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), PARTS.len());
        for (i, p) in PARTS.iter().enumerate() {
            assert_eq!(p.index(), i);
        }
    }
}
