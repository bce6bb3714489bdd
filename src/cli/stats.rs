//! `sedlbm stats`: the window statistics of a run folder recomputed from its saved time series
//! (for another window than the run's own), and, given several folders (independent
//! realisations: the same case with other seeds), the mean of each window mean over them with
//! its spread ([`crate::statistics::realisations`]).

use crate::io::plots::read_columns;
use crate::statistics::realisations::RealisationEstimate;
use crate::statistics::series::MIN_BLOCKS;
use crate::statistics::window::{WindowSeries, WindowStatistics};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `sedlbm stats`.
#[derive(Args, Debug)]
pub struct StatsArgs {
    /// Run folders: one, or several realisations of one case (then also their mean and
    /// spread).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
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

/// One run's window: its first and last sample times, samples and statistics.
struct Window {
    from: f64,
    to: f64,
    samples: usize,
    stats: WindowStatistics,
}

/// The window statistics of the run in `dir` between `from` and `to` (see [`StatsArgs`]).
fn window(dir: &Path, from: Option<f64>, to: Option<f64>) -> Result<Window, String> {
    let cols = read_columns(&dir.join("timeseries.csv"), &COLUMNS).map_err(|e| e.to_string())?;
    let t = &cols[0];
    // by default the second half of the series, or of the window up to `--to`
    let from = from.unwrap_or_else(|| to.unwrap_or_else(|| t.last().copied().unwrap_or(0.0)) / 2.0);
    let start = t.iter().position(|&x| x >= from - 1e-9).unwrap_or(t.len());
    // the window ends at the last sample at or before `to`
    let end = to.map_or(t.len(), |to| {
        t.iter().rposition(|&x| x <= to + 1e-9).map_or(0, |k| k + 1)
    });
    if end < start + MIN_BLOCKS {
        return Err(format!(
            "{}: fewer than {MIN_BLOCKS} samples (the block analysis's minimum) in the window from t = {from} tau_s to {} (the series runs from {} to {} tau_s)",
            dir.display(),
            to.map_or("its end".to_string(), |x| format!("{x} tau_s")),
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(0.0)
        ));
    }
    let column = |k: usize| cols[k][start..end].to_vec();
    let series = WindowSeries {
        v_par: column(1),
        v_perp: column(2),
        dv_par: column(3),
        dv_perp: column(4),
    };
    // the window starts at the first sample at or after `from`; the columns are over V_t
    Ok(Window {
        from: t[start],
        to: t[end - 1],
        samples: end - start,
        stats: WindowStatistics::from_series(t[start], &series, 1.0, None),
    })
}

/// Runs the command.
pub fn run(args: StatsArgs) -> ExitCode {
    let windows: Result<Vec<Window>, String> = args
        .dirs
        .iter()
        .map(|d| window(d, args.from, args.to))
        .collect();
    let windows = match windows.and_then(|w| same_window(&args.dirs, w)) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if let [one] = &windows[..] {
        print_one(one, args.json);
    } else {
        print_realisations(&args.dirs, &windows, args.json);
    }
    ExitCode::SUCCESS
}

/// Realisations are averaged over one window: the same folder twice, or windows that start or
/// end at other times (runs of other lengths without `--from`/`--to`, or sampled at other
/// times), are refused.
fn same_window(dirs: &[PathBuf], windows: Vec<Window>) -> Result<Vec<Window>, String> {
    let mut seen = std::collections::BTreeMap::new();
    for d in dirs {
        let key = d.canonicalize().unwrap_or_else(|_| d.clone());
        if let Some(first) = seen.insert(key, d) {
            return Err(format!(
                "{} and {} are the same run folder: each realisation once",
                first.display(),
                d.display()
            ));
        }
    }
    let w0 = &windows[0];
    for (d, w) in dirs.iter().zip(&windows).skip(1) {
        if (w.from - w0.from).abs() > 1e-9 || (w.to - w0.to).abs() > 1e-9 {
            return Err(format!(
                "{} averages from {} to {} tau_s, {} from {} to {}: give --from and --to inside every run's series",
                dirs[0].display(),
                w0.from,
                w0.to,
                d.display(),
                w.from,
                w.to
            ));
        }
    }
    Ok(windows)
}

fn print_one(w: &Window, json: bool) {
    if json {
        let mut out = serde_json::Map::new();
        out.insert("from_stokes".into(), w.from.into());
        out.insert("to_stokes".into(), w.to.into());
        for (name, e) in w.stats.estimates() {
            out.insert(name.into(), serde_json::to_value(e).expect("serialise"));
        }
        outln!("{}", serde_json::to_string_pretty(&out).expect("serialise"));
        return;
    }
    outln!(
        "window from {} to {} tau_s, {} samples (±: block-averaging standard error; tau_int in samples)",
        w.from,
        w.to,
        w.samples
    );
    for (name, e) in w.stats.estimates() {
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

fn print_realisations(dirs: &[PathBuf], windows: &[Window], json: bool) {
    let names = windows[0].stats.estimates().map(|(name, _)| name);
    let over: Vec<RealisationEstimate> = (0..names.len())
        .map(|k| {
            let means: Vec<f64> = windows
                .iter()
                .map(|w| w.stats.estimates()[k].1.mean)
                .collect();
            RealisationEstimate::from_means(&means)
        })
        .collect();
    if json {
        let runs: Vec<serde_json::Value> = dirs
            .iter()
            .zip(windows)
            .map(|(d, w)| {
                let mut run = serde_json::Map::new();
                run.insert("dir".into(), d.display().to_string().into());
                run.insert("from_stokes".into(), w.from.into());
                run.insert("to_stokes".into(), w.to.into());
                for (name, e) in w.stats.estimates() {
                    run.insert(name.into(), serde_json::to_value(e).expect("serialise"));
                }
                run.into()
            })
            .collect();
        let mut mean = serde_json::Map::new();
        for (name, e) in names.iter().zip(&over) {
            mean.insert((*name).into(), serde_json::to_value(e).expect("serialise"));
        }
        let out = serde_json::json!({ "runs": runs, "over_runs": mean });
        outln!("{}", serde_json::to_string_pretty(&out).expect("serialise"));
        return;
    }
    outln!("{} realisations:", windows.len());
    for (k, (d, w)) in dirs.iter().zip(windows).enumerate() {
        outln!(
            "  run {}: {} (window from {} to {} tau_s, {} samples)",
            k + 1,
            d.display(),
            w.from,
            w.to,
            w.samples
        );
    }
    outln!(
        "window means per run (± block error, * no plateau: a lower bound); over the runs: mean ± s/sqrt(N), and s, the spread of one realisation's window mean"
    );
    for (k, name) in names.iter().enumerate() {
        let per_run: Vec<String> = windows
            .iter()
            .map(|w| {
                let e = w.stats.estimates()[k].1;
                format!(
                    "{:.5} ± {}{}",
                    e.mean,
                    e.stderr_text(5),
                    if e.converged { "" } else { "*" }
                )
            })
            .collect();
        let o = &over[k];
        outln!(
            "  {name:<20} {}   mean {:.5} ± {:.5}   s {:.5}",
            per_run.join("   "),
            o.mean,
            o.stderr,
            o.spread
        );
    }
}
