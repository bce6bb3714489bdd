//! `sedlbm trajectories`: steps a case on the ranks of this job and writes what must not
//! depend on their number (see [`crate::io::trajectories`]).

use crate::cases::file::CaseFile;
use crate::io::trajectories::{run_on_ranks, RanksCheckpoints};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `sedlbm trajectories`.
#[derive(Args, Debug)]
pub struct TrajectoriesArgs {
    /// Case file (TOML).
    file: PathBuf,
    /// Steps to take.
    #[arg(long)]
    steps: u64,
    /// Steps between two statistics samples.
    #[arg(long, default_value_t = 10)]
    every: u64,
    /// Output folder (rank 0 writes particles.csv, statistics.csv and timing.json).
    #[arg(long)]
    out: PathBuf,
    /// Steps between two checkpoints (one file per rank).
    #[arg(long)]
    checkpoint_every: Option<u64>,
    /// Continue from the newest checkpoint all ranks wrote (on the same rank count).
    #[arg(long)]
    resume: bool,
}

/// Runs the command: 0 when written, 1 if a step failed, 2 on bad input.
pub fn run(args: TrajectoriesArgs) -> ExitCode {
    let file = match CaseFile::read(&args.file) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let comm = match super::job_ranks() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    // every rank reports an error (it may be its own); the rank is named where there are several
    let who = match &comm {
        Some(c) => format!("rank {} of {}: ", c.rank(), c.size()),
        None => String::new(),
    };
    let checkpoints = RanksCheckpoints {
        every: args.checkpoint_every,
        resume: args.resume,
    };
    match run_on_ranks(&file, args.steps, args.every, &args.out, comm, &checkpoints) {
        Ok(Some(t)) => {
            eprintln!(
                "{} ranks x {} threads: {:.3} ms per step, communication {:.1}% ({:.0} doubles sent per step and rank)",
                t.ranks,
                t.threads,
                t.seconds_per_step * 1e3,
                100.0 * t.communication_share,
                t.doubles_sent_per_step
            );
            ExitCode::SUCCESS
        }
        Ok(None) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {who}{e}");
            ExitCode::from(1)
        }
    }
}
