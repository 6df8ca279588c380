//! The randomised appearance: colour only changes, the same appearance gives the same bytes,
//! highlights brighten bricks, the noise has the spread it is drawn with, blur blurs, and a
//! dataset records what it drew.

use isolate::render::appearance::{CameraResponse, Material};
use isolate::render::{Appearance, Lighting, Renderer, View, ViewSet, ID_FIRST_BRICK, ID_TABLE};
use isolate::scene::generate::{paper_config, PAPER_SEED};
use rand::SeedableRng;

use crate::gpu::{gpu, settled_snapshot};
use crate::util::isolate_ok;

fn drawn(seed: u64) -> Appearance {
    Appearance::draw(&mut rand_chacha::ChaCha8Rng::seed_from_u64(seed), 30)
}

fn render_with(
    ctx: &isolate::gpu::GpuContext,
    snap: &isolate::scene::snapshot::Snapshot,
    appearance: Option<Appearance>,
) -> ViewSet {
    let mut r = Renderer::new(ctx, 128, Lighting::default()).unwrap();
    r.set_appearance(appearance);
    r.render(ctx, snap).unwrap()
}

/// Linear values (the images are gamma 2.0) of channel `k` at the pixels `keep` selects.
fn linear(view: &View, k: usize, keep: impl Fn(usize) -> bool) -> Vec<f64> {
    (0..view.ids.len())
        .filter(|&i| keep(i))
        .map(|i| (view.colour_rgba8[4 * i + k] as f64 / 255.0).powi(2))
        .collect()
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_randomised_appearance_changes_the_colour_alone_and_repeats_when_set_again() {
    let ctx = gpu();
    let snap = settled_snapshot(&paper_config(4, PAPER_SEED).unwrap());
    let plain = render_with(&ctx, &snap, None);
    let mut r = Renderer::new(&ctx, 128, Lighting::default()).unwrap();
    r.set_appearance(Some(drawn(7)));
    let first = r.render(&ctx, &snap).unwrap();
    let next_frame = r.render(&ctx, &snap).unwrap();
    r.set_appearance(Some(drawn(7)));
    let again = r.render(&ctx, &snap).unwrap();
    for ((p, f), a) in plain.views.iter().zip(&first.views).zip(&again.views) {
        let name = &p.camera.name;
        assert_eq!(p.ids, f.ids, "{name}: IDs changed");
        assert_eq!(
            bytemuck::cast_slice::<f32, u8>(&p.depth_m),
            bytemuck::cast_slice::<f32, u8>(&f.depth_m),
            "{name}: depth changed"
        );
        assert_eq!(f.colour_rgba8, a.colour_rgba8, "{name}: not repeated");
        let changed = p
            .colour_rgba8
            .iter()
            .zip(&f.colour_rgba8)
            .filter(|(x, y)| x != y)
            .count();
        assert!(
            changed * 2 > p.colour_rgba8.len() * 3 / 4,
            "{name}: only {changed} bytes changed"
        );
    }
    // The next frame draws new noise over the same scene.
    let top = |s: &ViewSet| s.views[0].colour_rgba8.clone();
    assert_ne!(top(&first), top(&next_frame));
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn highlights_brighten_bricks_and_leave_a_matte_scene_as_plain_lambert() {
    let ctx = gpu();
    let snap = settled_snapshot(&paper_config(1, PAPER_SEED).unwrap());
    let plain = render_with(&ctx, &snap, None);
    let with = |specular: f32| {
        let mut a = Appearance::neutral();
        a.brick_materials = vec![Material {
            specular,
            roughness: 0.3,
        }];
        a.robot_material.specular = 0.0;
        render_with(&ctx, &snap, Some(a))
    };
    let (matte, shiny) = (with(0.0), with(0.5));
    // Highlights show where a camera sees the light's reflection: in the top view (light
    // and camera above) and in some of the others.
    let mut totals = (0, 0);
    for ((p, m), s) in plain.views.iter().zip(&matte.views).zip(&shiny.views) {
        let name = &p.camera.name;
        let bricks = |i: usize| p.ids[i] >= ID_FIRST_BRICK && p.ids[i] < 0xFF00;
        let n = (0..p.ids.len()).filter(|&i| bricks(i)).count();
        assert!(n > 50, "{name}: {n} brick pixels");
        // Matte, white lights, no response: the plain image within a level.
        let off = (0..p.colour_rgba8.len())
            .filter(|&b| (p.colour_rgba8[b] as i32 - m.colour_rgba8[b] as i32).abs() > 1)
            .count();
        assert!(
            off * 100 < p.colour_rgba8.len(),
            "{name}: {off} bytes off plain"
        );
        // Shiny: bricks brighter, some by a lot; the table (matte) as it was.
        let brighter = (0..p.ids.len())
            .filter(|&i| bricks(i))
            .filter(|&i| {
                s.colour_rgba8[4 * i..4 * i + 3]
                    .iter()
                    .zip(&m.colour_rgba8[4 * i..4 * i + 3])
                    .any(|(a, b)| *a as i32 > *b as i32 + 20)
            })
            .count();
        totals.0 += brighter;
        totals.1 += n;
        let darker = (0..p.ids.len())
            .filter(|&i| bricks(i))
            .filter(|&i| {
                (0..3).any(|k| {
                    (s.colour_rgba8[4 * i + k] as i32) + 1 < m.colour_rgba8[4 * i + k] as i32
                })
            })
            .count();
        assert_eq!(darker, 0, "{name}: a highlight darkened a brick");
        if name == "top" {
            assert!(
                brighter * 2 > n,
                "top: {brighter} of {n} brick pixels highlighted"
            );
        }
    }
    assert!(
        totals.0 * 5 > totals.1,
        "{totals:?}: highlighted, brick pixels"
    );
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn the_noise_has_the_spread_it_was_drawn_with_and_blur_softens_edges() {
    let ctx = gpu();
    let snap = settled_snapshot(&paper_config(1, PAPER_SEED).unwrap());
    let plain = render_with(&ctx, &snap, None);
    let respond = |c: CameraResponse| {
        let mut a = Appearance::neutral();
        a.cameras = [c; 4];
        render_with(&ctx, &snap, Some(a))
    };
    let (read, shot) = (0.01f32, 0.004f32);
    let noisy = respond(CameraResponse {
        read_noise: read,
        shot_noise: shot,
        noise_seed: 3,
        ..CameraResponse::IDENTITY
    });
    // The table pixels of the plain top view's most common colour: one flat, lit value.
    let p = &plain.views[0];
    let mut counts = std::collections::BTreeMap::new();
    for i in 0..p.ids.len() {
        if p.ids[i] == ID_TABLE {
            *counts.entry(&p.colour_rgba8[4 * i..4 * i + 3]).or_insert(0) += 1;
        }
    }
    let (flat, n) = counts.into_iter().max_by_key(|(_, n)| *n).unwrap();
    assert!(n > 2000, "{n} flat table pixels");
    let keep = |i: usize| p.ids[i] == ID_TABLE && &p.colour_rgba8[4 * i..4 * i + 3] == flat;
    for (k, &level) in flat.iter().enumerate() {
        let (mean, sd) = mean_sd(&linear(&noisy.views[0], k, keep));
        let v = (level as f64 / 255.0).powi(2);
        let want = (read as f64 * read as f64 + shot as f64 * v).sqrt();
        // Quantisation to 8 bits adds a little spread (a level is about 0.006 linear here).
        assert!((mean - v).abs() < 0.01, "channel {k}: mean {mean} for {v}");
        assert!(
            sd > 0.85 * want && sd < 1.25 * want,
            "channel {k}: spread {sd}, drawn {want}"
        );
    }
    // Defocus: the largest step between neighbours shrinks.
    let blurred = respond(CameraResponse {
        defocus_sigma_px: 1.0,
        ..CameraResponse::IDENTITY
    });
    let steepest = |v: &View| {
        let s = v.camera.width_px as usize;
        (0..s * s - 1)
            .filter(|i| (i + 1) % s != 0)
            .map(|i| (v.colour_rgba8[4 * i + 2] as i32 - v.colour_rgba8[4 * i + 6] as i32).abs())
            .max()
            .unwrap()
    };
    for (p, b) in plain.views.iter().zip(&blurred.views) {
        assert!(
            steepest(b) * 10 < steepest(p) * 8,
            "{}: steepest step {} blurred, {} sharp",
            p.camera.name,
            steepest(b),
            steepest(p)
        );
    }
}

#[test]
#[cfg_attr(isolate_skip_gpu, ignore = "needs the GPU")]
fn a_randomised_dataset_records_its_appearance_and_repeats_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let make = |out: &str, appearance: &str| {
        isolate_ok(
            dir.path(),
            &[
                "dataset",
                "--scenes",
                "2",
                "--seed",
                "5",
                "--planner",
                "naive",
                "--states",
                "initial",
                "--appearance",
                appearance,
                "--out",
                out,
            ],
        );
    };
    make("a", "randomised");
    make("b", "randomised");
    make("plain", "plain");
    let read = |p: &str| std::fs::read(dir.path().join(p)).unwrap();
    for file in ["manifest.json", "annotations.json"] {
        assert_eq!(
            read(&format!("a/{file}")),
            read(&format!("b/{file}")),
            "{file}"
        );
    }
    for sample in ["000000", "000001"] {
        let sums = format!("samples/{sample}/files.sha256");
        assert_eq!(read(&format!("a/{sums}")), read(&format!("b/{sums}")));
        // The same scene and cameras: IDs and depth as the plain dataset's; colour not.
        for cam in ["top", "eval-1", "eval-2", "eval-3"] {
            let f = |kind: &str| format!("samples/{sample}/initial-{cam}{kind}.png");
            assert_eq!(
                read(&format!("a/{}", f("-ids"))),
                read(&format!("plain/{}", f("-ids")))
            );
            assert_eq!(
                read(&format!("a/{}", f("-depth"))),
                read(&format!("plain/{}", f("-depth")))
            );
            assert_ne!(
                read(&format!("a/{}", f(""))),
                read(&format!("plain/{}", f("")))
            );
        }
        let episode: serde_json::Value =
            serde_json::from_slice(&read(&format!("a/samples/{sample}/episode.json"))).unwrap();
        let a = &episode["drawn"]["appearance"];
        let key = a["key_temperature_k"].as_f64().unwrap();
        assert!((3500.0..7500.0).contains(&key), "{a}");
        assert_eq!(a["cameras"].as_array().unwrap().len(), 4);
        assert!(a["brick_materials"].as_array().unwrap().len() >= 2);
        let plain: serde_json::Value =
            serde_json::from_slice(&read(&format!("plain/samples/{sample}/episode.json"))).unwrap();
        assert!(plain["drawn"].get("appearance").is_none());
    }
    let args = |d: &str| String::from_utf8(read(&format!("{d}/arguments.json"))).unwrap();
    assert!(
        args("a").contains("\"appearance\": \"randomised\""),
        "{}",
        args("a")
    );
    assert!(!args("plain").contains("appearance"), "{}", args("plain"));
}
