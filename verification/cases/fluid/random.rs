//! Reproducible random initial states for the conservation and stability cases.

use crate::fluid::{FluidLattice, Grid, ScalarField, VectorField};
use crate::lattice::equilibrium::NodeState;
use crate::lattice::{M, Q};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::f64::consts::PI;

/// A seeded generator (PCG-64).
pub fn rng(seed: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed)
}

/// Uniform in `[-a, a]`.
pub fn symmetric(rng: &mut Pcg64, a: f64) -> f64 {
    a * (2.0 * rng.random::<f64>() - 1.0)
}

/// Sets random `ρ ∈ 1 ± drho`, `u_a ∈ ±du` at every node, then adds `±noise·(m_i/24)` to every
/// population (which also excites the ghost and stress moments).
pub fn randomise(lattice: &mut FluidLattice, seed: u64, drho: f64, du: f64, noise: f64) {
    let mut r = rng(seed);
    let grid = lattice.grid().clone();
    let states: Vec<NodeState> = grid
        .interior()
        .map(|_| NodeState {
            rho: 1.0 + symmetric(&mut r, drho),
            u: [
                symmetric(&mut r, du),
                symmetric(&mut r, du),
                symmetric(&mut r, du),
            ],
            ..NodeState::default()
        })
        .collect();
    let n = grid.n();
    lattice.initialise(|x| states[(x[2] * n[1] + x[1]) * n[0] + x[0]]);
    for local in grid.interior() {
        let idx = grid.interior_index(local[0], local[1], local[2]);
        let mut pops = lattice.populations().node(idx);
        for (i, p) in pops.iter_mut().enumerate().take(Q) {
            *p += M[i] / 24.0 * symmetric(&mut r, noise);
        }
        lattice.set_node_populations(local, &pops);
    }
}

/// A band-limited solenoidal random velocity field on a periodic `n³` box: Fourier modes with
/// integer wave vectors `0 < |m| ≤ m_max`, random amplitudes projected perpendicular to `m`
/// (so `∇·u = 0` mode by mode), scaled so that `sqrt(⟨|u|²⟩) = rms`. Returns the node states
/// (velocity and its analytic gradient) in x-fastest order.
pub fn band_limited_solenoidal(grid: &Grid, m_max: i32, rms: f64, seed: u64) -> Vec<NodeState> {
    let mut r = rng(seed);
    let l = grid.global()[0] as f64;
    // One representative of each ±m pair; each contributes a cos and a sin part.
    let mut modes = Vec::new();
    for mx in -m_max..=m_max {
        for my in -m_max..=m_max {
            for mz in 0..=m_max {
                let m = [mx, my, mz];
                let norm2 = mx * mx + my * my + mz * mz;
                let positive = mz > 0 || (mz == 0 && (my > 0 || (my == 0 && mx > 0)));
                if norm2 == 0 || norm2 > m_max * m_max || !positive {
                    continue;
                }
                let k = m.map(|v| 2.0 * PI * v as f64 / l);
                let project = |v: [f64; 3]| {
                    let k2 = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
                    let dot = (v[0] * k[0] + v[1] * k[1] + v[2] * k[2]) / k2;
                    [v[0] - dot * k[0], v[1] - dot * k[1], v[2] - dot * k[2]]
                };
                let a = project([0; 3].map(|_| symmetric(&mut r, 1.0)));
                let b = project([0; 3].map(|_| symmetric(&mut r, 1.0)));
                modes.push((k, a, b));
            }
        }
    }
    let mut states: Vec<NodeState> = grid
        .interior()
        .map(|x| {
            let mut s = NodeState {
                rho: 1.0,
                ..NodeState::default()
            };
            let g = grid.global_coordinates(x).map(|v| v as f64);
            for (k, a, b) in &modes {
                let (sn, cs) = (k[0] * g[0] + k[1] * g[1] + k[2] * g[2]).sin_cos();
                for c in 0..3 {
                    s.u[c] += a[c] * cs + b[c] * sn;
                    for d in 0..3 {
                        // ∂_d u_c
                        s.grad_u[d][c] += k[d] * (-a[c] * sn + b[c] * cs);
                    }
                }
            }
            s
        })
        .collect();
    let mean2 = states
        .iter()
        .map(|s| s.u.iter().map(|v| v * v).sum::<f64>())
        .sum::<f64>()
        / states.len() as f64;
    let scale = rms / mean2.sqrt();
    for s in &mut states {
        s.u = s.u.map(|v| v * scale);
        s.grad_u = s.grad_u.map(|row| row.map(|v| v * scale));
    }
    states
}

/// A random force density (each component uniform in ±`force`) and mass source (uniform in
/// `source_mean ± source`) on the interior nodes, drawn in node order from `seed`.
pub fn random_forcing(
    grid: &Grid,
    seed: u64,
    force: f64,
    source_mean: f64,
    source: f64,
) -> (VectorField, ScalarField) {
    let mut r = rng(seed);
    // Draw the values first (in node order), then place them.
    let draws: Vec<([f64; 3], f64)> = grid
        .interior()
        .map(|_| {
            (
                [0; 3].map(|_| symmetric(&mut r, force)),
                source_mean + symmetric(&mut r, source),
            )
        })
        .collect();
    let n = grid.n();
    let at = |x: [usize; 3]| draws[(x[2] * n[1] + x[1]) * n[0] + x[0]];
    (
        VectorField::from_fn(grid, |x| at(x).0),
        ScalarField::from_fn(grid, |x| at(x).1),
    )
}
