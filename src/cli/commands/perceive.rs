//! `isolate perceive`: the top view segmented, its regions.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;

use crate::cli::{check_size, PerceiveArgs};
use isolate::gpu::GpuContext;
use isolate::physics::{PhysicsConfig, World};
use isolate::render::{self, Lighting};
use isolate::scene::Scene;
use isolate::vision::{Perceiver, Thresholds};

use super::open_out;

pub(in crate::cli) fn cmd_perceive(args: &PerceiveArgs) -> anyhow::Result<ExitCode> {
    use isolate::vision::draw;
    check_size(args.size)?;
    let scene = Scene::load(&args.scene)?;
    let names = ["labels.png", "overlay.png", "perception.json"];
    let out = match &args.out {
        Some(out) => Some(open_out(out, "perceive", args.force, &names)?),
        None => None,
    };
    let ctx = GpuContext::new(args.adapter.adapter.into())?;
    let mut perceiver =
        Perceiver::new(&ctx, args.size, Lighting::default(), Thresholds::default())?;
    let (world, _) = World::settled(&scene, PhysicsConfig::default());
    let snap = world.snapshot();
    let (perception, labels) = perceiver.perceive(&ctx, &snap)?;
    let json = serde_json::json!({
        "format": "isolate-perception/1",
        "scene": scene.name,
        "interest": perception.interest,
        "noise": perception.noise,
        "brick_area_px": perception.brick_area_px,
        "legend": {"background": draw::legend(isolate::vision::Label::Background), "interest": draw::legend(isolate::vision::Label::Interest), "noise": draw::legend(isolate::vision::Label::Noise)},
    });
    if let Some(out) = &out {
        let views = perceiver.renderer_mut().render(&ctx, &snap)?;
        let top = views
            .get(isolate::scene::camera::TOP)
            .context("no top view")?;
        let png = |img: image::RgbImage| render::files::encode(img);
        let files = [
            (names[0], png(draw::labels_image(&labels))?),
            (
                names[1],
                png(draw::overlay(&top.colour_rgba8, args.size, &perception, 4))?,
            ),
            (
                names[2],
                (serde_json::to_string_pretty(&json)? + "\n").into_bytes(),
            ),
        ];
        for (name, bytes) in files {
            out.write(Path::new(name), &bytes)?;
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&json)?);
    } else {
        println!(
            "{}: top view {}x{} on {}; one brick top is {:.0} px",
            scene.name,
            args.size,
            args.size,
            ctx.summary().name,
            perception.brick_area_px
        );
        println!(
            "{:<9} {:>7} {:>16} {:>18} {:>7} {:>8}",
            "region", "area px", "centroid px", "centroid m", "bricks", "touches"
        );
        let rows = perception
            .interest
            .iter()
            .map(|r| ("interest", r))
            .chain(perception.noise.iter().map(|r| ("noise", r)));
        for (kind, r) in rows {
            println!(
                "{:<9} {:>7} {:>16} {:>18} {:>7} {:>8}",
                kind,
                r.area_px,
                format!("({:.1}, {:.1})", r.centroid_px[0], r.centroid_px[1]),
                format!("({:+.4}, {:+.4})", r.centroid_m[0], r.centroid_m[1]),
                r.bricks_estimate,
                if r.touches_interest { "yes" } else { "" }
            );
        }
        if perception.interest.is_none() {
            println!("the object of interest is not visible from the top");
        }
        println!(
            "{} noise regions, about {} noise bricks",
            perception.noise.len(),
            perception.noise_bricks_estimate()
        );
    }
    Ok(ExitCode::SUCCESS)
}
