//! `particles/lift_shear/...` (issue #17): one particle settling through a sustained shear, the
//! flow in which Saffman's (1965) lift is defined, at the paper's Re_p = 0.05 and d_p/h = 0.25
//! (the converged preset's 50 steps per τ_s, as `particles/lift/pair`).
//!
//! The shear is a vertical Kolmogorov flow `u_z = U sin(kx)`, `k = 2π/L`, held by the body force
//! `f_z = ρνk²U sin(kx)` (`CoupledSystem::body_force`; its steady state is `kolmogorov/*`'s,
//! turned on its side). The particle settles at the plane `x = 0`, where `u_z = 0` and the
//! shear `G = ∂_x u_z = Uk` is largest and uniform to `O((kx)²)`. Its slip `u − V` points up
//! (+z), the vorticity is `ω_y = −G`, and the lift `∝ (u − V) × ω` points to +x: towards the
//! side where the fluid moves faster relative to the particle, Saffman's direction for a
//! sphere that lags the flow. In lateral equilibrium the lift balances the drag of the lateral
//! slip, so the particle drifts at `v_x = F_L/K` (K = 3πμd f(Re) g(φ), Table I).
//!
//! What the rows prove:
//!
//! * `.../lift_off`: the lateral drift with the closure off, which the lattice resolves by
//!   itself (the two-way coupled point force's disturbance in the shear; its outer, Oseen–
//!   Saffman region is ~√(ν/G) = the Saffman length, resolved here). Reported, and over the
//!   closure's own drift.
//! * `.../grid/closure_part`: the drift the closure adds (lift on minus lift off) over Table
//!   I's `F_L/K` (written out in the case, apart from the code's closures: Saffman's
//!   `1.615 μd²√(G/ν) w` times Mei's f_CL over `3πμd g(φ)`, positive = +x) for the grid
//!   vorticity of the flow, `G = A sin(kh)/h` (A: the steady amplitude
//!   measured at the end; `sin(kh)/h`: the symbol of the central differences, reading P8), at
//!   the slip `w` of the particle's vertical balance `(ρ_p − ρ̄)V_p g = K w` with its own φ
//!   (`.../own_phi`, about 0.005: it enters ρ̄ and g(φ), and moves the drift by −3%). Checked
//!   to 1 ± 0.02: what is left is the self-lift off a node (~1e-4 V_t against a drift of
//!   8e-3, `particles/lift/self/*`) and the start's transient.
//! * `.../oseen_filtered/closure_part`: the same with `lift_vorticity = "oseen_filtered"`
//!   (P16), against the analytic filtered shear `G exp(−k²σ²/2)`, σ = ν/V_t, to 1 ± 0.02; and
//!   `.../oseen_filtered/attenuation`, the filtered part over the grid part against the same
//!   ratio of Table I's drifts, to 1 ± 0.005 (the two runs differ only in the vorticity the
//!   lift samples, so slip and g(φ) cancel; the self-lift of the particle's own vorticity,
//!   ~1e-4 V_t, is in the grid run only). A shear coherent over the Oseen
//!   length keeps its lift, reduced by the filter's known attenuation, where a neighbour's
//!   disturbance loses > 90% of it (`particles/lift/pair/*/oseen_filtered_part`).
//! * `.../epsilon`: McLaughlin's (1991) `ε = √(Gν)/|u − V|` of the flow, with V_t for the slip
//!   (reported; the slip of the balance is 1.5% less): Saffman's
//!   result is the limit ε → ∞; for ε of order one McLaughlin's weak-shear lift is smaller,
//!   which Table I's Saffman–Mei closure does not contain; `.../mclaughlin/closure_part`: the
//!   closure with his factor (`lift = "mclaughlin_mei"`) against its own F_L/K, to 1 ± 0.02.

use super::lift_pair::{lift_inputs, Lift, RE};
use super::system;
use crate::coupling::mapping::stencil;
use crate::coupling::CoupledSystem;
use crate::fluid::{FluidKernel, VectorField};
use crate::lattice::equilibrium::NodeState;
use crate::verification::measure::projection;
use crate::verification::{Case, Row, Suite};
use std::f64::consts::PI;

/// Box edge in nodes: the shear's wavelength (kσ = 0.98 for σ = ν/V_t = 5 h).
const L: usize = 32;
/// McLaughlin's ε of the imposed shear (G = ε² V_t²/ν; U = G/k = 0.0064 at L = 32).
const EPSILON: f64 = 1.0;
/// Before the drift is measured: `SETTLE_STOKES` (the particle's near field forms in
/// d²/ν ≈ 0.1 τ_s, the start's half-force transient decays at νk² ≈ 0.024 per τ_s). Over
/// `MEASURE_STOKES` the particle moves ~0.1 h sideways.
use super::lift_pair::{steps, MEASURE_STOKES, SETTLE_STOKES};
/// Tolerance of the closure parts (see the module documentation): what is left after the
/// particle's own φ is in the expectation is the self-lift (≈ 1%) and the start's transient.
const TOL: f64 = 0.02;
/// Tolerance of the filtered-over-grid ratio, in which the slip, g(φ) and the self-disturbance
/// cancel (the two runs differ only in the vorticity the lift samples).
const ATTENUATION_TOL: f64 = 0.005;

/// The particle's system in the steady shear of amplitude `u`: the fluid starts in the
/// analytic state (as `kolmogorov/*`) and the body force holds it.
fn sheared(lift: Lift, u: f64) -> (crate::cases::LatticeCase, CoupledSystem) {
    let c = L as f64 / 2.0;
    // just below the plane x = 0 (a node), so that it drifts across it
    let at = [[L as f64 - 0.05, c, L as f64 - 0.5]];
    let (case, mut s) = system(&lift_inputs(1, lift, RE, L), &at);
    let k = 2.0 * PI / L as f64;
    let nu = case.nu;
    s.fluid.initialise(|x| {
        let (sn, cs) = (k * x[0] as f64).sin_cos();
        let mut grad_u = [[0.0; 3]; 3];
        grad_u[0][2] = u * k * cs;
        NodeState {
            rho: 1.0,
            u: [0.0, 0.0, u * sn],
            grad_u,
            force: [0.0, 0.0, nu * k * k * u * sn],
            mass_source: 0.0,
        }
    });
    let grid = s.fluid.grid().clone();
    s.body_force = Some(VectorField::from_fn(&grid, |x| {
        [0.0, 0.0, nu * k * k * u * (k * x[0] as f64).sin()]
    }));
    (case, s)
}

/// What one run measured: the lateral drift in V_t, the flow's amplitude at the end and the
/// particle's own volume fraction at its position, averaged over the measurement.
struct Drift {
    v_x: f64,
    amplitude: f64,
    phi: f64,
}

fn drift(kernel: &dyn FluidKernel, lift: Lift, u: f64) -> Drift {
    let (case, mut s) = sheared(lift, u);
    for _ in 0..steps(SETTLE_STOKES) {
        s.step(kernel).expect("valid step");
    }
    let a = s.particles.x[0][0];
    let grid = s.fluid.grid().clone();
    let mut phi = 0.0;
    for _ in 0..steps(MEASURE_STOKES) {
        phi += stencil(&grid, s.particles.position(0)).interpolate_scalar(s.volume_fraction());
        s.step(kernel).expect("valid step");
    }
    let k = 2.0 * PI / L as f64;
    let shape = VectorField::from_fn(&grid, |x| [0.0, 0.0, (k * x[0] as f64).sin()]);
    // the displacement, across the periodic seam x = L ≡ 0 either way
    let l = L as f64;
    let dx = s.particles.x[0][0] - a;
    let dx = dx - l * (dx / l).round();
    Drift {
        v_x: dx / steps(MEASURE_STOKES) as f64 / case.v_t,
        amplitude: projection(&grid, &s.fluid.u, &shape),
        phi: phi / steps(MEASURE_STOKES) as f64,
    }
}

fn ids() -> Vec<String> {
    [
        "epsilon",
        "lift_off",
        "lift_off_over_closure",
        "grid/closure_part",
        "oseen_filtered/closure_part",
        "oseen_filtered/attenuation",
        "own_phi",
        "mclaughlin/closure_part",
    ]
    .iter()
    .map(|s| format!("particles/lift_shear/{s}"))
    .collect()
}

fn rows(kernel: &dyn FluidKernel) -> Vec<Row> {
    let (case, s) = sheared(Lift::Grid, 0.0);
    let (nu, vt) = (case.nu, case.v_t);
    let k = 2.0 * PI / L as f64;
    // the shear of ε, and the amplitude whose central-difference shear it is
    let g_target = EPSILON * EPSILON * vt * vt / nu;
    let u = g_target / k.sin();
    let off = drift(kernel, Lift::Off, u);
    let grid = drift(kernel, Lift::Grid, u);
    let filtered = drift(kernel, Lift::OseenFiltered, u);
    let mclaughlin = drift(kernel, Lift::Mclaughlin, u);
    // Table I's drift F_L/K for the shear G the particle samples, written out here apart from
    // the code's closures: Saffman's F_L = 1.615 μ d² √(G/ν) w times Mei's f_CL (Table I's
    // π ρ r³ C_L w G with C_L = 4.1126 f_CL/√Re_s), times McLaughlin's J(ε)/J(∞) where asked
    // (Mei's fit, 0.1 ≤ ε ≤ 20), over K = 3πμd g(φ) (Stokes drag, Re_p < 0.5), at the slip w of
    // the vertical balance (ρ_p − ρ̄)V_p g = K w with the particle's own φ in ρ̄ and g(φ),
    // directed to +x (Saffman's side for a lagging sphere)
    let sphere = s.model.sphere;
    let closure = |g: f64, phi: f64, mclaughlin: bool| {
        let (d, rho_p) = (sphere.d, sphere.rho_p);
        let hindrance = (1.0 - phi).powf(-2.65);
        let w = vt * (1.0 - phi) / hindrance;
        let re = w * d / nu;
        let re_s = d * d * g / nu;
        let beta = re_s / (2.0 * re);
        let f_cl = (1.0 - 0.3314 * beta.sqrt()) * (-0.1 * re).exp() + 0.3314 * beta.sqrt();
        let eps = (g * nu).sqrt() / w;
        let j = if mclaughlin {
            0.3 * (1.0 + (2.5 * (eps.log10() + 0.191)).tanh())
                * (2.0 / 3.0 + (6.0 * (eps - 0.32)).tanh())
        } else {
            1.0
        };
        debug_assert!(rho_p > 1.0 && (0.1..=20.0).contains(&eps));
        let lift = 1.615 * nu * d * d * (g / nu).sqrt() * w * f_cl * j;
        lift / (3.0 * PI * nu * d * hindrance) / vt
    };
    // the steady shear: the measured amplitude times the central differences' symbol
    let g_grid = grid.amplitude * k.sin();
    let sigma = nu / vt;
    let attenuation = (-0.5 * (k * sigma).powi(2)).exp();
    let g_filtered = filtered.amplitude * k.sin() * attenuation;
    let expected_grid = closure(g_grid, grid.phi, false);
    let expected_filtered = closure(g_filtered, filtered.phi, false);
    let expected_mclaughlin = closure(mclaughlin.amplitude * k.sin(), mclaughlin.phi, true);
    vec![
        Row::report(
            "particles/lift_shear/epsilon",
            &format!(
                "McLaughlin's eps = sqrt(G nu)/V_t of the shear (G = {g_grid:.3e}; Saffman length sqrt(nu/G) = {:.1} h, Oseen length {sigma:.1} h)",
                (nu / g_grid).sqrt()
            ),
            (g_grid * nu).sqrt() / vt,
            EPSILON,
        ),
        Row::report(
            "particles/lift_shear/lift_off",
            "lateral drift with the lift off: what the lattice resolves (V_t)",
            off.v_x,
            0.0,
        ),
        Row::report(
            "particles/lift_shear/lift_off_over_closure",
            "that drift over the closure's Table I drift F_L/K at the grid shear",
            off.v_x / expected_grid,
            0.0,
        ),
        Row::report(
            "particles/lift_shear/own_phi",
            "the particle's own phi_p at its position, mean over the measurement (its slip and g(phi))",
            grid.phi,
            0.0,
        ),
        Row::within(
            "particles/lift_shear/grid/closure_part",
            &format!(
                "(drift lift on - lift off) over F_L/K = {expected_grid:.3e} V_t at the grid shear (Table I, +x)"
            ),
            (grid.v_x - off.v_x) / expected_grid,
            1.0,
            TOL,
        ),
        Row::within(
            "particles/lift_shear/oseen_filtered/closure_part",
            &format!(
                "the same, vorticity filtered at nu/V_t, over F_L/K = {expected_filtered:.3e} V_t at G exp(-k^2 sigma^2/2)"
            ),
            (filtered.v_x - off.v_x) / expected_filtered,
            1.0,
            TOL,
        ),
        Row::within(
            "particles/lift_shear/mclaughlin/closure_part",
            &format!(
                "the same with McLaughlin's factor J(eps)/J(inf) = {:.3}, over its F_L/K = {expected_mclaughlin:.3e} V_t",
                expected_mclaughlin / expected_grid
            ),
            (mclaughlin.v_x - off.v_x) / expected_mclaughlin,
            1.0,
            TOL,
        ),
        Row::within(
            "particles/lift_shear/oseen_filtered/attenuation",
            &format!(
                "filtered over grid closure part, over Table I's ratio (the filter's exp(-k^2 sigma^2/2) = {attenuation:.3} on the shear)"
            ),
            (filtered.v_x - off.v_x) / (grid.v_x - off.v_x) / (expected_filtered / expected_grid),
            1.0,
            ATTENUATION_TOL,
        ),
    ]
}

/// The case (quick suite: four runs of 2400 steps on 32³ nodes).
pub fn cases() -> Vec<Case> {
    vec![Case::new("particles/lift_shear", ids(), Suite::Quick, rows)]
}
