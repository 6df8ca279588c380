//! `dataset export --format yolo|yolo-seg`: the layout ultralytics reads, checked against the
//! COCO annotations it was made from (the format as ultralytics documents it: one label
//! file per image, `class cx cy w h` or `class x1 y1 ...`, coordinates normalised to 0-1).

use std::collections::BTreeMap;
use std::path::Path;

use crate::dataset::assert_same_tree;
use crate::util::{isolate_ok, text};

/// A COCO mask (uncompressed RLE, column-major) as rows of pixels.
fn decode(seg: &serde_json::Value, w: usize, h: usize) -> Vec<bool> {
    let mut mask = vec![false; w * h];
    let (mut at, mut on) = (0, false);
    for c in seg["counts"].as_array().unwrap() {
        let c = c.as_u64().unwrap() as usize;
        for i in at..at + c {
            mask[(i % h) * w + i / h] = on;
        }
        at += c;
        on = !on;
    }
    assert_eq!(at, w * h);
    mask
}

/// Which pixel centres a polygon (normalised) covers: even-odd crossings along each row.
fn raster(poly: &[(f64, f64)], w: usize, h: usize) -> Vec<bool> {
    let mut out = vec![false; w * h];
    for y in 0..h {
        let py = (y as f64 + 0.5) / h as f64;
        for x in 0..w {
            let px = (x as f64 + 0.5) / w as f64;
            let mut inside = false;
            for i in 0..poly.len() {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                if (a.1 > py) != (b.1 > py) && px < a.0 + (py - a.1) / (b.1 - a.1) * (b.0 - a.0) {
                    inside = !inside;
                }
            }
            out[y * w + x] = inside;
        }
    }
    out
}

fn export(dir: &Path, format: &str, out: &str) {
    isolate_ok(
        dir,
        &["dataset", "export", "d", "--format", format, "--out", out],
    );
}

/// Every COCO image has its image (the same bytes) and its label file; a label line per
/// annotation, its class the category less one; boxes are COCO's normalised; polygons
/// cover the COCO mask's pixels (IoU at least 0.99 on every mask: only holes are left out)
/// and span its box exactly; data.yaml names the splits and classes; the same dataset
/// exports to the same bytes.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn yolo_exports_hold_the_coco_boxes_and_masks() {
    let dir = tempfile::tempdir().unwrap();
    isolate_ok(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "3",
            "--seed",
            "5",
            "--size",
            "64",
            "--planner",
            "paper",
            "--split",
            "0.5,0.25,0.25",
            "--out",
            "d",
        ],
    );
    for (format, out) in [("yolo", "y1"), ("yolo", "y2"), ("yolo-seg", "s")] {
        export(dir.path(), format, out);
    }
    assert_same_tree(&dir.path().join("y1"), &dir.path().join("y2"));
    let yaml = std::fs::read_to_string(dir.path().join("y1/data.yaml")).unwrap();
    for line in [
        "train: images/train",
        "val: images/val",
        "test: images/test",
        "nc: 4",
        "  0: interest",
        "  1: noise",
        "  2: robot",
        "  3: distractor",
    ] {
        assert!(yaml.lines().any(|l| l == line), "{line:?} not in\n{yaml}");
    }
    let (mut images, mut boxes, mut worst_iou) = (0, 0, 1.0f64);
    for split in ["train", "val", "test"] {
        let coco: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.path().join(format!("d/annotations/{split}.json")))
                .unwrap(),
        )
        .unwrap();
        let mut by_image: BTreeMap<u64, Vec<&serde_json::Value>> = BTreeMap::new();
        for a in coco["annotations"].as_array().unwrap() {
            by_image
                .entry(a["image_id"].as_u64().unwrap())
                .or_default()
                .push(a);
        }
        for image in coco["images"].as_array().unwrap() {
            images += 1;
            let (w, h) = (
                image["width"].as_u64().unwrap() as usize,
                image["height"].as_u64().unwrap() as usize,
            );
            let key = format!(
                "{:06}-{}-{}",
                image["sample"].as_u64().unwrap(),
                image["state"].as_str().unwrap(),
                image["camera"].as_str().unwrap()
            );
            let png = std::fs::read(
                dir.path()
                    .join("d")
                    .join(image["file_name"].as_str().unwrap()),
            )
            .unwrap();
            for out in ["y1", "s"] {
                let copied =
                    std::fs::read(dir.path().join(format!("{out}/images/{split}/{key}.png")))
                        .unwrap();
                assert!(copied == png, "{out}/images/{split}/{key}.png differs");
            }
            let anns = by_image
                .remove(&image["id"].as_u64().unwrap())
                .unwrap_or_default();
            let read = |out: &str| -> Vec<Vec<f64>> {
                std::fs::read_to_string(dir.path().join(format!("{out}/labels/{split}/{key}.txt")))
                    .unwrap()
                    .lines()
                    .map(|l| l.split(' ').map(|v| v.parse::<f64>().unwrap()).collect())
                    .collect()
            };
            let (det, seg) = (read("y1"), read("s"));
            assert_eq!(det.len(), anns.len(), "{key}: box count");
            assert_eq!(seg.len(), anns.len(), "{key}: polygon count");
            for ((a, d), s) in anns.iter().zip(&det).zip(&seg) {
                let class = a["category_id"].as_f64().unwrap() - 1.0;
                assert_eq!((d[0], s[0]), (class, class), "{key}");
                let b: Vec<f64> = a["bbox"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                let (fw, fh) = (w as f64, h as f64);
                let want = [
                    (b[0] + b[2] / 2.0) / fw,
                    (b[1] + b[3] / 2.0) / fh,
                    b[2] / fw,
                    b[3] / fh,
                ];
                assert_eq!(d.len(), 5);
                for (got, want) in d[1..].iter().zip(want) {
                    assert!(
                        (got - want).abs() < 1e-6 && (0.0..=1.0).contains(got),
                        "{key}: {d:?} vs {b:?}"
                    );
                }
                boxes += 1;
                // The polygon: inside 0-1, spanning the box exactly, covering the mask.
                assert!(s.len() >= 9 && s.len() % 2 == 1, "{key}: {s:?}");
                let poly: Vec<(f64, f64)> = s[1..].chunks(2).map(|p| (p[0], p[1])).collect();
                let (x0, x1) = poly
                    .iter()
                    .fold((1.0f64, 0.0f64), |(lo, hi), p| (lo.min(p.0), hi.max(p.0)));
                let (y0, y1) = poly
                    .iter()
                    .fold((1.0f64, 0.0f64), |(lo, hi), p| (lo.min(p.1), hi.max(p.1)));
                assert!(
                    (x0 * fw - b[0]).abs() < 1e-3 && (x1 * fw - (b[0] + b[2])).abs() < 1e-3,
                    "{key}"
                );
                assert!(
                    (y0 * fh - b[1]).abs() < 1e-3 && (y1 * fh - (b[1] + b[3])).abs() < 1e-3,
                    "{key}"
                );
                let mask = decode(&a["segmentation"], w, h);
                let drawn = raster(&poly, w, h);
                let inter = mask.iter().zip(&drawn).filter(|(m, d)| **m && **d).count();
                let union = mask.iter().zip(&drawn).filter(|(m, d)| **m || **d).count();
                worst_iou = worst_iou.min(inter as f64 / union as f64);
            }
        }
    }
    eprintln!("{images} images, {boxes} boxes; worst polygon-mask IoU {worst_iou:.4}");
    assert!(
        images > 0 && boxes > images,
        "{images} images, {boxes} boxes"
    );
    assert!(worst_iou >= 0.99, "worst polygon-mask IoU {worst_iou}");
}

/// ultralytics' own checker (`check_det_dataset`) accepts both exports' data.yaml and its
/// `YOLODataset` builds every split, finding each image's labels (`tests/yolo_check.py`).
/// ultralytics pulls torch (gigabytes), so CI's default install leaves it out:
/// built with `ISOLATE_ULTRALYTICS=require` it fails without it; otherwise it is ignored.
#[test]
#[cfg_attr(
    any(isolate_skip_gpu, isolate_skip_ultralytics),
    ignore = "needs the GPU and ultralytics"
)]
fn ultralytics_loads_both_yolo_exports() {
    let python = crate::gate::python_with("ultralytics", "ISOLATE_ULTRALYTICS");
    let dir = tempfile::tempdir().unwrap();
    isolate_ok(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "4",
            "--seed",
            "3",
            "--size",
            "64",
            "--planner",
            "paper",
            "--split",
            "0.5,0.5,0",
            "--out",
            "d",
        ],
    );
    for (format, out, task) in [("yolo", "y", "detect"), ("yolo-seg", "s", "segment")] {
        export(dir.path(), format, out);
        let check = std::process::Command::new(&python)
            .arg(crate::util::root().join("tests/yolo_check.py"))
            .arg(dir.path().join(out).join("data.yaml"))
            .arg(task)
            .current_dir(dir.path())
            .env("YOLO_CONFIG_DIR", dir.path().join("ultralytics-config"))
            .output()
            .unwrap();
        let (stdout, stderr) = text(&check);
        assert!(check.status.success(), "{format}: {stdout}{stderr}");
        assert!(stdout.contains("ok:"), "{stdout}");
    }
}
