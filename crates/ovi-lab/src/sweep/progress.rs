//! A sweep's progress on stderr: the indicatif bar on a terminal; elsewhere (a Slurm log, a
//! pipe, CI) one line every 5% of the runs or every 30 s, whichever comes first, with runs
//! done of planned, elapsed time and ETA; nothing when hidden (`--quiet`).

use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// At most this long between two lines off a terminal (when a run finishes).
pub const LINE_INTERVAL: Duration = Duration::from_secs(30);

/// Progress over `len` runs, shared by the worker threads.
pub enum Progress {
    Hidden,
    Bar(ProgressBar),
    Lines(Lines),
}

impl Progress {
    /// `show`: report at all; then a bar if stderr is a terminal, lines if not.
    pub fn new(show: bool, len: usize, name: &str) -> Progress {
        if !show {
            return Progress::Hidden;
        }
        if std::io::stderr().is_terminal() {
            let pb = ProgressBar::new(len as u64);
            if let Ok(style) = ProgressStyle::with_template(
                "{prefix} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, ETA {eta}",
            ) {
                pb.set_style(style);
            }
            pb.set_prefix(name.to_string());
            return Progress::Bar(pb);
        }
        Progress::Lines(Lines::new(len, name, Box::new(std::io::stderr())))
    }

    /// `n` more runs done.
    pub fn inc(&self, n: u64) {
        match self {
            Progress::Hidden => {}
            Progress::Bar(pb) => pb.inc(n),
            Progress::Lines(l) => l.inc_at(n as usize, Instant::now()),
        }
    }

    /// Clears the bar (lines stay; the caller prints its own summary).
    pub fn finish_and_clear(&self) {
        if let Progress::Bar(pb) = self {
            pb.finish_and_clear();
        }
    }
}

/// Progress lines to a writer (stderr), one per 5% step or [`LINE_INTERVAL`].
pub struct Lines {
    len: usize,
    name: String,
    start: Instant,
    state: Mutex<LineState>,
}

struct LineState {
    done: usize,
    /// The last 5% step reported (0–20).
    step: usize,
    last: Instant,
    sink: Box<dyn Write + Send>,
}

impl Lines {
    pub fn new(len: usize, name: &str, sink: Box<dyn Write + Send>) -> Lines {
        let start = Instant::now();
        Lines {
            len,
            name: name.to_string(),
            start,
            state: Mutex::new(LineState {
                done: 0,
                step: 0,
                last: start,
                sink,
            }),
        }
    }

    /// `n` more runs done at time `now`: a line if a new 5% step is reached or
    /// [`LINE_INTERVAL`] has passed since the last line.
    pub fn inc_at(&self, n: usize, now: Instant) {
        let Ok(mut s) = self.state.lock() else { return };
        s.done = (s.done + n).min(self.len);
        let step = (s.done * 20).checked_div(self.len).unwrap_or(20);
        if step <= s.step && now.duration_since(s.last) < LINE_INTERVAL {
            return;
        }
        s.step = step;
        s.last = now;
        let line = self.line(s.done, now.duration_since(self.start));
        // A progress line that cannot be written is not worth failing a sweep for.
        let _ = writeln!(s.sink, "{line}");
        let _ = s.sink.flush();
    }

    fn line(&self, done: usize, elapsed: Duration) -> String {
        let pct = (done * 100).checked_div(self.len).unwrap_or(100);
        let eta = if done == 0 {
            "?".to_string()
        } else {
            let per_run = elapsed.as_secs_f64() / done as f64;
            hms(per_run * (self.len - done) as f64)
        };
        format!(
            "{}: {done}/{} runs ({pct}%), {} elapsed, ETA {eta}",
            self.name,
            self.len,
            hms(elapsed.as_secs_f64())
        )
    }
}

/// Seconds as `1h02m03s`, `2m03s` or `3s`.
fn hms(secs: f64) -> String {
    let s = secs.round() as u64;
    match (s / 3600, s / 60 % 60, s % 60) {
        (0, 0, s) => format!("{s}s"),
        (0, m, s) => format!("{m}m{s:02}s"),
        (h, m, s) => format!("{h}h{m:02}m{s:02}s"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    /// A writer the test can read back.
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);
    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn lines(buf: &Shared) -> Vec<String> {
        String::from_utf8(buf.0.lock().unwrap().clone())
            .unwrap()
            .lines()
            .map(str::to_string)
            .collect()
    }

    #[test]
    fn one_line_per_five_percent() {
        let buf = Shared::default();
        let p = Lines::new(200, "grid", Box::new(buf.clone()));
        let t0 = p.start;
        for i in 1..=200 {
            p.inc_at(1, t0 + Duration::from_millis(10 * i));
        }
        let l = lines(&buf);
        assert_eq!(l.len(), 20, "{l:?}");
        assert_eq!(l[0], "grid: 10/200 runs (5%), 0s elapsed, ETA 2s");
        assert_eq!(l[19], "grid: 200/200 runs (100%), 2s elapsed, ETA 0s");
    }

    #[test]
    fn a_line_every_thirty_seconds_between_steps() {
        let buf = Shared::default();
        let p = Lines::new(1000, "slow", Box::new(buf.clone()));
        let t0 = p.start;
        // 1 run per 20 s: 5% (50 runs) would take 1000 s; lines come every ~30 s instead.
        for i in 1..=10u64 {
            p.inc_at(1, t0 + Duration::from_secs(20 * i));
        }
        let l = lines(&buf);
        assert_eq!(l.len(), 5, "{l:?}");
        assert_eq!(l[0], "slow: 2/1000 runs (0%), 40s elapsed, ETA 5h32m40s");
    }

    #[test]
    fn progress_hidden_and_empty_plans_are_quiet_and_safe() {
        let p = Progress::new(false, 10, "x");
        p.inc(1);
        p.finish_and_clear();
        assert!(matches!(p, Progress::Hidden));
        let buf = Shared::default();
        let l = Lines::new(0, "empty", Box::new(buf.clone()));
        l.inc_at(1, Instant::now());
        assert_eq!(lines(&buf), vec!["empty: 0/0 runs (100%), 0s elapsed, ETA ?"]);
        assert_eq!(hms(3723.0), "1h02m03s");
        assert_eq!(hms(123.4), "2m03s");
    }
}
