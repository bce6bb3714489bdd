//! `timestep/*`: what the number of time steps per Stokes time does to the results (issue #15).
//!
//! The paper uses 1000 steps per τ_s. A count `c` changes the lattice viscosity
//! `ν = V_t d_p/Re_p ∝ 1/c` (τ = 1/2 + 3ν), the Mach number and the particle's response time in
//! steps. With the paper's ghost factors fixed (`T⁺ = −0.8 T⁻`, `F⁺ = 0`) it also changes the
//! scheme's steady response to a point force at the grid scale; `ghost_relaxation =
//! "step_invariant"` carries the ghost rates with ν so that it does not (see
//! [`crate::fluid::SchemeParams::paper_step_invariant`]).
//!
//! * `timestep/steady/re={Re}/{ghosts}/steps={c}/response` — exact, in Fourier space: the
//!   steady velocity response per unit point force, `ν R(r)` at the 27 node offsets around the
//!   force (the quantity behind the self-induced velocity and the interactions of particles
//!   within a cell), in a box of 20 nodes, as the largest difference from the 1000-step
//!   response over the largest entry. `step_invariant`: zero to 1e-9 (round-off); `fixed`:
//!   reported.
//! * `timestep/transient/re={Re}/{sc}/{ghosts}/steps={c}/...` — deterministic: one initial
//!   state (φ = 0.01, L/d_p = 40, d_p/h = 0.25: 10³ nodes, 1222 particles, fluid and particles
//!   at rest), 10 τ_s of the early transient (the Caflisch–Luke growth, before the suspension's
//!   chaos decorrelates the runs), sampled every τ_s/2, at 1000, 500, 200, 100, 50, 20 and 10
//!   steps per τ_s, on the fast path (the kernel is not what is compared; `kernels/coupled`
//!   proves the paths equal). Against the 1000-step curves: `mean`, the largest relative
//!   difference of ⟨V_par⟩ over the developed half t ∈ [5, 10] τ_s, within 1e-3 at counts ≥ 50
//!   (half the standard error of a long-window mean, ±0.2%); `fluctuations`, the same for
//!   ΔV_par and ΔV_perp, within 1e-2 (half the ±2% of the amplitudes); `start_up`, the largest
//!   relative difference of the three over the whole curve, t ≥ τ_s/2 (the start from rest,
//!   reported); `positions`, the rms difference of the particle positions at 10 τ_s in
//!   lattice units (reported). `order`: the observed order of the `fluctuations` difference
//!   from 20 to 10 steps (reported). Rows of `ghost_relaxation = "fixed"` are reported.
//!
//! Quick suite: the steady rows at Re_p = 0.05, and the transient at Re_p = 0.05 and 0.33 with
//! the default readings (step-invariant ghosts, no self-correction). Full suite: Re_p = 2, the
//! self-correction on, and the fixed ghosts (the error before the change).

use crate::cases::setup::{build_system, initial_positions};
use crate::cases::{derive, CaseInputs, PAPER_STEPS_PER_STOKES};
use crate::coupling::SelfInteraction;
use crate::fluid::{kernel_by_name, GhostRelaxation, SchemeParams};
use crate::statistics::snapshot;
use crate::verification::measure::{id_number, sticky_max};
use crate::verification::{Case, Row, Suite};
use rayon::prelude::*;

/// The step counts compared, the paper's first.
pub const COUNTS: [f64; 7] = [1000.0, 500.0, 200.0, 100.0, 50.0, 20.0, 10.0];
/// The smallest count whose transient rows are checked.
pub const CHECKED_FROM: f64 = 50.0;
/// Duration of the transient, in Stokes times.
const DURATION: f64 = 10.0;
/// Samples per Stokes time.
const SAMPLES_PER_STOKES: f64 = 2.0;
/// Start of the developed half of the transient, in Stokes times.
const DEVELOPED_FROM: f64 = 5.0;
/// Tolerance of the mean settling velocity's curve (relative).
const MEAN_TOL: f64 = 1e-3;
/// Tolerance of the fluctuation amplitudes' curves (relative).
const FLUCTUATION_TOL: f64 = 1e-2;
/// Nodes per side of the steady-response box.
const STEADY_NODES: usize = 20;

fn ghost_name(g: GhostRelaxation) -> &'static str {
    match g {
        GhostRelaxation::StepInvariant => "step_invariant",
        GhostRelaxation::Fixed => "fixed",
    }
}

/// The scheme of the base case's lattice (d_p/h = 0.25) at `re` and `count` steps per τ_s.
fn scheme_at(re: f64, count: f64, ghosts: GhostRelaxation) -> SchemeParams {
    let inputs = CaseInputs {
        re_p: re,
        steps_per_stokes: count,
        ghost_relaxation: ghosts,
        l_over_dp: STEADY_NODES as f64 / 0.25,
        particles: Some(1),
        ..CaseInputs::paper_base()
    };
    derive(&inputs).expect("valid").scheme()
}

/// `ν R(r)` over the 27 offsets and 3×3 components: the steady response to a unit point force
/// scaled by the viscosity (invariant when the steady states are).
fn scaled_response(params: &SchemeParams) -> Vec<f64> {
    let si = SelfInteraction::calibrate(params, STEADY_NODES, 0.0, 1.0);
    let mut out = Vec::with_capacity(243);
    for dz in -1..=1 {
        for dy in -1..=1 {
            for dx in -1..=1 {
                let r = si.response([dx, dy, dz]);
                // the Hasimoto image added by `calibrate` scales as 1/ν too
                out.extend(r.iter().flatten().map(|v| v * params.nu));
            }
        }
    }
    out
}

/// Largest difference of two responses over the largest entry of the first.
fn relative_difference(reference: &[f64], other: &[f64]) -> f64 {
    let scale = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    reference
        .iter()
        .zip(other)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, sticky_max)
        / scale
}

fn steady_case(re: f64, ghosts: GhostRelaxation, suite: Suite) -> Case {
    let name = format!(
        "timestep/steady/re={}/{}",
        id_number(re),
        ghost_name(ghosts)
    );
    let ids = COUNTS[1..]
        .iter()
        .map(|c| format!("{name}/steps={}/response", id_number(*c)))
        .collect();
    let n = name.clone();
    Case::new(name, ids, suite, move |_kernel| {
        let reference = scaled_response(&scheme_at(re, PAPER_STEPS_PER_STOKES, ghosts));
        COUNTS[1..]
            .par_iter()
            .map(|&c| {
                let d =
                    relative_difference(&reference, &scaled_response(&scheme_at(re, c, ghosts)));
                let id = format!("{n}/steps={}/response", id_number(c));
                let q = "max |nu R - nu R_1000| / max |nu R_1000|";
                match ghosts {
                    GhostRelaxation::StepInvariant => Row::at_most(id, q, d, 1e-9),
                    GhostRelaxation::Fixed => Row::report(id, q, d, 0.0),
                }
                .with_kernel("fourier")
            })
            .collect()
    })
}

/// The curves of one transient run: per sample `[⟨V_par⟩, ΔV_par, ΔV_perp]/V_t`, and the
/// final positions by particle id.
struct Transient {
    curves: Vec<[f64; 3]>,
    positions: Vec<[f64; 3]>,
    box_length: f64,
}

/// The transient's inputs at `count` steps per τ_s.
pub fn transient_inputs(
    re: f64,
    count: f64,
    self_correction: bool,
    ghosts: GhostRelaxation,
) -> CaseInputs {
    let mut inputs = CaseInputs {
        re_p: re,
        phi: 0.01,
        l_over_dp: 40.0,
        steps_per_stokes: count,
        ghost_relaxation: ghosts,
        ..CaseInputs::paper_base()
    };
    inputs.coupling.self_correction = self_correction;
    inputs
}

fn run_transient(inputs: &CaseInputs) -> Transient {
    let kernel = kernel_by_name("fast").expect("the fast kernel exists");
    let case = derive(inputs).expect("valid");
    let mut system = build_system(inputs, &case, &initial_positions(inputs, &case));
    let every = (inputs.steps_per_stokes / SAMPLES_PER_STOKES).round() as u64;
    let samples = (DURATION * SAMPLES_PER_STOKES).round() as u64;
    let mut curves = Vec::with_capacity(samples as usize);
    for _ in 0..samples {
        for _ in 0..every {
            system
                .step(kernel.as_ref())
                .expect("the transient stays finite");
        }
        let s = snapshot(&system);
        curves.push([s.v_par, s.dv_par, s.dv_perp].map(|v| v / case.v_t));
    }
    let p = &system.particles;
    let mut positions = vec![[0.0; 3]; p.len()];
    for k in 0..p.len() {
        positions[p.id[k] as usize] = p.position(k);
    }
    Transient {
        curves,
        positions,
        box_length: case.nodes_per_side as f64,
    }
}

/// Largest relative difference of curve columns `cols` over samples from `from` τ_s.
fn curve_difference(a: &Transient, b: &Transient, cols: &[usize], from: f64) -> f64 {
    a.curves
        .iter()
        .zip(&b.curves)
        .enumerate()
        .filter(|(i, _)| (*i + 1) as f64 / SAMPLES_PER_STOKES >= from)
        .flat_map(|(_, (x, y))| cols.iter().map(move |&c| (y[c] / x[c] - 1.0).abs()))
        .fold(0.0, sticky_max)
}

/// Rms distance (minimum image) between the final positions of two runs.
fn position_difference(a: &Transient, b: &Transient) -> f64 {
    let l = a.box_length;
    let sum: f64 = a
        .positions
        .iter()
        .zip(&b.positions)
        .map(|(p, q)| {
            (0..3)
                .map(|k| {
                    let d = (p[k] - q[k]).rem_euclid(l);
                    d.min(l - d).powi(2)
                })
                .sum::<f64>()
        })
        .sum();
    (sum / a.positions.len().max(1) as f64).sqrt()
}

fn transient_case(re: f64, sc: bool, ghosts: GhostRelaxation, suite: Suite) -> Case {
    let name = format!(
        "timestep/transient/re={}/{}/{}",
        id_number(re),
        if sc { "self_correction" } else { "uncorrected" },
        ghost_name(ghosts)
    );
    let mut ids = Vec::new();
    for c in &COUNTS[1..] {
        for q in ["mean", "fluctuations", "start_up", "positions"] {
            ids.push(format!("{name}/steps={}/{q}", id_number(*c)));
        }
    }
    ids.push(format!("{name}/order"));
    let n = name.clone();
    Case::new(name, ids, suite, move |_kernel| {
        let runs: Vec<Transient> = COUNTS
            .par_iter()
            .map(|&c| run_transient(&transient_inputs(re, c, sc, ghosts)))
            .collect();
        let reference = &runs[0];
        let checked = ghosts == GhostRelaxation::StepInvariant;
        let mut rows = Vec::new();
        let mut fluctuation_errors = Vec::new();
        for (run, &c) in runs.iter().zip(&COUNTS).skip(1) {
            let id = |q: &str| format!("{n}/steps={}/{q}", id_number(c));
            let mean = curve_difference(reference, run, &[0], DEVELOPED_FROM);
            let fluct = curve_difference(reference, run, &[1, 2], DEVELOPED_FROM);
            fluctuation_errors.push(fluct);
            let bound = |id: String, q: &str, v: f64, tol: f64| {
                if checked && c >= CHECKED_FROM {
                    Row::at_most(id, q, v, tol)
                } else {
                    Row::report(id, q, v, 0.0)
                }
            };
            rows.push(bound(
                id("mean"),
                "max |<V_par>/<V_par>_1000 - 1|, t in [5, 10]",
                mean,
                MEAN_TOL,
            ));
            rows.push(bound(
                id("fluctuations"),
                "max |dV/dV_1000 - 1|, par and perp, t in [5, 10]",
                fluct,
                FLUCTUATION_TOL,
            ));
            rows.push(Row::report(
                id("start_up"),
                "max |q/q_1000 - 1| of the three, t >= 0.5 (info)",
                curve_difference(reference, run, &[0, 1, 2], 0.5),
                0.0,
            ));
            rows.push(Row::report(
                id("positions"),
                "rms |x - x_1000| at 10 tau_s, lattice units (info)",
                position_difference(reference, run),
                0.0,
            ));
        }
        let k = fluctuation_errors.len();
        let order = (fluctuation_errors[k - 1] / fluctuation_errors[k - 2]).log2();
        rows.push(Row::report(
            format!("{n}/order"),
            "observed order of the fluctuations' difference, 20 -> 10 steps",
            order,
            0.0,
        ));
        rows.into_iter().map(|r| r.with_kernel("fast")).collect()
    })
}

/// The step-count cases.
pub fn cases() -> Vec<Case> {
    use GhostRelaxation::{Fixed, StepInvariant};
    let mut cases = Vec::new();
    for re in [0.05, 2.0] {
        let suite = if re < 1.0 { Suite::Quick } else { Suite::Full };
        for ghosts in [StepInvariant, Fixed] {
            cases.push(steady_case(re, ghosts, suite));
        }
    }
    for re in [0.05, 0.33, 2.0] {
        for (sc, ghosts) in [
            (false, StepInvariant),
            (true, StepInvariant),
            (false, Fixed),
            (true, Fixed),
        ] {
            let quick = re < 1.0 && !sc && ghosts == StepInvariant;
            let suite = if quick { Suite::Quick } else { Suite::Full };
            cases.push(transient_case(re, sc, ghosts, suite));
        }
    }
    cases
}
