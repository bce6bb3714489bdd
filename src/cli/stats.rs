//! `sedlbm stats`: the window statistics of a run folder recomputed from its saved time series
//! (for another window than the run's own).

use crate::io::plots::read_columns;
use crate::statistics::series::{block_average, MIN_BLOCKS};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `sedlbm stats`.
#[derive(Args, Debug)]
pub struct StatsArgs {
    /// A run folder.
    dir: PathBuf,
    /// Start of the averaging window in Stokes times (default: half the series).
    #[arg(long)]
    from: Option<f64>,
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
    let from = args
        .from
        .unwrap_or_else(|| t.last().copied().unwrap_or(0.0) / 2.0);
    let start = t.iter().position(|&x| x >= from - 1e-9).unwrap_or(t.len());
    if t.len() - start < MIN_BLOCKS {
        eprintln!(
            "error: fewer than {MIN_BLOCKS} samples (the block analysis's minimum) at or after t = {from} tau_s (the series ends at {})",
            t.last().copied().unwrap_or(0.0)
        );
        return ExitCode::from(2);
    }
    let mut out = serde_json::Map::new();
    out.insert("from_stokes".into(), from.into());
    let v_par = &cols[1][start..];
    let mut rows = Vec::new();
    for (k, name) in COLUMNS.iter().enumerate().skip(1) {
        rows.push((name.to_string(), block_average(&cols[k][start..])));
    }
    for (k, name) in [(3, "dv_par_over_v_par"), (4, "dv_perp_over_v_par")] {
        let ratio: Vec<f64> = cols[k][start..]
            .iter()
            .zip(v_par)
            .map(|(d, v)| d / v)
            .collect();
        rows.push((name.to_string(), block_average(&ratio)));
    }
    if args.json {
        for (name, e) in &rows {
            out.insert(name.clone(), serde_json::to_value(e).expect("serialise"));
        }
        println!("{}", serde_json::to_string_pretty(&out).expect("serialise"));
    } else {
        println!(
            "window from {from} tau_s, {} samples (±: block-averaging standard error; tau_int in samples)",
            t.len() - start
        );
        for (name, e) in &rows {
            println!(
                "  {name:<20} {:>10.5} ± {:.5}   tau_int {:>6.2}{}",
                e.mean,
                e.stderr,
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
