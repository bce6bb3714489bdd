//! `sedlbm run`: runs a case file into an output folder, or resumes one.

use crate::cases::file::CaseFile;
use crate::io::progress::{json_line, LogMode, Progress};
use crate::io::ranks::RunRanks;
use crate::io::run::run_case_on_ranks;
use crate::io::run::RESOLVED_CASE;
use crate::io::{RunOptions, RunOutcome};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `sedlbm run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Case file (TOML); not with --resume, which reads the run's own resolved case.
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    file: Option<PathBuf>,
    /// Output folder (created if missing; must not hold another run).
    #[arg(long, required_unless_present = "resume")]
    out: Option<PathBuf>,
    /// Continue the run in this folder from its checkpoint.
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    resume: Option<PathBuf>,
    /// No progress output (errors are still printed).
    #[arg(long, conflicts_with = "json_log")]
    quiet: bool,
    /// Progress and events as JSON lines on standard output.
    #[arg(long)]
    json_log: bool,
}

/// Runs the command: 0 on success, 1 if the simulation failed, 2 on bad input or an unusable
/// folder, 130 or 143 after a checkpoint on SIGINT or SIGTERM. Under `mpirun -np N` (feature
/// `mpi`) every rank runs it; rank 0 prints the progress and the one error message, which
/// names the failing rank.
pub fn run(args: RunArgs, cli_threads: Option<usize>) -> ExitCode {
    let (case_path, out, resume) = match (&args.resume, &args.file, &args.out) {
        (Some(dir), _, _) => (dir.join(RESOLVED_CASE), dir.clone(), true),
        (None, Some(file), Some(out)) => (file.clone(), out.clone(), false),
        _ => unreachable!("clap requires a case file and --out, or --resume"),
    };
    let ranks = match super::job_ranks() {
        Ok(comm) => RunRanks::new(comm),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let file = match CaseFile::read(&case_path) {
        Ok(f) => f,
        Err(e) => {
            if ranks.is_root() {
                eprintln!("error: {e}");
            }
            return ExitCode::from(2);
        }
    };
    let stop = match super::signals::stop_on_signals() {
        Ok(stop) => stop,
        Err(code) => return code,
    };
    let mode = if args.quiet || !ranks.is_root() {
        LogMode::Quiet
    } else if args.json_log {
        LogMode::Json
    } else {
        LogMode::Auto
    };
    let go = || {
        run_case_on_ranks(
            &file,
            &out,
            RunOptions {
                resume,
                stop: &stop,
                progress: Progress::new(mode),
            },
            &ranks,
        )
    };
    // numerics.threads applies unless --threads was given
    let result = match (cli_threads, file.numerics.threads) {
        (None, Some(n)) => match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
            Ok(pool) => pool.install(go),
            Err(e) => {
                eprintln!("error: cannot start {n} worker threads: {e}");
                return ExitCode::from(2);
            }
        },
        _ => go(),
    };
    match result {
        Ok(RunOutcome::Completed(summary)) => {
            let w = &summary.window;
            let pm = |e: &crate::statistics::series::SeriesEstimate| e.mean_pm_stderr(5);
            let xi = w.correlation.as_ref().map_or(String::new(), |c| {
                format!(
                    ", xi/separation = {} (horizontal), {} (vertical)",
                    c.xi_horizontal_over_separation
                        .map_or("-".into(), |x| format!("{x:.3}")),
                    c.xi_vertical_over_separation
                        .map_or("-".into(), |x| format!("{x:.3}"))
                )
            });
            let text = format!(
                "{} steps ({} in this process, {:.1} s, {:.0} steps/s); from {} tau_s, {} samples (±: block-averaging standard error, *: no plateau, a lower bound): <V_par>/V_t = {}, dV_par/V_t = {}, dV_perp/V_t = {}{xi}; results in {}",
                summary.steps,
                summary.steps_this_process,
                summary.wall_s,
                summary.steps_per_s,
                w.from_stokes,
                w.v_par_over_vt.samples,
                pm(&w.v_par_over_vt),
                pm(&w.dv_par_over_vt),
                pm(&w.dv_perp_over_vt),
                out.display()
            );
            match mode {
                LogMode::Quiet => {}
                LogMode::Json => json_line(
                    serde_json::json!({"event": "done", "message": text, "summary": *summary}),
                ),
                _ => eprintln!("done: {text}"),
            }
            ExitCode::SUCCESS
        }
        Ok(RunOutcome::Interrupted { signal, .. }) => ExitCode::from(128 + signal as u8),
        Err(e) => {
            // every rank holds the same error; one message
            if ranks.is_root() {
                eprintln!("error: {e}");
            }
            ExitCode::from(if e.is_simulation() { 1 } else { 2 })
        }
    }
}
