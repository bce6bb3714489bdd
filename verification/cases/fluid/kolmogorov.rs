//! Kolmogorov flow: the steady response to the body force `f_x = F sin(2πy/L)`,
//! `u_x = U∞ sin(2πy/L)` with `U∞ = F L²/(4π²νρ)` (set to 0.01). A y-only flow, run on a
//! `1×L×1` strip of the same 3D scheme (scheme note §7c). It checks the half-force node
//! velocity `u = (j⁻ + f/2)/ρ⁻` and the force input together.

use super::{lattice_for, run_to_steady};
use crate::fluid::{FluidKernel, Forcing, Grid, VectorField};
use crate::lattice::equilibrium::NodeState;
use crate::verification::measure::{id_number, projection};
use crate::verification::{Case, Row, Suite};
use std::f64::consts::PI;

const U_INF: f64 = 0.01;

/// Steady amplitude divided by the analytic `U∞` on a strip of `L` nodes.
pub fn amplitude_ratio(kernel: &dyn FluidKernel, nu: f64, l: usize) -> f64 {
    let k = 2.0 * PI / l as f64;
    let amplitude_force = U_INF * nu * k * k;
    let grid = Grid::periodic_box([1, l, 1]);
    let shape = VectorField::from_fn(&grid, |x| [(k * x[1] as f64).sin(), 0.0, 0.0]);
    let force = VectorField::from_fn(&grid, |x| {
        [amplitude_force * (k * x[1] as f64).sin(), 0.0, 0.0]
    });
    // Start from the analytic steady state so that only the discretisation error decays.
    let mut lattice = lattice_for(grid, nu, |x| {
        let (s, c) = (k * x[1] as f64).sin_cos();
        let mut grad_u = [[0.0; 3]; 3];
        grad_u[1][0] = U_INF * k * c;
        NodeState {
            rho: 1.0,
            u: [U_INF * s, 0.0, 0.0],
            grad_u,
            force: [amplitude_force * s, 0.0, 0.0],
            mass_source: 0.0,
        }
    });
    let forcing = Forcing {
        force: Some(&force),
        ..Forcing::none()
    };
    let rate = nu * k * k;
    run_to_steady(kernel, &mut lattice, &forcing, rate, 1e-7, |lat| {
        projection(lat.grid(), &lat.u, &shape) / U_INF
    })
}

/// Prototype values (scheme note §7c) at L = 32.
fn prototype_l32(nu: f64) -> f64 {
    if nu == 0.01 {
        0.99361
    } else if nu == 0.05 {
        0.99378
    } else {
        0.99400
    }
}

/// The quick-suite Kolmogorov cases.
pub fn cases() -> Vec<Case> {
    [0.01, 0.05, 0.1]
        .into_iter()
        .map(|nu| {
            let name = format!("kolmogorov/nu={}", id_number(nu));
            let ids = vec![format!("{name}/L=32"), format!("{name}/L=64")];
            let n = name.clone();
            Case::new(name, ids, Suite::Quick, move |kernel| {
                vec![
                    // The prototype quotes 5 digits: ±1e-4.
                    Row::within(
                        format!("{n}/L=32"),
                        "U/U_inf vs prototype",
                        amplitude_ratio(kernel, nu, 32),
                        prototype_l32(nu),
                        1e-4,
                    ),
                    // Issue criterion: within 0.002 of the analytic amplitude at L = 64.
                    Row::within(
                        format!("{n}/L=64"),
                        "U/U_inf",
                        amplitude_ratio(kernel, nu, 64),
                        1.0,
                        2e-3,
                    ),
                ]
            })
        })
        .collect()
}
