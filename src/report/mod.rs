//! Reports of `isolate run`: the Fig. 6-like table, the JSON object, and with `--out` the
//! files: `results.json`, `report.md`, bar charts like Fig. 6 (a) failure, (b) success,
//! (c) time, an animated GIF of the top view per episode with each push drawn over it,
//! and a contact sheet of the final evaluation views.
//!
//! Charts use plotters with an embedded DejaVu Sans (`assets/fonts`), so no system font
//! library is needed.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use image::{Rgb, RgbImage};
use plotters::prelude::*;

use crate::episode::EpisodeResult;
use crate::metrics::{summarize, EpisodeMetrics, Summary, PUBLISHED};
use crate::planner::PlannerKind;
use crate::render::Camera;

pub mod reach;

/// A progress bar on stderr when it is a terminal; hidden otherwise.
pub fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template(&format!(
        "{{bar:40}} {{pos}}/{{len}} {what} {{per_sec}} eta {{eta}}"
    ))
    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar
}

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
    /// Simulated seconds.
    pub sim_time_s: f64,
    /// Image quality before the first push.
    pub quality_before: crate::quality::Quality,
    /// Image quality after the last push.
    pub quality_after: crate::quality::Quality,
    /// Each push: start, end, target, kind, bricks touched and off.
    pub pushes: Vec<serde_json::Value>,
}

/// Everything `isolate run` reports.
#[derive(Clone, Debug)]
pub struct RunReport {
    /// Per episode.
    pub rows: Vec<EpisodeRow>,
    /// Per planner.
    pub summary: Vec<Summary>,
    /// Wall seconds of the whole run.
    pub wall_time_s: f64,
    /// Adapter name.
    pub adapter: String,
}

impl RunReport {
    /// Builds the report from finished episodes.
    pub fn new(
        episodes: &[EpisodeResult],
        planners: &[PlannerKind],
        wall_time_s: f64,
        adapter: String,
    ) -> RunReport {
        let mut rows: Vec<EpisodeRow> = episodes
            .iter()
            .map(|e| EpisodeRow {
                scene: e.scene.clone(),
                planner: e.planner.to_string(),
                metrics: e.metrics.clone(),
                stop: e.stop,
                sim_time_s: e.sim_time_s,
                quality_before: e.quality_before.clone(),
                quality_after: e.quality_after.clone(),
                pushes: e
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
                    .collect(),
            })
            .collect();
        rows.sort_by(|a, b| a.scene.cmp(&b.scene).then(a.planner.cmp(&b.planner)));
        let summary = planners
            .iter()
            .map(|p| {
                let ms: Vec<&EpisodeMetrics> = episodes
                    .iter()
                    .filter(|e| e.planner == *p)
                    .map(|e| &e.metrics)
                    .collect();
                summarize(p.as_str(), &ms)
            })
            .collect();
        RunReport {
            rows,
            summary,
            wall_time_s,
            adapter,
        }
    }

    /// The JSON object of `isolate run --json` (schema in the README).
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "episodes": self.rows,
            "summary": self.summary,
            "published": PUBLISHED,
            "wall_time_s": self.wall_time_s,
            "adapter": self.adapter,
        })
    }

    /// The table like the paper's Fig. 6: per configuration and planner, then averages with
    /// the published figures beside ours.
    pub fn table(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "{:<14} {:<10} {:>6} {:>6} {:>5} {:>5} {:>6} {:>9} {:>9} {:>8} {:>7} {:>8} {:>9} {:>9} {:>9}",
            "scene",
            "planner",
            "pushes",
            "empty",
            "lost",
            "accid",
            "missed",
            "failure%",
            "success%",
            "manip/o",
            "s/push",
            "robot m",
            "isolated",
            "q before",
            "q after"
        );
        for r in &self.rows {
            let m = &r.metrics;
            let _ = writeln!(
                t,
                "{:<14} {:<10} {:>6} {:>6} {:>5} {:>5} {:>6} {:>9.1} {:>9.1} {:>8.2} {:>7.2} {:>8.2} {:>9} {:>9.3} {:>9.3}",
                r.scene,
                r.planner,
                m.manipulations,
                m.empty,
                m.lost,
                m.accidental,
                m.missed,
                m.failure_pct,
                m.success_pct,
                m.manipulations_per_object,
                m.seconds_per_manipulation,
                m.robot_time_s / 60.0,
                if m.isolated { "yes" } else { "NO" },
                r.quality_before.score,
                r.quality_after.score
            );
        }
        let _ = writeln!(t, "\naverages (ours) and the paper's published figures:");
        let _ = writeln!(
            t,
            "{:<22} {:>9} {:>9} {:>8} {:>7} {:>9} {:>9}",
            "method", "failure%", "success%", "manip/o", "s/push", "minutes", "isolated"
        );
        for s in &self.summary {
            let _ = writeln!(
                t,
                "{:<22} {:>9.2} {:>9.2} {:>8.2} {:>7.2} {:>9.2} {:>6}/{:<2}",
                format!("{} (ours)", s.planner),
                s.failure_pct,
                s.success_pct,
                s.manipulations_per_object,
                s.seconds_per_manipulation,
                s.robot_time_s / 60.0,
                s.isolated_count,
                s.episodes
            );
        }
        for p in PUBLISHED {
            let _ = writeln!(
                t,
                "{:<22} {:>9.2} {:>9.2} {:>8.2} {:>7.2} {:>9.2} {:>9}",
                p.method,
                p.failure_pct,
                p.success_pct,
                p.manipulations_per_object,
                p.seconds_per_manipulation,
                p.minutes,
                "-"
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
    /// Writing failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// Encoding an image failed.
    #[error("{}: {message}", path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    crate::fsutil::write_atomic(path, bytes).map_err(|source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn png_bytes(img: &RgbImage, path: &Path) -> Result<Vec<u8>, ReportError> {
    crate::render::files::encode(img.clone()).map_err(|e| ReportError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Writes every report file into `out` (created if missing); `results.json` last.
pub fn write_all(
    out: &Path,
    run: &RunReport,
    episodes: &[EpisodeResult],
) -> Result<Vec<PathBuf>, ReportError> {
    std::fs::create_dir_all(out.join("episodes")).map_err(|source| ReportError::Io {
        path: out.to_path_buf(),
        source,
    })?;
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
        let path = out.join(name);
        let img = bar_chart(run, title, value, published, font_ok).map_err(|message| {
            ReportError::Encode {
                path: path.clone(),
                message,
            }
        })?;
        write(&path, &png_bytes(&img, &path)?)?;
        written.push(path);
    }
    for e in episodes {
        if e.frames.is_empty() {
            continue;
        }
        let path = out
            .join("episodes")
            .join(format!("{}-{}.gif", e.scene, e.planner));
        let camera = &e.initial_views.views[0].camera;
        let bytes = episode_gif(e, camera).map_err(|message| ReportError::Encode {
            path: path.clone(),
            message,
        })?;
        write(&path, &bytes)?;
        written.push(path);
    }
    let sheet_path = out.join("final-views.png");
    let sheet = contact_sheet(episodes);
    write(&sheet_path, &png_bytes(&sheet, &sheet_path)?)?;
    written.push(sheet_path);
    let md_path = out.join("report.md");
    write(&md_path, report_markdown(run, episodes).as_bytes())?;
    written.push(md_path);
    let json_path = out.join("results.json");
    let text = serde_json::to_string_pretty(&run.json()).unwrap_or_default() + "\n";
    write(&json_path, text.as_bytes())?;
    written.push(json_path);
    Ok(written)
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
) -> Result<RgbImage, String> {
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
        root.fill(&WHITE).map_err(|e| e.to_string())?;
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
        let mut chart = builder
            .build_cartesian_2d(0f64..n as f64, 0f64..max)
            .map_err(|e| e.to_string())?;
        if text {
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(0)
                .label_style(("sans-serif", 13))
                .draw()
                .map_err(|e| e.to_string())?;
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
            let series = chart.draw_series(bars).map_err(|e| e.to_string())?;
            if text {
                series.label(planner.clone()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 10, y + 5)], colour.filled())
                });
            }
        }
        chart
            .draw_series(DashedLineSeries::new(
                vec![(0.0, published), (n as f64, published)],
                6,
                4,
                BLACK.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?;
        if text {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(|e| e.to_string())?;
        }
        if text {
            // Configuration names under the centre of each group of bars.
            for (i, name) in scenes.iter().enumerate() {
                let (px, py) = chart.backend_coord(&(i as f64 + 0.5, 0.0));
                let label = name.trim_start_matches("paper-").to_string();
                root.draw(&Text::new(label, (px - 8, py + 8), ("sans-serif", 14)))
                    .map_err(|e| e.to_string())?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| "chart buffer size".to_string())
}

/// Draws a line from `a` to `b` (pixels) on an RGBA frame.
fn line(frame: &mut image::RgbaImage, a: glam::Vec2, b: glam::Vec2, c: [u8; 4]) {
    let n = (a.distance(b).ceil() as usize).max(1);
    for i in 0..=n {
        let p = a.lerp(b, i as f32 / n as f32);
        for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
            let (x, y) = (p.x as i64 + dx, p.y as i64 + dy);
            if x >= 0 && y >= 0 && (x as u32) < frame.width() && (y as u32) < frame.height() {
                frame.put_pixel(x as u32, y as u32, image::Rgba(c));
            }
        }
    }
}

/// The top view before each push, scaled 3x, with the planned push drawn as a red arrow
/// (start dot, line to the end); the last frame is the final state.
/// The animated top view of an episode, cropped to the rows that show the effective
/// workspace (the square view reaches well past its far border), 3 x, each push drawn as a
/// red arrow from a yellow start.
fn episode_gif(e: &EpisodeResult, camera: &Camera) -> Result<Vec<u8>, String> {
    let scale = 3u32;
    let s = camera.width_px;
    let ws = e.workspace;
    let far = glam::Vec3::new(ws.centre_m()[0] as f32, ws.y_m[1] as f32 + 0.02, 0.0);
    let row0 = camera
        .project(far)
        .map_or(0, |uv| (uv.y.floor().max(0.0) as u32).min(s - 1));
    let rows = s - row0;
    let mut bytes = Vec::new();
    {
        let mut encoder = image::codecs::gif::GifEncoder::new_with_speed(&mut bytes, 10);
        encoder
            .set_repeat(image::codecs::gif::Repeat::Infinite)
            .map_err(|e| e.to_string())?;
        for (rgba, plan) in &e.frames {
            let mut frame = image::RgbaImage::from_fn(s * scale, rows * scale, |x, y| {
                let i = (((row0 + y / scale) * s + x / scale) * 4) as usize;
                image::Rgba([rgba[i], rgba[i + 1], rgba[i + 2], 255])
            });
            if let Some(plan) = plan {
                let to_px = |p: glam::Vec2| {
                    camera
                        .project(p.extend(0.0))
                        .map(|uv| (uv - glam::Vec2::new(0.0, row0 as f32)) * scale as f32)
                        .unwrap_or(glam::Vec2::ZERO)
                };
                let (a, b) = (
                    to_px(plan.push.start_in_world),
                    to_px(plan.push.end_in_world),
                );
                line(&mut frame, a, b, [230, 30, 30, 255]);
                let dir = (b - a).normalize_or_zero();
                let side = glam::Vec2::new(-dir.y, dir.x);
                line(
                    &mut frame,
                    b,
                    b - dir * 12.0 + side * 7.0,
                    [230, 30, 30, 255],
                );
                line(
                    &mut frame,
                    b,
                    b - dir * 12.0 - side * 7.0,
                    [230, 30, 30, 255],
                );
                for r in 0..4 {
                    line(
                        &mut frame,
                        a - glam::Vec2::splat(r as f32),
                        a + glam::Vec2::splat(r as f32),
                        [255, 255, 0, 255],
                    );
                }
            }
            let delay =
                image::Delay::from_numer_denom_ms(if plan.is_some() { 700 } else { 1500 }, 1);
            encoder
                .encode_frame(image::Frame::from_parts(frame, 0, 0, delay))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(bytes)
}

/// A grid: one row per episode, its four final views side by side.
fn contact_sheet(episodes: &[EpisodeResult]) -> RgbImage {
    let mut sorted: Vec<&EpisodeResult> = episodes.iter().collect();
    sorted.sort_by(|a, b| a.scene.cmp(&b.scene).then(a.planner.cmp(&b.planner)));
    let s = sorted
        .first()
        .map_or(128, |e| e.final_views.views[0].camera.width_px);
    let gap = 2;
    let w = 4 * (s + gap);
    let h = (sorted.len().max(1) as u32) * (s + gap);
    let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
    for (row, e) in sorted.iter().enumerate() {
        for (col, v) in e.final_views.views.iter().enumerate() {
            let (x0, y0) = (col as u32 * (s + gap), row as u32 * (s + gap));
            for y in 0..s {
                for x in 0..s {
                    let i = ((y * s + x) * 4) as usize;
                    let c = &v.colour_rgba8[i..i + 3];
                    img.put_pixel(x0 + x, y0 + y, Rgb([c[0], c[1], c[2]]));
                }
            }
        }
    }
    img
}

fn report_markdown(run: &RunReport, episodes: &[EpisodeResult]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Isolation run\n");
    let _ = writeln!(
        md,
        "{} episodes, {:.2} s wall time, adapter {}.\n",
        run.rows.len(),
        run.wall_time_s,
        run.adapter
    );
    let _ = writeln!(md, "## Averages\n");
    let _ = writeln!(
        md,
        "| method | failure % | success % | manipulations / object | s / manipulation | minutes | isolated |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    for s in &run.summary {
        let _ = writeln!(
            md,
            "| {} (ours) | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} of {} |",
            s.planner,
            s.failure_pct,
            s.success_pct,
            s.manipulations_per_object,
            s.seconds_per_manipulation,
            s.robot_time_s / 60.0,
            s.isolated_count,
            s.episodes
        );
    }
    for p in PUBLISHED {
        let _ = writeln!(
            md,
            "| {} (published) | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | - |",
            p.method,
            p.failure_pct,
            p.success_pct,
            p.manipulations_per_object,
            p.seconds_per_manipulation,
            p.minutes
        );
    }
    let _ = writeln!(md, "\nThe paper's naive and Gupta et al. figures are for sorting, not isolation (its section 5).\n");
    let _ = writeln!(
        md,
        "![failure](failure.png)\n\n![success](success.png)\n\n![time](time.png)\n"
    );
    let _ = writeln!(md, "## Episodes\n");
    let _ = writeln!(md, "| scene | planner | pushes | empty | lost | accidental | missed | failure % | success % | manip/object | robot s | isolated | animation |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &run.rows {
        let m = &r.metrics;
        let has_gif = episodes
            .iter()
            .any(|e| e.scene == r.scene && e.planner.as_str() == r.planner && !e.frames.is_empty());
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {:.1} | {:.1} | {:.2} | {:.0} | {} | {} |",
            r.scene,
            r.planner,
            m.manipulations,
            m.empty,
            m.lost,
            m.accidental,
            m.missed,
            m.failure_pct,
            m.success_pct,
            m.manipulations_per_object,
            m.robot_time_s,
            if m.isolated { "yes" } else { "**no**" },
            if has_gif {
                format!("[gif](episodes/{}-{}.gif)", r.scene, r.planner)
            } else {
                String::new()
            }
        );
    }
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
    let _ = writeln!(md, "\n## Final views\n\nOne row per episode in the order above (scene, then planner); columns top, eval-1, eval-2, eval-3.\n\n![final views](final-views.png)");
    md
}
