//! The robot as a URDF: the youBot this program simulates, written from the model in this
//! module's parent (the one source of truth), so that other tools (PyBullet, rerun, ROS)
//! load the same robot: its links, joints with limits and speeds, the collision shapes the
//! physics uses (also its visual shapes, coloured as drawn), and where it stands.
//!
//! The tree: `world` (the scene's frame) -> `base_link` (fixed, the placement) ->
//! `arm_link_0` (fixed, the mount) -> `arm_link_1` ... `arm_link_5` (the five revolute
//! joints of [`super::JOINTS`]) -> `gripper_palm_link` (fixed, link 5's frame) -> the two
//! fingers (fixed: the gripper stays closed and pushes) and `gripper_tcp` (fixed, the tool
//! centre point, no geometry). [`urdf_link_frames`] gives every link's frame from the model,
//! so a URDF reader's forward kinematics can be compared with ours link by link.
//!
//! Colours are the drawn ones in sRGB. Masses are the description's for the arm links; the base's (20 kg) and the gripper's are
//! KUKA's figures rounded, stated approximations; inertias are those of the collision shapes
//! as solids of that mass. Efforts are not modelled (the arm moves kinematically) and are
//! written as 0.

use std::fmt::Write as _;

use glam::{DAffine3, DQuat, DVec3};

use super::{
    JointAngles, Part, Placement, Shape, Youbot, FINGER_ROOT_IN_PALM_M, FINGER_Y_M, JOINTS,
    MOUNT_IN_BASE_M, TCP_IN_PALM_M,
};

/// The robot's name in the URDF.
pub(crate) const ROBOT_NAME: &str = "youbot";

/// Mass of each part, kilograms: the arm links' from the description, the others rounded
/// figures (the base 20 kg, the palm 0.2 kg, a finger 0.01 kg).
pub(crate) fn mass_kg(part: Part) -> f64 {
    match part {
        Part::Base => 20.0,
        Part::ArmLink(0) => 0.961,
        Part::ArmLink(1) => 1.390,
        Part::ArmLink(2) => 1.318,
        Part::ArmLink(3) => 0.821,
        Part::ArmLink(4) => 0.769,
        Part::ArmLink(_) => 0.687,
        Part::Palm => 0.2,
        Part::FingerLeft | Part::FingerRight => 0.01,
    }
}

/// A finger's link frame in the palm frame: at its root, axes the palm's.
fn palm_from_finger(part: Part) -> DVec3 {
    let y = if part == Part::FingerLeft {
        FINGER_Y_M
    } else {
        -FINGER_Y_M
    };
    DVec3::new(FINGER_ROOT_IN_PALM_M[0], y, FINGER_ROOT_IN_PALM_M[2])
}

/// The URDF link a part is, and its shape's pose in that link's frame.
pub(crate) fn part_in_link(part: Part) -> (Shape, DVec3, DQuat) {
    let (shape, offset, rotation) = part.shape();
    match part {
        // The fingers' link frames sit at their roots; their shapes' offsets are given in
        // the palm's frame.
        Part::FingerLeft | Part::FingerRight => (shape, offset - palm_from_finger(part), rotation),
        _ => (shape, offset, rotation),
    }
}

/// Every link of the URDF with its parent link (`world`, the root, has none), in the order
/// of [`urdf_link_frames`]: parents before their children.
pub const LINK_PARENTS: [(&str, Option<&str>); 12] = [
    ("world", None),
    ("base_link", Some("world")),
    ("arm_link_0", Some("base_link")),
    ("arm_link_1", Some("arm_link_0")),
    ("arm_link_2", Some("arm_link_1")),
    ("arm_link_3", Some("arm_link_2")),
    ("arm_link_4", Some("arm_link_3")),
    ("arm_link_5", Some("arm_link_4")),
    ("gripper_palm_link", Some("arm_link_5")),
    ("gripper_finger_link_l", Some("gripper_palm_link")),
    ("gripper_finger_link_r", Some("gripper_palm_link")),
    ("gripper_tcp", Some("gripper_palm_link")),
];

/// Every link of the URDF (the empty `world` and `gripper_tcp` included) with its frame in
/// the world at joint angles `q`, from the model: what a URDF reader's forward kinematics
/// must give.
pub fn urdf_link_frames(robot: &Youbot, q: &JointAngles) -> Vec<(&'static str, DAffine3)> {
    let frames = robot.link_frames(q);
    let palm = frames[7];
    let mut out = vec![("world", DAffine3::IDENTITY), ("base_link", frames[0])];
    for k in 0..6 {
        out.push((Part::ArmLink(k as u8).name(), frames[1 + k]));
    }
    out.push((Part::Palm.name(), palm));
    for finger in [Part::FingerLeft, Part::FingerRight] {
        out.push((
            finger.name(),
            palm * DAffine3::from_translation(palm_from_finger(finger)),
        ));
    }
    out.push((
        "gripper_tcp",
        palm * DAffine3::from_translation(DVec3::from(TCP_IN_PALM_M)),
    ));
    out
}

/// `rpy` (roll, pitch, yaw about fixed x, y, z) of a rotation, the inverse of the parent
/// module's `R = Rz(yaw) Ry(pitch) Rx(roll)`.
fn rpy_of(q: DQuat) -> [f64; 3] {
    let (yaw, pitch, roll) = q.to_euler(glam::EulerRot::ZYX);
    [roll, pitch, yaw]
}

/// Three numbers as URDF writes them (no negative zero).
fn triple(v: [f64; 3]) -> String {
    let v = v.map(|x| x + 0.0);
    format!("{} {} {}", v[0], v[1], v[2])
}

/// A linear RGB channel as sRGB, to three decimals for the file.
fn srgb(linear: f32) -> f32 {
    (super::srgb_from_linear(linear) * 1000.0).round() / 1000.0
}

fn origin(xyz: DVec3, rotation: DQuat) -> String {
    format!(
        r#"<origin xyz="{}" rpy="{}"/>"#,
        triple(xyz.to_array()),
        triple(rpy_of(rotation))
    )
}

fn geometry(shape: &Shape) -> String {
    match *shape {
        Shape::Box { half_m } => format!(r#"<box size="{}"/>"#, triple(half_m.map(|h| 2.0 * h))),
        Shape::Cylinder {
            radius_m,
            half_length_m,
        } => format!(
            r#"<cylinder radius="{radius_m}" length="{}"/>"#,
            2.0 * half_length_m
        ),
    }
}

/// The diagonal of a solid shape's inertia about its centre, kg m^2.
fn inertia_diagonal(shape: &Shape, mass_kg: f64) -> [f64; 3] {
    match *shape {
        Shape::Box { half_m } => {
            let [x, y, z] = half_m.map(|h| 4.0 * h * h);
            [
                mass_kg * (y + z) / 12.0,
                mass_kg * (x + z) / 12.0,
                mass_kg * (x + y) / 12.0,
            ]
        }
        Shape::Cylinder {
            radius_m,
            half_length_m,
        } => {
            let r2 = radius_m * radius_m;
            let h2 = 4.0 * half_length_m * half_length_m;
            let side = mass_kg * (3.0 * r2 + h2) / 12.0;
            [side, side, 0.5 * mass_kg * r2]
        }
    }
}

fn material_name(part: Part) -> &'static str {
    match part {
        Part::Base => "base_grey",
        Part::ArmLink(_) => "kuka_orange",
        _ => "gripper_black",
    }
}

fn write_link(u: &mut String, part: Part) {
    let (shape, offset, rotation) = part_in_link(part);
    let at = origin(offset, rotation);
    let geometry = geometry(&shape);
    let mass = mass_kg(part);
    let [ixx, iyy, izz] = inertia_diagonal(&shape, mass);
    let _ = writeln!(u, r#"  <link name="{}">"#, part.name());
    let _ = writeln!(
        u,
        r#"    <inertial>{at}<mass value="{mass}"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/></inertial>"#
    );
    let _ = writeln!(
        u,
        r#"    <visual>{at}<geometry>{geometry}</geometry><material name="{}"/></visual>"#,
        material_name(part)
    );
    let _ = writeln!(
        u,
        r#"    <collision>{at}<geometry>{geometry}</geometry></collision>"#
    );
    let _ = writeln!(u, "  </link>");
}

fn write_fixed(u: &mut String, name: &str, parent: &str, child: &str, pose: DAffine3) {
    let (_, rotation, translation) = pose.to_scale_rotation_translation();
    let _ = writeln!(
        u,
        r#"  <joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/>{}</joint>"#,
        origin(translation, rotation)
    );
}

/// The URDF of the robot standing at `placement` (the scene's world frame is the `world`
/// link).
pub fn to_urdf(placement: Placement) -> String {
    let robot = Youbot::new(placement);
    let mut u = String::new();
    let _ = writeln!(u, r#"<?xml version="1.0"?>"#);
    let _ = writeln!(
        u,
        "<!-- The KUKA youBot as `isolate` simulates it (written by the urdf option of `isolate robot`): \
         the arm's joint table, limits and speeds, the collision shapes its physics uses \
         (also drawn), the gripper closed (fixed fingers). Base at ({}, {}) facing +y, mount \
         plane {} m above the table top (world z = 0). Efforts are not modelled (0). -->",
        placement.base_in_world_m[0], placement.base_in_world_m[1], placement.mount_height_m
    );
    let _ = writeln!(u, r#"<robot name="{ROBOT_NAME}">"#);
    for part in [Part::Base, Part::ArmLink(0), Part::Palm] {
        let c = part.colour().map(srgb);
        let _ = writeln!(
            u,
            r#"  <material name="{}"><color rgba="{} {} {} 1"/></material>"#,
            material_name(part),
            c[0],
            c[1],
            c[2]
        );
    }
    let _ = writeln!(u, r#"  <link name="world"/>"#);
    for part in super::PARTS {
        write_link(&mut u, part);
    }
    let _ = writeln!(
        u,
        r#"  <link name="gripper_tcp"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.001"/><inertia ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"/></inertial></link>"#
    );
    write_fixed(
        &mut u,
        "world_to_base",
        "world",
        "base_link",
        robot.world_from_base(),
    );
    write_fixed(
        &mut u,
        "arm_joint_0",
        "base_link",
        "arm_link_0",
        DAffine3::from_translation(MOUNT_IN_BASE_M.into()),
    );
    for (k, j) in JOINTS.iter().enumerate() {
        let _ = writeln!(
            u,
            r#"  <joint name="{}" type="revolute"><parent link="arm_link_{k}"/><child link="arm_link_{}"/><origin xyz="{}" rpy="{}"/><axis xyz="{}"/><limit lower="{}" upper="{}" velocity="{}" effort="0"/></joint>"#,
            j.name,
            k + 1,
            triple(j.origin_xyz_m),
            triple(j.origin_rpy_rad),
            triple(j.axis),
            j.limits_rad[0],
            j.limits_rad[1],
            j.max_speed_rad_per_s
        );
    }
    write_fixed(
        &mut u,
        "gripper_palm_joint",
        "arm_link_5",
        Part::Palm.name(),
        DAffine3::IDENTITY,
    );
    for (name, finger) in [
        ("gripper_finger_joint_l", Part::FingerLeft),
        ("gripper_finger_joint_r", Part::FingerRight),
    ] {
        write_fixed(
            &mut u,
            name,
            Part::Palm.name(),
            finger.name(),
            DAffine3::from_translation(palm_from_finger(finger)),
        );
    }
    write_fixed(
        &mut u,
        "gripper_tcp_joint",
        Part::Palm.name(),
        "gripper_tcp",
        DAffine3::from_translation(DVec3::from(TCP_IN_PALM_M)),
    );
    let _ = writeln!(u, "</robot>");
    u
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_round_trips_through_the_models_convention() {
        for r in [
            [0.3, -0.2, 1.1],
            [0.0, -1.1344640137963142, 0.0],
            [0.0, 0.0, 2.9],
        ] {
            let q = super::super::rpy(r);
            let back = super::super::rpy(rpy_of(q));
            assert!((q.dot(back).abs() - 1.0).abs() < 1e-12, "{r:?}: {q} {back}");
        }
    }

    #[test]
    fn every_part_is_a_link_and_every_link_has_a_frame() {
        let urdf = to_urdf(Placement::PAPER);
        let frames = urdf_link_frames(&Youbot::new(Placement::PAPER), &super::super::CANDLE);
        for (name, _) in &frames {
            assert!(urdf.contains(&format!(r#"<link name="{name}""#)), "{name}");
        }
        assert_eq!(frames.len(), super::super::PARTS.len() + 2);
        // A finger's shape sits where the model puts it.
        let robot = Youbot::new(Placement::PAPER);
        let poses = robot.part_poses(&super::super::CANDLE);
        for finger in [Part::FingerLeft, Part::FingerRight] {
            let (_, offset, _) = part_in_link(finger);
            let (_, frame) = frames
                .iter()
                .find(|(n, _)| *n == finger.name())
                .copied()
                .unwrap_or(("", DAffine3::IDENTITY));
            let want = poses[finger.index()].world_from_shape.translation;
            assert!((frame.transform_point3(offset) - want).length() < 1e-12);
        }
    }
}
