//! Surface normals and object coordinates per pixel (`--normals`, `--nocs`), from each
//! view's depth (exact, before it is rounded into its PNG) and the bricks' poses: each
//! pixel's point, back-projected through K at its centre, is moved into the frame of the
//! brick its ID names and read against the brick's mesh, the box and its studs.
//!
//! - Normals, in the camera frame (OpenCV: x right, y down, z forward), of the bricks and
//!   the table: a box face's normal, a stud's top (+z) or its side (radial, through the
//!   mesh's scaling). Background and robot pixels carry none.
//! - Object coordinates, as NOCS does: each brick pixel's point in its brick's own frame,
//!   normalised by its box (studs included) to 0-1 on each axis: `x / size_x + 0.5`,
//!   `y / size_y + 0.5`, `(z + height / 2) / (height (1 + stud height))`.
//!
//! Both are written as 16-bit RGB PNGs: a normal as `(n + 1) / 2`, a coordinate as is,
//! scaled to 0-65535; pixels with none are 0 in every channel (the ID image tells them).

use glam::{Mat3, Mat4, Vec2, Vec3};

use crate::render::mesh::STUD_HEIGHT;
use crate::render::{View, ID_FIRST_BRICK, ID_TABLE};
use crate::scene::snapshot::Snapshot;

/// How far above the box's top a point is on a stud rather than the box, metres.
const ON_STUD_M: f32 = 0.0003;

/// Per pixel, the surface normal in the camera frame and the object coordinates (each
/// `None` where there is none).
pub(crate) fn normals_and_coordinates(
    view: &View,
    snapshot: &Snapshot,
) -> (Vec<Option<Vec3>>, Vec<Option<Vec3>>) {
    let cam = &view.camera;
    let (w, n) = (cam.width_px as usize, view.ids.len());
    let camera_from_world = cam.camera_from_world();
    let k_inv = cam.k_matrix().inverse();
    let table_normal = Mat3::from_mat4(camera_from_world) * Vec3::Z;
    // Each brick's camera_from_brick and brick_from_camera, by index.
    let poses: Vec<Option<(Mat4, Mat4, Vec3)>> = {
        let count = snapshot
            .bricks
            .iter()
            .map(|b| b.index + 1)
            .max()
            .unwrap_or(0);
        let mut v = vec![None; count];
        for b in &snapshot.bricks {
            let camera_from_brick = camera_from_world
                * Mat4::from_rotation_translation(b.world_from_brick, b.p_in_world);
            v[b.index] = Some((
                camera_from_brick,
                camera_from_brick.inverse(),
                b.size_or(snapshot.brick_size_m),
            ));
        }
        v
    };
    let (mut normals, mut coords) = (vec![None; n], vec![None; n]);
    for i in 0..n {
        let (id, depth) = (view.ids[i], view.depth_m[i]);
        if depth <= 0.0 {
            continue;
        }
        if id == ID_TABLE {
            normals[i] = Some(table_normal);
            continue;
        }
        let Some(&Some((camera_from_brick, brick_from_camera, size))) = id
            .checked_sub(ID_FIRST_BRICK)
            .and_then(|b| poses.get(b as usize))
        else {
            continue; // Background or the robot.
        };
        let uv = Vec3::new((i % w) as f32 + 0.5, (i / w) as f32 + 0.5, 1.0);
        let p_in_camera = k_inv * uv * (depth / (k_inv * uv).z);
        let p = brick_from_camera.transform_point3(p_in_camera);
        let n_in_brick = normal_in_brick(p, size);
        normals[i] = Some(
            Mat3::from_mat4(camera_from_brick)
                .mul_vec3(n_in_brick)
                .normalize(),
        );
        let height = size.z * (1.0 + STUD_HEIGHT);
        coords[i] = Some(Vec3::new(
            p.x / size.x + 0.5,
            p.y / size.y + 0.5,
            (p.z + 0.5 * size.z) / height,
        ));
    }
    (normals, coords)
}

/// The outward normal of the brick mesh (box and studs, the unit 2x2 brick scaled by
/// `size`) at `p`, a point on it in the brick's frame.
fn normal_in_brick(p: Vec3, size: Vec3) -> Vec3 {
    let top = 0.5 * size.z;
    if p.z > top + ON_STUD_M {
        // On a stud: its top, or its side (radial in the unit brick, scaled).
        if p.z > top + STUD_HEIGHT * size.z - ON_STUD_M {
            return Vec3::Z;
        }
        let unit = Vec2::new(p.x / size.x, p.y / size.y);
        let centre = Vec2::new(0.25f32.copysign(unit.x), 0.25f32.copysign(unit.y));
        let radial = unit - centre;
        return Vec3::new(radial.x / size.x, radial.y / size.y, 0.0).normalize_or_zero();
    }
    // On the box: the face whose plane it is nearest, relative to the half sizes.
    let rel = Vec3::new(
        p.x.abs() / (0.5 * size.x),
        p.y.abs() / (0.5 * size.y),
        p.z.abs() / (0.5 * size.z),
    );
    if rel.x >= rel.y && rel.x >= rel.z {
        Vec3::X * p.x.signum()
    } else if rel.y >= rel.z {
        Vec3::Y * p.y.signum()
    } else {
        Vec3::Z * p.z.signum()
    }
}

/// A 16-bit RGB PNG of `values` (`w` x `h`), each channel `map`ped to 0-1 then scaled to
/// 0-65535; `None` is 0.
pub(crate) fn rgb16_png(
    values: &[Option<Vec3>],
    w: u32,
    h: u32,
    map: impl Fn(Vec3) -> Vec3,
) -> Result<Vec<u8>, image::ImageError> {
    let data: Vec<u16> = values
        .iter()
        .flat_map(|v| {
            v.map_or([0; 3], |v| {
                map(v)
                    .to_array()
                    .map(|c| (c.clamp(0.0, 1.0) * 65535.0).round() as u16)
            })
        })
        .collect();
    let img: image::ImageBuffer<image::Rgb<u16>, Vec<u16>> =
        image::ImageBuffer::from_raw(w, h, data).ok_or(image::ImageError::Parameter(
            image::error::ParameterError::from_kind(
                image::error::ParameterErrorKind::DimensionMismatch,
            ),
        ))?;
    crate::render::files::encode(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_of_the_box_faces_and_the_studs() {
        let size = Vec3::new(0.032, 0.032, 0.019);
        assert_eq!(normal_in_brick(Vec3::new(0.016, 0.001, 0.0), size), Vec3::X);
        assert_eq!(
            normal_in_brick(Vec3::new(0.0, -0.016, 0.002), size),
            -Vec3::Y
        );
        assert_eq!(
            normal_in_brick(Vec3::new(0.001, 0.0, 0.0095), size),
            Vec3::Z
        );
        // A stud's top, and its side facing +x (stud centre at x = 8 mm).
        let stud_top = 0.0095 + STUD_HEIGHT * 0.019;
        assert_eq!(
            normal_in_brick(Vec3::new(0.008, 0.008, stud_top), size),
            Vec3::Z
        );
        let side = normal_in_brick(Vec3::new(0.008 + 0.0047, 0.008, 0.0095 + 0.002), size);
        assert!((side - Vec3::X).length() < 1e-5, "{side}");
    }
}
