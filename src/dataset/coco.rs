//! The COCO records of a sample's views: uncompressed and compressed RLE (as pycocotools
//! writes them), image ids, file names, boxes, and each view's image and annotations
//! (visible and amodal masks, poses in the camera, visible fractions, hidden instances).

use super::options::RleFormat;
use super::pose;
use crate::render::{is_robot_id, ID_FIRST_BRICK};
use crate::scene::snapshot::Snapshot;
use crate::scene::Role;

/// Uncompressed COCO RLE of a mask (column-major runs, starting with background).
pub(crate) fn rle(mask: &[bool], width: u32, height: u32) -> Vec<u32> {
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
pub(crate) const CATEGORY_ROBOT: u32 = 3;
/// COCO category of the distractors.
pub(crate) const CATEGORY_DISTRACTOR: u32 = 4;
/// Annotation slots per image: `image_id * 1024 + 1 + brick` (bricks 0-999; the scene
/// format allows 500), the robot `image_id * 1024 + 1023`.
const ANNOTATIONS_PER_IMAGE: u64 = 1024;
const ROBOT_SLOT: u64 = 1023;

/// COCO image id, from 1 (pycocotools' COCOeval treats id 0 as "no match"): unique per
/// sample, state and camera.
pub(crate) fn image_id(sample: usize, state: usize, camera: usize) -> u64 {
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
pub(crate) fn image_file(sample: usize, state: &str, camera: &str, suffix: &str) -> String {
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
    pub(crate) state_index: usize,
    pub state: &'a str,
    pub(crate) cam_index: usize,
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
pub(crate) fn coco_for_view(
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

/// COCO's compressed RLE string of uncompressed counts (as pycocotools' `rleToString`):
/// each count, less the count two before it from the third on, in 5-bit groups, low first,
/// each group + 48 with bit 0x20 set while more follow.
pub(crate) fn rle_string(counts: &[u32]) -> String {
    let mut s = String::new();
    for (i, &c) in counts.iter().enumerate() {
        let mut x = i64::from(c);
        if i > 2 {
            x -= i64::from(counts[i - 2]);
        }
        loop {
            let mut group = (x & 0x1f) as u8;
            x >>= 5;
            let more = if group & 0x10 != 0 { x != -1 } else { x != 0 };
            if more {
                group |= 0x20;
            }
            s.push(char::from(group + 48));
            if !more {
                break;
            }
        }
    }
    s
}

/// Uncompressed counts of COCO's compressed RLE string (as pycocotools' `rleFrString`):
/// the inverse of [`rle_string`]; `None` for a string that is not one.
pub(crate) fn rle_counts_of_string(s: &str) -> Option<Vec<u32>> {
    let bytes = s.as_bytes();
    let mut counts: Vec<u32> = Vec::new();
    let mut p = 0;
    while p < bytes.len() {
        let (mut x, mut k, mut more) = (0i64, 0u32, true);
        while more {
            let c = i64::from(*bytes.get(p)?) - 48;
            if !(0..64).contains(&c) || k > 12 {
                return None;
            }
            x |= (c & 0x1f) << (5 * k);
            more = c & 0x20 != 0;
            p += 1;
            k += 1;
            if !more && c & 0x10 != 0 {
                x |= -1i64 << (5 * k);
            }
        }
        if counts.len() > 2 {
            x += i64::from(counts[counts.len() - 2]);
        }
        counts.push(u32::try_from(x).ok()?);
    }
    Some(counts)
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
    fn compressed_rle_strings_decode_to_their_counts() {
        for counts in [
            vec![0u32, 5, 3],
            vec![7, 1, 100, 2, 3000, 40, 0, 1],
            vec![16384, 1, 16383],
        ] {
            assert_eq!(rle_counts_of_string(&rle_string(&counts)), Some(counts));
        }
        assert_eq!(rle_counts_of_string("\u{7f}"), None);
    }

    #[test]
    fn compressed_rle_matches_pycocotools() {
        // Strings from pycocotools 2 (`mask.frPyObjects` / `mask.encode`) for these counts.
        assert_eq!(rle_string(&[1, 2, 3, 10]), "1238");
        assert_eq!(rle_string(&[0, 16]), "0`0");
        assert_eq!(rle_string(&[100]), "T3");
        assert_eq!(rle_string(&[0, 1000, 3, 70000]), "0Xo03X\\S2");
        let counts = [
            2, 2, 1, 2, 1, 1, 1, 2, 1, 1, 1, 1, 2, 1, 4, 1, 2, 10, 1, 4, 1, 1, 6, 2, 1, 2, 1, 1, 1,
            1, 1, 2, 1, 1,
        ];
        assert_eq!(rle_string(&counts), "22100O010O001020N9OJ0M51K00O00010O");
    }
}
