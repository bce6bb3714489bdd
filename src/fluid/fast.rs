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

use super::collision::{SchemeParams, RHO0};
use super::forcing::Forcing;
use super::grid::Grid;
use super::kernel::FluidKernel;
use super::layout::Layout;
use super::parallel::PARALLEL_MIN_NODES;
use super::simd::simd_variants;
use super::state::{FluidLattice, YBoundary};
use crate::lattice::{opposite, C, Q};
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

/// Per-step constants of the collision.
#[derive(Clone, Copy, Debug)]
struct Coeffs {
    stress: f64,
    g3: f64,
    g4: f64,
}

impl Coeffs {
    fn new(p: &SchemeParams) -> Self {
        Self {
            stress: p.stress_factor(),
            g3: p.third_order_ghost,
            g4: p.fourth_order_ghost,
        }
    }
}

/// `W` consecutive values of `src` from `at` (an explicit lane loop: a slice copy of a
/// run-time length would become a call to `memcpy`).
#[inline(always)]
#[allow(clippy::manual_memcpy)]
fn load<const W: usize>(src: &[f64], at: usize) -> [f64; W] {
    let s = &src[at..at + W];
    let mut v = [0.0; W];
    for l in 0..W {
        v[l] = s[l];
    }
    v
}

/// The forcing of one chunk: force density per component and mass source.
struct ChunkForcing<const W: usize> {
    f: [[f64; W]; 3],
    s: [f64; W],
}

#[inline(always)]
fn chunk_forcing<const W: usize>(forcing: &Forcing, idx: usize) -> ChunkForcing<W> {
    let mut f = [[0.0; W]; 3];
    for a in 0..3 {
        let u = forcing.uniform_force[a];
        match forcing.force {
            Some(field) => {
                let v = load::<W>(&field.comp[a], idx);
                for l in 0..W {
                    f[a][l] = u + v[l];
                }
            }
            None => f[a] = [u; W],
        }
    }
    let s = match forcing.mass_source {
        Some(src) => load::<W>(&src.data, idx),
        None => [0.0; W],
    };
    ChunkForcing { f, s }
}

/// `a·b + c`, fused (one rounding) in the builds for CPUs with FMA.
#[inline(always)]
fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// Steps 1–6 of the scheme for `W` nodes, in place: `n` holds the arriving populations
/// (deviations from rest, direction-major) on entry and the leaving ones on exit; the node
/// values are written to `rho` and `u`. The same arithmetic as `collision::collide`, with the
/// moment transforms factored over opposite pairs (see the module documentation).
#[inline(always)]
fn collide_lanes<const W: usize, const FMA: bool>(
    n: &mut [[f64; W]; Q],
    cf: &ChunkForcing<W>,
    k: &Coeffs,
    rho_out: &mut [f64; W],
    u_out: &mut [[f64; W]; 3],
) {
    let fm = madd::<FMA>;
    for l in 0..W {
        // pair sums and differences: 0 x, 1 y, 2 z, 3 (x+y), 4 (x−y), 5 (x+z), 6 (x−z), 7 (y+z), 8 (y−z)
        let s0 = n[0][l] + n[1][l];
        let d0 = n[0][l] - n[1][l];
        let s1 = n[2][l] + n[3][l];
        let d1 = n[2][l] - n[3][l];
        let s2 = n[4][l] + n[5][l];
        let d2 = n[4][l] - n[5][l];
        let s3 = n[6][l] + n[7][l];
        let d3 = n[6][l] - n[7][l];
        let s4 = n[8][l] + n[9][l];
        let d4 = n[8][l] - n[9][l];
        let s5 = n[10][l] + n[11][l];
        let d5 = n[10][l] - n[11][l];
        let s6 = n[12][l] + n[13][l];
        let d6 = n[12][l] - n[13][l];
        let s7 = n[14][l] + n[15][l];
        let d7 = n[14][l] - n[15][l];
        let s8 = n[16][l] + n[17][l];
        let d8 = n[16][l] - n[17][l];
        // forward transform (dual rows of scheme note §2)
        let sxy = s3 + s4;
        let sxz = s5 + s6;
        let syz = s7 + s8;
        let sfaces = s0 + s1 + s2;
        let drho = sfaces + (sxy + sxz + syz);
        let dxy = d3 + d4;
        let exy = d3 - d4;
        let dxz = d5 + d6;
        let exz = d5 - d6;
        let dyz = d7 + d8;
        let eyz = d7 - d8;
        let jx = d0 + dxy + dxz;
        let jy = d1 + exy + dyz;
        let jz = d2 + exz + eyz;
        let pxx = (sxy + sxz) - (s1 + s2);
        let pyy = (sxy + syz) - (s0 + s2);
        let pzz = (sxz + syz) - (s0 + s1);
        let pxy = s3 - s4;
        let pxz = s5 - s6;
        let pyz = s7 - s8;
        let t1 = fm(2.0, dxy, -(d0 + dxz));
        let t2 = fm(2.0, exy, -(d1 + dyz));
        let t3 = 3.0 * (dxz - d0);
        let t4 = 3.0 * (dyz - d1);
        let t5 = fm(-2.0, d2, exz + eyz);
        let t6 = 3.0 * (eyz - exz);
        let f1 = fm(0.5, (s0 + s1) + (sxz + syz), -(s2 + sxy));
        let f2 = 1.5 * ((s0 - s1) + (syz - sxz));
        // node values (step 2)
        let fx = cf.f[0][l];
        let fy = cf.f[1][l];
        let fz = cf.f[2][l];
        let fs = cf.s[l];
        let rho_m = RHO0 + drho;
        let inv = 1.0 / rho_m;
        let ux = fm(0.5, fx, jx) * inv;
        let uy = fm(0.5, fy, jy) * inv;
        let uz = fm(0.5, fz, jz) * inv;
        let rho = fm(0.5, fs, rho_m);
        rho_out[l] = rho;
        u_out[0][l] = ux;
        u_out[1][l] = uy;
        u_out[2][l] = uz;
        // relaxation (steps 3–5): post = q + c (pre − q), q = ρ u_a u_b
        let c = k.stress;
        let (rx, ry, rz) = (rho * ux, rho * uy, rho * uz);
        let relax = |a: f64, q: f64| fm(c, a - q, q);
        let pxx = relax(pxx, rx * ux);
        let pyy = relax(pyy, ry * uy);
        let pzz = relax(pzz, rz * uz);
        let pxy = relax(pxy, rx * uy);
        let pxz = relax(pxz, rx * uz);
        let pyz = relax(pyz, ry * uz);
        let drho = drho + fs;
        let jx = fm(ux, fs, jx + fx);
        let jy = fm(uy, fs, jy + fy);
        let jz = fm(uz, fs, jz + fz);
        let g3 = k.g3;
        let (t1, t2, t3, t4, t5, t6) = (g3 * t1, g3 * t2, g3 * t3, g3 * t4, g3 * t5, g3 * t6);
        let (f1, f2) = (k.g4 * f1, k.g4 * f2);
        // inverse transform (step 6). Even part of pair p: ρ + 1.5 Σ_a (2c_a² − 1) α_aa
        // + 6 Σ c_a c_b α_ab + F terms; with S = 1.5 (α_xx + α_yy + α_zz) the diagonal part is
        // ±(3 α_aa − S) for the faces (+) and the edges perpendicular to a (−).
        let s = 1.5 * ((pxx + pyy) + pzz);
        let da = fm(3.0, pxx, -s);
        let db = fm(3.0, pyy, -s);
        let dc = fm(3.0, pzz, -s);
        let gp = drho + f1 + f2;
        let gm = drho + f1 - f2;
        let g2 = fm(-2.0, f1, drho);
        let e0 = gp + da;
        let e1 = gm + db;
        let e2 = g2 + dc;
        let exy_ = g2 - dc;
        let exz_ = gm - db;
        let eyz_ = gp - da;
        let e3 = fm(6.0, pxy, exy_);
        let e4 = fm(-6.0, pxy, exy_);
        let e5 = fm(6.0, pxz, exz_);
        let e6 = fm(-6.0, pxz, exz_);
        let e7 = fm(6.0, pyz, eyz_);
        let e8 = fm(-6.0, pyz, eyz_);
        // odd part: 2 c·j + Σ T_k φ_k(c)
        let o0 = fm(2.0, jx, -(t1 + t3));
        let o1 = fm(2.0, jy, -(t2 + t4));
        let o2 = 2.0 * (jz - t5);
        let o3 = 2.0 * ((jx + jy) + (t1 + t2));
        let o4 = 2.0 * ((jx - jy) + (t1 - t2));
        let a56 = t3 - t1;
        let b56 = t5 - t6;
        let o5 = fm(2.0, jx + jz, a56 + b56);
        let o6 = fm(2.0, jx - jz, a56 - b56);
        let a78 = t4 - t2;
        let b78 = t5 + t6;
        let o7 = fm(2.0, jy + jz, a78 + b78);
        let o8 = fm(2.0, jy - jz, a78 - b78);
        let wf = 1.0 / 12.0;
        let we = 1.0 / 24.0;
        n[0][l] = wf * (e0 + o0);
        n[1][l] = wf * (e0 - o0);
        n[2][l] = wf * (e1 + o1);
        n[3][l] = wf * (e1 - o1);
        n[4][l] = wf * (e2 + o2);
        n[5][l] = wf * (e2 - o2);
        n[6][l] = we * (e3 + o3);
        n[7][l] = we * (e3 - o3);
        n[8][l] = we * (e4 + o4);
        n[9][l] = we * (e4 - o4);
        n[10][l] = we * (e5 + o5);
        n[11][l] = we * (e5 - o5);
        n[12][l] = we * (e6 + o6);
        n[13][l] = we * (e6 - o6);
        n[14][l] = we * (e7 + o7);
        n[15][l] = we * (e7 - o7);
        n[16][l] = we * (e8 + o8);
        n[17][l] = we * (e8 - o8);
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
    let cf = chunk_forcing::<W>(forcing, idx);
    let mut rho = [0.0; W];
    let mut u = [[0.0; W]; 3];
    collide_lanes::<W, FMA>(&mut n, &cf, k, &mut rho, &mut u);
    for i in 0..Q {
        let dst = p.pops[opposite(i)];
        for l in 0..W {
            // SAFETY: see above
            unsafe { *dst.add(idx + l) = n[i][l] };
        }
    }
    if node_values {
        // SAFETY: see above
        unsafe { store_node_values(p, idx, &rho, &u) };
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
    for r in rows {
        let first = grid.interior_index(0, r % ny, r / ny);
        for x in (0..full).step_by(W) {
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
    let cf = chunk_forcing::<W>(forcing, first + x);
    let mut rho = [0.0; W];
    let mut u = [[0.0; W]; 3];
    collide_lanes::<W, FMA>(&mut n, &cf, k, &mut rho, &mut u);
    for i in 0..Q {
        let q = dst[i];
        for l in 0..W {
            // SAFETY: see `b_rows`
            unsafe { *q.add(x + l) = n[i][l] };
        }
    }
    if node_values {
        // SAFETY: own nodes
        unsafe { store_node_values(p, first + x, &rho, &u) };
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
        lattice.advance_time();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fluid::collision::collide;
    use crate::fluid::{ReferenceKernel, ScalarField, VectorField};
    use crate::lattice::equilibrium::NodeState;
    use crate::lattice::moments::{moments_to_populations, populations_to_moments};
    use nalgebra::SVector;

    /// One node through the factored transforms equals D·N → collide → P·α.
    #[test]
    fn factored_collision_equals_the_matrix_form() {
        let params = SchemeParams::paper(0.037);
        let k = Coeffs::new(&params);
        let d = populations_to_moments();
        let p = moments_to_populations();
        for seed in 0..20u64 {
            let v = |i: u64| ((seed * 31 + i * 17) as f64 * 0.618).sin() * 1e-2;
            let n0: [f64; Q] = std::array::from_fn(|i| v(i as u64));
            let force = [v(40) * 0.1, v(41) * 0.1, v(42) * 0.1];
            let source = v(43) * 0.1;
            // matrix form
            let a = d * SVector::<f64, Q>::from(n0);
            let mut alpha: [f64; Q] = std::array::from_fn(|k| a[k]);
            let nv = collide(&mut alpha, force, source, &params);
            let expected = p * SVector::<f64, Q>::from(alpha);
            // factored form
            let mut n = [[0.0; 1]; Q];
            for i in 0..Q {
                n[i][0] = n0[i];
            }
            let cf = ChunkForcing::<1> {
                f: [[force[0]], [force[1]], [force[2]]],
                s: [source],
            };
            let mut rho = [0.0];
            let mut u = [[0.0]; 3];
            collide_lanes::<1, false>(&mut n, &cf, &k, &mut rho, &mut u);
            for i in 0..Q {
                assert!(
                    (n[i][0] - expected[i]).abs() < 1e-17,
                    "i = {i}: {} vs {}",
                    n[i][0],
                    expected[i]
                );
            }
            assert!((rho[0] - nv.rho).abs() < 1e-15);
            for a in 0..3 {
                assert!((u[a][0] - nv.u[a]).abs() < 1e-16);
            }
        }
    }

    fn forced_state(walls: bool) -> (FluidLattice, VectorField, ScalarField) {
        let grid = Grid::periodic_box([11, 9, 7]);
        let force = VectorField::from_fn(&grid, |x| {
            let s = (x[0] * 5 + x[1] * 3 + x[2]) as f64;
            [1e-4 * s.sin(), -1e-4 * s.cos(), 2e-5]
        });
        let source =
            ScalarField::from_fn(&grid, |x| 5e-5 * ((x[0] + 2 * x[2] + x[1]) as f64).cos());
        let yb = if walls {
            YBoundary::BounceBackWalls
        } else {
            YBoundary::Periodic
        };
        let mut lattice = FluidLattice::new(grid, SchemeParams::paper(0.03), yb).unwrap();
        lattice.initialise(|x| NodeState {
            rho: 1.0 + 0.01 * (x[1] as f64 * 0.7).sin(),
            u: [
                0.01 * (x[2] as f64).cos(),
                0.02 * (x[0] as f64).sin(),
                -0.01 * (x[1] as f64).cos(),
            ],
            ..NodeState::default()
        });
        (lattice, force, source)
    }

    /// Both steps of the AA pattern, with and without walls, equal the reference kernel.
    #[test]
    fn fast_equals_reference_to_round_off() {
        for walls in [false, true] {
            let (mut a, force, source) = forced_state(walls);
            let mut b = a.clone();
            let forcing = Forcing {
                force: Some(&force),
                uniform_force: [1e-5, 0.0, -2e-5],
                mass_source: Some(&source),
            };
            for steps in [1usize, 6] {
                for _ in 0..steps {
                    FastKernel::new().step(&mut a, &forcing);
                    ReferenceKernel::new().step(&mut b, &forcing);
                }
                let pa = a.populations().to_direction_major();
                let pb = b.populations().to_direction_major();
                let max = pb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let diff = pa
                    .iter()
                    .zip(&pb)
                    .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
                assert!(
                    diff <= 1e-13 * max,
                    "walls {walls}, after {} steps: {diff} vs {max}",
                    a.time()
                );
                for idx in 0..a.grid().len() {
                    if a.grid().coordinates(idx).is_some() {
                        assert!((a.u.comp[1][idx] - b.u.comp[1][idx]).abs() < 1e-15);
                    }
                }
            }
        }
    }

    /// The AVX2 and AVX-512 builds (both with FMA) give identical bits; the baseline build
    /// (without FMA) agrees to round-off. Each level is compared only where this CPU has it
    /// (an unsupported level runs the baseline).
    #[test]
    fn simd_levels_agree() {
        let (start, force, source) = forced_state(false);
        let forcing = Forcing {
            force: Some(&force),
            uniform_force: [0.0; 3],
            mass_source: Some(&source),
        };
        let run = |level: SimdLevel| {
            let mut l = start.clone();
            for _ in 0..5 {
                FastKernel::with_level(level).step(&mut l, &forcing);
            }
            l.populations()
                .to_direction_major()
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        let best = SimdLevel::detect();
        let base = run(SimdLevel::Baseline);
        if best == SimdLevel::Baseline {
            return;
        }
        let avx2 = run(SimdLevel::Avx2);
        if best == SimdLevel::Avx512 {
            assert_eq!(avx2, run(SimdLevel::Avx512));
        }
        for (a, b) in base.iter().zip(&avx2) {
            let (a, b) = (f64::from_bits(*a), f64::from_bits(*b));
            assert!((a - b).abs() <= 1e-16, "{a} vs {b}");
        }
    }
}
