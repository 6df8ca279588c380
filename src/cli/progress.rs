//! Progress of a long command on standard error: a bar on a terminal, redrawn every second
//! even while no episode finishes (so a slow one shows its elapsed time), and, where
//! standard error is a file (a SLURM log, CI), a line every [`LINE_EVERY`] with the count,
//! the elapsed time and an estimate of what is left.

use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How often a line is written where standard error is not a terminal.
const LINE_EVERY: Duration = Duration::from_secs(30);

/// The progress of `len` things (episodes, samples).
pub(crate) struct Progress {
    bar: Option<indicatif::ProgressBar>,
    lines: Option<Lines>,
    /// Stops the thread that shows the pushes on the bar.
    stop: Arc<AtomicBool>,
    ticker: Option<std::thread::JoinHandle<()>>,
}

struct Lines {
    done: Arc<AtomicU64>,
    len: Arc<AtomicU64>,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Progress {
    /// Starts showing the progress of `len` `what` ("episodes").
    pub(crate) fn new(len: u64, what: &str) -> Progress {
        Self::with_pushes(len, what, None)
    }

    /// [`Progress::new`], showing the pushes `pushes` counts too (the episodes'
    /// `EpisodeConfig::pushes_done`).
    pub(crate) fn with_pushes(len: u64, what: &str, pushes: Option<Arc<AtomicUsize>>) -> Progress {
        if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            let bar = indicatif::ProgressBar::new(len);
            let style = indicatif::ProgressStyle::with_template(&format!(
                "{{bar:40}} {{pos}}/{{len}} {what} {{msg}} {{per_sec}} {{elapsed}} elapsed, eta {{eta}}"
            ))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            bar.set_style(style);
            bar.enable_steady_tick(Duration::from_secs(1));
            let stop = Arc::new(AtomicBool::new(false));
            let ticker = pushes.and_then(|pushes| {
                let (bar, stop) = (bar.clone(), stop.clone());
                std::thread::Builder::new()
                    .name("progress".into())
                    .spawn(move || {
                        while !stop.load(Ordering::Relaxed) {
                            let made = pushes.load(Ordering::Relaxed);
                            bar.set_message(format!("({made} pushes)"));
                            std::thread::sleep(Duration::from_millis(250));
                        }
                    })
                    .ok()
            });
            return Progress {
                bar: Some(bar),
                lines: None,
                stop,
                ticker,
            };
        }
        let done = Arc::new(AtomicU64::new(0));
        let total = Arc::new(AtomicU64::new(len));
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (done, total, stop) = (done.clone(), total.clone(), stop.clone());
            let pushes = pushes.clone();
            let what = what.to_string();
            std::thread::Builder::new()
                .name("progress".into())
                .spawn(move || {
                    let t0 = Instant::now();
                    let mut next = LINE_EVERY;
                    while !stop.load(Ordering::Relaxed) {
                        std::thread::sleep(Duration::from_millis(100));
                        let elapsed = t0.elapsed();
                        if elapsed < next {
                            continue;
                        }
                        next += LINE_EVERY;
                        let (n, len) =
                            (done.load(Ordering::Relaxed), total.load(Ordering::Relaxed));
                        let made = pushes.as_ref().map(|p| p.load(Ordering::Relaxed));
                        eprintln!("isolate: {}", line(n, len, &what, made, elapsed));
                    }
                })
                .ok()
        };
        Progress {
            bar: None,
            lines: Some(Lines {
                done,
                len: total,
                stop,
                thread,
            }),
            stop: Arc::new(AtomicBool::new(false)),
            ticker: None,
        }
    }

    /// How many are done.
    pub(crate) fn set_position(&self, done: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(done);
        }
        if let Some(l) = &self.lines {
            l.done.store(done, Ordering::Relaxed);
        }
    }

    /// How many there are (a resumed dataset learns it once it has looked).
    pub(crate) fn set_length(&self, len: u64) {
        if let Some(bar) = &self.bar {
            bar.set_length(len);
        }
        if let Some(l) = &self.lines {
            l.len.store(len, Ordering::Relaxed);
        }
    }

    /// Stops showing it.
    pub(crate) fn finish_and_clear(self) {}
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.ticker.take() {
            let _ = t.join();
        }
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
        if let Some(mut l) = self.lines.take() {
            l.stop.store(true, Ordering::Relaxed);
            if let Some(t) = l.thread.take() {
                let _ = t.join();
            }
        }
    }
}

/// "3/10 episodes (57 pushes), 41 s elapsed, about 95 s left" (no estimate before the
/// first is done; the pushes where they are counted).
fn line(done: u64, len: u64, what: &str, pushes: Option<usize>, elapsed: Duration) -> String {
    let s = elapsed.as_secs_f64();
    let left = if done == 0 || done >= len {
        String::new()
    } else {
        format!(
            ", about {:.0} s left",
            s / done as f64 * (len - done) as f64
        )
    };
    let pushes = pushes.map_or(String::new(), |p| format!(" ({p} pushes)"));
    format!("{done}/{len} {what}{pushes}, {s:.0} s elapsed{left}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_says_the_count_the_time_and_what_is_left() {
        assert_eq!(
            line(0, 1, "episodes", Some(12), Duration::from_secs(60)),
            "0/1 episodes (12 pushes), 60 s elapsed"
        );
        assert_eq!(
            line(3, 10, "samples", None, Duration::from_secs(30)),
            "3/10 samples, 30 s elapsed, about 70 s left"
        );
    }
}
