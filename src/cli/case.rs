//! `sedlbm case`: validates a case and prints its parameters in lattice units.

use crate::cases::derive;
use crate::cases::file::CaseFile;
use clap::Args;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `sedlbm case`.
#[derive(Args, Debug)]
pub struct CaseArgs {
    /// Case file (TOML); without it the paper's base case (Fig. 1).
    file: Option<PathBuf>,
    /// Particle Reynolds number Re_p.
    #[arg(long)]
    re_p: Option<f64>,
    /// Particle volume fraction φ_p.
    #[arg(long)]
    phi: Option<f64>,
    /// Density ratio ρ_p/ρ_l.
    #[arg(long)]
    density_ratio: Option<f64>,
    /// Box size over particle diameter L/d_p.
    #[arg(long)]
    l_over_dp: Option<f64>,
    /// Particle diameter over grid spacing d_p/h.
    #[arg(long)]
    dp_over_h: Option<f64>,
    /// Time steps per Stokes time.
    #[arg(long)]
    steps_per_stokes: Option<f64>,
    /// Print JSON instead of a table.
    #[arg(long)]
    json: bool,
}

/// Loads a case file (or the defaults) and applies command-line overrides.
pub fn load(file: Option<&PathBuf>) -> Result<CaseFile, String> {
    match file {
        Some(path) => CaseFile::read(path).map_err(|e| e.to_string()),
        None => Ok(CaseFile::default()),
    }
}

/// Runs the command.
pub fn run(args: CaseArgs) -> ExitCode {
    let mut file = match load(args.file.as_ref()) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let p = &mut file.physics;
    for (target, value) in [
        (&mut p.re_p, args.re_p),
        (&mut p.phi, args.phi),
        (&mut p.density_ratio, args.density_ratio),
        (&mut p.l_over_dp, args.l_over_dp),
        (&mut p.dp_over_h, args.dp_over_h),
    ] {
        if let Some(v) = value {
            *target = v;
        }
    }
    if let Some(s) = args.steps_per_stokes {
        file.numerics.steps_per_stokes = s;
    }
    let case = match derive(&file.inputs()) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if args.json {
        outln!(
            "{}",
            serde_json::to_string_pretty(&case).expect("serialise")
        );
    } else {
        outln!("case in lattice units (h = dt = rho_l = 1):");
        let rows: [(&str, String); 19] = [
            ("nodes_per_side", case.nodes_per_side.to_string()),
            ("particles", case.particles.to_string()),
            ("phi (actual)", format!("{:.6}", case.phi)),
            ("L/d_p (actual)", format!("{}", case.l_over_dp)),
            ("d_p", format!("{}", case.d_p)),
            ("r_p", format!("{}", case.r_p)),
            ("v_t", format!("{:.6e}", case.v_t)),
            ("nu", format!("{:.6e}", case.nu)),
            ("g", format!("{:.6e}", case.g)),
            ("Re_Stokes", format!("{:.6}", case.re_stokes)),
            ("stokes_time_steps", format!("{}", case.stokes_time_steps)),
            ("tau (1/2 + 3 nu)", format!("{:.6}", 0.5 + 3.0 * case.nu)),
            (
                "third_order_ghost",
                format!("{:.6}", case.third_order_ghost),
            ),
            (
                "fourth_order_ghost",
                format!("{:.6}", case.fourth_order_ghost),
            ),
            (
                "response_time_steps",
                format!("{:.4}", case.response_time_steps),
            ),
            ("mach", format!("{:.3e}", case.mach)),
            ("grid_reynolds", format!("{:.4}", case.grid_reynolds)),
            ("stability_speed", format!("{}", case.stability_speed)),
            (
                "memory",
                format!("{:.1} MiB", case.memory_bytes / 1024.0 / 1024.0),
            ),
        ];
        for (k, v) in rows {
            outln!("  {k:<22} {v}");
        }
        outln!(
            "the step count sets V_t = r_p/steps_per_stokes (Mach number), nu = V_t d_p/Re_p (tau) and the particle response time in steps; with ghost_relaxation = \"step_invariant\" the ghost factors follow nu so that steady states are those of the paper's 1000 steps per tau_s (README, \"Time-step independence\")"
        );
        for w in &case.warnings {
            outln!("warning: {w}");
        }
    }
    ExitCode::SUCCESS
}
