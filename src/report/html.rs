//! `report.html`: the run in one self-contained page (inline CSS and script, images by
//! relative path, nothing fetched from the network): the averages beside the paper's
//! figures, the charts, the episodes in a table that sorts by any column, the contact sheet,
//! and a section per episode with each push's top view before it (the push drawn), its
//! reason, outcome and the robot's parts that touched something, then the four final views
//! labelled by camera.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use super::columns::{self, Cell, Column};
use super::pictures::{push_picture, SHEET_MAX_EPISODES};
use super::{EpisodeRow, RunReport};
use crate::scene::camera::CAMERA_NAMES;

/// Text for HTML (element content and quoted attributes).
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// A path relative to the report for `src` and `href`: each segment percent-encoded where
/// it is not a plain character, so that a scene named `a#b` or `a b` still resolves.
fn url(path: &str) -> String {
    let mut out = String::new();
    for b in path.bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            out.push(b as char);
        } else {
            let _ = write!(out, "%{b:02X}");
        }
    }
    out
}

/// The id of an episode's section: `ep-SCENE_-PLANNER`, each name kept where it is letters,
/// digits, `-` and `.`, with `_` written `__` and any other byte `_` and two hex digits, so
/// that no two episodes share an id (`a.b` and `a_b`, or a scene `a-b` with a planner `c`
/// and a scene `a` with `b-c`; `_-` appears in no name's form).
fn anchor(scene: &str, planner: &str) -> String {
    fn part(out: &mut String, name: &str) {
        for b in name.bytes() {
            match b {
                b'_' => out.push_str("__"),
                b if b.is_ascii_alphanumeric() || b == b'-' || b == b'.' => out.push(b as char),
                b => {
                    let _ = write!(out, "_{b:02x}");
                }
            }
        }
    }
    let mut id = String::from("ep-");
    part(&mut id, scene);
    id.push_str("_-");
    part(&mut id, planner);
    id
}

/// A sortable value of a cell: numbers sort as numbers, the rest as text.
fn sort_key(cell: &Cell) -> String {
    match cell {
        Cell::Count(n) => n.to_string(),
        Cell::Number(v, _) => v.to_string(),
        Cell::Flag(b) => u8::from(*b).to_string(),
        Cell::Fraction(a, b) => (*a as f64 / (*b).max(1) as f64).to_string(),
        Cell::Text(s) => escape(s),
        Cell::Missing => String::new(),
    }
}

fn cell_html(cell: &Cell) -> String {
    match cell {
        Cell::Flag(false) => "<b class=\"no\">no</b>".into(),
        Cell::Fraction(a, b) => format!("{a} of {b}"),
        other => escape(&other.text()),
    }
}

/// A table over `rows`; `sortable` tables sort by a header's column on a click (numbers as
/// numbers); `link` turns a row's first cell into a link.
fn table<T>(
    id: &str,
    cols: &[Column<T>],
    rows: &[T],
    sortable: bool,
    link: Option<&dyn Fn(&T) -> String>,
) -> String {
    let mut h = String::new();
    let class = if sortable { " class=\"sortable\"" } else { "" };
    let _ = write!(h, "<table id=\"{id}\"{class}><thead><tr>");
    for (i, c) in cols.iter().enumerate() {
        let _ = write!(
            h,
            "<th data-type=\"{}\" title=\"sort by {}\">{}</th>",
            if columns::is_text(cols, rows, i) {
                "text"
            } else {
                "number"
            },
            escape(c.long),
            escape(c.long)
        );
    }
    let _ = write!(h, "</tr></thead><tbody>");
    for r in rows {
        let _ = write!(h, "<tr>");
        for (i, c) in cols.iter().enumerate() {
            let cell = (c.cell)(r);
            let mut content = cell_html(&cell);
            if i == 0 {
                if let Some(link) = link {
                    content = format!("<a href=\"#{}\">{content}</a>", link(r));
                }
            }
            let align = if matches!(cell, Cell::Text(_)) {
                ""
            } else {
                " class=\"n\""
            };
            let _ = write!(
                h,
                "<td data-sort=\"{}\"{align}>{content}</td>",
                sort_key(&cell)
            );
        }
        let _ = write!(h, "</tr>");
    }
    let _ = writeln!(h, "</tbody></table>");
    h
}

const STYLE: &str = r#"
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; margin: 1.5em auto; max-width: 1100px; padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { margin-top: 1.8em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 13px; }
th, td { border: 1px solid #ddd; padding: 3px 7px; }
td { white-space: nowrap; }
th { background: #f4f4f4; text-align: left; }
table.sortable th { cursor: pointer; user-select: none; }
table.sortable th.asc::after { content: " \25B2"; }
table.sortable th.desc::after { content: " \25BC"; }
td.n { text-align: right; font-variant-numeric: tabular-nums; }
b.no { color: #b00; }
.charts img { width: 100%; max-width: 960px; display: block; margin-bottom: 6px; }
figure { display: inline-block; margin: 0 10px 14px 0; vertical-align: top; width: 260px; }
figure img { width: 256px; image-rendering: pixelated; border: 1px solid #ccc; }
figcaption { font-size: 12px; }
.kind { font-weight: bold; text-transform: uppercase; font-size: 11px; padding: 1px 4px; border-radius: 3px; color: white; }
.kind-ok { background: #2a7d2a; } .kind-empty { background: #888; } .kind-lost { background: #c0392b; }
.kind-missed { background: #d68910; } .kind-accidental { background: #7d3c98; }
.views { display: grid; grid-template-columns: repeat(4, 1fr); max-width: 520px; gap: 2px; }
.views div { text-align: center; font-size: 12px; color: #555; }
.finals img { width: 520px; image-rendering: pixelated; }
.muted { color: #666; }
"#;

/// Sorts a `table.sortable` by the clicked header: numbers by value, text by locale; a
/// second click reverses.
const SCRIPT: &str = r#"
document.querySelectorAll("table.sortable").forEach(function (table) {
  table.querySelectorAll("th").forEach(function (th, col) {
    th.addEventListener("click", function () {
      var asc = !th.classList.contains("asc");
      table.querySelectorAll("th").forEach(function (h) { h.classList.remove("asc", "desc"); });
      th.classList.add(asc ? "asc" : "desc");
      var numeric = th.dataset.type === "number";
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      rows.sort(function (a, b) {
        var x = a.cells[col].dataset.sort, y = b.cells[col].dataset.sort;
        var d = numeric ? (parseFloat(x) - parseFloat(y)) : x.localeCompare(y);
        return asc ? d : -d;
      });
      rows.forEach(function (r) { body.appendChild(r); });
    });
  });
});
"#;

/// One push as the page shows it, from the episode's `pushes` JSON.
struct PushLine {
    order: usize,
    kind: String,
    reason: String,
    touched_by: Vec<String>,
    touched: usize,
    refused: Option<String>,
    removed_by_hand: Option<u64>,
}

fn pushes_of(row: &EpisodeRow) -> Vec<PushLine> {
    let list: Vec<serde_json::Value> = serde_json::from_str(row.pushes.get()).unwrap_or_default();
    list.iter()
        .map(|p| PushLine {
            order: p["order"].as_u64().unwrap_or(0) as usize,
            kind: p["kind"].as_str().unwrap_or("").to_string(),
            reason: p["reason"].as_str().unwrap_or("").to_string(),
            touched_by: p["touched_by"]
                .as_array()
                .map(|a| {
                    a.iter()
                        .filter_map(|v| v.as_str().map(str::to_string))
                        .collect()
                })
                .unwrap_or_default(),
            touched: p["touched"].as_array().map_or(0, Vec::len),
            refused: p["refused"].as_str().map(str::to_string),
            removed_by_hand: p["removed_by_hand"].as_u64(),
        })
        .collect()
}

fn episode_section(h: &mut String, r: &EpisodeRow, animated: bool) {
    let stem = format!("{}-{}", r.scene, r.planner);
    let m = &r.metrics;
    let _ = writeln!(
        h,
        "<section id=\"{}\"><h3>{} with {}</h3>",
        anchor(&r.scene, &r.planner),
        escape(&r.scene),
        escape(&r.planner)
    );
    let stop = serde_json::to_value(r.stop)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default();
    let _ = writeln!(
        h,
        "<p>{} pushes ({} empty, {} lost, {} missed, {} accidental), stopped: {}{}; robot time {:.1} min; image quality {:.3} before, {:.3} after.{}</p>",
        m.manipulations,
        m.empty,
        m.lost,
        m.missed,
        m.accidental,
        escape(&stop),
        match (m.isolated, stop == "isolated") {
            (true, true) => "",
            (true, false) => " (isolated)",
            (false, _) => " (<b class=\"no\">not isolated</b>)",
        },
        m.robot_time_s / 60.0,
        r.quality_before.score,
        r.quality_after.score,
        if animated {
            format!(" <a href=\"{}\">animation</a>", url(&format!("episodes/{stem}.gif")))
        } else {
            String::new()
        }
    );
    if let Some(why) = &r.gave_up_reason {
        let _ = writeln!(h, "<p>The planner gave up: {}</p>", escape(why));
    }
    for p in pushes_of(r) {
        let _ = write!(h, "<figure>");
        if animated {
            let _ = write!(
                h,
                "<img src=\"{}\" alt=\"top view before push {}\">",
                url(&format!("episodes/{}", push_picture(&stem, p.order))),
                p.order
            );
        }
        let parts = if p.touched_by.is_empty() {
            "nothing touched".to_string()
        } else {
            format!(
                "{} brick(s) touched by {}",
                p.touched,
                escape(&p.touched_by.join(", "))
            )
        };
        let _ = write!(
            h,
            "<figcaption>#{} <span class=\"kind kind-{k}\">{k}</span> {}<br><span class=\"muted\">{parts}</span>",
            p.order,
            escape(&p.reason),
            k = escape(&p.kind),
        );
        if let Some(why) = &p.refused {
            let _ = write!(
                h,
                "<br><span class=\"muted\">refused: {}</span>",
                escape(why)
            );
        }
        if let Some(b) = p.removed_by_hand {
            let _ = write!(
                h,
                "<br><span class=\"muted\">brick {b} taken out by hand</span>"
            );
        }
        let _ = writeln!(h, "</figcaption></figure>");
    }
    let _ = writeln!(
        h,
        "<div class=\"finals\"><div class=\"views\">{}</div><img src=\"{}\" alt=\"final views of {}\"></div></section>",
        CAMERA_NAMES
            .iter()
            .map(|c| format!("<div>{c}</div>"))
            .collect::<String>(),
        url(&format!("episodes/{stem}-final.png")),
        escape(&stem)
    );
}

/// The page; `animated` holds the episodes whose pictures were written.
pub(crate) fn report_html(run: &RunReport, animated: &BTreeSet<(String, String)>) -> String {
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"><title>Isolation run: {} episodes</title><style>{STYLE}</style></head><body>",
        run.rows.len()
    );
    let _ = writeln!(
        h,
        "<h1>Isolation run</h1><p class=\"muted\">{} episodes, {:.2} s wall time, adapter {}. Every figure is in <a href=\"results.json\">results.json</a>.</p>",
        run.rows.len(),
        run.wall_time_s,
        escape(&run.adapter)
    );
    if !run.warnings.is_empty() {
        let _ = writeln!(h, "<h2>Warnings</h2><ul>");
        for (scene, warning) in &run.warnings {
            let _ = writeln!(h, "<li>{}: {}</li>", escape(scene), escape(warning));
        }
        let _ = writeln!(h, "</ul>");
    }
    if !run.skipped_scenes.is_empty() {
        let _ = writeln!(h, "<h2>Skipped scenes (not run)</h2><ul>");
        for (file, why) in &run.skipped_scenes {
            let _ = writeln!(h, "<li><code>{}</code>: {}</li>", escape(file), escape(why));
        }
        let _ = writeln!(h, "</ul>");
    }
    if !run.without_episodes.is_empty() {
        let _ = writeln!(
            h,
            "<p>No episode of {} finished; their errors are in <a href=\"results.jsonl\">results.jsonl</a>.</p>",
            escape(&run.without_episodes.join(", "))
        );
    }
    let _ = writeln!(h, "<h2>Averages</h2>");
    h.push_str(&table(
        "averages",
        &columns::AVERAGE_COLUMNS,
        &run.average_lines(),
        false,
        None,
    ));
    let _ = writeln!(
        h,
        "<p class=\"muted\">The paper's naive and Gupta et al. figures are for sorting, not isolation (its section 5).</p>"
    );
    let _ = writeln!(
        h,
        "<h2>Episodes</h2><p class=\"muted\">Click a header to sort; a scene leads to its episode.</p>"
    );
    h.push_str(&table(
        "episodes",
        &columns::EPISODE_COLUMNS,
        &run.rows,
        true,
        Some(&|r: &EpisodeRow| anchor(&r.scene, &r.planner)),
    ));
    let _ = writeln!(h, "<h2>Per configuration</h2>");
    let _ = writeln!(
        h,
        "<div class=\"charts\"><img src=\"failure.png\" alt=\"failure per scene\"> <img src=\"success.png\" alt=\"success per scene\"> <img src=\"time.png\" alt=\"robot time per scene\"></div>"
    );
    let _ = writeln!(
        h,
        "<h2>Final views</h2><p class=\"muted\">The first {SHEET_MAX_EPISODES} episodes by scene, then planner; columns {}.</p><img src=\"final-views.png\" alt=\"final views of every episode\" style=\"max-width: 100%\">",
        CAMERA_NAMES.join(", ")
    );
    let _ = writeln!(h, "<h2>Each episode</h2>");
    for r in &run.rows {
        let has = animated.contains(&(r.scene.clone(), r.planner.clone()));
        episode_section(&mut h, r, has);
    }
    let _ = writeln!(h, "<script>{SCRIPT}</script></body></html>");
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_and_paths_are_escaped() {
        assert_eq!(
            escape(r#"<a href="x">&'"#),
            "&lt;a href=&quot;x&quot;&gt;&amp;&#39;"
        );
        assert_eq!(url("episodes/a b#c-d.png"), "episodes/a%20b%23c-d.png");
    }

    #[test]
    fn no_two_episodes_share_a_section_id() {
        let pairs = [
            ("a.b", "naive"),
            ("a_b", "naive"),
            ("a b", "naive"),
            ("a-b", "c"),
            ("a", "b-c"),
            ("a_", "-c"),
            ("a", "_-c"),
            ("paper-01", "lookahead"),
        ];
        let ids: std::collections::BTreeSet<String> =
            pairs.iter().map(|(s, p)| anchor(s, p)).collect();
        assert_eq!(ids.len(), pairs.len(), "{ids:?}");
        assert_eq!(anchor("paper-01", "lookahead"), "ep-paper-01_-lookahead");
        assert!(ids.iter().all(|id| !id.contains(' ')));
    }
}
