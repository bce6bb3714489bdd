//! Running a case and writing its results: the fully resolved case, the time series (CSV) and
//! a summary (JSON) in an output folder.

use crate::cases::file::CaseFile;
use crate::cases::setup::{build_system, initial_positions};
use crate::cases::{derive, LatticeCase};
use crate::fluid::kernel_by_name;
use crate::statistics::{snapshot, Snapshot};
use serde::Serialize;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Instant;
use thiserror::Error;

/// Why a run did not complete.
#[derive(Debug, Error)]
pub enum RunError {
    /// The case is invalid (nothing was run).
    #[error("{0}")]
    Case(String),
    /// The output folder cannot be written.
    #[error("cannot write to {path}: {source}")]
    Output {
        /// The path.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The simulation failed (non-finite values, an impossible volume fraction).
    #[error("step {step}: {message}")]
    Simulation {
        /// Step at which it failed.
        step: u64,
        /// What happened.
        message: String,
    },
}

/// What `summary.json` holds.
#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    /// Crate version that produced the run.
    pub version: String,
    /// The case in lattice units.
    pub lattice: LatticeCase,
    /// Steps run.
    pub steps: u64,
    /// Wall time in seconds.
    pub wall_s: f64,
    /// Coupled steps per second.
    pub steps_per_s: f64,
    /// The last sample.
    pub last: Snapshot,
    /// Means over the second half of the samples, normalised by `V_t`.
    pub second_half: HalfAverages,
    /// The frame of the reported velocities.
    pub frame: &'static str,
}

/// Averages of the normalised statistics over the second half of the time series.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct HalfAverages {
    /// Number of samples averaged.
    pub samples: usize,
    /// `⟨V_∥⟩/V_t`.
    pub v_par_over_vt: f64,
    /// `⟨V_⊥⟩/V_t`.
    pub v_perp_over_vt: f64,
    /// `ΔV_∥/V_t`.
    pub dv_par_over_vt: f64,
    /// `ΔV_⊥/V_t`.
    pub dv_perp_over_vt: f64,
}

fn output_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Output {
        path: path.display().to_string(),
        source,
    }
}

/// Runs `file` and writes `case.resolved.toml`, `lattice.json`, `timeseries.csv` and
/// `summary.json` into `out`. `log` receives progress lines.
pub fn run_case(
    file: &CaseFile,
    out: &Path,
    mut log: impl FnMut(&str),
) -> Result<RunSummary, RunError> {
    let inputs = file.inputs();
    let case = derive(&inputs).map_err(|e| RunError::Case(e.to_string()))?;
    let kernel =
        kernel_by_name(&file.numerics.kernel).map_err(|e| RunError::Case(e.to_string()))?;
    std::fs::create_dir_all(out).map_err(output_error(out))?;
    let resolved = toml::to_string_pretty(file).expect("case files serialise");
    let resolved_path = out.join("case.resolved.toml");
    std::fs::write(&resolved_path, resolved).map_err(output_error(&resolved_path))?;
    let lattice_path = out.join("lattice.json");
    std::fs::write(
        &lattice_path,
        serde_json::to_string_pretty(&case).expect("serialise"),
    )
    .map_err(output_error(&lattice_path))?;
    for w in &case.warnings {
        log(&format!("warning: {w}"));
    }

    let mut system = build_system(&inputs, &case, &initial_positions(&inputs, &case));
    let s = file.numerics.steps_per_stokes;
    let steps = (file.run.duration_stokes * s).round().max(1.0) as u64;
    let every = (file.run.sample_every_stokes * s).round().max(1.0) as u64;
    let csv_path = out.join("timeseries.csv");
    let mut csv = BufWriter::new(File::create(&csv_path).map_err(output_error(&csv_path))?);
    writeln!(
        csv,
        "t_over_tau_s,v_par_over_vt,v_perp_over_vt,dv_par_over_vt,dv_perp_over_vt,fluid_momentum,particle_momentum,mass"
    )
    .map_err(output_error(&csv_path))?;
    let vt = case.v_t;
    let mut samples: Vec<Snapshot> = Vec::new();
    let start = Instant::now();
    log(&format!(
        "{} nodes, {} particles, {} steps ({} Stokes times), sampling every {} steps; velocities in the zero-volume-flux frame",
        case.nodes_per_side.pow(3),
        case.particles,
        steps,
        file.run.duration_stokes,
        every
    ));
    let mut next_log = 0.0;
    for n in 1..=steps {
        system
            .step(kernel.as_ref())
            .map_err(|e| RunError::Simulation {
                step: n,
                message: e.to_string(),
            })?;
        if n % every == 0 || n == steps {
            let snap = snapshot(&system);
            if ![snap.v_par, snap.dv_par, snap.fluid_momentum]
                .iter()
                .all(|v| v.is_finite())
            {
                return Err(RunError::Simulation {
                    step: n,
                    message: "non-finite velocity statistics (the run went unstable)".to_string(),
                });
            }
            writeln!(
                csv,
                "{},{},{},{},{},{},{},{}",
                n as f64 / s,
                snap.v_par / vt,
                snap.v_perp / vt,
                snap.dv_par / vt,
                snap.dv_perp / vt,
                snap.fluid_momentum,
                snap.particle_momentum,
                snap.mass
            )
            .map_err(output_error(&csv_path))?;
            csv.flush().map_err(output_error(&csv_path))?;
            samples.push(snap);
        }
        let progress = n as f64 / steps as f64;
        if progress >= next_log {
            let elapsed = start.elapsed().as_secs_f64();
            let rate = n as f64 / elapsed.max(1e-9);
            let v = samples.last().map_or(f64::NAN, |s| s.v_par / vt);
            log(&format!(
                "t = {:.2} tau_s ({:.0}%), {:.0} steps/s, ETA {:.0} s, <V_par>/V_t = {:.4}",
                n as f64 / s,
                100.0 * progress,
                rate,
                (steps - n) as f64 / rate,
                v
            ));
            next_log += 0.1;
        }
    }
    let wall_s = start.elapsed().as_secs_f64();
    let half = &samples[samples.len() / 2..];
    let mean =
        |f: &dyn Fn(&Snapshot) -> f64| half.iter().map(f).sum::<f64>() / half.len() as f64 / vt;
    let summary = RunSummary {
        version: env!("CARGO_PKG_VERSION").to_string(),
        steps,
        wall_s,
        steps_per_s: steps as f64 / wall_s,
        last: *samples.last().expect("at least one sample"),
        second_half: HalfAverages {
            samples: half.len(),
            v_par_over_vt: mean(&|s| s.v_par),
            v_perp_over_vt: mean(&|s| s.v_perp),
            dv_par_over_vt: mean(&|s| s.dv_par),
            dv_perp_over_vt: mean(&|s| s.dv_perp),
        },
        frame: "zero volume flux (validation note Table 0.5)",
        lattice: case,
    };
    let summary_path = out.join("summary.json");
    std::fs::write(
        &summary_path,
        serde_json::to_string_pretty(&summary).expect("serialise"),
    )
    .map_err(output_error(&summary_path))?;
    Ok(summary)
}
