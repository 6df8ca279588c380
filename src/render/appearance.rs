//! Appearance randomisation: plastic sheen on the bricks, lights of several colours, and a
//! camera's response (exposure, white balance, shot and read noise, blur).
//!
//! [`Lighting`](super::Lighting) says where the key light is and how bright; an
//! [`Appearance`] adds what a real camera sees on top of it. A renderer without one draws the
//! plain look, pixel for pixel what it drew before appearances existed. With one:
//! - every surface gets a Blinn-Phong highlight from each light, its strength and roughness
//!   the brick's [`Material`] (the table and the robot have their own);
//! - the key light (the one whose shadows are drawn) takes a colour temperature, the ambient
//!   light another, and up to two unshadowed fill lights add their own direction, colour and
//!   intensity;
//! - after the scene is drawn, a compute pass (`shaders/response.wgsl`) applies each
//!   camera's [`CameraResponse`] to its colour image where it lies on the GPU, so that the
//!   planner's segmentation, which reads it there, sees what the files show.
//!
//! IDs, depth and amodal masks are never touched. [`Appearance::draw`] draws one from stated
//! ranges, which every dataset's card lists.

use glam::Vec3;
use rand::Rng;

/// How many bricks have a material of their own; brick `i` has material `i % MAX_MATERIALS`
/// (the shader reads them from a fixed uniform array).
pub(crate) const MAX_MATERIALS: usize = 256;

/// The most fill lights (besides the key light).
pub(crate) const MAX_FILL_LIGHTS: usize = 2;

/// A surface's highlight: Blinn-Phong, its peak `specular` times the light's colour.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    /// Peak strength of the highlight, a share of the light's intensity (0: matte).
    pub specular: f32,
    /// Roughness, 0 (a mirror) to 1 (matte); the Blinn-Phong exponent is `2 / r^2 - 2`.
    pub roughness: f32,
}

impl Material {
    /// The Blinn-Phong exponent of this roughness.
    pub(crate) fn shininess(&self) -> f32 {
        let r = self.roughness.clamp(0.05, 1.0);
        (2.0 / (r * r) - 2.0).max(1.0)
    }
}

/// A light without shadows.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(crate) struct FillLight {
    /// Unit direction from the scene towards the light, world frame.
    pub to_light_in_world: Vec3,
    /// Colour temperature, kelvin.
    pub(crate) temperature_k: f32,
    /// Intensity (the key light's is [`Lighting::diffuse`](super::Lighting::diffuse)).
    pub intensity: f32,
}

/// What a camera does to the light that reaches it, applied in linear RGB in this order:
/// blur (optics or motion), exposure and white balance, shot and read noise, then the gamma
/// encoding of the colour image.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraResponse {
    /// Exposure, stops (the image times `2^ev`).
    pub exposure_ev: f32,
    /// Gains on red, green and blue: the camera's white balance (a colour
    /// temperature's gains).
    pub white_balance_gains: [f32; 3],
    /// Shot noise: the variance of a pixel's linear value is `shot_noise * value` (photon
    /// noise of a sensor whose full scale holds `1 / shot_noise` electrons).
    pub shot_noise: f32,
    /// Standard deviation of the read noise, linear units (full scale 1).
    pub read_noise: f32,
    /// Gaussian defocus, its standard deviation in pixels (0: sharp).
    pub defocus_sigma_px: f32,
    /// Motion blur: length of the streak in pixels (0: none).
    pub motion_blur_px: f32,
    /// Direction of the streak in the image, degrees from +x towards +y.
    pub motion_blur_angle_deg: f32,
    /// Seed of this camera's noise; each frame a renderer draws mixes its frame count in.
    pub noise_seed: u32,
}

impl CameraResponse {
    /// A camera that adds nothing.
    pub const IDENTITY: CameraResponse = CameraResponse {
        exposure_ev: 0.0,
        white_balance_gains: [1.0; 3],
        shot_noise: 0.0,
        read_noise: 0.0,
        defocus_sigma_px: 0.0,
        motion_blur_px: 0.0,
        motion_blur_angle_deg: 0.0,
        noise_seed: 0,
    };
}

/// Everything [`Lighting`](super::Lighting) does not say about a frame's look.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Appearance {
    /// Colour temperature of the key light, kelvin.
    pub key_temperature_k: f32,
    /// Colour temperature of the ambient light, kelvin.
    pub(crate) ambient_temperature_k: f32,
    /// Lights without shadows, at most [`MAX_FILL_LIGHTS`].
    pub(crate) fill_lights: Vec<FillLight>,
    /// Brick `i`'s material is `brick_materials[(i % MAX_MATERIALS) % len]` ; empty:
    /// every brick has the plain renderer's material.
    pub brick_materials: Vec<Material>,
    /// The table top's material.
    pub(crate) table_material: Material,
    /// The robot's material.
    pub robot_material: Material,
    /// The cameras' responses, in camera order (`top`, `eval-1`, `eval-2`, `eval-3`).
    pub cameras: [CameraResponse; 4],
    /// JPEG quality the colour files are re-encoded at (decoded back into the PNGs), or
    /// `None`. Files only: the planner's perception sees the image before it.
    pub(crate) jpeg_quality: Option<u8>,
}

/// How far the ambient and fill lights' temperatures are drawn from the key light's, mired.
pub(crate) const AMBIENT_MIRED: f32 = 25.0;
/// How far a camera's white balance is drawn from the key light's temperature, mired.
pub(crate) const WHITE_BALANCE_MIRED: f32 = 12.0;

/// The ranges [`Appearance::draw`] draws from, as a table for the dataset card:
/// (parameter, range, unit).
pub(crate) const RANGES: [(&str, &str, &str); 14] = [
    (
        "brick specular",
        "0.03 to 0.25",
        "peak highlight, share of the light",
    ),
    ("brick roughness", "0.15 to 0.5", "0 mirror, 1 matte"),
    ("table specular, roughness", "0 to 0.08, 0.5 to 0.9", ""),
    ("key light temperature", "3500 to 7500", "K"),
    (
        "ambient temperature",
        "the key light's +-25 mired",
        "mired = 1e6 / K",
    ),
    (
        "fill lights",
        "0 to 2, each 0.05 to 0.2 intensity, the key's +-25 mired",
        "elevation 20 to 70 deg",
    ),
    ("exposure", "-0.3 to +0.3", "stops"),
    (
        "white balance",
        "set for the key light's temperature +-12 mired",
        "gains, green 1",
    ),
    ("shot noise", "0 to 0.002", "variance per unit linear value"),
    (
        "read noise",
        "0.0005 to 0.004",
        "standard deviation, linear",
    ),
    ("defocus", "a third of cameras: sigma 0.4 to 1.0", "px"),
    (
        "motion blur",
        "a fifth of the rest: 1 to 3 px, any direction",
        "px",
    ),
    ("JPEG", "half the samples: quality 60 to 95", "files only"),
    (
        "brick colour",
        "hue +-10 deg, value x0.85 to 1.15 (plain too)",
        "",
    ),
];

impl Appearance {
    /// A brick's material when [`Appearance::brick_materials`] is empty.
    pub(crate) const DEFAULT_BRICK: Material = Material {
        specular: 0.12,
        roughness: 0.3,
    };

    /// The robot's material (the same in every appearance).
    pub(crate) const ROBOT: Material = Material {
        specular: 0.2,
        roughness: 0.4,
    };

    /// The plain look's lights with sheen and no camera response: white lights, default
    /// materials, cameras that add nothing. Its images differ from the plain look's only by
    /// the highlights.
    pub fn neutral() -> Appearance {
        Appearance {
            key_temperature_k: NEUTRAL_K,
            ambient_temperature_k: NEUTRAL_K,
            fill_lights: Vec::new(),
            brick_materials: Vec::new(),
            table_material: Material {
                specular: 0.0,
                roughness: 0.8,
            },
            robot_material: Self::ROBOT,
            cameras: [CameraResponse::IDENTITY; 4],
            jpeg_quality: None,
        }
    }

    /// Draws an appearance for `n_bricks` bricks from the stated ranges (the dataset card's).
    pub fn draw<R: Rng>(rng: &mut R, n_bricks: usize) -> Appearance {
        let brick_materials = (0..n_bricks.min(MAX_MATERIALS))
            .map(|_| Material {
                specular: rng.gen_range(0.03..0.25),
                roughness: rng.gen_range(0.15..0.5),
            })
            .collect();
        let table_material = Material {
            specular: rng.gen_range(0.0..0.08),
            roughness: rng.gen_range(0.5..0.9),
        };
        let key_temperature_k: f32 = rng.gen_range(3500.0..7500.0);
        // Lights in one room, and a camera's auto white balance, are close to the key light
        // in mired (1e6 / K), the scale on which colour differences are even.
        let near_key = |rng: &mut R, mired: f32| {
            1e6 / (1e6 / key_temperature_k + rng.gen_range(-mired..mired))
        };
        let ambient_temperature_k = near_key(rng, AMBIENT_MIRED);
        let fills = rng.gen_range(0..=MAX_FILL_LIGHTS);
        let fill_lights = (0..fills)
            .map(|_| {
                let az: f32 = rng.gen_range(0.0..std::f32::consts::TAU);
                let el: f32 = rng.gen_range(20f32..70.0).to_radians();
                FillLight {
                    to_light_in_world: Vec3::new(
                        el.cos() * az.cos(),
                        el.cos() * az.sin(),
                        el.sin(),
                    ),
                    temperature_k: near_key(rng, AMBIENT_MIRED),
                    intensity: rng.gen_range(0.05..0.2),
                }
            })
            .collect();
        let cameras = [(); 4].map(|_| {
            // Auto white balance, a little off the key light.
            let balanced_for_k = near_key(rng, WHITE_BALANCE_MIRED);
            let (defocus_sigma_px, motion_blur_px, motion_blur_angle_deg) =
                if rng.gen_bool(1.0 / 3.0) {
                    (rng.gen_range(0.4..1.0), 0.0, 0.0)
                } else if rng.gen_bool(0.2) {
                    (0.0, rng.gen_range(1.0..3.0), rng.gen_range(0.0..180.0))
                } else {
                    (0.0, 0.0, 0.0)
                };
            CameraResponse {
                exposure_ev: rng.gen_range(-0.3..0.3),
                white_balance_gains: white_balance_for(balanced_for_k),
                shot_noise: rng.gen_range(0.0..0.002),
                read_noise: rng.gen_range(0.0005..0.004),
                defocus_sigma_px,
                motion_blur_px,
                motion_blur_angle_deg,
                noise_seed: rng.gen(),
            }
        });
        let jpeg_quality = rng.gen_bool(0.5).then(|| rng.gen_range(60..=95));
        Appearance {
            key_temperature_k,
            ambient_temperature_k,
            fill_lights,
            brick_materials,
            table_material,
            robot_material: Self::ROBOT,
            cameras,
            jpeg_quality,
        }
    }

    /// Brick `index`'s material.
    pub(crate) fn brick_material(&self, index: usize) -> Material {
        if self.brick_materials.is_empty() {
            Self::DEFAULT_BRICK
        } else {
            self.brick_materials[(index % MAX_MATERIALS) % self.brick_materials.len()]
        }
    }

    /// What the scene's linear colour is divided by before it is stored, and the camera
    /// response multiplies back: 2 where a response pass runs, so that light up to twice
    /// the plain look's full scale survives until the white balance; 1 where none does.
    pub(crate) fn headroom(&self) -> f32 {
        if self.has_response() {
            HEADROOM
        } else {
            1.0
        }
    }

    /// Whether any camera blurs or adds noise, or changes exposure or white balance: the
    /// response pass runs only then.
    pub(crate) fn has_response(&self) -> bool {
        self.cameras.iter().any(|c| {
            *c != CameraResponse {
                noise_seed: c.noise_seed,
                ..CameraResponse::IDENTITY
            }
        })
    }
}

/// The gains on red, green and blue that make a light of `kelvin` grey (green's gain 1):
/// a camera's white balance set for that light.
pub(crate) fn white_balance_for(kelvin: f32) -> [f32; 3] {
    let c = temperature_rgb(kelvin);
    [c[1] / c[0], 1.0, c[1] / c[2]]
}

/// See [`Appearance::headroom`].
const HEADROOM: f32 = 2.0;

/// The temperature whose colour is white (D65's correlated colour temperature).
pub(crate) const NEUTRAL_K: f32 = 6500.0;

/// A blackbody's colour at `kelvin`, linear RGB (sRGB primaries) relative to that of
/// [`NEUTRAL_K`] (white, exactly) and scaled to luminance 1, so that a light's temperature
/// changes its hue and not its brightness. From Mitchell Charity's blackbody table (CIE 1964
/// 10-degree observer, sRGB), 3000 to 10000 K in 500 K steps, interpolated linearly and
/// clamped at the ends.
pub(crate) fn temperature_rgb(kelvin: f32) -> [f32; 3] {
    // sRGB-encoded 8-bit values at 3000, 3500, ..., 10000 K.
    const TABLE: [[u8; 3]; 15] = [
        [255, 180, 107],
        [255, 196, 137],
        [255, 209, 163],
        [255, 219, 186],
        [255, 228, 206],
        [255, 236, 224],
        [255, 243, 239],
        [255, 249, 253],
        [245, 243, 255],
        [235, 238, 255],
        [227, 233, 255],
        [220, 229, 255],
        [214, 225, 255],
        [208, 222, 255],
        [204, 219, 255],
    ];
    let raw = |kelvin: f32| {
        let t = ((kelvin - 3000.0) / 500.0).clamp(0.0, (TABLE.len() - 1) as f32);
        let i = (t.floor() as usize).min(TABLE.len() - 2);
        let f = t - i as f32;
        let linear = |v: u8| {
            let c = v as f32 / 255.0;
            if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            }
        };
        [0, 1, 2].map(|k| linear(TABLE[i][k]) * (1.0 - f) + linear(TABLE[i + 1][k]) * f)
    };
    // Relative to the white point, so that NEUTRAL_K is white exactly.
    let (c, white) = (raw(kelvin), raw(NEUTRAL_K));
    let rgb = [0, 1, 2].map(|k| c[k] / white[k]);
    let luminance = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
    rgb.map(|c| c / luminance)
}

/// The `Looks` uniform of `shaders/scene.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub(super) struct LooksUniform {
    mode: [f32; 4],
    ambient_rgb: [f32; 4],
    key_rgb: [f32; 4],
    fill_dir: [[f32; 4]; MAX_FILL_LIGHTS],
    fill_rgb: [[f32; 4]; MAX_FILL_LIGHTS],
    table_material: [f32; 4],
    robot_material: [f32; 4],
    brick_materials: [[f32; 4]; MAX_MATERIALS],
}

impl LooksUniform {
    /// The uniform of `appearance` over `lighting`'s key light and ambient; `None`: the
    /// plain look.
    pub(super) fn new(lighting: &super::Lighting, appearance: Option<&Appearance>) -> LooksUniform {
        let mut u: LooksUniform = bytemuck::Zeroable::zeroed();
        let Some(a) = appearance else {
            return u;
        };
        let material = |m: Material| [m.specular.max(0.0), m.shininess(), 0.0, 0.0];
        let scaled = |k: f32, intensity: f32| {
            let c = temperature_rgb(k);
            [c[0] * intensity, c[1] * intensity, c[2] * intensity, 0.0]
        };
        let fills = a.fill_lights.len().min(MAX_FILL_LIGHTS);
        u.mode = [1.0, fills as f32, a.headroom(), 0.0];
        u.ambient_rgb = scaled(a.ambient_temperature_k, lighting.ambient);
        u.key_rgb = scaled(a.key_temperature_k, lighting.diffuse);
        for (i, f) in a.fill_lights.iter().take(fills).enumerate() {
            u.fill_dir[i] = f
                .to_light_in_world
                .normalize_or_zero()
                .extend(0.0)
                .to_array();
            u.fill_rgb[i] = scaled(f.temperature_k, f.intensity.max(0.0));
        }
        u.table_material = material(a.table_material);
        u.robot_material = material(a.robot_material);
        for (i, m) in u.brick_materials.iter_mut().enumerate() {
            *m = material(a.brick_material(i));
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn temperatures_run_from_warm_to_cool_at_equal_luminance() {
        let warm = temperature_rgb(3500.0);
        let white = temperature_rgb(6500.0);
        let cool = temperature_rgb(9000.0);
        assert!(warm[0] > warm[2] * 2.0, "{warm:?}");
        assert!(cool[2] > cool[0], "{cool:?}");
        assert!(white.iter().all(|c| (c - 1.0).abs() < 1e-6), "{white:?}");
        for rgb in [
            warm,
            white,
            cool,
            temperature_rgb(100.0),
            temperature_rgb(1e6),
        ] {
            let y = 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
            assert!((y - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn drawn_appearances_stay_in_their_ranges_and_repeat_by_seed() {
        let draw = |seed| Appearance::draw(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed), 12);
        assert_eq!(draw(3), draw(3));
        assert_ne!(draw(3), draw(4));
        for seed in 0..200 {
            let a = draw(seed);
            assert_eq!(a.brick_materials.len(), 12);
            assert!(a.fill_lights.len() <= MAX_FILL_LIGHTS);
            assert!(a
                .brick_materials
                .iter()
                .all(|m| (0.03..0.25).contains(&m.specular)));
            for c in &a.cameras {
                assert!(c.exposure_ev.abs() <= 0.3);
                assert!(c.defocus_sigma_px == 0.0 || c.motion_blur_px == 0.0);
            }
            assert!(a.jpeg_quality.is_none_or(|q| (60..=95).contains(&q)));
            assert!(a.has_response());
        }
        assert!(!Appearance::neutral().has_response());
    }
}
