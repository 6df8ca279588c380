//! The files of `isolate run --out`, written as the run goes: each episode's line in
//! `results.jsonl`, its animation and its final views as soon as it finishes, so that a
//! crash, a full disk or Ctrl-C keeps what was done; the charts, the contact sheet,
//! `report.md` and `results.json` at the end, each atomically.

use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use image::RgbImage;
use plotters::prelude::*;

use super::pictures::{push_picture, SHEET_MAX_EPISODES};
use super::{columns, pictures, EpisodeRow, ReportError, RunReport};
use crate::episode::EpisodeResult;
use crate::fsutil::OutputDir;
use crate::metrics::{EpisodeMetrics, PUBLISHED};

/// The file names `isolate run --out` writes at the top of its folder.
pub const RUN_FILES: [&str; 9] = [
    "results.jsonl",
    "episodes",
    "failure.png",
    "success.png",
    "time.png",
    "final-views.png",
    "report.md",
    "report.html",
    "results.json",
];

fn encode_error(path: &Path, source: impl Into<super::DrawError>) -> ReportError {
    ReportError::Encode {
        path: path.to_path_buf(),
        source: source.into(),
    }
}

fn png_bytes(img: &RgbImage, path: &Path) -> Result<Vec<u8>, ReportError> {
    crate::render::files::encode(img.clone()).map_err(|e| encode_error(path, e))
}

/// An episode by scene and planner name.
type EpisodeKey = (String, String);

/// Writes a run's files into an output folder while the run goes.
pub struct RunWriter<'a> {
    out: &'a OutputDir,
    /// `results.jsonl`, appended to line by line (None after a write failed).
    lines: Mutex<Option<std::fs::File>>,
    /// The episodes the contact sheet shows, and their final views (as PNG, a fortieth of
    /// the pixels' memory) once they finish.
    sheet: Mutex<Vec<(EpisodeKey, Option<Vec<u8>>)>>,
    /// The episodes whose animation was written.
    animated: Mutex<BTreeSet<EpisodeKey>>,
}

impl<'a> RunWriter<'a> {
    /// Starts a run's files in `out`: creates `results.jsonl` and `episodes/` at once (so an
    /// unwritable folder stops the run before its work); `jobs` are the run's episodes,
    /// whose (scene, planner) pairs the contact sheet's are chosen from.
    pub fn start(
        out: &'a OutputDir,
        jobs: &[(&crate::scene::Scene, crate::episode::EpisodeConfig)],
    ) -> Result<RunWriter<'a>, ReportError> {
        out.check_free(&RUN_FILES)?;
        out.create_dir(Path::new("episodes"))?;
        let path = out.prepare(Path::new("results.jsonl"))?;
        let file = std::fs::File::create_new(&path).map_err(|source| ReportError::Io {
            path: path.clone(),
            source,
        })?;
        let mut keys: Vec<EpisodeKey> = jobs
            .iter()
            .map(|(s, c)| (s.name.clone(), c.planner.name().to_string()))
            .collect();
        keys.sort();
        keys.dedup();
        keys.truncate(SHEET_MAX_EPISODES);
        Ok(RunWriter {
            out,
            lines: Mutex::new(Some(file)),
            sheet: Mutex::new(keys.into_iter().map(|k| (k, None)).collect()),
            animated: Mutex::new(BTreeSet::new()),
        })
    }

    fn append_line(&self, value: &serde_json::Value) -> Result<(), ReportError> {
        let path = self.out.path().join("results.jsonl");
        let mut guard = self
            .lines
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let Some(file) = guard.as_mut() else {
            return Ok(());
        };
        let line = crate::fsutil::json::line("a line of results.jsonl", value)?;
        let written = file.write_all(&line).and_then(|()| file.sync_data());
        if let Err(source) = written {
            *guard = None;
            return Err(ReportError::Io { path, source });
        }
        Ok(())
    }

    /// Records a finished episode: its line in `results.jsonl`, its animation and its
    /// final views (`row` is [`EpisodeRow::from_episode`] of it).
    pub(crate) fn episode(&self, e: &EpisodeResult, row: &EpisodeRow) -> Result<(), ReportError> {
        let mut line = serde_json::Map::new();
        line.insert("format".into(), super::RUN_FORMAT.into());
        if let Ok(serde_json::Value::Object(fields)) = serde_json::to_value(row) {
            line.extend(fields);
        }
        let stem = format!("{}-{}", e.scene, e.planner);
        if !e.frames.is_empty() {
            let rel = PathBuf::from("episodes").join(format!("{stem}.gif"));
            let bytes = pictures::episode_gif(e).map_err(|m| encode_error(&rel, m))?;
            self.out.write(&rel, &bytes)?;
            if let Some(crop) = pictures::TopCrop::of(e, 2) {
                for (k, (rgba, plan)) in e.frames.iter().enumerate() {
                    if plan.is_none() {
                        continue;
                    }
                    let rel = PathBuf::from("episodes").join(push_picture(&stem, k + 1));
                    let png = crate::render::files::encode(crop.frame(rgba, plan.as_ref()))
                        .map_err(|m| encode_error(&rel, m))?;
                    self.out.write(&rel, &png)?;
                }
            }
            self.animated
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
                .insert((e.scene.clone(), e.planner.to_string()));
        }
        let rel = PathBuf::from("episodes").join(format!("{stem}-final.png"));
        let views = png_bytes(&pictures::strip(&e.final_views, 2), &rel)?;
        self.out.write(&rel, &views)?;
        let key = (e.scene.clone(), e.planner.to_string());
        let mut sheet = self
            .sheet
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(slot) = sheet.iter_mut().find(|(k, _)| *k == key) {
            slot.1 = Some(views);
        }
        drop(sheet);
        // Last: a line in results.jsonl means the episode's files are all written.
        self.append_line(&serde_json::Value::Object(line))
    }

    /// Records an episode that failed, with why, in `results.jsonl`.
    pub(crate) fn failed(
        &self,
        scene: &str,
        planner: &str,
        error: &str,
    ) -> Result<(), ReportError> {
        self.append_line(&serde_json::json!({
            "format": super::RUN_FORMAT,
            "scene": scene,
            "planner": planner,
            "error": error,
        }))
    }

    /// Writes the charts, the contact sheet, `report.md`, `report.html` and `results.json`.
    pub fn finish(self, run: &RunReport) -> Result<Vec<PathBuf>, ReportError> {
        let out = self.out;
        let mut written = Vec::new();
        let font_ok = register_font();
        for (name, title, value, published) in [
            (
                "failure.png",
                "(a) failure %",
                0usize,
                PUBLISHED[0].failure_pct,
            ),
            ("success.png", "(b) success %", 1, PUBLISHED[0].success_pct),
            (
                "time.png",
                "(c) robot time, minutes",
                2,
                PUBLISHED[0].minutes,
            ),
        ] {
            let rel = Path::new(name);
            let img = bar_chart(run, title, value, published, font_ok)
                .map_err(|m| encode_error(rel, m))?;
            written.push(out.write(rel, &png_bytes(&img, rel)?)?);
        }
        let sheet = self
            .sheet
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let rel = Path::new("final-views.png");
        let mut rows = Vec::new();
        for ((scene, planner), png) in sheet {
            let Some(png) = png else { continue };
            let img = image::load_from_memory(&png).map_err(|e| encode_error(rel, e))?;
            rows.push((scene, planner, img.to_rgb8()));
        }
        let img = pictures::contact_sheet(&rows, font_ok).map_err(|m| encode_error(rel, m))?;
        written.push(out.write(rel, &png_bytes(&img, rel)?)?);
        let animated = self
            .animated
            .into_inner()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let rel = Path::new("report.md");
        written.push(out.write(rel, report_markdown(run, &animated).as_bytes())?);
        let rel = Path::new("report.html");
        written.push(out.write(rel, super::html::report_html(run, &animated).as_bytes())?);
        let (path, mut file) = out.create(Path::new("results.json"))?;
        let io = |source: std::io::Error| ReportError::Io {
            path: path.clone(),
            source,
        };
        serde_json::to_writer_pretty(&mut file, &run.json())
            .map_err(std::io::Error::from)
            .map_err(io)?;
        file.write_all(b"\n").map_err(io)?;
        file.commit().map_err(io)?;
        written.push(path);
        Ok(written)
    }
}

/// DejaVu Sans, embedded so that charts need no system font library.
const FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the embedded font as plotters' "sans-serif"; false if it could not be (charts
/// are then drawn without text).
pub fn register_font() -> bool {
    plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
}

const PLANNER_COLOURS: [RGBColor; 3] = [
    RGBColor(214, 96, 77),
    RGBColor(120, 120, 120),
    RGBColor(67, 147, 195),
];

fn bar_chart(
    run: &RunReport,
    title: &str,
    which: usize,
    published: f64,
    text: bool,
) -> Result<RgbImage, super::DrawError> {
    let (w, h) = (960u32, 420u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let mut scenes: Vec<String> = run.rows.iter().map(|r| r.scene.clone()).collect();
    scenes.dedup();
    let planners: Vec<String> = run.summary.iter().map(|s| s.planner.clone()).collect();
    let value = |m: &EpisodeMetrics| match which {
        0 => m.failure_pct,
        1 => m.success_pct,
        _ => m.robot_time_s / 60.0,
    };
    let max = run
        .rows
        .iter()
        .map(|r| value(&r.metrics))
        .fold(published, f64::max)
        .max(1.0)
        * 1.35;
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let n = scenes.len().max(1);
        let mut builder = ChartBuilder::on(&root);
        builder
            .margin(12)
            .x_label_area_size(if text { 40 } else { 5 })
            .y_label_area_size(if text { 50 } else { 5 });
        if text {
            builder.caption(
                format!("{title}: per configuration and planner; dashed = paper's average"),
                ("sans-serif", 18),
            );
        }
        let mut chart = builder.build_cartesian_2d(0f64..n as f64, 0f64..max)?;
        if text {
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .label_style(("sans-serif", 13))
                .draw()?;
        }
        let k = planners.len().max(1) as f64;
        for (pi, planner) in planners.iter().enumerate() {
            let colour = PLANNER_COLOURS[pi % PLANNER_COLOURS.len()];
            let bars = scenes.iter().enumerate().filter_map(|(si, scene)| {
                let r = run
                    .rows
                    .iter()
                    .find(|r| &r.scene == scene && &r.planner == planner)?;
                let x0 = si as f64 + 0.1 + 0.8 * pi as f64 / k;
                let x1 = x0 + 0.8 / k;
                Some(Rectangle::new(
                    [(x0, 0.0), (x1, value(&r.metrics))],
                    colour.filled(),
                ))
            });
            let series = chart.draw_series(bars)?;
            if text {
                series.label(planner.clone()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                });
            }
        }
        chart.draw_series(DashedLineSeries::new(
            vec![(0.0, published), (n as f64, published)],
            6,
            4,
            BLACK.stroke_width(2),
        ))?;
        if text {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()?;
        }
        if text {
            // Configuration names under the centre of each group of bars.
            for (i, name) in scenes.iter().enumerate() {
                let (px, py) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
                let label = name.trim_start_matches("paper-").to_string();
                root.draw(&Text::new(label, (px - 8, py + 8), ("sans-serif", 14)))?;
            }
        }
        root.present()?;
    }
    RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| super::DrawError::from("the chart buffer has the wrong size"))
}

fn report_markdown(run: &RunReport, animated: &BTreeSet<EpisodeKey>) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Isolation run\n");
    let _ = writeln!(
        md,
        "{} episodes, {:.2} s wall time, adapter {}.\n",
        run.rows.len(),
        run.wall_time_s,
        run.adapter
    );
    if !run.warnings.is_empty() {
        let _ = writeln!(md, "## Warnings\n");
        for (scene, warning) in &run.warnings {
            let _ = writeln!(md, "- {scene}: {warning}");
        }
        let _ = writeln!(md);
    }
    if !run.skipped_scenes.is_empty() {
        let _ = writeln!(md, "## Skipped scenes (not run)\n");
        for (file, why) in &run.skipped_scenes {
            let _ = writeln!(md, "- `{file}`: {why}");
        }
        let _ = writeln!(md);
    }
    if !run.without_episodes.is_empty() {
        let _ = writeln!(
            md,
            "No episode of {} finished; their errors were printed on standard error and are in `results.jsonl`.\n",
            run.without_episodes.join(", ")
        );
    }
    let _ = writeln!(md, "## Averages\n");
    let _ = write!(
        md,
        "{}",
        columns::markdown_table(&columns::AVERAGE_COLUMNS, &run.average_lines(), None)
    );
    let _ = writeln!(md, "\nThe paper's naive and Gupta et al. figures are for sorting, not isolation (its section 5).\n");
    let _ = writeln!(
        md,
        "![failure](failure.png)\n\n![success](success.png)\n\n![time](time.png)\n"
    );
    let _ = writeln!(md, "## Episodes\n");
    let animation = |r: &EpisodeRow| {
        if animated.contains(&(r.scene.clone(), r.planner.clone())) {
            format!("[gif](episodes/{}-{}.gif)", r.scene, r.planner)
        } else {
            String::new()
        }
    };
    let _ = write!(
        md,
        "{}",
        columns::markdown_table(
            &columns::EPISODE_COLUMNS,
            &run.rows,
            Some(("animation", &animation))
        )
    );
    let _ = writeln!(md, "\n## Image quality of the object of interest\n");
    let _ = writeln!(md, "score = visibility x (1 - clutter), per camera; the episode's quality is the mean over eval-1..3.\n");
    let _ = writeln!(md, "| scene | planner | before | after | top after | eval-1 after | eval-2 after | eval-3 after |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    for r in &run.rows {
        let cams: Vec<String> = r
            .quality_after
            .cameras
            .iter()
            .map(|c| {
                format!(
                    "{:.2} (vis {:.2}, clutter {:.2}{})",
                    c.score,
                    c.visibility,
                    c.clutter,
                    if c.in_view { "" } else { ", out of view" }
                )
            })
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {:.3} | {:.3} | {} |",
            r.scene,
            r.planner,
            r.quality_before.score,
            r.quality_after.score,
            cams.join(" | ")
        );
    }
    let _ = writeln!(
        md,
        "\n## Final views\n\nOne row per episode in the order above (scene, then planner), the first {SHEET_MAX_EPISODES} of them; columns top, eval-1, eval-2, eval-3. Every episode's are in `episodes/<scene>-<planner>-final.png`.\n\n![final views](final-views.png)"
    );
    md
}
