//! Training-image datasets: random scenes (with optional distractors), an isolation
//! episode each, and the four views of the states `--states` names (by default the initial
//! state and the state before every push) with COCO annotations.
//!
//! Layout of a dataset folder:
//! - `arguments.json`: what made it, written first (a resumed or extended run must match it);
//! - `samples/NNNNNN/`: one folder per sample, written under a temporary name and renamed
//!   into place when complete: `scene.json` (the randomised scene, replayable),
//!   `episode.json` (what was drawn, lighting, cameras, planner, pushes and metrics),
//!   `states.json` (every written state's poses, joints and cameras), and for each state
//!   and camera `<state>-<camera>.png` (RGB), `-ids.png` (16-bit instance IDs: 0
//!   background, 1 table, 2 + brick index, 65280 + part index the robot's parts) and
//!   `-depth.png` (16-bit millimetres), and `annotations.json` (this sample's COCO images
//!   and annotations: categories 1 interest, 2 noise, 3 the robot, one instance of all its
//!   parts, 4 distractor), and last `files.sha256`, the SHA-256 of every other file
//!   (`sha256sum -c` format): a resumed run keeps a sample only when all of them hold, and
//!   writes it again otherwise;
//! - `annotations/{train,val,test}.json` (with `--split`) or `annotations.json`: COCO, all
//!   samples of the split in index order, streamed from the samples';
//! - `README.md`: the dataset card;
//! - `manifest.json`, last: arguments, version, seed, per-sample split, status and SHA-256
//!   checksums;
//! - `.isolate-output.json`: what in the folder this program wrote (see [`crate::fsutil`]).
//!
//! One process writes a dataset folder at a time: a second is refused while the first holds
//! its lock.
//!
//! Every sample depends only on the seed and its index, so a shard (`--shard K/N` takes the
//! samples with index % N == K) writes exactly the sample folders an unsharded run writes,
//! and [`merge`] rebuilds the same `annotations.json` and `manifest.json` from them.

use std::path::{Path, PathBuf};

use crate::planner::PlannerKind;
use crate::render::{is_robot_id, Appearance, Lighting, ID_FIRST_BRICK};
use crate::scene::camera::{self, Camera};
use crate::scene::generate::{paper_config, random_scene, Pattern};
use crate::scene::snapshot::Snapshot;
use crate::scene::{Role, Scene};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod bop;
mod error;
mod export;
mod finish;
mod generate;
mod merge;
mod options;
mod pose;
mod sample_folder;
pub mod surface;
mod yolo;

pub use bop::export_bop;
pub use error::{ArgumentError, DatasetError, NotADataset};
pub use export::{export_webdataset, ExportOptions, ExportSummary, EXPORT_FORMAT};
pub use pose::box_corners_in_brick;
pub use yolo::{export_yolo, YoloLabels, YOLO_CLASSES};

pub use options::{rle_string, AppearanceMode, RleFormat, Split, States, SPLIT_NAMES};

pub use generate::{generate, GenerateSummary, Progress};
pub use merge::{merge, MergeError, MergeSummary};
pub use sample_folder::{Checksums, SAMPLE_RECORD};

/// The format string of `manifest.json`.
pub const FORMAT: &str = "isolate-dataset/2";

/// What a dataset is made from; equal arguments give identical datasets.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DatasetArgs {
    /// Number of samples (scenes).
    pub scenes: usize,
    /// Seed of everything random.
    pub seed: u64,
    /// Planner of the episodes.
    pub planner: PlannerKind,
    /// The states of each episode written.
    pub states: States,
    /// Image size, pixels.
    pub size_px: u32,
    /// How masks' RLE is written.
    pub rle: RleFormat,
    /// Train/val/test shares; `None` writes one `annotations.json`.
    pub split: Option<Split>,
    /// Also write each instance's amodal (unoccluded) mask and box.
    pub amodal: bool,
    /// Also write each view's surface normals (`-normals.png`, [`surface`]).
    #[serde(default)]
    pub normals: bool,
    /// Also write each view's object coordinates (`-nocs.png`, [`surface`]).
    #[serde(default)]
    pub nocs: bool,
    /// Standard deviation of the Gaussian noise added to the depth images, millimetres
    /// (0: none; the ID images and annotations are exact either way).
    #[serde(default)]
    pub depth_noise_mm: f64,
    /// The most distractors a sample gets (each draws 0 to this many): other Duplo shapes
    /// in other colours, category `distractor`, unseen by the planners.
    #[serde(default)]
    pub distractors: usize,
    /// Also write each sample's rerun recording, `recording.rrd` in its folder (checksummed
    /// with the rest): every state's views as the sample's images show them, the world in
    /// 3D with the arm moving, each push. Needs a build with the `rerun` feature.
    #[serde(default)]
    pub rerun: bool,
    /// How the samples look: plain, or with randomised materials, lights and camera
    /// response ([`AppearanceMode`]).
    #[serde(default, skip_serializing_if = "AppearanceMode::is_plain")]
    pub appearance: AppearanceMode,
}

impl DatasetArgs {
    /// The arguments of a dataset of `scenes` samples with everything else at its default.
    pub fn new(scenes: usize, seed: u64, planner: PlannerKind) -> DatasetArgs {
        DatasetArgs {
            scenes,
            seed,
            planner,
            states: States::DEFAULT,
            size_px: crate::scene::DEFAULT_SIZE_PX,
            rle: RleFormat::Uncompressed,
            split: None,
            amodal: false,
            normals: false,
            nocs: false,
            depth_noise_mm: 0.0,
            distractors: 0,
            rerun: false,
            appearance: AppearanceMode::Plain,
        }
    }
}

/// The most samples a dataset holds: its COCO annotations (about 6 kB an image: 3.5 kB
/// before the poses and box corners) are read whole by trainers; a larger run is sharded
/// and merged.
pub const MAX_SCENES: usize = 1_000_000;
/// The most shards a run is split into (Kubernetes' limit on an Indexed Job's completions).
pub const MAX_SHARDS: usize = 100_000;

/// A share of the samples: those with `index % count == index_of_shard`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Shard {
    /// This shard, 0-based.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s:?}: expected K/N, such as 0/4"))?;
        let index: usize = k
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s:?}: K is not a number"))?;
        let count: usize = n
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s:?}: N is not a number"))?;
        if count > MAX_SHARDS {
            return Err(format!("--shard {s:?}: at most {MAX_SHARDS} shards"));
        }
        if count == 0 || index >= count {
            return Err(format!(
                "--shard {s:?}: needs 0 <= K < N (shards are numbered from 0)"
            ));
        }
        Ok(Shard { index, count })
    }
}

impl Shard {
    /// Whether sample `k` belongs to this shard.
    pub fn contains(&self, k: usize) -> bool {
        k % self.count == self.index
    }
}

/// What is recorded in `arguments.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct ArgumentsFile {
    format: String,
    arguments: DatasetArgs,
    shard: Option<Shard>,
    /// The sizes the dataset had before each extension (a larger `--scenes`), oldest first.
    #[serde(default)]
    extended_from: Vec<usize>,
}

impl ArgumentsFile {
    /// The same dataset: format, arguments and shard (its history aside).
    fn same_dataset(&self, other: &ArgumentsFile) -> bool {
        self.format == other.format
            && self.arguments == other.arguments
            && self.shard == other.shard
    }

    /// `other` is this dataset with more samples.
    fn extends_to(&self, other: &ArgumentsFile) -> bool {
        let mut grown = self.arguments.clone();
        grown.scenes = other.arguments.scenes;
        self.format == other.format
            && self.shard == other.shard
            && grown == other.arguments
            && other.arguments.scenes > self.arguments.scenes
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> DatasetError + '_ {
    move |source| DatasetError::Io {
        path: path.to_path_buf(),
        source,
    }
}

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

use crate::scene::rotate_hue;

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

/// Uncompressed COCO RLE of a mask (column-major runs, starting with background).
pub fn rle(mask: &[bool], width: u32, height: u32) -> Vec<u32> {
    let mut counts = Vec::new();
    let mut current = false;
    let mut run = 0u32;
    for x in 0..width {
        for y in 0..height {
            let v = mask[(y * width + x) as usize];
            if v != current {
                counts.push(run);
                run = 0;
                current = v;
            }
            run += 1;
        }
    }
    counts.push(run);
    counts
}

/// COCO category of the robot (all its parts, one instance per image).
pub const CATEGORY_ROBOT: u32 = 3;
/// COCO category of the distractors.
pub const CATEGORY_DISTRACTOR: u32 = 4;
/// Annotation slots per image: `image_id * 1024 + 1 + brick` (bricks 0-999; the scene
/// format allows 500), the robot `image_id * 1024 + 1023`.
const ANNOTATIONS_PER_IMAGE: u64 = 1024;
const ROBOT_SLOT: u64 = 1023;

/// COCO image id, from 1 (pycocotools' COCOeval treats id 0 as "no match"): unique per
/// sample, state and camera.
pub fn image_id(sample: usize, state: usize, camera: usize) -> u64 {
    1 + (sample as u64) * 100_000 + (state as u64) * 4 + camera as u64
}

/// A mask's COCO segmentation in the dataset's RLE format.
fn segmentation(mask: &[bool], w: u32, h: u32, format: RleFormat) -> serde_json::Value {
    let counts = rle(mask, w, h);
    match format {
        RleFormat::Uncompressed => serde_json::json!({"counts": counts, "size": [h, w]}),
        RleFormat::Compressed => serde_json::json!({"counts": rle_string(&counts), "size": [h, w]}),
    }
}

/// The file of a sample's image of `state` from `camera`, relative to the dataset:
/// `samples/NNNNNN/<state>-<camera><suffix>` with suffix `.png` (colour), `-ids.png`,
/// `-depth.png`.
pub fn image_file(sample: usize, state: &str, camera: &str, suffix: &str) -> String {
    format!("samples/{sample:06}/{state}-{camera}{suffix}")
}

/// Box `[x, y, w, h]` and pixel count of a mask, or `None` when it is empty.
fn mask_box(mask: &[bool], w: u32) -> Option<([u32; 4], usize)> {
    let mut b: Option<(u32, u32, u32, u32)> = None;
    let mut area = 0;
    for (i, _) in mask.iter().enumerate().filter(|(_, &m)| m) {
        let (x, y) = (i as u32 % w, i as u32 / w);
        let e = b.get_or_insert((x, y, x, y));
        *e = (e.0.min(x), e.1.min(y), e.2.max(x), e.3.max(y));
        area += 1;
    }
    b.map(|(x0, y0, x1, y1)| ([x0, y0, x1 - x0 + 1, y1 - y0 + 1], area))
}

/// An instance of a view: brick index (`None`: the robot), category, visible mask, amodal
/// mask.
type Instance = (Option<usize>, u32, Vec<bool>, Vec<bool>);

/// What the COCO records of one view are made from.
pub(crate) struct ViewRecord<'a> {
    pub sample: usize,
    pub state_index: usize,
    pub state: &'a str,
    pub cam_index: usize,
    pub view: &'a crate::render::View,
    pub amodal: &'a crate::render::InstanceBits,
    pub snapshot: &'a Snapshot,
    pub quality: &'a crate::quality::ViewQuality,
}

/// The COCO image and annotations of one view: an annotation per visible instance, with
/// `visible_fraction` (visible pixels over the pixels of its amodal mask) and, with
/// `amodal`, the amodal mask and box; instances in view but wholly hidden are listed in the
/// image's `hidden` (visible fraction 0) rather than as annotations, which COCO tools would
/// count as objects to find.
fn coco_for_view(
    r: &ViewRecord<'_>,
    format: RleFormat,
    amodal: bool,
) -> (serde_json::Value, Vec<serde_json::Value>) {
    let cam = &r.view.camera;
    let id = image_id(r.sample, r.state_index, r.cam_index);
    let (w, h) = (cam.width_px, cam.height_px);
    // Every instance: the robot (one, all its parts), then the bricks in the scene; each
    // as (brick index, category, visible mask, amodal mask).
    let mut instances: Vec<Instance> = Vec::new();
    if r.snapshot.robot.is_some() {
        let visible: Vec<bool> = r.view.ids.iter().map(|&i| is_robot_id(i)).collect();
        instances.push((None, CATEGORY_ROBOT, visible, r.amodal.robot_mask()));
    }
    for b in &r.snapshot.bricks {
        let pid = ID_FIRST_BRICK + b.index as u32;
        let visible: Vec<bool> = r.view.ids.iter().map(|&i| i == pid).collect();
        let category = match b.role {
            Role::Interest => 1,
            Role::Noise => 2,
            Role::Distractor => CATEGORY_DISTRACTOR,
        };
        instances.push((
            Some(b.index),
            category,
            visible,
            r.amodal.brick_mask(b.index),
        ));
    }
    let mut annotations = Vec::new();
    let mut hidden = Vec::new();
    for (brick, category, visible, full) in instances {
        let Some((amodal_bbox, amodal_area)) = mask_box(&full, w) else {
            continue; // Not in this camera's view at all.
        };
        let mut ann = serde_json::Map::new();
        let slot = brick.map_or(ROBOT_SLOT, |b| 1 + b as u64);
        ann.insert("id".into(), (id * ANNOTATIONS_PER_IMAGE + slot).into());
        ann.insert("image_id".into(), id.into());
        ann.insert("category_id".into(), category.into());
        let seen = mask_box(&visible, w);
        let visible_area = seen.map_or(0, |(_, a)| a);
        if let Some((bbox, area)) = seen {
            ann.insert("bbox".into(), serde_json::json!(bbox));
            ann.insert("area".into(), area.into());
            ann.insert("segmentation".into(), segmentation(&visible, w, h, format));
            ann.insert("iscrowd".into(), 0.into());
        }
        if let Some(b) = brick {
            ann.insert("brick".into(), b.into());
            if let Some(pose) = r.snapshot.brick(b) {
                let size = pose.size_or(r.snapshot.brick_size_m);
                if let serde_json::Value::Object(fields) = pose::pose_in_camera(cam, pose, size) {
                    ann.extend(fields);
                }
            }
        }
        // Rounded to 1e-6: the same bytes on every machine.
        let fraction = (visible_area as f64 / amodal_area as f64 * 1e6).round() / 1e6;
        ann.insert("visible_fraction".into(), fraction.into());
        if amodal {
            ann.insert("amodal_bbox".into(), serde_json::json!(amodal_bbox));
            ann.insert("amodal_area".into(), amodal_area.into());
            ann.insert(
                "amodal_segmentation".into(),
                segmentation(&full, w, h, format),
            );
        }
        if visible_area > 0 {
            annotations.push(serde_json::Value::Object(ann));
        } else {
            ann.remove("id");
            ann.remove("image_id");
            hidden.push(serde_json::Value::Object(ann));
        }
    }
    let image = serde_json::json!({
        "id": id,
        "file_name": image_file(r.sample, r.state, &cam.name, ".png"),
        "ids_file_name": image_file(r.sample, r.state, &cam.name, "-ids.png"),
        "depth_file_name": image_file(r.sample, r.state, &cam.name, "-depth.png"),
        "width": w,
        "height": h,
        "sample": r.sample,
        "state": r.state,
        "camera": cam.name,
        "k": cam.k,
        "world_from_camera": cam.world_from_camera,
        "quality": r.quality,
        "hidden": hidden,
    });
    (image, annotations)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rle_is_column_major_and_starts_with_background() {
        // 2 x 2: [[0, 1], [1, 1]] row-major -> column-major 0,1,1,1.
        let mask = [false, true, true, true];
        assert_eq!(rle(&mask, 2, 2), vec![1, 3]);
        assert_eq!(rle(&[true, true], 1, 2), vec![0, 2]);
        assert_eq!(rle(&[false, false], 2, 1), vec![2]);
    }

    #[test]
    fn shards_parse_and_partition() {
        let s: Shard = "1/3".parse().unwrap();
        assert!(s.contains(4) && !s.contains(3));
        assert!("3/3".parse::<Shard>().is_err());
        assert!("x/3".parse::<Shard>().is_err());
        assert!("2".parse::<Shard>().is_err());
        let covered: Vec<usize> = (0..10)
            .filter(|k| (0..3).any(|i| Shard { index: i, count: 3 }.contains(*k)))
            .collect();
        assert_eq!(covered.len(), 10);
    }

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
