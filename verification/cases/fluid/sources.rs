//! The force and mass-source inputs of Eq. (10): per step, the collision adds exactly
//! `Σ f^φ` to the mass and `Σ (f + u f^φ)` to the momentum (u = the node velocity of that
//! collision), and a uniform injection of mass does not change a uniform stream.

use super::random::{random_forcing, randomise};
use crate::fluid::diagnostics::{mass_deviation, source_totals, totals};
use crate::fluid::{
    FluidKernel, FluidLattice, Forcing, Grid, ScalarField, SchemeParams, YBoundary,
};
use crate::lattice::equilibrium::NodeState;
use crate::verification::measure::sticky_max;
use crate::verification::{Case, Row, Suite};

/// Largest per-step `|ΔM − Σf^φ|/M` and `|ΔP − Σ(f + u f^φ)|/M` over 200 steps of a random
/// state on 12³ with random force (±1e-4 per component) and mass source (5e-5 ± 1e-4).
pub fn budget_errors(kernel: &dyn FluidKernel) -> (f64, f64) {
    let grid = Grid::periodic_box([12, 12, 12]);
    let mut lattice =
        FluidLattice::new(grid.clone(), SchemeParams::paper(0.05), YBoundary::Periodic)
            .expect("valid");
    randomise(&mut lattice, 3, 0.01, 0.01, 1e-3);
    let (force, source) = random_forcing(&grid, 4, 1e-4, 5e-5, 1e-4);
    let forcing = Forcing {
        force: Some(&force),
        uniform_force: [2e-5, -1e-5, 0.0],
        mass_source: Some(&source),
    };
    let (mut em, mut ep) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let before = totals(&lattice);
        let dev_before = mass_deviation(&lattice);
        kernel.step(&mut lattice, &forcing);
        let after = totals(&lattice);
        let dev_after = mass_deviation(&lattice);
        let (dm, dp) = source_totals(lattice.grid(), &lattice.u, &forcing);
        em = sticky_max(em, (dev_after - dev_before - dm).abs() / before.mass);
        let p = (0..3)
            .map(|a| (after.momentum[a] - before.momentum[a] - dp[a]).powi(2))
            .sum::<f64>()
            .sqrt();
        ep = sticky_max(ep, p / before.mass);
    }
    (em, ep)
}

/// Largest `|u − u0|` over nodes and 1000 steps of a uniform stream `u0` with a uniform mass
/// source `f^φ = 1e-3` on 8³ (the `u f^φ` momentum term keeps u unchanged).
pub fn injection_drift(kernel: &dyn FluidKernel) -> f64 {
    let u0 = [0.05, -0.03, 0.02];
    let grid = Grid::periodic_box([8, 8, 8]);
    let mut lattice =
        FluidLattice::new(grid.clone(), SchemeParams::paper(0.05), YBoundary::Periodic)
            .expect("valid");
    let source = ScalarField::filled(&grid, 1e-3);
    lattice.initialise(|_| NodeState {
        rho: 1.0 + 0.5e-3,
        u: u0,
        mass_source: 1e-3,
        ..NodeState::default()
    });
    let forcing = Forcing {
        mass_source: Some(&source),
        ..Forcing::none()
    };
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        kernel.step(&mut lattice, &forcing);
        for local in grid.interior() {
            let u = lattice
                .u
                .at(grid.interior_index(local[0], local[1], local[2]));
            for a in 0..3 {
                worst = sticky_max(worst, (u[a] - u0[a]).abs());
            }
        }
    }
    worst
}

/// The quick-suite source cases.
pub fn cases() -> Vec<Case> {
    let ids = [
        "sources/mass",
        "sources/momentum",
        "sources/uniform_injection",
    ]
    .map(String::from)
    .to_vec();
    vec![Case::new("sources", ids, Suite::Quick, |kernel| {
        let (em, ep) = budget_errors(kernel);
        vec![
            Row::at_most("sources/mass", "max |dM - sum f_phi|/M per step", em, 1e-12),
            Row::at_most(
                "sources/momentum",
                "max |dP - sum(f+u f_phi)|/M per step",
                ep,
                1e-12,
            ),
            Row::at_most(
                "sources/uniform_injection",
                "max |u - u0| over 1000 steps",
                injection_drift(kernel),
                1e-13,
            ),
        ]
    })]
}
