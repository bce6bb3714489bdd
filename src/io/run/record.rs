//! The run's statistical record: the time series (`timeseries.csv`, kept whole in the
//! checkpoint so that a resumed run rewrites it), and over the averaging window the δV_∥
//! correlation and the velocity histograms (`correlation.csv`, `histogram.csv`). The window
//! means of `summary.json` are formed from it.

use super::observer::{LineFile, Observation, Observer, RunContext, SampleSteps};
use super::{csv_line, output_error, RunError, CSV_HEADER, TIMESERIES};
use crate::io::atomic;
use crate::io::checkpoint::Checkpoint;
use crate::io::progress::Progress;
use crate::statistics::window::{
    CorrelationAccumulator, CorrelationSummary, HistogramAccumulator, WindowStatistics, HISTOGRAMS,
};
use crate::statistics::Snapshot;

/// Accumulator name of the window start (in steps) the accumulators were summed for.
const WINDOW_START: &str = "window_start_step";

/// The time series and the window accumulators.
pub struct Record {
    /// The samples so far.
    pub samples: Vec<Snapshot>,
    correlation: CorrelationAccumulator,
    histograms: HistogramAccumulator,
    window_start: u64,
    sampled: SampleSteps,
    /// `timeseries.csv`, opened for appending by the root.
    csv: Option<LineFile>,
}

impl Record {
    /// An empty record of the run `ctx`.
    pub fn new(ctx: &RunContext) -> Self {
        Self {
            samples: Vec::new(),
            correlation: CorrelationAccumulator::default(),
            histograms: HistogramAccumulator::default(),
            window_start: ctx.window_start,
            sampled: ctx.samples(),
            csv: None,
        }
    }

    /// The window means with standard errors and the correlation, as `summary.json` has them.
    pub fn window(&self, ctx: &RunContext) -> WindowStatistics {
        WindowStatistics::new(
            &self.samples,
            self.window_start,
            ctx.steps_per_stokes,
            ctx.case.v_t,
            self.correlation.summary(ctx.case.r_p, ctx.case.phi),
        )
    }

    /// `(⟨V_∥⟩/V_t, ΔV_∥/V_t)` of the last sample, for the progress line.
    pub fn last(&self, v_t: f64) -> Option<(f64, f64)> {
        self.samples.last().map(|l| (l.v_par / v_t, l.dv_par / v_t))
    }
}

/// The time-averaged correlation of δV_∥ as CSV.
fn correlation_csv(c: &CorrelationSummary) -> String {
    let mut s = String::from("r_over_h,r_over_separation,c_horizontal,c_vertical\n");
    for (r, (h, v)) in c.horizontal.iter().zip(&c.vertical).enumerate() {
        s.push_str(&format!("{r},{},{h},{v}\n", r as f64 / c.separation));
    }
    s
}

impl Observer for Record {
    fn due(&self, n: u64, _stopping: bool) -> bool {
        self.sampled.contains(n)
    }

    fn restore(&mut self, c: &Checkpoint, ctx: &RunContext) -> Result<Vec<String>, RunError> {
        let bad = |e: String| RunError::Resume(format!("{}: {e}", ctx.out.display()));
        self.correlation = CorrelationAccumulator::from_arrays(&c.accumulators).map_err(bad)?;
        self.histograms = HistogramAccumulator::from_arrays(&c.accumulators).map_err(bad)?;
        self.samples = c.samples.clone();
        let stored = c
            .accumulators
            .iter()
            .find(|(k, _)| k == WINDOW_START)
            .and_then(|(_, v)| v.first().copied());
        let mut warnings = Vec::new();
        if stored.is_some_and(|w| w as u64 != self.window_start) {
            warnings.push(format!(
                "the averaging window now starts at step {} instead of {}: the correlation and histograms restart with the next sample (the window means are recomputed from the time series)",
                self.window_start,
                stored.unwrap_or_default()
            ));
            self.correlation = CorrelationAccumulator::default();
            self.histograms = HistogramAccumulator::default();
        }
        Ok(warnings)
    }

    fn start(&mut self, ctx: &RunContext, _resumed_at: Option<u64>) -> Result<(), RunError> {
        if !ctx.root {
            return Ok(());
        }
        // the time series as the checkpoint knows it (later lines of an interrupted run are redone)
        let path = ctx.out.join(TIMESERIES);
        let mut text = format!("{CSV_HEADER}\n");
        for snap in &self.samples {
            text.push_str(&csv_line(snap, ctx.steps_per_stokes, ctx.case.v_t));
            text.push('\n');
        }
        self.csv = Some(LineFile::start(path, &text)?);
        Ok(())
    }

    fn observe(&mut self, at: &Observation) -> Result<(), RunError> {
        let snap = *at.snapshot();
        self.samples.push(snap);
        if at.step >= self.window_start {
            self.correlation.add(at.system, at.velocities());
            self.histograms.add(at.velocities(), at.ctx.case.v_t);
        }
        if let Some(csv) = &mut self.csv {
            csv.line(&csv_line(&snap, at.ctx.steps_per_stokes, at.ctx.case.v_t))?;
        }
        Ok(())
    }

    fn save(&self, into: &mut Checkpoint) {
        into.samples = self.samples.clone();
        into.accumulators.extend(self.correlation.to_arrays());
        into.accumulators.extend(self.histograms.to_arrays());
        into.accumulators
            .push((WINDOW_START.to_string(), vec![self.window_start as f64]));
    }

    fn finish(&mut self, at: &Observation, _progress: &mut Progress) -> Result<(), RunError> {
        self.csv = None;
        let ctx = at.ctx;
        if !ctx.root {
            return Ok(());
        }
        if let Some(c) = self.correlation.summary(ctx.case.r_p, ctx.case.phi) {
            let path = ctx.out.join("correlation.csv");
            atomic::write(&path, correlation_csv(&c).as_bytes()).map_err(output_error(&path))?;
        }
        if let Some(rows) = self.histograms.densities() {
            let mut text = format!("bin_start,bin_end,{}\n", HISTOGRAMS.join(","));
            for (a, b, d) in rows {
                text.push_str(&format!("{a},{b},{},{},{},{}\n", d[0], d[1], d[2], d[3]));
            }
            let path = ctx.out.join("histogram.csv");
            atomic::write(&path, text.as_bytes()).map_err(output_error(&path))?;
        }
        Ok(())
    }
}
