//! `isolate compare`: a regression gate over two `isolate run --json` results, per planner
//! and metric (the `summary` of each), for CI.
//!
//! A metric regresses when it is worse than the baseline's by more than its tolerance
//! (absolute, in the metric's unit; 0 by default: the runs are deterministic, so the same
//! code on the same adapter gives the same figures). Better figures never fail. A planner of
//! the baseline that the current result lacks, or one that finished fewer episodes, fails.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::scene::rules::shorten;

/// The metrics compared, each with whether higher is better.
pub(crate) const METRICS: [(&str, bool); 6] = [
    ("success_pct", true),
    ("failure_pct", false),
    ("manipulations_per_object", false),
    ("seconds_per_manipulation", false),
    ("robot_time_s", false),
    ("isolated_count", true),
];

/// Slack for the last bits of a float written and read back.
const EPS: f64 = 1e-9;

/// Why two results cannot be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A file could not be read (missing, not a regular file, larger than a result may be).
    #[error(transparent)]
    Read(#[from] crate::fsutil::ReadError),
    /// A file is not the JSON of `isolate run --json`.
    #[error("{path}: {why}")]
    NotARun {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong with it.
        why: String,
    },
    /// A tolerance that means nothing.
    #[error("--tolerance {0}")]
    Tolerance(String),
}

/// Tolerances: one for every metric, and some per metric.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Tolerances {
    /// For the metrics not named in `per_metric`.
    pub default: f64,
    /// By metric name.
    pub(crate) per_metric: BTreeMap<String, f64>,
}

impl Tolerances {
    /// Parses `--tolerance` values: `VALUE` (every metric) or `METRIC=VALUE`.
    pub fn parse(values: &[String]) -> Result<Tolerances, CompareError> {
        let mut t = Tolerances::default();
        let mut given: BTreeMap<&str, &str> = BTreeMap::new();
        for v in values {
            let (name, number) = match v.split_once('=') {
                Some((n, x)) => (Some(n.trim()), x.trim()),
                None => (None, v.trim()),
            };
            let x: f64 = number.parse().map_err(|_| {
                CompareError::Tolerance(format!("{v:?}: {number:?} is not a number"))
            })?;
            if !(x.is_finite() && x >= 0.0) {
                return Err(CompareError::Tolerance(format!(
                    "{v:?}: a tolerance is a finite number of at least 0"
                )));
            }
            let key = name.unwrap_or("every metric");
            if let Some(before) = given.insert(key, v) {
                return Err(CompareError::Tolerance(format!(
                    "{v:?}: {} is given twice ({before:?} and {v:?}); give each once",
                    name.map_or("the tolerance of every metric".to_string(), |n| format!(
                        "the tolerance of {n}"
                    ))
                )));
            }
            match name {
                None => t.default = x,
                Some(n) if METRICS.iter().any(|(m, _)| *m == n) => {
                    t.per_metric.insert(n.to_string(), x);
                }
                Some(n) => {
                    return Err(CompareError::Tolerance(format!(
                        "{v:?}: no metric {n:?}; the metrics compared are {}",
                        METRICS.map(|(m, _)| m).join(", ")
                    )))
                }
            }
        }
        Ok(t)
    }

    /// The tolerance of `metric`.
    pub(crate) fn of(&self, metric: &str) -> f64 {
        self.per_metric.get(metric).copied().unwrap_or(self.default)
    }
}

/// One planner's metric in both results.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Delta {
    /// The planner.
    pub planner: String,
    /// The metric.
    pub metric: String,
    /// The baseline's figure.
    pub baseline: f64,
    /// The current figure.
    pub current: f64,
    /// `current - baseline`.
    pub(crate) delta: f64,
    /// How much worse than the baseline (0 when as good or better).
    pub(crate) worse_by: f64,
    /// The tolerance applied.
    pub tolerance: f64,
    /// Worse by more than the tolerance.
    pub regressed: bool,
}

/// The comparison of two runs.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Every planner and metric both results have.
    pub deltas: Vec<Delta>,
    /// Planners of the baseline the current result lacks (each a regression).
    pub missing_planners: Vec<String>,
    /// Planners whose current result finished fewer episodes than the baseline's:
    /// `(planner, baseline episodes, current episodes)` (each a regression).
    pub fewer_episodes: Vec<(String, u64, u64)>,
    /// Planners only the current result has (not compared).
    pub new_planners: Vec<String>,
}

impl Comparison {
    /// Whether anything regressed.
    pub fn regressed(&self) -> bool {
        !self.missing_planners.is_empty()
            || !self.fewer_episodes.is_empty()
            || self.deltas.iter().any(|d| d.regressed)
    }

    /// The table of deltas, then what failed.
    pub fn table(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "{:<12} {:<26} {:>12} {:>12} {:>10} {:>9}  verdict",
            "planner", "metric", "baseline", "current", "delta", "tolerance"
        );
        for d in &self.deltas {
            let verdict = if d.regressed {
                "REGRESSED"
            } else if d.worse_by > EPS {
                "worse, within tolerance"
            } else if d.delta.abs() > EPS {
                "better"
            } else {
                "same"
            };
            let _ = writeln!(
                t,
                "{:<12} {:<26} {:>12.4} {:>12.4} {:>+10.4} {:>9.4}  {verdict}",
                d.planner, d.metric, d.baseline, d.current, d.delta, d.tolerance
            );
        }
        for p in &self.missing_planners {
            let _ = writeln!(
                t,
                "{p}: in the baseline, missing from the current result: REGRESSED"
            );
        }
        for (p, b, c) in &self.fewer_episodes {
            let _ = writeln!(t, "{p}: {c} episodes finished, the baseline {b}: REGRESSED");
        }
        for p in &self.new_planners {
            let _ = writeln!(t, "{p}: only in the current result, not compared");
        }
        let n = self.deltas.iter().filter(|d| d.regressed).count()
            + self.missing_planners.len()
            + self.fewer_episodes.len();
        let _ = writeln!(
            t,
            "{}",
            if n == 0 {
                "no regression".to_string()
            } else {
                format!("{n} regression{}", if n == 1 { "" } else { "s" })
            }
        );
        t
    }
}

/// A run result's summary: planner -> (metric -> figure), and its episodes.
type Summary = BTreeMap<String, (BTreeMap<String, f64>, u64)>;

/// The parts of a run result that are compared; everything else is skipped unread (so a
/// large result takes no more memory than its summary).
#[derive(serde::Deserialize)]
struct RunFile {
    format: Option<serde_json::Value>,
    summary: Option<Vec<serde_json::Value>>,
}

/// The range a metric's figure can take (a percentage, a count, a duration).
fn metric_range(metric: &str, episodes: u64) -> (f64, f64) {
    match metric {
        "success_pct" | "failure_pct" => (0.0, 100.0),
        "isolated_count" => (0.0, episodes as f64),
        _ => (0.0, f64::MAX),
    }
}

/// Reads the summary of an `isolate run --json` result: a regular file of at most
/// 64 MiB, every figure finite and in its metric's range.
pub fn read_summary(path: &Path) -> Result<Summary, CompareError> {
    let not_a_run = |why: String| CompareError::NotARun {
        path: path.to_path_buf(),
        why,
    };
    let bytes = crate::fsutil::read_file(path, crate::fsutil::read::RESULT_FILE)?;
    let v: RunFile = serde_json::from_slice(&bytes).map_err(|e| {
        not_a_run(format!(
            "not the JSON of a run (line {}, column {}): {e}",
            e.line(),
            e.column()
        ))
    })?;
    drop(bytes);
    let format = v.format.as_ref().and_then(|f| f.as_str()).unwrap_or("");
    if format != super::RUN_FORMAT {
        return Err(not_a_run(format!(
            "\"format\" is {}, not \"{}\": give the JSON `isolate run --json` prints (or its results.json)",
            v.format.as_ref().map_or("missing".to_string(), |f| shorten(&f.to_string())),
            super::RUN_FORMAT
        )));
    }
    let list = v
        .summary
        .ok_or_else(|| not_a_run("no \"summary\" list".into()))?;
    if list.is_empty() {
        return Err(not_a_run(
            "its \"summary\" is empty (no planner finished an episode): there is nothing to compare".into(),
        ));
    }
    let mut out = Summary::new();
    for (k, s) in list.iter().enumerate() {
        let planner = s
            .get("planner")
            .and_then(|p| p.as_str())
            .ok_or_else(|| not_a_run(format!("summary[{k}] has no \"planner\"")))?;
        let planner_name = shorten(planner);
        let episodes = s.get("episodes").and_then(|e| e.as_u64()).ok_or_else(|| {
            not_a_run(format!(
                "summary[{k}] ({planner_name}) has no \"episodes\" count"
            ))
        })?;
        let mut figures = BTreeMap::new();
        for (m, _) in METRICS {
            let x = s.get(m).and_then(|x| x.as_f64()).ok_or_else(|| {
                not_a_run(format!(
                    "summary[{k}] ({planner_name}) has no number \"{m}\""
                ))
            })?;
            if m == "isolated_count" && x.fract() != 0.0 {
                return Err(not_a_run(format!(
                    "summary[{k}] ({planner_name}): \"{m}\" is {x}, not a whole number of episodes"
                )));
            }
            let (lo, hi) = metric_range(m, episodes);
            if !(x.is_finite() && (lo..=hi).contains(&x)) {
                return Err(not_a_run(format!(
                    "summary[{k}] ({planner_name}): \"{m}\" is {}, outside {lo} to {}",
                    crate::scene::error::num(x),
                    if hi == f64::MAX {
                        "any finite number".to_string()
                    } else {
                        hi.to_string()
                    }
                )));
            }
            figures.insert(m.to_string(), x);
        }
        if out
            .insert(planner.to_string(), (figures, episodes))
            .is_some()
        {
            return Err(not_a_run(format!(
                "planner {planner_name} is in the summary twice"
            )));
        }
    }
    Ok(out)
}

/// Compares `current` with `baseline`.
pub fn compare(baseline: &Summary, current: &Summary, tolerances: &Tolerances) -> Comparison {
    let mut deltas = Vec::new();
    let mut missing_planners = Vec::new();
    let mut fewer_episodes = Vec::new();
    for (planner, (base, base_episodes)) in baseline {
        let Some((cur, cur_episodes)) = current.get(planner) else {
            missing_planners.push(planner.clone());
            continue;
        };
        if cur_episodes < base_episodes {
            fewer_episodes.push((planner.clone(), *base_episodes, *cur_episodes));
        }
        for (metric, higher_is_better) in METRICS {
            let (b, c) = (base[metric], cur[metric]);
            let delta = c - b;
            let worse_by = if higher_is_better { -delta } else { delta }.max(0.0);
            let tolerance = tolerances.of(metric);
            deltas.push(Delta {
                planner: planner.clone(),
                metric: metric.to_string(),
                baseline: b,
                current: c,
                delta,
                worse_by,
                tolerance,
                regressed: worse_by > tolerance + EPS,
            });
        }
    }
    let new_planners = current
        .keys()
        .filter(|p| !baseline.contains_key(*p))
        .cloned()
        .collect();
    Comparison {
        deltas,
        missing_planners,
        fewer_episodes,
        new_planners,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_file(dir: &Path, summary: &str) -> std::path::PathBuf {
        let p = dir.join("r.json");
        let text = format!(
            "{{\"format\": \"{}\", \"summary\": [{summary}]}}",
            super::super::RUN_FORMAT
        );
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn figures_out_of_their_range_and_other_formats_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let ok = r#"{"planner": "paper", "episodes": 10, "success_pct": 80, "failure_pct": 5,
            "manipulations_per_object": 0.5, "seconds_per_manipulation": 12,
            "robot_time_s": 100, "isolated_count": 8}"#;
        assert!(read_summary(&run_file(dir.path(), ok)).is_ok());
        for (from, to) in [
            ("\"success_pct\": 80", "\"success_pct\": 1e308"),
            ("\"robot_time_s\": 100", "\"robot_time_s\": -1"),
            ("\"isolated_count\": 8", "\"isolated_count\": 11"),
            ("\"failure_pct\": 5", "\"failure_pct\": -0.1"),
        ] {
            let e = read_summary(&run_file(dir.path(), &ok.replace(from, to)))
                .unwrap_err()
                .to_string();
            assert!(e.contains("outside"), "{to}: {e}");
        }
        let e = read_summary(&run_file(
            dir.path(),
            &ok.replace("\"isolated_count\": 8", "\"isolated_count\": 7.5"),
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("not a whole number"), "{e}");
        let e = read_summary(&run_file(
            dir.path(),
            &ok.replace("\"success_pct\": 80", "\"success_pct\": 1e308"),
        ))
        .unwrap_err()
        .to_string();
        assert!(e.contains("is 1e308, outside"), "{e}");
        let empty = dir.path().join("empty.json");
        std::fs::write(
            &empty,
            format!(
                r#"{{"format": "{}", "summary": []}}"#,
                super::super::RUN_FORMAT
            ),
        )
        .unwrap();
        let e = read_summary(&empty).unwrap_err().to_string();
        assert!(e.contains("\"summary\" is empty"), "{e}");
        let p = dir.path().join("old.json");
        std::fs::write(&p, r#"{"format": "isolate-run/0", "summary": []}"#).unwrap();
        let e = read_summary(&p).unwrap_err().to_string();
        assert!(e.contains("\"format\" is \"isolate-run/0\", not"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn devices_and_fifos_are_refused_at_once() {
        let e = read_summary(Path::new("/dev/zero"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("not a regular file"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_summary(&fifo).unwrap_err().to_string();
        assert!(e.contains("a FIFO"), "{e}");
    }

    fn summary(planner: &str, success: f64, episodes: u64) -> Summary {
        let mut m: BTreeMap<String, f64> =
            METRICS.iter().map(|(k, _)| (k.to_string(), 1.0)).collect();
        m.insert("success_pct".into(), success);
        [(planner.to_string(), (m, episodes))].into_iter().collect()
    }

    #[test]
    fn only_worse_by_more_than_the_tolerance_regresses() {
        let base = summary("paper", 80.0, 10);
        let t = Tolerances::default();
        assert!(!compare(&base, &summary("paper", 80.0, 10), &t).regressed());
        assert!(
            !compare(&base, &summary("paper", 90.0, 10), &t).regressed(),
            "better"
        );
        assert!(compare(&base, &summary("paper", 79.0, 10), &t).regressed());
        let loose = Tolerances::parse(&["success_pct=1.5".into()]).unwrap();
        assert!(!compare(&base, &summary("paper", 79.0, 10), &loose).regressed());
        assert!(
            compare(&base, &summary("paper", 80.0, 9), &loose).regressed(),
            "fewer episodes"
        );
        assert!(
            compare(&base, &summary("naive", 80.0, 10), &loose).regressed(),
            "missing planner"
        );
    }

    #[test]
    fn tolerances_that_mean_nothing_are_refused_by_name() {
        assert_eq!(
            Tolerances::parse(&["0.5".into()])
                .unwrap()
                .of("failure_pct"),
            0.5
        );
        for bad in ["-1", "nan", "x", "speed=1", "success_pct=inf"] {
            let e = Tolerances::parse(&[bad.to_string()])
                .unwrap_err()
                .to_string();
            assert!(e.contains(bad), "{e}");
        }
        for twice in [["10", "1"], ["failure_pct=1", "failure_pct=2"]] {
            let e = Tolerances::parse(&twice.map(String::from))
                .unwrap_err()
                .to_string();
            assert!(e.contains("given twice"), "{e}");
        }
        let both = Tolerances::parse(&["1".into(), "failure_pct=2".into()]).unwrap();
        assert_eq!((both.of("success_pct"), both.of("failure_pct")), (1.0, 2.0));
    }
}
