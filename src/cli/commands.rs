//! The commands that run scenes, render, perceive, describe the robot and make datasets.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context};

use super::{check_size, paper_01, DatasetCommand, DatasetSub, PerceiveArgs, PlannerChoice};
use super::{RenderArgs, RobotArgs, RunArgs};
use crate::episode::{run_jobs, EpisodeConfig};
use crate::fsutil::{OutputDir, Policy};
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
                // Hidden files are not scenes: `.isolate-output.json` is the manifest of a
                // folder this program wrote (`scenes write`, `scenes suite`).
                .filter(|f| {
                    f.file_name()
                        .is_some_and(|n| !n.to_string_lossy().starts_with('.'))
                })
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
    use crate::report::{RunReport, RunWriter, RUN_FILES};
    let (scenes, bad) = load_scenes(&args.scenes)?;
    if scenes.is_empty() {
        bail!("no valid scene to run ({bad} skipped)");
    }
    refuse_duplicate_names(&scenes)?;
    let planners: Vec<PlannerKind> = match args.planner {
        PlannerChoice::All => PlannerKind::ALL.to_vec(),
        PlannerChoice::Paper => vec![PlannerKind::Paper],
        PlannerChoice::Naive => vec![PlannerKind::Naive],
        PlannerChoice::Lookahead => vec![PlannerKind::Lookahead],
    };
    let out = match &args.out {
        Some(path) => Some(open_out(path, "run", args.force, &RUN_FILES)?),
        None => None,
    };
    let ctx = GpuContext::new(args.adapter.adapter)?;
    let specs: Vec<crate::planner::PlannerSpec> = planners.iter().map(|&p| p.into()).collect();
    let jobs = crate::episode::jobs(&scenes, &specs, |config| {
        config.record_frames = args.out.is_some();
        config.lost_policy = args.lost_policy;
    });
    let writer = out
        .as_ref()
        .map(|o| RunWriter::start(o, &jobs))
        .transpose()?;
    let t0 = Instant::now();
    let progress = crate::report::progress_bar(jobs.len() as u64, "episodes");
    let (results, mut write_error) =
        run_and_record(&ctx, &jobs, writer.as_ref(), &progress, &|_| {});
    progress.finish_and_clear();
    let wall_s = t0.elapsed().as_secs_f64();
    let mut rows = Vec::new();
    let mut failed = 0;
    for r in results {
        match r {
            Ok(row) => rows.push(row),
            Err(e) => {
                eprintln!("episode failed: {e}");
                failed += 1;
            }
        }
    }
    let run = RunReport::new(rows, &planners, wall_s, ctx.summary().name);
    for (scene, warning) in &run.warnings {
        eprintln!("warning: {scene}: {warning}");
    }
    if let (Some(w), None) = (writer, &write_error) {
        if let Err(e) = w.finish(&run) {
            write_error = Some(e);
        }
    }
    let mut stdout = std::io::stdout().lock();
    if args.json {
        let mut w = std::io::BufWriter::new(&mut stdout);
        serde_json::to_writer_pretty(&mut w, &run.json())?;
        writeln!(w)?;
        w.flush()?;
    } else {
        write!(stdout, "{}", run.table())?;
        if let (Some(out), None) = (&out, &write_error) {
            writeln!(
                stdout,
                "report written to {}",
                out.path().join("report.md").display()
            )?;
        }
    }
    if let (Some(e), Some(out)) = (write_error, &out) {
        return Err(anyhow::Error::new(e).context(format!(
            "writing the run's files in {} (the results are on standard output above; {} holds every episode finished before the failure)",
            out.path().display(),
            out.path().join("results.jsonl").display()
        )));
    }
    Ok(if bad > 0 || failed > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

/// Runs `jobs` and reduces each episode to its row as it finishes, its files written first
/// when there is a `writer`; `on_done` gets the count of finished episodes. Returns the rows
/// (or why each failed) in job order and the first error writing the files, after which
/// the episodes still run and their rows are still kept.
pub(super) fn run_and_record(
    ctx: &GpuContext,
    jobs: &[(&Scene, EpisodeConfig)],
    writer: Option<&crate::report::RunWriter<'_>>,
    progress: &indicatif::ProgressBar,
    on_done: &(dyn Fn(usize) + Sync),
) -> (
    Vec<Result<crate::report::EpisodeRow, String>>,
    Option<crate::report::ReportError>,
) {
    use crate::report::{EpisodeRow, ReportError};
    let write_error: std::sync::Mutex<Option<ReportError>> = std::sync::Mutex::new(None);
    let keep_error = |e: ReportError| {
        let mut first = write_error
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        first.get_or_insert(e);
    };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = run_jobs(ctx, jobs, |scene, config, result| {
        let planner = config.planner.name();
        let row = match result {
            Ok(e) => {
                let row = EpisodeRow::from_episode(&e);
                if let Some(w) = writer {
                    w.episode(&e, &row).unwrap_or_else(keep_error);
                }
                Ok(row)
            }
            Err(e) => {
                if let Some(w) = writer {
                    w.failed(&scene.name, planner, &e)
                        .unwrap_or_else(keep_error);
                }
                Err(format!("{} with {planner}: {e}", scene.name))
            }
        };
        progress.inc(1);
        on_done(done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1);
        row
    });
    let write_error = write_error
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    (results, write_error)
}

/// Refuses scenes that share a name: their files and rows could not be told apart.
pub(super) fn refuse_duplicate_names(scenes: &[Scene]) -> anyhow::Result<()> {
    let mut seen = std::collections::BTreeSet::new();
    let dups: std::collections::BTreeSet<&str> = scenes
        .iter()
        .map(|s| s.name.as_str())
        .filter(|n| !seen.insert(*n))
        .collect();
    if !dups.is_empty() {
        let names: Vec<&str> = dups.into_iter().collect();
        bail!(
            "more than one scene is named {}: their results and animations would overwrite each other; give each scene file its own `name` (nothing was run)",
            names.join(", ")
        );
    }
    Ok(())
}

pub(super) fn cmd_scenes_write(dir: &Path, seed: u64, force: bool) -> anyhow::Result<ExitCode> {
    let mut scenes = Vec::new();
    for kind in 1..=10 {
        let scene = generate::paper_config(kind, seed)
            .with_context(|| format!("generating paper configuration {kind}"))?;
        scenes.push((generate::paper_file_name(kind), scene));
    }
    let names: Vec<&String> = scenes.iter().map(|(name, _)| name).collect();
    let out = open_out(dir, "scenes write", force, &names)?;
    for (name, scene) in &scenes {
        let path = out.write(Path::new(name), scene.to_json_string().as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_scenes_suite(
    dir: &Path,
    tier: crate::scene::suite::Tier,
    seed: u64,
    count: usize,
    force: bool,
) -> anyhow::Result<ExitCode> {
    let scenes = crate::scene::suite::suite(tier, seed, count)
        .with_context(|| format!("drawing the {} suite from seed {seed}", tier.as_str()))?;
    let names: Vec<String> = scenes.iter().map(|s| format!("{}.json", s.name)).collect();
    let out = open_out(dir, "scenes suite", force, &names)?;
    for (name, scene) in names.iter().zip(&scenes) {
        out.write(Path::new(name), scene.to_json_string().as_bytes())?;
    }
    println!(
        "wrote {} {} scenes (seeds {}..={}) to {}",
        scenes.len(),
        tier.as_str(),
        seed,
        seed + count as u64 - 1,
        dir.display()
    );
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
            Err(e @ (SceneError::Invalid { .. } | SceneError::Io { .. } | SceneError::Read(_))) => {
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
            let interest = match scene.interest_index().map(|i| &scene.bricks[i]) {
                Some(b) => format!("the object of interest at ({:.4}, {:.4}) m", b.x_m, b.y_m),
                None => "no object of interest".into(),
            };
            eprintln!(
                "wrote {} ({} bricks, {interest})",
                path.display(),
                scene.bricks.len(),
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
    let out = open_out(&args.out, "render", args.force, &names)?;
    let ctx = GpuContext::new(args.adapter.adapter)?;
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

/// The `format` of `isolate doctor --json`.
pub const DOCTOR_FORMAT: &str = "isolate-doctor/1";

pub(super) fn cmd_doctor(json: bool, choice: AdapterChoice) -> anyhow::Result<ExitCode> {
    let mut report = serde_json::Map::new();
    report.insert("format".into(), DOCTOR_FORMAT.into());
    report.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    let mut env = serde_json::Map::new();
    for var in [
        "WGPU_BACKEND",
        "WGPU_ADAPTER_NAME",
        "WGPU_POWER_PREF",
        "VK_ICD_FILENAMES",
        "VK_DRIVER_FILES",
        "LP_NUM_THREADS",
    ] {
        if let Ok(v) = std::env::var(var) {
            env.insert(var.into(), v.into());
        }
    }
    report.insert("environment".into(), env.into());
    let result = doctor_checks(choice, &mut report);
    let problem = result.as_ref().err().map(super::error_text);
    let verdict_ok = matches!(result, Ok(true));
    report.insert(
        "verdict".into(),
        if verdict_ok { "ok" } else { "fail" }.into(),
    );
    report.insert("problem".into(), problem.clone().into());
    let mut stdout = std::io::stdout().lock();
    if json {
        serde_json::to_writer_pretty(&mut stdout, &report)?;
        writeln!(stdout)?;
    } else {
        write!(stdout, "{}", doctor_text(&report))?;
    }
    match result {
        Err(e) => Err(e),
        Ok(true) => Ok(ExitCode::SUCCESS),
        Ok(false) => Ok(ExitCode::from(1)),
    }
}

/// Fills `report` with the backends, adapters, the chosen one's limits and a timed smoke
/// render; `Ok(false)` when the render shows a problem, `Err` when there is no usable
/// adapter (what was found is in `report` either way).
fn doctor_checks(
    choice: AdapterChoice,
    report: &mut serde_json::Map<String, serde_json::Value>,
) -> anyhow::Result<bool> {
    let backends = crate::gpu::backends_from_env()?;
    report.insert("backends".into(), format!("{backends:?}").into());
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle().with_env();
    desc.backends = backends;
    let instance = wgpu::Instance::new(desc);
    let adapters = pollster::block_on(instance.enumerate_adapters(backends));
    let listed: Vec<serde_json::Value> = adapters
        .iter()
        .map(|a| {
            let i = a.get_info();
            serde_json::json!({
                "name": i.name,
                "device_type": format!("{:?}", i.device_type),
                "backend": format!("{:?}", i.backend),
                "driver": i.driver,
                "driver_info": i.driver_info,
            })
        })
        .collect();
    report.insert("adapters".into(), listed.into());
    report.insert("adapter_choice".into(), serde_json::to_value(choice)?);
    let ctx = GpuContext::new(choice)?;
    report.insert("chosen".into(), serde_json::to_value(ctx.summary())?);
    let l = ctx.device.limits();
    report.insert(
        "limits".into(),
        serde_json::json!({
            "max_texture_dimension_2d": l.max_texture_dimension_2d,
            "max_texture_array_layers": l.max_texture_array_layers,
            "max_bind_groups": l.max_bind_groups,
            "max_storage_buffer_binding_size": l.max_storage_buffer_binding_size,
            "max_compute_workgroup_size": [l.max_compute_workgroup_size_x, l.max_compute_workgroup_size_y, l.max_compute_workgroup_size_z],
            "max_compute_invocations_per_workgroup": l.max_compute_invocations_per_workgroup,
        }),
    );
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
    let interest_px: Vec<usize> = views.views.iter().map(|v| v.brick_pixels(0)).collect();
    let errors = ctx.take_uncaptured_errors();
    report.insert(
        "smoke_render".into(),
        serde_json::json!({
            "scene": "paper-01",
            "size_px": render::DEFAULT_SIZE_PX,
            "setup_ms": setup_ms,
            "first_frame_ms": times[0],
            "median_frame_ms": crate::bench::median(&times),
            "frames": times.len(),
            "interest_pixels_per_camera": interest_px,
        }),
    );
    report.insert("uncaptured_errors".into(), errors.clone().into());
    Ok(interest_px.iter().all(|&n| n > 0) && errors.is_empty())
}

/// The report of `isolate doctor`, for people.
fn doctor_text(r: &serde_json::Map<String, serde_json::Value>) -> String {
    use std::fmt::Write as _;
    let mut t = String::new();
    let str_of = |v: &serde_json::Value| {
        v.as_str()
            .map(str::to_string)
            .unwrap_or_else(|| v.to_string())
    };
    let _ = writeln!(t, "isolate {} doctor", str_of(&r["version"]));
    if let Some(b) = r.get("backends") {
        let _ = writeln!(
            t,
            "backends searched: {} (WGPU_BACKEND to change)",
            str_of(b)
        );
    }
    if let Some(env) = r["environment"].as_object() {
        for (k, v) in env {
            let _ = writeln!(t, "  {k}={}", str_of(v));
        }
    }
    if let Some(list) = r.get("adapters").and_then(|a| a.as_array()) {
        let _ = writeln!(t, "adapters found: {}", list.len());
        for a in list {
            let _ = writeln!(
                t,
                "  - {} ({}, {}, driver {} {})",
                str_of(&a["name"]),
                str_of(&a["device_type"]),
                str_of(&a["backend"]),
                str_of(&a["driver"]),
                str_of(&a["driver_info"])
            );
        }
    }
    if let Some(c) = r.get("chosen") {
        let _ = writeln!(
            t,
            "chosen adapter ({}): {}",
            str_of(&r["adapter_choice"]),
            str_of(&c["name"])
        );
        let _ = writeln!(
            t,
            "  driver: {} {}",
            str_of(&c["driver"]),
            str_of(&c["driver_info"])
        );
        let _ = writeln!(
            t,
            "  backend: {}, device type: {}, vendor 0x{:04x}, device 0x{:04x}",
            str_of(&c["backend"]),
            str_of(&c["device_type"]),
            c["vendor"].as_u64().unwrap_or(0),
            c["device"].as_u64().unwrap_or(0)
        );
    }
    if let Some(l) = r.get("limits").and_then(|l| l.as_object()) {
        let parts: Vec<String> = l.iter().map(|(k, v)| format!("{k} {v}")).collect();
        let _ = writeln!(t, "  limits: {}", parts.join(", "));
    }
    if let Some(s) = r.get("smoke_render") {
        let _ = writeln!(
            t,
            "smoke render: paper-01, four 128x128 views: setup {:.1} ms, first frame {:.2} ms, median of {} {:.2} ms; object of interest pixels per camera {}",
            s["setup_ms"].as_f64().unwrap_or(0.0),
            s["first_frame_ms"].as_f64().unwrap_or(0.0),
            s["frames"],
            s["median_frame_ms"].as_f64().unwrap_or(0.0),
            s["interest_pixels_per_camera"]
        );
    }
    let errors: Vec<String> = r
        .get("uncaptured_errors")
        .and_then(|e| e.as_array())
        .map(|a| a.iter().map(str_of).collect())
        .unwrap_or_default();
    match (r["verdict"].as_str(), r["problem"].as_str()) {
        (Some("ok"), _) => {
            let _ = writeln!(t, "verdict: OK");
        }
        (_, Some(problem)) => {
            let _ = writeln!(t, "verdict: FAIL ({problem})");
        }
        _ => {
            let _ = writeln!(
                t,
                "verdict: FAIL ({} uncaptured GPU errors{})",
                errors.len(),
                if r["smoke_render"]["interest_pixels_per_camera"]
                    .as_array()
                    .is_some_and(|a| a.iter().any(|n| n.as_u64() == Some(0)))
                {
                    ", the object of interest is missing from a view"
                } else {
                    ""
                }
            );
            for e in errors {
                let _ = writeln!(t, "  {e}");
            }
        }
    }
    t
}

/// Opens the output folder `out` for `command` before any work. Refused: a folder another
/// process is writing; without `--force`, a symlink, a folder holding files isolate did not
/// write, or an earlier output; with it, a user's file under one of the `names` the command
/// writes (those are checked now, not after the work).
pub(super) fn open_out<S: AsRef<str>>(
    out: &Path,
    command: &str,
    force: bool,
    names: &[S],
) -> anyhow::Result<OutputDir> {
    let policy = if force {
        Policy::Replace
    } else {
        Policy::Refuse
    };
    Ok(OutputDir::open_for(out, command, policy, force, names)?)
}

pub(super) fn cmd_perceive(args: &PerceiveArgs) -> anyhow::Result<ExitCode> {
    use crate::vision::draw;
    check_size(args.size)?;
    let scene = Scene::load(&args.scene)?;
    let names = ["labels.png", "overlay.png", "perception.json"];
    let out = match &args.out {
        Some(out) => Some(open_out(out, "perceive", args.force, &names)?),
        None => None,
    };
    let ctx = GpuContext::new(args.adapter.adapter)?;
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
        "legend": {"background": draw::legend(crate::vision::Label::Background), "interest": draw::legend(crate::vision::Label::Interest), "noise": draw::legend(crate::vision::Label::Noise)},
    });
    if let Some(out) = &out {
        let views = perceiver.renderer_mut().render(&ctx, &snap)?;
        let top = views
            .get(crate::scene::camera::TOP)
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

pub(super) fn cmd_dataset(cmd: DatasetCommand) -> anyhow::Result<ExitCode> {
    use crate::dataset::{generate, merge, DatasetArgs};
    if let Some(DatasetSub::Merge { dirs, out, force }) = cmd.sub {
        let m = merge(&dirs, &out, force)?;
        if m.already_merged {
            println!(
                "{} already holds these {} shards merged ({} samples, checksums verified); nothing written",
                out.display(),
                dirs.len(),
                m.samples
            );
        } else {
            println!(
                "merged {} shards: {} samples in {}",
                dirs.len(),
                m.samples,
                out.display()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    if let Some(DatasetSub::Export {
        dir,
        format: super::ExportFormat::Webdataset,
        out,
        shard_size,
        min_visible_px,
        force,
    }) = cmd.sub
    {
        let summary = crate::dataset::export_webdataset(
            &dir,
            &out,
            &crate::dataset::ExportOptions {
                shard_size: shard_size as usize,
                min_visible_px,
            },
            force,
        )?;
        println!(
            "exported {} records of {} into {} WebDataset shards in {}{}",
            summary.records,
            dir.display(),
            summary.shards.len(),
            out.display(),
            if min_visible_px > 0 {
                format!(
                    " ({} annotations under {min_visible_px} visible pixels left out)",
                    summary.left_out
                )
            } else {
                String::new()
            }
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
        states: if g.every_step {
            crate::dataset::States::ALL
        } else {
            g.states
        },
        size_px: g.size,
        rle: g.rle,
        split: g.split,
        amodal: g.amodal,
        depth_noise_mm: g.depth_noise_mm,
        distractors: g.distractors,
    };
    let ctx = GpuContext::new(g.adapter.adapter)?;
    let progress = crate::report::progress_bar(scenes as u64, "samples");
    let summary = generate(&ctx, &args, g.shard, &out, g.force, &progress, &|_| {})?;
    progress.finish_and_clear();
    for (k, why) in &summary.redone {
        eprintln!("warning: sample {k:06} failed its checksums ({why}); written again");
    }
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
    let out = match &args.out {
        Some(out) => Some(open_out(out, "robot", args.force, &names)?),
        None => None,
    };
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
        "format": "isolate-robot/1",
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
    if let Some(out) = &out {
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
            out.write(Path::new(name), &bytes)?;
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
    if let Some(out) = &out {
        writeln!(
            stdout,
            "wrote {} and {}",
            out.path().join(names[0]).display(),
            out.path().join(names[1]).display()
        )?;
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_compare(args: &super::CompareArgs) -> anyhow::Result<ExitCode> {
    use crate::report::compare::{compare, read_summary, Tolerances};
    let tolerances = Tolerances::parse(&args.tolerance)?;
    let baseline = read_summary(&args.baseline)?;
    let current = read_summary(&args.current)?;
    let c = compare(&baseline, &current, &tolerances);
    let mut stdout = std::io::stdout().lock();
    if args.json {
        let v = serde_json::json!({
            "format": "isolate-compare/1",
            "baseline": args.baseline,
            "current": args.current,
            "regressed": c.regressed(),
            "deltas": c.deltas,
            "missing_planners": c.missing_planners,
            "fewer_episodes": c.fewer_episodes,
            "new_planners": c.new_planners,
        });
        serde_json::to_writer_pretty(&mut stdout, &v)?;
        writeln!(stdout)?;
    } else {
        write!(stdout, "{}", c.table())?;
    }
    Ok(if c.regressed() {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}
