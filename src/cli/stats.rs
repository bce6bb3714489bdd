//! `sedlbm stats`: the window statistics of a run folder recomputed from its saved time series
//! (for another window than the run's own).

use crate::io::plots::read_columns;
use crate::statistics::series::MIN_BLOCKS;
use crate::statistics::window::{WindowSeries, WindowStatistics};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `sedlbm stats`.
#[derive(Args, Debug)]
pub struct StatsArgs {
    /// A run folder.
    dir: PathBuf,
    /// Start of the averaging window in Stokes times (default: half the series, or half of
    /// `--to`).
    #[arg(long)]
    from: Option<f64>,
    /// End of the averaging window in Stokes times (default: the end of the series).
    #[arg(long)]
    to: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

const COLUMNS: [&str; 5] = [
    "t_over_tau_s",
    "v_par_over_vt",
    "v_perp_over_vt",
    "dv_par_over_vt",
    "dv_perp_over_vt",
];

/// Runs the command.
pub fn run(args: StatsArgs) -> ExitCode {
    let cols = match read_columns(&args.dir.join("timeseries.csv"), &COLUMNS) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let t = &cols[0];
    // by default the second half of the series, or of the window up to `--to`
    let from = args
        .from
        .unwrap_or_else(|| args.to.unwrap_or_else(|| t.last().copied().unwrap_or(0.0)) / 2.0);
    let start = t.iter().position(|&x| x >= from - 1e-9).unwrap_or(t.len());
    // the window ends at the last sample at or before `to`
    let end = args.to.map_or(t.len(), |to| {
        t.iter().rposition(|&x| x <= to + 1e-9).map_or(0, |k| k + 1)
    });
    if end < start + MIN_BLOCKS {
        eprintln!(
            "error: fewer than {MIN_BLOCKS} samples (the block analysis's minimum) in the window from t = {from} tau_s to {} (the series runs from {} to {} tau_s)",
            args.to.map_or("its end".to_string(), |x| format!("{x} tau_s")),
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(0.0)
        );
        return ExitCode::from(2);
    }
    // the window starts at the first sample at or after `from`
    let from = t[start];
    let to = t[end - 1];
    let window = |k: usize| cols[k][start..end].to_vec();
    let series = WindowSeries {
        v_par: window(1),
        v_perp: window(2),
        dv_par: window(3),
        dv_perp: window(4),
    };
    // the columns are over V_t already
    let stats = WindowStatistics::from_series(from, &series, 1.0, None);
    if args.json {
        let mut out = serde_json::Map::new();
        out.insert("from_stokes".into(), from.into());
        out.insert("to_stokes".into(), to.into());
        for (name, e) in stats.estimates() {
            out.insert(name.into(), serde_json::to_value(e).expect("serialise"));
        }
        outln!("{}", serde_json::to_string_pretty(&out).expect("serialise"));
    } else {
        outln!(
            "window from {from} to {to} tau_s, {} samples (±: block-averaging standard error; tau_int in samples)",
            end - start
        );
        for (name, e) in stats.estimates() {
            outln!(
                "  {name:<20} {:>10.5} ± {}   tau_int {:>6.2}{}",
                e.mean,
                e.stderr_text(5),
                e.correlation_time,
                if e.converged {
                    ""
                } else {
                    "   (no plateau: series too short)"
                }
            );
        }
    }
    ExitCode::SUCCESS
}
