//! What every timing benchmark shares: one warm-up run and then `runs` timed runs
//! ([`timed`]), reported as the median with the fastest and slowest ([`Spread`]), because
//! the machines this runs on are shared and noisy.

/// The `format` of every JSON object `isolate bench ... --json` prints.
pub const BENCH_FORMAT: &str = "isolate-bench/1";

/// The median of a non-empty slice (the mean of the middle two for an even count); NaN for
/// none.
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// The timed runs' figures of one quantity (seconds, or a rate per second): their median,
/// smallest and largest.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Spread {
    /// The median of the runs.
    pub median: f64,
    /// The smallest.
    pub min: f64,
    /// The largest.
    pub max: f64,
    /// Runs.
    pub runs: usize,
}

impl Spread {
    /// The spread of `values` (NaN for none).
    pub fn of(values: &[f64]) -> Spread {
        let (min, max) = if values.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            (
                values.iter().copied().fold(f64::INFINITY, f64::min),
                values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        Spread {
            median: median(values),
            min,
            max,
            runs: values.len(),
        }
    }
}

/// Runs `run` once to warm up and then `runs` more times, keeping what the timed runs
/// return; `run` is given the run's number (0 the warm-up).
pub fn timed<T, E>(runs: usize, mut run: impl FnMut(usize) -> Result<T, E>) -> Result<Vec<T>, E> {
    let mut kept = Vec::with_capacity(runs);
    for k in 0..=runs {
        let out = run(k)?;
        if k > 0 {
            kept.push(out);
        }
    }
    Ok(kept)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn spread_and_timed_runs_leave_the_warm_up_out() {
        let mut seen = Vec::new();
        let kept: Vec<f64> = timed(3, |k| {
            seen.push(k);
            Ok::<_, ()>(if k == 0 { 100.0 } else { k as f64 })
        })
        .unwrap();
        assert_eq!(seen, [0, 1, 2, 3]);
        assert_eq!(kept, [1.0, 2.0, 3.0]);
        let s = Spread::of(&kept);
        assert_eq!((s.median, s.min, s.max, s.runs), (2.0, 1.0, 3.0, 3));
        assert!(Spread::of(&[]).median.is_nan());
    }
}
