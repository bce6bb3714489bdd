//! `particles/caflisch_luke/...`: the velocity fluctuations of a Poisson-random suspension of
//! point Stokeslets in a periodic box (Caflisch & Luke 1985; validation note D7): at φ = 0.01,
//! L/d_p = 40, the continuum periodic lattice sum predicts `ΔV_∥/V_s = 0.64` and
//! `ΔV_⊥/V_s = 0.18`. Measured at t = 0.5 τ_s (six viscous e-foldings of the box mode, before
//! the microstructure evolves), Re_p = 1e-3, variances averaged over 32 seeds. This checks the
//! collective long-range hydrodynamics of the coupling.
//!
//! The continuum sum is for unregularised Stokeslets. On the lattice every force is spread and
//! sampled with the trilinear weights, which removes the contribution of pairs closer than a
//! few spacings: the exact Poisson sum of this lattice (`pair_velocity_variance`) falls short
//! of the continuum variance by `≈ 2.25 h/L` (in units of V_s²; 0.451 / 0.546 / 0.578 / 0.594 /
//! 0.610 for ΔV_∥ at L/h = 10 / 20 / 30 / 40 / 60 against 0.64), i.e. linearly in the
//! regularisation length. So the suspension runs at two resolutions, d_p/h = 0.25 and 0.5
//! (L/h = 10 and 20; the particle size only sets the regularisation of the point force here):
//! each is checked against this lattice's exact Poisson sum, and the variance extrapolated
//! linearly to h/L → 0 is checked against the continuum values.

use super::system;
use crate::cases::setup::initial_positions;
use crate::cases::{CaseInputs, PlacementKind};
use crate::coupling::self_interaction::pair_velocity_variance;
use crate::fluid::FluidKernel;
use crate::verification::measure::id_number;
use crate::verification::{Case, Row, Suite};

const SEEDS: u64 = 32;
/// Resolutions: d_p/h (L/h = 40 d_p/h).
pub const RESOLUTIONS: [f64; 2] = [0.25, 0.5];
/// Lattice viscosity of the runs (ν = V_t d_p/Re_p); t = 0.5 τ_s is then 6.2 box e-foldings.
const NU: f64 = 0.3;

fn inputs(dp_over_h: f64, seed: u64) -> CaseInputs {
    // V_t = (d/2)/S and ν = V_t d/Re give S = d²/(2 Re ν)
    let re = 1e-3;
    CaseInputs {
        re_p: re,
        phi: 0.01,
        l_over_dp: 40.0,
        dp_over_h,
        steps_per_stokes: dp_over_h * dp_over_h / (2.0 * re * NU),
        placement: PlacementKind::Random,
        seed,
        ..CaseInputs::paper_base()
    }
}

/// `(ΔV_∥/V_s, ΔV_⊥/V_s)` of this lattice's exact Poisson prediction at `dp_over_h`.
pub fn lattice_prediction(dp_over_h: f64) -> (f64, f64) {
    let case = crate::cases::derive(&inputs(dp_over_h, 1)).expect("valid");
    let pair = pair_velocity_variance(&case.scheme(), case.nodes_per_side);
    // V_s = F/K with K the Stokes drag factor: Var/V_s² = (N_p − 1) K² Σ
    let k = 3.0 * std::f64::consts::PI * case.nu * case.d_p;
    let pairs = (case.particles - 1) as f64;
    (
        (pairs * k * k * pair[2]).sqrt(),
        (pairs * k * k * 0.5 * (pair[0] + pair[1])).sqrt(),
    )
}

/// Seed-averaged variances `(Var V_∥, Var V_⊥)/V_s²` at `dp_over_h`, with their standard
/// errors from the scatter between seeds.
pub struct Variances {
    /// Mean of `Var V_∥/V_s²` over the seeds.
    pub par: f64,
    /// Mean of `Var V_⊥/V_s²`.
    pub perp: f64,
    /// Standard error of `par`.
    pub par_se: f64,
    /// Standard error of `perp`.
    pub perp_se: f64,
}

/// Runs the seeds at `dp_over_h`.
pub fn variances(kernel: &dyn FluidKernel, dp_over_h: f64) -> Variances {
    let mut samples: Vec<(f64, f64)> = Vec::new();
    for seed in 1..=SEEDS {
        let inputs = inputs(dp_over_h, seed);
        let case = crate::cases::derive(&inputs).expect("valid");
        let (case, mut s) = system(&inputs, &initial_positions(&inputs, &case));
        for _ in 0..(0.5 * case.stokes_time_steps).round() as u64 {
            s.step(kernel).expect("valid step");
        }
        let p = &s.particles;
        let n = p.len() as f64;
        let var = |c: &[f64]| {
            let m = c.iter().sum::<f64>() / n;
            c.iter().map(|v| (v - m).powi(2)).sum::<f64>() / n
        };
        let vt2 = case.v_t * case.v_t;
        samples.push((
            var(&p.v[2]) / vt2,
            0.5 * (var(&p.v[0]) + var(&p.v[1])) / vt2,
        ));
    }
    let n = samples.len() as f64;
    let mean = |f: &dyn Fn(&(f64, f64)) -> f64| samples.iter().map(f).sum::<f64>() / n;
    let se = |f: &dyn Fn(&(f64, f64)) -> f64, m: f64| {
        (samples.iter().map(|s| (f(s) - m).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
    };
    let par = mean(&|s| s.0);
    let perp = mean(&|s| s.1);
    Variances {
        par,
        perp,
        par_se: se(&|s| s.0, par),
        perp_se: se(&|s| s.1, perp),
    }
}

/// The quick-suite Caflisch–Luke case.
pub fn cases() -> Vec<Case> {
    let name = "particles/caflisch_luke";
    let mut ids = vec![format!("{name}/par"), format!("{name}/perp")];
    for dp in RESOLUTIONS {
        ids.push(format!("{name}/dp_over_h={}/par_lattice", id_number(dp)));
        ids.push(format!("{name}/dp_over_h={}/perp_lattice", id_number(dp)));
    }
    vec![Case::new(name, ids, Suite::Quick, move |kernel| {
        let mut rows = Vec::new();
        let mut measured = Vec::new();
        for dp in RESOLUTIONS {
            let v = variances(kernel, dp);
            let (lpar, lperp) = lattice_prediction(dp);
            let tag = format!("{name}/dp_over_h={}", id_number(dp));
            // Tolerance: three standard errors of the seed average
            // (amplitude SE = SE(Var)/(2 ΔV)).
            let (par, perp) = (v.par.sqrt(), v.perp.sqrt());
            let (se_par, se_perp) = (v.par_se / (2.0 * par), v.perp_se / (2.0 * perp));
            rows.push(Row::within(
                format!("{tag}/par_lattice"),
                "dV_par/V_s vs this lattice's Poisson sum, 3 SE",
                par,
                lpar,
                3.0 * se_par,
            ));
            rows.push(Row::within(
                format!("{tag}/perp_lattice"),
                "dV_perp/V_s vs this lattice's Poisson sum, 3 SE",
                perp,
                lperp,
                3.0 * se_perp,
            ));
            measured.push((1.0 / (40.0 * dp), v.par, v.perp));
        }
        // linear extrapolation of the variance in h/L to the continuum
        let [(x1, p1, q1), (x2, p2, q2)] = [measured[0], measured[1]];
        let extrapolate = |a: f64, b: f64| a + (b - a) * (0.0 - x1) / (x2 - x1);
        rows.insert(
            0,
            Row::within(
                format!("{name}/perp"),
                "dV_perp/V_s, extrapolated to h/L -> 0",
                extrapolate(q1, q2).sqrt(),
                0.18,
                0.018,
            ),
        );
        rows.insert(
            0,
            Row::within(
                format!("{name}/par"),
                "dV_par/V_s, extrapolated to h/L -> 0",
                extrapolate(p1, p2).sqrt(),
                0.64,
                0.064,
            ),
        );
        rows
    })]
}
