//! `sedlbm reproduce`: runs one of the paper's studies and writes its report.

use crate::io::campaign::{reproduce, StudyOutcome};
use crate::studies::{study, Preset, StudyEntry, STUDIES};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `sedlbm reproduce`.
#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// The study (`--list` shows them).
    #[arg(required_unless_present = "list")]
    study: Option<String>,
    /// `quick` (smaller boxes and shorter runs; the report says what changed) or `paper`.
    #[arg(long, default_value = "quick")]
    preset: String,
    /// Output folder; the study writes into OUT/STUDY.
    #[arg(long, default_value = "studies")]
    out: PathBuf,
    /// Runs at a time (the worker threads are shared among them).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// List the studies.
    #[arg(long)]
    list: bool,
}

/// Runs the command: 0 when the report is written, 1 if a run failed, 2 on bad input, 130/143
/// after a signal (the runs keep their checkpoints).
pub fn run(args: ReproduceArgs) -> ExitCode {
    if args.list {
        for StudyEntry { name, what, .. } in STUDIES {
            println!("{name:<6} {what}");
        }
        return ExitCode::SUCCESS;
    }
    let name = args.study.expect("clap requires a study");
    let s = match Preset::parse(&args.preset).and_then(|p| study(&name, p)) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if args.jobs == 0 {
        eprintln!("error: --jobs must be at least 1");
        return ExitCode::from(2);
    }
    let stop = match super::signals::stop_on_signals() {
        Ok(stop) => stop,
        Err(code) => return code,
    };
    match reproduce(&s, &args.out, args.jobs, &stop, &|line| eprintln!("{line}")) {
        Ok(StudyOutcome::Completed { files }) => {
            for f in files {
                println!("{}", f.display());
            }
            ExitCode::SUCCESS
        }
        Ok(StudyOutcome::Interrupted { signal }) => ExitCode::from(128 + signal as u8),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}
