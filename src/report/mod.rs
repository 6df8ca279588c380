//! Reports of `isolate run`: each episode's row, the Fig. 6-like table and the JSON object;
//! with `--out`, [`files`] writes them as the run goes: each episode's `results.jsonl` line,
//! animated GIF of the top view (each push drawn over it) and final views as it finishes,
//! then `results.json`, `report.md`, bar charts like Fig. 6 (a) failure, (b) success,
//! (c) time, and a contact sheet of the final evaluation views.
//!
//! Charts use plotters with an embedded DejaVu Sans (`assets/fonts`), so no system font
//! library is needed.

use std::fmt::Write as _;
use std::path::PathBuf;

use crate::episode::EpisodeResult;
use crate::episode::{run_jobs, EpisodeConfig};
use crate::gpu::GpuContext;
use crate::metrics::{summarize, EpisodeMetrics, Summary, PUBLISHED};
use crate::planner::PlannerSpec;
use crate::scene::Scene;

mod columns;
pub mod compare;
pub mod files;
mod html;
mod pictures;
pub mod planners;
pub mod reach;

pub use files::{register_font, RunWriter, RUN_FILES};

/// The `format` of the JSON `isolate run` prints and writes (`results.json`, each line of
/// `results.jsonl`).
pub(crate) const RUN_FORMAT: &str = "isolate-run/1";

/// One episode's row in the JSON and tables.
#[derive(Clone, Debug, serde::Serialize)]
pub struct EpisodeRow {
    /// Scene name.
    pub scene: String,
    /// Planner.
    pub planner: String,
    /// The metrics, flattened into the row.
    #[serde(flatten)]
    pub metrics: EpisodeMetrics,
    /// Why it stopped.
    pub stop: crate::episode::StopReason,
    /// When the planner gave up, why (the bricks left and why each cannot be taken).
    pub(crate) gave_up_reason: Option<String>,
    /// Simulated seconds.
    pub sim_time_s: f64,
    /// Image quality before the first push.
    pub quality_before: crate::quality::Quality,
    /// Image quality after the last push.
    pub quality_after: crate::quality::Quality,
    /// Each push: start, end, target, kind, bricks touched and off; kept as compact JSON
    /// text (a tenth of the memory of a JSON tree), so a long run's rows stay small.
    pub pushes: Box<serde_json::value::RawValue>,
    /// What is suspicious about the scene (bricks thrown off while settling, ...).
    pub warnings: Vec<String>,
}

/// The JSON object of `isolate run --json` and `results.json`.
#[derive(serde::Serialize)]
pub struct RunJson<'a> {
    format: &'static str,
    episodes: &'a [EpisodeRow],
    summary: &'a [Summary],
    planners_without_episodes: &'a [String],
    warnings: Vec<RunWarning<'a>>,
    skipped_scenes: Vec<SkippedScene<'a>>,
    published: &'static [crate::metrics::Published],
    wall_time_s: f64,
    adapter: &'a str,
}

#[derive(serde::Serialize)]
struct SkippedScene<'a> {
    file: &'a str,
    error: &'a str,
}

#[derive(serde::Serialize)]
struct RunWarning<'a> {
    scene: &'a str,
    warning: &'a str,
}

/// Everything `isolate run` reports.
#[derive(Clone, Debug)]
pub struct RunReport {
    /// Per episode.
    pub rows: Vec<EpisodeRow>,
    /// Per planner that finished at least one episode.
    pub summary: Vec<Summary>,
    /// Planners asked for that finished no episode (every one failed).
    pub(crate) without_episodes: Vec<String>,
    /// Each scene's warnings, once per scene and text: `(scene, warning)`.
    pub warnings: Vec<(String, String)>,
    /// Scene files given to the run that were not run, and why: `(file, why)` (empty from
    /// [`RunReport::new`]; the caller that read the files fills it).
    pub skipped_scenes: Vec<(String, String)>,
    /// Wall seconds of the whole run.
    pub wall_time_s: f64,
    /// Adapter name.
    pub adapter: String,
}

impl EpisodeRow {
    /// The row of a finished episode (what is kept of it once its files are written).
    pub(crate) fn from_episode(e: &EpisodeResult) -> EpisodeRow {
        EpisodeRow {
            scene: e.scene.clone(),
            planner: e.planner.to_string(),
            metrics: e.metrics.clone(),
            stop: e.stop,
            gave_up_reason: e.gave_up_reason.clone(),
            sim_time_s: e.sim_time_s,
            quality_before: e.quality_before.clone(),
            quality_after: e.quality_after.clone(),
            pushes: pushes_json(e),
            warnings: e.warnings.clone(),
        }
    }
}

/// The compact JSON list of an episode's pushes.
fn pushes_json(e: &EpisodeResult) -> Box<serde_json::value::RawValue> {
    let list: Vec<serde_json::Value> = e
                .manipulations
                .iter()
                .map(|m| {
                    let motion = m.outcome.motion.as_ref();
                    serde_json::json!({
                        "order": m.order,
                        "start_m": m.planned.push.start_in_world.to_array(),
                        "end_m": m.planned.push.end_in_world.to_array(),
                        "speed_m_per_s": m.planned.push.speed_m_per_s,
                        "height_m": m.planned.push.height_m,
                        "target_m": m.planned.target_m,
                        "reason": m.planned.reason,
                        "kind": m.kind,
                        "empty": m.events.is_empty(),
                        "lost": m.events.is_lost(),
                        "accidental": m.events.interest_left,
                        "target_out_of_reach": m.events.target_out_of_reach,
                        "target_touched": m.events.target_touched,
                        "touched": m.outcome.touched,
                        "touched_by": m.outcome.touched_by(),
                        "contacts": m.outcome.contacts,
                        "left": m.outcome.left.iter().map(|l| l.brick).collect::<Vec<_>>(),
                        "removed_by_hand": m.removed_by_hand,
                        "swept_from_m": motion.map(|m| m.swept_from_m),
                        "swept_to_m": motion.map(|m| m.swept_to_m),
                        "cut_by_reach": motion.is_some_and(|m| m.cut_by_reach),
                        "refused": m.outcome.refused,
                        "joint_time_s": motion.map_or(0.0, |m| m.duration_s),
                        "phase_s": motion.map(|m| {
                            let p = m.phase_s;
                            serde_json::json!({"approach": p[0], "lower": p[1], "sweep": p[2], "lift": p[3], "return": p[4]})
                        }),
                        "robot_time_s": m.events.robot_time_s,
                    })
                })
                .collect();
    // A JSON value's text (its Display cannot fail), then as raw JSON, which that text is.
    let text = serde_json::Value::Array(list).to_string();
    serde_json::value::RawValue::from_string(text)
        .unwrap_or_else(|_| serde_json::value::RawValue::NULL.to_owned())
}

/// Runs every job (in parallel) and returns each episode's row, or why it failed, in job
/// order; with a `writer`, each episode's files are written as it finishes (the first write
/// error is returned beside the rows: the episodes go on); with a `recorder`, each
/// episode's recording is added to it (the jobs must keep their traces:
/// [`crate::episode::EnvConfig::record_trace`]). `on_done` is told how many
/// episodes have finished, after each one. The one episode runner of the program: `isolate
/// run`, the benchmarks and the Python `run` use it.
pub fn run_and_record<W: std::io::Write + Send>(
    ctx: &GpuContext,
    jobs: &[(&Scene, EpisodeConfig)],
    writer: Option<&RunWriter<'_>>,
    recorder: Option<&crate::record::RrdWriter<W>>,
    on_done: &(dyn Fn(usize) + Sync),
) -> (Vec<Result<EpisodeRow, String>>, Option<ReportError>) {
    let write_error: std::sync::Mutex<Option<ReportError>> = std::sync::Mutex::new(None);
    let keep_error = |e: ReportError| {
        let mut first = write_error
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        first.get_or_insert(e);
    };
    let done = std::sync::atomic::AtomicUsize::new(0);
    let results = run_jobs(ctx, jobs, |index, scene, config, result| {
        let planner = config.planner.name();
        let row = match result {
            Ok(e) => {
                let row = EpisodeRow::from_episode(&e);
                if let Some(w) = writer {
                    w.episode(&e, &row).unwrap_or_else(keep_error);
                }
                if let Some(r) = recorder {
                    r.add(index, &crate::record::EpisodeLog::of(&e))
                        .unwrap_or_else(|err| keep_error(err.into()));
                }
                Ok(row)
            }
            Err(e) => {
                let e = crate::error::chain_text(&e);
                if let Some(w) = writer {
                    w.failed(&scene.name, planner, &e)
                        .unwrap_or_else(keep_error);
                }
                if let Some(r) = recorder {
                    r.skip(index).unwrap_or_else(|err| keep_error(err.into()));
                }
                Err(format!("{} with {planner}: {e}", scene.name))
            }
        };
        on_done(done.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1);
        row
    });
    let write_error = write_error
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    (results, write_error)
}

/// Runs `planners` on `scenes` ([`run_and_record`], no files) and builds the report:
/// the summary per planner, the table and the JSON. Episodes that failed are left out of
/// the report and returned beside it, each with why.
pub fn run_planners(
    ctx: &GpuContext,
    scenes: &[Scene],
    planners: &[PlannerSpec],
    configure: impl Fn(&mut EpisodeConfig),
) -> (RunReport, Vec<String>) {
    let t0 = std::time::Instant::now();
    let planners = &PlannerSpec::with_unique_names(planners);
    let jobs = crate::episode::jobs(scenes, planners, configure);
    let (results, _) = run_and_record(ctx, &jobs, None, None::<&crate::record::RrdWriter>, &|_| {});
    let mut rows = Vec::new();
    let mut failed = Vec::new();
    for r in results {
        match r {
            Ok(row) => rows.push(row),
            Err(e) => failed.push(e),
        }
    }
    let names: Vec<&str> = planners.iter().map(PlannerSpec::name).collect();
    let report = RunReport::new(rows, &names, t0.elapsed().as_secs_f64(), ctx.summary().name);
    (report, failed)
}

impl RunReport {
    /// Builds the report from the rows of finished episodes (sorted here by scene, then
    /// planner).
    pub fn new(
        mut rows: Vec<EpisodeRow>,
        planners: &[impl AsRef<str>],
        wall_time_s: f64,
        adapter: String,
    ) -> RunReport {
        rows.sort_by(|a, b| a.scene.cmp(&b.scene).then(a.planner.cmp(&b.planner)));
        let without_episodes: Vec<String> = planners
            .iter()
            .map(AsRef::as_ref)
            .filter(|p| !rows.iter().any(|r| r.planner == *p))
            .map(str::to_string)
            .collect();
        let mut warnings: Vec<(String, String)> = rows
            .iter()
            .flat_map(|r| r.warnings.iter().map(|w| (r.scene.clone(), w.clone())))
            .collect();
        let mut seen = std::collections::BTreeSet::new();
        warnings.retain(|w| seen.insert(w.clone()));
        let summary = planners
            .iter()
            .map(AsRef::as_ref)
            .filter(|p| !without_episodes.iter().any(|w| w == p))
            .map(|p| {
                let ms: Vec<&EpisodeMetrics> = rows
                    .iter()
                    .filter(|r| r.planner == p)
                    .map(|r| &r.metrics)
                    .collect();
                summarize(p, &ms)
            })
            .collect();
        RunReport {
            rows,
            summary,
            without_episodes,
            warnings,
            skipped_scenes: Vec::new(),
            wall_time_s,
            adapter,
        }
    }

    /// The JSON object of `isolate run --json` (schema in the README), serialised straight
    /// from the rows (no JSON tree of the whole run is built).
    pub fn json(&self) -> RunJson<'_> {
        RunJson {
            format: RUN_FORMAT,
            episodes: &self.rows,
            summary: &self.summary,
            planners_without_episodes: &self.without_episodes,
            warnings: self
                .warnings
                .iter()
                .map(|(scene, warning)| RunWarning { scene, warning })
                .collect(),
            skipped_scenes: self
                .skipped_scenes
                .iter()
                .map(|(file, error)| SkippedScene { file, error })
                .collect(),
            published: &PUBLISHED,
            wall_time_s: self.wall_time_s,
            adapter: &self.adapter,
        }
    }

    /// The averages: each planner of ours, then the paper's published figures.
    pub(crate) fn average_lines(&self) -> Vec<columns::AverageLine> {
        self.summary
            .iter()
            .map(columns::AverageLine::ours)
            .chain(PUBLISHED.iter().map(columns::AverageLine::published))
            .collect()
    }

    /// The table like the paper's Fig. 6: per configuration and planner, then averages with
    /// the published figures beside ours.
    pub fn table(&self) -> String {
        let mut t = columns::text_table(&columns::EPISODE_COLUMNS, &self.rows);
        for r in &self.rows {
            if let Some(why) = &r.gave_up_reason {
                let _ = writeln!(t, "{} with {} gave up: {why}", r.scene, r.planner);
            }
        }
        let _ = writeln!(t, "\naverages (ours) and the paper's published figures:");
        let _ = write!(
            t,
            "{}",
            columns::text_table(&columns::AVERAGE_COLUMNS, &self.average_lines())
        );
        for p in &self.without_episodes {
            let _ = writeln!(
                t,
                "{:<31} no episode finished (each one's error is on standard error)",
                format!("{p} (ours)")
            );
        }
        let _ = writeln!(
            t,
            "\n{} episodes in {:.2} s wall time on {}",
            self.rows.len(),
            self.wall_time_s,
            self.adapter
        );
        t
    }
}

/// A file that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// The output folder refused a file.
    #[error(transparent)]
    Output(#[from] crate::fsutil::OutputError),
    /// A record could not be serialised.
    #[error(transparent)]
    Json(#[from] crate::fsutil::JsonError),
    /// Writing failed.
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Drawing or encoding an image failed.
    #[error("{}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// The cause: plotters' drawing error or the image encoder's.
        #[source]
        source: DrawError,
    },
    /// A recording failed.
    #[error(transparent)]
    Record(#[from] crate::record::RecordError),
}

/// Why a picture could not be drawn or encoded: plotters' errors are generic over the
/// drawing backend, so they are kept boxed, cause and all.
pub type DrawError = Box<dyn std::error::Error + Send + Sync + 'static>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_planner_without_episodes_is_said_so_not_averaged_as_zero() {
        let run = RunReport::new(
            Vec::new(),
            &[crate::planner::PlannerKind::Paper],
            1.0,
            "test".into(),
        );
        let table = run.table();
        assert!(
            table.contains("paper (ours)                    no episode finished"),
            "{table}"
        );
        assert!(!table.contains("-0.0") && !table.contains("0/0"), "{table}");
        let json = serde_json::to_value(run.json()).unwrap();
        assert_eq!(json["summary"].as_array().map(Vec::len), Some(0));
        assert_eq!(json["planners_without_episodes"][0], "paper");
    }
}
