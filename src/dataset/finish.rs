//! The files written once every sample is complete, streamed from the samples (one
//! sample's fragment in memory at a time): the COCO annotations (`annotations.json`, or
//! `annotations/train.json`, `val.json`, `test.json` with a split), `manifest.json`, and
//! the dataset card `README.md`.

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::sample_folder::{sample_name, Checksums};
use super::{
    io, ArgumentsFile, DatasetError, CATEGORY_DISTRACTOR, CATEGORY_ROBOT, FORMAT, SPLIT_NAMES,
};
use crate::fsutil::{AtomicFile, OutputDir};

/// The categories, by id.
pub(crate) const CATEGORIES: [(u32, &str, &str); 4] = [
    (1, "interest", "brick"),
    (2, "noise", "brick"),
    (CATEGORY_ROBOT, "robot", "robot"),
    (CATEGORY_DISTRACTOR, "distractor", "object"),
];

/// A writer that hashes what passes through it.
struct Hashing<W> {
    inner: W,
    hash: Sha256,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// What one COCO file holds.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub(crate) struct FileCounts {
    /// Samples.
    pub samples: usize,
    /// Images (a state seen by a camera).
    pub images: usize,
    /// Annotations per category name.
    pub annotations: BTreeMap<String, usize>,
    /// SHA-256 of the file.
    pub sha256: String,
}

/// One list (`images` or `annotations`) of sample `k`'s fragment.
fn fragment(out: &Path, k: usize, key: &str) -> Result<Vec<serde_json::Value>, DatasetError> {
    let path = out
        .join("samples")
        .join(sample_name(k))
        .join("annotations.json");
    let text = crate::fsutil::read::read_own_text(&path, crate::fsutil::read::DATASET_METADATA)?;
    let mut frag: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| DatasetError::Parse {
            path: path.clone(),
            message: e.to_string(),
        })?;
    match frag.get_mut(key).map(serde_json::Value::take) {
        Some(serde_json::Value::Array(items)) => Ok(items),
        _ => Err(DatasetError::Parse {
            path,
            message: format!("no `{key}` list"),
        }),
    }
}

/// Streams one COCO file of `samples` (in index order) into `rel`.
fn write_coco(
    dir: &OutputDir,
    rel: &Path,
    args: &ArgumentsFile,
    split: Option<&str>,
    samples: &[usize],
) -> Result<FileCounts, DatasetError> {
    let out = dir.path();
    let (path, file) = dir.create(rel)?;
    let mut w = Hashing {
        inner: file,
        hash: Sha256::new(),
    };
    let names: BTreeMap<u64, &str> = CATEGORIES
        .iter()
        .map(|(id, name, _)| (u64::from(*id), *name))
        .collect();
    let mut counts = FileCounts {
        samples: samples.len(),
        ..FileCounts::default()
    };
    for (_, name, _) in CATEGORIES {
        counts.annotations.insert(name.to_string(), 0);
    }
    // COCO has no place for a format key at the top; it goes into `info`.
    let info = serde_json::json!({
        "description": "isolate training images",
        "format": FORMAT,
        "version": env!("CARGO_PKG_VERSION"),
        "seed": args.arguments.seed,
        "split": split,
    });
    let categories: Vec<serde_json::Value> = CATEGORIES
        .iter()
        .map(|(id, name, sup)| serde_json::json!({"id": id, "name": name, "supercategory": sup}))
        .collect();
    let io_err = |e: std::io::Error| DatasetError::Io {
        path: path.clone(),
        source: e,
    };
    {
        let w = &mut w;
        let put = |w: &mut Hashing<AtomicFile>, s: &str| w.write_all(s.as_bytes());
        let value = |w: &mut Hashing<AtomicFile>, v: &serde_json::Value| {
            serde_json::to_writer(&mut *w, v).map_err(std::io::Error::from)
        };
        put(w, "{\n\"info\": ").map_err(io_err)?;
        value(w, &info).map_err(io_err)?;
        for key in ["images", "annotations"] {
            put(w, &format!(",\n\"{key}\": [")).map_err(io_err)?;
            let mut first = true;
            for &k in samples {
                for item in fragment(out, k, key)? {
                    if key == "images" {
                        counts.images += 1;
                    } else if let Some(name) =
                        item["category_id"].as_u64().and_then(|c| names.get(&c))
                    {
                        *counts.annotations.entry(name.to_string()).or_default() += 1;
                    }
                    put(w, if first { "\n" } else { ",\n" }).map_err(io_err)?;
                    value(w, &item).map_err(io_err)?;
                    first = false;
                }
            }
            put(w, "\n]").map_err(io_err)?;
        }
        put(w, ",\n\"categories\": ").map_err(io_err)?;
        value(w, &serde_json::Value::from(categories)).map_err(io_err)?;
        put(w, "\n}\n").map_err(io_err)?;
    }
    counts.sha256 = crate::fsutil::read::hex(&w.hash.finalize());
    w.inner.commit().map_err(io_err)?;
    Ok(counts)
}

/// The COCO files of a dataset made with `args`: `annotations.json`, or one a split.
pub(crate) fn coco_files(args: &ArgumentsFile) -> Vec<(Option<&'static str>, PathBuf)> {
    match args.arguments.split {
        None => vec![(None, PathBuf::from("annotations.json"))],
        Some(_) => SPLIT_NAMES
            .iter()
            .map(|s| {
                (
                    Some(*s),
                    PathBuf::from("annotations").join(format!("{s}.json")),
                )
            })
            .collect(),
    }
}

/// Writes the COCO files, `README.md` and, last, `manifest.json` from the complete samples.
pub(crate) fn finish(
    dir: &OutputDir,
    args: &ArgumentsFile,
    samples: &BTreeMap<usize, Checksums>,
) -> Result<(), DatasetError> {
    let a = &args.arguments;
    let assigned = a.split.map(|s| s.assign(a.scenes));
    let split_of = |k: usize| assigned.as_ref().and_then(|v| v.get(k).copied());
    let mut files = BTreeMap::new();
    for (split, rel) in coco_files(args) {
        let mine: Vec<usize> = samples
            .keys()
            .copied()
            .filter(|&k| split.is_none() || split_of(k).map(|i| SPLIT_NAMES[i]) == split)
            .collect();
        let counts = write_coco(dir, &rel, args, split, &mine)?;
        files.insert(rel.to_string_lossy().into_owned(), counts);
    }
    // The card before the manifest: the manifest is what marks the dataset finished (a
    // merge run again on a folder with one returns at once), so it is written last.
    dir.write(Path::new("README.md"), card(args, &files).as_bytes())?;
    let (manifest_path, mut m) = dir.create(Path::new("manifest.json"))?;
    let head = serde_json::json!({
        "format": FORMAT,
        "version": env!("CARGO_PKG_VERSION"),
        "arguments": a,
        "seed": a.seed,
        "shard": args.shard,
        "extended_from": args.extended_from,
        "annotation_files": files,
    });
    let written = (|| -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(&head).map_err(std::io::Error::from)?;
        // The object without its closing brace, then the samples, one per line.
        m.write_all(text.trim_end().trim_end_matches('}').trim_end().as_bytes())?;
        m.write_all(b",\n  \"samples\": [")?;
        for (i, (k, sums)) in samples.iter().enumerate() {
            let entry = serde_json::json!({
                "index": k,
                "status": "complete",
                "split": split_of(*k).map(|s| SPLIT_NAMES[s]),
                "files": sums,
            });
            m.write_all(if i == 0 { b"\n    " } else { b",\n    " })?;
            serde_json::to_writer(&mut m, &entry).map_err(std::io::Error::from)?;
        }
        m.write_all(b"\n  ]\n}\n")?;
        Ok(())
    })();
    written.map_err(io(&manifest_path))?;
    m.commit().map_err(io(&manifest_path))?;
    Ok(())
}

/// The command line that makes this dataset.
fn command_line(args: &ArgumentsFile) -> String {
    let a = &args.arguments;
    let mut c = format!(
        "isolate dataset --scenes {} --seed {} --planner {} --states {} --size {} --rle {}",
        a.scenes,
        a.seed,
        a.planner,
        a.states,
        a.size_px,
        match a.rle {
            super::RleFormat::Uncompressed => "uncompressed",
            super::RleFormat::Compressed => "compressed",
        }
    );
    if let Some(s) = a.split {
        c.push_str(&format!(" --split {},{},{}", s.train, s.val, s.test));
    }
    if a.amodal {
        c.push_str(" --amodal");
    }
    if a.distractors > 0 {
        c.push_str(&format!(" --distractors {}", a.distractors));
    }
    if a.depth_noise_mm > 0.0 {
        c.push_str(&format!(" --depth-noise-mm {}", a.depth_noise_mm));
    }
    if let Some(s) = args.shard {
        c.push_str(&format!(" --shard {}/{}", s.index, s.count));
    }
    c.push_str(" --out DIR");
    c
}

/// The dataset card: what made it, what it holds, how to load it.
fn card(args: &ArgumentsFile, files: &BTreeMap<String, FileCounts>) -> String {
    use std::fmt::Write as _;
    let a = &args.arguments;
    let mut t = String::new();
    let _ = writeln!(t, "# isolate training images\n");
    let _ = writeln!(
        t,
        "Made by isolate {} (dataset format `{FORMAT}`) with:\n\n```sh\n{}\n```\n",
        env!("CARGO_PKG_VERSION"),
        command_line(args)
    );
    if !args.extended_from.is_empty() {
        let _ = writeln!(
            t,
            "Extended from {} samples (the samples already there were kept).\n",
            args.extended_from
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", then ")
        );
    }
    let distractors = if a.distractors > 0 {
        format!(
            ", and 0 to {} distractors (other Duplo shapes in other colours, which the planners do not see and push aside as they pass)",
            a.distractors
        )
    } else {
        String::new()
    };
    let depth_noise = if a.depth_noise_mm > 0.0 {
        format!(
            " The depth images carry Gaussian noise of {} mm standard deviation.",
            a.depth_noise_mm
        )
    } else {
        String::new()
    };
    let _ = writeln!(
        t,
        "Each sample is a random scene of Duplo 2x2 bricks (one green object of interest, blue noise{distractors}) isolated by the `{}` planner pushing with a simulated KUKA youBot; the states `{}` of each episode are seen by four {} x {} px cameras (`top`, `eval-1`, `eval-2`, `eval-3`). The brick colours, light, table top (colour and wood grain), background colour, camera poses and fields of view are drawn from the seed and the sample's index, and each sample's `episode.json` records them under `drawn`.{depth_noise}\n",
        a.planner, a.states, a.size_px, a.size_px
    );
    appearance_section(&mut t, a.appearance);
    let _ = writeln!(t, "## Contents\n");
    let _ = writeln!(
        t,
        "| file | samples | images | interest | noise | robot | distractor |\n|---|---|---|---|---|---|---|"
    );
    for (name, c) in files {
        let n = |k: &str| c.annotations.get(k).copied().unwrap_or(0);
        let _ = writeln!(
            t,
            "| `{name}` | {} | {} | {} | {} | {} | {} |",
            c.samples,
            c.images,
            n("interest"),
            n("noise"),
            n("robot"),
            n("distractor")
        );
    }
    let _ = writeln!(
        t,
        "\nThe last three columns count annotations (visible instances).\n"
    );
    let _ = writeln!(t, "## Files\n");
    let _ = writeln!(
        t,
        "- `samples/NNNNNN/<state>-<camera>.png`: colour, RGB 8-bit.\n\
         - `samples/NNNNNN/<state>-<camera>-ids.png`: instance IDs, 16-bit grey: 0 background, 1 table, 2 + brick index a brick, 65280 + part index a part of the robot.\n\
         - `samples/NNNNNN/<state>-<camera>-depth.png`: depth along each camera's optical axis, 16-bit millimetres, 0 where nothing was drawn.\n\
         - with `--normals` and `--nocs`, `samples/NNNNNN/<state>-<camera>-normals.png` and `-nocs.png`: 16-bit RGB; normals in the camera frame as (n + 1) / 2 of 65535 (bricks and table; 0 elsewhere), object coordinates as each brick pixel's point in its brick's frame normalised by its box (studs included) to 0-1 of 65535 (0 off the bricks).\n\
         - `samples/NNNNNN/scene.json` (the scene, `isolate-scene/1`, replayable with `isolate run --scene`), `episode.json` (generator, lighting, cameras, pushes, metrics), `states.json` (every written state: each brick's pose and the robot's joints, each camera's K and pose), `annotations.json` (the sample's COCO images and annotations), `files.sha256` (`sha256sum -c files.sha256` checks the sample).\n\
         - {}: COCO, categories 1 interest, 2 noise, 3 robot, 4 distractor; ids from 1; masks as {} RLE; each image carries `k` (intrinsics, pixels) and `world_from_camera` (OpenCV camera frame to the world frame, metres). K's pixel coordinates put the origin at the top-left corner of the top-left pixel, so pixel (i, j) spans u in [i, i + 1] and its centre is u = i + 0.5 (`cx` is half the width); OpenCV puts pixel centres at whole numbers: subtract 0.5 from `cx` and `cy` before `cv2.projectPoints` or `cv2.undistort`. Each brick's annotation (and `hidden` entry) carries its pose in the camera frame as BOP writes it, `cam_R_m2c` (row-major rotation from the brick's frame, its box's centre with z up through its studs, to the camera's) and `cam_t_m2c` (millimetres), and `box_corners_px`, the eight corners of its box (studs included) through K.\n\
         - `manifest.json`: arguments, version, each sample's split and checksums.\n",
        if a.split.is_some() {
            "`annotations/train.json`, `val.json`, `test.json` (whole samples; each split holds its share of the samples rounded down or up, from the sample's index alone)"
        } else {
            "`annotations.json`"
        },
        match a.rle {
            super::RleFormat::Uncompressed => "uncompressed (`counts` a list)",
            super::RleFormat::Compressed => "compressed (`counts` a string)",
        }
    );
    let coco = if a.split.is_some() {
        "annotations/train.json"
    } else {
        "annotations.json"
    };
    let _ = writeln!(t, "## Loading\n");
    let _ = writeln!(
        t,
        "```python\nfrom pycocotools.coco import COCO\ncoco = COCO(\"{coco}\")\nann = coco.loadAnns(coco.getAnnIds())[0]\nmask = coco.annToMask(ann)  # handles both RLE forms\n```\n"
    );
    let _ = writeln!(
        t,
        "```python\nimport torch, torchvision\nfrom torchvision.transforms import v2\nds = torchvision.datasets.CocoDetection(\".\", \"{coco}\", transforms=v2.Compose([v2.ToImage(), v2.ToDtype(torch.float32, scale=True)]))\nds = torchvision.datasets.wrap_dataset_for_transforms_v2(ds, target_keys=[\"image_id\", \"boxes\", \"labels\", \"masks\"])  # image_id: COCOeval matches results by it\n```\n"
    );
    let _ = writeln!(
        t,
        "Detectron2: `register_coco_instances(\"isolate\", {{}}, \"{coco}\", \".\")` and `cfg.INPUT.MASK_FORMAT = \"bitmask\"` (the masks are RLE, not polygons); `pycocotools.mask.decode` takes a compressed `counts` string as is (`--rle compressed`), and an uncompressed list after `pycocotools.mask.frPyObjects(seg, h, w)`.\n"
    );
    let _ = writeln!(
        t,
        "ultralytics YOLO: `isolate dataset export . --format yolo --out yolo` (boxes) or `--format yolo-seg` (instance polygons) writes `images/`, `labels/` and `data.yaml` (classes 0 interest, 1 noise, 2 robot, 3 distractor), then\n\n```python\nfrom ultralytics import YOLO\nYOLO(\"yolov8n.yaml\").train(data=\"yolo/data.yaml\", imgsz={size}, epochs=10, pretrained=False)\n```",
        size = a.size_px
    );
    let _ = writeln!(
        t,
        "\nBOP (6D pose): {} `isolate dataset export . --format bop --out bop` writes a scene per sample with `rgb/`, `depth/`, `mask/`, `mask_visib/`, `scene_camera.json`, `scene_gt.json` and `scene_gt_info.json`, `models/` (a PLY mesh per object and `models_info.json`) and `camera.json` (the image size and depth scale; each image's own K is its `cam_K`), as the BOP toolkit's format documentation lays out.",
        if a.amodal {
            "this dataset holds the amodal masks BOP needs:"
        } else {
            "this dataset was made without `--amodal`, which BOP's masks need: make it again with `--amodal`, then"
        }
    );
    t
}

/// The card's account of the samples' look: which appearance, and under a randomised one,
/// what is drawn from which range.
fn appearance_section(t: &mut String, appearance: super::AppearanceMode) {
    use std::fmt::Write as _;
    let _ = writeln!(t, "## Appearance\n");
    match appearance {
        super::AppearanceMode::Plain => {
            let _ = writeln!(
                t,
                "Plain (`--appearance plain`, the default): Lambert shading under one white directional light with shadows and an ambient term; the colour images are the renderer's, without sensor noise, blur or white balance. `--appearance randomised` adds plastic highlights, coloured lights and a camera response.\n"
            );
        }
        super::AppearanceMode::Randomised => {
            let _ = writeln!(
                t,
                "Randomised (`--appearance randomised`): each sample draws materials, lights and a response per camera from the ranges below, from its own random stream (the scene, light direction, table, background and cameras are those of the plain dataset with the same seed), and records them in `episode.json` under `drawn.appearance`. Highlights are Blinn-Phong from every light; the key light casts the shadows, the fill lights none. Each camera's response is applied in linear RGB in the order blur, exposure and white balance, shot and read noise, then gamma. The planner's segmentation sees the same images (without the JPEG step, which is applied to the files only). Instance IDs, depth, masks, normals and object coordinates are exact: no noise, blur or JPEG touches them.\n\n| parameter | range | unit or note |\n|---|---|---|"
            );
            for (name, range, unit) in crate::render::appearance::RANGES {
                let _ = writeln!(t, "| {name} | {range} | {unit} |");
            }
            let _ = writeln!(t);
        }
    }
}
