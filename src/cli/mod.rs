//! The `sedlbm` command line.

/// `println!` for a command's standard output: a closed pipe (`sedlbm case | head -3`) ends the
/// command quietly instead of panicking (see [`write_stdout`]).
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*), true)
    };
}

/// `print!` for a command's standard output (see [`outln`]).
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*), false)
    };
}

mod bench;
mod case;
mod collect;
mod init;
mod plot;
mod reproduce;
mod run;
mod signals;
mod stats;
mod trajectories;
mod verify;

use crate::coupling::decomposition::Communicator;
use clap::{Parser, Subcommand};
use std::process::ExitCode;
use std::sync::Arc;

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
    /// Write a commented case file from a preset.
    Init(init::InitArgs),
    /// Validate a case and print its parameters in lattice units.
    Case(case::CaseArgs),
    /// Run a case file into an output folder (or resume one).
    Run(run::RunArgs),
    /// Redo the plots of a run folder.
    Plot(plot::PlotArgs),
    /// Window statistics of a run folder from its saved time series.
    Stats(stats::StatsArgs),
    /// Run one of the paper's studies and write its report.
    Reproduce(reproduce::ReproduceArgs),
    /// Write a study's report from runs that ran elsewhere (`reproduce --emit-slurm`).
    Collect(collect::CollectArgs),
    /// Step a case on the ranks of this job (`mpirun -np N`, `mpi` feature) and write the
    /// particles, statistics and phase times, which must not depend on the rank count.
    Trajectories(trajectories::TrajectoriesArgs),
    /// Measure the speed of the kernels and of the coupled step.
    Bench(bench::BenchArgs),
}

/// The ranks of this job: MPI's world with the `mpi` feature under `mpirun`, else none.
pub(crate) fn job_ranks() -> Result<Option<Arc<dyn Communicator>>, String> {
    #[cfg(feature = "mpi")]
    {
        let world = crate::coupling::mpi_ranks::MpiRanks::init()?;
        if world.size() > 1 {
            return Ok(Some(Arc::new(world)));
        }
        // one rank: the whole box (MPI is finalised when `world` is dropped here)
        Ok(None)
    }
    #[cfg(not(feature = "mpi"))]
    Ok(None)
}

/// Prints the files a command wrote, one a line, and exits with 0; or prints the error and
/// exits with `failure`.
fn report_files<E: std::fmt::Display>(
    written: Result<Vec<std::path::PathBuf>, E>,
    failure: u8,
) -> ExitCode {
    match written {
        Ok(files) => {
            for f in files {
                outln!("{}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(failure)
        }
    }
}

/// Standard output has failed (its reader went away): nothing more is written to it.
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Writes to standard output (a line with `newline`) and flushes. A reader that went away
/// (`EPIPE`, `sedlbm case | head -3`) ends the output, not the command: later writes are
/// dropped and the command finishes its work (a `verify` its checks and its `--json` and
/// `--markdown` files) with its own exit status, without the panic of `println!`. Another
/// write error is reported once on standard error, and the output ends the same way.
pub(crate) fn write_stdout(args: std::fmt::Arguments, newline: bool) {
    use std::io::Write;
    use std::sync::atomic::Ordering;
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    let written = if newline {
        writeln!(out, "{args}")
    } else {
        write!(out, "{args}")
    }
    .and_then(|_| out.flush());
    if let Err(e) = written {
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
        if e.kind() != std::io::ErrorKind::BrokenPipe {
            eprintln!("error: cannot write to standard output: {e}; the output ends here");
        }
    }
}

/// Parses the command line and runs the command.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = cli.threads {
        if n == 0 {
            eprintln!("error: --threads must be at least 1");
            return ExitCode::from(2);
        }
        builder = builder.num_threads(n);
    }
    let pool = match builder.build() {
        Ok(pool) => pool,
        Err(e) => {
            eprintln!("error: cannot start the worker threads: {e}");
            return ExitCode::from(2);
        }
    };
    // The command runs on a worker of the pool: its parallel loops then start without waking
    // the pool from outside (a context switch per loop, a quarter of a small case's step).
    pool.install(|| match cli.command {
        Command::Verify(args) => verify::run(args),
        Command::Case(args) => case::run(args),
        Command::Init(args) => init::run(args),
        Command::Run(args) => run::run(args, cli.threads),
        Command::Plot(args) => plot::run(args),
        Command::Reproduce(args) => reproduce::run(args),
        Command::Stats(args) => stats::run(args),
        Command::Collect(args) => collect::run(args),
        Command::Trajectories(args) => trajectories::run(args),
        Command::Bench(args) => bench::run_command(args),
    })
}
