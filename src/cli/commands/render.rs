//! `isolate render`: the four views of a scene as PNGs.

use std::process::ExitCode;

use crate::cli::check_size;
use crate::cli::RenderArgs;
use isolate::gpu::GpuContext;
use isolate::physics::{PhysicsConfig, World};
use isolate::render::{self, Lighting, Renderer};
use isolate::scene::Scene;

use super::open_out;

pub(in crate::cli) fn cmd_render(args: &RenderArgs) -> anyhow::Result<ExitCode> {
    check_size(args.size)?;
    let scene = Scene::load(&args.scene)?;
    let names = render::files::file_names(&isolate::scene::camera::CAMERA_NAMES);
    let out = open_out(&args.out, "render", args.force, &names)?;
    let ctx = GpuContext::new(args.adapter.adapter.into())?;
    let mut renderer = Renderer::new(&ctx, args.size, Lighting::default())?;
    let (world, _) = World::settled(&scene, PhysicsConfig::default());
    let views = renderer.render(&ctx, &world.snapshot())?;
    let written = render::files::write_view_set(&out, &views)?;
    println!(
        "rendered {} on {}: {} files in {}",
        scene.name,
        ctx.summary().name,
        written.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
