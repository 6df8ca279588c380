//! Each annotation's 6D pose in its camera's frame, as the BOP format writes it, and the
//! pixel coordinates of its 3D box's corners: what pose estimators train on.

use glam::{Mat3, Mat4, Vec3};

use crate::scene::camera::Camera;
use crate::scene::snapshot::BrickPose;

/// The corners of a brick's box (studs included) in its own frame, metres: x and y
/// +-half its size, z from its bottom (-half its height) to its studs' tops.
pub(crate) fn box_corners_in_brick(size_m: Vec3) -> [Vec3; 8] {
    let (hx, hy) = (0.5 * size_m.x, 0.5 * size_m.y);
    let (z0, z1) = (
        -0.5 * size_m.z,
        (0.5 + crate::render::mesh::STUD_HEIGHT) * size_m.z,
    );
    std::array::from_fn(|i| {
        Vec3::new(
            if i & 1 == 0 { -hx } else { hx },
            if i & 2 == 0 { -hy } else { hy },
            if i & 4 == 0 { z0 } else { z1 },
        )
    })
}

/// `cam_R_m2c` (the rotation from the brick's frame to the camera's, row-major, to 1e-6),
/// `cam_t_m2c` (the brick's box centre in the camera frame, millimetres, to 0.01 mm) and
/// `box_corners_px` (the corners of [`box_corners_in_brick`] through K, pixels, to 0.001;
/// `None` for a corner behind the camera) of brick `b` of `size_m` seen by `camera`.
pub(crate) fn pose_in_camera(camera: &Camera, b: &BrickPose, size_m: Vec3) -> serde_json::Value {
    let camera_from_brick = camera.camera_from_world()
        * Mat4::from_rotation_translation(b.world_from_brick, b.p_in_world);
    let r = Mat3::from_mat4(camera_from_brick);
    let round = |v: f32, per: f64| (f64::from(v) * per).round() / per;
    let rows: Vec<f64> = [r.row(0), r.row(1), r.row(2)]
        .iter()
        .flat_map(|row| [row.x, row.y, row.z])
        .map(|v| round(v, 1e6))
        .collect();
    let t = camera_from_brick.w_axis.truncate() * 1000.0;
    let k = camera.k_matrix();
    let corners: Vec<Option<[f64; 2]>> = box_corners_in_brick(size_m)
        .iter()
        .map(|&p| {
            let c = camera_from_brick.transform_point3(p);
            (c.z > 0.0).then(|| {
                let uvw = k * c;
                [round(uvw.x / uvw.z, 1e3), round(uvw.y / uvw.z, 1e3)]
            })
        })
        .collect();
    serde_json::json!({
        "cam_R_m2c": rows,
        "cam_t_m2c": [round(t.x, 100.0), round(t.y, 100.0), round(t.z, 100.0)],
        "box_corners_px": corners,
    })
}
