//! `isolate dataset export DIR --format yolo|yolo-seg --out DIR2`: the dataset in the
//! layout ultralytics YOLO trains from.
//!
//! `images/<split>/<key>.png` (each state seen by each camera, keyed as the WebDataset
//! export is, `NNNNNN-<state>-<camera>`), `labels/<split>/<key>.txt` beside them with a
//! line per visible instance, and `data.yaml` naming the splits and the classes (0
//! interest, 1 noise, 2 robot, 3 distractor: COCO's category ids less one). `yolo` writes
//! `class cx cy w h`, the COCO box normalised by the image's size; `yolo-seg` writes
//! `class x1 y1 x2 y2 ...`, the outline of the COCO mask traced along its pixels' edges
//! (each 4-connected piece's outer boundary, the pieces of one instance joined by
//! zero-width bridges, as ultralytics' own COCO converter joins them; holes are not
//! traced), so that the polygon's box is the COCO box. Without a split, train and val both
//! name `images/all`. The same dataset exports to the same bytes.

use std::path::Path;

use super::export::{annotations_by_image, open_export, ExportOptions, ExportSummary, Source};
use super::sample_folder::{is_plain_name, sample_name};
use super::{DatasetError, CATEGORY_DISTRACTOR};
use crate::fsutil::read::{read_own_file, read_own_text, DATASET_METADATA, SAMPLE_FILE};
use crate::fsutil::OutputDir;

/// The classes, by YOLO class id (COCO category id less one).
pub(crate) const YOLO_CLASSES: [&str; CATEGORY_DISTRACTOR as usize] =
    ["interest", "noise", "robot", "distractor"];

/// Which labels a YOLO export writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum YoloLabels {
    /// Boxes: `class cx cy w h`.
    Boxes,
    /// Polygons: `class x1 y1 x2 y2 ...`.
    Polygons,
}

/// Exports the dataset in `from` in ultralytics' YOLO layout into `out`.
pub fn export_yolo(
    from: &Path,
    out: &Path,
    labels: YoloLabels,
    options: &ExportOptions,
    force: bool,
) -> Result<ExportSummary, DatasetError> {
    let source = Source::open(from, out)?;
    let dir = open_export(out, force, &["data.yaml", "images", "labels"])?;
    dir.create_dir(Path::new("images"))?;
    dir.create_dir(Path::new("labels"))?;
    let (mut records, mut left_out) = (0, 0);
    let mut splits = Vec::new();
    for (split, ks) in &source.groups {
        let split = split.unwrap_or("all");
        dir.create_dir(&Path::new("images").join(split))?;
        dir.create_dir(&Path::new("labels").join(split))?;
        let before = records;
        for &k in ks {
            let (n, dropped) = export_sample(
                &source.samples_dir.join(sample_name(k)),
                k,
                split,
                labels,
                options.min_visible_px,
                &dir,
            )?;
            records += n;
            left_out += dropped;
        }
        splits.push((split, records - before));
    }
    dir.write(
        Path::new("data.yaml"),
        data_yaml(&splits, labels).as_bytes(),
    )?;
    Ok(ExportSummary {
        records,
        shards: splits.iter().map(|(s, _)| format!("images/{s}")).collect(),
        left_out,
    })
}

/// The `data.yaml` ultralytics reads (no `path`: it resolves the splits from the file's
/// own folder), given each split's image count: an empty test split is left out
/// (ultralytics refuses a folder with no images); train and val are always named.
fn data_yaml(splits: &[(&str, usize)], labels: YoloLabels) -> String {
    let mut y = format!(
        "# An isolate dataset ({}) exported for ultralytics YOLO: {} under labels/.\n",
        super::FORMAT,
        match labels {
            YoloLabels::Boxes => "boxes (detection)",
            YoloLabels::Polygons => "instance polygons (segmentation)",
        }
    );
    if splits.iter().all(|(s, _)| *s == "all") {
        y.push_str("# Made without --split: train and val are the same images.\n");
        y.push_str("train: images/all\nval: images/all\n");
    } else {
        for (s, n) in splits {
            if *n > 0 || *s != "test" {
                y.push_str(&format!("{s}: images/{s}\n"));
            }
        }
    }
    y.push_str(&format!("nc: {}\nnames:\n", YOLO_CLASSES.len()));
    for (i, name) in YOLO_CLASSES.iter().enumerate() {
        y.push_str(&format!("  {i}: {name}\n"));
    }
    y
}

/// Writes the images and labels of one sample; returns how many images, and how many
/// annotations were left out under `min_visible_px`.
fn export_sample(
    sample_dir: &Path,
    k: usize,
    split: &str,
    labels: YoloLabels,
    min_visible_px: u64,
    dir: &OutputDir,
) -> Result<(usize, usize), DatasetError> {
    let frag_path = sample_dir.join("annotations.json");
    let parse = |message: String| DatasetError::Parse {
        path: frag_path.clone(),
        message,
    };
    let text = read_own_text(&frag_path, DATASET_METADATA)?;
    let frag: serde_json::Value = serde_json::from_str(&text).map_err(|e| parse(e.to_string()))?;
    let empty = Vec::new();
    let (mut by_image, left_out) = annotations_by_image(&frag, min_visible_px);
    let mut n = 0;
    for image in frag["images"].as_array().unwrap_or(&empty) {
        let (Some(state), Some(camera), Some(id), Some(w), Some(h)) = (
            image["state"].as_str(),
            image["camera"].as_str(),
            image["id"].as_u64(),
            image["width"].as_u64(),
            image["height"].as_u64(),
        ) else {
            return Err(parse(
                "an image without state, camera, id, width or height".into(),
            ));
        };
        if !is_plain_name(state) || !is_plain_name(camera) || w == 0 || h == 0 {
            return Err(parse(format!(
                "image {id}: state {state:?} and camera {camera:?} must be plain names and its size positive"
            )));
        }
        let key = format!("{}-{state}-{camera}", sample_name(k));
        let colour = read_own_file(
            &sample_dir.join(format!("{state}-{camera}.png")),
            SAMPLE_FILE,
        )?;
        let mut txt = String::new();
        for ann in by_image.remove(&id).unwrap_or_default() {
            let line = label_line(ann, w as u32, h as u32, labels)
                .map_err(|why| parse(format!("image {id}: {why}")))?;
            txt.push_str(&line);
            txt.push('\n');
        }
        dir.write(
            &Path::new("images").join(split).join(format!("{key}.png")),
            &colour,
        )?;
        dir.write(
            &Path::new("labels").join(split).join(format!("{key}.txt")),
            txt.as_bytes(),
        )?;
        n += 1;
    }
    Ok((n, left_out))
}

/// One annotation's label line.
fn label_line(
    ann: &serde_json::Value,
    w: u32,
    h: u32,
    labels: YoloLabels,
) -> Result<String, String> {
    let category = ann["category_id"]
        .as_u64()
        .filter(|c| (1..=YOLO_CLASSES.len() as u64).contains(c))
        .ok_or("an annotation without a known category_id")?;
    let class = category - 1;
    let (fw, fh) = (f64::from(w), f64::from(h));
    match labels {
        YoloLabels::Boxes => {
            let b: Vec<f64> = ann["bbox"]
                .as_array()
                .map(|a| a.iter().filter_map(|v| v.as_f64()).collect())
                .filter(|b: &Vec<f64>| b.len() == 4)
                .ok_or("an annotation without a bbox of four numbers")?;
            Ok(format!(
                "{class} {:.6} {:.6} {:.6} {:.6}",
                (b[0] + 0.5 * b[2]) / fw,
                (b[1] + 0.5 * b[3]) / fh,
                b[2] / fw,
                b[3] / fh
            ))
        }
        YoloLabels::Polygons => {
            let mask = mask_of(&ann["segmentation"], w, h)?;
            let polygon = joined(&outlines(&mask, w, h));
            let mut line = class.to_string();
            for [x, y] in polygon {
                line.push_str(&format!(
                    " {:.6} {:.6}",
                    f64::from(x) / fw,
                    f64::from(y) / fh
                ));
            }
            Ok(line)
        }
    }
}

/// The mask (row-major, `w` x `h`) of a COCO RLE segmentation, uncompressed or compressed.
pub(crate) fn mask_of(seg: &serde_json::Value, w: u32, h: u32) -> Result<Vec<bool>, String> {
    let size: Vec<u64> = seg["size"]
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_u64()).collect())
        .unwrap_or_default();
    if size != [u64::from(h), u64::from(w)] {
        return Err(format!(
            "a segmentation of size {size:?}, not the image's [{h}, {w}]"
        ));
    }
    let counts: Vec<u32> = match &seg["counts"] {
        serde_json::Value::String(s) => super::coco::rle_counts_of_string(s)
            .ok_or("a segmentation whose counts string is not COCO RLE")?,
        serde_json::Value::Array(a) => a
            .iter()
            .map(|v| v.as_u64().and_then(|c| u32::try_from(c).ok()))
            .collect::<Option<Vec<u32>>>()
            .ok_or("a segmentation whose counts are not counts")?,
        _ => return Err("an annotation without an RLE segmentation".into()),
    };
    let n = (w as usize) * (h as usize);
    if counts.iter().map(|&c| c as usize).sum::<usize>() != n {
        return Err(format!("a segmentation whose runs do not sum to {w} x {h}"));
    }
    let mut mask = vec![false; n];
    let (mut at, mut value) = (0usize, false);
    for &c in &counts {
        for i in at..at + c as usize {
            // Column-major runs.
            let (x, y) = (i / h as usize, i % h as usize);
            mask[y * w as usize + x] = value;
        }
        at += c as usize;
        value = !value;
    }
    Ok(mask)
}

/// The outer boundary of each 4-connected piece of `mask`, as polygons of pixel corners
/// (`[x, y]`, 0..=w, 0..=h), clockwise on the image (y down), collinear corners dropped;
/// pieces in the order of their first pixel (row by row).
pub(crate) fn outlines(mask: &[bool], w: u32, h: u32) -> Vec<Vec<[u32; 2]>> {
    let (w, h) = (w as i64, h as i64);
    let mut piece = vec![usize::MAX; mask.len()];
    let mut out = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || piece[start] != usize::MAX {
            continue;
        }
        // Flood fill this piece (4-connected).
        let id = out.len();
        piece[start] = id;
        let mut stack = vec![start];
        while let Some(p) = stack.pop() {
            let (x, y) = ((p as i64) % w, (p as i64) / w);
            for (nx, ny) in [(x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)] {
                if (0..w).contains(&nx) && (0..h).contains(&ny) {
                    let q = (ny * w + nx) as usize;
                    if mask[q] && piece[q] == usize::MAX {
                        piece[q] = id;
                        stack.push(q);
                    }
                }
            }
        }
        let inside = |x: i64, y: i64| {
            (0..w).contains(&x) && (0..h).contains(&y) && piece[(y * w + x) as usize] == id
        };
        // Its first pixel's top-left corner, heading east with the piece on the right.
        let (x0, y0) = ((start as i64) % w, (start as i64) / w);
        let mut corner = (x0 + 1, y0);
        let mut dir = (1i64, 0i64);
        let mut polygon = vec![[x0 as u32, y0 as u32]];
        while corner != (x0, y0) {
            let (cx, cy) = corner;
            // The pixels ahead of the corner, left and right of the heading.
            let (left, right) = match dir {
                (1, 0) => ((cx, cy - 1), (cx, cy)),
                (0, 1) => ((cx, cy), (cx - 1, cy)),
                (-1, 0) => ((cx - 1, cy), (cx - 1, cy - 1)),
                _ => ((cx - 1, cy - 1), (cx, cy - 1)),
            };
            let turned = if !inside(right.0, right.1) {
                (-dir.1, dir.0) // Right (y down): the piece ends here.
            } else if inside(left.0, left.1) {
                (dir.1, -dir.0) // Left: the piece goes on round the corner.
            } else {
                dir
            };
            if turned != dir {
                polygon.push([cx as u32, cy as u32]);
                dir = turned;
            }
            corner = (cx + dir.0, cy + dir.1);
        }
        out.push(polygon);
    }
    out
}

/// One polygon of several: each after the first joined to the first's first corner by a
/// zero-width bridge there and back.
pub(crate) fn joined(polygons: &[Vec<[u32; 2]>]) -> Vec<[u32; 2]> {
    let mut out: Vec<[u32; 2]> = Vec::new();
    let Some(first) = polygons.first() else {
        return out;
    };
    out.extend(first);
    for p in &polygons[1..] {
        out.push(first[0]);
        out.extend(p);
        out.push(p[0]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mask(w: u32, rows: &[&str]) -> Vec<bool> {
        let m: Vec<bool> = rows
            .iter()
            .flat_map(|r| r.chars().map(|c| c == '#'))
            .collect();
        assert_eq!(m.len(), (w as usize) * rows.len());
        m
    }

    #[test]
    fn a_rectangle_is_its_four_corners_clockwise() {
        let m = mask(4, &["....", ".##.", ".##.", "...."]);
        assert_eq!(
            outlines(&m, 4, 4),
            vec![vec![[1, 1], [3, 1], [3, 3], [1, 3]]]
        );
    }

    #[test]
    fn an_l_its_six_corners_and_diagonal_pixels_two_pieces() {
        let m = mask(3, &["#..", "#..", "###"]);
        assert_eq!(
            outlines(&m, 3, 3),
            vec![vec![[0, 0], [1, 0], [1, 2], [3, 2], [3, 3], [0, 3]]]
        );
        let d = mask(2, &["#.", ".#"]);
        let pieces = outlines(&d, 2, 2);
        assert_eq!(pieces.len(), 2);
        assert_eq!(pieces[1], vec![[1, 1], [2, 1], [2, 2], [1, 2]]);
        let j = joined(&pieces);
        assert_eq!(j.len(), 4 + 1 + 4 + 1);
    }

    #[test]
    fn masks_decode_from_both_rle_forms() {
        let m = mask(3, &["#..", "##.", "..."]);
        let counts = crate::dataset::coco::rle(&m, 3, 3);
        let plain = serde_json::json!({"counts": counts, "size": [3, 3]});
        let packed = serde_json::json!({"counts": crate::dataset::coco::rle_string(&counts), "size": [3, 3]});
        assert_eq!(mask_of(&plain, 3, 3).unwrap(), m);
        assert_eq!(mask_of(&packed, 3, 3).unwrap(), m);
        assert!(mask_of(&plain, 4, 3).is_err());
    }
}
