//! `sedlbm run`: runs a case file and writes its results.

use crate::io::{run_case, RunError};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `sedlbm run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Case file (TOML).
    file: PathBuf,
    /// Output folder (created if missing).
    #[arg(long)]
    out: PathBuf,
    /// No progress lines.
    #[arg(long)]
    quiet: bool,
}

/// Runs the command: 0 on success, 1 if the simulation failed, 2 on bad input.
pub fn run(args: RunArgs) -> ExitCode {
    let file = match super::case::load(Some(&args.file)) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let quiet = args.quiet;
    match run_case(&file, &args.out, |line| {
        if !quiet {
            eprintln!("{line}");
        }
    }) {
        Ok(summary) => {
            if !quiet {
                eprintln!(
                    "done: {} steps in {:.1} s; second half: <V_par>/V_t = {:.5}, dV_par/V_t = {:.5}, dV_perp/V_t = {:.5}; results in {}",
                    summary.steps,
                    summary.wall_s,
                    summary.second_half.v_par_over_vt,
                    summary.second_half.dv_par_over_vt,
                    summary.second_half.dv_perp_over_vt,
                    args.out.display()
                );
            }
            ExitCode::SUCCESS
        }
        Err(e @ RunError::Simulation { .. }) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
