//! GPU tests, on the software adapter in CI.
//!
//! Gated by `ISOLATE_GPU_TESTS` when the tests are built (`tests/gate.rs`): unset or
//! `require`, a missing adapter fails every GPU test; `skip` marks them ignored.
//! The adapter in use is printed once, before the first GPU test.

use std::io::Write;
use std::sync::OnceLock;

use glam::Vec3;
use isolate::gpu::{AdapterChoice, GpuContext};
use isolate::physics::{PhysicsConfig, World};
use isolate::render::{is_robot_id, Lighting, Renderer, ViewSet, ID_FIRST_BRICK, ID_TABLE};
use isolate::scene::camera::CAMERA_NAMES;
use isolate::scene::generate::{paper_config, PAPER_SEED};
use isolate::scene::snapshot::Snapshot;
use isolate::scene::{Brick, Role, Scene};

use crate::util::root;

/// Writes past libtest's output capture, so the line shows in a normal `cargo test`.
fn say(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// The adapter every GPU test shares (software first), made once; a missing one fails the
/// test (build with `ISOLATE_GPU_TESTS=skip` to ignore the GPU tests instead).
pub(crate) fn shared_adapter() -> &'static (wgpu::Instance, wgpu::Adapter) {
    static ADAPTER: OnceLock<(wgpu::Instance, wgpu::Adapter)> = OnceLock::new();
    ADAPTER.get_or_init(|| {
        isolate::gpu::quiet_vulkan_loader();
        let backends = isolate::gpu::backends_from_env().expect("WGPU_BACKEND");
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
        desc.backends = backends;
        desc.flags |= wgpu::InstanceFlags::VALIDATION;
        let instance = wgpu::Instance::new(desc);
        // Software first, as rerun's select_testing_adapter does: the CI adapter.
        let adapter = isolate::gpu::select_adapter(&instance, backends, AdapterChoice::Software)
            .or_else(|_| isolate::gpu::select_adapter(&instance, backends, AdapterChoice::Auto))
            .unwrap_or_else(|e| {
                panic!("{e} (build the tests with ISOLATE_GPU_TESTS=skip to ignore the GPU tests)")
            });
        let i = adapter.get_info();
        say(&format!(
            "GPU tests on adapter: {} ({:?}, {:?}, driver {} {})",
            i.name, i.device_type, i.backend, i.driver, i.driver_info
        ));
        (instance, adapter)
    })
}

/// A fresh device on the shared adapter.
pub(crate) fn gpu() -> GpuContext {
    let (instance, adapter) = shared_adapter();
    GpuContext::from_adapter(instance.clone(), adapter.clone()).expect("device")
}

pub(crate) fn settled_snapshot(scene: &Scene) -> Snapshot {
    World::settled(scene, PhysicsConfig::default()).0.snapshot()
}

pub(crate) fn render(ctx: &GpuContext, snap: &Snapshot, size: u32) -> ViewSet {
    let mut r = Renderer::new(ctx, size, Lighting::default()).unwrap();
    r.render(ctx, snap).unwrap()
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn interest_centre_projects_onto_its_own_pixels_in_every_camera() {
    let ctx = gpu();
    let scene = paper_config(1, PAPER_SEED).unwrap();
    let snap = settled_snapshot(&scene);
    let interest = snap.brick(0).unwrap();
    for size in [128, 100, 37] {
        let set = render(&ctx, &snap, size);
        for view in &set.views {
            let uv = view.camera.project(interest.p_in_world).unwrap();
            let id = ID_FIRST_BRICK;
            // Within 1 px: some pixel of the 3 x 3 block around the projection shows it.
            let (cx, cy) = (uv.x.floor() as i64, uv.y.floor() as i64);
            let hit = (-1..=1).any(|dy| {
                (-1..=1).any(|dx| {
                    let (x, y) = (cx + dx, cy + dy);
                    x >= 0
                        && y >= 0
                        && (x as u32) < size
                        && (y as u32) < size
                        && view.id_at(x as u32, y as u32) == id
                })
            });
            assert!(
                hit,
                "{} at {size} px: projection {uv} does not land on the object of interest",
                view.camera.name
            );
        }
        // From the top, the centroid of its pixels is its projected top-face centre.
        let top = set.get("top").unwrap();
        let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
        for y in 0..size {
            for x in 0..size {
                if top.id_at(x, y) == ID_FIRST_BRICK {
                    sx += x as f32 + 0.5;
                    sy += y as f32 + 0.5;
                    n += 1.0;
                }
            }
        }
        let top_face = interest.p_in_world + Vec3::Z * 0.0095;
        let uv = top.camera.project(top_face).unwrap();
        let c = glam::Vec2::new(sx / n, sy / n);
        assert!(
            c.distance(uv) <= 1.0,
            "{size} px: centroid {c} vs projection {uv}"
        );
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn every_uncovered_brick_shows_in_the_top_view_and_a_covered_one_does_not() {
    let ctx = gpu();
    let scene = paper_config(1, PAPER_SEED).unwrap();
    let snap = settled_snapshot(&scene);
    let top = render(&ctx, &snap, 128);
    let top = top.get("top").unwrap();
    for b in &snap.bricks {
        let covered = snap.bricks.iter().any(|o| {
            o.p_in_world.z > b.p_in_world.z + 0.01
                && (o.p_in_world.truncate() - b.p_in_world.truncate()).length() < 0.005
        });
        if !covered {
            assert!(
                top.brick_pixels(b.index) > 20,
                "brick {} has {} px",
                b.index,
                top.brick_pixels(b.index)
            );
        }
    }
    // An exact stack: the bottom brick is hidden from the top camera, seen by the others.
    let mut bricks = vec![Brick::new(Role::Interest, 0.0, 0.0)];
    bricks.push(Brick {
        level: 1,
        ..Brick::new(Role::Noise, 0.0, 0.0)
    });
    let stack = Scene::new("stack", bricks);
    let set = render(&ctx, &settled_snapshot(&stack), 128);
    assert_eq!(set.get("top").unwrap().brick_pixels(0), 0);
    assert!(set.get("top").unwrap().brick_pixels(1) > 50);
    for name in &CAMERA_NAMES[1..] {
        assert!(set.get(name).unwrap().brick_pixels(0) > 10, "{name}");
    }
    // The table fills the rest of the top view but a strip along its bottom edge, past the
    // table's near edge (the gap before the robot); the robot, at home, is out of sight.
    let top = set.get("top").unwrap();
    assert_eq!(top.id_at(12, 64), ID_TABLE);
    assert!(
        top.ids.iter().all(|&id| !is_robot_id(id)),
        "the robot in view"
    );
    for (i, &id) in top.ids.iter().enumerate() {
        let row = i as u32 / 128;
        assert!(id != 0 || row >= 124, "background at row {row}");
    }
    assert_eq!(top.id_at(64, 127), 0, "the gap between table and robot");
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn depth_is_the_distance_along_the_optical_axis_in_metres() {
    let ctx = gpu();
    let scene = paper_config(4, PAPER_SEED).unwrap();
    let snap = settled_snapshot(&scene);
    let set = render(&ctx, &snap, 128);
    for view in &set.views {
        for (i, &d) in view.depth_m.iter().enumerate() {
            let id = view.ids[i];
            assert_eq!(
                d == 0.0,
                id == 0,
                "{}: depth {d} at id {id}",
                view.camera.name
            );
        }
        // At a table pixel, the ray through the pixel centre meets z = 0 at that depth.
        let size = view.camera.width_px;
        let (x, y) = (0..size * size)
            .map(|i| (i % size, i / size))
            .find(|&(x, y)| view.id_at(x, y) == ID_TABLE && view.id_at(x + 1, y) == ID_TABLE)
            .unwrap();
        let p = view
            .camera
            .unproject_to_plane(glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5), 0.0)
            .unwrap();
        let expected = view.camera.camera_from_world().transform_point3(p).z;
        let got = view.depth_m[(y * size + x) as usize];
        assert!(
            (got - expected).abs() < 1e-3,
            "{}: {got} vs {expected}",
            view.camera.name
        );
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn the_same_scene_renders_identical_bytes_twice() {
    let ctx = gpu();
    let snap = settled_snapshot(&paper_config(10, PAPER_SEED).unwrap());
    let mut r = Renderer::new(&ctx, 128, Lighting::default()).unwrap();
    let a = r.render(&ctx, &snap).unwrap();
    let b = r.render(&ctx, &snap).unwrap();
    assert_eq!(a, b);
    let c = render(&ctx, &snap, 128);
    assert_eq!(a, c, "a fresh renderer gives the same bytes");
}

/// Three worlds rendered in one submission, each with its own renderer (one of them a
/// renderer that drew another scene before): every set equals the world's own render,
/// colour, IDs and depth, pixel for pixel; a renderer with the wrong cameras is refused.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_batch_of_worlds_renders_each_as_it_renders_alone() {
    let ctx = gpu();
    let snaps: Vec<Snapshot> = [2, 5, 9]
        .map(|k| settled_snapshot(&paper_config(k, PAPER_SEED).unwrap()))
        .into();
    let alone: Vec<ViewSet> = snaps.iter().map(|s| render(&ctx, s, 128)).collect();
    let mut renderers: Vec<Renderer> = (0..3)
        .map(|_| Renderer::new(&ctx, 128, Lighting::default()).unwrap())
        .collect();
    renderers[1].render(&ctx, &snaps[0]).unwrap();
    let mut batch: Vec<(&mut Renderer, &Snapshot)> = renderers.iter_mut().zip(&snaps).collect();
    let batched = Renderer::render_batch(&ctx, &mut batch).unwrap();
    assert_eq!(batched.len(), 3);
    for (k, (b, a)) in batched.iter().zip(&alone).enumerate() {
        assert!(
            b == a,
            "world {k}: the batched views differ from its own render"
        );
    }
    assert_ne!(batched[0], batched[1]);
    let mut top = Renderer::top_only(&ctx, 128, Lighting::default()).unwrap();
    let err = Renderer::render_batch(&ctx, &mut [(&mut top, &snaps[0])]).unwrap_err();
    assert!(err.to_string().contains("four-view"), "{err}");
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn every_size_from_32_to_1024_works_and_others_are_refused() {
    let ctx = gpu();
    let snap = settled_snapshot(&paper_config(2, PAPER_SEED).unwrap());
    for size in [32, 33, 65, 1024] {
        let set = render(&ctx, &snap, size);
        for v in &set.views {
            assert_eq!(v.ids.len(), (size * size) as usize);
            assert!(v.brick_pixels(0) > 0, "{} at {size}", v.camera.name);
        }
    }
    for size in [0, 31, 1025] {
        assert!(Renderer::new(&ctx, size, Lighting::default()).is_err());
    }
}

/// Golden images: paper-01 from each camera at 128 px, against `tests/golden/`.
///
/// Tolerance: the mean absolute difference over all channels must stay under 1.0 (of 255)
/// and under 0.5 % of pixels may differ by more than 24 in any channel. Rasterisers may
/// legitimately disagree on edge pixels and on the last bit of shading (lavapipe versions,
/// real GPUs); a wrong camera, light or colour moves far more than that. Set
/// `ISOLATE_UPDATE_GOLDEN=1` to rewrite the references.
#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn golden_images_of_paper_01() {
    let ctx = gpu();
    let snap = settled_snapshot(&paper_config(1, PAPER_SEED).unwrap());
    let set = render(&ctx, &snap, 128);
    let update = std::env::var("ISOLATE_UPDATE_GOLDEN").is_ok_and(|v| v == "1");
    let dir = root().join("tests/golden");
    let fail_dir = root().join("target/golden-failures");
    let mut failures = Vec::new();
    for view in &set.views {
        let name = &view.camera.name;
        let path = dir.join(format!("paper-01-{name}.png"));
        let actual = image::RgbaImage::from_raw(128, 128, view.colour_rgba8.clone()).unwrap();
        if update {
            actual.save(&path).unwrap();
            continue;
        }
        let expected = image::open(&path)
            .unwrap_or_else(|e| {
                panic!(
                    "{}: {e} (ISOLATE_UPDATE_GOLDEN=1 creates it)",
                    path.display()
                )
            })
            .to_rgba8();
        let mut sum = 0u64;
        let mut bad = 0usize;
        let mut diff = image::RgbaImage::new(128, 128);
        for (i, (a, e)) in actual.pixels().zip(expected.pixels()).enumerate() {
            let d: Vec<u8> = (0..3).map(|c| a[c].abs_diff(e[c])).collect();
            sum += d.iter().map(|&x| x as u64).sum::<u64>();
            let worst = *d.iter().max().unwrap();
            if worst > 24 {
                bad += 1;
            }
            diff.put_pixel(
                i as u32 % 128,
                i as u32 / 128,
                image::Rgba([worst.saturating_mul(4), 0, 0, 255]),
            );
        }
        let mean = sum as f64 / (128.0 * 128.0 * 3.0);
        let bad_share = bad as f64 / (128.0 * 128.0);
        if mean >= 1.0 || bad_share >= 0.005 {
            std::fs::create_dir_all(&fail_dir).unwrap();
            actual
                .save(fail_dir.join(format!("paper-01-{name}-actual.png")))
                .unwrap();
            diff.save(fail_dir.join(format!("paper-01-{name}-difference.png")))
                .unwrap();
            failures.push(format!(
                "{name}: mean diff {mean:.3}, {:.2} % pixels off",
                100.0 * bad_share
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "golden mismatch (actual and difference images in {}): {failures:?}",
        fail_dir.display()
    );
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn render_command_writes_every_file_and_refuses_to_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let scene = root().join("assets/scenes/paper-01.json");
    let args = [
        "render",
        "--scene",
        scene.to_str().unwrap(),
        "--out",
        "out",
        "--size",
        "64",
    ];
    let out = crate::util::command(dir.path(), &args)
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    let (stdout, stderr) = crate::util::text(&out);
    assert!(out.status.success(), "{stdout}{stderr}");
    assert!(stderr.is_empty(), "stderr must stay clean: {stderr:?}");
    for name in isolate::render::files::file_names(&CAMERA_NAMES) {
        assert!(dir.path().join("out").join(&name).is_file(), "{name}");
    }
    let ids = image::open(dir.path().join("out/top-ids.png")).unwrap();
    assert!(matches!(ids, image::DynamicImage::ImageLuma16(_)));
    let depth = image::open(dir.path().join("out/top-depth.png"))
        .unwrap()
        .into_luma16();
    let cams: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/cameras.json")).unwrap(),
    )
    .unwrap();
    // Straight down from the top camera at the image's centre: the table, the camera's
    // height away.
    let height_mm = cams["cameras"][0]["world_from_camera"][2][3]
        .as_f64()
        .unwrap()
        * 1e3;
    let centre_mm = depth.get_pixel(32, 32)[0] as f64;
    assert!(
        (centre_mm - height_mm).abs() < 3.0,
        "depth at the centre {centre_mm} mm, camera {height_mm} mm up"
    );
    assert_eq!(cams["cameras"].as_array().unwrap().len(), 4);
    assert_eq!(cams["cameras"][0]["k"][0][2], 32.0);

    let again = crate::util::isolate(dir.path(), &args);
    assert_eq!(again.status.code(), Some(2));
    assert!(crate::util::text(&again).1.contains("--force"));
    let mut forced: Vec<&str> = args.to_vec();
    forced.push("--force");
    assert!(crate::util::isolate(dir.path(), &forced).status.success());
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn no_matching_adapter_is_a_clear_error_with_exit_code_2() {
    let dir = tempfile::tempdir().unwrap();
    let scene = root().join("assets/scenes/paper-01.json");
    let out = crate::util::command(
        dir.path(),
        &["render", "--scene", scene.to_str().unwrap(), "--out", "out"],
    )
    .env("WGPU_ADAPTER_NAME", "no-such-adapter-anywhere")
    .output()
    .unwrap();
    let (_, stderr) = crate::util::text(&out);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no GPU adapter found"), "{stderr}");
    assert!(stderr.contains("no-such-adapter-anywhere"), "{stderr}");
    // The advice is about the name asked for, not about installing a driver.
    assert!(
        stderr.contains("WGPU_ADAPTER_NAME matched none of the adapters found"),
        "{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(!dir.path().join("out").exists(), "nothing may be written");
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn doctor_reports_the_adapter_and_a_verdict() {
    let dir = tempfile::tempdir().unwrap();
    let out = crate::util::isolate(dir.path(), &["doctor", "--adapter", "software"]);
    let (stdout, stderr) = crate::util::text(&out);
    assert!(out.status.success(), "{stdout}{stderr}");
    for needle in [
        "chosen adapter",
        "driver:",
        "backend:",
        "limits:",
        "smoke render",
        "verdict: OK",
    ] {
        assert!(stdout.contains(needle), "{needle}: {stdout}");
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn render_and_perceive_benchmarks_take_a_scene_file() {
    let dir = tempfile::tempdir().unwrap();
    let scene = root().join("assets/scenes/paper-02.json");
    for bench in ["render", "perceive"] {
        let out = crate::util::isolate(
            dir.path(),
            &[
                "bench",
                bench,
                "--scene",
                scene.to_str().unwrap(),
                "--runs",
                "1",
                "--frames",
                "2",
                "--json",
            ],
        );
        let (stdout, stderr) = crate::util::text(&out);
        assert!(out.status.success(), "{stdout}{stderr}");
        let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
        assert_eq!(v["scene"], "paper-02", "{stdout}");
        if bench == "render" {
            // With and without the robot, side by side from one run.
            for key in ["view_sets_per_s", "view_sets_per_s_without_robot"] {
                assert!(v[key].as_f64().unwrap() > 0.0, "{key}: {stdout}");
            }
            assert!(
                v["robot_cost_pct"].as_f64().unwrap().is_finite(),
                "{stdout}"
            );
        }
    }
}
