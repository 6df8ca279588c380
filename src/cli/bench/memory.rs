//! `isolate bench memory` and `isolate bench dataset`: resident memory over many episodes
//! and samples, and the dataset's episodes and images per second.

use std::path::Path;
use std::sync::Mutex;

use isolate::dataset::{generate, DatasetArgs, DatasetError, GenerateSummary, Progress};
use isolate::episode::EpisodeConfig;
use isolate::fsutil::{OutputDir, OutputError, Policy};
use isolate::gpu::GpuContext;
use isolate::planner::PlannerKind;
use isolate::report::{ReportError, RunWriter};
use isolate::scene::{Scene, SceneError};

/// Why a memory or dataset benchmark could not run.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// An embedded scene failed to load.
    #[error("embedded scene {name}")]
    Scene {
        /// The scene's name.
        name: String,
        /// The cause.
        #[source]
        source: SceneError,
    },
    /// The temporary output folder refused.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// The run's files could not be written.
    #[error(transparent)]
    Report(#[from] ReportError),
    /// Generating or merging the dataset failed.
    #[error(transparent)]
    Dataset(#[from] DatasetError),
    /// An episode failed.
    #[error(transparent)]
    Episode(#[from] isolate::episode::EpisodeError),
    /// The benchmark's own thread pool could not be made.
    #[error("making the benchmark's thread pool")]
    ThreadPool(#[from] rayon::ThreadPoolBuildError),
}

/// Resident memory after so many episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct RssAfterEpisodes {
    /// Episodes done.
    pub episodes: usize,
    /// Resident memory, kB.
    pub rss_kb: u64,
}

/// Resident memory after so many samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct RssAfterSamples {
    /// Samples done.
    pub samples: usize,
    /// Resident memory, kB.
    pub rss_kb: u64,
}

/// Figures from `isolate bench memory`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MemoryBenchReport {
    /// Episodes run.
    pub episodes: usize,
    /// Of those, failed.
    pub failed: usize,
    /// Their planner.
    pub planner: PlannerKind,
    /// Whether the run's files were written.
    pub(crate) files_written: bool,
    /// Wall seconds.
    pub seconds: f64,
    /// Worker threads.
    pub threads: usize,
    /// Adapter name.
    pub adapter: String,
    /// Resident memory before the first episode, kB.
    pub rss_kb_at_start: u64,
    /// Resident memory after 10, every 100 and all the episodes.
    pub rss_kb_after: Vec<RssAfterEpisodes>,
    /// Growth from 100 episodes to the last, percent.
    pub growth_pct_100_to_last: f64,
}

/// One planner's run of `isolate bench dataset`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DatasetPlannerRun {
    /// The planner of the episodes.
    pub planner: PlannerKind,
    /// Samples (one episode each) per wall second.
    pub episodes_per_s: f64,
    /// Images written.
    pub images: usize,
    /// Images per wall second.
    pub images_per_s: f64,
    /// Wall seconds.
    pub seconds: f64,
    /// Resident memory after 10, every 100 and all the samples.
    pub rss_kb_after: Vec<RssAfterSamples>,
}

/// Figures from `isolate bench dataset`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DatasetBenchReport {
    /// Samples a planner.
    pub samples: usize,
    /// Worker threads.
    pub threads: usize,
    /// Adapter name.
    pub adapter: String,
    /// Each planner in turn.
    pub planners: Vec<DatasetPlannerRun>,
    /// Size of the first dataset's merged `annotations.json`, bytes.
    pub annotations_bytes: u64,
    /// Resident memory before that merge, kB.
    pub rss_kb_before_merge: u64,
    /// The merge's peak resident memory, kB (None where it cannot be measured).
    pub merge_peak_rss_kb: Option<u64>,
    /// That peak over the memory before it.
    pub merge_peak_over_steady: Option<f64>,
}

/// The ten embedded paper configurations.
pub(super) fn paper_scenes() -> Result<Vec<Scene>, BenchError> {
    isolate::paper_scenes()
        .into_iter()
        .map(|(name, s)| {
            s.map_err(|source| BenchError::Scene {
                name: name.to_string(),
                source,
            })
        })
        .collect()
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
pub(crate) fn rss_kb() -> u64 {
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

/// Whether resident memory is noted after `done` of `total`: after 10, every 100 and the
/// last.
fn checkpoint(done: usize, total: usize) -> bool {
    done > 0 && (done == 10 || done.is_multiple_of(100) || done == total)
}

/// Runs `episodes` episodes of `planner` (the ten paper configurations over and over,
/// renamed so that every name is distinct, as `isolate run` requires) as `isolate run`
/// does, with its files written into a temporary folder when `with_files`, noting the
/// resident memory along the way; `on_progress` is told the episodes done.
pub fn bench_memory(
    ctx: &GpuContext,
    episodes: usize,
    planner: PlannerKind,
    with_files: bool,
    on_progress: &(dyn Fn(usize) + Sync),
) -> Result<MemoryBenchReport, BenchError> {
    let paper = paper_scenes()?;
    let scenes: Vec<Scene> = (0..episodes)
        .map(|i| {
            let mut s = paper[i % paper.len()].clone();
            s.name = format!("{}-{:04}", s.name, i / paper.len());
            s
        })
        .collect();
    let jobs: Vec<(&Scene, EpisodeConfig)> = scenes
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
    let checkpoints = Mutex::new(Vec::<RssAfterEpisodes>::new());
    let t0 = std::time::Instant::now();
    let (results, write_error) = isolate::report::run_and_record(
        ctx,
        &jobs,
        writer.as_ref(),
        None::<&isolate::record::RrdWriter>,
        &|done| {
            on_progress(done);
            if checkpoint(done, episodes) {
                if let Ok(mut c) = checkpoints.lock() {
                    c.push(RssAfterEpisodes {
                        episodes: done,
                        rss_kb: rss_kb(),
                    });
                }
            }
        },
    );
    let seconds = t0.elapsed().as_secs_f64();
    drop(writer);
    drop(out);
    let _ = std::fs::remove_dir_all(&dir);
    if let Some(e) = write_error {
        return Err(e.into());
    }
    let mut rss = checkpoints.into_inner().unwrap_or_default();
    rss.sort_unstable_by_key(|r| r.episodes);
    let at = |n: usize| rss.iter().find(|r| r.episodes == n).map_or(0, |r| r.rss_kb);
    let (after_100, after_all) = (at(100), at(episodes));
    Ok(MemoryBenchReport {
        episodes,
        failed: results.iter().filter(|r| r.is_err()).count(),
        planner,
        files_written: with_files,
        seconds,
        threads: rayon::current_num_threads(),
        adapter: ctx.summary().name,
        rss_kb_at_start: start_kb,
        growth_pct_100_to_last: 100.0 * (after_all as f64 - after_100 as f64)
            / (after_100.max(1) as f64),
        rss_kb_after: rss,
    })
}

/// Generates `samples` samples with the dataset's defaults once for each planner in turn
/// (into temporary folders, removed after), noting the resident memory along the way, and
/// merges the first alone with its peak memory measured (a merge streams the same COCO
/// files and manifest as the final step); `on_progress` is told the planner's index and
/// its progress.
pub fn bench_dataset(
    ctx: &GpuContext,
    samples: usize,
    planners: &[PlannerKind],
    on_progress: &(dyn Fn(usize, Progress) + Sync),
) -> Result<DatasetBenchReport, BenchError> {
    let mut runs = Vec::new();
    let mut merge = None;
    for (k, &planner) in planners.iter().enumerate() {
        let dir = std::env::temp_dir().join(format!(
            "isolate-bench-dataset-{}-{planner}",
            std::process::id()
        ));
        let args = DatasetArgs::new(samples, 1, planner);
        let checkpoints = Mutex::new(Vec::<RssAfterSamples>::new());
        let record = |p: Progress| {
            on_progress(k, p);
            if checkpoint(p.done, samples) {
                if let Ok(mut c) = checkpoints.lock() {
                    c.push(RssAfterSamples {
                        samples: p.done,
                        rss_kb: rss_kb(),
                    });
                }
            }
        };
        let result = generate(ctx, &args, None, &dir, true, &record);
        if k == 0 && result.is_ok() {
            let measured = measure_merge(&dir);
            if measured.is_err() {
                let _ = std::fs::remove_dir_all(&dir);
            }
            merge = Some(measured?);
        }
        let _ = std::fs::remove_dir_all(&dir);
        let summary: GenerateSummary = result?;
        let mut rss = checkpoints.into_inner().unwrap_or_default();
        rss.sort_unstable_by_key(|r| r.samples);
        runs.push(DatasetPlannerRun {
            planner,
            episodes_per_s: summary.samples as f64 / summary.seconds,
            images: summary.images,
            images_per_s: summary.images as f64 / summary.seconds,
            seconds: summary.seconds,
            rss_kb_after: rss,
        });
    }
    let (steady_kb, peak_kb, annotations_bytes) = merge.unwrap_or_default();
    Ok(DatasetBenchReport {
        samples,
        threads: rayon::current_num_threads(),
        adapter: ctx.summary().name,
        planners: runs,
        annotations_bytes,
        rss_kb_before_merge: steady_kb,
        merge_peak_rss_kb: peak_kb,
        merge_peak_over_steady: peak_kb.map(|p| p as f64 / steady_kb.max(1) as f64),
    })
}

/// Merges the dataset in `dir` alone into a folder beside it (removed after): the
/// resident memory before, the merge's peak (None where it cannot be measured) and the
/// merged `annotations.json`'s size.
fn measure_merge(dir: &Path) -> Result<(u64, Option<u64>, u64), BenchError> {
    let merged = dir.with_extension("merged");
    let steady_kb = rss_kb();
    let measured = reset_peak_rss();
    let r = isolate::dataset::merge(&[dir.to_path_buf()], &merged, false);
    let peak_kb = peak_rss_kb();
    let bytes = std::fs::metadata(merged.join("annotations.json")).map_or(0, |m| m.len());
    let _ = std::fs::remove_dir_all(&merged);
    r?;
    Ok((steady_kb, measured.then_some(peak_kb), bytes))
}
