//! The reference kernel: scalar, explicit, one node at a time, moments through the matrix `E`.
//!
//! It is deliberately plain so that it can be read against Appendix A line by line; the fast
//! kernel of a later issue must agree with it to round-off.

use super::collision::{collide, SchemeParams};
use super::fields::{array_of, split_rows, Populations};
use super::forcing::Forcing;
use super::kernel::FluidKernel;
use super::parallel::{for_each, PARALLEL_MIN_NODES};
use super::propagation::{fill_periodic_halo, stream};
use super::state::FluidLattice;
use crate::lattice::moments::{moments_to_populations, populations_to_moments, Matrix18, NM};
use crate::lattice::Q;

/// The explicit reference implementation of one time step (scheme note §4).
#[derive(Clone, Debug)]
pub struct ReferenceKernel {
    /// `D`: arriving populations → `α⁻` (exact dual rows).
    to_moments: Matrix18,
    /// `P = diag(m/24)·E`: `α⁺` → leaving populations (Eq. A13).
    to_populations: Matrix18,
    /// Use the AVX2 build of the node loop (bit-identical, see [`Self::collide_row_avx2`]).
    wide: bool,
}

impl Default for ReferenceKernel {
    fn default() -> Self {
        Self::new()
    }
}

impl ReferenceKernel {
    /// Builds the kernel (assembles the two 18×18 matrices); uses AVX2 where the CPU has it.
    pub fn new() -> Self {
        Self {
            wide: wide_vectors_available(),
            ..Self::baseline()
        }
    }

    /// The kernel restricted to the baseline x86-64 instruction set (SSE2), for comparison.
    pub fn baseline() -> Self {
        Self {
            to_moments: populations_to_moments(),
            to_populations: moments_to_populations(),
            wide: false,
        }
    }

    /// Steps 1–6 for the interior nodes of one row; writes `N⁺`, ρ and u into the row's
    /// slices `out` (18 population arrays, then ρ, u_x, u_y, u_z; allocated-row layout).
    #[inline(always)]
    fn collide_row(
        &self,
        first: usize,
        halo: usize,
        arriving: &Populations,
        forcing: &Forcing,
        params: &SchemeParams,
        out: &mut [&mut [f64]],
    ) {
        for x in 0..out[0].len() - 2 * halo {
            let idx = first + x;
            let local = halo + x;
            // Step 1: α⁻ = D·N⁻ (Eq. A13 inverted with the exact dual rows).
            let mut alpha: [f64; NM] = matvec(&self.to_moments, &arriving.node(idx));
            // Steps 2–5: node values and relaxation in moment space (Eq. A15).
            let nv = collide(
                &mut alpha,
                forcing.force_at(idx),
                forcing.mass_source_at(idx),
                params,
            );
            // Step 6: N⁺ = (m/24)·E·α⁺ (Eq. A13).
            let n_plus: [f64; Q] = matvec(&self.to_populations, &alpha);
            for i in 0..Q {
                out[i][local] = n_plus[i];
            }
            out[Q][local] = nv.rho;
            for a in 0..3 {
                out[Q + 1 + a][local] = nv.u[a];
            }
        }
    }

    /// [`Self::collide_row`] compiled for AVX2 (about 1.7× faster here). The arithmetic is the
    /// same sequence of IEEE multiplications and additions (Rust never fuses them into FMA and
    /// never reassociates), so the results are bit-identical to the baseline x86-64 build; only
    /// the width of the registers that carry the 18×18 products differs. A test checks it.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn collide_row_avx2(
        &self,
        first: usize,
        halo: usize,
        arriving: &Populations,
        forcing: &Forcing,
        params: &SchemeParams,
        out: &mut [&mut [f64]],
    ) {
        self.collide_row(first, halo, arriving, forcing, params, out)
    }

    /// Dispatches one row to the AVX2 or the baseline build.
    fn collide_row_dispatch(
        &self,
        first: usize,
        halo: usize,
        arriving: &Populations,
        forcing: &Forcing,
        params: &SchemeParams,
        out: &mut [&mut [f64]],
    ) {
        #[cfg(target_arch = "x86_64")]
        if self.wide {
            // SAFETY: `wide` is only set when the CPU reported AVX2 at run time.
            unsafe { self.collide_row_avx2(first, halo, arriving, forcing, params, out) };
            return;
        }
        self.collide_row(first, halo, arriving, forcing, params, out)
    }
}

/// `y = A·x` for an 18×18 matrix, written out as the sweep over columns `y += A[:, j]·x_j`
/// (nalgebra stores matrices column-major). Every `y_i` accumulates its 18 products in the
/// order `j = 0, 1, ..., 17`, whatever the vector width the compiler uses.
#[inline(always)]
fn matvec(a: &Matrix18, x: &[f64; 18]) -> [f64; 18] {
    let mut y = [0.0; 18];
    for (j, column) in a.as_slice().chunks_exact(18).enumerate() {
        let xj = x[j];
        for (yi, aij) in y.iter_mut().zip(column) {
            *yi += aij * xj;
        }
    }
    y
}

/// Whether the CPU can run the AVX2 build of the node loop.
fn wide_vectors_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

impl FluidKernel for ReferenceKernel {
    fn name(&self) -> &'static str {
        "reference"
    }

    fn step(&self, lattice: &mut FluidLattice, forcing: &Forcing) {
        // the reference works on the natural layout (the fast kernel may leave it swapped)
        lattice.normalize_layout();
        let parts = lattice.parts_mut();
        parts.scratch.ensure_allocated();
        let grid = parts.grid;
        let params = *parts.params;
        let arriving = &*parts.pops;

        // Steps 1–6 at every interior node: N⁻ → α⁻ → (ρ, u) → α⁺ → N⁺ (into `scratch`),
        // row by row in parallel; every row writes only its own nodes.
        let [ux, uy, uz] = parts.u.comp.each_mut().map(|c| c.as_mut_slice());
        let arrays: [&mut [f64]; Q + 4] = array_of(parts.scratch.dirs_mut().into_iter().chain([
            parts.rho.data.as_mut_slice(),
            ux,
            uy,
            uz,
        ]));
        let rows = split_rows(arrays, grid);
        for_each(rows, grid.len() >= PARALLEL_MIN_NODES, |mut row| {
            let first = grid.interior_index(0, row.yz[0], row.yz[1]);
            self.collide_row_dispatch(
                first,
                grid.halo(),
                arriving,
                forcing,
                &params,
                &mut row.slices,
            );
        });

        // Step 7: propagation of N⁺ (periodic images, then pull with bounce-back walls).
        assert!(
            !grid.splits_z(),
            "the reference kernel runs on a whole periodic box (one rank)"
        );
        fill_periodic_halo(parts.scratch, parts.halo_pairs);
        stream(parts.scratch, parts.pops, grid, parts.y_boundary);
        lattice.advance_time(true); // it always stores the node values
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::{Grid, ScalarField, VectorField, YBoundary};
    use crate::lattice::equilibrium::NodeState;

    /// One and two worker threads give bit-identical populations and node values.
    #[test]
    fn results_do_not_depend_on_the_thread_count() {
        let grid = Grid::periodic_box([20, 18, 16]);
        let force =
            VectorField::from_fn(&grid, |x| [1e-4 * ((x[0] * x[1]) as f64).sin(), 0.0, -1e-5]);
        let forcing = Forcing {
            force: Some(&force),
            ..Forcing::none()
        };
        let mut start =
            FluidLattice::new(grid, SchemeParams::paper(0.05), YBoundary::Periodic).unwrap();
        start.initialise(|x| NodeState {
            rho: 1.0,
            u: [
                0.01 * (x[2] as f64 * 0.4).sin(),
                0.0,
                0.01 * (x[0] as f64 * 0.3).cos(),
            ],
            ..NodeState::default()
        });
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut lattice = start.clone();
            pool.install(|| {
                for _ in 0..10 {
                    ReferenceKernel::new().step(&mut lattice, &forcing);
                }
            });
            let mut bits: Vec<u64> = lattice
                .populations()
                .to_direction_major()
                .iter()
                .map(|v| v.to_bits())
                .collect();
            bits.extend(lattice.u.comp[0].iter().map(|v| v.to_bits()));
            bits
        };
        assert_eq!(run(1), run(2));
    }

    /// The AVX2 build and the baseline build give bit-identical populations.
    #[test]
    fn wide_build_is_bit_identical_to_baseline() {
        let grid = Grid::periodic_box([9, 7, 5]);
        let force = VectorField::from_fn(&grid, |x| {
            let s = (x[0] * 7 + x[1] * 3 + x[2]) as f64;
            [1e-4 * s.sin(), -2e-4 * s.cos(), 5e-5]
        });
        let source = ScalarField::from_fn(&grid, |x| 1e-4 * ((x[0] + 2 * x[2]) as f64).cos());
        let forcing = Forcing {
            force: Some(&force),
            uniform_force: [1e-5, 0.0, -1e-5],
            mass_source: Some(&source),
        };
        let mut a =
            FluidLattice::new(grid, SchemeParams::paper(0.02), YBoundary::BounceBackWalls).unwrap();
        a.initialise(|x| NodeState {
            rho: 1.0 + 0.01 * (x[1] as f64).sin(),
            u: [
                0.01 * (x[2] as f64).cos(),
                0.02 * (x[0] as f64).sin(),
                -0.01,
            ],
            ..NodeState::default()
        });
        let mut b = a.clone();
        let wide = ReferenceKernel::new();
        let baseline = ReferenceKernel::baseline();
        for _ in 0..20 {
            wide.step(&mut a, &forcing);
            baseline.step(&mut b, &forcing);
        }
        let bits = |l: &FluidLattice| {
            l.populations()
                .to_direction_major()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a), bits(&b));
    }
}
