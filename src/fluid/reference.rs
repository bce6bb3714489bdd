//! The reference kernel: scalar, explicit, one node at a time, moments through the matrix `E`.
//!
//! It is deliberately plain so that it can be read against Appendix A line by line; the fast
//! kernel of a later issue must agree with it to round-off.

use super::collision::collide;
use super::fields::split_planes;
use super::forcing::Forcing;
use super::kernel::FluidKernel;
use super::parallel::{for_each, PARALLEL_MIN_NODES};
use super::propagation::{fill_periodic_halo, stream};
use super::state::FluidLattice;
use crate::lattice::moments::{moments_to_populations, populations_to_moments, Matrix18, NM};
use crate::lattice::Q;
use nalgebra::SVector;

/// The explicit reference implementation of one time step (scheme note §4).
#[derive(Clone, Debug)]
pub struct ReferenceKernel {
    /// `D`: arriving populations → `α⁻` (exact dual rows).
    to_moments: Matrix18,
    /// `P = diag(m/24)·E`: `α⁺` → leaving populations (Eq. A13).
    to_populations: Matrix18,
}

impl Default for ReferenceKernel {
    fn default() -> Self {
        Self::new()
    }
}

impl ReferenceKernel {
    /// Builds the kernel (assembles the two 18×18 matrices).
    pub fn new() -> Self {
        Self {
            to_moments: populations_to_moments(),
            to_populations: moments_to_populations(),
        }
    }
}

impl FluidKernel for ReferenceKernel {
    fn name(&self) -> &'static str {
        "reference"
    }

    fn step(&self, lattice: &mut FluidLattice, forcing: &Forcing) {
        let parts = lattice.parts_mut();
        let grid = parts.grid;
        let params = *parts.params;
        let plane_len = grid.plane_len();
        let interior = grid.interior_planes();
        let [nx, ny, _] = grid.n();
        let arriving = &*parts.pops;

        // Steps 1–6 at every interior node: N⁻ → α⁻ → (ρ, u) → α⁺ → N⁺ (into `scratch`).
        let mut arrays = parts.scratch.dirs_mut();
        arrays.push(&mut parts.rho.data);
        arrays.extend(parts.u.comp.iter_mut().map(|c| c.as_mut_slice()));
        let planes: Vec<(usize, Vec<&mut [f64]>)> = split_planes(arrays, plane_len)
            .into_iter()
            .enumerate()
            .filter(|(p, _)| interior.contains(p))
            .collect();
        for_each(planes, grid.len() >= PARALLEL_MIN_NODES, |(p, mut out)| {
            let z = (p - grid.halo()) as isize;
            for y in 0..ny as isize {
                for x in 0..nx as isize {
                    let idx = grid.index(x, y, z);
                    let local = idx - p * plane_len;
                    // Step 1: α⁻ = D·N⁻.
                    let n_minus = SVector::<f64, Q>::from(arriving.node(idx));
                    let a = &self.to_moments * &n_minus;
                    let mut alpha: [f64; NM] = std::array::from_fn(|k| a[k]);
                    // Steps 2–5: node values and relaxation in moment space.
                    let nv = collide(
                        &mut alpha,
                        forcing.force_at(idx),
                        forcing.mass_source_at(idx),
                        &params,
                    );
                    // Step 6: N⁺ = (m/24)·E·α⁺.
                    let n_plus = &self.to_populations * &SVector::<f64, NM>::from(alpha);
                    for i in 0..Q {
                        out[i][local] = n_plus[i];
                    }
                    out[Q][local] = nv.rho;
                    for a in 0..3 {
                        out[Q + 1 + a][local] = nv.u[a];
                    }
                }
            }
        });

        // Step 7: propagation of N⁺ (periodic images, then pull with bounce-back walls).
        fill_periodic_halo(parts.scratch, parts.halo_pairs);
        stream(parts.scratch, parts.pops, grid, parts.y_boundary);
        lattice.advance_time();
    }
}
