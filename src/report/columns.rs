//! The columns of a run's report, written once: the text table `isolate run` prints and
//! the tables of `report.md` render the same lists, so a figure cannot be in one and not the
//! other, or be rounded differently.

use std::fmt::Write as _;

use super::{EpisodeRow, Summary};
use crate::metrics::Published;

/// One cell's value, formatted by the table that shows it.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Cell {
    /// Text as it is.
    Text(String),
    /// A whole number.
    Count(usize),
    /// A number with this many decimals.
    Number(f64, usize),
    /// Yes or no; a "no" is emphasised.
    Flag(bool),
    /// `done of total`.
    Fraction(usize, usize),
    /// Not known (the published figures have no isolated count).
    Missing,
}

impl Cell {
    /// As plain text.
    pub(crate) fn text(&self) -> String {
        match self {
            Cell::Text(s) => s.clone(),
            Cell::Count(n) => n.to_string(),
            Cell::Number(v, decimals) => format!("{v:.decimals$}"),
            Cell::Flag(true) => "yes".into(),
            Cell::Flag(false) => "NO".into(),
            Cell::Fraction(a, b) => format!("{a}/{b}"),
            Cell::Missing => "-".into(),
        }
    }

    /// As Markdown (a "no" in bold).
    pub(crate) fn markdown(&self) -> String {
        match self {
            Cell::Flag(false) => "**no**".into(),
            Cell::Fraction(a, b) => format!("{a} of {b}"),
            other => other.text(),
        }
    }
}

/// A column of a table over rows of `T`.
pub(crate) struct Column<T> {
    /// Header of the text table (short).
    pub short: &'static str,
    /// Header of the Markdown and HTML tables (spelt out).
    pub long: &'static str,
    /// Width in the text table; text columns are left-aligned, the others right-aligned.
    pub width: usize,
    /// The cell of a row.
    pub(crate) cell: fn(&T) -> Cell,
}

/// The columns of one episode's row.
pub(crate) const EPISODE_COLUMNS: [Column<EpisodeRow>; 15] = [
    Column {
        short: "scene",
        long: "scene",
        width: 14,
        cell: |r| Cell::Text(r.scene.clone()),
    },
    Column {
        short: "planner",
        long: "planner",
        width: 10,
        cell: |r| Cell::Text(r.planner.clone()),
    },
    Column {
        short: "pushes",
        long: "pushes",
        width: 6,
        cell: |r| Cell::Count(r.metrics.manipulations),
    },
    Column {
        short: "empty",
        long: "empty",
        width: 6,
        cell: |r| Cell::Count(r.metrics.empty),
    },
    Column {
        short: "lost",
        long: "lost",
        width: 5,
        cell: |r| Cell::Count(r.metrics.lost),
    },
    Column {
        short: "accid",
        long: "accidental",
        width: 5,
        cell: |r| Cell::Count(r.metrics.accidental),
    },
    Column {
        short: "missed",
        long: "missed",
        width: 6,
        cell: |r| Cell::Count(r.metrics.missed),
    },
    Column {
        short: "failure%",
        long: "failure %",
        width: 9,
        cell: |r| Cell::Number(r.metrics.failure_pct, 1),
    },
    Column {
        short: "success%",
        long: "success %",
        width: 9,
        cell: |r| Cell::Number(r.metrics.success_pct, 1),
    },
    Column {
        short: "manip/o",
        long: "manipulations / object",
        width: 8,
        cell: |r| Cell::Number(r.metrics.manipulations_per_object, 2),
    },
    Column {
        short: "s/push",
        long: "s / manipulation",
        width: 7,
        cell: |r| Cell::Number(r.metrics.seconds_per_manipulation, 2),
    },
    Column {
        short: "robot m",
        long: "robot minutes",
        width: 8,
        cell: |r| Cell::Number(r.metrics.robot_time_s / 60.0, 2),
    },
    Column {
        short: "isolated",
        long: "isolated",
        width: 9,
        cell: |r| Cell::Flag(r.metrics.isolated),
    },
    Column {
        short: "q before",
        long: "quality before",
        width: 9,
        cell: |r| Cell::Number(r.quality_before.score, 3),
    },
    Column {
        short: "q after",
        long: "quality after",
        width: 9,
        cell: |r| Cell::Number(r.quality_after.score, 3),
    },
];

/// One line of the averages: a planner of ours over its episodes, or a published method.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct AverageLine {
    /// `<planner> (ours)` or `<method> (published)`.
    pub(crate) method: String,
    /// Mean failure percent.
    pub failure_pct: f64,
    /// Mean success percent.
    pub success_pct: f64,
    /// Mean manipulations per object.
    pub manipulations_per_object: f64,
    /// Mean seconds per manipulation.
    pub seconds_per_manipulation: f64,
    /// Mean robot minutes per episode.
    pub minutes: f64,
    /// Episodes isolated of episodes run (ours only).
    pub isolated: Option<(usize, usize)>,
}

impl AverageLine {
    /// Ours.
    pub(crate) fn ours(s: &Summary) -> AverageLine {
        AverageLine {
            method: format!("{} (ours)", s.planner),
            failure_pct: s.failure_pct,
            success_pct: s.success_pct,
            manipulations_per_object: s.manipulations_per_object,
            seconds_per_manipulation: s.seconds_per_manipulation,
            minutes: s.robot_time_s / 60.0,
            isolated: Some((s.isolated_count, s.episodes)),
        }
    }

    /// The paper's.
    pub(crate) fn published(p: &Published) -> AverageLine {
        AverageLine {
            method: format!("{} (published)", p.method),
            failure_pct: p.failure_pct,
            success_pct: p.success_pct,
            manipulations_per_object: p.manipulations_per_object,
            seconds_per_manipulation: p.seconds_per_manipulation,
            minutes: p.minutes,
            isolated: None,
        }
    }
}

/// The columns of the averages.
pub(crate) const AVERAGE_COLUMNS: [Column<AverageLine>; 7] = [
    Column {
        short: "method",
        long: "method",
        width: 31,
        cell: |a| Cell::Text(a.method.clone()),
    },
    Column {
        short: "failure%",
        long: "failure %",
        width: 9,
        cell: |a| Cell::Number(a.failure_pct, 2),
    },
    Column {
        short: "success%",
        long: "success %",
        width: 9,
        cell: |a| Cell::Number(a.success_pct, 2),
    },
    Column {
        short: "manip/o",
        long: "manipulations / object",
        width: 8,
        cell: |a| Cell::Number(a.manipulations_per_object, 2),
    },
    Column {
        short: "s/push",
        long: "s / manipulation",
        width: 7,
        cell: |a| Cell::Number(a.seconds_per_manipulation, 2),
    },
    Column {
        short: "minutes",
        long: "minutes",
        width: 9,
        cell: |a| Cell::Number(a.minutes, 2),
    },
    Column {
        short: "isolated",
        long: "isolated",
        width: 9,
        cell: |a| {
            a.isolated
                .map_or(Cell::Missing, |(n, of)| Cell::Fraction(n, of))
        },
    },
];

/// A text table: a header line, then one line a row, the columns padded to their widths.
pub(crate) fn text_table<T>(columns: &[Column<T>], rows: &[T]) -> String {
    let mut t = String::new();
    let line = |cells: Vec<(String, bool)>| {
        let parts: Vec<String> = cells
            .into_iter()
            .zip(columns)
            .map(|((s, left), c)| {
                if left {
                    format!("{s:<w$}", w = c.width)
                } else {
                    format!("{s:>w$}", w = c.width)
                }
            })
            .collect();
        parts.join(" ").trim_end().to_string()
    };
    let header = columns
        .iter()
        .enumerate()
        .map(|(i, c)| (c.short.to_string(), is_text(columns, rows, i)))
        .collect();
    let _ = writeln!(t, "{}", line(header));
    for r in rows {
        let cells = columns
            .iter()
            .map(|c| {
                let cell = (c.cell)(r);
                let left = matches!(cell, Cell::Text(_));
                (cell.text(), left)
            })
            .collect();
        let _ = writeln!(t, "{}", line(cells));
    }
    t
}

/// Whether column `i` holds text (left-aligned, sorted as text): by its first row, else by
/// its position.
pub(super) fn is_text<T>(columns: &[Column<T>], rows: &[T], i: usize) -> bool {
    rows.first()
        .map_or(i == 0, |r| matches!((columns[i].cell)(r), Cell::Text(_)))
}

/// A last column a table adds to its columns: its header and each row's cell, already in
/// the table's markup.
pub(crate) type ExtraColumn<'a, T> = (&'a str, &'a dyn Fn(&T) -> String);

/// A Markdown table; `extra` adds a last column.
pub(crate) fn markdown_table<T>(
    columns: &[Column<T>],
    rows: &[T],
    extra: Option<ExtraColumn<'_, T>>,
) -> String {
    let mut headers: Vec<&str> = columns.iter().map(|c| c.long).collect();
    if let Some((h, _)) = extra {
        headers.push(h);
    }
    let mut md = String::new();
    let _ = writeln!(md, "| {} |", headers.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(headers.len()));
    for r in rows {
        let mut cells: Vec<String> = columns.iter().map(|c| (c.cell)(r).markdown()).collect();
        if let Some((_, f)) = extra {
            cells.push(f(r));
        }
        let _ = writeln!(md, "| {} |", cells.join(" | "));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_format_once_for_each_table() {
        assert_eq!(Cell::Number(2.0 / 3.0, 2).text(), "0.67");
        assert_eq!(Cell::Flag(false).text(), "NO");
        assert_eq!(Cell::Flag(false).markdown(), "**no**");
        assert_eq!(Cell::Fraction(9, 10).text(), "9/10");
        assert_eq!(Cell::Fraction(9, 10).markdown(), "9 of 10");
        assert_eq!(Cell::Missing.markdown(), "-");
    }

    #[test]
    fn text_and_markdown_tables_show_the_same_columns() {
        let lines: Vec<AverageLine> = crate::metrics::PUBLISHED
            .iter()
            .map(AverageLine::published)
            .collect();
        let text = text_table(&AVERAGE_COLUMNS, &lines);
        let md = markdown_table(&AVERAGE_COLUMNS, &lines, None);
        assert_eq!(text.lines().count(), 1 + lines.len());
        assert_eq!(md.lines().count(), 2 + lines.len());
        for (t, m) in text.lines().skip(1).zip(md.lines().skip(2)) {
            let cells: Vec<&str> = m.trim_matches('|').split(" | ").map(str::trim).collect();
            assert_eq!(cells.len(), AVERAGE_COLUMNS.len(), "{m}");
            for c in cells {
                assert!(t.contains(c), "{c:?} of {m:?} not in {t:?}");
            }
        }
    }
}
