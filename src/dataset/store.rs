//! A dataset's files: sample folders written under a temporary name with a checksum record
//! and renamed into place, resumed only when every checksum holds, and the final
//! `annotations.json` and `manifest.json` streamed from the samples (memory stays that of
//! one sample however large the dataset).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::finish::finish;
use super::{
    coco_for_view, compact_json_bytes, io, json_bytes, sample_spec, ArgumentsFile, DatasetArgs,
    DatasetError, Shard, ViewRecord, FORMAT,
};
use crate::episode::{run_episode, EpisodeConfig, PerceiverPool};
use crate::fsutil::read::{
    read_own_file, read_own_text, sha256_own_file, DATASET_METADATA, SAMPLE_FILE,
};
use crate::fsutil::{OutputDir, Policy};
use crate::gpu::GpuContext;
use crate::render::{files, ViewSet};
use crate::vision::Perceiver;

/// The checksum record in every sample folder, in `sha256sum` format (`sha256sum -c
/// files.sha256` inside the folder checks it), written last before the folder is renamed.
pub const SAMPLE_RECORD: &str = "files.sha256";

/// The top-level entries of a dataset folder.
const DATASET_FILES: [&str; 6] = [
    "arguments.json",
    "samples",
    "annotations.json",
    "annotations",
    "manifest.json",
    "README.md",
];

/// File name -> SHA-256 (hex) of one sample's files.
pub type Checksums = BTreeMap<String, String>;

fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

pub(super) fn sample_name(k: usize) -> String {
    format!("{k:06}")
}

/// A sample folder being written: a fresh folder with an unpredictable name inside
/// `samples/`, renamed to `samples/NNNNNN` by [`SampleFolder::commit`].
struct SampleFolder {
    tmp: tempfile::TempDir,
    checksums: Checksums,
}

impl SampleFolder {
    fn new(samples_dir: &Path, k: usize) -> Result<SampleFolder, DatasetError> {
        let prefix = format!(".{}.", sample_name(k));
        let mut builder = tempfile::Builder::new();
        builder.prefix(&prefix).suffix(".tmp");
        #[cfg(unix)]
        builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o777));
        let tmp = builder.tempdir_in(samples_dir).map_err(io(samples_dir))?;
        Ok(SampleFolder {
            tmp,
            checksums: Checksums::new(),
        })
    }

    fn put(&mut self, name: &str, bytes: &[u8]) -> Result<(), DatasetError> {
        let path = self.tmp.path().join(name);
        (|| {
            let mut f = std::fs::File::create_new(&path)?;
            f.write_all(bytes)?;
            f.sync_all()
        })()
        .map_err(io(&path))?;
        self.checksums.insert(name.to_string(), sha256_hex(bytes));
        Ok(())
    }

    /// Writes the checksum record, syncs, and renames the folder to `final_dir` (replacing
    /// a folder that failed its checksums).
    fn commit(mut self, final_dir: &Path) -> Result<Checksums, DatasetError> {
        let record = record_text(&self.checksums);
        let checksums = std::mem::take(&mut self.checksums);
        self.put(SAMPLE_RECORD, record.as_bytes())?;
        let tmp_path = self.tmp.path().to_path_buf();
        crate::fsutil::sync_dir(&tmp_path).map_err(io(&tmp_path))?;
        if std::fs::symlink_metadata(final_dir).is_ok() {
            remove_entry(final_dir)?;
        }
        std::fs::rename(&tmp_path, final_dir).map_err(io(final_dir))?;
        let _ = self.tmp.keep();
        if let Some(parent) = final_dir.parent() {
            crate::fsutil::sync_dir(parent).map_err(io(parent))?;
        }
        Ok(checksums)
    }
}

fn remove_entry(path: &Path) -> Result<(), DatasetError> {
    let meta = std::fs::symlink_metadata(path).map_err(io(path))?;
    if meta.is_dir() {
        std::fs::remove_dir_all(path).map_err(io(path))
    } else {
        std::fs::remove_file(path).map_err(io(path))
    }
}

fn record_text(checksums: &Checksums) -> String {
    checksums
        .iter()
        .map(|(name, hex)| format!("{hex}  {name}\n"))
        .collect()
}

/// What a sample folder on disk is.
#[derive(Debug)]
pub(super) enum Found {
    /// Complete: every file its record lists, with that checksum, and nothing else.
    Complete(Checksums),
    /// No folder.
    Missing,
    /// A folder that fails its record, and why.
    Corrupt(String),
}

/// Checks a sample folder against its checksum record.
pub(super) fn verify_sample(dir: &Path) -> Found {
    let Ok(meta) = std::fs::symlink_metadata(dir) else {
        return Found::Missing;
    };
    if !meta.is_dir() {
        return Found::Corrupt("not a folder".into());
    }
    let record = match read_own_text(&dir.join(SAMPLE_RECORD), DATASET_METADATA) {
        Ok(r) => r,
        Err(e) if e.is_not_found() => return Found::Corrupt(format!("no {SAMPLE_RECORD}")),
        Err(e) => return Found::Corrupt(e.to_string()),
    };
    let mut checksums = Checksums::new();
    for line in record.lines() {
        let Some((hex, name)) = line.split_once("  ") else {
            return Found::Corrupt(format!("{SAMPLE_RECORD}: malformed line {line:?}"));
        };
        checksums.insert(name.to_string(), hex.to_string());
    }
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Found::Corrupt("unreadable".into());
    };
    let mut present: Vec<String> = entries
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .filter(|n| n != SAMPLE_RECORD)
        .collect();
    present.sort();
    let listed: Vec<&String> = checksums.keys().collect();
    if present.iter().collect::<Vec<_>>() != listed {
        let missing = listed.iter().filter(|n| !present.contains(n)).count();
        let extra = present.len() + missing - listed.len();
        return Found::Corrupt(format!(
            "{missing} of its {} files missing, {extra} not in {SAMPLE_RECORD}",
            listed.len()
        ));
    }
    for (name, hex) in &checksums {
        match sha256_own_file(&dir.join(name), SAMPLE_FILE) {
            Ok(found) if found == *hex => {}
            Ok(_) => return Found::Corrupt(format!("{name}: checksum differs")),
            Err(e) => return Found::Corrupt(e.to_string()),
        }
    }
    Found::Complete(checksums)
}

/// Runs one sample and writes its folder (atomically: temporary name, then rename).
fn write_sample(
    ctx: &GpuContext,
    perceiver: &mut Perceiver,
    args: &DatasetArgs,
    index: usize,
    samples_dir: &Path,
) -> Result<(usize, Checksums), DatasetError> {
    let spec = sample_spec(args, index)?;
    perceiver.renderer_mut().set_lighting(spec.lighting);
    let mut config = EpisodeConfig::new(args.planner);
    config.record_snapshots = true;
    let episode = run_episode(ctx, perceiver, &spec.scene, &config).map_err(|source| {
        DatasetError::Episode {
            sample: index,
            source: Box::new(source),
        }
    })?;
    let mut folder = SampleFolder::new(samples_dir, index)?;
    let interest = spec.scene.interest_index().unwrap_or(usize::MAX);
    let mut images = Vec::new();
    let mut annotations = Vec::new();
    let mut n_images = 0;
    let mut states = Vec::new();
    for (state_index, state) in args.states.select(episode.snapshots.len()) {
        let snapshot = &episode.snapshots[state_index];
        states.push(state_json(&state, state_index, snapshot, &spec.cameras));
        let (views, amodal): (ViewSet, _) =
            perceiver
                .renderer_mut()
                .render_with_amodal(ctx, snapshot, &spec.cameras)?;
        let quality =
            crate::quality::score(ctx, perceiver.renderer_mut(), snapshot, &views, interest)?;
        for (cam_index, view) in views.views.iter().enumerate() {
            let name = &view.camera.name;
            let encoded = [
                (format!("{state}-{name}.png"), files::colour_png(view)),
                (format!("{state}-{name}-ids.png"), files::ids_png(view)),
                (
                    format!("{state}-{name}-depth.png"),
                    depth_png_with_noise(view, args, index, state_index, cam_index),
                ),
            ];
            for (file, bytes) in encoded {
                let bytes = bytes.map_err(|e| DatasetError::Parse {
                    path: samples_dir.join(sample_name(index)).join(&file),
                    message: format!("encoding failed: {e}"),
                })?;
                folder.put(&file, &bytes)?;
            }
            n_images += 1;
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
    }
    folder.put("scene.json", spec.scene.to_json_string().as_bytes())?;
    folder.put(
        "states.json",
        &compact_json_bytes(&serde_json::json!({"format": "isolate-states/1", "states": states})),
    )?;
    let pushes: Vec<&crate::physics::Push> = episode
        .manipulations
        .iter()
        .map(|m| &m.planned.push)
        .collect();
    // Wall time differs from run to run: the files keep only what the seed determines.
    let mut metrics = serde_json::to_value(&episode.metrics).unwrap_or_default();
    if let Some(m) = metrics.as_object_mut() {
        m.remove("wall_time_s");
    }
    let episode_json = serde_json::json!({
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
        "quality_before": episode.quality_before,
        "quality_after": episode.quality_after,
    });
    folder.put("episode.json", &json_bytes(&episode_json))?;
    folder.put(
        "annotations.json",
        &compact_json_bytes(&serde_json::json!({"format": "isolate-sample-coco/1", "images": images, "annotations": annotations})),
    )?;
    let checksums = folder.commit(&samples_dir.join(sample_name(index)))?;
    Ok((n_images, checksums))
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
    snapshot: &crate::physics::Snapshot,
    cameras: &[crate::render::Camera],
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

pub(super) fn read_arguments(dir: &Path) -> Result<Option<ArgumentsFile>, DatasetError> {
    let path = dir.join("arguments.json");
    let text = match read_own_file(&path, DATASET_METADATA) {
        Ok(t) => t,
        Err(e) if e.is_not_found() => return Ok(None),
        Err(e) => return Err(e.into()),
    };
    serde_json::from_slice(&text)
        .map(Some)
        .map_err(|e| DatasetError::Parse {
            path,
            message: e.to_string(),
        })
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

/// Verifies the samples `wanted` found in `samples_dir`, in parallel.
fn verify_all(samples_dir: &Path, wanted: &[usize]) -> Vec<(usize, Found)> {
    use rayon::prelude::*;
    wanted
        .par_iter()
        .map(|&k| (k, verify_sample(&samples_dir.join(sample_name(k)))))
        .collect()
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
    progress: &indicatif::ProgressBar,
    on_sample: &(dyn Fn(usize) + Sync),
) -> Result<GenerateSummary, DatasetError> {
    if args.scenes == 0 {
        return Err(DatasetError::Arguments(
            "--scenes must be at least 1".into(),
        ));
    }
    if !(args.depth_noise_mm.is_finite() && (0.0..=100.0).contains(&args.depth_noise_mm)) {
        return Err(DatasetError::Arguments(format!(
            "--depth-noise-mm {}: the noise's standard deviation must be 0 to 100 mm",
            args.depth_noise_mm
        )));
    }
    if args.distractors > 50 {
        return Err(DatasetError::Arguments(format!(
            "--distractors {}: at most 50 a sample",
            args.distractors
        )));
    }
    if !crate::render::SIZE_RANGE_PX.contains(&args.size_px) {
        return Err(DatasetError::Arguments(format!(
            "--size {}: images must be 32 to 1024 pixels",
            args.size_px
        )));
    }
    let t0 = std::time::Instant::now();
    let mut wanted = ArgumentsFile {
        format: FORMAT.into(),
        arguments: args.clone(),
        shard,
        extended_from: Vec::new(),
    };
    let dir = OutputDir::open_for(out, "dataset", Policy::Resume, force, &DATASET_FILES)?;
    let found = if dir.holds("arguments.json") {
        read_arguments(out)?
    } else {
        None
    };
    match found {
        Some(found) if found.same_dataset(&wanted) => wanted.extended_from = found.extended_from,
        Some(found) if found.extends_to(&wanted) => {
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
                    serde_json::to_string(&found).unwrap_or_default()
                },
            });
        }
        // Other arguments with --force, or an earlier run stopped before arguments.json.
        _ => dir.remove_own()?,
    }
    let samples_dir = dir.create_dir(Path::new("samples"))?;
    remove_stale_temporaries(&samples_dir)?;
    dir.write(Path::new("arguments.json"), &json_bytes(&wanted))?;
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
    progress.set_length(mine.len() as u64);
    progress.set_position(resumed as u64);
    use rayon::prelude::*;
    let done = std::sync::atomic::AtomicUsize::new(resumed);
    let pool = PerceiverPool::new(ctx, args.size_px);
    let results: Vec<Result<(usize, usize, Checksums), DatasetError>> = todo
        .par_iter()
        .map(|&k| {
            let (n, c) = pool
                .with(|perceiver| write_sample(ctx, perceiver, args, k, &samples_dir))
                .map_err(|e| DatasetError::Arguments(e.to_string()))??;
            progress.inc(1);
            on_sample(done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1);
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

/// What a merge did.
#[derive(Clone, Debug)]
pub struct MergeSummary {
    /// Samples in the merged dataset.
    pub samples: usize,
    /// Whether `out` already held this merge, complete and verified (nothing was written).
    pub already_merged: bool,
}

/// The samples of a finished dataset folder (`manifest.json` present), by index.
fn manifest_samples(dir: &Path) -> Result<Option<(ArgumentsFile, Vec<usize>)>, DatasetError> {
    let Some(arguments) = read_arguments(dir)? else {
        return Ok(None);
    };
    let path = dir.join("manifest.json");
    let text = match read_own_text(&path, DATASET_METADATA) {
        Ok(t) => t,
        Err(e) if e.is_not_found() => return Ok(None),
        Err(e) => return Err(e.into()),
    };
    let manifest: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| DatasetError::Parse {
            path: path.clone(),
            message: e.to_string(),
        })?;
    let indices = manifest["samples"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|s| s["index"].as_u64().map(|k| k as usize))
                .collect()
        })
        .unwrap_or_default();
    Ok(Some((arguments, indices)))
}

/// Refuses a shard whose `manifest.json` is missing (not finished) or was written by another
/// format or version of this program.
fn check_manifest_version(d: &Path) -> Result<(), DatasetError> {
    let path = d.join("manifest.json");
    let text = match read_own_file(&path, DATASET_METADATA) {
        Ok(t) => t,
        Err(e) if e.is_not_found() => {
            return Err(DatasetError::Merge(format!(
                "{} is not finished (no manifest.json)",
                d.display()
            )))
        }
        Err(e) => return Err(e.into()),
    };
    #[derive(serde::Deserialize)]
    struct Head {
        format: Option<serde_json::Value>,
        version: Option<serde_json::Value>,
    }
    let head: Head = serde_json::from_slice(&text).map_err(|e| DatasetError::Parse {
        path: path.clone(),
        message: e.to_string(),
    })?;
    let ours = env!("CARGO_PKG_VERSION");
    let (format, version) = (
        head.format.as_ref().and_then(|f| f.as_str()),
        head.version.as_ref().and_then(|v| v.as_str()),
    );
    if format != Some(FORMAT) || version != Some(ours) {
        let show = |v: &Option<serde_json::Value>| {
            v.as_ref().map_or("missing".to_string(), |v| {
                v.to_string().chars().take(60).collect()
            })
        };
        return Err(DatasetError::Merge(format!(
            "{}: format {} and version {}, and this is isolate {ours} merging \"{FORMAT}\": make every shard with the same version (or resume it with this one)",
            path.display(),
            show(&head.format),
            show(&head.version)
        )));
    }
    Ok(())
}

/// Merges shard outputs into one dataset equal to an unsharded run. Run again on its own
/// complete output, it verifies it and writes nothing.
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<MergeSummary, DatasetError> {
    let mut base: Option<DatasetArgs> = None;
    let mut extended_from: Option<Vec<usize>> = None;
    let mut seen: BTreeMap<usize, PathBuf> = BTreeMap::new();
    let mut holds = Vec::new();
    for d in dirs {
        crate::fsutil::refuse_overlap(d, out, "a shard being merged")?;
        if !d.is_dir() {
            return Err(DatasetError::Merge(format!(
                "{} is not a folder",
                d.display()
            )));
        }
        // Held until the merge is written: no shard changes while it is read.
        holds.push(crate::fsutil::SourceLock::acquire(d)?);
        let found = read_arguments(d)?.ok_or_else(|| {
            DatasetError::Merge(format!("{} holds no arguments.json", d.display()))
        })?;
        if found.format != FORMAT {
            return Err(DatasetError::Merge(format!(
                "{}: format {:?}, and this isolate merges {FORMAT:?} (shards must be made by the same version as the merge)",
                d.join("arguments.json").display(),
                found.format
            )));
        }
        check_manifest_version(d)?;
        // The history of the first shard (shards extended alike share it).
        extended_from.get_or_insert_with(|| found.extended_from.clone());
        match &base {
            None => base = Some(found.arguments.clone()),
            Some(b) if *b != found.arguments => {
                return Err(DatasetError::Merge(format!(
                    "{} was made with other arguments",
                    d.display()
                )))
            }
            _ => {}
        }
        let samples = d.join("samples");
        for entry in std::fs::read_dir(&samples).map_err(io(&samples))? {
            let entry = entry.map_err(io(&samples))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            if let Ok(k) = name.parse::<usize>() {
                if let Some(prev) = seen.insert(k, entry.path()) {
                    return Err(DatasetError::Merge(format!(
                        "sample {k} is in {} and {}",
                        prev.display(),
                        d.display()
                    )));
                }
            }
        }
    }
    let args = base.ok_or_else(|| DatasetError::Merge("no shard folders given".into()))?;
    let missing: Vec<usize> = (0..args.scenes).filter(|k| !seen.contains_key(k)).collect();
    if !missing.is_empty() {
        return Err(DatasetError::Merge(format!(
            "samples {missing:?} are in no shard"
        )));
    }
    // Every shard sample is checked before anything is written.
    let sources: Vec<(usize, PathBuf, Checksums)> = {
        use rayon::prelude::*;
        let found: Vec<(usize, PathBuf, Found)> = seen
            .par_iter()
            .map(|(k, p)| (*k, p.clone(), verify_sample(p)))
            .collect();
        let mut sources = Vec::new();
        for (k, from, f) in found {
            let why = match f {
                Found::Complete(files) => {
                    sources.push((k, from, files));
                    continue;
                }
                Found::Missing => "missing".to_string(),
                Found::Corrupt(why) => why,
            };
            return Err(DatasetError::Merge(format!(
                "{} fails its checksums ({why}); run that shard again (it writes the sample again)",
                from.display()
            )));
        }
        sources
    };
    let wanted = ArgumentsFile {
        format: FORMAT.into(),
        arguments: args.clone(),
        shard: None,
        extended_from: extended_from.unwrap_or_default(),
    };
    let all: Vec<usize> = seen.keys().copied().collect();
    let dir = OutputDir::open_for(out, "dataset merge", Policy::Resume, force, &DATASET_FILES)?;
    if dir.holds("manifest.json") && !force {
        if let Some((found, indices)) = manifest_samples(out)? {
            let samples_dir = out.join("samples");
            let intact = found == wanted
                && indices == all
                && verify_all(&samples_dir, &all)
                    .iter()
                    .all(|(_, f)| matches!(f, Found::Complete(_)));
            if intact {
                return Ok(MergeSummary {
                    samples: all.len(),
                    already_merged: true,
                });
            }
        }
    }
    dir.remove_own()?;
    let samples_dir = dir.create_dir(Path::new("samples"))?;
    dir.write(Path::new("arguments.json"), &json_bytes(&wanted))?;
    let mut checksums = BTreeMap::new();
    for (k, from, files) in &sources {
        let mut folder = SampleFolder::new(&samples_dir, *k)?;
        for (name, hex) in files {
            let p = from.join(name);
            let bytes = read_own_file(&p, SAMPLE_FILE)?;
            if sha256_hex(&bytes) != *hex {
                return Err(DatasetError::Merge(format!(
                    "{} changed while it was copied",
                    p.display()
                )));
            }
            folder.put(name, &bytes)?;
        }
        checksums.insert(*k, folder.commit(&samples_dir.join(sample_name(*k)))?);
    }
    finish(&dir, &wanted, &checksums)?;
    Ok(MergeSummary {
        samples: all.len(),
        already_merged: false,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn folder_with(files: &[(&str, &[u8])]) -> (tempfile::TempDir, PathBuf) {
        let tmp = tempfile::tempdir().unwrap();
        let mut f = SampleFolder::new(tmp.path(), 3).unwrap();
        for (name, bytes) in files {
            f.put(name, bytes).unwrap();
        }
        let dir = tmp.path().join("000003");
        f.commit(&dir).unwrap();
        (tmp, dir)
    }

    #[test]
    fn a_committed_sample_verifies_and_any_change_is_found() {
        let (_tmp, dir) = folder_with(&[("a.png", b"aaa"), ("b.json", b"{}")]);
        assert!(matches!(verify_sample(&dir), Found::Complete(c) if c.len() == 2));
        std::fs::write(dir.join("a.png"), b"aab").unwrap();
        assert!(
            matches!(verify_sample(&dir), Found::Corrupt(ref w) if w.contains("a.png")),
            "{:?}",
            verify_sample(&dir)
        );
        std::fs::write(dir.join("a.png"), b"aaa").unwrap();
        std::fs::remove_file(dir.join("b.json")).unwrap();
        assert!(
            matches!(verify_sample(&dir), Found::Corrupt(ref w) if w.contains("1 of its 2 files missing"))
        );
        std::fs::write(dir.join("b.json"), b"{}").unwrap();
        std::fs::write(dir.join("extra"), b"").unwrap();
        assert!(matches!(verify_sample(&dir), Found::Corrupt(_)));
        std::fs::remove_file(dir.join(SAMPLE_RECORD)).unwrap();
        assert!(matches!(verify_sample(&dir), Found::Corrupt(ref w) if w.contains(SAMPLE_RECORD)));
    }

    #[test]
    fn the_record_is_in_sha256sum_format() {
        let (_tmp, dir) = folder_with(&[("a.png", b"abc")]);
        let record = std::fs::read_to_string(dir.join(SAMPLE_RECORD)).unwrap();
        assert_eq!(
            record,
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad  a.png\n"
        );
    }
}
