//! The `sedlbm` command line.

mod bench;
mod case;
mod run;
mod verify;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Euler–Lagrange lattice-Boltzmann for dilute sedimenting suspensions (Sungkorn & Derksen 2012).
#[derive(Parser, Debug)]
#[command(name = "sedlbm", version, about, long_about = None)]
pub struct Cli {
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, global = true)]
    threads: Option<usize>,

    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run the verification suite and print measured against expected values.
    Verify(verify::VerifyArgs),
    /// Validate a case and print its parameters in lattice units.
    Case(case::CaseArgs),
    /// Run a case file and write its time series and summary.
    Run(run::RunArgs),
    /// Measure the speed of the kernels and of the coupled step.
    Bench(bench::BenchArgs),
}

/// Parses the command line and runs the command.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    if let Some(n) = cli.threads {
        if n == 0 {
            eprintln!("error: --threads must be at least 1");
            return ExitCode::from(2);
        }
        if let Err(e) = rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
        {
            eprintln!("error: cannot start {n} worker threads: {e}");
            return ExitCode::from(2);
        }
    }
    match cli.command {
        Command::Verify(args) => verify::run(args),
        Command::Case(args) => case::run(args),
        Command::Run(args) => run::run(args),
        Command::Bench(args) => bench::run_command(args),
    }
}
