//! The commands that run scenes, render, perceive, describe the robot and make datasets.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context};

use super::{check_size, paper_01, DatasetCommand, DatasetSub, PerceiveArgs, PlannerChoice};
use super::{RenderArgs, RobotArgs, RunArgs};
use crate::episode::{run_episode, EpisodeConfig, EpisodeResult};
use crate::gpu::{AdapterChoice, GpuContext};
use crate::physics::{PhysicsConfig, World};
use crate::planner::PlannerKind;
use crate::render::{self, Lighting, Renderer};
use crate::scene::generate::{self, Pattern};
use crate::scene::{Role, Scene, SceneError};
use crate::vision::{Perceiver, Thresholds};

/// Scenes named on the command line: files, and the `.json` files of folders (sorted).
/// A bad scene is reported and skipped; it does not stop the others.
pub(super) fn load_scenes(paths: &[PathBuf]) -> anyhow::Result<(Vec<Scene>, usize)> {
    if paths.is_empty() {
        let mut scenes = Vec::new();
        for (name, scene) in crate::paper_scenes() {
            scenes.push(scene.with_context(|| format!("embedded scene {name}"))?);
        }
        return Ok((scenes, 0));
    }
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut in_dir: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading folder {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|e| e == "json"))
                .collect();
            in_dir.sort();
            if in_dir.is_empty() {
                bail!("{}: folder holds no .json scene files", p.display());
            }
            files.extend(in_dir);
        } else {
            files.push(p.clone());
        }
    }
    let mut scenes = Vec::new();
    let mut bad = 0;
    for f in &files {
        match Scene::load(f) {
            Ok(s) => scenes.push(s),
            Err(e) => {
                eprintln!("skipped: {e}");
                bad += 1;
            }
        }
    }
    Ok((scenes, bad))
}

pub(super) fn cmd_run(args: &RunArgs) -> anyhow::Result<ExitCode> {
    use rayon::prelude::*;
    let (scenes, bad) = load_scenes(&args.scenes)?;
    if scenes.is_empty() {
        bail!("no valid scene to run ({bad} skipped)");
    }
    if let Some(out) = &args.out {
        let occupied = out.is_dir()
            && std::fs::read_dir(out)
                .map(|mut d| d.next().is_some())
                .unwrap_or(false);
        if occupied && !args.force {
            bail!(
                "{} is not empty; pass --force to write into it (nothing was written)",
                out.display()
            );
        }
    }
    let planners: Vec<PlannerKind> = match args.planner {
        PlannerChoice::All => PlannerKind::ALL.to_vec(),
        PlannerChoice::Paper => vec![PlannerKind::Paper],
        PlannerChoice::Naive => vec![PlannerKind::Naive],
        PlannerChoice::Lookahead => vec![PlannerKind::Lookahead],
    };
    let ctx = GpuContext::new(args.adapter.adapter)?;
    let jobs: Vec<(&Scene, PlannerKind)> = scenes
        .iter()
        .flat_map(|s| planners.iter().map(move |p| (s, *p)))
        .collect();
    let t0 = Instant::now();
    let progress = crate::report::progress_bar(jobs.len() as u64, "episodes");
    let record = args.out.is_some();
    let lost_policy = args.lost_policy;
    let results: Vec<Result<EpisodeResult, String>> = jobs
        .par_iter()
        .map_init(
            || {
                Perceiver::new(
                    &ctx,
                    render::DEFAULT_SIZE_PX,
                    Lighting::default(),
                    Thresholds::default(),
                )
            },
            |perceiver, (scene, planner)| {
                let perceiver = perceiver.as_mut().map_err(|e| e.to_string())?;
                let mut config = EpisodeConfig::new(*planner);
                config.record_frames = record;
                config.lost_policy = lost_policy;
                let r = run_episode(&ctx, perceiver, scene, &config)
                    .map_err(|e| format!("{} with {planner}: {e}", scene.name));
                progress.inc(1);
                r
            },
        )
        .collect();
    progress.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    let mut episodes = Vec::new();
    let mut failed = 0;
    for r in results {
        match r {
            Ok(e) => episodes.push(e),
            Err(e) => {
                eprintln!("episode failed: {e}");
                failed += 1;
            }
        }
    }
    let run = crate::report::RunReport::new(&episodes, &planners, wall_s, ctx.summary().name);
    if let Some(out) = &args.out {
        crate::report::write_all(out, &run, &episodes)?;
    }
    let mut stdout = std::io::stdout().lock();
    if args.json {
        writeln!(stdout, "{}", serde_json::to_string_pretty(&run.json())?)?;
    } else {
        write!(stdout, "{}", run.table())?;
        if let Some(out) = &args.out {
            writeln!(
                stdout,
                "report written to {}",
                out.join("report.md").display()
            )?;
        }
    }
    Ok(if bad > 0 || failed > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

pub(super) fn cmd_scenes_write(dir: &Path, seed: u64, force: bool) -> anyhow::Result<ExitCode> {
    let mut scenes = Vec::new();
    for kind in 1..=10 {
        let scene = generate::paper_config(kind, seed)
            .with_context(|| format!("generating paper configuration {kind}"))?;
        let path = dir.join(generate::paper_file_name(kind));
        if path.exists() && !force {
            bail!(
                "{} exists; pass --force to overwrite it (nothing was written)",
                path.display()
            );
        }
        scenes.push((path, scene));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for (path, scene) in &scenes {
        scene.save(path)?;
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_scenes_validate(files: &[PathBuf]) -> anyhow::Result<ExitCode> {
    let mut bad = 0;
    for f in files {
        match Scene::load(f) {
            Ok(s) => {
                let outside = s.outside_workspace();
                let note = match (outside.is_empty(), s.effective_workspace()) {
                    (false, Some(ws)) => format!(
                        "; {} of them outside the effective workspace x [{:.3}, {:.3}], y [{:.3}, {:.3}], out of the scene from the start",
                        outside.len(),
                        ws.x_m[0],
                        ws.x_m[1],
                        ws.y_m[0],
                        ws.y_m[1]
                    ),
                    _ => String::new(),
                };
                println!(
                    "{}: ok ({} bricks, {} noise){note}",
                    f.display(),
                    s.bricks.len(),
                    s.noise_count()
                )
            }
            Err(e @ (SceneError::Invalid { .. } | SceneError::Io { .. })) => {
                bad += 1;
                eprintln!("{e}");
            }
            Err(e) => return Err(e.into()),
        }
    }
    if bad > 0 {
        eprintln!("{bad} of {} scene files are invalid", files.len());
        Ok(ExitCode::from(1))
    } else {
        Ok(ExitCode::SUCCESS)
    }
}

pub(super) fn cmd_scenes_random(
    seed: u64,
    bricks: usize,
    pattern: Pattern,
    out: Option<&Path>,
    force: bool,
) -> anyhow::Result<ExitCode> {
    let scene = generate::random_scene(seed, bricks, pattern)?;
    match out {
        None => print!("{}", scene.to_json_string()),
        Some(path) => {
            if path.exists() && !force {
                bail!("{} exists; pass --force to overwrite it", path.display());
            }
            scene.save(path)?;
            let interest = scene.interest_index().map(|i| &scene.bricks[i]);
            eprintln!(
                "wrote {} ({} bricks, interest at {:?})",
                path.display(),
                scene.bricks.len(),
                interest.map(|b| (b.x_m, b.y_m))
            );
        }
    }
    debug_assert!(
        scene
            .bricks
            .iter()
            .filter(|b| b.role == Role::Interest)
            .count()
            == 1
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_render(args: &RenderArgs) -> anyhow::Result<ExitCode> {
    check_size(args.size)?;
    let scene = Scene::load(&args.scene)?;
    let names = render::files::file_names(&render::CAMERA_NAMES);
    if !args.force {
        let existing: Vec<String> = names
            .iter()
            .filter(|n| args.out.join(n).exists())
            .cloned()
            .collect();
        if !existing.is_empty() {
            bail!(
                "{} already holds {}; pass --force to overwrite (nothing was written)",
                args.out.display(),
                existing.join(", ")
            );
        }
    }
    let ctx = GpuContext::new(args.adapter.adapter)?;
    let mut renderer = Renderer::new(&ctx, args.size, Lighting::default())?;
    let (world, _) = World::settled(&scene, PhysicsConfig::default());
    let views = renderer.render(&ctx, &world.snapshot())?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let written = render::files::write_view_set(&args.out, &views)?;
    println!(
        "rendered {} on {}: {} files in {}",
        scene.name,
        ctx.summary().name,
        written.len(),
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_doctor(choice: AdapterChoice) -> anyhow::Result<ExitCode> {
    let backends = crate::gpu::backends_from_env();
    println!("isolate {} doctor", env!("CARGO_PKG_VERSION"));
    println!("backends searched: {backends:?} (WGPU_BACKEND to change)");
    for var in [
        "WGPU_BACKEND",
        "WGPU_ADAPTER_NAME",
        "WGPU_POWER_PREF",
        "VK_ICD_FILENAMES",
        "VK_DRIVER_FILES",
        "LP_NUM_THREADS",
    ] {
        if let Ok(v) = std::env::var(var) {
            println!("  {var}={v}");
        }
    }
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
    desc.backends = backends;
    let instance = wgpu::Instance::new(desc);
    let adapters = pollster::block_on(instance.enumerate_adapters(backends));
    println!("adapters found: {}", adapters.len());
    for a in &adapters {
        let i = a.get_info();
        println!(
            "  - {} ({:?}, {:?}, driver {} {})",
            i.name, i.device_type, i.backend, i.driver, i.driver_info
        );
    }
    let ctx = match GpuContext::new(choice) {
        Ok(ctx) => ctx,
        Err(e) => {
            println!("verdict: FAIL, no usable adapter for --adapter {choice:?}");
            return Err(e.into());
        }
    };
    let s = ctx.summary();
    println!("chosen adapter ({choice:?}): {}", s.name);
    println!("  driver: {} {}", s.driver, s.driver_info);
    println!(
        "  backend: {}, device type: {}, vendor 0x{:04x}, device 0x{:04x}",
        s.backend, s.device_type, s.vendor, s.device
    );
    let l = ctx.device.limits();
    println!("  limits: max_texture_dimension_2d {}, max_texture_array_layers {}, max_bind_groups {}, max_storage_buffer_binding_size {}, max_compute_workgroup_size {}x{}x{}, max_compute_invocations_per_workgroup {}",
        l.max_texture_dimension_2d, l.max_texture_array_layers, l.max_bind_groups, l.max_storage_buffer_binding_size,
        l.max_compute_workgroup_size_x, l.max_compute_workgroup_size_y, l.max_compute_workgroup_size_z, l.max_compute_invocations_per_workgroup);
    let scene = paper_01()?;
    let (world, _) = World::settled(&scene, PhysicsConfig::default());
    let snap = world.snapshot();
    let t0 = Instant::now();
    let mut renderer = Renderer::new(&ctx, render::DEFAULT_SIZE_PX, Lighting::default())?;
    let setup_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut times = Vec::new();
    let mut views = None;
    for _ in 0..20 {
        let t = Instant::now();
        views = Some(renderer.render(&ctx, &snap)?);
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    let views = views.context("no frame rendered")?;
    let interest_px = views
        .views
        .iter()
        .map(|v| v.brick_pixels(0))
        .collect::<Vec<_>>();
    println!(
        "smoke render: paper-01, four 128x128 views: setup {:.1} ms, first frame {:.2} ms, median of 20 {:.2} ms; object of interest pixels per camera {:?}",
        setup_ms, times[0], crate::bench::median(&times), interest_px
    );
    let errors = ctx.take_uncaptured_errors();
    let ok = interest_px.iter().all(|&n| n > 0) && errors.is_empty();
    if ok {
        println!("verdict: OK");
        Ok(ExitCode::SUCCESS)
    } else {
        println!(
            "verdict: FAIL ({} uncaptured GPU errors{})",
            errors.len(),
            if interest_px.contains(&0) {
                ", the object of interest is missing from a view"
            } else {
                ""
            }
        );
        for e in errors {
            println!("  {e}");
        }
        Ok(ExitCode::from(1))
    }
}

/// Stops, before any work, when `out` already holds one of `names` and `force` is not given.
fn refuse_to_overwrite(out: &Path, names: &[&str], force: bool) -> anyhow::Result<()> {
    let existing: Vec<&str> = names
        .iter()
        .copied()
        .filter(|n| out.join(n).exists())
        .collect();
    if !existing.is_empty() && !force {
        bail!(
            "{} already holds {}; pass --force to overwrite (nothing was written)",
            out.display(),
            existing.join(", ")
        );
    }
    Ok(())
}

pub(super) fn cmd_perceive(args: &PerceiveArgs) -> anyhow::Result<ExitCode> {
    use crate::vision::draw;
    check_size(args.size)?;
    let scene = Scene::load(&args.scene)?;
    let names = ["labels.png", "overlay.png", "perception.json"];
    if let Some(out) = &args.out {
        refuse_to_overwrite(out, &names, args.force)?;
    }
    let ctx = GpuContext::new(args.adapter.adapter)?;
    let mut perceiver =
        Perceiver::new(&ctx, args.size, Lighting::default(), Thresholds::default())?;
    let (world, _) = World::settled(&scene, PhysicsConfig::default());
    let snap = world.snapshot();
    let (perception, labels) = perceiver.perceive(&ctx, &snap)?;
    let json = serde_json::json!({
        "scene": scene.name,
        "interest": perception.interest,
        "noise": perception.noise,
        "brick_area_px": perception.brick_area_px,
        "legend": {"background": draw::legend(crate::vision::Label::Background), "interest": draw::legend(crate::vision::Label::Interest), "noise": draw::legend(crate::vision::Label::Noise)},
    });
    if let Some(out) = &args.out {
        let views = perceiver.renderer_mut().render(&ctx, &snap)?;
        let top = views.get(render::camera::TOP).context("no top view")?;
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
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
            let path = out.join(name);
            crate::fsutil::write_atomic(&path, &bytes)
                .with_context(|| format!("writing {}", path.display()))?;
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

pub(super) fn cmd_dataset(cmd: DatasetCommand) -> anyhow::Result<ExitCode> {
    use crate::dataset::{generate, merge, DatasetArgs};
    if let Some(DatasetSub::Merge { dirs, out, force }) = cmd.sub {
        let n = merge(&dirs, &out, force)?;
        println!(
            "merged {} shards: {n} samples in {}",
            dirs.len(),
            out.display()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let g = cmd.generate;
    let scenes = g
        .scenes
        .context("--scenes N is required (or use `isolate dataset merge`)")?;
    let out = g.out.context("--out DIR is required")?;
    let args = DatasetArgs {
        scenes,
        seed: g.seed,
        planner: g.planner,
        every_step: g.every_step,
        size_px: g.size,
    };
    let ctx = GpuContext::new(g.adapter.adapter)?;
    let progress = crate::report::progress_bar(scenes as u64, "samples");
    let summary = generate(&ctx, &args, g.shard, &out, g.force, &progress, &|_| {})?;
    progress.finish_and_clear();
    let made = summary.samples - summary.resumed;
    println!(
        "{} samples ({} resumed), {} images, {:.1} s, {:.2} samples/s -> {}",
        summary.samples,
        summary.resumed,
        summary.images,
        summary.seconds,
        made as f64 / summary.seconds.max(1e-9),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_robot(args: &RobotArgs) -> anyhow::Result<ExitCode> {
    use crate::robot::{motion::MotionLimits, Part, Shape, JOINTS, PARTS};
    use crate::scene::PUSH_HEIGHT_M;
    let scene = match &args.scene {
        Some(path) => Scene::load(path)?,
        None => Scene::new("paper", Vec::new()),
    };
    let names = ["reach.png", "robot.json"];
    if let Some(out) = &args.out {
        refuse_to_overwrite(out, &names, args.force)?;
    }
    let robot = scene.youbot();
    let ws = scene
        .effective_workspace()
        .context("the arm reaches no part of the table")?;
    let placement = robot.placement();
    let [jx, jy] = robot.joint1_axis_in_world();
    let (_, reach_y) = robot.effective_workspace(PUSH_HEIGHT_M);
    let reach_m = [reach_y[0] - jy, reach_y[1] - jy];
    let corners = [
        ("near left", ws.x_m[0], ws.y_m[0]),
        ("near right", ws.x_m[1], ws.y_m[0]),
        ("far left", ws.x_m[0], ws.y_m[1]),
        ("far right", ws.x_m[1], ws.y_m[1]),
    ];
    let inset = 0.001;
    let out_of_reach: Vec<&str> = corners
        .iter()
        .filter(|(_, x, y)| {
            let px = x + inset * (-x).signum();
            let py = y + inset * (-y).signum();
            !robot.reachable([px, py], PUSH_HEIGHT_M)
        })
        .map(|(name, _, _)| *name)
        .collect();
    let home = robot.home_pose();
    let limits = MotionLimits::default();
    let shape = |p: Part| match p.shape().0 {
        Shape::Box { half_m } => serde_json::json!({"box_m": half_m.map(|h| 2.0 * h)}),
        Shape::Cylinder {
            radius_m,
            half_length_m,
        } => {
            serde_json::json!({"cylinder_radius_m": radius_m, "cylinder_length_m": 2.0 * half_length_m})
        }
    };
    let json = serde_json::json!({
        "scene": scene.name,
        "placement": {
            "base_m": placement.base_in_world_m,
            "facing": "+y",
            "mount_height_m": placement.mount_height_m,
        },
        "joint_1_axis_m": [jx, jy],
        "joints": JOINTS.iter().map(|j| serde_json::json!({
            "name": j.name,
            "range_deg": j.limits_rad.map(f64::to_degrees),
            "max_speed_rad_per_s": j.max_speed_rad_per_s,
        })).collect::<Vec<_>>(),
        "parts": PARTS.iter().map(|p| serde_json::json!({"name": p.name(), "shape": shape(*p)})).collect::<Vec<_>>(),
        "push_height_m": PUSH_HEIGHT_M,
        "reach_from_joint_1_m": reach_m,
        "table": {"x": scene.table.x_m, "y": scene.table.y_m},
        "effective_workspace": {
            "x_border_min": ws.x_m[0],
            "x_border_max": ws.x_m[1],
            "y_border_min": ws.y_m[0],
            "y_border_max": ws.y_m[1],
        },
        "corners_out_of_reach": out_of_reach,
        "home_deg": home.degrees(),
        "motion_limits": {
            "joint_speed_rad_per_s": JOINTS[0].max_speed_rad_per_s,
            "joint_accel_rad_per_s2": limits.joint_accel_rad_per_s2,
            "tcp_accel_m_per_s2": limits.tcp_accel_m_per_s2,
        },
    });
    if let Some(out) = &args.out {
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        crate::report::register_font();
        let picture = crate::report::reach::reach_picture(&robot, &scene.table, &ws)
            .map_err(|e| anyhow::anyhow!("drawing the reach: {e}"))?;
        let files = [
            (names[0], render::files::encode(picture)?),
            (
                names[1],
                (serde_json::to_string_pretty(&json)? + "\n").into_bytes(),
            ),
        ];
        for (name, bytes) in files {
            let path = out.join(name);
            crate::fsutil::write_atomic(&path, &bytes)
                .with_context(|| format!("writing {}", path.display()))?;
        }
    }
    let mut stdout = std::io::stdout().lock();
    if args.json {
        writeln!(stdout, "{}", serde_json::to_string_pretty(&json)?)?;
        return Ok(ExitCode::SUCCESS);
    }
    let [bx, by] = placement.base_in_world_m;
    writeln!(
        stdout,
        "KUKA youBot ({}): base at ({bx:.4}, {by:.4}) m facing +y, arm mount {:.3} m above the table; joint 1's axis at ({jx:.4}, {jy:.4}) m",
        scene.name, placement.mount_height_m
    )?;
    writeln!(
        stdout,
        "{:<12} {:>22} {:>14}",
        "joint", "range (deg, its own q)", "speed rad/s"
    )?;
    for j in &JOINTS {
        let [lo, hi] = j.limits_rad.map(f64::to_degrees);
        writeln!(
            stdout,
            "{:<12} {:>22} {:>14.3}",
            j.name,
            format!("{lo:.1} .. {hi:.1}"),
            j.max_speed_rad_per_s
        )?;
    }
    writeln!(
        stdout,
        "reach at push height ({:.0} mm), gripper pointing down: {:.3} to {:.3} m straight ahead of joint 1",
        PUSH_HEIGHT_M * 1e3,
        reach_m[0],
        reach_m[1]
    )?;
    writeln!(
        stdout,
        "table: x [{:.3}, {:.3}], y [{:.3}, {:.3}] m",
        scene.table.x_m[0], scene.table.x_m[1], scene.table.y_m[0], scene.table.y_m[1]
    )?;
    let [w, d] = ws.size_m();
    writeln!(
        stdout,
        "effective workspace: x_border_min {:.4}, x_border_max {:.4}, y_border_min {:.4}, y_border_max {:.4} m ({w:.3} x {d:.3} m)",
        ws.x_m[0], ws.x_m[1], ws.y_m[0], ws.y_m[1]
    )?;
    writeln!(
        stdout,
        "corners out of the gripper's reach: {}",
        if out_of_reach.is_empty() {
            "none".to_string()
        } else {
            out_of_reach.join(", ")
        }
    )?;
    let h = home.degrees();
    writeln!(
        stdout,
        "home pose (out of the top camera's view): q = [{:.1}, {:.1}, {:.1}, {:.1}, {:.1}] deg",
        h[0], h[1], h[2], h[3], h[4]
    )?;
    writeln!(
        stdout,
        "motion: joint speed {:.3} rad/s (figures), joint acceleration {} rad/s^2 and gripper acceleration {} m/s^2 (ours)",
        JOINTS[0].max_speed_rad_per_s, limits.joint_accel_rad_per_s2, limits.tcp_accel_m_per_s2
    )?;
    if let Some(out) = &args.out {
        writeln!(
            stdout,
            "wrote {} and {}",
            out.join(names[0]).display(),
            out.join(names[1]).display()
        )?;
    }
    Ok(ExitCode::SUCCESS)
}
