//! A sample's randomised inputs, drawn from the dataset's seed and the sample's index
//! alone: its generator and scene (colours jittered, distractors added), lighting, table,
//! cameras (poses jittered) and, with `--appearance randomised`, its appearance.

use std::path::PathBuf;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{AppearanceMode, DatasetArgs, DatasetError};
use crate::render::{Appearance, Lighting};
use crate::scene::camera::{self, Camera};
use crate::scene::generate::{paper_config, random_scene, Pattern};
use crate::scene::{rotate_hue, Role, Scene};

/// The randomised inputs of one sample.
#[derive(Clone, Debug)]
pub struct SampleSpec {
    /// Index.
    pub index: usize,
    /// Generator used ("paper-04", "random-clusters", ...).
    pub generator: String,
    /// The scene, colours jittered.
    pub scene: Scene,
    /// Light direction, intensities, table tint.
    pub lighting: Lighting,
    /// The four cameras, poses jittered.
    pub cameras: Vec<Camera>,
    /// The randomised appearance (`--appearance randomised`), or `None`: plain.
    pub appearance: Option<Appearance>,
    /// What was drawn for the sample's looks, for its `episode.json`.
    pub drawn: serde_json::Value,
}

/// Mixed into a sample's seed for its appearance's own random stream.
const APPEARANCE_STREAM: u64 = 0xA99E_A5A4_CE00_0001;

/// Table tops to draw from, linear RGB: none green or blue (the segmentation's colours),
/// none saturated enough to pass for a brick.
const TABLES: [(&str, [f32; 3]); 6] = [
    ("beige", [0.62, 0.58, 0.52]),
    ("dark wood", [0.42, 0.29, 0.19]),
    ("light grey", [0.72, 0.72, 0.72]),
    ("dark grey", [0.28, 0.28, 0.30]),
    ("white", [0.86, 0.85, 0.82]),
    ("red-brown", [0.52, 0.34, 0.30]),
];

/// The deterministic inputs of sample `index`.
pub fn sample_spec(args: &DatasetArgs, index: usize) -> Result<SampleSpec, DatasetError> {
    let sample_key = args.seed ^ (index as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    let mut rng = ChaCha8Rng::seed_from_u64(sample_key);
    let sample_seed: u64 = rng.gen();
    let kind = rng.gen_range(0..14u8);
    let (generator, scene) = if kind < 10 {
        let k = kind + 1;
        (format!("paper-{k:02}"), paper_config(k, sample_seed))
    } else {
        let pattern = Pattern::ALL[(kind - 10) as usize];
        let count = rng.gen_range(5..=30);
        (
            format!("random-{}", pattern.as_str()),
            random_scene(sample_seed, count, pattern),
        )
    };
    let mut scene = scene.map_err(|source| DatasetError::SampleScene { index, source })?;
    scene.name = format!("sample-{index:06}");
    for b in &mut scene.bricks {
        let hue = rng.gen_range(-10.0..10.0);
        let value = rng.gen_range(0.85..1.15);
        b.colour = Some(rotate_hue(b.role.default_colour(), hue, value));
    }
    let distractors = add_distractors(&mut scene, args.distractors, &mut rng);
    scene
        .validate()
        .map_err(|problems| DatasetError::SampleScene {
            index,
            source: crate::scene::SceneError::Invalid {
                path: PathBuf::from(&scene.name),
                problems,
            },
        })?;
    let mut lighting = Lighting::default();
    let az: f32 = rng.gen_range(0.0..std::f32::consts::TAU);
    let el: f32 = rng.gen_range(45f32..75.0).to_radians();
    lighting.to_light_in_world =
        glam::Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    let intensity: f32 = rng.gen_range(0.7..1.3);
    lighting.ambient *= intensity;
    lighting.diffuse *= intensity;
    let (table_name, table) = TABLES[rng.gen_range(0..TABLES.len())];
    lighting.table_colour = table;
    for c in &mut lighting.table_colour {
        *c = (*c + rng.gen_range(-0.06f32..0.06)).clamp(0.0, 1.0);
    }
    if rng.gen_bool(0.5) {
        lighting.table_grain = rng.gen_range(0.03..0.12);
        lighting.table_grain_period_m = rng.gen_range(0.05..0.15);
    }
    // A grey of any brightness with a faint tint (saturation at most 0.15, under the 0.3
    // the segmentation needs to call a pixel a brick: the top view shows some background).
    let grey: f32 = rng.gen_range(0.03..0.8);
    let tint = [(); 3].map(|_| rng.gen_range(-0.15f32..0.15));
    lighting.background_colour = tint.map(|t| (grey * (1.0 + t)).clamp(0.0, 1.0));
    let mut jitter = camera::RigJitter::NONE;
    jitter.top_fov_deg = rng.gen_range(-3.0..3.0);
    jitter.top_offset_m = [(); 3].map(|_| rng.gen_range(-0.005..0.005));
    for i in 0..3 {
        jitter.eval_azimuth_deg[i] = rng.gen_range(-10.0..10.0);
        jitter.eval_elevation_deg[i] = rng.gen_range(-8.0..8.0);
        jitter.eval_distance_scale[i] = rng.gen_range(0.85..1.15);
        jitter.eval_fov_deg[i] = rng.gen_range(-4.0..4.0);
    }
    let mut cameras = camera::rig_jittered(
        &scene.effective_workspace().unwrap_or(scene.table),
        args.size_px,
        &jitter,
    );
    for cam in &mut cameras {
        // Small pose jitter: up to 5 mm and 1 degree.
        let t = glam::Vec3::new(
            rng.gen_range(-0.005..0.005),
            rng.gen_range(-0.005..0.005),
            rng.gen_range(-0.005..0.005),
        );
        let r = glam::Quat::from_euler(
            glam::EulerRot::XYZ,
            rng.gen_range(-1f32..1.0).to_radians(),
            rng.gen_range(-1f32..1.0).to_radians(),
            rng.gen_range(-1f32..1.0).to_radians(),
        );
        let m = cam.world_from_camera();
        let jittered = glam::Mat4::from_translation(t) * m * glam::Mat4::from_quat(r);
        cam.world_from_camera = jittered.transpose().to_cols_array_2d();
    }
    // From a stream of its own, so that a plain sample's draws are what they were.
    let appearance = (args.appearance == AppearanceMode::Randomised).then(|| {
        let mut rng = ChaCha8Rng::seed_from_u64(sample_key ^ APPEARANCE_STREAM);
        Appearance::draw(&mut rng, scene.bricks.len())
    });
    let mut drawn = serde_json::json!({
        "table": table_name,
        "table_colour": lighting.table_colour,
        "table_grain": lighting.table_grain,
        "table_grain_period_m": lighting.table_grain_period_m,
        "background_colour": lighting.background_colour,
        "rig": jitter,
        "depth_noise_mm": args.depth_noise_mm,
        "distractors": distractors,
    });
    if let Some(a) = &appearance {
        drawn["appearance"] = serde_json::json!(a);
    }
    Ok(SampleSpec {
        index,
        generator,
        scene,
        lighting,
        cameras,
        appearance,
        drawn,
    })
}

/// Adds 0 to `max` distractors at random places in the effective workspace (at least 5 cm
/// from the object of interest, so that it is not buried), each a shape and a colour of
/// [`crate::scene::DISTRACTOR_SHAPES`] and [`crate::scene::DISTRACTOR_COLOURS`]; returns
/// what was drawn.
fn add_distractors(scene: &mut Scene, max: usize, rng: &mut ChaCha8Rng) -> Vec<serde_json::Value> {
    use crate::scene::{Brick, DISTRACTOR_COLOURS, DISTRACTOR_SHAPES};
    let n = if max == 0 { 0 } else { rng.gen_range(0..=max) };
    let Some(ws) = scene.effective_workspace() else {
        return Vec::new();
    };
    let interest = scene
        .interest_index()
        .map(|i| (scene.bricks[i].x_m, scene.bricks[i].y_m));
    let mut drawn = Vec::new();
    for _ in 0..n {
        let (shape, size) = DISTRACTOR_SHAPES[rng.gen_range(0..DISTRACTOR_SHAPES.len())];
        let (colour_name, colour) = DISTRACTOR_COLOURS[rng.gen_range(0..DISTRACTOR_COLOURS.len())];
        let margin = 0.5 * size[0].max(size[1]);
        let mut at = None;
        for _ in 0..20 {
            let x = rng.gen_range(ws.x_m[0] + margin..ws.x_m[1] - margin);
            let y = rng.gen_range(ws.y_m[0] + margin..ws.y_m[1] - margin);
            if interest.is_none_or(|(ix, iy)| (x - ix).hypot(y - iy) >= 0.05) {
                at = Some((x, y));
                break;
            }
        }
        let Some((x, y)) = at else { continue };
        let round = |v: f64| (v * 1e4).round() / 1e4;
        let brick = Brick {
            yaw_deg: (rng.gen_range(0.0..180.0f64) * 10.0).round() / 10.0,
            colour: Some(rotate_hue(
                colour,
                rng.gen_range(-10.0..10.0),
                rng.gen_range(0.85..1.15),
            )),
            size_m: Some(size),
            ..Brick::new(Role::Distractor, round(x), round(y))
        };
        drawn.push(serde_json::json!({
            "brick": scene.bricks.len(),
            "shape": shape,
            "colour": colour_name,
            "size_m": size,
        }));
        scene.bricks.push(brick);
    }
    drawn
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planner::PlannerKind;

    #[test]
    fn sample_specs_are_deterministic_and_varied() {
        let args = DatasetArgs::new(20, 7, PlannerKind::Paper);
        let a = sample_spec(&args, 3).unwrap();
        let b = sample_spec(&args, 3).unwrap();
        assert_eq!(a.scene, b.scene);
        assert_eq!(a.cameras, b.cameras);
        let generators: std::collections::BTreeSet<String> = (0..20)
            .map(|k| sample_spec(&args, k).unwrap().generator)
            .collect();
        assert!(generators.len() > 5, "{generators:?}");
        for k in 0..20 {
            let s = sample_spec(&args, k).unwrap();
            assert!((5..=30).contains(&s.scene.bricks.len()));
            s.scene.validate().unwrap();
        }
    }
}
