//! The 3D Taylor–Green vortex at small amplitude (linear regime), whose Fourier modes all have
//! wave vectors of (1,1,1) type: `u = U(sin X cos Y cos Z, −cos X sin Y cos Z, 0)`,
//! `X = kx, ...`, decaying as `exp(−3νk²t)` while the amplitude is small enough for the
//! nonlinear terms (O(U²)) to be negligible. It probes the body-diagonal direction, where the
//! fourth-order ghost reset `F⁺ = 0` adds extra damping (scheme note §6).

use super::{lattice_for, transient_steps};
use crate::fluid::{FluidKernel, Grid, VectorField};
use crate::lattice::equilibrium::NodeState;
use crate::verification::measure::{fitted_decay_rate, id_number, observed_order};
use crate::verification::{Case, Row, Suite};
use std::f64::consts::PI;

/// Amplitude of the vortex (linear regime, issue #2 item 5b).
const AMPLITUDE: f64 = 1e-7;
/// Steps over which `ln A(t)` is fitted, after the transient.
const WINDOW: u64 = 200;
const SIZES: [usize; 3] = [16, 32, 64];

/// The velocity and its gradient `∂_a u_b` at phase `(X, Y, Z)`, per unit amplitude and `k`.
fn mode(x: [f64; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let (sx, cx) = x[0].sin_cos();
    let (sy, cy) = x[1].sin_cos();
    let (sz, cz) = x[2].sin_cos();
    let u = [sx * cy * cz, -cx * sy * cz, 0.0];
    let grad = [
        [cx * cy * cz, sx * sy * cz, 0.0],
        [-sx * sy * cz, -cx * cy * cz, 0.0],
        [-sx * cy * sz, cx * sy * sz, 0.0],
    ];
    (u, grad)
}

/// Measured `ν_eff/ν` of the Taylor–Green mode on an `L³` periodic box.
pub fn nu_ratio(kernel: &dyn FluidKernel, nu: f64, l: usize) -> f64 {
    let k = 2.0 * PI / l as f64;
    let phase = |x: [usize; 3]| [k * x[0] as f64, k * x[1] as f64, k * x[2] as f64];
    let grid = Grid::periodic_box([l, l, l]);
    let shape = VectorField::from_fn(&grid, |x| mode(phase(x)).0);
    let mut lattice = lattice_for(grid, nu, |x| {
        let (u, g) = mode(phase(x));
        NodeState {
            rho: 1.0,
            u: u.map(|v| AMPLITUDE * v),
            grad_u: g.map(|row| row.map(|v| AMPLITUDE * k * v)),
            ..NodeState::default()
        }
    });
    let rate = fitted_decay_rate(kernel, &mut lattice, &shape, transient_steps(nu), WINDOW);
    rate / (3.0 * nu * k * k)
}

/// Prototype values of scheme note §7b (`[L=16, L=32]`, runs).
fn prototype(nu: f64) -> [f64; 2] {
    if nu == 0.01 {
        [1.044, 1.0099]
    } else {
        [1.051, 1.0120]
    }
}

/// The quick-suite Taylor–Green cases.
pub fn cases() -> Vec<Case> {
    [0.01, 0.1]
        .into_iter()
        .map(|nu| {
            let name = format!("taylor_green/nu={}", id_number(nu));
            let mut ids: Vec<String> = SIZES.iter().map(|l| format!("{name}/L={l}")).collect();
            ids.push(format!("{name}/order"));
            let n = name.clone();
            Case::new(name, ids, Suite::Quick, move |kernel| rows(kernel, &n, nu))
        })
        .collect()
}

fn rows(kernel: &dyn FluidKernel, name: &str, nu: f64) -> Vec<Row> {
    let measured: Vec<f64> = SIZES.iter().map(|&l| nu_ratio(kernel, nu, l)).collect();
    let proto = prototype(nu);
    let mut rows = vec![
        // The prototype quotes 3–4 significant digits: ±1e-3 covers its rounding and fit window.
        Row::within(
            format!("{name}/L=16"),
            "nu_eff/nu vs prototype",
            measured[0],
            proto[0],
            1e-3,
        ),
        Row::within(
            format!("{name}/L=32"),
            "nu_eff/nu vs prototype",
            measured[1],
            proto[1],
            1e-3,
        ),
        // Issue criterion: within 0.005 of 1 at L = 64.
        Row::within(format!("{name}/L=64"), "nu_eff/nu", measured[2], 1.0, 5e-3),
    ];
    let errors: Vec<f64> = measured.iter().map(|m| m - 1.0).collect();
    rows.push(Row::at_least(
        format!("{name}/order"),
        "observed order 16-32-64",
        observed_order(&errors),
        1.8,
    ));
    rows
}
