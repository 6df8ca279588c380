//! The `isolate bench` commands: figures, not pass/fail. Each benchmark (one module per
//! family) measures and returns its report; the commands here check the shared flags, print
//! and set the exit code. The measurements are the binary's own: the library's users get
//! the same figures from the command line.

mod appearance;
mod episode;
mod frames;
mod memory;
mod perception_error;
mod physics;
mod profile;
mod spread;

use std::path::Path;
use std::process::ExitCode;

use anyhow::{bail, Context};

use super::values::{AdapterArg, PlannerArg};
use super::{bench_scene, check_size, paper_01, BenchArgs, BenchCommand};
use isolate::gpu::{AdapterChoice, GpuContext};
use isolate::physics::PhysicsConfig;
use isolate::planner::PlannerKind;

use appearance::bench_appearance;
use episode::bench_episode;
use frames::{bench_perceive, bench_render};
use memory::{bench_dataset, bench_memory};
use perception_error::perception_error;
use physics::bench_physics;
use profile::bench_profile;
pub(super) use spread::median;
use spread::{timed, Spread, BENCH_FORMAT};

/// Runs `isolate bench ...`: refuses a shared flag the benchmark has no use for, then runs
/// it.
pub(super) fn cmd_bench(args: &BenchArgs) -> anyhow::Result<ExitCode> {
    let which = &args.which;
    let name = which.name();
    let json = args.common.json;
    let runs = match (args.common.runs, which.default_runs()) {
        (Some(_), None) => bail!(
            "--runs does not apply to bench {name}: it times one run (its size is its own flag)"
        ),
        (given, default) => given.or(default).unwrap_or(1) as usize,
    };
    if args.common.adapter.is_some() && !which.renders() {
        bail!("--adapter does not apply to bench {name}: it renders nothing");
    }
    let choice: AdapterChoice = args.common.adapter.unwrap_or(AdapterArg::Auto).into();
    let planners = |p: &[PlannerArg]| p.iter().map(|&p| p.into()).collect::<Vec<_>>();
    match which {
        BenchCommand::Physics { dt } => cmd_bench_physics(json, runs, *dt),
        BenchCommand::Episode => cmd_bench_episode(json, runs, choice),
        BenchCommand::Dataset { samples, planner } => {
            cmd_bench_dataset(json, *samples as usize, &planners(planner), choice)
        }
        BenchCommand::Planners {
            suite,
            planner,
            lost_policy,
        } => cmd_bench_planners(
            json,
            suite,
            &planners(planner),
            (*lost_policy).into(),
            choice,
        ),
        BenchCommand::Memory {
            episodes,
            planner,
            out,
        } => cmd_bench_memory(json, *episodes as usize, (*planner).into(), *out, choice),
        BenchCommand::Perceive { scene, frames } => {
            cmd_bench_perceive(json, scene.as_deref(), runs, *frames as usize, choice)
        }
        BenchCommand::Render {
            scene,
            frames,
            size,
        } => cmd_bench_render(
            json,
            scene.as_deref(),
            runs,
            *frames as usize,
            *size,
            choice,
        ),
        BenchCommand::Profile {
            planner,
            with_frames,
        } => cmd_bench_profile(json, &planners(planner), *with_frames, choice),
        BenchCommand::PerceptionError {
            suite,
            size,
            plot,
            force,
        } => cmd_bench_perception_error(json, suite, *size, plot.as_deref(), *force, choice),
        BenchCommand::Appearance {
            samples,
            dataset_samples,
            planner,
        } => cmd_bench_appearance(
            json,
            *samples as usize,
            *dataset_samples as usize,
            runs,
            (*planner).into(),
            choice,
        ),
    }
}

fn cmd_bench_appearance(
    json: bool,
    samples: usize,
    dataset_samples: usize,
    runs: usize,
    planner: PlannerKind,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let ctx = GpuContext::new(choice)?;
    let r = bench_appearance(&ctx, samples, dataset_samples, runs, planner)?;
    if json {
        print_json("appearance", &r)?;
        return Ok(ExitCode::SUCCESS);
    }
    println!("appearance on {} ({} threads):", r.adapter, r.threads);
    for s in &r.segmentation {
        println!(
            "  segmentation, {:?}, {} top views: pixel IoU interest {:.3} (worst sample {:.3}, {} missed), noise {:.3}, other {:.3}",
            s.appearance, s.samples, s.iou_interest, s.iou_interest_worst_sample, s.interest_missed, s.iou_noise, s.iou_other
        );
    }
    for t in &r.throughput {
        println!(
            "  dataset, {}, {} samples by {}: median of {} runs {:.1} images/s [{:.1} .. {:.1}]",
            t.config,
            r.dataset_samples,
            r.planner,
            t.images_per_s.runs,
            t.images_per_s.median,
            t.images_per_s.min,
            t.images_per_s.max
        );
    }
    println!(
        "  randomised / plain images per second: {:.3}",
        r.randomised_over_plain
    );
    Ok(ExitCode::SUCCESS)
}

fn cmd_bench_perception_error(
    json: bool,
    suite: &[std::path::PathBuf],
    size: u32,
    plot: Option<&std::path::Path>,
    force: bool,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    check_size(size)?;
    if let Some(p) = plot {
        super::commands::check_output_file(p, "--plot", force)?;
    }
    let (scenes, skipped) = super::commands::load_scenes(suite)?;
    if scenes.is_empty() {
        bail!("no valid scene in the suite ({} skipped)", skipped.len());
    }
    let ctx = GpuContext::new(choice)?;
    let report = perception_error(&ctx, &scenes, size)?;
    if let Some(p) = plot {
        let picture = report
            .plot()
            .map_err(|e| anyhow::anyhow!(e).context("drawing the plot"))?;
        isolate::fsutil::write_atomic(p, &isolate::render::files::encode(picture)?)
            .with_context(|| format!("writing {}", p.display()))?;
    }
    if json {
        print_json("perception-error", &report)?;
    } else {
        print!("{}", report.table());
    }
    Ok(if skipped.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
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
    let r = bench_physics(&scene, &config, runs);
    if json {
        print_json("physics", &r)?;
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

fn cmd_bench_planners(
    json: bool,
    suite: &[std::path::PathBuf],
    planners: &[PlannerKind],
    lost_policy: isolate::episode::LostPolicy,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let (scenes, skipped) = super::commands::load_scenes(suite)?;
    if scenes.is_empty() {
        bail!("no valid scene in the suite ({} skipped)", skipped.len());
    }
    super::commands::refuse_duplicate_names(&scenes)?;
    let mut planners = planners.to_vec();
    planners.dedup();
    let specs: Vec<isolate::planner::PlannerSpec> = planners.iter().map(|&p| p.into()).collect();
    let ctx = GpuContext::new(choice)?;
    let report = isolate::report::planners::bench_planners(&ctx, &scenes, &specs, |config| {
        config.env.lost_policy = lost_policy;
    });
    for e in &report.failed {
        eprintln!("episode failed: {e}");
    }
    if json {
        print_json("planners", &report)?;
    } else {
        print!("{}", report.table());
    }
    Ok(if !skipped.is_empty() || !report.failed.is_empty() {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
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
    let r = bench_render(&ctx, &scene, size, runs, frames)?;
    if json {
        print_json("render", &r)?;
    } else {
        println!(
            "render: {} at {}x{} on {}: median of {} runs of {} sets: {:.0} four-view sets/s ({:.3} ms a set) [{:.0} .. {:.0}]; without the robot {:.0} sets/s ({:.3} ms); the robot costs {:.1} %; with amodal masks {:.0} sets/s (+{:.1} %); two worlds a submission {:.0} sets/s ({:+.1} %)",
            r.scene, r.size_px, r.size_px, r.adapter, r.runs, r.frames_per_run, r.view_sets_per_s, r.ms_per_view_set, r.view_sets_per_s_min, r.view_sets_per_s_max,
            r.view_sets_per_s_without_robot, r.ms_per_view_set_without_robot, r.robot_cost_pct,
            r.view_sets_per_s_with_amodal, r.amodal_cost_pct, r.view_sets_per_s_in_pairs, r.pairs_gain_pct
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
    let r = bench_perceive(&ctx, &scene, runs, frames)?;
    if json {
        print_json("perceive", &r)?;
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
    let r = bench_episode(&ctx, &scene, runs)?;
    if json {
        print_json("episode", &r)?;
    } else {
        println!(
            "episode: {} on {}: {} pushes, {:.1} s simulated in {} steps; median of {} runs {:.4} s wall [{:.4} .. {:.4}] (physics {:.4}, perception {:.4}, final render {:.4}); {} noise bricks off, object of interest {}",
            r.scene, r.adapter, r.pushes, r.sim_time_s, r.steps, r.runs, r.episode_wall_s, r.episode_wall_s_min, r.episode_wall_s_max,
            r.physics_s, r.perception_s, r.render_s, r.noise_removed, if r.interest_kept { "kept" } else { "lost" }
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Prints a benchmark's report as one JSON object, `format` and `bench` first.
fn print_json(bench: &str, report: &impl serde::Serialize) -> anyhow::Result<()> {
    let mut object = serde_json::Map::new();
    object.insert("format".into(), BENCH_FORMAT.into());
    object.insert("bench".into(), bench.into());
    if let serde_json::Value::Object(fields) = serde_json::to_value(report)? {
        object.extend(fields);
    }
    println!("{}", serde_json::to_string_pretty(&object)?);
    Ok(())
}

fn cmd_bench_memory(
    json: bool,
    episodes: usize,
    planner: PlannerKind,
    with_files: bool,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let ctx = GpuContext::new(choice)?;
    let progress = crate::cli::progress_bar(episodes as u64, "episodes");
    let r = bench_memory(&ctx, episodes, planner, with_files, &|done| {
        progress.set_position(done as u64)
    });
    progress.finish_and_clear();
    let r = r?;
    if json {
        return print_json("memory", &r).map(|()| ExitCode::SUCCESS);
    }
    println!(
        "memory: {episodes} episodes with the {planner} planner{}, {:.1} s on {} threads ({}); {} failed",
        if with_files { ", files written" } else { "" },
        r.seconds,
        r.threads,
        r.adapter,
        r.failed
    );
    println!(
        "  resident memory at the start: {:.1} MB",
        r.rss_kb_at_start as f64 / 1024.0
    );
    for a in &r.rss_kb_after {
        println!(
            "  resident memory after {} episodes: {:.1} MB",
            a.episodes,
            a.rss_kb as f64 / 1024.0
        );
    }
    println!(
        "  growth from 100 to {episodes} episodes: {:+.1} %",
        r.growth_pct_100_to_last
    );
    Ok(ExitCode::SUCCESS)
}

fn cmd_bench_dataset(
    json: bool,
    samples: usize,
    planners: &[PlannerKind],
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let ctx = GpuContext::new(choice)?;
    // One bar a planner, started when its first sample is done.
    let bar = std::sync::Mutex::new(None::<(usize, crate::cli::progress::Progress)>);
    let r = bench_dataset(&ctx, samples, planners, &|k, p| {
        let mut bar = bar
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if bar.as_ref().is_none_or(|(i, _)| *i != k) {
            if let Some((_, old)) = bar.take() {
                old.finish_and_clear();
            }
            *bar = Some((k, crate::cli::progress_bar(samples as u64, "samples")));
        }
        if let Some((_, b)) = bar.as_ref() {
            b.set_position(p.done as u64);
        }
    });
    if let Some((_, b)) = bar
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
    {
        b.finish_and_clear();
    }
    let r = r?;
    if json {
        return print_json("dataset", &r).map(|()| ExitCode::SUCCESS);
    }
    println!(
        "dataset: {samples} samples a planner, the dataset's defaults, {} threads ({})",
        r.threads, r.adapter
    );
    for run in &r.planners {
        println!(
            "  {:<10} {:.2} episodes/s, {} images ({:.1}/s), {:.2} s; resident memory {}",
            run.planner.to_string(),
            run.episodes_per_s,
            run.images,
            run.images_per_s,
            run.seconds,
            run.rss_kb_after
                .iter()
                .map(|a| format!("{:.1} MB after {}", a.rss_kb as f64 / 1024.0, a.samples))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    match r.merge_peak_over_steady {
        Some(ratio) => println!(
            "  merging the first ({:.1} MB annotations.json): peak {:.1} MB, {ratio:.2} x the {:.1} MB before",
            r.annotations_bytes as f64 / 1e6,
            r.merge_peak_rss_kb.unwrap_or(0) as f64 / 1024.0,
            r.rss_kb_before_merge as f64 / 1024.0
        ),
        None => println!("  merge peak not measured (no /proc/self/clear_refs)"),
    }
    Ok(ExitCode::SUCCESS)
}

fn cmd_bench_profile(
    json: bool,
    planners: &[PlannerKind],
    with_frames: bool,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let ctx = GpuContext::new(choice)?;
    let r = bench_profile(&ctx, planners, with_frames)?;
    if json {
        return print_json("profile", &r).map(|()| ExitCode::SUCCESS);
    }
    println!(
        "profile: the ten paper configurations one after another on one thread ({}){}; wall seconds and share of the episodes' total",
        r.adapter,
        if with_frames { ", with run --out's frames" } else { "" }
    );
    let names = [
        "approach", "lower", "sweep", "lift", "return", "settle", "perceive", "plan", "views",
        "other",
    ];
    print!("{:<10} {:>7} {:>6}", "planner", "total s", "pushes");
    for n in names {
        print!(" {n:>13}");
    }
    println!();
    for row in &r.planners {
        let p = &row.profile;
        let mut parts: Vec<f64> = p.physics.phase_wall_s.to_vec();
        parts.extend([
            p.physics.settle_wall_s,
            p.perception_s,
            p.planning_s,
            p.views_and_quality_s,
            row.other_s,
        ]);
        print!(
            "{:<10} {:>7.2} {:>6}",
            row.planner.to_string(),
            p.total_s,
            row.pushes
        );
        for v in parts {
            print!(" {:>6.2} ({:>3.0}%)", v, 100.0 * v / p.total_s.max(1e-9));
        }
        println!();
        let steps = &p.physics.phase_steps;
        println!(
            "{:<10} physics steps: approach {}, lower {}, sweep {}, lift {}, return {}, settle {}",
            "", steps[0], steps[1], steps[2], steps[3], steps[4], p.physics.settle_steps
        );
        if let Some(sim) = &p.planner_simulations {
            let phys = &sim.push_physics;
            let w = &phys.phase_wall_s;
            let share = |v: f64| 100.0 * v / p.planning_s.max(1e-9);
            println!(
                "{:<10} of planning: {} proxy worlds settled {:.2} s ({:.0}%); {} pushes simulated: lower {:.2} s ({:.0}%), sweep {:.2} s ({:.0}%), lift {:.2} s ({:.0}%), settle {:.2} s ({:.0}%); the rest {:.2} s ({:.0}%)",
                "",
                sim.worlds,
                sim.world_settle_wall_s,
                share(sim.world_settle_wall_s),
                sim.pushes,
                w[1],
                share(w[1]),
                w[2],
                share(w[2]),
                w[3],
                share(w[3]),
                phys.settle_wall_s,
                share(phys.settle_wall_s),
                p.planning_s - sim.wall_s(),
                share(p.planning_s - sim.wall_s()),
            );
            let steps = &phys.phase_steps;
            println!(
                "{:<10} proxy steps: worlds settling {}, lower {}, sweep {}, lift {}, settle {}",
                "", sim.world_settle_steps, steps[1], steps[2], steps[3], phys.settle_steps
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
