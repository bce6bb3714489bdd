//! The decaying Arnold–Beltrami–Childress flow at finite amplitude, an exact nonlinear
//! Navier–Stokes solution (u × ω = 0, so the advection is a pure gradient balanced by the
//! pressure): `u = (A sin kz + C cos ky, B sin kx + A cos kz, C sin ky + B cos kx) e^{−νk²t}`.

use super::lattice_for;
use crate::fluid::{FluidKernel, Forcing, Grid, VectorField};
use crate::lattice::equilibrium::NodeState;
use crate::verification::measure::{id_number, observed_order, projection};
use crate::verification::{Case, Row, Suite};
use std::f64::consts::PI;

/// Amplitude of each of the three components `A = B = C` (issue #2 item 5b).
const AMPLITUDE: f64 = 0.02;
const NU: f64 = 0.05;
const SIZES: [usize; 2] = [32, 64];

/// Velocity and gradient `∂_a u_b` per unit amplitude and unit `k` at phase `(X, Y, Z)`.
fn mode(x: [f64; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    let (sx, cx) = x[0].sin_cos();
    let (sy, cy) = x[1].sin_cos();
    let (sz, cz) = x[2].sin_cos();
    let u = [sz + cy, sx + cz, sy + cx];
    let grad = [[0.0, cx, -sx], [-sy, 0.0, cy], [cz, -sz, 0.0]];
    (u, grad)
}

/// Ratio of the projected mode amplitude after one e-folding time, `t = round(1/(νk²))`
/// steps, to the exact `exp(−νk²t)`, on an `L³` box.
///
/// The density starts from the lattice pressure balance: with `P = ρ/2 (1 − u²/2)` (Eq. A6)
/// and `∇·(uu) = ∇(u²/2)` for a Beltrami field, `∇P = −ρ∇(u²/2)` gives `ρ(1 + u²/2) = const`.
pub fn amplitude_ratio(kernel: &dyn FluidKernel, l: usize) -> f64 {
    let k = 2.0 * PI / l as f64;
    let phase = |x: [usize; 3]| [k * x[0] as f64, k * x[1] as f64, k * x[2] as f64];
    let grid = Grid::periodic_box([l, l, l]);
    let shape = VectorField::from_fn(&grid, |x| mode(phase(x)).0);
    let mut lattice = lattice_for(grid, NU, |x| {
        let (u, g) = mode(phase(x));
        let u = u.map(|v| AMPLITUDE * v);
        let u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
        NodeState {
            rho: 1.0 / (1.0 + 0.5 * u2),
            u,
            grad_u: g.map(|row| row.map(|v| AMPLITUDE * k * v)),
            ..NodeState::default()
        }
    });
    let rate = NU * k * k;
    let steps = (1.0 / rate).round() as u64;
    let forcing = Forcing::none();
    for _ in 0..steps {
        kernel.step(&mut lattice, &forcing);
    }
    let (_, u) = lattice.current_node_values(&forcing);
    let amplitude = projection(lattice.grid(), &u, &shape) / AMPLITUDE;
    amplitude / (-rate * steps as f64).exp()
}

/// The quick-suite ABC case.
pub fn cases() -> Vec<Case> {
    let name = format!("abc_flow/nu={}", id_number(NU));
    let mut ids: Vec<String> = SIZES.iter().map(|l| format!("{name}/L={l}")).collect();
    ids.push(format!("{name}/order"));
    let n = name.clone();
    vec![Case::new(name, ids, Suite::Quick, move |kernel| {
        let measured: Vec<f64> = SIZES.iter().map(|&l| amplitude_ratio(kernel, l)).collect();
        let errors: Vec<f64> = measured.iter().map(|m| m - 1.0).collect();
        vec![
            Row::report(
                format!("{n}/L=32"),
                "A(t_e)/exp(-nu k^2 t_e) (info)",
                measured[0],
                1.0,
            ),
            // Issue criterion: within 0.5% at L = 64.
            Row::within(
                format!("{n}/L=64"),
                "A(t_e)/exp(-nu k^2 t_e)",
                measured[1],
                1.0,
                5e-3,
            ),
            Row::at_least(
                format!("{n}/order"),
                "observed order 32-64",
                observed_order(&errors),
                1.8,
            ),
        ]
    })]
}
