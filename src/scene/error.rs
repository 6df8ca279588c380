//! What can be wrong with a scene file, each problem naming the key that broke a rule.

use std::path::{Path, PathBuf};

use super::{Rect, FORMAT};
/// A scene file (or text) that could not be used.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read: not a regular file (a folder, a FIFO, a device), too
    /// large, or an I/O error.
    #[error(transparent)]
    Read(#[from] crate::fsutil::ReadError),
    /// The file could not be read or written.
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The text broke one or more rules of the format; every one is listed.
    #[error("{}", format_problems(path, problems))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Every problem found.
        problems: Vec<SceneProblem>,
    },
    /// A generator was asked for something it cannot make.
    #[error("{0}")]
    Generate(String),
}

/// How many problems a message lists; the rest are counted.
pub(crate) const LISTED_PROBLEMS: usize = 20;

fn format_problems(path: &Path, problems: &[SceneProblem]) -> String {
    let mut lines: Vec<String> = problems
        .iter()
        .take(LISTED_PROBLEMS)
        .map(|p| format!("{}: {p}", path.display()))
        .collect();
    if problems.len() > LISTED_PROBLEMS {
        lines.push(format!(
            "{}: ... and {} more problems",
            path.display(),
            problems.len() - LISTED_PROBLEMS
        ));
    }
    lines.join("\n")
}

/// One broken rule of the scene format, naming the key that broke it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SceneProblem {
    /// The text is not JSON.
    #[error("line {line}, column {column}: invalid JSON: {message}")]
    Syntax {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        message: String,
    },
    /// A value has the wrong JSON type.
    #[error("`{key}`: expected {expected}, found {found}")]
    WrongType {
        /// Key path, such as `bricks[3].x`.
        key: String,
        /// What the format wants.
        expected: &'static str,
        /// What the file has.
        found: String,
    },
    /// A key the format does not know (a typo must not pass silently).
    #[error("`{key}`: unknown key")]
    UnknownKey {
        /// Key path.
        key: String,
    },
    /// A required key is absent.
    #[error("`{key}`: required key is missing")]
    Missing {
        /// Key path.
        key: String,
    },
    /// `format` is not `isolate-scene/1`.
    #[error("`format`: expected \"{FORMAT}\", found {found}")]
    Format {
        /// What the file has.
        found: String,
    },
    /// `name` is empty, too long, or has characters outside `[A-Za-z0-9._-]`.
    #[error("`name`: {found:?} is not 1-64 characters of [A-Za-z0-9._-]")]
    Name {
        /// What the file has.
        found: String,
    },
    /// `role` is not `interest`, `noise` or `distractor`.
    #[error("`{key}`: expected \"interest\", \"noise\" or \"distractor\", found {found}")]
    Role {
        /// Key path.
        key: String,
        /// What the file has.
        found: String,
    },
    /// Not exactly one brick has role `interest`.
    #[error("`bricks`: exactly one brick must have role \"interest\", found {count}{}", list_indices(.indices))]
    InterestCount {
        /// How many there are.
        count: usize,
        /// Their indices.
        indices: Vec<usize>,
    },
    /// A brick's footprint centre is off the table.
    #[error("`{key}`: ({}, {}) is off the table x [{}, {}], y [{}, {}]", num(*.x_m), num(*.y_m), num(.table.x_m[0]), num(.table.x_m[1]), num(.table.y_m[0]), num(.table.y_m[1]))]
    OutsideTable {
        /// Key path of the brick.
        key: String,
        /// Its x.
        x_m: f64,
        /// Its y.
        y_m: f64,
        /// The table top.
        table: Rect,
    },
    /// Both `table` and its former name `workspace` are given.
    #[error("`workspace`: the former name of `table`; give one of them, not both")]
    TableTwice,
    /// The robot's base stands on the table.
    #[error("`robot.base`: the base's footprint x [{:.3}, {:.3}], y [{:.3}, {:.3}] overlaps the table; the robot stands beside it", .footprint.x_m[0], .footprint.x_m[1], .footprint.y_m[0], .footprint.y_m[1])]
    RobotOnTable {
        /// The base's footprint.
        footprint: Rect,
    },
    /// The arm reaches no part of the table.
    #[error("`robot.base`: from ({:.3}, {:.3}) the arm reaches no part of the table", .base_m[0], .base_m[1])]
    TableOutOfReach {
        /// The base's centre.
        base_m: [f64; 2],
    },
    /// A number too large for a 64-bit float (it would be infinite).
    #[error("line {line}, column {column}: number is out of range (not finite)")]
    OutOfRange {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
    },
    /// A number is NaN or infinite.
    #[error("`{key}`: number is not finite")]
    NonFinite {
        /// Key path.
        key: String,
    },
    /// A size or mass is zero or negative.
    #[error("`{key}`: must be positive, found {}", num(*.value))]
    NotPositive {
        /// Key path.
        key: String,
        /// The value.
        value: f64,
    },
    /// A workspace range whose min is not below its max.
    #[error("`{key}`: min {} is not below max {}", num(*.min), num(*.max))]
    EmptyRange {
        /// Key path.
        key: String,
        /// The min.
        min: f64,
        /// The max.
        max: f64,
    },
    /// A level that is negative or fractional.
    #[error("`{key}`: level must be a whole number 0 or more, found {found}")]
    Level {
        /// Key path.
        key: String,
        /// What the file has.
        found: String,
    },
    /// A colour component outside 0-1.
    #[error("`{key}`: colour component must be in 0-1, found {}", num(*.value))]
    Colour {
        /// Key path of the component.
        key: String,
        /// The value.
        value: f64,
    },
    /// A key given twice in one object (JSON would keep the last silently).
    #[error("line {line}, column {column}: duplicate key {key}")]
    DuplicateKey {
        /// The key, quoted.
        key: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
    },
    /// The file is not UTF-8.
    #[error("byte {byte} (line {line}, column {column}): not UTF-8 text")]
    InvalidUtf8 {
        /// 0-based byte offset of the first byte that is not UTF-8.
        byte: usize,
        /// 1-based line.
        line: usize,
        /// 1-based column (in characters).
        column: usize,
    },
    /// A number outside the format's physical limits.
    #[error("`{key}`: {} is outside the limits {} to {}{}", num(*.value), num(*.min), num(*.max), if unit.is_empty() { String::new() } else { format!(" {unit}") })]
    OutOfLimits {
        /// Key path.
        key: String,
        /// The value.
        value: f64,
        /// The smallest allowed.
        min: f64,
        /// The largest allowed.
        max: f64,
        /// Its unit.
        unit: &'static str,
    },
    /// Bricks too small for the top camera to see, for how wide the effective workspace is.
    #[error(
        "`brick.size`: a {side_m} m brick is {px:.1} pixels across in the {size_px} px top view \
         of this {view_m:.2} m effective workspace (with margins); at least {min_px} are needed \
         for the segmentation to find it: use larger bricks or a deeper table"
    )]
    TooFewPixels {
        /// The brick's smaller footprint side, metres.
        side_m: f64,
        /// Its width in the top view, pixels.
        px: f64,
        /// The top view's side, pixels.
        size_px: u32,
        /// The top view's side on the table, metres.
        view_m: f64,
        /// The fewest pixels allowed.
        min_px: f64,
    },
    /// More bricks than the format allows.
    #[error("`bricks`: {count} bricks, at most {max}")]
    TooManyBricks {
        /// How many the file has.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// An array of the wrong length.
    #[error("`{key}`: expected {expected} numbers, found {found}")]
    Length {
        /// Key path.
        key: String,
        /// Wanted length.
        expected: usize,
        /// Actual length.
        found: usize,
    },
}

fn list_indices(indices: &[usize]) -> String {
    if indices.is_empty() {
        String::new()
    } else {
        let s: Vec<String> = indices.iter().map(|i| format!("bricks[{i}]")).collect();
        format!(" ({})", s.join(", "))
    }
}

/// A number for a message: as written where it is short (`-0.35`, not the
/// `-0.3499999940395355` of an `f32` bound widened to `f64`), in scientific notation where
/// it is huge or tiny (`1e308`, not 309 digits).
pub(crate) fn num(v: f64) -> String {
    let a = v.abs();
    if v != 0.0 && !(1e-4..1e9).contains(&a) {
        return format!("{v:e}");
    }
    let narrow = v as f32;
    if f64::from(narrow) == v {
        format!("{narrow}")
    } else {
        format!("{v}")
    }
}

#[cfg(test)]
mod number_tests {
    use super::num;

    #[test]
    fn numbers_in_messages_are_short() {
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(f64::from(-0.35f32)), "-0.35");
        assert_eq!(num(0.1), "0.1");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(2.5e-7), "2.5e-7");
        assert_eq!(num(-12.0), "-12");
    }
}
