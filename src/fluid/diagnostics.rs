//! Domain totals of the fluid, summed in a fixed order (plane by plane, then the planes in
//! sequence) so that they are bit-identical whatever the number of threads.

use super::collision::RHO0;
use super::fields::{ScalarField, VectorField};
use super::grid::Grid;
use super::parallel::{map_collect, PARALLEL_MIN_NODES};
use super::state::FluidLattice;
use crate::lattice::{C, Q};

/// Total mass and momentum of the arriving populations.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Totals {
    /// `M = Σ_x Σ_i N_i`.
    pub mass: f64,
    /// `P = Σ_x Σ_i c_i N_i`.
    pub momentum: [f64; 3],
}

/// Sums `f(idx)` over the interior nodes of each plane, then the plane sums in order.
pub fn sum_interior<const K: usize>(grid: &Grid, f: impl Fn(usize) -> [f64; K] + Sync) -> [f64; K] {
    let mut total = [0.0; K];
    for plane in plane_sums(grid, f) {
        for k in 0..K {
            total[k] += plane[k];
        }
    }
    total
}

/// The per-plane partial sums of [`sum_interior`] (x fastest, then y), one per interior
/// z-plane: the sum over the whole domain adds them in plane order, on any decomposition.
pub fn plane_sums<const K: usize>(
    grid: &Grid,
    f: impl Fn(usize) -> [f64; K] + Sync,
) -> Vec<[f64; K]> {
    let [nx, ny, nz] = grid.n();
    map_collect(nz, grid.len() >= PARALLEL_MIN_NODES, |z| {
        let mut acc = [0.0; K];
        for y in 0..ny {
            for x in 0..nx {
                let v = f(grid.interior_index(x, y, z));
                for k in 0..K {
                    acc[k] += v[k];
                }
            }
        }
        acc
    })
}

/// Mass and momentum of the arriving populations (conserved by propagation and, without
/// sources, by the collision). The mass is `ρ₀·(interior nodes) + Σ deviations`; use
/// [`mass_deviation`] for budgets, where the large constant would only add round-off.
pub fn totals(lattice: &FluidLattice) -> Totals {
    let mut t = [0.0; 4];
    for plane in totals_plane_sums(lattice) {
        for k in 0..4 {
            t[k] += plane[k];
        }
    }
    totals_from(t, lattice.grid().interior_len())
}

/// The per-plane partial sums `[Σ N_i − ρ₀-part, Σ c_i N_i]` of [`totals`].
pub fn totals_plane_sums(lattice: &FluidLattice) -> Vec<[f64; 4]> {
    let pops = lattice.populations();
    plane_sums(lattice.grid(), |idx| {
        let mut v = [0.0; 4];
        for i in 0..Q {
            let n = pops.dir(i)[idx];
            v[0] += n;
            for a in 0..3 {
                v[1 + a] += C[i][a] as f64 * n;
            }
        }
        v
    })
}

/// [`Totals`] from the summed `[Σ deviations, Σ c_i N_i]` of `nodes` interior nodes.
pub fn totals_from(t: [f64; 4], nodes: usize) -> Totals {
    Totals {
        mass: RHO0 * nodes as f64 + t[0],
        momentum: [t[1], t[2], t[3]],
    }
}

/// `Σ_x Σ_i (N_i − (m_i/24)ρ₀)`: the total mass minus that of the fluid at rest.
pub fn mass_deviation(lattice: &FluidLattice) -> f64 {
    let pops = lattice.populations();
    sum_interior(lattice.grid(), |idx| {
        [(0..Q).map(|i| pops.dir(i)[idx]).sum::<f64>()]
    })[0]
}

/// Kinetic energy `½ Σ ρ|u|²` of node values.
pub fn kinetic_energy(grid: &Grid, rho: &ScalarField, u: &VectorField) -> f64 {
    sum_interior(grid, |idx| {
        let v = u.at(idx);
        [0.5 * rho.data[idx] * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2])]
    })[0]
}

/// Σ over nodes of `f + u f^φ` (the momentum the collision adds, Eq. 10) and Σ `f^φ`.
pub fn source_totals(
    grid: &Grid,
    u: &VectorField,
    forcing: &super::forcing::Forcing,
) -> (f64, [f64; 3]) {
    let mut t = [0.0; 4];
    for p in source_plane_sums(grid, u, forcing) {
        for k in 0..4 {
            t[k] += p[k];
        }
    }
    (t[0], [t[1], t[2], t[3]])
}

/// The per-plane partial sums `[Σ f^φ, Σ (f + u f^φ)]` of [`source_totals`].
pub fn source_plane_sums(
    grid: &Grid,
    u: &VectorField,
    forcing: &super::forcing::Forcing,
) -> Vec<[f64; 4]> {
    plane_sums(grid, |idx| {
        let f = forcing.force_at(idx);
        let s = forcing.mass_source_at(idx);
        let v = u.at(idx);
        [s, f[0] + v[0] * s, f[1] + v[1] * s, f[2] + v[2] * s]
    })
}

/// Whether every interior population is finite.
pub fn all_finite(lattice: &FluidLattice) -> bool {
    let pops = lattice.populations();
    sum_interior(lattice.grid(), |idx| {
        [(0..Q).filter(|&i| !pops.dir(i)[idx].is_finite()).count() as f64]
    })[0]
        == 0.0
}
