//! Running a case into an output folder, resumably, on one process or on the ranks of an
//! MPI job (issue #19).
//!
//! A run folder holds `case.resolved.toml` (the case with every default filled in, plus
//! `[derived]` lattice parameters and `[build]` provenance with the rank count),
//! `timeseries.csv`, the checkpoint (`checkpoint.bin`, or one file per rank,
//! [`crate::io::ranks`]), VTK output under `vtk/` with `fluid.pvd` and `particles.pvd`, and at
//! the end `summary.json`, `velocities.csv` and the plots. Every file is written atomically
//! ([`super::atomic`]) except the time series, which is appended line by line and rewritten
//! from the checkpoint's samples on resume, so an interrupted run loses nothing that the last
//! checkpoint holds and a resumed run ends bit-identical to an uninterrupted one.
//!
//! The loop ([`run_case_on_ranks`]) is a short driver: it steps the system and hands it to
//! the [`observer::Observer`]s that are due; each has its cadence, its rank role and its share of
//! the checkpoint. On `N` ranks every rank runs every observer on the particles of all ranks
//! (gathered in the one list's order), rank 0 writes the files, and everything but the wall
//! times and the rank count is byte-identical to a one-process run.

mod folder;
pub mod observer;
mod outputs;
mod record;
mod stability;

pub use stability::{check_stability, STABILITY_CHECK_EVERY};

use super::checkpoint;
use super::progress::{Progress, Status};
use super::ranks::{AgreedError, RunRanks};
use crate::cases::file::CaseFile;
use crate::cases::setup::{build_rank_system, initial_positions};
use crate::cases::{derive, LatticeCase};
use crate::coupling::CoupledSystem;
use crate::fluid::kernel_by_name;
use crate::fluid::parallel::with_workers_awake;
use crate::provenance::Build;
use crate::statistics::window::WindowStatistics;
use crate::statistics::Snapshot;
use folder::Checkpoints;
use observer::{Observation, Observer, Role, RunContext};
use record::Record;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

/// Name of the resolved case inside a run folder.
pub const RESOLVED_CASE: &str = "case.resolved.toml";
const TIMESERIES: &str = "timeseries.csv";
/// The final positions' structure factor and sub-box number variance (issue #17 item 5).
pub const MICROSTRUCTURE: &str = "microstructure.csv";
/// `S(2π/L)` and the sub-box number variance at every sample (issue #17 item 5).
pub const MICROSTRUCTURE_SERIES: &str = "microstructure_series.csv";
/// The final positions' pair distributions (isotropic, horizontal, vertical; lattice units).
pub const PAIR_DISTRIBUTION: &str = "pair_distribution.csv";
/// Header of `timeseries.csv`.
pub const CSV_HEADER: &str = "t_over_tau_s,v_par_over_vt,v_perp_over_vt,dv_par_over_vt,dv_perp_over_vt,fluid_momentum,particle_momentum,mass";
/// Why a run did not complete.
#[derive(Debug, Error)]
pub enum RunError {
    /// The case is invalid (nothing was run).
    #[error("{0}")]
    Case(String),
    /// The output folder cannot be written.
    #[error("cannot write to {path}: {source} (choose a writable --out folder)")]
    Output {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The folder holds another run, or the checkpoint to resume cannot be used.
    #[error("{0}")]
    Resume(String),
    /// The simulation failed (non-finite values, runaway velocities, an impossible volume
    /// fraction).
    #[error("step {step}: {message}")]
    Simulation {
        /// Step at which it failed.
        step: u64,
        /// What happened and where.
        message: String,
    },
    /// Another rank failed, or this one, on a decomposed run: the failing rank's error as
    /// every rank reports it (each rank returns it; rank 0 prints it).
    #[error("rank {rank} of {size}: {message}")]
    OnRank {
        /// The rank that failed (the first in rank order).
        rank: usize,
        /// Ranks of the job.
        size: usize,
        /// Whether the simulation failed (exit code 1) rather than the input or the folder (2).
        simulation: bool,
        /// Its message.
        message: String,
    },
}

impl RunError {
    /// Whether the simulation itself failed (the command's exit code 1; 2 otherwise).
    pub fn is_simulation(&self) -> bool {
        matches!(
            self,
            RunError::Simulation { .. }
                | RunError::OnRank {
                    simulation: true,
                    ..
                }
        )
    }
}

/// Collective on a decomposed run: `result` where every rank succeeded, otherwise on every rank
/// the first failing rank's error ([`RunError::OnRank`]); on one process `result` itself.
pub fn agree<T>(ranks: &RunRanks, result: Result<T, RunError>) -> Result<T, RunError> {
    if ranks.size() == 1 {
        return result;
    }
    let local = result.map_err(|e| (u8::from(e.is_simulation()), e.to_string()));
    ranks.agree(local).map_err(
        |AgreedError {
             rank,
             class,
             message,
         }| RunError::OnRank {
            rank,
            size: ranks.size(),
            simulation: class == 1,
            message,
        },
    )
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// The build that finished the run.
    pub build: Build,
    /// Ranks of the job that finished the run (1: one process).
    pub ranks: usize,
    /// The case in lattice units.
    pub lattice: LatticeCase,
    /// Steps of the run.
    pub steps: u64,
    /// Steps this process ran (fewer than `steps` after a resume).
    pub steps_this_process: u64,
    /// Wall time of this process's steps in seconds.
    pub wall_s: f64,
    /// Coupled steps per second in this process.
    pub steps_per_s: f64,
    /// Fingerprint of the final state ([`CoupledSystem::state_hash`], hex).
    pub state_hash: String,
    /// The last sample.
    pub last: Snapshot,
    /// Means over the averaging window with standard errors, and the δV_∥ correlation.
    pub window: WindowStatistics,
    /// The frame of the reported velocities.
    pub frame: &'static str,
}

/// How a run ended without error.
#[derive(Debug)]
pub enum RunOutcome {
    /// It ran to the end.
    Completed(Box<RunSummary>),
    /// A signal stopped it after a checkpoint at `step`.
    Interrupted {
        /// Step of the checkpoint written.
        step: u64,
        /// The signal number (2 for SIGINT, 15 for SIGTERM).
        signal: i32,
    },
}

/// How to run.
pub struct RunOptions<'a> {
    /// Continue from the folder's checkpoint instead of starting.
    pub resume: bool,
    /// Polled before every step: a signal number stops the run after that step, with a
    /// checkpoint.
    pub stop: &'a (dyn Fn() -> Option<i32> + Sync),
    /// Progress reporting.
    pub progress: Progress,
}

fn output_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Output {
        path: path.display().to_string(),
        source,
    }
}

/// The resolved case: the case file with every default, `[derived]` and `[build]` (which
/// names the rank count of the job that wrote it).
pub fn resolved_toml(file: &CaseFile, case: &LatticeCase, ranks: usize) -> String {
    let section = |name: &str, value: String| format!("\n[{name}]\n{value}");
    format!(
        "# Written by sedlbm run: the case with every default filled in. [derived] and [build] are\n# ignored when this file is read; edit run.* and use `sedlbm run --resume` to extend a run.\n\n{}{}{}ranks = {ranks}\n",
        toml::to_string_pretty(file).expect("case files serialise"),
        section("derived", toml::to_string_pretty(case).expect("serialise")),
        section("build", toml::to_string_pretty(&Build::current()).expect("serialise")),
    )
}

/// One line of `timeseries.csv`.
pub fn csv_line(s: &Snapshot, steps_per_stokes: f64, v_t: f64) -> String {
    format!(
        "{},{},{},{},{},{},{},{}",
        s.step as f64 / steps_per_stokes,
        s.v_par / v_t,
        s.v_perp / v_t,
        s.dv_par / v_t,
        s.dv_perp / v_t,
        s.fluid_momentum,
        s.particle_momentum,
        s.mass
    )
}

fn interval(stokes: f64, steps_per_stokes: f64) -> u64 {
    (stokes * steps_per_stokes).round().max(1.0) as u64
}

/// Checks that `out` can be written (creating it), before any work.
pub fn check_writable(out: &Path) -> Result<(), RunError> {
    std::fs::create_dir_all(out).map_err(output_error(out))?;
    let probe = out.join(".sedlbm-write-test");
    std::fs::write(&probe, b"").map_err(output_error(out))?;
    std::fs::remove_file(&probe).map_err(output_error(out))
}

/// Runs `file` into `out` on this process (see the module documentation).
pub fn run_case(file: &CaseFile, out: &Path, opts: RunOptions) -> Result<RunOutcome, RunError> {
    run_case_on_ranks(file, out, opts, &RunRanks::single())
}

/// The run's observers: the statistical record (which `summary.json` is made of) and the
/// further outputs, in the order they act.
struct Observers {
    record: Record,
    others: Vec<Box<dyn Observer>>,
}

impl Observers {
    fn of(ctx: &RunContext, file: &CaseFile, particles: usize) -> Self {
        let mut others: Vec<Box<dyn Observer>> =
            vec![Box::new(stability::StabilityCheck::new(ctx))];
        if particles >= 2 {
            others.push(Box::new(outputs::MicrostructureSeries::new(particles, ctx)));
        }
        if let Some(e) = file.run.output_every_stokes {
            let every = interval(e, ctx.steps_per_stokes);
            others.push(Box::new(outputs::VtkSeries::new(every)));
        }
        others.push(Box::new(outputs::FinalParticles));
        others.push(Box::new(outputs::Plots));
        Self {
            record: Record::new(ctx),
            others,
        }
    }

    fn all(&self) -> Vec<&dyn Observer> {
        std::iter::once(&self.record as &dyn Observer)
            .chain(self.others.iter().map(|o| o.as_ref()))
            .collect()
    }

    fn all_mut(&mut self) -> Vec<&mut dyn Observer> {
        let mut v: Vec<&mut dyn Observer> = vec![&mut self.record];
        v.extend(
            self.others
                .iter_mut()
                .map(|o| o.as_mut() as &mut dyn Observer),
        );
        v
    }

    /// Collective: the observers that `wanted` picks act on the system after `step`, those of
    /// a rank's own part first, then those of the whole (on the particles of all ranks). Every
    /// picked observer acts, whatever an earlier one returned (they may exchange), and the
    /// first error, `annotate`d, is agreed by all ranks.
    fn act(
        &mut self,
        system: &mut CoupledSystem,
        step: u64,
        ctx: &RunContext,
        ranks: &RunRanks,
        wanted: impl Fn(&dyn Observer) -> bool,
        annotate: &dyn Fn(RunError) -> RunError,
    ) -> Result<(), RunError> {
        for role in [Role::EveryRank, Role::Root] {
            let mut picked: Vec<&mut dyn Observer> = self
                .all_mut()
                .into_iter()
                .filter(|o| o.role() == role && wanted(&**o))
                .collect();
            if picked.is_empty() {
                continue;
            }
            let mut run = |view: &CoupledSystem| {
                let at = Observation::new(view, step, ctx);
                let mut first = Ok(());
                for o in picked.iter_mut() {
                    let r = o.observe(&at);
                    if first.is_ok() {
                        first = r;
                    }
                }
                first
            };
            let result = match role {
                Role::EveryRank => run(system),
                Role::Root => system.with_all_particles(run),
            };
            agree(ranks, result.map_err(annotate))?;
        }
        Ok(())
    }
}

/// Runs `file` into `out` on the ranks of this job (one process: [`RunRanks::single`]); every
/// rank calls it with its own end of the communicator. Rank 0 holds the folder's lock and
/// writes its files; every rank writes its own checkpoint files. A signal on any rank stops
/// all after the same step, with a checkpoint; an error on any rank stops all with that rank's
/// message ([`RunError::OnRank`]).
pub fn run_case_on_ranks(
    file: &CaseFile,
    out: &Path,
    opts: RunOptions,
    ranks: &RunRanks,
) -> Result<RunOutcome, RunError> {
    let RunOptions {
        resume,
        stop,
        mut progress,
    } = opts;
    let size = ranks.size();
    let inputs = file.inputs();
    let case = derive(&inputs).map_err(|e| RunError::Case(e.to_string()))?;
    let kernel =
        kernel_by_name(&file.numerics.kernel).map_err(|e| RunError::Case(e.to_string()))?;
    if size > 1 {
        decomposable(file, &case, size).map_err(RunError::Case)?;
    }
    let memory = match crate::provenance::available_memory_bytes() {
        // a rank holds about its share of the box
        Some(available) if case.memory_bytes / size as f64 > available => Err(RunError::Case(format!(
            "the case needs about {:.2} GiB ({} nodes, {} particles){}, more than the {:.2} GiB of memory available; reduce l_over_dp, dp_over_h or phi",
            case.memory_bytes / size as f64 / 1024f64.powi(3),
            case.nodes_per_side.pow(3),
            case.particles,
            if size > 1 { format!(" per rank of {size}") } else { String::new() },
            available / 1024f64.powi(3)
        ))),
        _ => Ok(()),
    };
    agree(ranks, memory)?;
    // rank 0 holds the folder: one job per run folder (two would interleave its files)
    let lock = if ranks.is_root() {
        check_writable(out).and_then(|()| {
            super::atomic::FolderLock::acquire(out)
                .map(Some)
                .map_err(RunError::Resume)
        })
    } else {
        Ok(None)
    };
    let _lock = agree(ranks, lock)?;
    let case_hash = checkpoint::case_hash(&file.physics_fingerprint());
    let checkpoints = Checkpoints::new(out, ranks, case_hash, inputs.seed);
    let loaded = checkpoints.load(resume)?;
    let resolved_path = out.join(RESOLVED_CASE);
    // the window start is written out, so that extending the duration keeps the window
    let mut resolved = file.clone();
    resolved.run.average_from_stokes = Some(file.run.average_from());
    let written = if ranks.is_root() {
        super::atomic::write(
            &resolved_path,
            resolved_toml(&resolved, &case, size).as_bytes(),
        )
        .map_err(output_error(&resolved_path))
    } else {
        Ok(())
    };
    agree(ranks, written)?;
    for w in &case.warnings {
        progress.event("warning", w);
    }

    let positions = initial_positions(&inputs, &case);
    let mut system = build_rank_system(&inputs, &case, &positions, ranks.comm());
    let s = file.numerics.steps_per_stokes;
    let steps = interval(file.run.duration_stokes, s);
    let ctx = RunContext {
        out: out.to_path_buf(),
        root: ranks.is_root(),
        ranks: size,
        steps,
        sample_every: interval(file.run.sample_every_stokes, s),
        checkpoint_every: interval(file.run.checkpoint_every_stokes, s),
        window_start: interval(file.run.average_from(), s).min(steps),
        steps_per_stokes: s,
        case: case.clone(),
    };
    let mut observers = Observers::of(&ctx, file, case.particles);
    if let Some(c) = &loaded {
        if c.state.time > steps {
            return Err(RunError::Resume(format!(
                "the checkpoint is at step {}, beyond the {steps} steps of run.duration_stokes = {}: a run cannot be shortened",
                c.state.time, file.run.duration_stokes
            )));
        }
        let restored = system
            .restore_state(&c.state)
            .map_err(|e| RunError::Resume(format!("{}: {e}", out.display())));
        agree(ranks, restored)?;
        let mut warnings = Ok(Vec::new());
        for o in observers.all_mut() {
            warnings = warnings.and_then(|mut w: Vec<String>| {
                w.extend(o.restore(c, &ctx)?);
                Ok(w)
            });
        }
        for w in agree(ranks, warnings)? {
            progress.event("warning", &w);
        }
    }
    drop(loaded);
    let start_step = system.fluid.time();
    let resumed_at = resume.then_some(start_step);
    let mut started = Ok(());
    for o in observers.all_mut() {
        started = started.and_then(|()| o.start(&ctx, resumed_at));
    }
    agree(ranks, started)?;
    if !resume {
        observers.act(&mut system, 0, &ctx, ranks, |o| o.at_start(), &|e| e)?;
    }
    progress.event(
        if resume { "resume" } else { "start" },
        &format!(
            "{} nodes, {} particles, {} steps ({} Stokes times) from step {start_step}, sampling every {} steps, checkpoint every {}; kernel {}, {} threads{}; output in {}",
            case.nodes_per_side.pow(3),
            case.particles,
            steps,
            file.run.duration_stokes,
            ctx.sample_every,
            ctx.checkpoint_every,
            kernel.name(),
            rayon::current_num_threads(),
            if size > 1 { format!(" on each of {size} ranks") } else { String::new() },
            out.display()
        ),
    );
    progress.start(start_step, steps);
    let began = Instant::now();
    // a failed step or check names the checkpoint that is kept
    let kept = |e: RunError| match e {
        RunError::Simulation { step, message } => RunError::Simulation {
            step,
            message: format!("{message}; the run stopped{}", checkpoints.kept_note()),
        },
        e => e,
    };
    for n in start_step + 1..=steps {
        // polled before the step, so that the step knows whether the run stops after it
        let signal = ranks.signal(stop());
        let stopping = signal.is_some();
        let checkpoint = n % ctx.checkpoint_every == 0 || n == steps || stopping;
        let observed = observers.all().iter().any(|o| o.due(n, stopping));
        // the collision's node values ρ, u only for the steps whose checks, VTK output or
        // checkpoint read them (issue #16: 4 of ~40 doubles per node update)
        system.fluid.write_node_values = observed || checkpoint;
        // the pool's other workers poll through the step instead of sleeping between its
        // parallel loops (issue #16); the observers and checkpoints below run without them
        let stepped =
            with_workers_awake(|| system.step(kernel.as_ref())).map_err(|e| RunError::Simulation {
                step: n,
                message: e.to_string(),
            });
        agree(ranks, stepped.map_err(kept))?;
        observers.act(&mut system, n, &ctx, ranks, |o| o.due(n, stopping), &kept)?;
        if checkpoint {
            checkpoints.save(&system, &observers.all())?;
        }
        let done = n - start_step;
        progress.update(&Status {
            step: n,
            steps,
            t_stokes: n as f64 / s,
            steps_per_s: done as f64 / began.elapsed().as_secs_f64().max(1e-9),
            last: observers.record.last(case.v_t),
        });
        if let Some(signal) = signal {
            progress.finish();
            progress.event(
                "interrupted",
                &format!(
                    "signal {signal}: checkpoint written at step {n}; continue with {}",
                    checkpoints.resume_command()
                ),
            );
            return Ok(RunOutcome::Interrupted { step: n, signal });
        }
    }
    progress.finish();
    if start_step == steps {
        // a resumed run that had already finished
        checkpoints.save(&system, &observers.all())?;
    }
    let wall_s = began.elapsed().as_secs_f64();
    let ran = steps.saturating_sub(start_step);
    let state_hash = format!("{:016x}", system.state_hash());
    let Observers { record, others } = &mut observers;
    let finished = system.with_all_particles(|all| {
        let at = Observation::new(all, steps, &ctx);
        if record.samples.is_empty() {
            record.samples.push(*at.snapshot());
        }
        let summary = RunSummary {
            build: Build::current(),
            ranks: size,
            steps,
            steps_this_process: ran,
            wall_s,
            steps_per_s: ran as f64 / wall_s.max(1e-9),
            state_hash,
            last: *record.samples.last().expect("at least one sample"),
            window: record.window(&ctx),
            frame: "zero volume flux (validation note Table 0.5)",
            lattice: case.clone(),
        };
        let summary_path = out.join("summary.json");
        let mut result = if ctx.root {
            super::atomic::write_json(&summary_path, &summary).map_err(output_error(&summary_path))
        } else {
            Ok(())
        };
        // every observer finishes (they may exchange), the first error is kept
        let mut finishing: Vec<&mut dyn Observer> = vec![record];
        finishing.extend(others.iter_mut().map(|o| o.as_mut() as &mut dyn Observer));
        for o in finishing {
            let r = o.finish(&at, &mut progress);
            if result.is_ok() {
                result = r;
            }
        }
        result.map(|()| summary)
    });
    let summary = agree(ranks, finished)?;
    Ok(RunOutcome::Completed(Box::new(summary)))
}

/// What of a run folder must not depend on the job's rank count (issue #19): every file but
/// the checkpoints, by path relative to `dir`, with `summary.json` less its wall times and
/// rank count (`wall_s`, `steps_per_s`, `steps_this_process`, `ranks`) and
/// `case.resolved.toml` less its `ranks` line. Two folders of one case on any rank counts
/// give equal maps.
///
/// # Errors
/// If the folder cannot be read or its `summary.json` is not JSON.
pub fn rank_independent_files(dir: &Path) -> Result<BTreeMap<PathBuf, Vec<u8>>, String> {
    let mut files = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for e in std::fs::read_dir(&d).map_err(|e| format!("{}: {e}", d.display()))? {
            let path = e.map_err(|e| format!("{}: {e}", d.display()))?.path();
            if path.is_dir() {
                todo.push(path);
                continue;
            }
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            if name.starts_with("checkpoint") {
                continue;
            }
            let mut bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            if name == "summary.json" {
                let mut v: serde_json::Value = serde_json::from_slice(&bytes)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                if let Some(o) = v.as_object_mut() {
                    for key in ["wall_s", "steps_per_s", "steps_this_process", "ranks"] {
                        o.remove(key);
                    }
                }
                bytes = v.to_string().into_bytes();
            } else if name == RESOLVED_CASE {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let kept: Vec<&str> = text
                    .lines()
                    .filter(|l| !l.starts_with("ranks = "))
                    .collect();
                bytes = kept.join("\n").into_bytes();
            }
            files.insert(path.strip_prefix(dir).unwrap_or(&path).to_path_buf(), bytes);
        }
    }
    Ok(files)
}

/// The first file of the run folder `a` that `b` lacks or holds otherwise, in what must not
/// depend on the rank count ([`rank_independent_files`]), leaving out the files named in
/// `except`; `None` where there is none.
///
/// # Errors
/// If a folder cannot be read.
pub fn first_difference(a: &Path, b: &Path, except: &[&str]) -> Result<Option<String>, String> {
    let (a, b) = (rank_independent_files(a)?, rank_independent_files(b)?);
    Ok(a.iter()
        .filter(|(name, _)| !except.iter().any(|e| Path::new(e) == name.as_path()))
        .find(|(name, bytes)| b.get(*name) != Some(bytes))
        .map(|(name, _)| name.display().to_string()))
}

/// Runs `file` into `out` on `size` ranks that are threads of this process talking through
/// [`crate::coupling::thread_ranks::ThreadRank`] channels (the calls of the MPI communicator; 1:
/// one process), quietly, for the
/// tests and `determinism/ranks/run_folder`. With `signal = Some((r, k))` rank `r` alone
/// receives SIGTERM at its `k`-th poll (after its `k`-th step). Rank 0's outcome.
pub fn run_on_thread_ranks(
    file: &CaseFile,
    out: &Path,
    size: usize,
    resume: bool,
    signal: Option<(usize, usize)>,
) -> Result<RunOutcome, RunError> {
    let go = |ranks: RunRanks| {
        let polls = std::sync::atomic::AtomicUsize::new(0);
        let me = ranks.rank();
        let stop = move || {
            let k = polls.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            signal.and_then(|(r, at)| (r == me && k >= at).then_some(15))
        };
        run_case_on_ranks(
            file,
            out,
            RunOptions {
                resume,
                stop: &stop,
                progress: Progress::new(crate::io::progress::LogMode::Quiet),
            },
            &ranks,
        )
    };
    if size == 1 {
        return go(RunRanks::single());
    }
    std::thread::scope(|s| {
        let handles: Vec<_> = crate::coupling::thread_ranks::ThreadRank::ranks(size)
            .into_iter()
            .map(|r| s.spawn(move || go(RunRanks::new(Some(std::sync::Arc::new(r))))))
            .collect();
        let mut results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
        results.swap_remove(0)
    })
}

/// Why `file` cannot run on `size > 1` ranks, if it cannot.
fn decomposable(file: &CaseFile, case: &LatticeCase, size: usize) -> Result<(), String> {
    crate::coupling::decomposition::slab_bounds(case.nodes_per_side, size)?;
    if file.numerics.kernel != "fast" {
        return Err(format!(
            "numerics.kernel = \"{}\": a run on ranks steps the fast kernel (set numerics.kernel = \"fast\")",
            file.numerics.kernel
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests;
