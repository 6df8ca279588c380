//! `dataset export --format bop`: every field of the BOP layout (the BOP toolkit's
//! `docs/bop_datasets_format.md`; the toolkit itself installs from git only, which this
//! machine cannot reach) against the COCO annotations, the states and K it came from.

use std::collections::BTreeMap;
use std::path::Path;

use crate::dataset::assert_same_tree;
use crate::util::{isolate, isolate_ok, text};

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn nums(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Pixels at 255 in an 8-bit mask PNG (and that every pixel is 0 or 255).
fn mask_pixels(path: &Path) -> Vec<bool> {
    let img = image::open(path).unwrap().into_luma8();
    img.as_raw()
        .iter()
        .map(|&v| {
            assert!(v == 0 || v == 255, "{}: value {v}", path.display());
            v == 255
        })
        .collect()
}

/// scene_camera: K as COCO's, the world-to-camera pose the inverse of the image's; scene_gt:
/// an entry per brick in view (annotations, then hidden entries), the annotation's pose, an
/// object of the brick's role and size; scene_gt_info: boxes, pixel counts and visible
/// fraction as COCO's, masks with those counts, the visible inside the amodal; rgb and
/// depth the sample's bytes; the models' extents as models_info says and the brick's size;
/// the same dataset exports to the same bytes; a dataset without amodal masks is refused.
#[test]
// The loops index matrices by row and column, as the format's row-major lists are read.
#[allow(clippy::needless_range_loop)]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_bop_export_agrees_with_the_coco_annotations_poses_and_k() {
    let dir = tempfile::tempdir().unwrap();
    isolate_ok(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "3",
            "--seed",
            "4",
            "--size",
            "64",
            "--planner",
            "paper",
            "--amodal",
            "--distractors",
            "3",
            "--split",
            "0.5,0.5,0",
            "--out",
            "d",
        ],
    );
    for out in ["b1", "b2"] {
        isolate_ok(
            dir.path(),
            &["dataset", "export", "d", "--format", "bop", "--out", out],
        );
    }
    assert_same_tree(&dir.path().join("b1"), &dir.path().join("b2"));
    let b = dir.path().join("b1");
    // camera.json: the shared image size and depth scale, and the first scene's first K.
    let camera = json(&b.join("camera.json"));
    assert_eq!(
        (camera["width"].as_u64(), camera["height"].as_u64()),
        (Some(64), Some(64))
    );
    assert_eq!(camera["depth_scale"].as_f64(), Some(1.0));
    let first_split = if b.join("train").is_dir() {
        "train"
    } else {
        "all"
    };
    let first_scene = std::fs::read_dir(b.join(first_split))
        .unwrap()
        .map(|e| e.unwrap().path())
        .min()
        .unwrap();
    let k0 = &json(&first_scene.join("scene_camera.json"))["0"]["cam_K"];
    for (field, i) in [("fx", 0), ("cx", 2), ("fy", 4), ("cy", 5)] {
        assert_eq!(camera[field].as_f64(), k0[i].as_f64(), "{field}");
    }
    let models = json(&b.join("models/models_info.json"));
    // Each model's PLY spans what models_info says.
    for (id, m) in models.as_object().unwrap() {
        let ply = std::fs::read_to_string(
            b.join(format!("models/obj_{:06}.ply", id.parse::<u32>().unwrap())),
        )
        .unwrap();
        let (head, body) = ply.split_once("end_header\n").unwrap();
        let n: usize = head
            .lines()
            .find_map(|l| l.strip_prefix("element vertex "))
            .unwrap()
            .parse()
            .unwrap();
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for line in body.lines().take(n) {
            let v: Vec<f64> = line
                .split(' ')
                .take(3)
                .map(|x| x.parse().unwrap())
                .collect();
            for a in 0..3 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            assert!(
                (m[format!("min_{axis}")].as_f64().unwrap() - lo[a]).abs() < 1e-3,
                "obj {id} min_{axis}"
            );
            assert!(
                (m[format!("size_{axis}")].as_f64().unwrap() - (hi[a] - lo[a])).abs() < 1e-3,
                "obj {id} size_{axis}"
            );
        }
    }
    let (mut images, mut instances, mut hidden_seen) = (0, 0, 0);
    for split in ["train", "val"] {
        let coco = json(&dir.path().join(format!("d/annotations/{split}.json")));
        let mut by_image: BTreeMap<u64, Vec<&serde_json::Value>> = BTreeMap::new();
        for a in coco["annotations"].as_array().unwrap() {
            by_image
                .entry(a["image_id"].as_u64().unwrap())
                .or_default()
                .push(a);
        }
        let mut per_sample: BTreeMap<u64, Vec<&serde_json::Value>> = BTreeMap::new();
        for image in coco["images"].as_array().unwrap() {
            per_sample
                .entry(image["sample"].as_u64().unwrap())
                .or_default()
                .push(image);
        }
        for (sample, imgs) in per_sample {
            let scene = b.join(format!("{split}/{sample:06}"));
            let (cams, gts, infos) = (
                json(&scene.join("scene_camera.json")),
                json(&scene.join("scene_gt.json")),
                json(&scene.join("scene_gt_info.json")),
            );
            let states = json(
                &dir.path()
                    .join(format!("d/samples/{sample:06}/states.json")),
            );
            for (im, image) in imgs.iter().enumerate() {
                images += 1;
                let key = im.to_string();
                let (state, camera) = (
                    image["state"].as_str().unwrap(),
                    image["camera"].as_str().unwrap(),
                );
                // rgb and depth: the sample's bytes.
                for (sub, suffix) in [("rgb", ".png"), ("depth", "-depth.png")] {
                    let ours = std::fs::read(
                        dir.path()
                            .join(format!("d/samples/{sample:06}/{state}-{camera}{suffix}")),
                    )
                    .unwrap();
                    assert!(
                        ours == std::fs::read(scene.join(format!("{sub}/{im:06}.png"))).unwrap(),
                        "{sub} {im}"
                    );
                }
                let cam = &cams[&key];
                let k: Vec<f64> = image["k"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .flat_map(nums)
                    .collect();
                assert_eq!(nums(&cam["cam_K"]), k);
                assert_eq!(cam["depth_scale"].as_f64(), Some(1.0));
                // cam_R_w2c * world_from_camera's rotation = I; cam_t_w2c = -R_w2c t (mm).
                let m: Vec<Vec<f64>> = image["world_from_camera"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(nums)
                    .collect();
                let (r, t) = (nums(&cam["cam_R_w2c"]), nums(&cam["cam_t_w2c"]));
                for i in 0..3 {
                    for j in 0..3 {
                        let v: f64 = (0..3).map(|c| r[3 * i + c] * m[c][j]).sum();
                        assert!((v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-5);
                    }
                    let want: f64 = -(0..3).map(|c| r[3 * i + c] * m[c][3]).sum::<f64>() * 1e3;
                    assert!((t[i] - want).abs() < 0.05, "t_w2c {t:?}");
                }
                // The instances: brick annotations, then hidden bricks.
                let anns: Vec<&serde_json::Value> = by_image
                    .remove(&image["id"].as_u64().unwrap())
                    .unwrap_or_default()
                    .into_iter()
                    .chain(image["hidden"].as_array().unwrap().iter())
                    .filter(|a| a["brick"].is_u64())
                    .collect();
                let (gt, info) = (
                    gts[&key].as_array().unwrap(),
                    infos[&key].as_array().unwrap(),
                );
                assert_eq!(
                    (gt.len(), info.len()),
                    (anns.len(), anns.len()),
                    "image {im}"
                );
                let bricks = states["states"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|s| s["state"] == state)
                    .unwrap()["bricks"]
                    .as_array()
                    .unwrap();
                for (g, a) in anns.iter().enumerate() {
                    instances += 1;
                    let (gt, info) = (&gt[g], &info[g]);
                    assert_eq!(gt["cam_R_m2c"], a["cam_R_m2c"]);
                    assert_eq!(gt["cam_t_m2c"], a["cam_t_m2c"]);
                    let brick = bricks.iter().find(|x| x["brick"] == a["brick"]).unwrap();
                    let model = &models[gt["obj_id"].as_u64().unwrap().to_string()];
                    assert_eq!(model["isolate_role"], brick["role"]);
                    let size = nums(&brick["size_m"]);
                    assert!((model["size_x"].as_f64().unwrap() - 1e3 * size[0]).abs() < 0.1);
                    assert!((model["size_y"].as_f64().unwrap() - 1e3 * size[1]).abs() < 0.1);
                    assert_eq!(info["bbox_obj"], a["amodal_bbox"]);
                    assert_eq!(info["px_count_all"], a["amodal_area"]);
                    assert_eq!(info["visib_fract"], a["visible_fraction"]);
                    let visible = a.get("area").map_or(0, |v| v.as_u64().unwrap());
                    if visible == 0 {
                        hidden_seen += 1;
                        assert_eq!(info["bbox_visib"], serde_json::json!([-1, -1, -1, -1]));
                    } else {
                        assert_eq!(info["bbox_visib"], a["bbox"]);
                    }
                    assert_eq!(info["px_count_visib"].as_u64(), Some(visible));
                    let all = info["px_count_all"].as_u64().unwrap();
                    assert!(info["px_count_valid"].as_u64().unwrap() <= all);
                    let full = mask_pixels(&scene.join(format!("mask/{im:06}_{g:06}.png")));
                    let vis = mask_pixels(&scene.join(format!("mask_visib/{im:06}_{g:06}.png")));
                    assert_eq!(full.iter().filter(|m| **m).count() as u64, all);
                    assert_eq!(vis.iter().filter(|m| **m).count() as u64, visible);
                    assert!(
                        vis.iter().zip(&full).all(|(v, f)| !v || *f),
                        "visible outside amodal"
                    );
                }
            }
        }
    }
    eprintln!("{images} images, {instances} instances ({hidden_seen} wholly hidden)");
    assert!(
        images > 20 && instances > 100,
        "{images} images, {instances} instances"
    );
    // --min-visible-px does not apply: refused, nothing written.
    let refused = isolate(
        dir.path(),
        &[
            "dataset",
            "export",
            "d",
            "--format",
            "bop",
            "--min-visible-px",
            "5",
            "--out",
            "b4",
        ],
    );
    assert_eq!(refused.status.code(), Some(2), "{:?}", text(&refused));
    assert!(
        text(&refused).1.contains("visib_fract"),
        "{:?}",
        text(&refused)
    );
    assert!(!dir.path().join("b4").exists());
    // Without amodal masks: refused, nothing written.
    isolate_ok(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "1",
            "--seed",
            "4",
            "--size",
            "32",
            "--planner",
            "paper",
            "--out",
            "p",
        ],
    );
    let refused = isolate(
        dir.path(),
        &["dataset", "export", "p", "--format", "bop", "--out", "b3"],
    );
    assert_eq!(refused.status.code(), Some(2));
    assert!(
        text(&refused).1.contains("--amodal"),
        "{:?}",
        text(&refused)
    );
    assert!(!dir.path().join("b3").exists());
}
