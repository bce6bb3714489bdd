//! The state of the fluid: populations on a grid, the scheme parameters, the boundaries, and the
//! node values of the last collision.

use super::collision::{node_values, SchemeError, SchemeParams, RHO0};
use super::fields::{split_rows, RowSlices};
use super::fields::{Populations, ScalarField, VectorField};
use super::forcing::Forcing;
use super::grid::Grid;
use super::layout::{gather_row, row_moments, Layout};
use super::parallel::PARALLEL_MIN_NODES;
use crate::lattice::equilibrium::{solution_vector_a15, NodeState, Side};
use crate::lattice::moments::{moments_to_populations, J, NM, RHO};
use crate::lattice::Q;
use nalgebra::SVector;
use rayon::prelude::*;
use std::borrow::Cow;

/// Boundaries in y (x and z are always periodic).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum YBoundary {
    /// Periodic, like x and z (the paper's fully periodic box).
    Periodic,
    /// No-slip walls by half-way bounce-back: a population that would leave the domain through
    /// a y face returns to its node with the opposite velocity in the same step. The walls
    /// therefore lie half a spacing outside the first and last node layers, at
    /// `y = −1/2` and `y = ny − 1/2` in node coordinates.
    BounceBackWalls,
}

/// The fluid: arriving populations `N⁻(x, t)` (stored as deviations from the rest state
/// `(m_i/24)ρ₀`, see [`RHO0`]) plus the node values of the last collision.
#[derive(Clone, Debug)]
pub struct FluidLattice {
    grid: Grid,
    params: SchemeParams,
    y_boundary: YBoundary,
    halo_pairs: Vec<(usize, usize)>,
    /// Arriving (pre-collision) populations at the current time.
    pub(crate) pops: Populations,
    /// Work buffer of the same layout (post-collision populations during a reference step;
    /// allocated on the first one, the in-place fast kernel never needs it).
    pub(crate) scratch: Populations,
    /// Node density `ρ = ρ⁻ + f^φ/2` of the last collision (or of the initial state).
    pub rho: ScalarField,
    /// Node velocity `u = (j⁻ + f/2)/ρ⁻` of the last collision (or of the initial state).
    pub u: VectorField,
    time: u64,
    layout: Layout,
    /// Whether the fast kernel stores the node values `rho`, `u` of every collision (default
    /// true; the reference kernel always does). Steps whose node values nothing reads may
    /// switch it off and save 4 of ~40 doubles of memory traffic per node update (`sedlbm run`
    /// does, except before its checks, samples, checkpoints and VTK output);
    /// [`Self::node_values_are_current`] tells whether they are.
    pub write_node_values: bool,
    /// The time whose collision `rho`, `u` are of.
    node_values_time: u64,
}

impl FluidLattice {
    /// A fluid at rest with unit density on `grid`.
    pub fn new(
        grid: Grid,
        params: SchemeParams,
        y_boundary: YBoundary,
    ) -> Result<Self, SchemeError> {
        params.validate()?;
        // a slab of a z-decomposition fills its z-halo planes from its neighbours
        let halo_pairs = if grid.splits_z() {
            grid.xy_halo_pairs()
        } else {
            grid.periodic_halo_pairs()
        };
        let mut lattice = Self {
            pops: Populations::zeros(&grid),
            scratch: Populations::unallocated(&grid),
            rho: ScalarField::filled(&grid, 1.0),
            u: VectorField::filled(&grid, [0.0; 3]),
            grid,
            params,
            y_boundary,
            halo_pairs,
            time: 0,
            layout: Layout::Natural,
            write_node_values: true,
            node_values_time: 0,
        };
        lattice.initialise(|_| NodeState {
            rho: 1.0,
            ..NodeState::default()
        });
        Ok(lattice)
    }

    /// The node layout.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Scheme parameters.
    pub fn params(&self) -> &SchemeParams {
        &self.params
    }

    /// Boundary treatment in y.
    pub fn y_boundary(&self) -> YBoundary {
        self.y_boundary
    }

    /// Bytes of heap memory held by the populations, the work buffer (if allocated) and the
    /// node values.
    pub fn heap_bytes(&self) -> usize {
        self.pops.heap_bytes()
            + self.scratch.heap_bytes()
            + self.rho.heap_bytes()
            + self.u.heap_bytes()
    }

    /// Number of completed time steps.
    pub fn time(&self) -> u64 {
        self.time
    }

    /// The arriving populations at the current time, as deviations `N_i − (m_i/24)ρ₀`, in the
    /// natural layout (a copy is made if the fast kernel left them swapped).
    pub fn populations(&self) -> Cow<'_, Populations> {
        match self.layout {
            Layout::Natural => Cow::Borrowed(&self.pops),
            Layout::Swapped => Cow::Owned(self.natural_copy()),
        }
    }

    /// Memory layout of the populations.
    pub fn layout(&self) -> Layout {
        self.layout
    }

    /// Sets the layout (kernels, after a step).
    pub(crate) fn set_layout(&mut self, layout: Layout) {
        self.layout = layout;
    }

    /// Rewrites the populations in the natural layout (no change of state).
    pub fn normalize_layout(&mut self) {
        if self.layout == Layout::Swapped {
            self.pops = self.natural_copy();
            self.layout = Layout::Natural;
        }
    }

    fn natural_copy(&self) -> Populations {
        let mut out = Populations::zeros(&self.grid);
        let [nx, ny, nz] = self.grid.n();
        let mut buf = vec![0.0; Q * nx];
        for z in 0..nz {
            for y in 0..ny {
                self.gather_arriving_row(y, z, &mut buf);
                let row = self.grid.interior_index(0, y, z);
                for i in 0..Q {
                    out.dir_mut(i)[row..row + nx].copy_from_slice(&buf[i * nx..(i + 1) * nx]);
                }
            }
        }
        out
    }

    /// `buf[i·nx + x] = N⁻_i(x, y, z)` for one interior row, in either layout.
    pub fn gather_arriving_row(&self, y: usize, z: usize, buf: &mut [f64]) {
        let pops = &self.pops;
        gather_row(
            &self.grid,
            self.y_boundary,
            self.layout,
            y,
            z,
            |i| pops.dir(i),
            buf,
        );
    }

    /// Index pairs that fill the halo with periodic images.
    pub fn halo_pairs(&self) -> &[(usize, usize)] {
        &self.halo_pairs
    }

    /// Sets every interior node from a macroscopic state: `N = (m/24)·E·α⁻` with `α⁻` the lower
    /// signs of Eq. (A15) and `T = F = 0` (scheme note §4, "To initialise"), stored as the
    /// deviation from the rest state (see [`RHO0`]). The closure gets global coordinates. The
    /// node values are set to the given ρ and u; the time is reset to 0.
    pub fn initialise(&mut self, state: impl Fn([usize; 3]) -> NodeState) {
        self.layout = Layout::Natural;
        let p = moments_to_populations();
        for local in self.grid.interior() {
            let s = state(self.grid.global_coordinates(local));
            let mut alpha = solution_vector_a15(Side::Minus, &s, self.params.nu);
            alpha[RHO] -= RHO0;
            let n = p * SVector::<f64, NM>::from(alpha);
            let idx = self.grid.interior_index(local[0], local[1], local[2]);
            self.pops.set_node(idx, &std::array::from_fn(|i| n[i]));
            self.rho.data[idx] = s.rho;
            for a in 0..3 {
                self.u.comp[a][idx] = s.u[a];
            }
        }
        self.time = 0;
        self.node_values_time = 0;
    }

    /// Overwrites the arriving populations of one interior node (local coordinates), given as
    /// deviations from the rest state.
    pub fn set_node_populations(&mut self, local: [usize; 3], values: &[f64; Q]) {
        self.normalize_layout();
        let idx = self.grid.interior_index(local[0], local[1], local[2]);
        self.pops.set_node(idx, values);
    }

    /// Node values `ρ`, `u` of the *current* arriving populations under `forcing`, computed
    /// with the same formulas as the collision (scheme note §4 step 2), without stepping.
    pub fn current_node_values(&self, forcing: &Forcing) -> (ScalarField, VectorField) {
        let mut rho = ScalarField::filled(&self.grid, 0.0);
        let mut u = VectorField::filled(&self.grid, [0.0; 3]);
        self.node_values_into(forcing, &mut rho, &mut u);
        (rho, u)
    }

    /// [`Self::current_node_values`] into existing fields (interior nodes only).
    pub fn node_values_into(&self, forcing: &Forcing, rho: &mut ScalarField, u: &mut VectorField) {
        let mut rho_minus = ScalarField::filled(&self.grid, 0.0);
        let mut j = VectorField::filled(&self.grid, [0.0; 3]);
        self.arriving_moments_into(&mut rho_minus, &mut j);
        for local in self.grid.interior() {
            let idx = self.grid.interior_index(local[0], local[1], local[2]);
            let mut alpha = [0.0; NM];
            alpha[RHO] = rho_minus.data[idx] - RHO0;
            for a in 0..3 {
                alpha[J[a]] = j.comp[a][idx];
            }
            let nv = node_values(&alpha, forcing.force_at(idx), forcing.mass_source_at(idx));
            rho.data[idx] = nv.rho;
            for a in 0..3 {
                u.comp[a][idx] = nv.u[a];
            }
        }
    }

    /// The arriving density `ρ⁻ = ρ₀ + Σ_i δN_i` and momentum `j⁻ = Σ_i c_i δN_i` (interior
    /// nodes; the dual rows of ρ and j are 1 and `c_i`), in either layout, row by row in
    /// parallel.
    pub fn arriving_moments_into(&self, rho: &mut ScalarField, j: &mut VectorField) {
        let nx = self.grid.n()[0];
        let [jx, jy, jz] = j.comp.each_mut().map(|c| c.as_mut_slice());
        let rows = split_rows([&mut rho.data, jx, jy, jz], &self.grid);
        let halo = self.grid.halo();
        let pops = &self.pops;
        let work = |mut row: RowSlices<4>| {
            let [r, jx, jy, jz] = &mut row.slices;
            row_moments(
                &self.grid,
                self.y_boundary,
                self.layout,
                row.yz[0],
                row.yz[1],
                |i| pops.dir(i),
                [
                    &mut r[halo..],
                    &mut jx[halo..],
                    &mut jy[halo..],
                    &mut jz[halo..],
                ],
            );
            for v in &mut r[halo..halo + nx] {
                *v += RHO0;
            }
        };
        if self.grid.len() >= PARALLEL_MIN_NODES {
            rows.into_par_iter().for_each(work);
        } else {
            rows.into_iter().for_each(work);
        }
    }

    /// Split borrow used by kernels: populations, scratch, node values and layout at once.
    pub(crate) fn parts_mut(&mut self) -> LatticeParts<'_> {
        LatticeParts {
            grid: &self.grid,
            params: &self.params,
            y_boundary: self.y_boundary,
            halo_pairs: &self.halo_pairs,
            pops: &mut self.pops,
            scratch: &mut self.scratch,
            rho: &mut self.rho,
            u: &mut self.u,
        }
    }

    /// Sets the number of completed steps (restoring a checkpoint, which holds the node values
    /// of that step).
    pub(crate) fn set_time(&mut self, time: u64) {
        self.time = time;
        self.node_values_time = time;
    }

    /// Marks one completed time step (called by kernels at the end of `step`, saying whether
    /// they stored its node values).
    pub(crate) fn advance_time(&mut self, wrote_node_values: bool) {
        self.time += 1;
        if wrote_node_values {
            self.node_values_time = self.time;
        }
    }

    /// Whether `rho`, `u` are the node values of the last collision (false after a step taken
    /// with [`Self::write_node_values`] off: they are then of an earlier one).
    pub fn node_values_are_current(&self) -> bool {
        self.node_values_time == self.time
    }
}

/// Disjoint mutable views of a [`FluidLattice`] for kernels.
pub(crate) struct LatticeParts<'a> {
    pub grid: &'a Grid,
    pub params: &'a SchemeParams,
    pub y_boundary: YBoundary,
    pub halo_pairs: &'a [(usize, usize)],
    pub pops: &'a mut Populations,
    pub scratch: &'a mut Populations,
    pub rho: &'a mut ScalarField,
    pub u: &'a mut VectorField,
}
