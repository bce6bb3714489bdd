//! `sedlbm reproduce`: runs one of the paper's studies and writes its report.

use crate::cases::settings::Setting;
use crate::io::campaign::{reproduce, FolderState, StudyOutcome};
use crate::io::cluster::{emit_slurm, Emitted, SlurmOptions};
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
    /// `quick` (smaller boxes and shorter runs; the report says what changed), `paper` (the
    /// paper as printed: 1000 steps per τ_s) or `converged` (the paper's sizes and durations at
    /// the step count issue #15 verifies equivalent).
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
    /// Set a case-file key for every run of the study, e.g.
    /// `--set physics.closures.stress_gradient_gravity=domain_average` (repeatable; the keys
    /// are those of `sedlbm case`). A key the study varies between its runs is refused.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    settings: Vec<String>,
    /// Run nothing: write one case file per run and a Slurm job-array script
    /// (OUT/STUDY/slurm/array.sh) that runs them; `sedlbm collect OUT/STUDY` then writes the
    /// report.
    #[arg(long, conflicts_with = "jobs")]
    emit_slurm: bool,
    /// With --emit-slurm: cores (worker threads) per run, or per rank with --ranks-per-run.
    #[arg(long, default_value_t = 1, requires = "emit_slurm")]
    cpus_per_task: usize,
    /// With --emit-slurm: MPI ranks per run (`srun` over them; a binary built with the `mpi`
    /// feature). Each run's box is cut into that many z-slabs.
    #[arg(long, default_value_t = 1, requires = "emit_slurm")]
    ranks_per_run: usize,
    /// With --emit-slurm: wall-time limit per run, in Slurm's format (e.g. 2-00:00:00); a run
    /// stopped at its limit checkpoints, and submitting the script again continues it.
    #[arg(long, requires = "emit_slurm")]
    time: Option<String>,
    /// With --emit-slurm: the Slurm partition.
    #[arg(long, requires = "emit_slurm")]
    partition: Option<String>,
}

/// Writes the job array of `study`: 0 when written, 2 when it cannot be.
fn emit(study: &crate::studies::Study, args: &ReproduceArgs) -> ExitCode {
    let binary = match std::env::current_exe() {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: cannot find this sedlbm binary: {e}");
            return ExitCode::from(2);
        }
    };
    let opts = SlurmOptions {
        cpus_per_task: args.cpus_per_task,
        ranks_per_run: args.ranks_per_run,
        time: args.time.clone(),
        partition: args.partition.clone(),
        binary,
    };
    match emit_slurm(study, &args.out, &opts) {
        Ok(Emitted { script, runs }) => {
            let count = |s: FolderState| runs.iter().filter(|r| r.1 == s).count();
            eprintln!(
                "{} runs ({} finished, {} to resume, {} to start); submit with `sbatch {}`, then `sedlbm collect {}`",
                runs.len(),
                count(FolderState::Finished),
                count(FolderState::Resumable),
                count(FolderState::Empty),
                script.display(),
                args.out.join(study.name).display()
            );
            outln!("{}", script.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// Runs the command: 0 when the report is written, 1 if a run failed, 2 on bad input, 130/143
/// after a signal (the runs keep their checkpoints).
pub fn run(args: ReproduceArgs) -> ExitCode {
    if args.list {
        for StudyEntry { name, what, .. } in STUDIES {
            outln!("{name:<6} {what}");
        }
        return ExitCode::SUCCESS;
    }
    let name = args.study.clone().expect("clap requires a study");
    let settings: Result<Vec<Setting>, String> =
        args.settings.iter().map(|t| Setting::parse(t)).collect();
    let s = match settings.and_then(|settings| {
        Preset::parse(&args.preset)
            .and_then(|p| study(&name, p))?
            .with_settings(&settings)
    }) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if args.emit_slurm {
        return emit(&s, &args);
    }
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
                outln!("{}", f.display());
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
