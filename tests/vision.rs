//! Segmentation and regions against ground truth from the ID image and the physics.

use std::collections::{BTreeMap, BTreeSet};

use isolate::physics::{PhysicsConfig, World};
use isolate::render::{Lighting, Renderer, ViewSet, ID_FIRST_BRICK};
use isolate::scene::generate::{paper_config, PAPER_SEED};
use isolate::scene::snapshot::Snapshot;
use isolate::scene::{Role, Scene};
use isolate::vision::{segment_cpu, Label, LabelImage, Perceiver, Thresholds};

use crate::gpu::gpu;

fn settled(scene: &Scene) -> Snapshot {
    World::settled(scene, PhysicsConfig::default()).0.snapshot()
}

/// The true label of each top-view pixel, from the ID image.
fn truth(views: &ViewSet, snap: &Snapshot) -> Vec<Label> {
    let top = views.get("top").unwrap();
    top.ids
        .iter()
        .map(|&id| {
            if id < ID_FIRST_BRICK {
                return Label::Background;
            }
            match snap.brick((id - ID_FIRST_BRICK) as usize).map(|b| b.role) {
                Some(Role::Interest) => Label::Interest,
                Some(Role::Noise) => Label::Noise,
                // The segmentation knows green and blue only: a distractor is background.
                Some(Role::Distractor) | None => Label::Background,
            }
        })
        .collect()
}

fn iou(pred: &[Label], truth: &[Label], class: Label) -> f64 {
    let inter = pred
        .iter()
        .zip(truth)
        .filter(|(p, t)| **p == class && **t == class)
        .count();
    let union = pred
        .iter()
        .zip(truth)
        .filter(|(p, t)| **p == class || **t == class)
        .count();
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}

fn paper(kind: u8) -> Scene {
    paper_config(kind, PAPER_SEED).unwrap()
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn gpu_labels_equal_the_cpu_reference_on_the_ten_configurations() {
    let ctx = gpu();
    let t = Thresholds::default();
    let mut perceiver = Perceiver::new(&ctx, 128, Lighting::default(), t).unwrap();
    let mut renderer = Renderer::new(&ctx, 128, Lighting::default()).unwrap();
    for kind in 1..=10 {
        let snap = settled(&paper(kind));
        let views = renderer.render(&ctx, &snap).unwrap();
        let top = views.get("top").unwrap();
        let cpu = segment_cpu(&top.colour_rgba8, 128, &t);
        let gpu = perceiver.segment_gpu(&ctx, &snap, &top.camera).unwrap();
        assert_eq!(gpu.labels, cpu.labels, "paper-{kind:02}");
        assert_eq!(
            (gpu.counts, gpu.sum_x, gpu.sum_y),
            (cpu.counts, cpu.sum_x, cpu.sum_y),
            "paper-{kind:02} sums"
        );
    }
}

/// The perception of the four-view set's top view (what `Env` uses, one top render a step)
/// is the GPU perception's, labels, heights and regions, over the ten configurations and
/// random scenes; a view of another camera is refused.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn perceiving_a_rendered_top_view_equals_the_gpu_perception() {
    let ctx = gpu();
    let mut perceiver =
        Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    let mut scenes: Vec<Scene> = (1..=10).map(paper).collect();
    for (seed, pattern) in [
        (3, isolate::scene::generate::Pattern::Clusters),
        (4, isolate::scene::generate::Pattern::Uniform),
    ] {
        scenes.push(isolate::scene::generate::random_scene(seed, 20, pattern).unwrap());
    }
    for scene in &scenes {
        let snap = settled(scene);
        let views = perceiver.renderer_mut().render(&ctx, &snap).unwrap();
        let (from_view, view_labels) = perceiver.perceive_view(&views.views[0], &snap).unwrap();
        let (gpu, gpu_labels) = perceiver.perceive(&ctx, &snap).unwrap();
        assert_eq!(view_labels.labels, gpu_labels.labels, "{}", scene.name);
        assert_eq!(view_labels.height_m, gpu_labels.height_m, "{}", scene.name);
        assert_eq!(from_view, gpu, "{}", scene.name);
        let e = perceiver.perceive_view(&views.views[1], &snap).unwrap_err();
        assert!(e.to_string().contains("eval-1"), "{e}");
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn label_iou_is_at_least_0_98_per_class() {
    let ctx = gpu();
    let mut perceiver =
        Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    let mut renderer = Renderer::new(&ctx, 128, Lighting::default()).unwrap();
    let mut worst = [1.0f64; 3];
    for kind in 1..=10 {
        let snap = settled(&paper(kind));
        let views = renderer.render(&ctx, &snap).unwrap();
        let (_, labels) = perceiver.perceive(&ctx, &snap).unwrap();
        let t = truth(&views, &snap);
        for (k, class) in [Label::Interest, Label::Noise, Label::Background]
            .into_iter()
            .enumerate()
        {
            let v = iou(&labels.labels, &t, class);
            if !(class == Label::Interest && kind == 10) {
                worst[k] = worst[k].min(v);
            }
            if class == Label::Interest && kind == 10 {
                continue; // Hidden at the bottom of a stack: nothing to see.
            }
            assert!(v >= 0.98, "paper-{kind:02} {class:?}: IoU {v:.4}");
        }
    }
    eprintln!("worst label IoU over the ten configurations: interest {:.4}, noise {:.4}, background {:.4}", worst[0], worst[1], worst[2]);
}

/// Bricks whose top-view pixels touch no other brick's, with their pixel sets.
fn pixels_by_brick(views: &ViewSet) -> BTreeMap<u32, Vec<usize>> {
    let top = views.get("top").unwrap();
    let mut m: BTreeMap<u32, Vec<usize>> = BTreeMap::new();
    for (i, &id) in top.ids.iter().enumerate() {
        if id >= ID_FIRST_BRICK {
            m.entry(id).or_default().push(i);
        }
    }
    m
}

fn neighbours_of(views: &ViewSet, pixels: &[usize]) -> BTreeSet<u32> {
    let top = views.get("top").unwrap();
    let size = top.camera.width_px as i64;
    let own = top.ids[pixels[0]];
    let mut out = BTreeSet::new();
    for &p in pixels {
        let (x, y) = (p as i64 % size, p as i64 / size);
        for dy in -1..=1 {
            for dx in -1..=1 {
                let (nx, ny) = (x + dx, y + dy);
                if nx >= 0 && ny >= 0 && nx < size && ny < size {
                    let id = top.ids[(ny * size + nx) as usize];
                    if id >= ID_FIRST_BRICK && id != own {
                        out.insert(id);
                    }
                }
            }
        }
    }
    out
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn regions_find_every_separate_brick_and_centroids_are_within_3_mm() {
    let ctx = gpu();
    let mut perceiver =
        Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    let mut renderer = Renderer::new(&ctx, 128, Lighting::default()).unwrap();
    let (mut touching, mut split_right) = (0, 0);
    let (mut bricks_in_clusters, mut bricks_located) = (0, 0);
    let mut worst_mm: f32 = 0.0;
    for kind in 1..=10 {
        let scene = paper(kind);
        let snap = settled(&scene);
        let views = renderer.render(&ctx, &snap).unwrap();
        let (perception, _) = perceiver.perceive(&ctx, &snap).unwrap();
        let by_brick = pixels_by_brick(&views);
        for (&id, pixels) in &by_brick {
            let index = (id - ID_FIRST_BRICK) as usize;
            let b = snap.brick(index).unwrap();
            let lone = neighbours_of(&views, pixels).is_empty();
            let on_table = b.p_in_world.z < 0.015;
            if !lone {
                continue;
            }
            // A separate brick is a region of its own, at its true place if it is on the table.
            let region = match b.role {
                Role::Interest => perception.interest.clone(),
                Role::Noise => perception
                    .noise
                    .iter()
                    .find(|r| {
                        let c = (r.centroid_px[0] as usize, r.centroid_px[1] as usize);
                        views.get("top").unwrap().ids[c.1 * 128 + c.0] == id
                    })
                    .cloned(),
                Role::Distractor => continue,
            };
            let region =
                region.unwrap_or_else(|| panic!("paper-{kind:02}: lone brick {index} not found"));
            assert_eq!(
                region.bricks_estimate, 1,
                "paper-{kind:02} brick {index}: {region:?}"
            );
            if on_table {
                let e = glam::Vec2::from(region.centroid_m).distance(b.p_in_world.truncate()) * 1e3;
                worst_mm = worst_mm.max(e);
                assert!(
                    e <= 3.0,
                    "paper-{kind:02} brick {index}: centroid off by {e:.2} mm"
                );
            }
        }
        // Touching bricks: does the region's estimate match the bricks it holds?
        for r in &perception.noise {
            let top = views.get("top").unwrap();
            let mut ids = BTreeSet::new();
            for &p in &r.pixels {
                let id = top.ids[p as usize];
                if id >= ID_FIRST_BRICK
                    && snap
                        .brick((id - ID_FIRST_BRICK) as usize)
                        .is_some_and(|b| b.role == Role::Noise)
                {
                    ids.insert(id);
                }
            }
            let holds = ids
                .iter()
                .filter(|id| by_brick[id].len() as f32 > 0.3 * perception.brick_area_px)
                .count();
            if holds > 1 {
                touching += 1;
                if r.bricks.len() == holds {
                    split_right += 1;
                }
                // Each brick it holds: is an estimate within 10 mm of its true centre?
                for id in ids
                    .iter()
                    .filter(|id| by_brick[id].len() as f32 > 0.3 * perception.brick_area_px)
                {
                    let b = snap.brick((id - ID_FIRST_BRICK) as usize).unwrap();
                    bricks_in_clusters += 1;
                    let near = r.bricks.iter().any(|e| {
                        glam::Vec2::from(e.centroid_m).distance(b.p_in_world.truncate()) < 0.010
                    });
                    if near {
                        bricks_located += 1;
                    }
                }
            }
        }
    }
    let rate = split_right as f64 / touching.max(1) as f64;
    eprintln!(
        "touching-brick regions split into the right count: {split_right} of {touching} ({:.0} %); \
         bricks in them with an estimate within 10 mm: {bricks_located} of {bricks_in_clusters}; \
         worst lone-brick centroid error {worst_mm:.2} mm",
        100.0 * rate
    );
    assert!(touching > 0, "the configurations have touching bricks");
    // Measured 20 of 21 when written; the floor catches a regression, not noise.
    assert!(rate >= 0.8, "split success rate {rate:.2}");
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn segmentation_holds_under_colour_and_light_jitter() {
    let ctx = gpu();
    let mut worst = 1.0f64;
    for (i, (hue_deg, brightness)) in [
        (-10.0f64, 0.7f32),
        (10.0, 1.3),
        (-10.0, 1.3),
        (10.0, 0.7),
        (0.0, 1.0),
    ]
    .into_iter()
    .enumerate()
    {
        let mut lighting = Lighting::default();
        lighting.ambient *= brightness;
        lighting.diffuse *= brightness;
        lighting.to_light_in_world =
            glam::Vec3::new(0.35 - 0.2 * i as f32, -0.45 + 0.2 * i as f32, 1.0).normalize();
        let mut perceiver = Perceiver::new(&ctx, 128, lighting, Thresholds::default()).unwrap();
        let mut renderer = Renderer::new(&ctx, 128, lighting).unwrap();
        for kind in [1u8, 4, 8, 10] {
            let mut scene = paper(kind);
            for b in &mut scene.bricks {
                b.colour = Some(rotate_hue(b.role.default_colour(), hue_deg));
            }
            let snap = settled(&scene);
            let views = renderer.render(&ctx, &snap).unwrap();
            let (_, labels): (_, LabelImage) = perceiver.perceive(&ctx, &snap).unwrap();
            let t = truth(&views, &snap);
            for class in [Label::Interest, Label::Noise] {
                if class == Label::Interest && kind == 10 {
                    continue;
                }
                let v = iou(&labels.labels, &t, class);
                worst = worst.min(v);
                assert!(
                    v >= 0.95,
                    "paper-{kind:02} hue {hue_deg:+} brightness {brightness}: {class:?} IoU {v:.4}"
                );
            }
        }
    }
    eprintln!("worst interest/noise IoU under jitter: {worst:.4}");
}

fn rotate_hue(rgb: [f64; 3], deg: f64) -> [f64; 3] {
    isolate::scene::rotate_hue(rgb, deg, 1.0)
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn perceive_command_prints_regions_as_json_and_writes_pictures() {
    let dir = tempfile::tempdir().unwrap();
    let scene = crate::util::root().join("assets/scenes/paper-06.json");
    let args = [
        "perceive",
        "--scene",
        scene.to_str().unwrap(),
        "--json",
        "--out",
        "p",
    ];
    let out = crate::util::isolate(dir.path(), &args);
    let (stdout, stderr) = crate::util::text(&out);
    assert!(out.status.success(), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let interest = &v["interest"];
    assert!(interest["centroid_m"][0].as_f64().unwrap().abs() < 0.003);
    let noise = v["noise"].as_array().unwrap();
    assert!(noise.len() >= 5);
    for r in noise {
        for key in ["centroid_m", "area_px", "bricks_estimate", "bbox_px"] {
            assert!(!r[key].is_null(), "{key} missing: {r}");
        }
    }
    let total: u64 = noise
        .iter()
        .map(|r| r["bricks_estimate"].as_u64().unwrap())
        .sum();
    assert!(
        (15..=19).contains(&total),
        "about 17 noise bricks, estimated {total}"
    );
    for f in ["labels.png", "overlay.png", "perception.json"] {
        assert!(dir.path().join("p").join(f).is_file(), "{f}");
    }
    let again = crate::util::isolate(dir.path(), &args);
    assert_eq!(
        again.status.code(),
        Some(2),
        "refuses to overwrite without --force"
    );
}

/// 2x4 bricks (`bricks[].size`) are perceived as themselves, not as two 2x2 halves: alone
/// at four yaws, beside a 2x2 (end on and side on), and four in a row end to end with
/// 1 mm gaps (one region in the top view), each within the perception's measured error
/// (docs/cameras-and-vision.md: centres within 4 mm, yaw within 8 degrees).
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn two_by_four_bricks_are_perceived_as_one_brick_each() {
    use isolate::scene::Brick;
    let ctx = gpu();
    let mut perceiver =
        Perceiver::new(&ctx, 128, Lighting::default(), Thresholds::default()).unwrap();
    const LONG: [f64; 3] = [0.0636, 0.0318, 0.0192];
    let brick = |x: f64, y: f64, yaw_deg: f64, size_m: Option<[f64; 3]>| Brick {
        yaw_deg,
        size_m,
        ..Brick::new(Role::Noise, x, y)
    };
    let scene_of = |name: &str, noise: Vec<Brick>| {
        let mut s = paper(1);
        s.name = name.into();
        s.bricks = std::iter::once(Brick::new(Role::Interest, 0.0, 0.1))
            .chain(noise)
            .collect();
        s
    };
    let cases = [
        scene_of(
            "alone",
            vec![
                brick(-0.12, 0.0, 0.0, Some(LONG)),
                brick(0.12, 0.05, 37.0, Some(LONG)),
                brick(0.0, -0.03, 90.0, Some(LONG)),
                brick(0.15, -0.05, 120.0, Some(LONG)),
                brick(-0.1, 0.07, 0.0, None),
            ],
        ),
        scene_of(
            "beside a 2x2",
            vec![
                brick(-0.1, 0.05, 0.0, Some(LONG)),
                brick(-0.1 + 0.0318 + 0.016 + 0.001, 0.05, 0.0, None),
                brick(0.1, 0.0, 0.0, Some(LONG)),
                brick(0.1, 0.0318 + 0.001, 0.0, None),
            ],
        ),
        scene_of(
            "a row",
            (0..4)
                .map(|i| brick(-0.15 + i as f64 * 0.0646, -0.03, 0.0, Some(LONG)))
                .collect(),
        ),
    ];
    for scene in &cases {
        let snap = settled(scene);
        let (perception, _) = perceiver.perceive(&ctx, &snap).unwrap();
        let seen: Vec<_> = perception.noise.iter().flat_map(|r| &r.bricks).collect();
        let truth: Vec<_> = snap
            .bricks
            .iter()
            .filter(|b| b.role == Role::Noise)
            .collect();
        assert_eq!(
            seen.len(),
            truth.len(),
            "{}: {} bricks seen for {}: {seen:?}",
            scene.name,
            seen.len(),
            truth.len()
        );
        for b in truth {
            let at = b.p_in_world.truncate();
            let e = seen
                .iter()
                .min_by(|p, q| {
                    let d = |e: &&&isolate::vision::BrickEstimate| {
                        glam::Vec2::from(e.centroid_m).distance(at)
                    };
                    d(p).total_cmp(&d(q))
                })
                .unwrap();
            let off_mm = glam::Vec2::from(e.centroid_m).distance(at) * 1e3;
            let size = b.size_or(snap.brick_size_m);
            assert!(
                (e.size_m[0] - size.x).abs() < 0.003 && (e.size_m[1] - size.y).abs() < 0.003,
                "{}: the brick at {at} ({size}) seen as {:?}",
                scene.name,
                e.size_m
            );
            assert!(
                off_mm < 4.0,
                "{}: {at} seen {off_mm:.1} mm away",
                scene.name
            );
            if size.x != size.y {
                let x_axis = b.world_from_brick * glam::Vec3::X;
                let yaw = x_axis.y.atan2(x_axis.x).to_degrees();
                let err = (e.yaw_deg - yaw + 90.0).rem_euclid(180.0) - 90.0;
                assert!(
                    err.abs() < 8.0,
                    "{}: {at} yaw {yaw} seen {}",
                    scene.name,
                    e.yaw_deg
                );
            }
        }
    }
}
