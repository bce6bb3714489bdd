//! `sedlbm verify`: runs the verification cases and prints the table.

use crate::fluid::{kernel_by_name, FluidKernel, KERNEL_NAMES};
use crate::verification::report::{markdown_table, table_header, table_row, Report};
use crate::verification::suspension::{set_runs_folder, RunsFolder};
use crate::verification::{all_cases, run_cases_until, Check, Row, Suite};
use clap::Args;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

/// Arguments of `sedlbm verify`.
#[derive(Args, Debug)]
pub struct VerifyArgs {
    /// Suite to run: `quick` (the default suite) or `full` (adds heavier variants).
    #[arg(long, default_value = "quick", value_parser = ["quick", "full"])]
    suite: String,
    /// Fluid kernel: a kernel name, or `all` for every kernel of this build.
    #[arg(long, default_value = "reference")]
    kernel: String,
    /// Run only cases whose id matches (substring, or glob with `*` and `?`).
    #[arg(long)]
    only: Option<String>,
    /// Also write the results as JSON to this file.
    #[arg(long)]
    json: Option<std::path::PathBuf>,
    /// Also write the table as markdown to this file (as pasted in the README).
    #[arg(long)]
    markdown: Option<std::path::PathBuf>,
    /// Full suite: the campaign folder of its paper-size suspension runs (`suspension/rz`,
    /// `suspension/segre`: `sedlbm reproduce fig5 --preset paper` runs, ≈ 25 h each on 2
    /// cores). Interrupted runs resume from their checkpoints, finished ones are reused.
    #[arg(long, default_value = "sedlbm-full-suite-runs")]
    runs: std::path::PathBuf,
    /// Full suite: suspension runs at a time.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Full suite: the preset of those runs, `paper` (1000 steps per τ_s) or `converged` (the
    /// paper's sizes at the step count issue #15 verifies; about 20 times cheaper).
    #[arg(long, default_value = "paper", value_parser = ["paper", "converged"])]
    preset: String,
}

/// Runs the command; exit code 0 when every check passes, 1 when one fails, 2 on bad input.
pub fn run(args: VerifyArgs) -> ExitCode {
    let suite = Suite::parse(&args.suite).expect("clap restricts the suite names");
    let names: Vec<&str> = if args.kernel == "all" {
        KERNEL_NAMES.to_vec()
    } else {
        vec![args.kernel.as_str()]
    };
    let mut kernels: Vec<Box<dyn FluidKernel>> = Vec::new();
    for name in names {
        match kernel_by_name(name) {
            Ok(k) => kernels.push(k),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        }
    }
    if let Some(pattern) = &args.only {
        if !all_cases()
            .iter()
            .any(|c| c.in_suite(suite) && c.matches(pattern))
        {
            eprintln!(
                "error: no case of the {} suite matches '{pattern}' (try `--suite full`, or a shorter pattern such as 'shear_wave')",
                suite.name()
            );
            return ExitCode::from(2);
        }
    }
    for (path, what) in [
        (&args.json, "JSON report"),
        (&args.markdown, "markdown table"),
    ] {
        if let Some(path) = path {
            if let Err(e) = crate::io::atomic::check_writable(path) {
                eprintln!("error: cannot write the {what} to {}: {e}", path.display());
                return ExitCode::from(2);
            }
        }
    }

    // the paper-size suspension runs stop on SIGINT/SIGTERM after a checkpoint and resume
    let long_runs = all_cases().iter().any(|c| {
        c.suite == Suite::Full
            && c.name.starts_with("suspension/")
            && c.in_suite(suite)
            && args.only.as_deref().is_none_or(|p| c.matches(p))
    });
    let mut interrupted: Option<Arc<dyn Fn() -> Option<i32> + Send + Sync>> = None;
    if long_runs {
        let stop: Arc<dyn Fn() -> Option<i32> + Send + Sync> =
            match super::signals::stop_on_signals() {
                Ok(stop) => Arc::new(stop),
                Err(code) => return code,
            };
        eprintln!(
            "note: the full suite's suspension cases run the paper-size campaigns fig5 and fig6 in {} ({} at a time; about 25 h per run on 2 cores). Ctrl-C stops them after a checkpoint; rerun to resume.",
            args.runs.display(),
            args.jobs.max(1)
        );
        set_runs_folder(RunsFolder {
            path: args.runs.clone(),
            jobs: args.jobs.max(1),
            preset: crate::studies::Preset::parse(&args.preset)
                .expect("clap restricts the preset names"),
            stop: Arc::clone(&stop),
        });
        interrupted = Some(stop);
    }

    let start = Instant::now();
    outln!("{}", table_header());
    let mut rows = Vec::new();
    let signal = || interrupted.as_ref().and_then(|stop| stop());
    for kernel in &kernels {
        rows.extend(run_cases_until(
            suite,
            args.only.as_deref(),
            kernel.as_ref(),
            |row| {
                outln!("{}", table_row(row));
            },
            &|| signal().is_some(),
        ));
    }
    if let Some(signal) = signal() {
        eprintln!(
            "interrupted by signal {signal} after {} rows: the suspension runs in {} resume when the suite is run again",
            rows.len(),
            args.runs.display()
        );
        if let Err(code) = write_reports(&args, suite, &rows) {
            return code;
        }
        return ExitCode::from((128 + signal).clamp(0, 255) as u8);
    }
    let checks = rows.iter().filter(|r| r.check != Check::Report).count();
    let failed: Vec<&str> = rows
        .iter()
        .filter(|r| !r.pass)
        .map(|r| r.id.as_str())
        .collect();
    outln!(
        "\n{} rows: {} checks, {} passed, {} failed, {} reported for information; {:.1} s",
        rows.len(),
        checks,
        checks - failed.len(),
        failed.len(),
        rows.len() - checks,
        start.elapsed().as_secs_f64()
    );
    if let Err(code) = write_reports(&args, suite, &rows) {
        return code;
    }
    if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        eprintln!("FAILED: {}", failed.join(", "));
        ExitCode::from(1)
    }
}

/// Writes the `--json` and `--markdown` files of the rows so far.
fn write_reports(args: &VerifyArgs, suite: Suite, rows: &[Row]) -> Result<(), ExitCode> {
    if let Some(path) = &args.json {
        let report = Report {
            suite: suite.name().to_string(),
            cases: rows.to_vec(),
        };
        if let Err(e) = crate::io::atomic::write_json(path, &report) {
            eprintln!(
                "error: cannot write the JSON report to {}: {e}",
                path.display()
            );
            return Err(ExitCode::from(2));
        }
    }
    if let Some(path) = &args.markdown {
        if let Err(e) = crate::io::atomic::write(path, markdown_table(rows).as_bytes()) {
            eprintln!(
                "error: cannot write the markdown table to {}: {e}",
                path.display()
            );
            return Err(ExitCode::from(2));
        }
    }
    Ok(())
}
