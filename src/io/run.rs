//! Running a case into an output folder, resumably.
//!
//! A run folder holds `case.resolved.toml` (the case with every default filled in, plus
//! `[derived]` lattice parameters and `[build]` provenance), `timeseries.csv`, `checkpoint.bin`,
//! VTK output under `vtk/` with `fluid.pvd` and `particles.pvd`, and at the end
//! `summary.json`, `velocities.csv` and the plots. Every file is written atomically
//! ([`super::atomic`]) except the time series, which is appended line by line and rewritten
//! from the checkpoint's samples on resume, so an interrupted run loses nothing that the last
//! checkpoint holds and a resumed run ends bit-identical to an uninterrupted one.

use super::checkpoint::{self, Checkpoint};
use super::progress::{Progress, Status};
use super::{atomic, plots, vtk};
use crate::cases::file::CaseFile;
use crate::cases::setup::{build_system, initial_positions};
use crate::cases::{derive, LatticeCase};
use crate::coupling::CoupledSystem;
use crate::fluid::kernel_by_name;
use crate::provenance::Build;
use crate::statistics::microstructure::{microstructure_csv, series_header, series_line};
use crate::statistics::window::{
    CorrelationAccumulator, CorrelationSummary, HistogramAccumulator, WindowStatistics, HISTOGRAMS,
};
use crate::statistics::{frame_velocities, snapshot, snapshot_of, Snapshot};
use rayon::prelude::*;
use serde::Serialize;
use std::fs::OpenOptions;
use std::io::{BufWriter, Write};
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
/// Steps between the stability checks of the fluid and the particles (see the run loop;
/// reading C4 of `verification/README.md`).
pub const STABILITY_CHECK_EVERY: u64 = 10;
/// Accumulator name of the window start (in steps) the accumulators were summed for.
const WINDOW_START: &str = "window_start_step";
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
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// The build that finished the run.
    pub build: Build,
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
    /// Polled after every step: a signal number stops the run after a checkpoint.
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

/// The resolved case: the case file with every default, `[derived]` and `[build]`.
pub fn resolved_toml(file: &CaseFile, case: &LatticeCase) -> String {
    let section = |name: &str, value: String| format!("\n[{name}]\n{value}");
    format!(
        "# Written by sedlbm run: the case with every default filled in. [derived] and [build] are\n# ignored when this file is read; edit run.* and use `sedlbm run --resume` to extend a run.\n\n{}{}{}",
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

/// Checks that the fluid and the particles are finite and below the scheme's stability speed;
/// says where they are not.
pub fn check_stability(system: &CoupledSystem, limit: f64) -> Result<(), String> {
    let fluid = &system.fluid;
    let grid = fluid.grid();
    let bad_node = |i: usize| {
        let rho = fluid.rho.data[i];
        let u = [0, 1, 2].map(|a| fluid.u.comp[a][i]);
        !(rho.is_finite() && rho > 0.0 && u.iter().all(|c| c.abs() <= limit))
    };
    let n = grid.n();
    let rows: Vec<(usize, usize)> = (0..n[2])
        .flat_map(|z| (0..n[1]).map(move |y| (y, z)))
        .collect();
    let found = rows
        .par_iter()
        .find_first(|&&(y, z)| (0..n[0]).any(|x| bad_node(grid.interior_index(x, y, z))));
    if let Some(&(y, z)) = found {
        let x = (0..n[0])
            .find(|&x| bad_node(grid.interior_index(x, y, z)))
            .expect("a bad node in the row");
        let i = grid.interior_index(x, y, z);
        return Err(format!(
            "the fluid went unstable at node {:?}: rho = {:e}, u = ({:e}, {:e}, {:e}) (stability speed {limit})",
            grid.global_coordinates([x, y, z]),
            fluid.rho.data[i],
            fluid.u.comp[0][i],
            fluid.u.comp[1][i],
            fluid.u.comp[2][i]
        ));
    }
    let p = &system.particles;
    let bad = (0..p.len())
        .into_par_iter()
        .find_first(|&k| !(0..3).all(|a| p.v[a][k].abs() <= limit && p.x[a][k].is_finite()));
    if let Some(k) = bad {
        return Err(format!(
            "particle {} at ({:.3}, {:.3}, {:.3}) has velocity ({:e}, {:e}, {:e}), beyond the stability speed {limit}",
            p.id[k], p.x[0][k], p.x[1][k], p.x[2][k], p.v[0][k], p.v[1][k], p.v[2][k]
        ));
    }
    Ok(())
}

/// Per-particle velocities in the zero-volume-flux frame, over `V_t`, in id order.
fn velocities_csv(system: &CoupledSystem, v_t: f64) -> String {
    let v = frame_velocities(system);
    let p = &system.particles;
    let order = p.id_order();
    let mut s = String::from("id,x,y,z,v_par_over_vt,v_x_over_vt,v_y_over_vt\n");
    for k in order {
        s.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            p.id[k],
            p.x[0][k],
            p.x[1][k],
            p.x[2][k],
            v.par[k] / v_t,
            v.horizontal[0][k] / v_t,
            v.horizontal[1][k] / v_t
        ));
    }
    s
}

/// The particle positions in id order (the order every position statistic sums in).
fn positions_by_id(system: &CoupledSystem) -> Vec<[f64; 3]> {
    let p = &system.particles;
    p.id_order()
        .into_iter()
        .map(|k| [p.x[0][k], p.x[1][k], p.x[2][k]])
        .collect()
}

/// The microstructure series as the checkpoint at `step` knows it: the lines of an earlier
/// process up to that time (later ones are redone), or only the header.
fn series_up_to(path: &Path, header: &str, t_max: f64) -> String {
    let mut text = format!("{header}\n");
    if let Ok(old) = std::fs::read_to_string(path) {
        if old.lines().next() == Some(header) {
            let fields = header.split(',').count();
            for line in old.lines().skip(1) {
                // a line cut by a kill has fewer fields (and lies after the checkpoint anyway)
                let whole = line.split(',').count() == fields
                    && line.split(',').all(|v| v.parse::<f64>().is_ok());
                let t = line.split(',').next().and_then(|t| t.parse::<f64>().ok());
                if whole && t.is_some_and(|t| t <= t_max) {
                    text.push_str(line);
                    text.push('\n');
                }
            }
        }
    }
    text
}

/// The time-averaged correlation of δV_∥ as CSV.
fn correlation_csv(c: &CorrelationSummary) -> String {
    let mut s = String::from("r_over_h,r_over_separation,c_horizontal,c_vertical\n");
    for (r, (h, v)) in c.horizontal.iter().zip(&c.vertical).enumerate() {
        s.push_str(&format!("{r},{},{h},{v}\n", r as f64 / c.separation));
    }
    s
}

/// The VTK outputs of a run, for the `.pvd` collections.
struct VtkOutputs {
    dir: PathBuf,
    every: Option<u64>,
    fluid: Vec<(f64, String)>,
    particles: Vec<(f64, String)>,
}

impl VtkOutputs {
    fn new(out: &Path, every: Option<u64>, done: u64, steps_per_stokes: f64) -> Self {
        let mut v = Self {
            dir: out.to_path_buf(),
            every,
            fluid: Vec::new(),
            particles: Vec::new(),
        };
        if let Some(e) = every {
            // the outputs a run has written up to step `done` (the initial state included)
            for step in (0..=done).step_by(e as usize) {
                v.record(step, steps_per_stokes);
            }
        }
        v
    }

    fn record(&mut self, step: u64, steps_per_stokes: f64) {
        let t = step as f64 / steps_per_stokes;
        self.fluid.push((t, format!("vtk/fluid_{step:09}.vti")));
        self.particles
            .push((t, format!("vtk/particles_{step:09}.vtp")));
    }

    fn due(&self, step: u64) -> bool {
        self.every.is_some_and(|e| step % e == 0)
    }

    fn write(
        &mut self,
        system: &CoupledSystem,
        v_t: f64,
        steps_per_stokes: f64,
    ) -> Result<(), RunError> {
        let step = system.fluid.time();
        let vtk_dir = self.dir.join("vtk");
        std::fs::create_dir_all(&vtk_dir).map_err(output_error(&vtk_dir))?;
        self.record(step, steps_per_stokes);
        let fluid = self.dir.join(&self.fluid.last().expect("recorded").1);
        vtk::write_fluid(system, &fluid).map_err(output_error(&fluid))?;
        let particles = self.dir.join(&self.particles.last().expect("recorded").1);
        vtk::write_particles(system, v_t, &particles).map_err(output_error(&particles))?;
        for (name, entries) in [
            ("fluid.pvd", &self.fluid),
            ("particles.pvd", &self.particles),
        ] {
            let path = self.dir.join(name);
            vtk::write_collection(entries, &path).map_err(output_error(&path))?;
        }
        Ok(())
    }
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

/// Runs `file` into `out` (see the module documentation).
pub fn run_case(file: &CaseFile, out: &Path, opts: RunOptions) -> Result<RunOutcome, RunError> {
    let RunOptions {
        resume,
        stop,
        mut progress,
    } = opts;
    let inputs = file.inputs();
    let case = derive(&inputs).map_err(|e| RunError::Case(e.to_string()))?;
    let kernel =
        kernel_by_name(&file.numerics.kernel).map_err(|e| RunError::Case(e.to_string()))?;
    if let Some(available) = crate::provenance::available_memory_bytes() {
        if case.memory_bytes > available {
            return Err(RunError::Case(format!(
                "the case needs about {:.2} GiB ({} nodes, {} particles), more than the {:.2} GiB of memory available; reduce l_over_dp, dp_over_h or phi",
                case.memory_bytes / 1024f64.powi(3),
                case.nodes_per_side.pow(3),
                case.particles,
                available / 1024f64.powi(3)
            )));
        }
    }
    let case_hash = checkpoint::case_hash(&file.physics_fingerprint());
    let ckpt_path = out.join(checkpoint::FILE_NAME);
    check_writable(out)?;
    // one process per run folder (two would interleave its files)
    let _lock = atomic::FolderLock::acquire(out).map_err(RunError::Resume)?;
    let loaded = if resume {
        if !ckpt_path.exists() {
            return Err(RunError::Resume(format!(
                "{} has no checkpoint to resume (the run stopped before its first one); start it again with `sedlbm run {} --out {}`",
                out.display(),
                out.join(RESOLVED_CASE).display(),
                out.display()
            )));
        }
        Some(
            Checkpoint::read(&ckpt_path, Some(&case_hash))
                .map_err(|e| RunError::Resume(e.to_string()))?,
        )
    } else {
        // a folder whose run stopped before its first checkpoint holds nothing to lose
        if ckpt_path.exists() {
            return Err(RunError::Resume(format!(
                "{} holds a run already: continue it with `sedlbm run --resume {}`, or choose another --out folder",
                out.display(),
                out.display()
            )));
        }
        None
    };
    let resolved_path = out.join(RESOLVED_CASE);
    // the window start is written out, so that extending the duration keeps the window
    let mut resolved = file.clone();
    resolved.run.average_from_stokes = Some(file.run.average_from());
    atomic::write(&resolved_path, resolved_toml(&resolved, &case).as_bytes())
        .map_err(output_error(&resolved_path))?;
    for w in &case.warnings {
        progress.event("warning", w);
    }

    let mut system = build_system(&inputs, &case, &initial_positions(&inputs, &case));
    let s = file.numerics.steps_per_stokes;
    let steps = interval(file.run.duration_stokes, s);
    let every = interval(file.run.sample_every_stokes, s);
    let ckpt_every = interval(file.run.checkpoint_every_stokes, s);
    let vt = case.v_t;
    let mut samples: Vec<Snapshot> = Vec::new();
    let mut correlation = CorrelationAccumulator::default();
    let mut histograms = HistogramAccumulator::default();
    let window_start = interval(file.run.average_from(), s).min(steps);
    if let Some(c) = &loaded {
        if c.state.time > steps {
            return Err(RunError::Resume(format!(
                "the checkpoint is at step {}, beyond the {steps} steps of run.duration_stokes = {}: a run cannot be shortened",
                c.state.time, file.run.duration_stokes
            )));
        }
        correlation = CorrelationAccumulator::from_arrays(&c.accumulators)
            .map_err(|e| RunError::Resume(format!("{}: {e}", ckpt_path.display())))?;
        histograms = HistogramAccumulator::from_arrays(&c.accumulators)
            .map_err(|e| RunError::Resume(format!("{}: {e}", ckpt_path.display())))?;
        let stored = c
            .accumulators
            .iter()
            .find(|(k, _)| k == WINDOW_START)
            .and_then(|(_, v)| v.first().copied());
        if stored.is_some_and(|w| w as u64 != window_start) {
            progress.event(
                "warning",
                &format!(
                    "the averaging window now starts at step {window_start} instead of {}: the correlation and histograms restart with the next sample (the window means are recomputed from the time series)",
                    stored.unwrap_or_default()
                ),
            );
            correlation = CorrelationAccumulator::default();
            histograms = HistogramAccumulator::default();
        }
        system
            .restore_state(&c.state)
            .map_err(|e| RunError::Resume(format!("{}: {e}", ckpt_path.display())))?;
        samples = c.samples.clone();
    }
    let start_step = system.fluid.time();
    // the time series as the checkpoint knows it (later lines of an interrupted run are redone)
    let csv_path = out.join(TIMESERIES);
    let mut text = format!("{CSV_HEADER}\n");
    for snap in &samples {
        text.push_str(&csv_line(snap, s, vt));
        text.push('\n');
    }
    atomic::write(&csv_path, text.as_bytes()).map_err(output_error(&csv_path))?;
    let mut csv = BufWriter::new(
        OpenOptions::new()
            .append(true)
            .open(&csv_path)
            .map_err(output_error(&csv_path))?,
    );
    // the microstructure series (runs of two or more particles)
    let box_len = case.nodes_per_side as f64;
    let mut micro = if system.particles.len() >= 2 {
        let path = out.join(MICROSTRUCTURE_SERIES);
        let header = series_header(system.particles.len());
        let t_max = if resume { start_step as f64 / s } else { -1.0 };
        let text = series_up_to(&path, &header, t_max);
        atomic::write(&path, text.as_bytes()).map_err(output_error(&path))?;
        let file = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(output_error(&path))?;
        Some((BufWriter::new(file), path))
    } else {
        None
    };
    let mut outputs = VtkOutputs::new(
        out,
        file.run.output_every_stokes.map(|e| interval(e, s)),
        if resume { start_step } else { 0 },
        s,
    );
    if !resume && outputs.due(0) {
        outputs.fluid.clear();
        outputs.particles.clear();
        outputs.write(&system, vt, s)?;
    }
    progress.event(
        if resume { "resume" } else { "start" },
        &format!(
            "{} nodes, {} particles, {} steps ({} Stokes times) from step {start_step}, sampling every {every} steps, checkpoint every {ckpt_every}; kernel {}, {} threads; output in {}",
            case.nodes_per_side.pow(3),
            case.particles,
            steps,
            file.run.duration_stokes,
            kernel.name(),
            rayon::current_num_threads(),
            out.display()
        ),
    );
    progress.start(start_step, steps);
    let write_checkpoint = |system: &CoupledSystem,
                            samples: &[Snapshot],
                            correlation: &CorrelationAccumulator,
                            histograms: &HistogramAccumulator| {
        Checkpoint {
            state: system.save_state(),
            samples: samples.to_vec(),
            accumulators: [
                correlation.to_arrays(),
                histograms.to_arrays(),
                vec![(WINDOW_START.to_string(), vec![window_start as f64])],
            ]
            .concat(),
            case_hash: case_hash.clone(),
            seed: inputs.seed,
        }
        .write(&ckpt_path)
        .map_err(output_error(&ckpt_path))
    };
    let began = Instant::now();
    let fail = |step: u64, message: String| RunError::Simulation {
        step,
        message: format!(
            "{message}; the run stopped{}",
            if ckpt_path.exists() {
                format!(
                    ", the last good checkpoint is kept in {}",
                    ckpt_path.display()
                )
            } else {
                String::new()
            }
        ),
    };
    for n in start_step + 1..=steps {
        system
            .step(kernel.as_ref())
            .map_err(|e| fail(n, e.to_string()))?;
        let signal = stop();
        let sample = n % every == 0 || n == steps;
        let write = n % ckpt_every == 0 || n == steps || signal.is_some();
        // a full pass costs ~5% of a base-case step: every few steps, and always before a sample
        // or a checkpoint, so that no checkpoint holds an unstable state (particle velocities are
        // checked for non-finite values in every step)
        if n % STABILITY_CHECK_EVERY == 0 || sample || write {
            check_stability(&system, case.stability_speed).map_err(|e| fail(n, e))?;
        }
        if sample {
            let velocities = frame_velocities(&system);
            let snap = snapshot_of(&system, &velocities);
            writeln!(csv, "{}", csv_line(&snap, s, vt)).map_err(output_error(&csv_path))?;
            csv.flush().map_err(output_error(&csv_path))?;
            samples.push(snap);
            if let Some((w, path)) = &mut micro {
                let line = series_line(n as f64 / s, &positions_by_id(&system), box_len);
                writeln!(w, "{line}").map_err(output_error(path))?;
                w.flush().map_err(output_error(path))?;
            }
            if n >= window_start {
                correlation.add(&system, &velocities);
                histograms.add(&velocities, vt);
            }
        }
        if outputs.due(n) {
            outputs.write(&system, vt, s)?;
        }
        if write {
            write_checkpoint(&system, &samples, &correlation, &histograms)?;
        }
        let done = n - start_step;
        progress.update(&Status {
            step: n,
            steps,
            t_stokes: n as f64 / s,
            steps_per_s: done as f64 / began.elapsed().as_secs_f64().max(1e-9),
            last: samples.last().map(|l| (l.v_par / vt, l.dv_par / vt)),
        });
        if let Some(signal) = signal {
            progress.finish();
            progress.event(
                "interrupted",
                &format!(
                    "signal {signal}: checkpoint written at step {n}; continue with `sedlbm run --resume {}`",
                    out.display()
                ),
            );
            return Ok(RunOutcome::Interrupted { step: n, signal });
        }
    }
    progress.finish();
    drop(csv);
    if samples.is_empty() {
        // a resumed run that had already finished: its last sample is in the checkpoint
        samples.push(snapshot(&system));
    }
    if !ckpt_path.exists() || start_step == steps {
        write_checkpoint(&system, &samples, &correlation, &histograms)?;
    }
    let wall_s = began.elapsed().as_secs_f64();
    let ran = steps.saturating_sub(start_step);
    let summary = RunSummary {
        build: Build::current(),
        steps,
        steps_this_process: ran,
        wall_s,
        steps_per_s: ran as f64 / wall_s.max(1e-9),
        state_hash: format!("{:016x}", system.state_hash()),
        last: *samples.last().expect("at least one sample"),
        window: WindowStatistics::new(
            &samples,
            window_start,
            s,
            vt,
            correlation.summary(case.r_p, case.phi),
        ),
        frame: "zero volume flux (validation note Table 0.5)",
        lattice: case,
    };
    let summary_path = out.join("summary.json");
    atomic::write_json(&summary_path, &summary).map_err(output_error(&summary_path))?;
    if let Some(c) = &summary.window.correlation {
        let path = out.join("correlation.csv");
        atomic::write(&path, correlation_csv(c).as_bytes()).map_err(output_error(&path))?;
    }
    if let Some(rows) = histograms.densities() {
        let mut text = format!("bin_start,bin_end,{}\n", HISTOGRAMS.join(","));
        for (a, b, d) in rows {
            text.push_str(&format!("{a},{b},{},{},{},{}\n", d[0], d[1], d[2], d[3]));
        }
        let path = out.join("histogram.csv");
        atomic::write(&path, text.as_bytes()).map_err(output_error(&path))?;
    }
    let vel_path = out.join("velocities.csv");
    atomic::write(&vel_path, velocities_csv(&system, vt).as_bytes())
        .map_err(output_error(&vel_path))?;
    // microstructure of the final positions (issue #17 item 5), in the particles' id order
    drop(micro);
    let positions = positions_by_id(&system);
    if positions.len() >= 2 {
        let (micro, pairs) = microstructure_csv(&positions, summary.lattice.nodes_per_side as f64);
        for (name, text) in [(MICROSTRUCTURE, micro), (PAIR_DISTRIBUTION, pairs)] {
            let path = out.join(name);
            atomic::write(&path, text.as_bytes()).map_err(output_error(&path))?;
        }
    }
    match plots::plot_run(out) {
        Ok(files) => progress.event("plots", &format!("{} files", files.len())),
        Err(e) => progress.event("warning", &format!("plots not made: {e}")),
    }
    Ok(RunOutcome::Completed(Box::new(summary)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::CaseInputs;

    #[test]
    fn instability_is_found_with_its_place() {
        let inputs = CaseInputs {
            l_over_dp: 32.0,
            ..CaseInputs::paper_base()
        };
        let case = derive(&inputs).unwrap();
        let mut system = build_system(&inputs, &case, &initial_positions(&inputs, &case));
        assert!(check_stability(&system, case.stability_speed).is_ok());
        let grid = system.fluid.grid().clone();
        let i = grid.interior_index(3, 5, 7);
        system.fluid.u.comp[1][i] = f64::NAN;
        let err = check_stability(&system, case.stability_speed).unwrap_err();
        assert!(err.contains("node [3, 5, 7]"), "{err}");
        system.fluid.u.comp[1][i] = 0.0;
        system.particles.v[2][10] = 0.5;
        let err = check_stability(&system, case.stability_speed).unwrap_err();
        assert!(
            err.contains(&format!("particle {}", system.particles.id[10])),
            "{err}"
        );
    }
}
