//! The light, the table's look and the background: what a frame is lit and drawn with.

use glam::Vec3;

/// Lighting of the scene.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Lighting {
    /// Unit direction from the scene towards the light, world frame.
    pub to_light_in_world: Vec3,
    /// Ambient intensity.
    pub ambient: f32,
    /// Directional intensity.
    pub diffuse: f32,
    /// Colour of the table top, linear RGB.
    pub table_colour: [f32; 3],
    /// Colour of the background, linear RGB.
    pub background_colour: [f32; 3],
    /// Strength of the table top's grain, a procedural wood-like pattern that scales its
    /// brightness by 1 +- this (0: a plain table).
    #[serde(default)]
    pub table_grain: f32,
    /// Period of the grain, metres.
    #[serde(default = "default_grain_period")]
    pub table_grain_period_m: f32,
}

fn default_grain_period() -> f32 {
    0.04
}

impl Default for Lighting {
    fn default() -> Self {
        Self {
            // From the far side, so the arm at home throws its shadow off the table.
            to_light_in_world: Vec3::new(0.35, 0.45, 1.0).normalize(),
            ambient: 0.35,
            diffuse: 0.75,
            table_colour: [0.62, 0.58, 0.52],
            background_colour: [0.18, 0.18, 0.2],
            table_grain: 0.0,
            table_grain_period_m: default_grain_period(),
        }
    }
}
