//! The `isolate bench` commands: figures, not pass/fail.

use std::path::Path;
use std::process::ExitCode;

use anyhow::{bail, Context};

use super::{bench_scene, check_size, paper_01};
use isolate::gpu::{AdapterChoice, GpuContext};
use isolate::physics::PhysicsConfig;
use isolate::planner::PlannerKind;

pub(super) fn cmd_bench_physics(
    json: bool,
    runs: usize,
    dt: Option<f32>,
) -> anyhow::Result<ExitCode> {
    let mut config = PhysicsConfig::default();
    if let Some(dt) = dt {
        if !(dt.is_finite() && dt > 0.0 && dt <= 0.05) {
            bail!("--dt {dt}: the time step must be in (0, 0.05] seconds");
        }
        config.dt_s = dt;
    }
    let scene = paper_01()?;
    let r = isolate::bench::bench_physics(&scene, &config, runs);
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

pub(super) fn cmd_bench_planners(
    json: bool,
    suite: &[std::path::PathBuf],
    planners: &[PlannerKind],
    lost_policy: isolate::episode::LostPolicy,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let (scenes, bad) = super::commands::load_scenes(suite)?;
    if scenes.is_empty() {
        bail!("no valid scene in the suite ({bad} skipped)");
    }
    super::commands::refuse_duplicate_names(&scenes)?;
    let mut planners = planners.to_vec();
    planners.dedup();
    let specs: Vec<isolate::planner::PlannerSpec> = planners.iter().map(|&p| p.into()).collect();
    let ctx = GpuContext::new(choice)?;
    let report = isolate::report::planners::bench_planners(&ctx, &scenes, &specs, |config| {
        config.lost_policy = lost_policy;
    });
    for e in &report.failed {
        eprintln!("episode failed: {e}");
    }
    if json {
        print_json("planners", &report)?;
    } else {
        print!("{}", report.table());
    }
    Ok(if bad > 0 || !report.failed.is_empty() {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

pub(super) fn cmd_bench_render(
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
    let r = isolate::bench::bench_render(&ctx, &scene, size, runs, frames)?;
    if json {
        print_json("render", &r)?;
    } else {
        println!(
            "render: {} at {}x{} on {}: median of {} runs of {} sets: {:.0} four-view sets/s ({:.3} ms a set) [{:.0} .. {:.0}]; without the robot {:.0} sets/s ({:.3} ms); the robot costs {:.1} %; with amodal masks {:.0} sets/s (+{:.1} %)",
            r.scene, r.size_px, r.size_px, r.adapter, r.runs, r.frames_per_run, r.view_sets_per_s, r.ms_per_view_set, r.view_sets_per_s_min, r.view_sets_per_s_max,
            r.view_sets_per_s_without_robot, r.ms_per_view_set_without_robot, r.robot_cost_pct,
            r.view_sets_per_s_with_amodal, r.amodal_cost_pct
        );
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_bench_perceive(
    json: bool,
    scene: Option<&Path>,
    runs: usize,
    frames: usize,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let scene = bench_scene(scene)?;
    let ctx = GpuContext::new(choice)?;
    let r = isolate::bench::bench_perceive(&ctx, &scene, runs, frames)?;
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

pub(super) fn cmd_bench_episode(
    json: bool,
    runs: usize,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    let scene = paper_01()?;
    let ctx = GpuContext::new(choice)?;
    let r = isolate::bench::bench_episode(&ctx, &scene, runs)?;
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
    object.insert("format".into(), isolate::bench::BENCH_FORMAT.into());
    object.insert("bench".into(), bench.into());
    if let serde_json::Value::Object(fields) = serde_json::to_value(report)? {
        object.extend(fields);
    }
    println!("{}", serde_json::to_string_pretty(&object)?);
    Ok(())
}

/// A figure of `/proc/self/status` in kB (Linux), or 0 where unknown.
fn status_kb(key: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

/// Resident memory of this process in kB (Linux), or 0 where unknown.
fn rss_kb() -> u64 {
    status_kb("VmRSS:")
}

/// The peak resident memory since the process started or [`reset_peak_rss`], kB.
fn peak_rss_kb() -> u64 {
    status_kb("VmHWM:")
}

/// Starts the peak (`VmHWM`) again from the current resident memory (Linux 4.0 on).
fn reset_peak_rss() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

pub(super) fn cmd_bench_memory(
    json: bool,
    episodes: usize,
    planner: PlannerKind,
    with_files: bool,
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    use isolate::episode::EpisodeConfig;
    use isolate::fsutil::{OutputDir, Policy};
    use isolate::report::RunWriter;
    let scenes: Vec<isolate::scene::Scene> = isolate::paper_scenes()
        .into_iter()
        .map(|(name, s)| s.with_context(|| format!("embedded scene {name}")))
        .collect::<anyhow::Result<_>>()?;
    // Distinct names, as `isolate run` requires (the animations are named by them).
    let scenes: Vec<isolate::scene::Scene> = (0..episodes)
        .map(|i| {
            let mut s = scenes[i % scenes.len()].clone();
            s.name = format!("{}-{:04}", s.name, i / scenes.len());
            s
        })
        .collect();
    let ctx = GpuContext::new(choice)?;
    let jobs: Vec<(&isolate::scene::Scene, EpisodeConfig)> = scenes
        .iter()
        .map(|s| {
            let mut config = EpisodeConfig::new(planner);
            config.record_frames = with_files;
            (s, config)
        })
        .collect();
    let dir = std::env::temp_dir().join(format!("isolate-bench-memory-{}", std::process::id()));
    let out = if with_files {
        Some(OutputDir::open(
            &dir,
            "bench memory",
            Policy::Refuse,
            false,
        )?)
    } else {
        None
    };
    let writer = out
        .as_ref()
        .map(|o| RunWriter::start(o, &jobs))
        .transpose()?;
    let start_kb = rss_kb();
    let checkpoints = std::sync::Mutex::new(Vec::<(usize, u64)>::new());
    let record = |done: usize| {
        if done == 10 || done.is_multiple_of(100) || done == episodes {
            if let Ok(mut c) = checkpoints.lock() {
                c.push((done, rss_kb()));
            }
        }
    };
    let t0 = std::time::Instant::now();
    let progress = crate::cli::progress_bar(episodes as u64, "episodes");
    let (results, write_error) =
        isolate::report::run_and_record(&ctx, &jobs, writer.as_ref(), &|done| {
            progress.set_position(done as u64);
            record(done);
        });
    progress.finish_and_clear();
    let seconds = t0.elapsed().as_secs_f64();
    drop(writer);
    drop(out);
    let _ = std::fs::remove_dir_all(&dir);
    if let Some(e) = write_error {
        return Err(e.into());
    }
    let failed = results.iter().filter(|r| r.is_err()).count();
    let mut rss = checkpoints.into_inner().unwrap_or_default();
    rss.sort_unstable();
    let at = |n: usize| rss.iter().find(|(k, _)| *k == n).map_or(0, |(_, kb)| *kb);
    let (after_100, after_all) = (at(100), at(episodes));
    let growth_pct = 100.0 * (after_all as f64 - after_100 as f64) / (after_100.max(1) as f64);
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "format": isolate::bench::BENCH_FORMAT,
                "bench": "memory",
                "episodes": episodes,
                "failed": failed,
                "planner": planner,
                "files_written": with_files,
                "seconds": seconds,
                "threads": rayon::current_num_threads(),
                "adapter": ctx.summary().name,
                "rss_kb_at_start": start_kb,
                "rss_kb_after": rss.iter().map(|(n, kb)| serde_json::json!({"episodes": n, "rss_kb": kb})).collect::<Vec<_>>(),
                "growth_pct_100_to_last": growth_pct,
            }))?
        );
    } else {
        println!(
            "memory: {episodes} episodes with the {planner} planner{}, {seconds:.1} s on {} threads ({}); {failed} failed",
            if with_files { ", files written" } else { "" },
            rayon::current_num_threads(),
            ctx.summary().name
        );
        println!(
            "  resident memory at the start: {:.1} MB",
            start_kb as f64 / 1024.0
        );
        for (n, kb) in &rss {
            println!(
                "  resident memory after {n} episodes: {:.1} MB",
                *kb as f64 / 1024.0
            );
        }
        println!("  growth from 100 to {episodes} episodes: {growth_pct:+.1} %");
    }
    Ok(ExitCode::SUCCESS)
}

pub(super) fn cmd_bench_dataset(
    json: bool,
    samples: usize,
    planners: &[PlannerKind],
    choice: AdapterChoice,
) -> anyhow::Result<ExitCode> {
    use isolate::dataset::{generate, DatasetArgs};
    let ctx = GpuContext::new(choice)?;
    let mut runs = Vec::new();
    let mut merge = None;
    for (k, &planner) in planners.iter().enumerate() {
        let dir = std::env::temp_dir().join(format!(
            "isolate-bench-dataset-{}-{planner}",
            std::process::id()
        ));
        let args = DatasetArgs::new(samples, 1, planner);
        let checkpoints = std::sync::Mutex::new(Vec::<(usize, u64)>::new());
        let progress = crate::cli::progress_bar(samples as u64, "samples");
        let record = |p: isolate::dataset::Progress| {
            progress.set_position(p.done as u64);
            let done = p.done;
            if done > 0 && (done == 10 || done.is_multiple_of(100) || done == samples) {
                if let Ok(mut c) = checkpoints.lock() {
                    c.push((done, rss_kb()));
                }
            }
        };
        let result = generate(&ctx, &args, None, &dir, true, &record);
        progress.finish_and_clear();
        if k == 0 && result.is_ok() {
            // The final step again, alone, with its peak measured: a merge of the whole
            // dataset streams the same COCO files and manifest.
            let merged = dir.with_extension("merged");
            let steady_kb = rss_kb();
            let measured = reset_peak_rss();
            let r = isolate::dataset::merge(std::slice::from_ref(&dir), &merged, false);
            let peak_kb = peak_rss_kb();
            let bytes = std::fs::metadata(merged.join("annotations.json")).map_or(0, |m| m.len());
            let _ = std::fs::remove_dir_all(&merged);
            if let Err(e) = r {
                let _ = std::fs::remove_dir_all(&dir);
                return Err(e.into());
            }
            merge = Some((steady_kb, measured.then_some(peak_kb), bytes));
        }
        let _ = std::fs::remove_dir_all(&dir);
        let summary = result?;
        let mut rss = checkpoints.into_inner().unwrap_or_default();
        rss.sort_unstable();
        runs.push((planner, summary, rss));
    }
    let (steady_kb, peak_kb, annotations_bytes) = merge.unwrap_or_default();
    let merge_peak_over_steady = peak_kb.map(|p| p as f64 / steady_kb.max(1) as f64);
    let eps = |s: &isolate::dataset::GenerateSummary| s.samples as f64 / s.seconds;
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "format": isolate::bench::BENCH_FORMAT,
                "bench": "dataset",
                "samples": samples,
                "threads": rayon::current_num_threads(),
                "adapter": ctx.summary().name,
                "planners": runs.iter().map(|(planner, s, rss)| serde_json::json!({
                    "planner": planner,
                    "episodes_per_s": eps(s),
                    "images": s.images,
                    "images_per_s": s.images as f64 / s.seconds,
                    "seconds": s.seconds,
                    "rss_kb_after": rss.iter().map(|(n, kb)| serde_json::json!({"samples": n, "rss_kb": kb})).collect::<Vec<_>>(),
                })).collect::<Vec<_>>(),
                "annotations_bytes": annotations_bytes,
                "rss_kb_before_merge": steady_kb,
                "merge_peak_rss_kb": peak_kb,
                "merge_peak_over_steady": merge_peak_over_steady,
            }))?
        );
    } else {
        println!(
            "dataset: {samples} samples a planner, the dataset's defaults, {} threads ({})",
            rayon::current_num_threads(),
            ctx.summary().name
        );
        for (planner, s, rss) in &runs {
            println!(
                "  {:<10} {:.2} episodes/s, {} images ({:.1}/s), {:.2} s; resident memory {}",
                planner.to_string(),
                eps(s),
                s.images,
                s.images as f64 / s.seconds,
                s.seconds,
                rss.iter()
                    .map(|(n, kb)| format!("{:.1} MB after {n}", *kb as f64 / 1024.0))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        match merge_peak_over_steady {
            Some(ratio) => println!(
                "  merging the first ({:.1} MB annotations.json): peak {:.1} MB, {ratio:.2} x the {:.1} MB before",
                annotations_bytes as f64 / 1e6,
                peak_kb.unwrap_or(0) as f64 / 1024.0,
                steady_kb as f64 / 1024.0
            ),
            None => println!("  merge peak not measured (no /proc/self/clear_refs)"),
        }
    }
    Ok(ExitCode::SUCCESS)
}
