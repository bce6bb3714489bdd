//! Plane Poiseuille flow between half-way bounce-back walls, driven by a uniform body force
//! `G` along x: `u_x(y) = (G/2ν)(y − y_lo)(y_hi − y)`.
//!
//! Assumed wall location (tested here): half a spacing outside the first and last node layers,
//! `y_lo = −1/2`, `y_hi = H − 1/2` in node coordinates, so the channel width is `H` spacings.
//! A wrong wall location would make the error first order; the observed order tests it, and
//! the wall position fitted from the computed profile is reported.

use super::run_to_steady;
use crate::fluid::diagnostics::sum_interior;
use crate::fluid::{FluidKernel, FluidLattice, Forcing, Grid, SchemeParams, YBoundary};
use crate::lattice::equilibrium::NodeState;
use crate::verification::measure::{id_number, observed_order};
use crate::verification::{Case, Row, Suite};
use std::f64::consts::PI;

/// Centre-line velocity of the analytic profile.
const U_MAX: f64 = 0.01;
const WIDTHS: [usize; 4] = [8, 16, 32, 64];

fn analytic(g: f64, nu: f64, h: usize, y: usize) -> f64 {
    let y = y as f64;
    g / (2.0 * nu) * (y + 0.5) * (h as f64 - 0.5 - y)
}

/// The steady profile of a channel of `h` nodes: returns (relative L2 error, wall offset),
/// where the wall offset is the distance of the fitted parabola's lower zero from `y = −1/2`.
pub fn steady_profile(kernel: &dyn FluidKernel, nu: f64, h: usize) -> (f64, f64) {
    let g = 8.0 * nu * U_MAX / (h * h) as f64;
    let grid = Grid::periodic_box([1, h, 1]);
    let mut lattice = FluidLattice::new(grid, SchemeParams::paper(nu), YBoundary::BounceBackWalls)
        .expect("valid viscosity");
    lattice.initialise(|x| {
        let mut grad_u = [[0.0; 3]; 3];
        grad_u[1][0] = g / (2.0 * nu) * (h as f64 - 1.0 - 2.0 * x[1] as f64);
        NodeState {
            rho: 1.0,
            u: [analytic(g, nu, h, x[1]), 0.0, 0.0],
            grad_u,
            force: [g, 0.0, 0.0],
            mass_source: 0.0,
        }
    });
    let forcing = Forcing::uniform([g, 0.0, 0.0]);
    let slowest = nu * (PI / h as f64).powi(2);
    let error = |lat: &FluidLattice| {
        let grid = lat.grid();
        let [num, den] = sum_interior(grid, |idx| {
            let y = grid.coordinates(idx).expect("interior")[1];
            let a = analytic(g, nu, h, y);
            [(lat.u.comp[0][idx] - a).powi(2), a * a]
        });
        (num / den).sqrt()
    };
    let l2 = run_to_steady(kernel, &mut lattice, &forcing, slowest, 1e-4, error);
    // Least-squares parabola u = c0 + c1 y + c2 y² through the profile, and its lower zero.
    let profile: Vec<(f64, f64)> = (0..h)
        .map(|y| {
            let idx = lattice.grid().interior_index(0, y, 0);
            (y as f64, lattice.u.comp[0][idx])
        })
        .collect();
    let [c0, c1, c2] = fit_parabola(&profile);
    let disc = (c1 * c1 - 4.0 * c2 * c0).sqrt();
    let lower = ((-c1 + disc) / (2.0 * c2)).min((-c1 - disc) / (2.0 * c2));
    (l2, lower + 0.5)
}

/// Least-squares coefficients of `c0 + c1 y + c2 y²` (normal equations, 3×3, nalgebra).
fn fit_parabola(points: &[(f64, f64)]) -> [f64; 3] {
    let mut a = nalgebra::Matrix3::<f64>::zeros();
    let mut b = nalgebra::Vector3::<f64>::zeros();
    for &(y, u) in points {
        let basis = [1.0, y, y * y];
        for r in 0..3 {
            b[r] += basis[r] * u;
            for c in 0..3 {
                a[(r, c)] += basis[r] * basis[c];
            }
        }
    }
    let x = a.lu().solve(&b).expect("parabola fit is well posed");
    [x[0], x[1], x[2]]
}

/// The quick-suite Poiseuille cases.
pub fn cases() -> Vec<Case> {
    [0.01, 0.1]
        .into_iter()
        .map(|nu| {
            let name = format!("poiseuille/nu={}", id_number(nu));
            let mut ids: Vec<String> = WIDTHS.iter().map(|h| format!("{name}/H={h}")).collect();
            ids.push(format!("{name}/order"));
            ids.push(format!("{name}/wall"));
            let n = name.clone();
            Case::new(name, ids, Suite::Quick, move |kernel| {
                let results: Vec<(f64, f64)> = WIDTHS
                    .iter()
                    .map(|&h| steady_profile(kernel, nu, h))
                    .collect();
                let mut rows: Vec<Row> = WIDTHS
                    .iter()
                    .zip(&results)
                    .map(|(h, r)| {
                        Row::report(format!("{n}/H={h}"), "relative L2 error (info)", r.0, 0.0)
                    })
                    .collect();
                let errors: Vec<f64> = results.iter().map(|r| r.0).collect();
                rows.push(Row::at_least(
                    format!("{n}/order"),
                    "observed order 8-16-32-64",
                    observed_order(&errors),
                    1.8,
                ));
                // The fitted wall is within 1% of a spacing of y = −1/2 at H = 64.
                rows.push(Row::within(
                    format!("{n}/wall"),
                    "fitted wall - (-1/2), H=64",
                    results[3].1,
                    0.0,
                    1e-2,
                ));
                rows
            })
        })
        .collect()
}
