//! Generating (or resuming) a dataset: each sample an episode whose states are rendered by
//! the four cameras and written as a sample folder; then the COCO files and the manifest.

use std::collections::BTreeMap;
use std::path::Path;

use super::finish::finish;
use super::sample_folder::{
    read_arguments, remove_entry, sample_name, verify_all, Checksums, Found, SampleFolder,
    DATASET_FILES,
};
use super::{
    coco_for_view, io, sample_spec, ArgumentError, ArgumentsFile, DatasetArgs, DatasetError, Shard,
    ViewRecord, FORMAT,
};
use super::{MAX_SCENES, MAX_SHARDS};
use crate::episode::{run_episode, EpisodeConfig, PerceiverPool};
use crate::fsutil::{json, OutputDir, Policy};
use crate::gpu::GpuContext;
use crate::render::{files, ViewSet};
use crate::scene::camera::CameraRig;
use crate::vision::Perceiver;

/// Runs one sample and writes its folder (atomically: temporary name, then rename).
#[inline(never)] // scripts/instructions.py collects inside it
fn write_sample(
    ctx: &GpuContext,
    perceiver: &mut Perceiver,
    args: &DatasetArgs,
    index: usize,
    samples_dir: &Path,
) -> Result<(usize, Checksums), DatasetError> {
    let spec = sample_spec(args, index)?;
    // The sample's lighting and look from the start, its cameras once the episode is run:
    // the episode's own views (when it draws any) stand where an episode's stand.
    perceiver.renderer_mut().set_lighting(spec.lighting);
    perceiver.renderer_mut().set_rig(CameraRig::Standard)?;
    perceiver.set_appearance(spec.appearance.clone());
    let jpeg_quality = spec.appearance.as_ref().and_then(|a| a.jpeg_quality);
    let episode =
        run_episode(ctx, perceiver, &spec.scene, &episode_config(args)).map_err(|source| {
            DatasetError::Episode {
                sample: index,
                source: Box::new(source),
            }
        })?;
    perceiver
        .renderer_mut()
        .set_rig(CameraRig::Fixed(spec.cameras.clone()))?;
    let mut folder = SampleFolder::new(samples_dir, index)?;
    let interest = spec.scene.interest_index().unwrap_or(usize::MAX);
    let mut images = Vec::new();
    let mut annotations = Vec::new();
    let mut states = Vec::new();
    let mut rendered: BTreeMap<usize, ViewSet> = BTreeMap::new();
    let last = episode.snapshots.len().saturating_sub(1);
    let (mut quality_before, mut quality_after) = (None, None);
    for (state_index, state) in args.states.select(episode.snapshots.len()) {
        let snapshot = &episode.snapshots[state_index];
        states.push(state_json(&state, state_index, snapshot, &spec.cameras));
        let (views, amodal): (ViewSet, _) =
            perceiver.renderer_mut().render_with_amodal(ctx, snapshot)?;
        let quality = crate::quality::score_with_amodal(snapshot, &views, &amodal, interest);
        if state_index == 0 {
            quality_before = Some(quality.clone());
        }
        if state_index == last {
            quality_after = Some(quality.clone());
        }
        for (cam_index, view) in views.views.iter().enumerate() {
            for (file, bytes) in view_files(
                view,
                snapshot,
                args,
                jpeg_quality,
                &state,
                (index, state_index, cam_index),
                samples_dir,
            )? {
                folder.put(&file, &bytes)?;
            }
            let record = ViewRecord {
                sample: index,
                state_index,
                state: &state,
                cam_index,
                view,
                amodal: &amodal[cam_index],
                snapshot,
                quality: &quality.cameras[cam_index],
            };
            let (img, anns) = coco_for_view(&record, args.rle, args.amodal);
            images.push(img);
            annotations.extend(anns);
        }
        if args.rerun {
            rendered.insert(state_index, views);
        }
    }
    // The first and last states' quality, from the sample's cameras, for the states the
    // sample does not show too.
    let quality_before =
        quality_before.map_or_else(|| quality_at(ctx, perceiver, &episode, 0, interest), Ok)?;
    let quality_after =
        quality_after.map_or_else(|| quality_at(ctx, perceiver, &episode, last, interest), Ok)?;
    if args.rerun {
        let bytes = recording(ctx, perceiver, &spec, &episode, rendered).map_err(|source| {
            DatasetError::Record {
                sample: index,
                source,
            }
        })?;
        folder.put(RECORDING_FILE, &bytes)?;
    }
    folder.put("scene.json", spec.scene.to_json_string().as_bytes())?;
    folder.put(
        "states.json",
        &json::line(
            "states.json",
            &serde_json::json!({"format": "isolate-states/1", "states": states}),
        )?,
    )?;
    let episode_json = episode_json(
        index,
        &spec,
        args,
        &episode,
        &quality_before,
        &quality_after,
    )?;
    folder.put(
        "episode.json",
        &json::pretty("episode.json", &episode_json)?,
    )?;
    folder.put(
        "annotations.json",
        &json::line(
            "a sample's annotations.json",
            &serde_json::json!({"format": "isolate-sample-coco/1", "images": images, "annotations": annotations}),
        )?,
    )?;
    let checksums = folder.commit(&samples_dir.join(sample_name(index)))?;
    Ok((images.len(), checksums))
}

/// A sample's episode: every state's snapshot kept (and its trace, for a recording), and no
/// evaluation views of its own: each state is rendered once by [`write_sample`], with the
/// sample's cameras, and its quality taken from those very views.
fn episode_config(args: &DatasetArgs) -> EpisodeConfig {
    let mut config = EpisodeConfig::new(args.planner);
    config.record_snapshots = true;
    config.env.record_trace = args.rerun;
    config.evaluation_views = false;
    config
}

/// The image quality of state `k` of `episode` from the renderer's cameras (the sample's).
/// An episode records at least its first state, which is its last when no push was made;
/// with none there is nothing to score.
fn quality_at(
    ctx: &GpuContext,
    perceiver: &mut Perceiver,
    episode: &crate::episode::EpisodeResult,
    k: usize,
    interest: usize,
) -> Result<crate::quality::Quality, DatasetError> {
    let Some(snapshot) = episode.snapshots.get(k) else {
        return Ok(crate::quality::Quality::none());
    };
    let (views, amodal) = perceiver.renderer_mut().render_with_amodal(ctx, snapshot)?;
    Ok(crate::quality::score_with_amodal(
        snapshot, &views, &amodal, interest,
    ))
}

/// The files of one view of a state: colour (through JPEG when the appearance says so), IDs,
/// depth (with the dataset's noise) and, when asked, normals and object coordinates;
/// `at` is the sample, the state and the camera, for the depth noise's seed.
fn view_files(
    view: &crate::render::View,
    snapshot: &crate::scene::snapshot::Snapshot,
    args: &DatasetArgs,
    jpeg_quality: Option<u8>,
    state: &str,
    at: (usize, usize, usize),
    samples_dir: &Path,
) -> Result<Vec<(String, Vec<u8>)>, DatasetError> {
    let (index, state_index, cam_index) = at;
    let name = &view.camera.name;
    let mut encoded = vec![
        (
            format!("{state}-{name}.png"),
            match jpeg_quality {
                Some(q) => files::colour_png_via_jpeg(view, q),
                None => files::colour_png(view),
            },
        ),
        (format!("{state}-{name}-ids.png"), files::ids_png(view)),
        (
            format!("{state}-{name}-depth.png"),
            depth_png_with_noise(view, args, index, state_index, cam_index),
        ),
    ];
    if args.normals || args.nocs {
        let (normals, coords) = super::surface::normals_and_coordinates(view, snapshot);
        let (w, h) = (view.camera.width_px, view.camera.height_px);
        if args.normals {
            encoded.push((
                format!("{state}-{name}-normals.png"),
                super::surface::rgb16_png(&normals, w, h, |n| (n + 1.0) * 0.5),
            ));
        }
        if args.nocs {
            encoded.push((
                format!("{state}-{name}-nocs.png"),
                super::surface::rgb16_png(&coords, w, h, |c| c),
            ));
        }
    }
    encoded
        .into_iter()
        .map(|(file, bytes)| {
            let bytes = bytes.map_err(|source| DatasetError::Encode {
                path: samples_dir.join(sample_name(index)).join(&file),
                source,
            })?;
            Ok((file, bytes))
        })
        .collect()
}

/// A sample's `episode.json`: how it was drawn, the pushes, the metrics (without wall
/// times, which differ from run to run: the files keep only what the seed determines) and
/// the quality before and after.
fn episode_json(
    index: usize,
    spec: &super::SampleSpec,
    args: &DatasetArgs,
    episode: &crate::episode::EpisodeResult,
    quality_before: &crate::quality::Quality,
    quality_after: &crate::quality::Quality,
) -> Result<serde_json::Value, DatasetError> {
    let pushes: Vec<&crate::physics::Push> = episode
        .manipulations
        .iter()
        .map(|m| &m.planned.push)
        .collect();
    let mut metrics = crate::fsutil::json::value("an episode's metrics", &episode.metrics)?;
    if let Some(m) = metrics.as_object_mut() {
        m.remove("wall_time_s");
    }
    Ok(serde_json::json!({
        "format": "isolate-sample/1",
        "sample": index,
        "generator": spec.generator,
        "drawn": spec.drawn,
        "planner": args.planner,
        "lighting": spec.lighting,
        "cameras": spec.cameras,
        "pushes": pushes,
        "removed_by_hand": episode.manipulations.iter().filter_map(|m| m.removed_by_hand).collect::<Vec<_>>(),
        "metrics": metrics,
        "quality_before": quality_before,
        "quality_after": quality_after,
    }))
}

/// The recording in a sample folder (with `--rerun`).
pub(crate) const RECORDING_FILE: &str = "recording.rrd";

/// A sample's recording: every state with the sample's cameras and lighting (the states the
/// sample's images show with those very views, the others rendered for it).
fn recording(
    ctx: &GpuContext,
    perceiver: &mut Perceiver,
    spec: &super::SampleSpec,
    episode: &crate::episode::EpisodeResult,
    mut rendered: BTreeMap<usize, ViewSet>,
) -> Result<Vec<u8>, crate::record::RecordError> {
    let mut states = Vec::with_capacity(episode.states.len());
    for (k, state) in episode.states.iter().enumerate() {
        let views = match rendered.remove(&k) {
            Some(views) => views,
            None => perceiver.renderer_mut().render(ctx, &state.snapshot)?,
        };
        states.push(crate::episode::RecordedState {
            views,
            ..state.clone()
        });
    }
    let log = crate::record::EpisodeLog {
        scene: &spec.scene.name,
        planner: &episode.planner,
        states: &states,
        manipulations: &episode.manipulations,
    };
    let writer = crate::record::RrdWriter::new()?;
    writer.add(0, &log)?;
    writer.finish()
}

/// The depth PNG of a view, with `args.depth_noise_mm` of Gaussian noise where something
/// was drawn; the noise is drawn from the seed, the sample, the state and the camera.
fn depth_png_with_noise(
    view: &crate::render::View,
    args: &DatasetArgs,
    sample: usize,
    state: usize,
    camera: usize,
) -> Result<Vec<u8>, image::ImageError> {
    if args.depth_noise_mm <= 0.0 {
        return files::depth_png(view);
    }
    use rand::{Rng, SeedableRng};
    let seed = args.seed
        ^ (sample as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (state as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9)
        ^ (camera as u64 + 1).wrapping_mul(0x94D0_49BB_1331_11EB);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let sigma_m = args.depth_noise_mm * 1e-3;
    let mut noisy = view.clone();
    for d in &mut noisy.depth_m {
        // Box-Muller: a standard normal from two uniform draws.
        let (u1, u2): (f64, f64) = (rng.gen_range(f64::EPSILON..1.0), rng.gen());
        let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        if *d > 0.0 {
            *d = (f64::from(*d) + sigma_m * z).max(1e-3) as f32;
        }
    }
    files::depth_png(&noisy)
}

/// One written state: every brick's 6D pose and the robot's joints in it, and the cameras.
fn state_json(
    name: &str,
    index: usize,
    snapshot: &crate::scene::snapshot::Snapshot,
    cameras: &[crate::scene::camera::Camera],
) -> serde_json::Value {
    let bricks: Vec<serde_json::Value> = snapshot
        .bricks
        .iter()
        .map(|b| {
            serde_json::json!({
                "brick": b.index,
                "role": b.role,
                "size_m": snapshot.brick_size_m,
                "p_in_world_m": b.p_in_world.to_array(),
                "q_world_from_brick_xyzw": b.world_from_brick.to_array(),
            })
        })
        .collect();
    serde_json::json!({
        "state": name,
        "snapshot": index,
        "bricks": bricks,
        "robot": snapshot.robot.map(|r| serde_json::json!({
            "base_in_world_m": r.placement.base_in_world_m,
            "joints_rad": r.joints.0,
        })),
        "cameras": cameras.iter().map(|c| serde_json::json!({
            "name": c.name,
            "k": c.k,
            "world_from_camera": c.world_from_camera,
        })).collect::<Vec<_>>(),
    })
}

/// How far a generation run is: reported once the samples found on disk are verified
/// (`done` the ones kept), then after every sample written (from several threads).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// Samples of this shard complete.
    pub done: usize,
    /// Samples of this shard.
    pub total: usize,
}

/// What a generation run did.
#[derive(Clone, Debug, serde::Serialize)]
pub struct GenerateSummary {
    /// Samples in this shard.
    pub samples: usize,
    /// Of those, already complete from an earlier run (their checksums verified).
    pub resumed: usize,
    /// Samples found on disk that failed their checksums, each with why: written again.
    pub redone: Vec<(usize, String)>,
    /// Images written now (four cameras per state).
    pub images: usize,
    /// Wall seconds.
    pub seconds: f64,
}

/// Refuses `--rerun` in a build that makes no recordings, as an argument, before any work.
fn check_rerun(wanted: bool, built: bool) -> Result<(), ArgumentError> {
    if wanted && !built {
        return Err(ArgumentError::RerunNotBuilt(
            crate::record::RecordError::NotBuilt,
        ));
    }
    Ok(())
}

/// Removes the temporary sample folders a killed run left (the caller holds the lock, so
/// no other process is writing them).
fn remove_stale_temporaries(samples_dir: &Path) -> Result<(), DatasetError> {
    for entry in std::fs::read_dir(samples_dir).map_err(io(samples_dir))? {
        let entry = entry.map_err(io(samples_dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.ends_with(".tmp") {
            remove_entry(&entry.path())?;
        }
    }
    Ok(())
}

/// Refuses arguments no dataset can be made of, naming the flag.
fn check_arguments(args: &DatasetArgs, shard: Option<Shard>) -> Result<(), DatasetError> {
    if args.scenes == 0 {
        return Err(ArgumentError::NoScenes.into());
    }
    if !(args.depth_noise_mm.is_finite() && (0.0..=100.0).contains(&args.depth_noise_mm)) {
        return Err(ArgumentError::DepthNoise(args.depth_noise_mm).into());
    }
    if args.distractors > 50 {
        return Err(ArgumentError::Distractors(args.distractors).into());
    }
    if !crate::scene::SIZE_RANGE_PX.contains(&args.size_px) {
        return Err(ArgumentError::Size(args.size_px).into());
    }
    if args.scenes > MAX_SCENES {
        return Err(ArgumentError::TooManyScenes(args.scenes).into());
    }
    if let Some(s) = shard {
        let why = if s.count > MAX_SHARDS {
            Some(format!("at most {MAX_SHARDS} shards"))
        } else if s.count > args.scenes {
            Some(format!(
                "more shards than the {} samples of --scenes: some would write nothing",
                args.scenes
            ))
        } else {
            None
        };
        if let Some(why) = why {
            return Err(ArgumentError::Shards {
                index: s.index,
                count: s.count,
                why,
            }
            .into());
        }
    }
    Ok(())
}

/// The arguments an earlier run in `dir` left, against those `wanted`: the same dataset is
/// resumed, a smaller one of the same arguments extended (`wanted` says which sizes it
/// extends), and other arguments refused unless `force` (then, as after an earlier run
/// stopped before it wrote its arguments, what it wrote is removed).
fn settle_arguments(
    dir: &OutputDir,
    out: &Path,
    wanted: &mut ArgumentsFile,
    force: bool,
) -> Result<(), DatasetError> {
    let found = if dir.holds("arguments.json") {
        read_arguments(out)?
    } else {
        None
    };
    match found {
        Some(found) if found.same_dataset(wanted) => wanted.extended_from = found.extended_from,
        Some(found) if found.extends_to(wanted) => {
            // More samples of the same dataset: the ones there are kept, the rest added.
            wanted.extended_from = found.extended_from;
            wanted.extended_from.push(found.arguments.scenes);
        }
        Some(found) if !force => {
            let smaller = found.extends_to(&ArgumentsFile {
                arguments: DatasetArgs {
                    scenes: usize::MAX,
                    ..wanted.arguments.clone()
                },
                ..wanted.clone()
            });
            return Err(DatasetError::OtherArguments {
                path: out.to_path_buf(),
                found: if smaller {
                    format!(
                        "the same dataset with {} samples; --scenes {} would leave some out, and a larger --scenes adds samples",
                        found.arguments.scenes, wanted.arguments.scenes
                    )
                } else {
                    // The arguments found, as arguments.json holds them.
                    String::from_utf8_lossy(&crate::fsutil::json::compact(
                        "the arguments found",
                        &found,
                    )?)
                    .into_owned()
                },
            });
        }
        // Other arguments with --force, or an earlier run stopped before arguments.json.
        _ => dir.remove_own()?,
    }
    Ok(())
}

/// Generates (or resumes) a dataset in `out`.
///
/// The folder is locked for the whole run (a second process is refused); a sample found
/// on disk is kept only if every checksum in its record holds, and written again otherwise.
pub fn generate(
    ctx: &GpuContext,
    args: &DatasetArgs,
    shard: Option<Shard>,
    out: &Path,
    force: bool,
    on_progress: &(dyn Fn(Progress) + Sync),
) -> Result<GenerateSummary, DatasetError> {
    check_arguments(args, shard)?;
    check_rerun(args.rerun, crate::record::RrdWriter::available())?;
    let t0 = std::time::Instant::now();
    let mut wanted = ArgumentsFile {
        format: FORMAT.into(),
        arguments: args.clone(),
        shard,
        extended_from: Vec::new(),
    };
    let dir = OutputDir::open_for(out, "dataset", Policy::Resume, force, &DATASET_FILES)?;
    settle_arguments(&dir, out, &mut wanted, force)?;
    let samples_dir = dir.create_dir(Path::new("samples"))?;
    remove_stale_temporaries(&samples_dir)?;
    dir.write(
        Path::new("arguments.json"),
        &json::pretty("arguments.json", &wanted)?,
    )?;
    let mine: Vec<usize> = (0..args.scenes)
        .filter(|k| shard.is_none_or(|s| s.contains(*k)))
        .collect();
    let mut checksums: BTreeMap<usize, Checksums> = BTreeMap::new();
    let mut todo = Vec::new();
    let mut redone = Vec::new();
    for (k, state) in verify_all(&samples_dir, &mine) {
        match state {
            Found::Complete(c) => {
                checksums.insert(k, c);
            }
            Found::Missing => todo.push(k),
            Found::Corrupt(why) => {
                redone.push((k, why));
                todo.push(k);
            }
        }
    }
    let resumed = checksums.len();
    on_progress(Progress {
        done: resumed,
        total: mine.len(),
    });
    use rayon::prelude::*;
    let done = std::sync::atomic::AtomicUsize::new(resumed);
    let pool = PerceiverPool::new(ctx, args.size_px);
    let results: Vec<Result<(usize, usize, Checksums), DatasetError>> = todo
        .par_iter()
        .map(|&k| {
            let (n, c) =
                pool.with(|perceiver| write_sample(ctx, perceiver, args, k, &samples_dir))??;
            on_progress(Progress {
                done: done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1,
                total: mine.len(),
            });
            Ok((k, n, c))
        })
        .collect();
    let mut images = 0;
    for r in results {
        let (k, n, c) = r?;
        images += n;
        checksums.insert(k, c);
    }
    finish(&dir, &wanted, &checksums)?;
    Ok(GenerateSummary {
        samples: mine.len(),
        resumed,
        redone,
        images,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rerun_in_a_build_without_recordings_is_refused_naming_the_flag() {
        let e = check_rerun(true, false).unwrap_err().to_string();
        assert!(
            e.starts_with("--rerun: this isolate was built without rerun recordings"),
            "{e}"
        );
        assert!(!e.contains("sample"), "{e}");
        assert!(check_rerun(true, true).is_ok() && check_rerun(false, false).is_ok());
    }
}
