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
    /// The bar, on a terminal; without one, lines.
    bar: Option<indicatif::ProgressBar>,
    counts: Arc<Counts>,
    /// The thread that shows the pushes on the bar, or writes the lines.
    thread: Option<std::thread::JoinHandle<()>>,
}

/// What the thread shows, and when it stops.
struct Counts {
    done: AtomicU64,
    len: AtomicU64,
    /// Pushes made so far by the episodes under way, where they are counted.
    pushes: Option<Arc<AtomicUsize>>,
    stop: AtomicBool,
}

impl Progress {
    /// Starts showing the progress of `len` `what` ("episodes").
    pub(crate) fn new(len: u64, what: &str) -> Progress {
        Self::with_pushes(len, what, None)
    }

    /// [`Progress::new`], showing the pushes `pushes` counts too (the episodes'
    /// `EpisodeConfig::pushes_done`).
    pub(crate) fn with_pushes(len: u64, what: &str, pushes: Option<Arc<AtomicUsize>>) -> Progress {
        let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
            let bar = indicatif::ProgressBar::new(len);
            let style = indicatif::ProgressStyle::with_template(&format!(
                "{{bar:40}} {{pos}}/{{len}} {what} {{msg}} {{per_sec}} {{elapsed}} elapsed, eta {{eta}}"
            ))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
            bar.set_style(style);
            bar.enable_steady_tick(Duration::from_secs(1));
            bar
        });
        let counts = Arc::new(Counts {
            done: AtomicU64::new(0),
            len: AtomicU64::new(len),
            pushes,
            stop: AtomicBool::new(false),
        });
        // A bar needs the thread only for the pushes (it redraws itself).
        let needed = bar.is_none() || counts.pushes.is_some();
        let thread = needed
            .then(|| {
                let (bar, counts, what) = (bar.clone(), counts.clone(), what.to_string());
                std::thread::Builder::new()
                    .name("progress".into())
                    .spawn(move || show(bar, &counts, &what))
                    .ok()
            })
            .flatten();
        Progress {
            bar,
            counts,
            thread,
        }
    }

    /// How many are done.
    pub(crate) fn set_position(&self, done: u64) {
        self.counts.done.store(done, Ordering::Relaxed);
        if let Some(bar) = &self.bar {
            bar.set_position(done);
        }
    }

    /// How many there are (a resumed dataset learns it once it has looked).
    pub(crate) fn set_length(&self, len: u64) {
        self.counts.len.store(len, Ordering::Relaxed);
        if let Some(bar) = &self.bar {
            bar.set_length(len);
        }
    }

    /// Stops showing it.
    pub(crate) fn finish_and_clear(self) {}
}

/// Until stopped: the pushes on the bar every 250 ms, or, without a bar, a line every
/// [`LINE_EVERY`].
fn show(bar: Option<indicatif::ProgressBar>, counts: &Counts, what: &str) {
    let t0 = Instant::now();
    let mut next = LINE_EVERY;
    while !counts.stop.load(Ordering::Relaxed) {
        let pushes = counts.pushes.as_ref().map(|p| p.load(Ordering::Relaxed));
        match &bar {
            Some(bar) => {
                if let Some(made) = pushes {
                    bar.set_message(format!("({made} pushes)"));
                }
            }
            None if t0.elapsed() >= next => {
                next += LINE_EVERY;
                let (n, len) = (
                    counts.done.load(Ordering::Relaxed),
                    counts.len.load(Ordering::Relaxed),
                );
                eprintln!("isolate: {}", line(n, len, what, pushes, t0.elapsed()));
            }
            None => {}
        }
        std::thread::sleep(Duration::from_millis(250));
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.counts.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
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
