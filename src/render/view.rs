//! What a camera saw: colour, instance IDs and depth, and the IDs' meaning.

use crate::scene::camera::Camera;

/// Instance ID of pixels where nothing was drawn.
pub const ID_BACKGROUND: u32 = 0;
/// Instance ID of the table.
pub const ID_TABLE: u32 = 1;
/// Instance ID of brick `i` is `ID_FIRST_BRICK + i`.
pub const ID_FIRST_BRICK: u32 = 2;
/// Instance ID of the robot's part `i` (in [`crate::robot::PARTS`] order) is
/// `ID_ROBOT_FIRST + i`: 65280 and up, so that IDs still fit the 16-bit ID images.
pub const ID_ROBOT_FIRST: u32 = 0xFF00;

/// Whether an instance ID is one of the robot's parts.
pub fn is_robot_id(id: u32) -> bool {
    (ID_ROBOT_FIRST..ID_ROBOT_FIRST + crate::robot::PARTS.len() as u32).contains(&id)
}

/// One camera's images, without row padding.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    /// The camera.
    pub camera: Camera,
    /// RGBA8, row-major from the top-left, gamma-encoded.
    pub colour_rgba8: Vec<u8>,
    /// Instance ID per pixel: 0 background, 1 table, 2 + brick index, [`ID_ROBOT_FIRST`] +
    /// part index.
    pub ids: Vec<u32>,
    /// Depth along the optical axis in metres; 0 where nothing was drawn.
    pub depth_m: Vec<f32>,
}

impl View {
    /// The instance ID at pixel (x, y).
    pub fn id_at(&self, x: u32, y: u32) -> u32 {
        self.ids[(y * self.camera.width_px + x) as usize]
    }

    /// Pixels showing brick `index`.
    pub fn brick_pixels(&self, index: usize) -> usize {
        let id = ID_FIRST_BRICK + index as u32;
        self.ids.iter().filter(|&&i| i == id).count()
    }
}

/// The four views of one frame, in [`CAMERA_NAMES`](crate::scene::camera::CAMERA_NAMES) order.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewSet {
    /// `top`, `eval-1`, `eval-2`, `eval-3`.
    pub views: Vec<View>,
}

impl ViewSet {
    /// The view of a camera by name.
    pub fn get(&self, name: &str) -> Option<&View> {
        self.views.iter().find(|v| v.camera.name == name)
    }
}
