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

/// The metrics compared, each with whether higher is better.
pub const METRICS: [(&str, bool); 6] = [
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
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// Why.
        source: std::io::Error,
    },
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
    pub per_metric: BTreeMap<String, f64>,
}

impl Tolerances {
    /// Parses `--tolerance` values: `VALUE` (every metric) or `METRIC=VALUE`.
    pub fn parse(values: &[String]) -> Result<Tolerances, CompareError> {
        let mut t = Tolerances::default();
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
    pub fn of(&self, metric: &str) -> f64 {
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
    pub delta: f64,
    /// How much worse than the baseline (0 when as good or better).
    pub worse_by: f64,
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

/// Reads the summary of an `isolate run --json` result.
pub fn read_summary(path: &Path) -> Result<Summary, CompareError> {
    let not_a_run = |why: String| CompareError::NotARun {
        path: path.to_path_buf(),
        why,
    };
    let bytes = std::fs::read(path).map_err(|source| CompareError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let v: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| {
        not_a_run(format!(
            "not JSON (line {}, column {}): {e}",
            e.line(),
            e.column()
        ))
    })?;
    let format = v.get("format").and_then(|f| f.as_str()).unwrap_or("");
    if format != super::RUN_FORMAT {
        return Err(not_a_run(format!(
            "\"format\" is {:?}, not {:?}: give the JSON `isolate run --json` prints (or its results.json)",
            v.get("format").map_or("missing".to_string(), |f| f.to_string()),
            super::RUN_FORMAT
        )));
    }
    let list = v
        .get("summary")
        .and_then(|s| s.as_array())
        .ok_or_else(|| not_a_run("no \"summary\" list".into()))?;
    let mut out = Summary::new();
    for (k, s) in list.iter().enumerate() {
        let planner = s
            .get("planner")
            .and_then(|p| p.as_str())
            .ok_or_else(|| not_a_run(format!("summary[{k}] has no \"planner\"")))?;
        let mut figures = BTreeMap::new();
        for (m, _) in METRICS {
            let x = s.get(m).and_then(|x| x.as_f64()).ok_or_else(|| {
                not_a_run(format!("summary[{k}] ({planner}) has no number \"{m}\""))
            })?;
            figures.insert(m.to_string(), x);
        }
        let episodes = s.get("episodes").and_then(|e| e.as_u64()).ok_or_else(|| {
            not_a_run(format!(
                "summary[{k}] ({planner}) has no \"episodes\" count"
            ))
        })?;
        if out
            .insert(planner.to_string(), (figures, episodes))
            .is_some()
        {
            return Err(not_a_run(format!(
                "planner {planner} is in the summary twice"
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
    }
}
