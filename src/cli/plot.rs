//! `sedlbm plot`: redoes the plots of a run folder.

use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `sedlbm plot`.
#[derive(Args, Debug)]
pub struct PlotArgs {
    /// A run folder (`sedlbm run --out DIR`).
    dir: PathBuf,
}

/// Runs the command.
pub fn run(args: PlotArgs) -> ExitCode {
    super::report_files(crate::io::plots::plot_run(&args.dir), 2)
}
