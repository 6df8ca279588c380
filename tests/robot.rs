//! The robot's URDF (`isolate robot --urdf`) against the program's model: read back with
//! `urdf-rs` (joints, limits, speeds, shapes, and forward kinematics computed from the file
//! alone), and loaded in PyBullet, whose forward kinematics must agree with ours.

use std::collections::HashMap;

use glam::{DAffine3, DQuat, DVec3};
use isolate::robot::urdf::{to_urdf, urdf_link_frames};
use isolate::robot::{JointAngles, Placement, Shape, Youbot, JOINTS, PARTS};
use rand::{Rng, SeedableRng};

use crate::util::{isolate, text};

fn rpy(r: &[f64; 3]) -> DQuat {
    DQuat::from_rotation_z(r[2]) * DQuat::from_rotation_y(r[1]) * DQuat::from_rotation_x(r[0])
}

fn pose(p: &urdf_rs::Pose) -> DAffine3 {
    DAffine3::from_rotation_translation(rpy(&p.rpy.0), DVec3::from(p.xyz.0))
}

/// Random joint angles inside the limits.
fn random_q(rng: &mut impl Rng) -> JointAngles {
    JointAngles(std::array::from_fn(|k| {
        let [lo, hi] = JOINTS[k].limits_rad;
        rng.gen_range(lo..=hi)
    }))
}

/// Every link's frame in the world from the URDF alone: the tree walked from `world`.
fn frames_from_urdf(robot: &urdf_rs::Robot, q: &JointAngles) -> HashMap<String, DAffine3> {
    let mut frames = HashMap::from([("world".to_string(), DAffine3::IDENTITY)]);
    while frames.len() < robot.links.len() {
        let before = frames.len();
        for j in &robot.joints {
            let Some(parent) = frames.get(&j.parent.link).copied() else {
                continue;
            };
            let motion = match j.joint_type {
                urdf_rs::JointType::Fixed => DAffine3::IDENTITY,
                urdf_rs::JointType::Revolute => {
                    let k = JOINTS.iter().position(|m| m.name == j.name).unwrap();
                    DAffine3::from_axis_angle(DVec3::from(j.axis.xyz.0), q.0[k])
                }
                ref other => panic!("{}: unexpected joint type {other:?}", j.name),
            };
            frames.insert(j.child.link.clone(), parent * pose(&j.origin) * motion);
        }
        assert!(frames.len() > before, "links not reached from world");
    }
    frames
}

fn close(a: &DAffine3, b: &DAffine3, tol_m: f64, tol_rad: f64) -> bool {
    let (_, ra, ta) = a.to_scale_rotation_translation();
    let (_, rb, tb) = b.to_scale_rotation_translation();
    let d = ra.inverse() * rb;
    let angle_rad = 2.0 * d.xyz().length().atan2(d.w.abs());
    (ta - tb).length() <= tol_m && angle_rad <= tol_rad
}

#[test]
fn the_urdf_read_back_with_urdf_rs_is_the_programs_robot() {
    let dir = tempfile::tempdir().unwrap();
    let out = isolate(dir.path(), &["robot", "--urdf", "youbot.urdf"]);
    assert!(out.status.success(), "{:?}", text(&out));
    let again = isolate(dir.path(), &["robot", "--urdf", "youbot.urdf"]);
    assert_eq!(again.status.code(), Some(2));
    assert!(text(&again).1.contains("--force"), "{:?}", text(&again));
    let written = std::fs::read_to_string(dir.path().join("youbot.urdf")).unwrap();
    assert_eq!(written, to_urdf(Placement::PAPER));
    let urdf = urdf_rs::read_from_string(&written).unwrap();
    // The joints: names, origins, axes, limits and speeds as the model has them.
    for m in &JOINTS {
        let j = urdf.joints.iter().find(|j| j.name == m.name).unwrap();
        assert_eq!(j.joint_type, urdf_rs::JointType::Revolute, "{}", m.name);
        assert_eq!(j.origin.xyz.0, m.origin_xyz_m, "{}", m.name);
        assert_eq!(j.origin.rpy.0, m.origin_rpy_rad, "{}", m.name);
        assert_eq!(j.axis.xyz.0, m.axis, "{}", m.name);
        assert_eq!([j.limit.lower, j.limit.upper], m.limits_rad, "{}", m.name);
        assert_eq!(j.limit.velocity, m.max_speed_rad_per_s, "{}", m.name);
    }
    // Forward kinematics from the file alone agree with the model, links and shapes.
    let robot = Youbot::new(Placement::PAPER);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(21);
    for _ in 0..200 {
        let q = random_q(&mut rng);
        let from_file = frames_from_urdf(&urdf, &q);
        for (name, ours) in urdf_link_frames(&robot, &q) {
            assert!(
                close(&from_file[name], &ours, 1e-12, 1e-9),
                "{name} at {q:?}"
            );
        }
        for pose in robot.part_poses(&q) {
            let link = urdf
                .links
                .iter()
                .find(|l| l.name == pose.part.name())
                .unwrap();
            assert_eq!(link.collision.len(), 1, "{}", link.name);
            let c = &link.collision[0];
            let shape_in_world = from_file[&link.name] * self::pose(&c.origin);
            assert!(
                close(&shape_in_world, &pose.world_from_shape, 1e-12, 1e-9),
                "{}",
                link.name
            );
            match (&c.geometry, pose.shape) {
                (urdf_rs::Geometry::Box { size }, Shape::Box { half_m }) => {
                    assert_eq!(size.0, half_m.map(|h| 2.0 * h), "{}", link.name)
                }
                (
                    urdf_rs::Geometry::Cylinder { radius, length },
                    Shape::Cylinder {
                        radius_m,
                        half_length_m,
                    },
                ) => assert_eq!([*radius, *length], [radius_m, 2.0 * half_length_m]),
                other => panic!("{}: {other:?}", link.name),
            }
            assert_eq!(link.visual.len(), 1, "{}", link.name);
        }
    }
    assert_eq!(urdf.links.len(), PARTS.len() + 2);
    // The tree the recordings draw is the file's: every link's parent as its joints say.
    let mut parents: Vec<(String, Option<String>)> = urdf
        .links
        .iter()
        .map(|l| {
            let parent = urdf.joints.iter().find(|j| j.child.link == l.name);
            (l.name.clone(), parent.map(|j| j.parent.link.clone()))
        })
        .collect();
    let mut expected: Vec<(String, Option<String>)> = isolate::robot::urdf::LINK_PARENTS
        .iter()
        .map(|(c, p)| (c.to_string(), p.map(str::to_string)))
        .collect();
    parents.sort();
    expected.sort();
    assert_eq!(parents, expected);
}

/// PyBullet loads the URDF, and its forward kinematics over 1,000 random in-limit joint
/// vectors put every link within 0.1 mm and 0.01 rad of ours.
#[test]
#[cfg_attr(isolate_skip_pybullet, ignore = "needs pybullet")]
fn pybullets_forward_kinematics_of_the_urdf_agree_with_ours() {
    let python = crate::gate::python_with("pybullet", "ISOLATE_PYBULLET");
    let dir = tempfile::tempdir().unwrap();
    // Another placement than the paper's, so that the base's pose is checked too.
    let placement = Placement {
        base_in_world_m: [0.05, -0.45],
        mount_height_m: 0.12,
    };
    let urdf = dir.path().join("youbot.urdf");
    std::fs::write(&urdf, to_urdf(placement)).unwrap();
    let robot = Youbot::new(placement);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000);
    let samples: Vec<serde_json::Value> = (0..1000)
        .map(|_| {
            let q = random_q(&mut rng);
            let links: serde_json::Map<String, serde_json::Value> = urdf_link_frames(&robot, &q)
                .into_iter()
                .map(|(name, f)| {
                    let (_, r, t) = f.to_scale_rotation_translation();
                    (
                        name.to_string(),
                        serde_json::json!([t.x, t.y, t.z, r.x, r.y, r.z, r.w]),
                    )
                })
                .collect();
            serde_json::json!({"q": q.0, "links": links})
        })
        .collect();
    let spec = dir.path().join("samples.json");
    std::fs::write(
        &spec,
        serde_json::to_string(&serde_json::json!({
            "urdf": urdf,
            "tolerance_m": 1e-4,
            "tolerance_rad": 0.01,
            "samples": samples,
        }))
        .unwrap(),
    )
    .unwrap();
    let out = std::process::Command::new(python)
        .arg(crate::util::root().join("tests/urdf_check.py"))
        .arg(&spec)
        .output()
        .unwrap();
    let (v, stdout) = crate::util::checker_json(&out);
    assert_eq!(v["samples"], 1000, "{stdout}");
    assert!(
        v["links_checked"].as_u64().unwrap() >= 1000 * 11,
        "{stdout}"
    );
    eprintln!("PyBullet against ours: {v}");
}
