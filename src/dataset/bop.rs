//! `isolate dataset export DIR --format bop --out DIR2`: the dataset in the BOP layout that
//! 6D pose estimators read (the BOP toolkit's `docs/bop_datasets_format.md`).
//!
//! - `models/obj_NNNNNN.ply`: each object's mesh (the rendered brick, studs included, in
//!   millimetres, its frame the annotations' brick frame) and `models/models_info.json`
//!   (diameter, min and size along x, y, z, mm). An object is a role and a size: the
//!   object of interest, noise and distractors of each shape are separate objects (their
//!   colours differ: a distractor's colour varies, which a geometry-only model leaves out).
//! - `<split>/NNNNNN/` a scene per sample (`all/` without a split): `rgb/` and `depth/`
//!   (millimetres: `depth_scale` 1) a PNG per image (each state seen by each camera, in
//!   the COCO file's order), `mask/` and `mask_visib/` a PNG per image and instance
//!   (`IIIIII_GGGGGG.png`: the amodal and the visible mask, 255 inside), and
//!   `scene_camera.json` (`cam_K` row-major, `depth_scale`, `cam_R_w2c`, `cam_t_w2c` mm),
//!   `scene_gt.json` (`obj_id`, `cam_R_m2c`, `cam_t_m2c` mm, per instance) and
//!   `scene_gt_info.json` (`bbox_obj`, `bbox_visib`, `px_count_all`, `px_count_valid`,
//!   `px_count_visib`, `visib_fract`).
//!
//! - `camera.json`: the image size and `depth_scale` every image shares, and the first
//!   image's intrinsics (the fields of view are drawn per sample: each image's own K is its
//!   `cam_K`).
//!
//! The instances of an image are its bricks in the camera's view, visible or wholly hidden
//! (the COCO annotations, then the image's `hidden` entries); the robot, which has no 6D
//! pose, is left out. The amodal masks come from a dataset made with `--amodal`.

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

use super::export::{annotations_by_image, open_export, ExportSummary, Source};
use super::sample_folder::{is_plain_name, sample_name};
use super::yolo::mask_of;
use super::{DatasetError, NotADataset};
use crate::fsutil::read::{read_own_file, read_own_text, DATASET_METADATA, SAMPLE_FILE};
use crate::fsutil::{json, OutputDir};

/// An object of the export: its role's rank (interest, noise, distractor), the role, and
/// its size in tenths of a millimetre.
type ObjectKey = (u8, String, [i64; 3]);

/// Exports the dataset in `from` in the BOP layout into `out`.
pub fn export_bop(from: &Path, out: &Path, force: bool) -> Result<ExportSummary, DatasetError> {
    let source = Source::open(from, out)?;
    if !source.args.arguments.amodal {
        return Err(DatasetError::NotADataset {
            path: from.to_path_buf(),
            why: NotADataset::NoAmodalMasks,
        });
    }
    // The objects: every role and size in the samples' states, numbered in order.
    let mut objects: BTreeMap<ObjectKey, [f64; 3]> = BTreeMap::new();
    for (_, ks) in &source.groups {
        for &k in ks {
            let states = read_json(&source.samples_dir.join(sample_name(k)).join("states.json"))?;
            for state in states["states"].as_array().into_iter().flatten() {
                for b in state["bricks"].as_array().into_iter().flatten() {
                    if let Some((key, size)) = object_of(b) {
                        objects.insert(key, size);
                    }
                }
            }
        }
    }
    let ids: BTreeMap<ObjectKey, usize> = objects
        .keys()
        .enumerate()
        .map(|(i, key)| (key.clone(), i + 1))
        .collect();
    let mut names = vec!["models".to_string(), "camera.json".to_string()];
    names.extend(
        source
            .groups
            .iter()
            .map(|(s, _)| s.unwrap_or("all").to_string()),
    );
    let dir = open_export(out, force, &names)?;
    write_models(&dir, &objects)?;
    let (mut records, mut camera) = (0, None);
    for (split, ks) in &source.groups {
        let split = split.unwrap_or("all");
        dir.create_dir(Path::new(split))?;
        for &k in ks {
            let (n, first) = export_scene(
                &source.samples_dir.join(sample_name(k)),
                &Path::new(split).join(sample_name(k)),
                &ids,
                &dir,
            )?;
            records += n;
            camera = camera.or(first);
        }
    }
    if let Some(first) = &camera {
        dir.write(Path::new("camera.json"), &dataset_camera(first)?)?;
    }
    Ok(ExportSummary {
        records,
        shards: names[2..].to_vec(),
        left_out: 0,
    })
}

fn read_json(path: &Path) -> Result<serde_json::Value, DatasetError> {
    let text = read_own_text(path, DATASET_METADATA)?;
    serde_json::from_str(&text).map_err(|e| DatasetError::Parse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// A state's brick as an object: its role and size (tenths of a millimetre), and the size
/// in millimetres.
fn object_of(b: &serde_json::Value) -> Option<(ObjectKey, [f64; 3])> {
    let role = b["role"].as_str()?.to_string();
    let rank = match role.as_str() {
        "interest" => 0,
        "noise" => 1,
        _ => 2,
    };
    let s: Vec<f64> = b["size_m"]
        .as_array()?
        .iter()
        .filter_map(|v| v.as_f64())
        .collect();
    let mm: [f64; 3] = [*s.first()? * 1e3, *s.get(1)? * 1e3, *s.get(2)? * 1e3];
    let key = mm.map(|v| (v * 10.0).round() as i64);
    Some(((rank, role, key), key.map(|v| v as f64 / 10.0)))
}

/// `models/`: a PLY mesh per object and `models_info.json`.
fn write_models(
    dir: &OutputDir,
    objects: &BTreeMap<ObjectKey, [f64; 3]>,
) -> Result<(), DatasetError> {
    dir.create_dir(Path::new("models"))?;
    let (vertices, indices) = crate::render::mesh::brick(16);
    let mut info = BTreeMap::new();
    for (i, ((_, role, _), size)) in objects.iter().enumerate() {
        let id = i + 1;
        let at = |v: &crate::render::mesh::Vertex| -> [f64; 3] {
            std::array::from_fn(|a| f64::from(v.p_in_model[a]) * size[a])
        };
        let mut ply = format!(
            "ply\nformat ascii 1.0\ncomment isolate: a {role} brick, {} x {} x {} mm, its frame the annotations' brick frame\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face {}\nproperty list uchar int vertex_indices\nend_header\n",
            size[0],
            size[1],
            size[2],
            vertices.len(),
            indices.len() / 3
        );
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for v in &vertices {
            let p = at(v);
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
            let n = v.n_in_model;
            ply.push_str(&format!(
                "{:.4} {:.4} {:.4} {} {} {}\n",
                p[0], p[1], p[2], n[0], n[1], n[2]
            ));
        }
        for t in indices.chunks(3) {
            ply.push_str(&format!("3 {} {} {}\n", t[0], t[1], t[2]));
        }
        let points: Vec<[f64; 3]> = vertices.iter().map(at).collect();
        let diameter = points
            .iter()
            .flat_map(|a| {
                points
                    .iter()
                    .map(move |b| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>())
            })
            .fold(0.0f64, f64::max)
            .sqrt();
        let r4 = |v: f64| (v * 1e4).round() / 1e4;
        info.insert(
            id,
            serde_json::json!({
                "diameter": r4(diameter),
                "min_x": r4(lo[0]), "min_y": r4(lo[1]), "min_z": r4(lo[2]),
                "size_x": r4(hi[0] - lo[0]), "size_y": r4(hi[1] - lo[1]), "size_z": r4(hi[2] - lo[2]),
                "isolate_role": role,
            }),
        );
        dir.write(
            &Path::new("models").join(format!("obj_{id:06}.ply")),
            ply.as_bytes(),
        )?;
    }
    dir.write(
        Path::new("models/models_info.json"),
        &json::pretty("models_info.json", &info)?,
    )?;
    Ok(())
}

/// A scene file: an object keyed by image id, an image a line, in image order (as BOP's own
/// datasets write them).
fn scene_json<T: serde::Serialize>(by_image: &BTreeMap<usize, T>) -> Result<Vec<u8>, DatasetError> {
    let mut out = b"{\n".to_vec();
    for (k, (im, v)) in by_image.iter().enumerate() {
        if k > 0 {
            out.extend_from_slice(b",\n");
        }
        out.extend_from_slice(format!("  \"{im}\": ").as_bytes());
        out.extend(json::compact("an image's entry of a BOP scene file", v)?);
    }
    out.extend_from_slice(b"\n}\n");
    Ok(out)
}

/// A mask as an 8-bit PNG, 255 inside.
fn mask_png(mask: &[bool], w: u32, h: u32) -> Vec<u8> {
    let data: Vec<u8> = mask.iter().map(|&m| if m { 255 } else { 0 }).collect();
    let mut bytes = Vec::new();
    if let Some(img) = image::GrayImage::from_raw(w, h, data) {
        // Encoding into memory cannot fail but for a size mismatch, ruled out above.
        let _ = img.write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png);
    }
    bytes
}

/// Writes one sample as a BOP scene into `scene` (relative to the export); returns its
/// image count.
/// The dataset's `camera.json` (BOP's `cx`, `cy`, `depth_scale`, `fx`, `fy`, `height`,
/// `width`), from one image's `scene_camera` entry and size: the image size and depth scale
/// every image shares; the intrinsics of that image only, as the cameras' fields of view
/// are drawn per sample (each image's own are its `cam_K`).
fn dataset_camera(first: &serde_json::Value) -> Result<Vec<u8>, DatasetError> {
    let k = |i: usize| first["cam_K"][i].as_f64().unwrap_or(0.0);
    let camera = serde_json::json!({
        "cx": k(2),
        "cy": k(5),
        "depth_scale": 1.0,
        "fx": k(0),
        "fy": k(4),
        "height": first["height"],
        "width": first["width"],
    });
    Ok(json::pretty("camera.json", &camera)?)
}

/// Writes one sample as a BOP scene; returns its image count and its first image's camera
/// (`cam_K` and its size), for `camera.json`.
fn export_scene(
    sample_dir: &Path,
    scene: &Path,
    ids: &BTreeMap<ObjectKey, usize>,
    dir: &OutputDir,
) -> Result<(usize, Option<serde_json::Value>), DatasetError> {
    let frag_path = sample_dir.join("annotations.json");
    let parse = |message: String| DatasetError::Parse {
        path: frag_path.clone(),
        message,
    };
    let frag = read_json(&frag_path)?;
    let states = read_json(&sample_dir.join("states.json"))?;
    for sub in ["rgb", "depth", "mask", "mask_visib"] {
        dir.create_dir(&scene.join(sub))?;
    }
    let empty = Vec::new();
    let (mut by_image, _) = annotations_by_image(&frag, 0);
    let (mut cameras, mut gts, mut infos) = (BTreeMap::new(), BTreeMap::new(), BTreeMap::new());
    for (im, image) in frag["images"]
        .as_array()
        .unwrap_or(&empty)
        .iter()
        .enumerate()
    {
        let (Some(state), Some(camera), Some(id), Some(w), Some(h)) = (
            image["state"].as_str(),
            image["camera"].as_str(),
            image["id"].as_u64(),
            image["width"].as_u64().map(|v| v as u32),
            image["height"].as_u64().map(|v| v as u32),
        ) else {
            return Err(parse(
                "an image without state, camera, id, width or height".into(),
            ));
        };
        if !is_plain_name(state) || !is_plain_name(camera) {
            return Err(parse(format!(
                "image {id}: state {state:?} or camera {camera:?} is not a plain name"
            )));
        }
        let bricks: Vec<&serde_json::Value> = states["states"]
            .as_array()
            .into_iter()
            .flatten()
            .find(|s| s["state"].as_str() == Some(state))
            .and_then(|s| s["bricks"].as_array())
            .map(|b| b.iter().collect())
            .unwrap_or_default();
        let name = format!("{im:06}.png");
        let file = |suffix: &str| sample_dir.join(format!("{state}-{camera}{suffix}"));
        let depth_png = read_own_file(&file("-depth.png"), SAMPLE_FILE)?;
        dir.write(
            &scene.join("rgb").join(&name),
            &read_own_file(&file(".png"), SAMPLE_FILE)?,
        )?;
        dir.write(&scene.join("depth").join(&name), &depth_png)?;
        let depth = image::load_from_memory(&depth_png)
            .map_err(|e| parse(format!("image {id}: its depth PNG: {e}")))?
            .into_luma16();
        cameras.insert(im, camera_of(image, id, &parse)?);
        let instances = by_image
            .remove(&id)
            .unwrap_or_default()
            .into_iter()
            .chain(image["hidden"].as_array().into_iter().flatten())
            .filter(|a| a["brick"].as_u64().is_some());
        let (mut gt, mut info) = (Vec::new(), Vec::new());
        for (g, a) in instances.enumerate() {
            let brick = a["brick"].as_u64().unwrap_or(0);
            let obj_id = bricks
                .iter()
                .find(|b| b["brick"].as_u64() == Some(brick))
                .and_then(|b| object_of(b))
                .and_then(|(key, _)| ids.get(&key).copied())
                .ok_or_else(|| parse(format!("image {id}: brick {brick} is not in states.json")))?;
            gt.push(serde_json::json!({
                "obj_id": obj_id,
                "cam_R_m2c": a["cam_R_m2c"],
                "cam_t_m2c": a["cam_t_m2c"],
            }));
            let (full, visible, instance_info) = masks_and_info(a, (w, h), &depth, id, &parse)?;
            info.push(instance_info);
            let mask_name = format!("{im:06}_{g:06}.png");
            dir.write(&scene.join("mask").join(&mask_name), &mask_png(&full, w, h))?;
            dir.write(
                &scene.join("mask_visib").join(&mask_name),
                &mask_png(&visible, w, h),
            )?;
        }
        gts.insert(im, gt);
        infos.insert(im, info);
    }
    dir.write(&scene.join("scene_camera.json"), &scene_json(&cameras)?)?;
    dir.write(&scene.join("scene_gt.json"), &scene_json(&gts)?)?;
    dir.write(&scene.join("scene_gt_info.json"), &scene_json(&infos)?)?;
    let first = cameras.get(&0).map(|c| {
        let mut c = c.clone();
        c["width"] = frag["images"][0]["width"].clone();
        c["height"] = frag["images"][0]["height"].clone();
        c
    });
    Ok((cameras.len(), first))
}

/// An image's entry of `scene_camera.json`: `cam_K` row-major, the world in the camera
/// frame (`cam_R_w2c`, `cam_t_w2c` in mm) from the image's `k` and `world_from_camera`.
fn camera_of(
    image: &serde_json::Value,
    id: u64,
    parse: &dyn Fn(String) -> DatasetError,
) -> Result<serde_json::Value, DatasetError> {
    // cam_K row-major; the world in the camera frame (mm).
    let k: Vec<f64> = image["k"]
        .as_array()
        .into_iter()
        .flatten()
        .flat_map(|r| {
            r.as_array()
                .into_iter()
                .flatten()
                .filter_map(|v| v.as_f64())
        })
        .collect();
    let m: Vec<Vec<f64>> = image["world_from_camera"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|r| {
            r.as_array()
                .into_iter()
                .flatten()
                .filter_map(|v| v.as_f64())
                .collect()
        })
        .collect();
    if k.len() != 9 || m.len() < 3 || m.iter().take(3).any(|r| r.len() != 4) {
        return Err(parse(format!(
            "image {id}: k or world_from_camera is not 3x3 / 4x4"
        )));
    }
    // camera_from_world: R^T, -R^T t.
    let r_w2c: Vec<f64> = (0..3)
        .flat_map(|i| (0..3).map(move |j| (i, j)))
        .map(|(i, j)| m[j][i])
        .collect();
    let t_w2c: Vec<f64> = (0..3)
        .map(|i| -(0..3).map(|j| m[j][i] * m[j][3]).sum::<f64>() * 1e3)
        .collect();
    let r6 = |v: f64| (v * 1e6).round() / 1e6;
    Ok(serde_json::json!({
        "cam_K": k,
        "depth_scale": 1.0,
        "cam_R_w2c": r_w2c.into_iter().map(r6).collect::<Vec<_>>(),
        "cam_t_w2c": t_w2c.into_iter().map(|v| (v * 100.0).round() / 100.0).collect::<Vec<_>>(),
    }))
}

/// An instance's amodal and visible masks (`w` x `h`) and its `scene_gt_info.json` entry
/// (the valid pixels: those of the amodal mask with a depth in `depth`).
fn masks_and_info(
    a: &serde_json::Value,
    (w, h): (u32, u32),
    depth: &image::ImageBuffer<image::Luma<u16>, Vec<u16>>,
    id: u64,
    parse: &dyn Fn(String) -> DatasetError,
) -> Result<(Vec<bool>, Vec<bool>, serde_json::Value), DatasetError> {
    let full = mask_of(&a["amodal_segmentation"], w, h)
        .map_err(|why| parse(format!("image {id}: {why}")))?;
    let visible = if a.get("segmentation").is_some() {
        mask_of(&a["segmentation"], w, h).map_err(|why| parse(format!("image {id}: {why}")))?
    } else {
        vec![false; full.len()]
    };
    let valid = full
        .iter()
        .enumerate()
        .filter(|(i, &m)| m && depth.as_raw().get(*i).is_some_and(|&d| d > 0))
        .count();
    let info = serde_json::json!({
        "bbox_obj": a["amodal_bbox"],
        "bbox_visib": if a.get("bbox").is_some() { a["bbox"].clone() } else { serde_json::json!([-1, -1, -1, -1]) },
        "px_count_all": a["amodal_area"],
        "px_count_valid": valid,
        "px_count_visib": a.get("area").cloned().unwrap_or(serde_json::json!(0)),
        "visib_fract": a["visible_fraction"],
    });
    Ok((full, visible, info))
}
