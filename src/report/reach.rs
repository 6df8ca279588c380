//! The picture `isolate robot --out` writes: the robot's reach at push height, top-down,
//! over the table, with the effective workspace, the base and the top camera's view.

use image::RgbImage;
use plotters::prelude::*;

use crate::robot::Youbot;
use crate::scene::camera::top_view_on_table;
use crate::scene::{Rect, PUSH_HEIGHT_M};

/// Grid of the reach samples, metres.
const STEP_M: f64 = 0.004;

/// Draws the reach of `robot` at push height over `table`, with the effective workspace
/// `workspace`: table beige, reachable cells orange, the workspace's border blue, the base
/// grey, joint 1's axis a black dot, the top camera's view dashed green. Axes in metres,
/// world frame (x right, y away from the robot).
// Long (about 125 lines) for a reason: one chart drawn layer by layer, back to front, each
// layer a few lines that read in the order the picture is built; split, each part would
// take the chart and the layers' shared ranges and say no more.
pub fn reach_picture(
    robot: &Youbot,
    table: &Rect,
    workspace: &Rect,
) -> Result<RgbImage, super::DrawError> {
    let ([bx0, bx1], [by0, by1]) = robot.base_footprint_m();
    // From the base's front half to the table's far edge, the table's width.
    let x = [table.x_m[0].min(bx0) - 0.03, table.x_m[1].max(bx1) + 0.03];
    let y = [0.5 * (by0 + by1), table.y_m[1] + 0.03];
    let (w, h) = (
        900u32,
        (900.0 * (y[1] - y[0]) / (x[1] - x[0])).round() as u32 + 70,
    );
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "reach at push height ({:.0} mm), effective workspace x [{:.3}, {:.3}] y [{:.3}, {:.3}] m",
                    PUSH_HEIGHT_M * 1e3,
                    workspace.x_m[0],
                    workspace.x_m[1],
                    workspace.y_m[0],
                    workspace.y_m[1]
                ),
                ("sans-serif", 16),
            )
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(45)
            .build_cartesian_2d(x[0]..x[1], y[0]..y[1])
            ?;
        chart
            .configure_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 12))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        let rect = |r: &Rect| [(r.x_m[0], r.y_m[0]), (r.x_m[1], r.y_m[1])];
        chart.draw_series([Rectangle::new(
            rect(table),
            RGBColor(236, 226, 204).filled(),
        )])?;
        let area = Rect { x_m: x, y_m: y };
        let grid = robot.reach_grid((area.x_m, area.y_m), PUSH_HEIGHT_M, STEP_M);
        let cells = grid.iter().enumerate().flat_map(|(j, row)| {
            row.iter()
                .enumerate()
                .filter(|(_, r)| **r)
                .map(move |(i, _)| {
                    let (cx, cy) = (x[0] + i as f64 * STEP_M, y[0] + j as f64 * STEP_M);
                    Rectangle::new(
                        [(cx, cy), (cx + STEP_M, cy + STEP_M)],
                        RGBColor(240, 150, 60).mix(0.55).filled(),
                    )
                })
        });
        chart
            .draw_series(cells)?
            .label("reachable, gripper pointing down")
            .legend(|(px, py)| {
                Rectangle::new(
                    [(px, py - 5), (px + 12, py + 5)],
                    RGBColor(240, 150, 60).filled(),
                )
            });
        let base = Rect {
            x_m: [bx0, bx1],
            y_m: [by0, by1],
        };
        chart
            .draw_series([Rectangle::new(rect(&base), RGBColor(90, 90, 95).filled())])?
            .label("base")
            .legend(|(px, py)| {
                Rectangle::new(
                    [(px, py - 5), (px + 12, py + 5)],
                    RGBColor(90, 90, 95).filled(),
                )
            });
        chart
            .draw_series([Rectangle::new(rect(workspace), BLUE.stroke_width(3))])?
            .label("effective workspace")
            .legend(|(px, py)| PathElement::new([(px, py), (px + 12, py)], BLUE.stroke_width(3)));
        let (centre, half) = top_view_on_table(workspace);
        let (cx, cy, half) = (centre.x as f64, centre.y as f64, half as f64);
        let view = [
            (cx - half, cy - half),
            (cx + half, cy - half),
            (cx + half, cy + half),
            (cx - half, cy + half),
            (cx - half, cy - half),
        ];
        chart
            .draw_series(DashedLineSeries::new(
                view,
                8,
                5,
                RGBColor(40, 150, 60).stroke_width(2),
            ))?
            .label("top camera's view (on the table)")
            .legend(|(px, py)| {
                PathElement::new(
                    [(px, py), (px + 12, py)],
                    RGBColor(40, 150, 60).stroke_width(2),
                )
            });
        let [jx, jy] = robot.joint1_axis_in_world();
        chart
            .draw_series([Circle::new((jx, jy), 4, BLACK.filled())])?
            .label("joint 1's axis")
            .legend(|(px, py)| Circle::new((px + 6, py), 4, BLACK.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .draw()?;
        root.present()?;
    }
    RgbImage::from_raw(w, h, buf)
        .ok_or_else(|| super::DrawError::from("the picture buffer has the wrong size"))
}
