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
/// the swapped layout (periodic in x and z, periodic or walls in y; on a slab of a
/// z-decomposition the rows beyond its z faces are those of its halo planes).
pub fn swapped_sources(grid: &Grid, y_boundary: YBoundary, y: usize, z: usize) -> [RowSource; Q] {
    let [_, ny, nz] = grid.n();
    let gy0 = grid.origin()[1] as isize;
    let global_ny = grid.global()[1] as isize;
    std::array::from_fn(|i| {
        let c = C[i];
        let sy = y as isize - c[1] as isize;
        // a slab of a z-decomposition reads its halo planes, a whole box wraps
        let sz = if grid.splits_z() {
            z as isize - c[2] as isize
        } else {
            (z as isize - c[2] as isize).rem_euclid(nz as isize)
        };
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
                row: grid.index(0, sy.rem_euclid(ny as isize), sz),
                slot: opposite(i),
                shift: c[0],
            }
        }
    })
}

/// Where the arriving populations of interior row `(y, z)` are in `layout`, direction by
/// direction.
pub fn row_sources(
    grid: &Grid,
    y_boundary: YBoundary,
    layout: Layout,
    y: usize,
    z: usize,
) -> [RowSource; Q] {
    match layout {
        Layout::Natural => std::array::from_fn(|i| RowSource {
            row: grid.interior_index(0, y, z),
            slot: i,
            shift: 0,
        }),
        Layout::Swapped => swapped_sources(grid, y_boundary, y, z),
    }
}

/// `(ρ − ρ₀, j)` of one node's populations `n`, summed over i in order (terms with `c_ia = 0`
/// skipped).
#[inline(always)]
fn node_moments(n: &[f64; Q]) -> [f64; 4] {
    // written out for the velocity set of `lattice::velocities` (checked in the tests)
    [
        n[0] + n[1]
            + n[2]
            + n[3]
            + n[4]
            + n[5]
            + n[6]
            + n[7]
            + n[8]
            + n[9]
            + n[10]
            + n[11]
            + n[12]
            + n[13]
            + n[14]
            + n[15]
            + n[16]
            + n[17],
        n[0] - n[1] + n[6] - n[7] + n[8] - n[9] + n[10] - n[11] + n[12] - n[13],
        n[2] - n[3] + n[6] - n[7] - n[8] + n[9] + n[14] - n[15] + n[16] - n[17],
        n[4] - n[5] + n[10] - n[11] - n[12] + n[13] + n[14] - n[15] - n[16] + n[17],
    ]
}

/// `ρ⁻ − ρ₀ = Σ_i N⁻_i` and `j⁻ = Σ_i c_i N⁻_i` of one interior row (`out` = ρ, j_x, j_y, j_z,
/// `nx` values each), summed over i in order, where `dir(slot)` is the array of that slot.
pub fn row_moments<'a>(
    grid: &Grid,
    y_boundary: YBoundary,
    layout: Layout,
    y: usize,
    z: usize,
    dir: impl Fn(usize) -> &'a [f64],
    out: [&mut [f64]; 4],
) {
    let nx = grid.n()[0];
    let sources = row_sources(grid, y_boundary, layout, y, z);
    let rows: [&[f64]; Q] = std::array::from_fn(|i| {
        let s = sources[i];
        &dir(s.slot)[s.row..s.row + nx]
    });
    // node x reads rows[i][(x − shift_i) mod nx]
    let read = |i: usize, x: usize| {
        let src = (x as isize - sources[i].shift as isize).rem_euclid(nx as isize);
        rows[i][src as usize]
    };
    let [rho, jx, jy, jz] = out;
    let mut store = |x: usize, m: [f64; 4]| {
        rho[x] = m[0];
        jx[x] = m[1];
        jy[x] = m[2];
        jz[x] = m[3];
    };
    if nx < 3 {
        for x in 0..nx {
            store(x, node_moments(&std::array::from_fn(|i| read(i, x))));
        }
        return;
    }
    // the nodes 1 ..= nx − 2 read without wrapping, from slices aligned on x − 1
    let inner: [&[f64]; Q] = std::array::from_fn(|i| {
        let start = (1 - sources[i].shift) as usize;
        &rows[i][start..start + nx - 2]
    });
    for k in 0..nx - 2 {
        store(k + 1, node_moments(&std::array::from_fn(|i| inner[i][k])));
    }
    for x in [0, nx - 1] {
        store(x, node_moments(&std::array::from_fn(|i| read(i, x))));
    }
}

/// Fills `out[i·nx + x]` with the arriving populations `N⁻_i(x, y, z)` of one interior row,
/// where `dir(slot)` is the array of that slot (allocated layout).
#[inline(always)]
pub fn gather_row<'a>(
    grid: &Grid,
    y_boundary: YBoundary,
    layout: Layout,
    y: usize,
    z: usize,
    dir: impl Fn(usize) -> &'a [f64],
    out: &mut [f64],
) {
    let nx = grid.n()[0];
    let sources = row_sources(grid, y_boundary, layout, y, z);
    for (i, s) in sources.iter().enumerate() {
        let dst = &mut out[i * nx..(i + 1) * nx];
        shifted_read(&dir(s.slot)[s.row..s.row + nx], s.shift, dst);
    }
}

/// `dst[x] = src[(x − shift) mod nx]` for a row `src` of `nx` values.
#[inline(always)]
pub fn shifted_read(src: &[f64], shift: i32, dst: &mut [f64]) {
    let nx = src.len();
    match shift {
        0 => dst.copy_from_slice(src),
        1 => {
            dst[0] = src[nx - 1];
            dst[1..].copy_from_slice(&src[..nx - 1]);
        }
        _ => {
            dst[..nx - 1].copy_from_slice(&src[1..]);
            dst[nx - 1] = src[0];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn written_out_moments_match_the_velocity_set() {
        let n: [f64; Q] = std::array::from_fn(|i| ((i * 7 + 3) % 11) as f64 - 4.5);
        let m = node_moments(&n);
        assert_eq!(m[0], n.iter().sum::<f64>());
        for a in 0..3 {
            let j: f64 = (0..Q).map(|i| C[i][a] as f64 * n[i]).sum();
            assert_eq!(m[1 + a], j, "component {a}");
        }
    }
}
