//! The fast fluid kernel: the same scheme as the reference kernel (scheme note §4), with the
//! moment transforms factored by hand and the propagation done in place.
//!
//! * **Moments.** `E` is sparse with small integer and half-integer entries. Pairing opposite
//!   velocities, `s = N_i + N_ī` and `d = N_i − N_ī`, the even moments (ρ, the stresses, F1, F2)
//!   are sums of the nine `s` and the odd ones (j, T1–T6) sums of the nine `d`; the inverse
//!   builds each pair from one even and one odd combination. About 200 flops per node instead
//!   of two 18×18 products.
//! * **Propagation.** The AA pattern (see [`super::layout`]): steps alternate between one that
//!   reads and writes only the node itself (leaving the populations swapped) and one that reads
//!   from and writes to the neighbours (restoring them). One array, no copy, 2 × 18 doubles of
//!   memory traffic per node update — the bandwidth floor of an in-place scheme.
//! * **Vectorisation.** Nodes are processed in chunks of `W` along x, each quantity held as
//!   `[f64; W]`, in loops the compiler turns into SIMD; the chunk code is compiled for AVX-512
//!   and AVX2 (both with fused multiply-add) or the x86-64 baseline (without), and chosen at
//!   run time. The two FMA builds give identical bits; the baseline differs from them at the
//!   last bit (tests check both). Results therefore depend on the CPU's instruction set at the
//!   level of round-off, never on the number of threads.
//! * **Threads.** Rows of nodes in parallel (rayon); every node writes only its own values.
//!
//! Results agree with the reference kernel to round-off (the factored sums are evaluated in a
//! different order); `kernels/fluid` checks 1e-12 after 1000 forced steps.

mod collide;

use super::forcing::Forcing;
use super::grid::Grid;
use super::kernel::FluidKernel;
use super::layout::Layout;
use super::parallel::PARALLEL_MIN_NODES;
use super::simd::{prefetch, simd_variants, LINE_F64, PREFETCH_AHEAD};
use super::state::{FluidLattice, YBoundary};
use crate::lattice::{opposite, C, Q};
use collide::{chunk_forcing, collide_lanes, Coeffs};
use rayon::prelude::*;

pub use super::simd::SimdLevel;

/// The fast kernel (see the module documentation).
#[derive(Clone, Debug)]
pub struct FastKernel {
    level: SimdLevel,
}

impl Default for FastKernel {
    fn default() -> Self {
        Self::new()
    }
}

impl FastKernel {
    /// The kernel at the widest instruction-set level of this CPU.
    pub fn new() -> Self {
        Self {
            level: SimdLevel::detect(),
        }
    }

    /// The kernel at a given level (it must be supported by the CPU; falls back to the
    /// baseline otherwise).
    pub fn with_level(level: SimdLevel) -> Self {
        Self {
            level: level.supported_or_baseline(),
        }
    }

    /// The level in use.
    pub fn level(&self) -> SimdLevel {
        self.level
    }
}

/// Raw pointers to the arrays a step touches: the 18 population arrays and the node values.
#[derive(Clone, Copy)]
struct StepPointers {
    pops: [*mut f64; Q],
    rho: *mut f64,
    u: [*mut f64; 3],
}

// SAFETY: the pointers are only dereferenced in `a_rows` and `b_rows`, where each node reads
// and writes only its own locations (its own node values, and its own 18 population slots of
// the AA pattern, proved at `FastKernel::b_step`), so no two threads ever touch the same
// location during a step.
unsafe impl Send for StepPointers {}
unsafe impl Sync for StepPointers {}

impl StepPointers {
    fn new(lattice: &mut FluidLattice) -> Self {
        let parts = lattice.parts_mut();
        let mut dirs = parts.pops.dirs_mut();
        Self {
            pops: std::array::from_fn(|i| dirs[i].as_mut_ptr()),
            rho: parts.rho.data.as_mut_ptr(),
            u: std::array::from_fn(|a| parts.u.comp[a].as_mut_ptr()),
        }
    }
}

/// The streams besides the populations that a sweep reads or writes at the chunk's own
/// allocated index, prefetched with them ([`PREFETCH_AHEAD`] values ahead): the forcing's
/// (three force components, the mass source) and, where written, the node values (ρ, u).
/// Without the hint the coupled step's sweeps waited on these eight streams too when memory
/// was contended (issue #16; the base case's fluid phase, two systems stepped in alternation
/// in one process, 2 threads, 24 Dec 2026: with the machine slowed by its other load 1.30 →
/// 1.20 ms, and 1.32 → 1.21 with the roles swapped; at its usual speed mixed, within the
/// noise: 0.72 → 0.75, 0.74 → 0.77, 0.72 → 0.67, 0.69 → 0.70). Returns the streams and how
/// many of them there are.
fn side_streams(
    forcing: &Forcing,
    p: &StepPointers,
    node_values: bool,
) -> ([*const f64; 8], usize) {
    let mut out = [std::ptr::null(); 8];
    let mut n = 0;
    let mut push = |q: *const f64| {
        out[n] = q;
        n += 1;
    };
    if node_values {
        push(p.rho);
        p.u.iter().for_each(|&c| push(c));
    }
    if let Some(f) = forcing.force {
        f.comp.iter().for_each(|c| push(c.as_ptr()));
    }
    if let Some(s) = forcing.mass_source {
        push(s.data.as_ptr());
    }
    (out, n)
}

/// Stores the node values of a chunk.
///
/// # Safety
/// `p` must cover the grid's arrays and `idx..idx + W` be this task's own nodes.
#[inline(always)]
unsafe fn store_node_values<const W: usize>(
    p: &StepPointers,
    idx: usize,
    rho: &[f64; W],
    u: &[[f64; W]; 3],
) {
    for l in 0..W {
        // SAFETY: see above
        unsafe {
            *p.rho.add(idx + l) = rho[l];
            for a in 0..3 {
                *p.u[a].add(idx + l) = u[a][l];
            }
        }
    }
}

/// Steps 1–6 for the chunk `n` of the nodes from allocated index `idx` (the arriving
/// populations in, the leaving ones out; the same in both halves of the AA pattern), with the
/// chunk's forcing, and its node values stored if asked.
///
/// # Safety
/// `p` must cover the grid's arrays and `idx..idx + W` be this task's own nodes.
#[inline(always)]
unsafe fn collide_chunk<const W: usize, const FMA: bool>(
    n: &mut [[f64; W]; Q],
    p: &StepPointers,
    idx: usize,
    forcing: &Forcing,
    k: &Coeffs,
    node_values: bool,
) {
    let cf = chunk_forcing::<W>(forcing, idx);
    let mut rho = [0.0; W];
    let mut u = [[0.0; W]; 3];
    collide_lanes::<W, FMA>(n, &cf, k, &mut rho, &mut u);
    if node_values {
        // SAFETY: the caller's
        unsafe { store_node_values(p, idx, &rho, &u) };
    }
}

/// The A step for one chunk of `W` nodes from allocated index `idx`: reads `A[x][i]`, writes
/// the leaving populations to `A[x][ī]`.
///
/// # Safety
/// `p` must cover the grid's arrays and the nodes be this task's own.
#[inline(always)]
unsafe fn a_chunk<const W: usize, const FMA: bool>(
    p: &StepPointers,
    idx: usize,
    forcing: &Forcing,
    k: &Coeffs,
    node_values: bool,
) {
    let mut n = [[0.0; W]; Q];
    for i in 0..Q {
        for l in 0..W {
            // SAFETY: see above
            n[i][l] = unsafe { *p.pops[i].add(idx + l) };
        }
    }
    // SAFETY: see above
    unsafe { collide_chunk::<W, FMA>(&mut n, p, idx, forcing, k, node_values) };
    for i in 0..Q {
        let dst = p.pops[opposite(i)];
        for l in 0..W {
            // SAFETY: see above
            unsafe { *dst.add(idx + l) = n[i][l] };
        }
    }
}

/// The A step (natural → swapped) for the interior rows `rows` (row `r` is `y = r mod ny`,
/// `z = r div ny`).
///
/// # Safety
/// `p` must cover the arrays of `grid`, and no other thread may touch these rows' nodes.
#[inline(always)]
unsafe fn a_rows<const W: usize, const FMA: bool>(
    grid: &Grid,
    p: StepPointers,
    rows: std::ops::Range<usize>,
    forcing: &Forcing,
    k: &Coeffs,
    node_values: bool,
) {
    let [nx, ny, _] = grid.n();
    let full = nx / W * W;
    let (side, n_side) = side_streams(forcing, &p, node_values);
    for r in rows {
        let first = grid.interior_index(0, r % ny, r / ny);
        for x in (0..full).step_by(W) {
            if x % LINE_F64 < W {
                for q in p
                    .pops
                    .iter()
                    .map(|&q| q.cast_const())
                    .chain(side[..n_side].iter().copied())
                {
                    prefetch(q.wrapping_add(first + x + PREFETCH_AHEAD));
                }
            }
            // SAFETY: own nodes of this row
            unsafe { a_chunk::<W, FMA>(&p, first + x, forcing, k, node_values) };
        }
        for x in full..nx {
            // SAFETY: as above
            unsafe { a_chunk::<1, FMA>(&p, first + x, forcing, k, node_values) };
        }
    }
}

/// The B step (swapped → natural) for the interior rows `rows`: every node reads
/// `N⁻_i(x) = A[x − c_i][ī]` (or the reflected `A[x][i]` at a wall), collides, and writes
/// `N⁺_i(x)` to `A[x + c_i][i]` (or, at a wall, back to `A[x][ī]`), in chunks of `W` read and
/// written as contiguous runs. Neighbours in y and z are found with periodic wrapping (in z,
/// on a slab of a z-decomposition, in the halo planes the neighbouring slabs fill); in x the
/// one-cell halo of each row holds the periodic images (filled before and folded after each
/// row, by the task that owns them).
///
/// # Safety
/// `p` must cover the arrays of `grid`, and no other thread may touch the locations of these
/// rows' nodes (see `FastKernel::b_step`).
#[inline(always)]
unsafe fn b_rows<const W: usize, const FMA: bool>(
    grid: &Grid,
    y_boundary: YBoundary,
    p: StepPointers,
    rows: std::ops::Range<usize>,
    forcing: &Forcing,
    k: &Coeffs,
    node_values: bool,
) {
    let [nx, ny, nz] = grid.n();
    let gy0 = grid.origin()[1] as isize;
    let global_ny = grid.global()[1] as isize;
    let walls = y_boundary == YBoundary::BounceBackWalls;
    let split_z = grid.splits_z();
    let (ax, plane) = (grid.alloc()[0], grid.plane_len());
    let h = grid.halo();
    let (side, n_side) = side_streams(forcing, &p, node_values);
    for r in rows {
        let (y, z) = (r % ny, r / ny);
        let first = grid.interior_index(0, y, z);
        // x = 0 of the nine rows around (y, z), periodic in y and z: start[1 + dy][1 + dz]
        let ys = [
            if y == 0 { ny - 1 } else { y - 1 },
            y,
            if y + 1 == ny { 0 } else { y + 1 },
        ];
        // allocated planes: periodic within a whole box, the halo planes (filled from the
        // neighbouring slabs) in a slab of a z-decomposition
        let zs = if split_z {
            [z + h - 1, z + h, z + h + 1]
        } else {
            [
                if z == 0 { nz - 1 } else { z - 1 } + h,
                z + h,
                if z + 1 == nz { 0 } else { z + 1 } + h,
            ]
        };
        let start =
            |dy: i32, dz: i32| zs[(1 + dz) as usize] * plane + (ys[(1 + dy) as usize] + h) * ax + h;
        let gy = gy0 + y as isize;
        let beyond = |dy: i32| walls && !(0..global_ny).contains(&(gy + dy as isize));
        // where each direction is read from and written to: x = 0 of the row, and the x offset
        let mut src: [(*const f64, isize); Q] = [(std::ptr::null(), 0); Q];
        let mut dst: [(*mut f64, isize); Q] = [(std::ptr::null_mut(), 0); Q];
        for i in 0..Q {
            let c = C[i];
            // SAFETY: interior row starts, in bounds of the arrays
            src[i] = if beyond(-c[1]) {
                (unsafe { p.pops[i].add(first) } as *const f64, 0)
            } else {
                (
                    unsafe { p.pops[opposite(i)].add(start(-c[1], -c[2])) } as *const f64,
                    -(c[0] as isize),
                )
            };
            dst[i] = if beyond(c[1]) {
                (unsafe { p.pops[opposite(i)].add(first) }, 0)
            } else {
                (unsafe { p.pops[i].add(start(c[1], c[2])) }, c[0] as isize)
            };
        }
        // the periodic images in x: the halo cell a row-end node reads is filled from its image,
        // and the halo cell it writes is copied to its image. Both cells belong to the row-end
        // node of this row (the AA ownership argument of `FastKernel::b_step` with x wrapped),
        // so this task may touch them.
        for &(q, off) in &src {
            // SAFETY: row start and its halo cells, owned as explained above
            unsafe {
                let q = q as *mut f64;
                match off {
                    1 => *q.add(nx) = *q,
                    -1 => *q.offset(-1) = *q.add(nx - 1),
                    _ => {}
                }
            }
        }
        // SAFETY: offsets of ±1 stay within the row's halo cells
        let srcp: [*const f64; Q] = std::array::from_fn(|i| unsafe { src[i].0.offset(src[i].1) });
        let dstp: [*mut f64; Q] = std::array::from_fn(|i| unsafe { dst[i].0.offset(dst[i].1) });
        let mut x = 0;
        while x < nx {
            if x + W <= nx {
                if x % LINE_F64 < W {
                    // the B step writes each array where it reads it (`dst[ī]` is `src[i]`), so
                    // these lines serve the writes too
                    for &q in &srcp {
                        prefetch(q.wrapping_add(x + PREFETCH_AHEAD));
                    }
                    for &q in &side[..n_side] {
                        prefetch(q.wrapping_add(first + x + PREFETCH_AHEAD));
                    }
                }
                // SAFETY: offsets x ± 1 stay within the row and its halo cells
                unsafe { b_chunk::<W, FMA>(&srcp, &dstp, x, &p, first, forcing, k, node_values) };
                x += W;
            } else {
                // SAFETY: as above
                unsafe { b_chunk::<1, FMA>(&srcp, &dstp, x, &p, first, forcing, k, node_values) };
                x += 1;
            }
        }
        for &(q, off) in &dst {
            // SAFETY: as above
            unsafe {
                match off {
                    1 => *q = *q.add(nx),
                    -1 => *q.add(nx - 1) = *q.offset(-1),
                    _ => {}
                }
            }
        }
    }
}

/// One chunk of the B step (see `b_rows`).
///
/// # Safety
/// As for `b_rows`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn b_chunk<const W: usize, const FMA: bool>(
    src: &[*const f64; Q],
    dst: &[*mut f64; Q],
    x: usize,
    p: &StepPointers,
    first: usize,
    forcing: &Forcing,
    k: &Coeffs,
    node_values: bool,
) {
    let mut n = [[0.0; W]; Q];
    for i in 0..Q {
        let q = src[i];
        for l in 0..W {
            // SAFETY: see `b_rows`
            n[i][l] = unsafe { *q.add(x + l) };
        }
    }
    // SAFETY: own nodes
    unsafe { collide_chunk::<W, FMA>(&mut n, p, first + x, forcing, k, node_values) };
    for i in 0..Q {
        let q = dst[i];
        for l in 0..W {
            // SAFETY: see `b_rows`
            unsafe { *q.add(x + l) = n[i][l] };
        }
    }
}

simd_variants! {
    /// [`a_rows`] compiled for each instruction-set level.
    a_variants [] (grid: &Grid, p: StepPointers, rows: std::ops::Range<usize>, forcing: &Forcing, k: &Coeffs, node_values: bool) {
        baseline: unsafe { a_rows::<4, false>(grid, p, rows, forcing, k, node_values) },
        avx2: unsafe { a_rows::<4, true>(grid, p, rows, forcing, k, node_values) },
        avx512: unsafe { a_rows::<8, true>(grid, p, rows, forcing, k, node_values) },
    }
}
simd_variants! {
    /// [`b_rows`] compiled for each instruction-set level.
    b_variants [] (grid: &Grid, y_boundary: YBoundary, p: StepPointers, rows: std::ops::Range<usize>, forcing: &Forcing, k: &Coeffs, node_values: bool) {
        baseline: unsafe { b_rows::<4, false>(grid, y_boundary, p, rows, forcing, k, node_values) },
        avx2: unsafe { b_rows::<4, true>(grid, y_boundary, p, rows, forcing, k, node_values) },
        avx512: unsafe { b_rows::<8, true>(grid, y_boundary, p, rows, forcing, k, node_values) },
    }
}

/// Runs `f` over the interior rows in chunks, on the thread pool for grids large enough.
fn over_rows(grid: &Grid, f: impl Fn(std::ops::Range<usize>) + Sync + Send) {
    let [_, ny, nz] = grid.n();
    let rows = ny * nz;
    if grid.len() < PARALLEL_MIN_NODES {
        f(0..rows);
        return;
    }
    let chunk = (rows / (8 * rayon::current_num_threads())).max(1);
    let chunks = rows.div_ceil(chunk);
    (0..chunks)
        .into_par_iter()
        .for_each(|c| f(c * chunk..((c + 1) * chunk).min(rows)));
}

impl FastKernel {
    /// Natural → swapped: every node collides in place.
    fn a_step(&self, lattice: &mut FluidLattice, forcing: &Forcing) {
        let node_values = lattice.write_node_values;
        let k = Coeffs::new(lattice.params());
        let p = StepPointers::new(lattice);
        let grid = lattice.grid();
        let level = self.level;
        over_rows(grid, |rows| {
            // SAFETY: the level was checked against the CPU when the kernel was made; the rows
            // are this task's own and `p` covers the lattice's arrays.
            unsafe { a_variants::run(level, grid, p, rows, forcing, &k, node_values) }
        });
    }

    /// Swapped → natural: every node gathers from and scatters to its neighbours.
    ///
    /// Why this is race-free: node `x` reads `A[x − c_i][ī]` and writes `A[x + c_i][i]` for all
    /// `i`. Location `(y, j)` is read by the node with `i = j̄`, `x = y − c_j`, and written by the
    /// node with `i = j`, `x = y − c_j` — the same node (at a wall the reflected slot `(x, ī)` is
    /// both read and written by `x` itself). So the 18 locations each node touches are its own,
    /// disjoint from every other node's, and rows of nodes can run on any threads in any order.
    fn b_step(&self, lattice: &mut FluidLattice, forcing: &Forcing) {
        let node_values = lattice.write_node_values;
        let k = Coeffs::new(lattice.params());
        let y_boundary = lattice.y_boundary();
        let p = StepPointers::new(lattice);
        let grid = lattice.grid();
        let level = self.level;
        over_rows(grid, |rows| {
            // SAFETY: the level was checked against the CPU; `p` covers the arrays of `grid`
            // and each row touches only its own locations (see above).
            unsafe { b_variants::run(level, grid, y_boundary, p, rows, forcing, &k, node_values) }
        });
    }
}

impl FluidKernel for FastKernel {
    fn name(&self) -> &'static str {
        "fast"
    }

    fn fast_coupling(&self) -> bool {
        true
    }

    fn step(&self, lattice: &mut FluidLattice, forcing: &Forcing) {
        match lattice.layout() {
            Layout::Natural => {
                self.a_step(lattice, forcing);
                lattice.set_layout(Layout::Swapped);
            }
            Layout::Swapped => {
                self.b_step(lattice, forcing);
                lattice.set_layout(Layout::Natural);
            }
        }
        let wrote = lattice.write_node_values;
        lattice.advance_time(wrote);
    }
}

#[cfg(test)]
mod tests;
