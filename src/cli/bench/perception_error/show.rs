//! The perception-error report as people read it: the table `isolate bench perception-error`
//! prints and the plot it draws with `--plot`.

use super::{BrickError, PerceptionErrorReport, Quantiles, NEIGHBOUR_RADIUS_M};

/// One panel of the plot: where, its axis label, the top of its axis, what it draws.
type PlotPanel<'a, 'b> = (
    &'a plotters::drawing::DrawingArea<
        plotters::backend::BitMapBackend<'b>,
        plotters::coord::Shift,
    >,
    &'static str,
    f32,
    &'a dyn Fn(&BrickError) -> f32,
);

impl PerceptionErrorReport {
    /// The report as a table.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut t = String::new();
        let _ = writeln!(
            t,
            "{} scenes, {} px top view: {} columns paired, {} missed, {} estimates paired with no column",
            self.scenes, self.size_px, self.all.paired, self.all.missed, self.spurious
        );
        let _ = writeln!(
            t,
            "{:<26} {:>6} {:>6} {:>16} {:>16} {:>16} {:>7}",
            "group",
            "paired",
            "missed",
            "centre mm 50/90/99",
            "yaw deg 50/90/99",
            "height mm 50/90",
            "levels"
        );
        let q3 = |q: &Quantiles| format!("{:.1}/{:.1}/{:.1}", q.median, q.p90, q.p99);
        for g in std::iter::once(&self.all)
            .chain(&self.by_distance)
            .chain(&self.by_neighbours)
            .chain(&self.by_region)
        {
            let _ = writeln!(
                t,
                "{:<26} {:>6} {:>6} {:>16} {:>16} {:>16} {:>6.1}%",
                g.group,
                g.paired,
                g.missed,
                q3(&g.centre_mm),
                q3(&g.yaw_deg),
                format!("{:.1}/{:.1}", g.height_mm.median, g.height_mm.p90),
                g.levels_right_pct
            );
        }
        let c = &self.counts;
        let _ = writeln!(
            t,
            "region counts ({} regions): {:.1}% exact, {:.1}% under, {:.1}% over; exact by true count: {}",
            c.regions,
            c.exact_pct,
            c.under_pct,
            c.over_pct,
            c.by_true_count
                .iter()
                .map(|(k, n, p)| format!("{k}: {p:.0}% of {n}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(
            t,
            "shapes (paired columns by their top brick's shape): {}",
            self.shapes
                .iter()
                .map(|(k, n, p)| format!("{k}: {p:.0}% of {n} seen as {k}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        t
    }

    /// A picture of the paired columns: centre error against distance from the camera,
    /// and yaw error against it, coloured by crowding.
    pub fn plot(&self) -> Result<image::RgbImage, isolate::report::DrawError> {
        use plotters::prelude::*;
        isolate::report::register_font();
        let (w, h) = (1000u32, 440u32);
        let mut buf = vec![255u8; (w * h * 3) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            root.fill(&WHITE)?;
            let (charts, legend) = root.split_vertically(h - 24);
            let (left, right) = charts.split_horizontally(w / 2);
            let (d0, d1) = self.pairs.iter().fold((f32::INFINITY, 0f32), |(a, b), e| {
                (a.min(e.camera_distance_m), b.max(e.camera_distance_m))
            });
            let (d0, d1) = if d0.is_finite() {
                (d0 - 0.01, d1 + 0.01)
            } else {
                (0.0, 1.0)
            };
            let colour = |n: usize| match n {
                0 => RGBColor(30, 120, 200),
                1 | 2 => RGBColor(240, 150, 20),
                _ => RGBColor(200, 40, 40),
            };
            let yaw = |e: &BrickError| e.yaw_deg.abs();
            let centre = |e: &BrickError| e.centre_mm;
            let panels: [PlotPanel<'_, '_>; 2] = [
                (&left, "centre error, mm", 12.0, &centre),
                (&right, "|yaw error|, degrees", 45.0, &yaw),
            ];
            for (area, label, top, value) in panels {
                let mut chart = ChartBuilder::on(area)
                    .margin(12)
                    .caption(
                        format!("{label} by distance from the top camera"),
                        ("sans-serif", 16),
                    )
                    .x_label_area_size(36)
                    .y_label_area_size(44)
                    .build_cartesian_2d(d0..d1, 0f32..top)?;
                chart
                    .configure_mesh()
                    .x_desc("distance, m")
                    .y_desc(label)
                    .draw()?;
                chart.draw_series(self.pairs.iter().map(|e| {
                    Circle::new(
                        (e.camera_distance_m, value(e).min(top)),
                        2,
                        colour(e.neighbours).filled(),
                    )
                }))?;
            }
            legend.draw(&Text::new(
                format!(
                    "{} bricks of {} scenes; blue: alone, orange: 1-2 neighbours within {:.0} mm, red: 3 or more; errors past the top drawn at the top",
                    self.pairs.len(),
                    self.scenes,
                    NEIGHBOUR_RADIUS_M * 1000.0
                ),
                (20, 4),
                ("sans-serif", 13),
            ))?;
            root.present()?;
        }
        image::RgbImage::from_raw(w, h, buf).ok_or_else(|| "the plot's buffer".into())
    }
}
