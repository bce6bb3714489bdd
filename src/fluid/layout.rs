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
use super::simd::{prefetch, simd_variants, SimdLevel, LINE_F64, PREFETCH_AHEAD};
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

/// `v` wrapped into `[0, n)` where it lies at most one period outside (`−n ≤ v < 2n`): the
/// value of `v.rem_euclid(n)` there, without its integer division (issue #16: the arriving
/// moments' row set-up wrapped 72 indices per row of 50 nodes, each an `idiv` of tens of
/// cycles).
#[inline(always)]
fn wrap_once(v: isize, n: isize) -> isize {
    debug_assert!(
        -n <= v && v < 2 * n,
        "{v} is more than one period outside [0, {n})"
    );
    if v < 0 {
        v + n
    } else if v >= n {
        v - n
    } else {
        v
    }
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
            wrap_once(z as isize - c[2] as isize, nz as isize)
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
                row: grid.index(0, wrap_once(sy, ny as isize), sz),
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

/// Terms per component of `j = Σ_i c_i N_i` with `c_ia ≠ 0` (every velocity component is
/// 0 or ±1; each axis has 10 such terms).
const J_TERMS_LEN: usize = 10;

/// `J_TERMS[a]`: the `(i, c_ia > 0)` of the velocities with `c_ia ≠ 0`, in order of i.
const J_TERMS: [[(usize, bool); J_TERMS_LEN]; 3] = j_terms();

/// Builds [`J_TERMS`] from the velocity set (checked when compiled).
const fn j_terms() -> [[(usize, bool); J_TERMS_LEN]; 3] {
    let mut t = [[(0, false); J_TERMS_LEN]; 3];
    let mut a = 0;
    while a < 3 {
        let (mut i, mut k) = (0, 0);
        while i < Q {
            assert!(C[i][a] * C[i][a] <= 1, "velocity components are 0 or ±1");
            if C[i][a] != 0 {
                t[a][k] = (i, C[i][a] > 0);
                k += 1;
            }
            i += 1;
        }
        assert!(k == J_TERMS_LEN, "10 velocities with c_ia ≠ 0 per axis");
        a += 1;
    }
    t
}

/// `(ρ − ρ₀, j)` of the populations `n[i][l]` of `W` nodes (lane `l` each), summed over i in
/// order (terms with `c_ia = 0` skipped, `c_ia = ±1` as an addition or a subtraction): every
/// lane's bits are those of one node alone.
#[inline(always)]
fn lane_moments<const W: usize>(n: &[[f64; W]; Q]) -> [[f64; W]; 4] {
    let mut m = [n[0], [0.0; W], [0.0; W], [0.0; W]];
    for v in &n[1..] {
        for l in 0..W {
            m[0][l] += v[l];
        }
    }
    for (a, terms) in J_TERMS.iter().enumerate() {
        let (i0, plus) = terms[0];
        for l in 0..W {
            m[1 + a][l] = if plus { n[i0][l] } else { -n[i0][l] };
        }
        for &(i, plus) in &terms[1..] {
            for l in 0..W {
                if plus {
                    m[1 + a][l] += n[i][l];
                } else {
                    m[1 + a][l] -= n[i][l];
                }
            }
        }
    }
    m
}

/// [`lane_moments`] of one node.
#[inline(always)]
fn node_moments(n: &[f64; Q]) -> [f64; 4] {
    lane_moments::<1>(&n.map(|v| [v])).map(|m| m[0])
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
        let src = wrap_once(x as isize - sources[i].shift as isize, nx as isize);
        rows[i][src as usize]
    };
    let [rho, jx, jy, jz] = out;
    if nx >= 3 {
        // the nodes 1 ..= nx − 2 read without wrapping, from slices aligned on x − 1; first,
        // so that their streaming reads bring in the rows' lines, which the two end nodes then
        // read from the cache (issue #16: read first, one scalar load at a time, the ends' 36
        // loads missed the cache and took three quarters of this function's time)
        let inner: [&[f64]; Q] = std::array::from_fn(|i| {
            let start = (1 - sources[i].shift) as usize;
            &rows[i][start..start + nx - 2]
        });
        let out = [&mut *rho, &mut *jx, &mut *jy, &mut *jz].map(|o| &mut o[1..nx - 1]);
        // SAFETY: the level is this CPU's (`detect`)
        unsafe { inner_moments_variants::run(SimdLevel::detect(), &inner, out) };
    }
    // the end nodes, read with wrapping (every node of a row shorter than 3: 0 twice for
    // nx = 1)
    for x in [0, nx - 1] {
        let m = node_moments(&std::array::from_fn(|i| read(i, x)));
        rho[x] = m[0];
        jx[x] = m[1];
        jy[x] = m[2];
        jz[x] = m[3];
    }
}

/// Nodes per chunk of [`inner_moments`].
const MOMENT_LANES: usize = 4;

/// [`node_moments`] of the nodes of `inner` (slices of one length, one per direction, the
/// rows read without wrapping) into `out` (ρ, j_x, j_y, j_z of the same nodes), in chunks of
/// [`MOMENT_LANES`] nodes by [`lane_moments`] (one vector per direction and moment at AVX2,
/// issue #16; every node's bits are those of [`node_moments`]), the last nodes one by one.
#[inline(always)]
fn inner_moments(inner: &[&[f64]; Q], out: [&mut [f64]; 4]) {
    const W: usize = MOMENT_LANES;
    let [rho, jx, jy, jz] = out;
    let n = rho.len();
    let (jx, jy, jz) = (&mut jx[..n], &mut jy[..n], &mut jz[..n]);
    let whole = n - n % W;
    let mut v = [[0.0; W]; Q];
    for k in (0..whole).step_by(W) {
        // the 18 streams' lines asked for ahead, once per line (issue #16: as in the fast
        // kernel's sweeps; the base case's grid phase, two systems stepped in alternation in
        // one process, 2 threads, 24 Dec 2026: 2.82 → 2.57 ms and 2.59 → 2.42 with the roles
        // swapped on a machine slowed by its other load, 1.47 → 1.39 and 1.45 → 1.42 at its
        // usual speed). A hint changes no value.
        if k % LINE_F64 < W {
            for row in inner {
                prefetch(row.as_ptr().wrapping_add(k + PREFETCH_AHEAD));
            }
        }
        for (vi, row) in v.iter_mut().zip(inner) {
            vi.copy_from_slice(&row[k..k + W]);
        }
        let m = lane_moments(&v);
        rho[k..k + W].copy_from_slice(&m[0]);
        jx[k..k + W].copy_from_slice(&m[1]);
        jy[k..k + W].copy_from_slice(&m[2]);
        jz[k..k + W].copy_from_slice(&m[3]);
    }
    for k in whole..n {
        let mut one = [0.0; Q];
        for (o, row) in one.iter_mut().zip(inner) {
            *o = row[k];
        }
        let m = node_moments(&one);
        rho[k] = m[0];
        jx[k] = m[1];
        jy[k] = m[2];
        jz[k] = m[3];
    }
}

simd_variants! {
    /// [`inner_moments`] compiled for each instruction-set level (no product and sum in it:
    /// the same bits at every level).
    inner_moments_variants ['a, 'b] (inner: &'a [&'a [f64]; Q], out: [&'b mut [f64]; 4]) {
        baseline: inner_moments(inner, out),
        avx2: inner_moments(inner, out),
        avx512: inner_moments(inner, out),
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

    /// Wrapping once is `rem_euclid` wherever it applies: every value within one period of
    /// `[0, n)`, for periods 1 to 64.
    #[test]
    fn wrapping_once_is_rem_euclid_within_one_period() {
        for n in 1..=64isize {
            for v in -n..2 * n {
                assert_eq!(wrap_once(v, n), v.rem_euclid(n), "v = {v}, n = {n}");
            }
        }
    }

    /// The moments of one node are those of the velocity set, and their bits those of the
    /// sums written out term by term in order of i (the form before the table): values of
    /// all magnitudes, so that any reordering of a sum would show in the last bits.
    #[test]
    fn node_moments_are_the_velocity_sets_sums_in_order() {
        let small: [f64; Q] = std::array::from_fn(|i| ((i * 7 + 3) % 11) as f64 - 4.5);
        let m = node_moments(&small);
        assert_eq!(m[0], small.iter().sum::<f64>());
        for a in 0..3 {
            let j: f64 = (0..Q).map(|i| C[i][a] as f64 * small[i]).sum();
            assert_eq!(m[1 + a], j, "component {a}");
        }
        for seed in 0..50u64 {
            let n: [f64; Q] = std::array::from_fn(|i| {
                let h = (seed * 31 + i as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15) >> 11;
                (h % 1000) as f64 * 10f64.powi((h % 9) as i32 - 4) - 3.0
            });
            #[rustfmt::skip]
            let written = [
                n[0] + n[1] + n[2] + n[3] + n[4] + n[5] + n[6] + n[7] + n[8] + n[9] + n[10]
                    + n[11] + n[12] + n[13] + n[14] + n[15] + n[16] + n[17],
                n[0] - n[1] + n[6] - n[7] + n[8] - n[9] + n[10] - n[11] + n[12] - n[13],
                n[2] - n[3] + n[6] - n[7] - n[8] + n[9] + n[14] - n[15] + n[16] - n[17],
                n[4] - n[5] + n[10] - n[11] - n[12] + n[13] + n[14] - n[15] - n[16] + n[17],
            ];
            let got = node_moments(&n);
            for k in 0..4 {
                assert_eq!(
                    got[k].to_bits(),
                    written[k].to_bits(),
                    "seed {seed}, moment {k}"
                );
            }
        }
    }

    /// The rows of inner nodes give, at every instruction-set level this CPU has, the bits of
    /// [`node_moments`] node by node (values of all magnitudes, so that any reordering of a
    /// sum would show in the last bits).
    #[test]
    fn inner_rows_equal_the_node_moments_at_every_level() {
        let n = 37;
        let rows: Vec<Vec<f64>> = (0..Q)
            .map(|i| {
                (0..n)
                    .map(|k| ((i * 31 + k * 17) % 101) as f64 * 10f64.powi((k % 7) as i32 - 3))
                    .collect()
            })
            .collect();
        let inner: [&[f64]; Q] = std::array::from_fn(|i| rows[i].as_slice());
        let want: Vec<[f64; 4]> = (0..n)
            .map(|k| node_moments(&std::array::from_fn(|i| rows[i][k])))
            .collect();
        for level in [SimdLevel::Baseline, SimdLevel::Avx2, SimdLevel::Avx512] {
            let level = level.supported_or_baseline();
            let mut out: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; n]);
            let [a, b, c, d] = out.each_mut().map(|o| o.as_mut_slice());
            // SAFETY: a level this CPU supports (`supported_or_baseline`)
            unsafe { inner_moments_variants::run(level, &inner, [a, b, c, d]) };
            for k in 0..n {
                for m in 0..4 {
                    assert_eq!(
                        out[m][k].to_bits(),
                        want[k][m].to_bits(),
                        "{level:?} {k} {m}"
                    );
                }
            }
        }
    }
}
