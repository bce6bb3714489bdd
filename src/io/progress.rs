//! Progress of a run: a progress bar on a terminal (Stokes time, steps per second, ETA, the
//! current `⟨V_∥⟩/V_t` and `ΔV_∥/V_t`), plain periodic lines when standard error is not a
//! terminal (CI, log files), JSON lines on standard output for scripts (`--json-log`), or
//! nothing (`--quiet`).

use indicatif::{ProgressBar, ProgressStyle};
use serde_json::json;
use std::collections::VecDeque;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// How progress is shown.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LogMode {
    /// A bar on a terminal, plain lines otherwise.
    Auto,
    /// Plain lines on standard error.
    Plain,
    /// One JSON object per line on standard output.
    Json,
    /// Nothing.
    Quiet,
}

/// Where a run stands.
#[derive(Clone, Copy, Debug)]
pub struct Status {
    /// Completed steps.
    pub step: u64,
    /// Steps of the whole run.
    pub steps: u64,
    /// Time in Stokes times.
    pub t_stokes: f64,
    /// Steps per second since this process started stepping.
    pub steps_per_s: f64,
    /// `⟨V_∥⟩/V_t` and `ΔV_∥/V_t` of the last sample.
    pub last: Option<(f64, f64)>,
}

impl Status {
    /// Seconds to the end at `rate` steps per second.
    fn eta_s(&self, rate: f64) -> f64 {
        (self.steps - self.step) as f64 / rate.max(1e-12)
    }
}

/// The stepping rate over the last [`RecentRate::HORIZON`]: on a shared machine the rate since
/// the start of a long run lags behind a change of load by hours, and so would its ETA.
#[derive(Clone, Debug, Default)]
pub struct RecentRate {
    /// `(time, completed steps)`, at least [`RecentRate::SPACING`] apart, oldest first.
    marks: VecDeque<(Instant, u64)>,
}

impl RecentRate {
    /// How far back the rate looks.
    pub const HORIZON: Duration = Duration::from_secs(120);
    /// Spacing of the marks kept.
    const SPACING: Duration = Duration::from_secs(1);
    /// Shortest span over which a rate is given.
    const MIN_SPAN: Duration = Duration::from_secs(10);

    /// Records that `step` steps were complete at `now`; returns the rate over the last
    /// [`Self::HORIZON`] (steps per second), once the marks span at least 10 s.
    pub fn record(&mut self, now: Instant, step: u64) -> Option<f64> {
        if self
            .marks
            .back()
            .is_none_or(|&(t, _)| now.duration_since(t) >= Self::SPACING)
        {
            self.marks.push_back((now, step));
        }
        // keep one mark at or beyond the horizon so that the span covers it
        while self.marks.len() > 2 && now.duration_since(self.marks[1].0) >= Self::HORIZON {
            self.marks.pop_front();
        }
        let &(t0, s0) = self.marks.front()?;
        let span = now.duration_since(t0);
        (span >= Self::MIN_SPAN && step >= s0).then(|| (step - s0) as f64 / span.as_secs_f64())
    }
}

/// The progress reporter of one run.
pub struct Progress {
    mode: LogMode,
    bar: Option<ProgressBar>,
    last_line: Option<Instant>,
    every: Duration,
    label: String,
    recent: RecentRate,
}

impl Progress {
    /// A reporter; `Auto` picks the bar when standard error is a terminal.
    pub fn new(mode: LogMode) -> Self {
        let mode = match mode {
            LogMode::Auto if std::io::stderr().is_terminal() => LogMode::Auto,
            LogMode::Auto => LogMode::Plain,
            m => m,
        };
        Self {
            mode,
            bar: None,
            last_line: None,
            every: Duration::from_secs(30),
            label: String::new(),
            recent: RecentRate::default(),
        }
    }

    /// Prefixes plain lines with `label` (several runs reporting at once) and reports every
    /// `every` instead of every 30 s.
    pub fn labelled(mut self, label: &str, every: Duration) -> Self {
        self.label = format!("{label}: ");
        self.every = every;
        self
    }

    /// Starts the bar at `done` of `total` steps.
    pub fn start(&mut self, done: u64, total: u64) {
        if self.mode == LogMode::Auto {
            let bar = ProgressBar::new(total);
            bar.set_style(
                ProgressStyle::with_template("{bar:30.cyan/blue} {pos}/{len} steps, {msg}")
                    .expect("valid template"),
            );
            bar.set_position(done);
            self.bar = Some(bar);
        }
    }

    /// Reports the status (throttled: the bar redraws itself at most ~20 times a second, plain
    /// lines come every 30 s and at the end, JSON lines every 5 s and at the end). The rate
    /// shown and the ETA are those of the last two minutes ([`RecentRate`]; the rate since the
    /// start until that much has run); JSON lines carry both rates.
    pub fn update(&mut self, s: &Status) {
        let recent = self.recent.record(Instant::now(), s.step);
        let rate = recent.unwrap_or(s.steps_per_s);
        let sample = match s.last {
            Some((v, dv)) => format!("<V_par>/V_t = {v:.4}, dV_par/V_t = {dv:.4}"),
            None => "no sample yet".to_string(),
        };
        let text = format!(
            "t = {:.1} tau_s, {:.0} steps/s, ETA {}, {sample}",
            s.t_stokes,
            rate,
            human(s.eta_s(rate))
        );
        let due = |last: &mut Option<Instant>, every: Duration| {
            let now = Instant::now();
            if s.step == s.steps || last.is_none_or(|t| now - t >= every) {
                *last = Some(now);
                true
            } else {
                false
            }
        };
        match self.mode {
            LogMode::Auto => {
                if let Some(bar) = &self.bar {
                    bar.set_position(s.step);
                    if due(&mut self.last_line, Duration::from_millis(200)) {
                        bar.set_message(text);
                    }
                }
            }
            LogMode::Plain => {
                if due(&mut self.last_line, self.every) {
                    eprintln!(
                        "{}step {}/{} ({:.1}%): {text}",
                        self.label,
                        s.step,
                        s.steps,
                        100.0 * s.step as f64 / s.steps as f64
                    );
                }
            }
            LogMode::Json => {
                if due(&mut self.last_line, Duration::from_secs(5)) {
                    json_line(
                        json!({"event": "progress", "step": s.step, "steps": s.steps, "t_over_tau_s": s.t_stokes,
                               "steps_per_s": s.steps_per_s, "steps_per_s_recent": recent, "eta_s": s.eta_s(rate),
                               "v_par_over_vt": s.last.map(|l| l.0), "dv_par_over_vt": s.last.map(|l| l.1)}),
                    );
                }
            }
            LogMode::Quiet => {}
        }
    }

    /// Reports an event (`kind`: `start`, `warning`, `checkpoint`, `output`, `done`, ...).
    pub fn event(&mut self, kind: &str, message: &str) {
        match self.mode {
            LogMode::Auto => match &self.bar {
                Some(bar) => bar.println(format!("{kind}: {message}")),
                None => eprintln!("{kind}: {message}"),
            },
            LogMode::Plain => eprintln!("{}{kind}: {message}", self.label),
            LogMode::Json => json_line(json!({"event": kind, "message": message})),
            LogMode::Quiet => {}
        }
    }

    /// Removes the bar.
    pub fn finish(&mut self) {
        if let Some(bar) = self.bar.take() {
            bar.finish_and_clear();
        }
    }
}

/// Prints one JSON line on standard output; a closed pipe (a reader that went away) is not an
/// error of the run, so write failures are ignored.
pub fn json_line(value: serde_json::Value) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{value}");
    let _ = out.flush();
}

/// A duration in seconds as `1h02m`, `3m05s` or `12s`.
fn human(s: f64) -> String {
    if !s.is_finite() {
        return "-".into();
    }
    let s = s.round() as u64;
    match s {
        0..=59 => format!("{s}s"),
        60..=3599 => format!("{}m{:02}s", s / 60, s % 60),
        _ => format!("{}h{:02}m", s / 3600, (s % 3600) / 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// After a slow start (10 steps/s for 10 minutes, another job on the machine) and two and a
    /// half minutes at 30 steps/s, the recent rate is 30 (the rate since the start: 14) —
    /// the ETA follows the machine's present speed; no rate before 10 s of marks.
    #[test]
    fn the_recent_rate_forgets_a_slow_start() {
        let t0 = Instant::now();
        let mut rate = RecentRate::default();
        let mut step = 0;
        let mut last = None;
        for second in 0..=750u64 {
            if second > 0 {
                step += if second <= 600 { 10 } else { 30 };
            }
            last = rate.record(t0 + Duration::from_secs(second), step);
            if second < 10 {
                assert_eq!(last, None, "at {second} s");
            }
            if second == 300 {
                assert_eq!(last, Some(10.0));
            }
        }
        assert_eq!(last, Some(30.0));
        assert!(rate.marks.len() <= 122, "{} marks", rate.marks.len());
        let since_start = step as f64 / 750.0;
        assert_eq!(since_start, 14.0);
        // marks closer than a second apart are not kept
        let mut dense = RecentRate::default();
        for k in 0..100u64 {
            dense.record(t0 + Duration::from_millis(10 * k), k);
        }
        assert_eq!(dense.marks.len(), 1);
    }
}
