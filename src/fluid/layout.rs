//! Where the arriving populations live in memory.
//!
//! The reference kernel keeps `A[x][i] = N⁻_i(x)` ("natural"). The fast kernel updates the
//! populations in place with the AA pattern (Bailey et al. 2009): a step that reads and writes
//! only the node itself leaves the post-collision `N⁺_i(x)` in the opposite slot `A[x][ī]`, so
//! that the arriving population of the next time is `N⁻_i(x) = A[x − c_i][ī]` ("swapped"); the
//! following step reads from and writes to the neighbours and restores the natural layout.
//! With bounce-back walls, a population whose source lies beyond a wall is its own node's
//! reflected one, `A[x][i]` in the swapped layout.

use super::grid::Grid;
use super::state::YBoundary;
use crate::lattice::{opposite, C, Q};

/// Memory layout of the arriving populations.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// `N⁻_i(x) = A[x][i]`.
    Natural,
    /// `N⁻_i(x) = A[x − c_i][ī]` (after an odd number of AA steps).
    Swapped,
}

/// For one interior row `(y, z)` and direction `i` of the swapped layout: where the arriving
/// populations of the row are read.
#[derive(Clone, Copy, Debug)]
pub struct RowSource {
    /// Allocated index of `x = 0` of the source row.
    pub row: usize,
    /// Slot to read.
    pub slot: usize,
    /// x-shift: node `x` reads source `x − shift` (periodic in x); 0 for a reflected one.
    pub shift: i32,
}

/// Where the arriving populations of interior row `(y, z)` are, direction by direction, in
/// the swapped layout (periodic in x and z, periodic or walls in y).
pub fn swapped_sources(grid: &Grid, y_boundary: YBoundary, y: usize, z: usize) -> [RowSource; Q] {
    let [_, ny, nz] = grid.n();
    let gy0 = grid.origin()[1] as isize;
    let global_ny = grid.global()[1] as isize;
    std::array::from_fn(|i| {
        let c = C[i];
        let sy = y as isize - c[1] as isize;
        let sz = (z as isize - c[2] as isize).rem_euclid(nz as isize) as usize;
        let through_wall =
            y_boundary == YBoundary::BounceBackWalls && !(0..global_ny).contains(&(gy0 + sy));
        if through_wall {
            RowSource {
                row: grid.interior_index(0, y, z),
                slot: i,
                shift: 0,
            }
        } else {
            RowSource {
                row: grid.interior_index(0, sy.rem_euclid(ny as isize) as usize, sz),
                slot: opposite(i),
                shift: c[0],
            }
        }
    })
}

/// Fills `out[i·nx + x]` with the arriving populations `N⁻_i(x, y, z)` of one interior row,
/// reading through `read(slot, index)`.
#[inline(always)]
pub fn gather_row(
    grid: &Grid,
    y_boundary: YBoundary,
    layout: Layout,
    y: usize,
    z: usize,
    read: impl Fn(usize, usize) -> f64,
    out: &mut [f64],
) {
    let nx = grid.n()[0];
    match layout {
        Layout::Natural => {
            let row = grid.interior_index(0, y, z);
            for i in 0..Q {
                for x in 0..nx {
                    out[i * nx + x] = read(i, row + x);
                }
            }
        }
        Layout::Swapped => {
            let sources = swapped_sources(grid, y_boundary, y, z);
            for (i, s) in sources.iter().enumerate() {
                let dst = &mut out[i * nx..(i + 1) * nx];
                shifted_read(&read, s.slot, s.row, s.shift, nx, dst);
            }
        }
    }
}

/// `dst[x] = read(slot, row + (x − shift) mod nx)`.
#[inline(always)]
pub fn shifted_read(
    read: &impl Fn(usize, usize) -> f64,
    slot: usize,
    row: usize,
    shift: i32,
    nx: usize,
    dst: &mut [f64],
) {
    match shift {
        0 => {
            for x in 0..nx {
                dst[x] = read(slot, row + x);
            }
        }
        1 => {
            dst[0] = read(slot, row + nx - 1);
            for x in 1..nx {
                dst[x] = read(slot, row + x - 1);
            }
        }
        _ => {
            for x in 0..nx - 1 {
                dst[x] = read(slot, row + x + 1);
            }
            dst[nx - 1] = read(slot, row);
        }
    }
}
