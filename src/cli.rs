//! The command line: argument definitions and one function per command.
//!
//! Exit codes: 0 success; 1 the command ran and found a problem it was asked to look for
//! (an invalid scene under `scenes validate`); 2 an error (bad arguments, unreadable or
//! invalid input, a file that cannot be written).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{bail, Context};
use clap::{Args, Parser, Subcommand};

use crate::episode::{run_episode, EpisodeConfig, EpisodeResult, LostPolicy};
use crate::gpu::{AdapterChoice, GpuContext};
use crate::physics::{PhysicsConfig, World};
use crate::planner::PlannerKind;
use crate::render::{self, Lighting, Renderer};
use crate::scene::generate::{self, Pattern};
use crate::scene::{Role, Scene, SceneError};
use crate::vision::{Perceiver, Thresholds};

/// Object isolation by pushing, seen through simulated cameras.
#[derive(Debug, Parser)]
#[command(name = "isolate", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Isolation episodes: every planner on the paper's ten configurations by default, with
    /// the paper's metrics and its published figures beside ours.
    Run(RunArgs),
    /// Write, validate and generate scene files.
    #[command(subcommand)]
    Scenes(ScenesCommand),
    /// Settle a scene and render the four camera views (colour, IDs, depth, cameras.json).
    Render(RenderArgs),
    /// Settle a scene, render and segment the top view, and print the regions the planner sees.
    Perceive(PerceiveArgs),
    /// Report the GPU adapter, its limits and a timed smoke render, for bug reports.
    Doctor(AdapterArgs),
    /// Generate a training-image dataset (COCO annotations), or merge shards of one.
    Dataset(DatasetCommand),
    /// Measure speed; figures, not pass/fail.
    #[command(subcommand)]
    Bench(BenchCommand),
}

/// `isolate dataset ...`: generate, or `merge`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct DatasetCommand {
    /// `merge`: shard outputs into one dataset.
    #[command(subcommand)]
    pub sub: Option<DatasetSub>,
    /// Generation arguments.
    #[command(flatten)]
    pub generate: DatasetGenerateArgs,
}

/// Subcommands of `isolate dataset`.
#[derive(Debug, Subcommand)]
pub enum DatasetSub {
    /// Merge shard outputs (made with the same arguments) into one dataset, equal to an
    /// unsharded run.
    Merge {
        /// The shard folders.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged dataset's folder.
        #[arg(long)]
        out: PathBuf,
        /// Overwrite a non-empty --out.
        #[arg(long)]
        force: bool,
    },
}

/// Arguments of `isolate dataset` (generation).
#[derive(Debug, Args)]
pub struct DatasetGenerateArgs {
    /// Number of samples (random scenes, an episode each).
    #[arg(long)]
    pub scenes: Option<usize>,
    /// Seed of everything random.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder; an interrupted run resumes when given the same arguments.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Planner of the episodes.
    #[arg(long, value_enum, default_value_t = PlannerKind::Lookahead)]
    pub planner: PlannerKind,
    /// Write every step, not only the initial and final states.
    #[arg(long)]
    pub every_step: bool,
    /// Take the samples with index % N == K (K from 0), for array jobs.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<crate::dataset::Shard>,
    /// Image size in pixels (32-1024).
    #[arg(long, default_value_t = render::DEFAULT_SIZE_PX)]
    pub size: u32,
    /// Start over in an --out that holds another dataset.
    #[arg(long)]
    pub force: bool,
    /// Adapter choice.
    #[command(flatten)]
    pub adapter: AdapterArgs,
}

/// Adapter choice, on every command that renders.
#[derive(Debug, Args, Clone, Copy)]
pub struct AdapterArgs {
    /// auto: a GPU if there is one, else software; gpu: a GPU only; software: a CPU
    /// adapter such as lavapipe only. WGPU_BACKEND, WGPU_ADAPTER_NAME and WGPU_POWER_PREF
    /// are honoured.
    #[arg(long, value_enum, default_value_t = AdapterChoice::Auto)]
    pub adapter: AdapterChoice,
}

/// Arguments of `isolate perceive`.
#[derive(Debug, Args)]
pub struct PerceiveArgs {
    /// The scene file.
    #[arg(long)]
    pub scene: PathBuf,
    /// Print one JSON object (`interest`, `noise`, `brick_area_px`).
    #[arg(long)]
    pub json: bool,
    /// Also write labels.png, overlay.png and perception.json into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Overwrite existing files in --out.
    #[arg(long)]
    pub force: bool,
    /// Image size in pixels (32-1024).
    #[arg(long, default_value_t = render::DEFAULT_SIZE_PX)]
    pub size: u32,
    /// Adapter choice.
    #[command(flatten)]
    pub adapter: AdapterArgs,
}

/// Arguments of `isolate render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// The scene file.
    #[arg(long)]
    pub scene: PathBuf,
    /// Output folder (created if missing).
    #[arg(long, default_value = "render")]
    pub out: PathBuf,
    /// Image size in pixels (32-1024).
    #[arg(long, default_value_t = render::DEFAULT_SIZE_PX)]
    pub size: u32,
    /// Overwrite existing files.
    #[arg(long)]
    pub force: bool,
    /// Adapter choice.
    #[command(flatten)]
    pub adapter: AdapterArgs,
}

/// Which planners `isolate run` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlannerChoice {
    /// The paper's rule.
    Paper,
    /// One object at a time.
    Naive,
    /// Ours.
    Lookahead,
    /// All three.
    All,
}

/// Arguments of `isolate run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Planner(s) to run.
    #[arg(long, value_enum, default_value_t = PlannerChoice::All)]
    pub planner: PlannerChoice,
    /// Scene files or folders of them (default: the ten embedded paper configurations).
    #[arg(long = "scene", value_name = "FILE|DIR")]
    pub scenes: Vec<PathBuf>,
    /// Write results.json, report.md, charts, animations and a contact sheet here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write into a non-empty --out folder.
    #[arg(long)]
    pub force: bool,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// After a lost object: remove the nearest noise brick by hand (the paper) or keep it.
    #[arg(long, value_enum, default_value_t = LostPolicy::Remove)]
    pub lost_policy: LostPolicy,
    /// Adapter choice.
    #[command(flatten)]
    pub adapter: AdapterArgs,
}

/// `isolate scenes ...`.
#[derive(Debug, Subcommand)]
pub enum ScenesCommand {
    /// Write the paper's ten configurations (paper-01.json .. paper-10.json) into DIR.
    Write {
        /// Target folder (created if missing).
        dir: PathBuf,
        /// Seed of the generator.
        #[arg(long, default_value_t = generate::PAPER_SEED)]
        seed: u64,
        /// Overwrite existing files.
        #[arg(long)]
        force: bool,
    },
    /// Check scene files; report every problem in each. Exit 0 only when all are valid.
    Validate {
        /// The files.
        #[arg(required = true)]
        files: Vec<PathBuf>,
    },
    /// Generate a random scene and print it (or write it with --out).
    Random {
        /// Seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Number of bricks, the object of interest included (2-40).
        #[arg(long, default_value_t = 18)]
        bricks: usize,
        /// Clutter pattern.
        #[arg(long, value_enum, default_value_t = Pattern::Radial)]
        pattern: Pattern,
        /// Write to this file instead of standard output.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Overwrite an existing --out file.
        #[arg(long)]
        force: bool,
    },
}

/// `isolate bench ...`.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// One 0.36 m sweep at 0.05 m/s through paper-01: wall time, steps/s, real-time factor.
    Physics {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Timed runs after one warm-up.
        #[arg(long, default_value_t = 7, value_parser = clap::value_parser!(u64).range(1..))]
        runs: u64,
        /// Time step in seconds (default: the program's).
        #[arg(long)]
        dt: Option<f32>,
    },
    /// The peer benchmark's episode: 10 pushes of 5.6 s at 0.1 m/s with a top perception
    /// before each and the evaluation renders at the end (57 s simulated), paper-01.
    Episode {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Timed runs after one warm-up.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
        runs: u64,
        /// Adapter choice.
        #[command(flatten)]
        adapter: AdapterArgs,
    },
    /// Dataset generation: episodes per second with all files written, both cores used, and
    /// resident memory along the way.
    Dataset {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Samples to generate.
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..))]
        samples: u64,
        /// Planner of the episodes.
        #[arg(long, value_enum, default_value_t = PlannerKind::Paper)]
        planner: PlannerKind,
        /// Adapter choice.
        #[command(flatten)]
        adapter: AdapterArgs,
    },
    /// Perceptions per second (top render + GPU segmentation + readback + regions), paper-01
    /// or --scene.
    Perceive {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Scene to perceive, settled first (default: the embedded paper-01).
        #[arg(long, value_name = "FILE")]
        scene: Option<PathBuf>,
        /// Timed runs after one warm-up.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
        runs: u64,
        /// Perceptions per run.
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..))]
        frames: u64,
        /// Adapter choice.
        #[command(flatten)]
        adapter: AdapterArgs,
    },
    /// Four-view sets per second (colour + IDs + depth, readback included), paper-01 or
    /// --scene.
    Render {
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Scene to render, settled first (default: the embedded paper-01).
        #[arg(long, value_name = "FILE")]
        scene: Option<PathBuf>,
        /// Timed runs after one warm-up.
        #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u64).range(1..))]
        runs: u64,
        /// View sets per run.
        #[arg(long, default_value_t = 200, value_parser = clap::value_parser!(u64).range(1..))]
        frames: u64,
        /// Image size in pixels.
        #[arg(long, default_value_t = render::DEFAULT_SIZE_PX)]
        size: u32,
        /// Adapter choice.
        #[command(flatten)]
        adapter: AdapterArgs,
    },
}

/// An error and its causes as one line, joined by ": ", leaving out each cause whose text
/// is already in the line: many errors (ours with a path, and wgpu's) print their cause
/// themselves, and the chain would say it twice.
pub fn error_text(err: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Run(args) => cmd_run(&args),
        Command::Scenes(ScenesCommand::Write { dir, seed, force }) => {
            cmd_scenes_write(&dir, seed, force)
        }
        Command::Scenes(ScenesCommand::Validate { files }) => cmd_scenes_validate(&files),
        Command::Scenes(ScenesCommand::Random {
            seed,
            bricks,
            pattern,
            out,
            force,
        }) => cmd_scenes_random(seed, bricks, pattern, out.as_deref(), force),
        Command::Bench(BenchCommand::Physics { json, runs, dt }) => {
            cmd_bench_physics(json, runs as usize, dt)
        }
        Command::Render(args) => cmd_render(&args),
        Command::Doctor(args) => cmd_doctor(args.adapter),
        Command::Perceive(args) => cmd_perceive(&args),
        Command::Dataset(cmd) => cmd_dataset(cmd),
        Command::Bench(BenchCommand::Dataset {
            json,
            samples,
            planner,
            adapter,
        }) => cmd_bench_dataset(json, samples as usize, planner, adapter.adapter),
        Command::Bench(BenchCommand::Episode {
            json,
            runs,
            adapter,
        }) => cmd_bench_episode(json, runs as usize, adapter.adapter),
        Command::Bench(BenchCommand::Perceive {
            json,
            scene,
            runs,
            frames,
            adapter,
        }) => cmd_bench_perceive(
            json,
            scene.as_deref(),
            runs as usize,
            frames as usize,
            adapter.adapter,
        ),
        Command::Bench(BenchCommand::Render {
            json,
            scene,
            runs,
            frames,
            size,
            adapter,
        }) => cmd_bench_render(
            json,
            scene.as_deref(),
            runs as usize,
            frames as usize,
            size,
            adapter.adapter,
        ),
    }
}

/// Scenes named on the command line: files, and the `.json` files of folders (sorted).
/// A bad scene is reported and skipped; it does not stop the others.
fn load_scenes(paths: &[PathBuf]) -> anyhow::Result<(Vec<Scene>, usize)> {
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

fn cmd_run(args: &RunArgs) -> anyhow::Result<ExitCode> {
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

fn cmd_scenes_write(dir: &Path, seed: u64, force: bool) -> anyhow::Result<ExitCode> {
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

fn cmd_scenes_validate(files: &[PathBuf]) -> anyhow::Result<ExitCode> {
    let mut bad = 0;
    for f in files {
        match Scene::load(f) {
            Ok(s) => println!(
                "{}: ok ({} bricks, {} noise)",
                f.display(),
                s.bricks.len(),
                s.noise_count()
            ),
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

fn cmd_scenes_random(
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

fn cmd_bench_physics(json: bool, runs: usize, dt: Option<f32>) -> anyhow::Result<ExitCode> {
    let mut config = PhysicsConfig::default();
    if let Some(dt) = dt {
        if !(dt.is_finite() && dt > 0.0 && dt <= 0.05) {
            bail!("--dt {dt}: the time step must be in (0, 0.05] seconds");
        }
        config.dt_s = dt;
    }
    let scene = paper_01()?;
    let r = crate::bench::bench_physics(&scene, &config, runs);
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "physics: {} ({} bricks), sweep {:.2} m at {:.2} m/s = {:.1} s simulated, dt {:.5} s, {} iterations",
            r.scene, r.bricks, r.sweep_length_m, r.speed_m_per_s, r.sim_time_s, r.dt_s, r.solver_iterations
        );
        println!(
            "  median of {} runs: {:.4} s wall [{:.4} .. {:.4}], {:.0} steps/s, real-time factor {:.0}x, {} bricks pushed off",
            r.runs, r.wall_s, r.wall_s_min, r.wall_s_max, r.steps_per_s, r.real_time_factor, r.bricks_removed
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn check_size(size: u32) -> anyhow::Result<()> {
    if !render::SIZE_RANGE_PX.contains(&size) {
        bail!("--size {size}: images must be 32 to 1024 pixels");
    }
    Ok(())
}

fn cmd_render(args: &RenderArgs) -> anyhow::Result<ExitCode> {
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

fn cmd_doctor(choice: AdapterChoice) -> anyhow::Result<ExitCode> {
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

fn cmd_bench_render(
    json: bool,
    scene: Option<&Path>,
    runs: usize,
    frames: usize,
    size: u32,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    check_size(size)?;
    let scene = bench_scene(scene)?;
    let ctx = GpuContext::new(choice)?;
    let r = crate::bench::bench_render(&ctx, &scene, size, runs, frames)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "render: {} at {}x{} on {}: median of {} runs of {} sets: {:.0} four-view sets/s ({:.3} ms a set) [{:.0} .. {:.0}]",
            r.scene, r.size_px, r.size_px, r.adapter, r.runs, r.frames_per_run, r.view_sets_per_s, r.ms_per_view_set, r.view_sets_per_s_min, r.view_sets_per_s_max
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_perceive(args: &PerceiveArgs) -> anyhow::Result<ExitCode> {
    use crate::vision::draw;
    check_size(args.size)?;
    let scene = Scene::load(&args.scene)?;
    let names = ["labels.png", "overlay.png", "perception.json"];
    if let Some(out) = &args.out {
        let existing: Vec<&str> = names
            .iter()
            .copied()
            .filter(|n| out.join(n).exists())
            .collect();
        if !existing.is_empty() && !args.force {
            bail!(
                "{} already holds {}; pass --force to overwrite (nothing was written)",
                out.display(),
                existing.join(", ")
            );
        }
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

fn cmd_bench_perceive(
    json: bool,
    scene: Option<&Path>,
    runs: usize,
    frames: usize,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let scene = bench_scene(scene)?;
    let ctx = GpuContext::new(choice)?;
    let r = crate::bench::bench_perceive(&ctx, &scene, runs, frames)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "perceive: {} at 128x128 on {}: median of {} runs of {}: {:.0} perceptions/s ({:.3} ms each) [{:.0} .. {:.0}]",
            r.scene, r.adapter, r.runs, r.frames_per_run, r.perceptions_per_s, r.ms_per_perception, r.perceptions_per_s_min, r.perceptions_per_s_max
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_bench_episode(json: bool, runs: usize, choice: AdapterChoice) -> anyhow::Result<ExitCode> {
    let scene = paper_01()?;
    let ctx = GpuContext::new(choice)?;
    let r = crate::bench::bench_episode(&ctx, &scene, runs)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!(
            "episode: {} on {}: {} pushes, {:.1} s simulated in {} steps; median of {} runs {:.4} s wall [{:.4} .. {:.4}] (physics {:.4}, perception {:.4}, final render {:.4}); {} noise bricks off, object of interest {}",
            r.scene, r.adapter, r.pushes, r.sim_time_s, r.steps, r.runs, r.episode_wall_s, r.episode_wall_s_min, r.episode_wall_s_max,
            r.physics_s, r.perception_s, r.render_s, r.noise_removed, if r.interest_kept { "kept" } else { "lost" }
        );
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_dataset(cmd: DatasetCommand) -> anyhow::Result<ExitCode> {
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

/// Resident memory of this process in kB (Linux), or 0 where unknown.
fn rss_kb() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

fn cmd_bench_dataset(
    json: bool,
    samples: usize,
    planner: PlannerKind,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    use crate::dataset::{generate, DatasetArgs};
    let ctx = GpuContext::new(choice)?;
    let dir = std::env::temp_dir().join(format!("isolate-bench-dataset-{}", std::process::id()));
    let args = DatasetArgs {
        scenes: samples,
        seed: 1,
        planner,
        every_step: false,
        size_px: render::DEFAULT_SIZE_PX,
    };
    let checkpoints = std::sync::Mutex::new(Vec::<(usize, u64)>::new());
    let record = |done: usize| {
        if done == 10 || done % 100 == 0 || done == samples {
            if let Ok(mut c) = checkpoints.lock() {
                c.push((done, rss_kb()));
            }
        }
    };
    let progress = crate::report::progress_bar(samples as u64, "samples");
    let result = generate(&ctx, &args, None, &dir, true, &progress, &record);
    progress.finish_and_clear();
    let _ = std::fs::remove_dir_all(&dir);
    let summary = result?;
    let mut rss = checkpoints.into_inner().unwrap_or_default();
    rss.sort_unstable();
    let eps = summary.samples as f64 / summary.seconds;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "episodes_per_s": eps,
                "samples": summary.samples,
                "images": summary.images,
                "seconds": summary.seconds,
                "planner": planner,
                "threads": rayon::current_num_threads(),
                "adapter": ctx.summary().name,
                "rss_kb_after": rss.iter().map(|(n, kb)| serde_json::json!({"samples": n, "rss_kb": kb})).collect::<Vec<_>>(),
            }))?
        );
    } else {
        println!(
            "dataset: {} samples with the {planner} planner, {} images, {:.2} s: {:.2} episodes/s on {} threads ({})",
            summary.samples, summary.images, summary.seconds, eps, rayon::current_num_threads(), ctx.summary().name
        );
        for (n, kb) in rss {
            println!(
                "  resident memory after {n} samples: {:.1} MB",
                kb as f64 / 1024.0
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The scene file a benchmark was given, else the embedded paper-01.
fn bench_scene(path: Option<&Path>) -> anyhow::Result<Scene> {
    match path {
        Some(path) => Ok(Scene::load(path)?),
        None => paper_01(),
    }
}

/// The embedded paper-01, the scene every benchmark uses by default.
fn paper_01() -> anyhow::Result<Scene> {
    let (name, scene) = crate::paper_scenes()
        .into_iter()
        .next()
        .context("no embedded paper scene")?;
    scene.with_context(|| format!("embedded scene {name}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_text_says_each_cause_once() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "no such file");
        // A cause the error prints itself, then context that does not.
        let err = anyhow::Error::new(crate::scene::SceneError::Io {
            path: "a.json".into(),
            source: io,
        })
        .context("loading the scene");
        assert_eq!(error_text(&err), "loading the scene: a.json: no such file");
    }
}
