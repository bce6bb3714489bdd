//! `particles/momentum/...`: the momentum budget of the two-way coupled step.
//!
//! Per step, with `P = Σ_x Σ_i c_i N_i + Σ_p m_p V_p`:
//! * volume-fraction terms off: `ΔP = Σ_p F_G + F_c·(nodes)` (gravity and buoyancy on the
//!   particles plus the compensating force; zero with the default compensation): the fluid
//!   receives exactly `−Σ I_p`, whatever the integrator;
//! * on: the scheme adds its own terms, `ΔP = Σ F_G + F_c·(nodes) + Σ_j (f_j − φ_l f_j) +
//!   Σ_j u_j f^φ_j` (the back-coupling is divided by φ_l, Eq. 10, and the mass source carries
//!   momentum, Eq. 10); the liquid-weighted back-coupling `Σ φ_l f` is still `−Σ I_p`.
//!
//! With the default compensation (`total_momentum`) the right-hand side vanishes and `P` is
//! conserved; with `weight` the scheme's terms remain and the budget is checked term by term.
//! Errors are relative to the particles' terminal momentum `N_p m_p V_t`. The drift of the
//! liquid-weighted total `Σ φ_l j + Σ m_p V` over the run is reported.

use super::system;
use crate::cases::{CaseInputs, PlacementKind};
use crate::coupling::{Compensation, CoupledSystem};
use crate::fluid::diagnostics::{sum_interior, totals};
use crate::fluid::FluidKernel;
use crate::lattice::{C, Q};
use crate::verification::measure::sticky_max;
use crate::verification::{Case, Row, Suite};

const STEPS: usize = 300;

fn total_momentum(s: &CoupledSystem) -> [f64; 3] {
    let fluid = totals(&s.fluid).momentum;
    let mp = s.model.sphere.mass();
    std::array::from_fn(|a| fluid[a] + mp * s.particles.v[a].iter().sum::<f64>())
}

fn liquid_weighted_momentum(s: &CoupledSystem) -> [f64; 3] {
    let grid = s.fluid.grid();
    let pops = s.fluid.populations();
    let phi = s.volume_fraction();
    let fluid = sum_interior(grid, |i| {
        let mut j = [0.0; 3];
        for q in 0..Q {
            for a in 0..3 {
                j[a] += C[q][a] as f64 * pops.dir(q)[i];
            }
        }
        let phi_l = 1.0 - phi.data[i];
        j.map(|v| phi_l * v)
    });
    let mp = s.model.sphere.mass();
    std::array::from_fn(|a| fluid[a] + mp * s.particles.v[a].iter().sum::<f64>())
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Per-step maxima and run drift, relative to `N_p m_p V_t`.
pub struct Budget {
    /// Largest `|ΔP − (the budget's right-hand side)|`.
    pub residual: f64,
    /// Largest `|ΔP|`.
    pub change: f64,
    /// Largest `|Σ φ_l f + Σ I|`.
    pub exchange: f64,
    /// Change of `Σ φ_l j + Σ m_p V` over the run.
    pub liquid_weighted_drift: f64,
}

/// The momentum budget of 300 coupled steps.
pub fn budget(
    kernel: &dyn FluidKernel,
    particles: usize,
    volume_fraction_terms: bool,
    compensation: Compensation,
) -> Budget {
    let mut inputs = CaseInputs {
        re_p: 0.6,
        l_over_dp: 64.0, // 16³ nodes
        steps_per_stokes: 100.0,
        particles: Some(particles),
        phi: 0.0,
        placement: PlacementKind::Random,
        seed: 3,
        ..CaseInputs::paper_base()
    };
    inputs.coupling.volume_fraction_terms = volume_fraction_terms;
    inputs.coupling.compensation = compensation;
    let case = crate::cases::derive(&inputs).expect("valid");
    let positions = crate::cases::setup::initial_positions(&inputs, &case);
    let (case, mut s) = system(&inputs, &positions);
    let scale = particles as f64 * s.model.sphere.mass() * case.v_t;
    let (mut worst, mut exchange, mut change) = (0.0f64, 0.0f64, 0.0f64);
    let start = liquid_weighted_momentum(&s);
    for _ in 0..STEPS {
        let before = total_momentum(&s);
        s.step(kernel).expect("valid step");
        let after = total_momentum(&s);
        let b = s.budget;
        let residual: [f64; 3] = std::array::from_fn(|a| {
            let mut expected = b.gravity[a] + b.compensation[a];
            if volume_fraction_terms {
                expected +=
                    b.back_coupling[a] - b.back_coupling_liquid_weighted[a] + b.source_momentum[a];
            }
            after[a] - before[a] - expected
        });
        worst = sticky_max(worst, norm(residual) / scale);
        change = sticky_max(
            change,
            norm(std::array::from_fn(|a| after[a] - before[a])) / scale,
        );
        let mismatch: [f64; 3] =
            std::array::from_fn(|a| b.back_coupling_liquid_weighted[a] + b.interphase[a]);
        exchange = sticky_max(exchange, norm(mismatch) / scale);
    }
    let end = liquid_weighted_momentum(&s);
    Budget {
        residual: worst,
        change,
        exchange,
        liquid_weighted_drift: norm(std::array::from_fn(|a| end[a] - start[a])) / scale,
    }
}

/// The quick-suite momentum cases.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for (tag, n) in [("one", 1usize), ("many", 1000usize)] {
        let name = format!("particles/momentum/{tag}");
        let ids = vec![
            format!("{name}/vf_off"),
            format!("{name}/vf_on"),
            format!("{name}/vf_on/weight_budget"),
            format!("{name}/vf_on/exchange"),
            format!("{name}/vf_on/liquid_weighted_drift"),
        ];
        let nm = name.clone();
        cases.push(Case::new(name, ids, Suite::Quick, move |kernel| {
            let off = budget(kernel, n, false, Compensation::TotalMomentum);
            let on = budget(kernel, n, true, Compensation::TotalMomentum);
            let weight = budget(kernel, n, true, Compensation::Weight);
            vec![
                Row::at_most(
                    format!("{nm}/vf_off"),
                    "max |dP|/(N_p m_p V_t) per step",
                    off.change,
                    1e-12,
                ),
                Row::at_most(
                    format!("{nm}/vf_on"),
                    "max |dP|/(N_p m_p V_t) per step",
                    on.change,
                    1e-12,
                ),
                Row::at_most(
                    format!("{nm}/vf_on/weight_budget"),
                    "compensation=weight: max budget residual",
                    weight.residual,
                    1e-12,
                ),
                Row::at_most(
                    format!("{nm}/vf_on/exchange"),
                    "max |sum phi_l f + sum I|/(N_p m_p V_t)",
                    on.exchange,
                    1e-12,
                ),
                Row::report(
                    format!("{nm}/vf_on/liquid_weighted_drift"),
                    "drift of sum phi_l j + sum m V, 300 steps (info)",
                    on.liquid_weighted_drift,
                    0.0,
                ),
            ]
        }));
    }
    cases
}
