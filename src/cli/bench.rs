//! `sedlbm bench`: measures the kernels and the coupled step (see [`crate::benchmark`]).

use crate::benchmark::peer::PeerSetup;
use crate::benchmark::{markdown, run, BenchOptions};
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// Arguments of `sedlbm bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Fewer, shorter samples: the whole run in under two minutes.
    #[arg(long)]
    quick: bool,
    /// Also write the results as JSON to this file.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Also write the tables as markdown to this file (as pasted in the README).
    #[arg(long)]
    markdown: Option<PathBuf>,
    /// Compare with lbmpy's in-place D3Q19 kernel, run by this Python interpreter (one with
    /// lbmpy 2.0 installed, e.g. /tmp/lbmpy-venv/bin/python), alternating with the fast kernel.
    #[arg(long)]
    peer_python: Option<PathBuf>,
    /// The peer's benchmark script.
    #[arg(long, default_value = "../shared/bench/lbmpy_bench.py")]
    peer_script: PathBuf,
}

fn check_writable(path: &Option<PathBuf>, what: &str) -> Result<(), ExitCode> {
    if let Some(p) = path {
        if let Err(e) = crate::io::atomic::check_writable(p) {
            eprintln!("error: cannot write the {what} to {}: {e}", p.display());
            return Err(ExitCode::from(2));
        }
    }
    Ok(())
}

/// Runs the command; exit code 0 on success, 2 on bad input.
pub fn run_command(args: BenchArgs) -> ExitCode {
    if let Err(code) = check_writable(&args.json, "JSON report")
        .and_then(|_| check_writable(&args.markdown, "markdown tables"))
    {
        return code;
    }
    let peer = match &args.peer_python {
        Some(python) => {
            if !args.peer_script.is_file() {
                eprintln!(
                    "error: the peer script {} does not exist (--peer-script)",
                    args.peer_script.display()
                );
                return ExitCode::from(2);
            }
            Some(PeerSetup {
                python: python.clone(),
                script: args.peer_script.clone(),
                // the issue #16 grids; the quick run the smaller alone
                sizes: if args.quick { vec![64] } else { vec![64, 128] },
            })
        }
        None => None,
    };
    let options = BenchOptions {
        threads: rayon::current_num_threads(),
        quick: args.quick,
        peer,
    };
    let start = Instant::now();
    eprintln!(
        "sedlbm bench on {} thread(s){}",
        options.threads,
        if options.quick { ", quick" } else { "" }
    );
    let report = run(&options, |line| {
        eprintln!("[{:6.1} s] {line}", start.elapsed().as_secs_f64())
    });
    let md = markdown(&report);
    outln!("{md}");
    if let Some(p) = &args.json {
        if let Err(e) = crate::io::atomic::write_json(p, &report) {
            eprintln!("error: cannot write {}: {e}", p.display());
            return ExitCode::from(2);
        }
    }
    if let Some(p) = &args.markdown {
        if let Err(e) = crate::io::atomic::write(p, md.as_bytes()) {
            eprintln!("error: cannot write {}: {e}", p.display());
            return ExitCode::from(2);
        }
    }
    eprintln!("done in {:.1} s", start.elapsed().as_secs_f64());
    ExitCode::SUCCESS
}
