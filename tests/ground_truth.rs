//! The dataset's pose ground truth: each annotation's `cam_R_m2c`, `cam_t_m2c` and
//! `box_corners_px` against the brick poses and cameras of `states.json`, and against the
//! depth image, whose visible pixels, back-projected through K and moved into the brick's
//! frame by the pose, must land on the brick.

use std::collections::BTreeMap;

use crate::util::isolate_ok;

type M3 = [[f64; 3]; 3];

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

/// The rotation of a unit quaternion `[x, y, z, w]`.
fn rotation(q: &[f64]) -> M3 {
    let (x, y, z, w) = (q[0], q[1], q[2], q[3]);
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - z * w),
            2.0 * (x * z + y * w),
        ],
        [
            2.0 * (x * y + z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - x * w),
        ],
        [
            2.0 * (x * z - y * w),
            2.0 * (y * z + x * w),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
}

fn mul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[i][k] * b[k][j]).sum()))
}

fn apply(a: &M3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| (0..3).map(|k| a[i][k] * v[k]).sum())
}

fn transpose(a: &M3) -> M3 {
    std::array::from_fn(|i| std::array::from_fn(|j| a[j][i]))
}

/// Whether `p` lies in the convex hull of `pts` (grown by `tol`).
fn in_hull(pts: &[[f64; 2]], p: [f64; 2], tol: f64) -> bool {
    let mut s: Vec<[f64; 2]> = pts.to_vec();
    s.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let order: Vec<[f64; 2]> = if pass == 0 {
            s.clone()
        } else {
            s.iter().rev().copied().collect()
        };
        for q in order {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    (0..hull.len()).all(|i| {
        let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2))
            .sqrt()
            .max(1e-12);
        cross(a, b, p) / len >= -tol
    })
}

/// Every brick annotation's pose equals the one `states.json` gives through the camera's
/// pose (R to 1e-5, t to 0.05 mm) and is a rotation; every visible pixel's depth,
/// back-projected and moved into the brick's frame, lies on the brick (within 1.5 mm of its
/// box, studs included); every visible pixel lies inside the projected box corners.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn annotated_poses_agree_with_the_states_and_the_depth() {
    let dir = tempfile::tempdir().unwrap();
    isolate_ok(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "2",
            "--seed",
            "9",
            "--planner",
            "paper",
            "--distractors",
            "2",
            "--out",
            "d",
        ],
    );
    let (mut checked, mut pixels, mut worst_mm) = (0, 0, 0.0f64);
    for k in 0..2 {
        let sample = dir.path().join(format!("d/samples/{k:06}"));
        let read = |name: &str| -> serde_json::Value {
            serde_json::from_str(&std::fs::read_to_string(sample.join(name)).unwrap()).unwrap()
        };
        let (states, coco) = (read("states.json"), read("annotations.json"));
        let by_state: BTreeMap<&str, &serde_json::Value> = states["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| (s["state"].as_str().unwrap(), s))
            .collect();
        for image in coco["images"].as_array().unwrap() {
            let state = by_state[image["state"].as_str().unwrap()];
            let (w, h) = (
                image["width"].as_u64().unwrap() as usize,
                image["height"].as_u64().unwrap() as usize,
            );
            let kk: Vec<Vec<f64>> = image["k"]
                .as_array()
                .unwrap()
                .iter()
                .map(|r| r.as_array().unwrap().iter().map(f).collect())
                .collect();
            let m: Vec<Vec<f64>> = image["world_from_camera"]
                .as_array()
                .unwrap()
                .iter()
                .map(|r| r.as_array().unwrap().iter().map(f).collect())
                .collect();
            let world_from_camera: M3 = std::array::from_fn(|i| std::array::from_fn(|j| m[i][j]));
            let eye = [m[0][3], m[1][3], m[2][3]];
            let camera_from_world = transpose(&world_from_camera);
            let depth = image::open(sample.join(format!(
                "{}-{}-depth.png",
                image["state"].as_str().unwrap(),
                image["camera"].as_str().unwrap()
            )))
            .unwrap()
            .into_luma16();
            for a in coco["annotations"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|a| a["image_id"] == image["id"])
            {
                let Some(index) = a["brick"].as_u64() else {
                    assert!(a.get("cam_R_m2c").is_none(), "the robot has no pose");
                    continue;
                };
                let b = state["bricks"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|b| b["brick"].as_u64() == Some(index))
                    .unwrap();
                let p: Vec<f64> = b["p_in_world_m"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(f)
                    .collect();
                let q: Vec<f64> = b["q_world_from_brick_xyzw"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(f)
                    .collect();
                let size: Vec<f64> = b["size_m"].as_array().unwrap().iter().map(f).collect();
                // Expected: camera_from_world * world_from_brick.
                let r_want = mul(&camera_from_world, &rotation(&q));
                let rel = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
                let t_want = apply(&camera_from_world, rel).map(|v| v * 1000.0);
                let r: Vec<f64> = a["cam_R_m2c"].as_array().unwrap().iter().map(f).collect();
                let t: Vec<f64> = a["cam_t_m2c"].as_array().unwrap().iter().map(f).collect();
                let r_got: M3 = std::array::from_fn(|i| std::array::from_fn(|j| r[3 * i + j]));
                for i in 0..3 {
                    assert!((t[i] - t_want[i]).abs() < 0.05, "t {t:?} vs {t_want:?}");
                    for j in 0..3 {
                        assert!(
                            (r_got[i][j] - r_want[i][j]).abs() < 1e-5,
                            "R {r:?} vs {r_want:?}"
                        );
                        let rrt: f64 = (0..3).map(|k| r_got[i][k] * r_got[j][k]).sum();
                        assert!((rrt - if i == j { 1.0 } else { 0.0 }).abs() < 1e-5);
                    }
                }
                let corners: Vec<[f64; 2]> = a["box_corners_px"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|c| [f(&c[0]), f(&c[1])])
                    .collect();
                assert_eq!(corners.len(), 8);
                // The visible pixels: on the brick by depth, inside the corners' hull.
                let mut mask = vec![false; w * h];
                let (mut at, mut on) = (0, false);
                for c in a["segmentation"]["counts"].as_array().unwrap() {
                    let c = c.as_u64().unwrap() as usize;
                    for i in at..at + c {
                        mask[(i % h) * w + i / h] = on;
                    }
                    at += c;
                    on = !on;
                }
                let r_t = transpose(&r_got);
                let stud = isolate::render::mesh::STUD_HEIGHT as f64;
                for (i, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
                    let (u, v) = ((i % w) as f64 + 0.5, (i / w) as f64 + 0.5);
                    assert!(
                        in_hull(&corners, [u, v], 0.75),
                        "pixel ({u}, {v}) outside {corners:?}"
                    );
                    let d_mm = f64::from(depth.get_pixel((i % w) as u32, (i / w) as u32)[0]);
                    let x = (u - kk[0][2]) / kk[0][0] * d_mm;
                    let y = (v - kk[1][2]) / kk[1][1] * d_mm;
                    let in_brick = apply(&r_t, [x - t[0], y - t[1], d_mm - t[2]]);
                    let half = [500.0 * size[0], 500.0 * size[1]];
                    let out_mm = [
                        in_brick[0].abs() - half[0],
                        in_brick[1].abs() - half[1],
                        (-500.0 * size[2] - in_brick[2])
                            .max(in_brick[2] - (500.0 + 1000.0 * stud) * size[2]),
                    ]
                    .into_iter()
                    .fold(f64::NEG_INFINITY, f64::max);
                    worst_mm = worst_mm.max(out_mm);
                    pixels += 1;
                }
                checked += 1;
            }
        }
    }
    eprintln!("{checked} annotations, {pixels} pixels back-projected: at most {worst_mm:.2} mm off the brick's box");
    assert!(
        checked > 50 && pixels > 1000,
        "{checked} annotations, {pixels} pixels"
    );
    assert!(
        worst_mm < 1.5,
        "a visible pixel lands {worst_mm:.2} mm off its brick"
    );
}

/// `--normals` and `--nocs`: normals are unit length where the ID image shows a brick or
/// the table and absent elsewhere; on the table they agree with the depth image's gradient
/// (a plane through points 4 pixels apart: median under 2 degrees, 95th percentile under
/// 5, the depth PNG's 1 mm steps being the error); every brick pixel's object coordinates
/// lie in 0-1 and, mapped back through the annotation's pose and K, land on the pixel's
/// centre (within 0.01 px) at its depth (within 0.6 mm).
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn normals_and_object_coordinates_agree_with_depth_and_poses() {
    let dir = tempfile::tempdir().unwrap();
    isolate_ok(
        dir.path(),
        &[
            "dataset",
            "--scenes",
            "1",
            "--seed",
            "9",
            "--planner",
            "paper",
            "--normals",
            "--nocs",
            "--out",
            "d",
        ],
    );
    let sample = dir.path().join("d/samples/000000");
    let coco: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sample.join("annotations.json")).unwrap())
            .unwrap();
    let stud = isolate::render::mesh::STUD_HEIGHT as f64;
    // Each brick's size in each state, from states.json.
    let states: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sample.join("states.json")).unwrap())
            .unwrap();
    let mut sizes: BTreeMap<(String, u64), [f64; 3]> = BTreeMap::new();
    for s in states["states"].as_array().unwrap() {
        for b in s["bricks"].as_array().unwrap() {
            let v: Vec<f64> = b["size_m"].as_array().unwrap().iter().map(f).collect();
            let key = (
                s["state"].as_str().unwrap().to_string(),
                b["brick"].as_u64().unwrap(),
            );
            sizes.insert(key, [v[0], v[1], v[2]]);
        }
    }
    let (mut table_angles, mut brick_px, mut worst_px, mut worst_mm) =
        (Vec::new(), 0, 0.0f64, 0.0f64);
    for image in coco["images"].as_array().unwrap() {
        let stem = format!(
            "{}-{}",
            image["state"].as_str().unwrap(),
            image["camera"].as_str().unwrap()
        );
        let load16 = |suffix: &str| image::open(sample.join(format!("{stem}{suffix}"))).unwrap();
        let normals = load16("-normals.png").into_rgb16();
        let nocs = load16("-nocs.png").into_rgb16();
        let ids = load16("-ids.png").into_luma16();
        let depth = load16("-depth.png").into_luma16();
        let (w, h) = (ids.width() as i64, ids.height() as i64);
        let kk: Vec<Vec<f64>> = image["k"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| r.as_array().unwrap().iter().map(f).collect())
            .collect();
        let at = |x: i64, y: i64| -> [f64; 3] {
            let d = f64::from(depth.get_pixel(x as u32, y as u32)[0]);
            [
                ((x as f64 + 0.5) - kk[0][2]) / kk[0][0] * d,
                ((y as f64 + 0.5) - kk[1][2]) / kk[1][1] * d,
                d,
            ]
        };
        let anns: Vec<&serde_json::Value> = coco["annotations"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|a| a["image_id"] == image["id"])
            .collect();
        for y in 0..h {
            for x in 0..w {
                let id = ids.get_pixel(x as u32, y as u32)[0] as u32;
                let n = normals
                    .get_pixel(x as u32, y as u32)
                    .0
                    .map(|c| f64::from(c) / 65535.0 * 2.0 - 1.0);
                let has = normals.get_pixel(x as u32, y as u32).0 != [0, 0, 0];
                let surface = id == isolate::render::ID_TABLE
                    || (isolate::render::ID_FIRST_BRICK..isolate::render::ID_ROBOT_FIRST)
                        .contains(&id);
                assert_eq!(has, surface, "({x}, {y}) id {id}: a normal where the ID image shows none, or none where it shows one");
                if has {
                    let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                    assert!((len - 1.0).abs() < 1e-3, "({x}, {y}): |n| = {len}");
                }
                // The table's normal against the depth's gradient, where the patch is table.
                let s = 4;
                if id == isolate::render::ID_TABLE
                    && x >= s
                    && y >= s
                    && x + s < w
                    && y + s < h
                    && (-s..=s).all(|dy| {
                        (-s..=s).all(|dx| {
                            ids.get_pixel((x + dx) as u32, (y + dy) as u32)[0] as u32
                                == isolate::render::ID_TABLE
                        })
                    })
                {
                    let (a, b, c, d) = (at(x - s, y), at(x + s, y), at(x, y - s), at(x, y + s));
                    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                    let v = [d[0] - c[0], d[1] - c[1], d[2] - c[2]];
                    let g = [
                        u[1] * v[2] - u[2] * v[1],
                        u[2] * v[0] - u[0] * v[2],
                        u[0] * v[1] - u[1] * v[0],
                    ];
                    let gl = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
                    let cos = ((g[0] * n[0] + g[1] * n[1] + g[2] * n[2]) / gl).abs();
                    table_angles.push(cos.min(1.0).acos().to_degrees());
                }
                // Object coordinates back through the pose and K.
                let c = nocs
                    .get_pixel(x as u32, y as u32)
                    .0
                    .map(|v| f64::from(v) / 65535.0);
                if !(isolate::render::ID_FIRST_BRICK..isolate::render::ID_ROBOT_FIRST).contains(&id)
                {
                    assert_eq!(c, [0.0; 3], "({x}, {y}): coordinates off a brick");
                    continue;
                }
                let brick = u64::from(id - isolate::render::ID_FIRST_BRICK);
                let a = anns
                    .iter()
                    .find(|a| a["brick"].as_u64() == Some(brick))
                    .unwrap();
                let size = sizes[&(image["state"].as_str().unwrap().to_string(), brick)];
                assert!(c.iter().all(|v| (0.0..=1.0).contains(v)));
                let p = [
                    (c[0] - 0.5) * size[0],
                    (c[1] - 0.5) * size[1],
                    c[2] * size[2] * (1.0 + stud) - 0.5 * size[2],
                ];
                let r: Vec<f64> = a["cam_R_m2c"].as_array().unwrap().iter().map(f).collect();
                let t: Vec<f64> = a["cam_t_m2c"].as_array().unwrap().iter().map(f).collect();
                let q: Vec<f64> = (0..3)
                    .map(|i| (0..3).map(|j| r[3 * i + j] * p[j] * 1000.0).sum::<f64>() + t[i])
                    .collect();
                let (u, v) = (
                    kk[0][0] * q[0] / q[2] + kk[0][2],
                    kk[1][1] * q[1] / q[2] + kk[1][2],
                );
                worst_px = worst_px.max(
                    (u - (x as f64 + 0.5))
                        .abs()
                        .max((v - (y as f64 + 0.5)).abs()),
                );
                worst_mm =
                    worst_mm.max((q[2] - f64::from(depth.get_pixel(x as u32, y as u32)[0])).abs());
                brick_px += 1;
            }
        }
    }
    table_angles.sort_by(f64::total_cmp);
    let q = |p: f64| table_angles[((table_angles.len() - 1) as f64 * p) as usize];
    eprintln!(
        "table normals against the depth gradient over {} pixels: median {:.2}, p95 {:.2} degrees; {brick_px} brick pixels' coordinates back within {worst_px:.4} px and {worst_mm:.2} mm",
        table_angles.len(), q(0.5), q(0.95)
    );
    assert!(table_angles.len() > 1000 && brick_px > 1000);
    assert!(
        q(0.5) < 2.0 && q(0.95) < 5.0,
        "median {}, p95 {}",
        q(0.5),
        q(0.95)
    );
    // The pose and K are rounded (1e-6, 0.01 mm), the depth to 1 mm.
    assert!(
        worst_px < 0.05 && worst_mm < 0.6,
        "{worst_px} px, {worst_mm} mm"
    );
}
