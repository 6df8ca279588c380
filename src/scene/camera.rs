//! The camera rig: a pinhole model with the OpenCV convention, and the four cameras.
//!
//! Camera frame (OpenCV): x right, y down in the image, z forward along the optical axis.
//! Pixel frame: u right, v down, origin at the top-left corner of the top-left pixel, so
//! pixel (i, j) covers [i, i+1) x [j, j+1) and its centre is (i + 0.5, j + 0.5). A point
//! `p_in_camera` projects to `u = fx x / z + cx`, `v = fy y / z + cy`.

use glam::{Mat3, Mat4, Vec2, Vec3, Vec4};

use crate::scene::Rect;

/// The planning camera's name.
pub const TOP: &str = "top";
/// The camera names in render order.
pub const CAMERA_NAMES: [&str; 4] = [TOP, "eval-1", "eval-2", "eval-3"];

/// Near and far planes of every camera, metres.
pub(crate) const NEAR_M: f32 = 0.05;
/// Far plane, metres.
pub(crate) const FAR_M: f32 = 3.0;

/// One camera's intrinsics and pose.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Camera {
    /// `top`, `eval-1`, `eval-2` or `eval-3`.
    pub name: String,
    /// Image width, pixels.
    pub width_px: u32,
    /// Image height, pixels.
    pub height_px: u32,
    /// Vertical field of view, degrees.
    pub(crate) fov_y_deg: f32,
    /// Intrinsic matrix K, row-major: `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]`, pixels.
    pub k: [[f32; 3]; 3],
    /// Pose: the camera frame (OpenCV convention) in the world frame, a row-major 4x4
    /// rigid transform taking `p_in_camera` to `p_in_world`.
    pub world_from_camera: [[f32; 4]; 4],
}

impl Camera {
    /// A camera at `eye_in_world` looking at `target_in_world`, with world +z as up (or
    /// `up_hint` when looking straight down).
    pub(crate) fn look_at(
        name: &str,
        size_px: u32,
        fov_y_deg: f32,
        eye_in_world: Vec3,
        target_in_world: Vec3,
        up_hint: Vec3,
    ) -> Camera {
        let z = (target_in_world - eye_in_world).normalize();
        let x = z.cross(up_hint).normalize();
        let y = z.cross(x);
        let world_from_camera = Mat4::from_cols(
            x.extend(0.0),
            y.extend(0.0),
            z.extend(0.0),
            eye_in_world.extend(1.0),
        );
        let f = 0.5 * size_px as f32 / (0.5 * fov_y_deg.to_radians()).tan();
        let c = 0.5 * size_px as f32;
        Camera {
            name: name.to_string(),
            width_px: size_px,
            height_px: size_px,
            fov_y_deg,
            k: [[f, 0.0, c], [0.0, f, c], [0.0, 0.0, 1.0]],
            world_from_camera: world_from_camera.transpose().to_cols_array_2d(),
        }
    }

    /// Pose as a matrix.
    pub(crate) fn world_from_camera(&self) -> Mat4 {
        Mat4::from_cols_array_2d(&self.world_from_camera).transpose()
    }

    /// Inverse pose.
    pub fn camera_from_world(&self) -> Mat4 {
        self.world_from_camera().inverse()
    }

    /// K as a matrix.
    pub(crate) fn k_matrix(&self) -> Mat3 {
        Mat3::from_cols_array_2d(&self.k).transpose()
    }

    /// Camera position in the world frame.
    pub fn eye_in_world(&self) -> Vec3 {
        self.world_from_camera().w_axis.truncate()
    }

    /// Projects a world point to pixel coordinates; `None` behind the camera.
    pub fn project(&self, p_in_world: Vec3) -> Option<Vec2> {
        let p = self.camera_from_world().transform_point3(p_in_world);
        if p.z <= 0.0 {
            return None;
        }
        let uvw = self.k_matrix() * p;
        Some(Vec2::new(uvw.x / uvw.z, uvw.y / uvw.z))
    }

    /// Where the ray through `uv_px` meets the horizontal plane `z = z_m`.
    pub fn unproject_to_plane(&self, uv_px: Vec2, z_m: f32) -> Option<Vec3> {
        self.rays().onto_plane(uv_px, z_m)
    }

    /// This camera's rays with its matrices inverted once, for a caller that unprojects
    /// many pixels (a region's outline and pixels): the same figures as
    /// [`Camera::unproject_to_plane`].
    pub(crate) fn rays(&self) -> Rays {
        let world_from_camera = self.world_from_camera();
        Rays {
            camera_from_pixel: self.k_matrix().inverse(),
            eye_in_world: world_from_camera.w_axis.truncate(),
            world_from_camera,
        }
    }

    /// `clip_from_world` for wgpu (NDC x, y in -1..1 with y up, depth 0..1), built from K
    /// so that rasterised pixels agree with [`Camera::project`].
    pub(crate) fn clip_from_world(&self) -> Mat4 {
        let (w, h) = (self.width_px as f32, self.height_px as f32);
        let [fx, cx, fy, cy] = [self.k[0][0], self.k[0][2], self.k[1][1], self.k[1][2]];
        let (n, f) = (NEAR_M, FAR_M);
        // Rows of clip_from_camera for the OpenCV camera frame.
        let clip_from_camera = Mat4::from_cols(
            Vec4::new(2.0 * fx / w, 0.0, 0.0, 0.0),
            Vec4::new(0.0, -2.0 * fy / h, 0.0, 0.0),
            Vec4::new(2.0 * cx / w - 1.0, 1.0 - 2.0 * cy / h, f / (f - n), 1.0),
            Vec4::new(0.0, 0.0, -f * n / (f - n), 0.0),
        );
        clip_from_camera * self.camera_from_world()
    }
}

/// A camera's rays: its intrinsics inverted and its pose, computed once (see
/// [`Camera::rays`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rays {
    /// K inverted: a pixel (u, v, 1) to a direction in the camera frame.
    camera_from_pixel: Mat3,
    world_from_camera: Mat4,
    eye_in_world: Vec3,
}

impl Rays {
    /// The ray through pixel coordinates `uv_px`: origin and unit direction, world frame.
    pub(crate) fn through(&self, uv_px: Vec2) -> (Vec3, Vec3) {
        let d_in_camera = self.camera_from_pixel * Vec3::new(uv_px.x, uv_px.y, 1.0);
        (
            self.eye_in_world,
            self.world_from_camera
                .transform_vector3(d_in_camera)
                .normalize(),
        )
    }

    /// Where the ray through `uv_px` meets the horizontal plane `z = z_m`.
    pub(crate) fn onto_plane(&self, uv_px: Vec2, z_m: f32) -> Option<Vec3> {
        let (o, d) = self.through(uv_px);
        if d.z.abs() < 1e-9 {
            return None;
        }
        let t = (z_m - o.z) / d.z;
        (t > 0.0).then(|| o + t * d)
    }
}

/// Vertical field of view of the top camera, degrees.
pub(crate) const TOP_FOV_Y_DEG: f32 = 35.0;
/// The top camera sees the effective workspace with this much table beside and beyond it,
/// metres.
pub(crate) const TOP_MARGIN_M: f32 = 0.02;
/// ... and this much on its near side, towards the robot: the table's near edge meets the
/// base about 14 mm past the workspace's, and the base stays out of view.
pub(crate) const TOP_NEAR_MARGIN_M: f32 = 0.01;
/// Elevation of the evaluation cameras above the table plane, degrees.
pub(crate) const EVAL_ELEVATION_DEG: f32 = 40.0;
/// Azimuths of the evaluation cameras, degrees from +x towards +y: 120 apart, none from
/// the robot's side (-y, 270), where the base and the arm would stand between the camera
/// and the workspace.
pub const EVAL_AZIMUTHS_DEG: [f32; 3] = [330.0, 90.0, 210.0];
/// Distance of the evaluation cameras from the workspace centre, metres, for the paper's
/// workspace (scaled with the workspace's larger side).
pub(crate) const EVAL_DISTANCE_M: f32 = 0.6;
/// The larger side of the paper's effective workspace the evaluation distance is for,
/// metres (about 0.46 m).
pub(crate) const EVAL_REFERENCE_SIDE_M: f32 = 0.45;
/// Vertical field of view of the evaluation cameras, degrees.
pub(crate) const EVAL_FOV_Y_DEG: f32 = 34.0;

/// Where the top camera's square view lies on the table plane: `(centre, half side)`. The
/// view covers the effective workspace with [`TOP_MARGIN_M`] beside it and
/// [`TOP_NEAR_MARGIN_M`] in front; the workspace is wider than deep, so the square reaches
/// past its far border (away from the robot, whose base stays out of view) by the
/// difference.
pub(crate) fn top_view_on_table(workspace: &Rect) -> (glam::Vec2, f32) {
    let [cx, cy] = workspace.centre_m().map(|v| v as f32);
    let [w, d] = workspace.size_m().map(|v| v as f32);
    let half = 0.5 * w.max(d) + TOP_MARGIN_M;
    let y0 = workspace.y_m[0] as f32 - TOP_NEAR_MARGIN_M;
    let centre_y = if w >= d { y0 + half } else { cy };
    (glam::Vec2::new(cx, centre_y), half)
}

/// Departures from the standard rig, for varied training images (all zero: the rig).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct RigJitter {
    /// Added to the top camera's vertical field of view, degrees.
    pub(crate) top_fov_deg: f32,
    /// Added to the top camera's position, metres (it still looks straight down).
    pub(crate) top_offset_m: [f32; 3],
    /// Added to each evaluation camera's azimuth, degrees.
    pub(crate) eval_azimuth_deg: [f32; 3],
    /// Added to each evaluation camera's elevation, degrees.
    pub(crate) eval_elevation_deg: [f32; 3],
    /// Each evaluation camera's distance, as a multiple of the standard one.
    pub(crate) eval_distance_scale: [f32; 3],
    /// Added to each evaluation camera's vertical field of view, degrees.
    pub(crate) eval_fov_deg: [f32; 3],
}

impl RigJitter {
    /// No departure.
    pub(crate) const NONE: RigJitter = RigJitter {
        top_fov_deg: 0.0,
        top_offset_m: [0.0; 3],
        eval_azimuth_deg: [0.0; 3],
        eval_elevation_deg: [0.0; 3],
        eval_distance_scale: [1.0; 3],
        eval_fov_deg: [0.0; 3],
    };
}

/// Where a renderer's four cameras stand, held by the renderer as it holds its lighting.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum CameraRig {
    /// The standard rig around each snapshot's effective workspace: the top camera and the
    /// three evaluation cameras.
    #[default]
    Standard,
    /// These four cameras whatever is drawn: a dataset sample's jittered poses, say.
    Fixed(Vec<Camera>),
}

impl CameraRig {
    /// The four cameras for an effective workspace at `size_px` x `size_px` (a fixed rig's
    /// own, whatever the workspace).
    pub(crate) fn cameras(&self, workspace: &Rect, size_px: u32) -> Vec<Camera> {
        match self {
            CameraRig::Standard => rig(workspace, size_px),
            CameraRig::Fixed(cameras) => cameras.clone(),
        }
    }
}

/// The four cameras for an effective workspace at `size_px` x `size_px`.
pub(crate) fn rig(workspace: &Rect, size_px: u32) -> Vec<Camera> {
    rig_jittered(workspace, size_px, &RigJitter::NONE)
}

/// The four cameras, each moved and its field of view changed as `jitter` says.
pub(crate) fn rig_jittered(workspace: &Rect, size_px: u32, jitter: &RigJitter) -> Vec<Camera> {
    let [cx, cy] = workspace.centre_m().map(|v| v as f32);
    let [w, d] = workspace.size_m().map(|v| v as f32);
    let (view_centre, half_view_m) = top_view_on_table(workspace);
    let height_m = half_view_m / (0.5 * TOP_FOV_Y_DEG.to_radians()).tan();
    let above = view_centre.extend(0.0);
    let offset = Vec3::from(jitter.top_offset_m);
    // Looking down with image up = world +y: the camera's y (image down) is world -y.
    let mut cams = vec![Camera::look_at(
        TOP,
        size_px,
        TOP_FOV_Y_DEG + jitter.top_fov_deg,
        above + Vec3::Z * height_m + offset,
        above + offset * Vec3::new(1.0, 1.0, 0.0),
        Vec3::Y,
    )];
    let centre = Vec3::new(cx, cy, 0.0);
    let scale = w.max(d) / EVAL_REFERENCE_SIDE_M;
    for (i, az) in EVAL_AZIMUTHS_DEG.iter().enumerate() {
        let az = (az + jitter.eval_azimuth_deg[i]).to_radians();
        let el = (EVAL_ELEVATION_DEG + jitter.eval_elevation_deg[i]).to_radians();
        let dir = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
        cams.push(Camera::look_at(
            CAMERA_NAMES[i + 1],
            size_px,
            EVAL_FOV_Y_DEG + jitter.eval_fov_deg[i],
            centre + dir * EVAL_DISTANCE_M * scale * jitter.eval_distance_scale[i],
            centre,
            Vec3::Z,
        ));
    }
    cams
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper_workspace() -> Rect {
        crate::scene::Scene::new("t", Vec::new())
            .effective_workspace()
            .unwrap()
    }

    #[test]
    fn top_camera_sees_the_workspace_with_a_margin_from_its_near_edge() {
        let ws = paper_workspace();
        let cams = rig(&ws, 128);
        let top = &cams[0];
        // +x is right, +y is up in the image; every corner inside, the near edge 1 cm from
        // the image's bottom and the sides 2 cm from its sides.
        let px_per_m = 128.0 / (2.0 * top_view_on_table(&ws).1);
        for (x, y) in [(ws.x_m[0], ws.y_m[0]), (ws.x_m[1], ws.y_m[1])] {
            let uv = top.project(Vec3::new(x as f32, y as f32, 0.0)).unwrap();
            assert!(
                uv.x > 0.0 && uv.x < 128.0 && uv.y > 0.0 && uv.y < 128.0,
                "{uv}"
            );
        }
        let near = top.project(Vec3::new(0.0, ws.y_m[0] as f32, 0.0)).unwrap();
        assert!(
            (128.0 - near.y - TOP_NEAR_MARGIN_M * px_per_m).abs() < 0.01,
            "{near}"
        );
        let right = top.project(Vec3::new(ws.x_m[1] as f32, 0.0, 0.0)).unwrap();
        assert!(
            (128.0 - right.x - TOP_MARGIN_M * px_per_m).abs() < 0.01,
            "{right}"
        );
    }

    #[test]
    fn unprojection_inverts_projection() {
        for cam in rig(&paper_workspace(), 200) {
            let p = Vec3::new(0.03, -0.07, 0.019);
            let uv = cam.project(p).unwrap();
            let back = cam.unproject_to_plane(uv, 0.019).unwrap();
            assert!(back.distance(p) < 1e-4, "{}: {back} vs {p}", cam.name);
        }
    }

    #[test]
    fn eval_cameras_look_down_at_forty_degrees_from_three_sides() {
        let cams = rig(&paper_workspace(), 128);
        for cam in &cams[1..] {
            let (_, d) = cam.rays().through(Vec2::splat(64.0));
            let elevation = (-d.z).asin().to_degrees();
            assert!((elevation - 40.0).abs() < 0.01, "{}", cam.name);
            // None looks from the robot's side.
            assert!(cam.eye_in_world().y > -0.3, "{}", cam.name);
        }
    }

    #[test]
    fn clip_matrix_agrees_with_k() {
        for cam in rig(&paper_workspace(), 96) {
            let p = Vec3::new(-0.05, 0.08, 0.01);
            let clip = cam.clip_from_world() * p.extend(1.0);
            let ndc = clip.truncate() / clip.w;
            let u = (ndc.x + 1.0) * 0.5 * 96.0;
            let v = (1.0 - ndc.y) * 0.5 * 96.0;
            let uv = cam.project(p).unwrap();
            assert!((Vec2::new(u, v) - uv).length() < 1e-3, "{}", cam.name);
            assert!((0.0..=1.0).contains(&ndc.z));
        }
    }
}
