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
    match crate::io::plots::plot_run(&args.dir) {
        Ok(files) => {
            for f in files {
                println!("{}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}
