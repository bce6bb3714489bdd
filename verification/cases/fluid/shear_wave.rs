//! Decay of a small-amplitude shear wave `u = U ê sin(k·x)`, an exact solution of the
//! linearised (and, for a single shear wave, the full) Navier–Stokes equations:
//! `U(t) = U exp(−ν k² t)`. Measures `ν_eff/ν` (scheme note §7b).

use super::{lattice_for, transient_steps};
use crate::fluid::{FluidKernel, Grid, VectorField};
use crate::lattice::equilibrium::NodeState;
use crate::verification::measure::{fitted_decay_rate, id_number, observed_order};
use crate::verification::{Case, Row, Suite};
use std::f64::consts::PI;

/// Wave-vector direction of the shear wave.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// `k ∥ x`, velocity along y, on an `L×1×1` strip (the same 3D scheme).
    X,
    /// `k ∥ (1,1,0)`, velocity along z, on an `L×L×1` slab.
    Xy,
}

impl Direction {
    fn tag(self) -> &'static str {
        match self {
            Direction::X => "x",
            Direction::Xy => "xy",
        }
    }
}

/// Initial amplitude (scheme note §7b: U = 1e-3 for shear waves).
const AMPLITUDE: f64 = 1e-3;

/// Measured `ν_eff/ν` of the shear wave on an `L`-periodic grid.
pub fn nu_ratio(kernel: &dyn FluidKernel, dir: Direction, nu: f64, l: usize) -> f64 {
    let (n, m, e) = match dir {
        Direction::X => ([l, 1, 1], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]),
        Direction::Xy => ([l, l, 1], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]),
    };
    let k0 = 2.0 * PI / l as f64;
    let k = [k0 * m[0], k0 * m[1], k0 * m[2]];
    let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
    let phase = |x: [usize; 3]| k[0] * x[0] as f64 + k[1] * x[1] as f64 + k[2] * x[2] as f64;
    let grid = Grid::periodic_box(n);
    let shape = VectorField::from_fn(&grid, |x| {
        let s = phase(x).sin();
        [e[0] * s, e[1] * s, e[2] * s]
    });
    let mut lattice = lattice_for(grid, nu, |x| {
        let (s, c) = phase(x).sin_cos();
        let mut grad_u = [[0.0; 3]; 3];
        for (a, row) in grad_u.iter_mut().enumerate() {
            for (b, g) in row.iter_mut().enumerate() {
                *g = AMPLITUDE * k[a] * e[b] * c; // ∂_a u_b
            }
        }
        NodeState {
            rho: 1.0,
            u: [
                AMPLITUDE * e[0] * s,
                AMPLITUDE * e[1] * s,
                AMPLITUDE * e[2] * s,
            ],
            grad_u,
            ..NodeState::default()
        }
    });
    let window = ((3.0 / (nu * k2)) as u64).clamp(200, 2000);
    let rate = fitted_decay_rate(kernel, &mut lattice, &shape, transient_steps(nu), window);
    rate / (nu * k2)
}

/// The values measured by the independent prototype (scheme note §7b), `[L=16, 32, 64]`.
fn prototype(dir: Direction, nu: f64) -> Option<[f64; 3]> {
    let table: &[(f64, [f64; 3], [f64; 3])] = &[
        (1e-4, [1.0129, 1.0032, 1.0008], [0.99991, 0.99999, 1.00000]),
        (1e-3, [1.0129, 1.0032, 1.0008], [0.99989, 0.99999, 1.00000]),
        (1e-2, [1.0128, 1.0032, 1.0008], [0.99991, 1.00000, 1.00000]),
        (0.05, [1.0133, 1.0033, 1.0008], [1.0018, 1.0005, 1.0001]),
        (0.1, [1.0160, 1.0040, 1.0010], [1.0084, 1.0021, 1.0005]),
    ];
    table
        .iter()
        .find(|(v, _, _)| *v == nu)
        .map(|(_, x, xy)| if dir == Direction::X { *x } else { *xy })
}

const SIZES: [usize; 3] = [16, 32, 64];

/// The quick-suite shear-wave cases.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for dir in [Direction::X, Direction::Xy] {
        for nu in [1e-4, 1e-3, 1e-2, 0.1] {
            let name = format!("shear_wave/{}/nu={}", dir.tag(), id_number(nu));
            let mut ids: Vec<String> = SIZES.iter().map(|l| format!("{name}/L={l}")).collect();
            ids.push(format!("{name}/order"));
            let case_name = name.clone();
            cases.push(Case::new(name, ids, Suite::Quick, move |kernel| {
                rows(kernel, &case_name, dir, nu)
            }));
        }
    }
    cases
}

fn rows(kernel: &dyn FluidKernel, name: &str, dir: Direction, nu: f64) -> Vec<Row> {
    let reference = prototype(dir, nu).expect("prototype value for every quick-suite viscosity");
    let measured: Vec<f64> = SIZES
        .iter()
        .map(|&l| nu_ratio(kernel, dir, nu, l))
        .collect();
    let mut rows = Vec::new();
    for (j, &l) in SIZES.iter().enumerate() {
        let id = format!("{name}/L={l}");
        rows.push(if l == 64 {
            // Issue criterion: |ν_eff/ν − 1| ≤ 0.002 at L = 64.
            Row::within(id, "nu_eff/nu", measured[j], 1.0, 2e-3)
        } else {
            // Reproduce the independent prototype to its quoted digits (README: ±2e-4).
            Row::within(
                id,
                "nu_eff/nu vs prototype",
                measured[j],
                reference[j],
                2e-4,
            )
        });
    }
    let errors: Vec<f64> = measured.iter().map(|m| m - 1.0).collect();
    let order = observed_order(&errors);
    let id = format!("{name}/order");
    rows.push(if dir == Direction::X || nu >= 0.1 {
        Row::at_least(id, "observed order 16-32-64", order, 1.9)
    } else {
        // Along (1,1,0) the error is below 1e-4 already at L = 16 for ν ≤ 0.01: reported only.
        Row::report(id, "observed order 16-32-64 (info)", order, 2.0)
    });
    rows
}
