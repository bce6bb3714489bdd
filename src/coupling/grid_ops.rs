//! Finite differences on the grid for what the closures need from the fluid: vorticity
//! `ω = ∇ × u`, the advective acceleration `(u·∇)u` and `∇φ`, all by second-order central
//! differences over the periodic images in the halo (fill it first).

use crate::fluid::fast::SimdLevel;
use crate::fluid::fields::{split_rows, RowSlices};
use crate::fluid::parallel::PARALLEL_MIN_NODES;
use crate::fluid::simd::simd_variants;
use crate::fluid::{Grid, ScalarField, VectorField};
use crate::particles::closures::FluidAcceleration;
use crate::particles::lanes::{Lanes, Real, WIDTH};
use rayon::prelude::*;

/// Runs `f(row, index of its x = 0)` for every interior row, with `arrays` (grid layout)
/// split by rows, on the thread pool for grids large enough. Every row writes only its own.
pub fn for_rows_mut<const N: usize>(
    grid: &Grid,
    arrays: [&mut [f64]; N],
    f: impl Fn(&mut RowSlices<N>, usize) + Sync + Send,
) {
    let rows = split_rows(arrays, grid);
    let work = |mut row: RowSlices<N>| {
        let first = grid.interior_index(0, row.yz[0], row.yz[1]);
        f(&mut row, first)
    };
    if grid.len() >= PARALLEL_MIN_NODES {
        rows.into_par_iter().for_each(work);
    } else {
        rows.into_iter().for_each(work);
    }
}

/// The second-order central difference `(q₊ − q₋)/2` of the values one node either side (the
/// one formula of every derivative on the grid, per node or along a row).
/// Generic over [`Real`] so that a row can take [`WIDTH`] nodes at a time ([`Lanes`]), with
/// the bits of each node alone.
#[inline(always)]
pub(super) fn half_difference<T: Real>(plus: T, minus: T) -> T {
    (plus - minus) * 0.5
}

/// A node value of a row read as `T`: one node (`f64`) or [`WIDTH`] consecutive ones
/// ([`Lanes`], one unaligned vector load).
trait RowValue: Real {
    /// Nodes per value.
    const NODES: usize;
    /// The value at `x` of `row` (for [`Lanes`], `x .. x + WIDTH`).
    ///
    /// # Safety
    /// `x + Self::NODES <= row.len()` (the callers test it once per block of nodes for all
    /// the rows they read, not once per row: issue #16).
    unsafe fn at(row: &[f64], x: usize) -> Self;
}

impl RowValue for f64 {
    const NODES: usize = 1;
    #[inline(always)]
    unsafe fn at(row: &[f64], x: usize) -> f64 {
        debug_assert!(x < row.len());
        // SAFETY: the caller guarantees `x < row.len()`
        unsafe { *row.get_unchecked(x) }
    }
}

impl RowValue for Lanes {
    const NODES: usize = WIDTH;
    #[inline(always)]
    unsafe fn at(row: &[f64], x: usize) -> Lanes {
        debug_assert!(x + WIDTH <= row.len());
        // SAFETY: the caller guarantees `x + WIDTH <= row.len()`; `Lanes` is `[f64; WIDTH]`
        // (read unaligned: a row starts anywhere)
        unsafe { Lanes(row.as_ptr().add(x).cast::<[f64; WIDTH]>().read_unaligned()) }
    }
}

/// `∂_b q` at allocated index `idx` by central differences (`step` = index step along b).
#[inline]
fn central(q: &[f64], idx: usize, step: usize) -> f64 {
    half_difference(q[idx + step], q[idx - step])
}

/// The allocated index steps along x, y and z.
pub(super) fn steps(grid: &Grid) -> [usize; 3] {
    [1, grid.alloc()[0], grid.plane_len()]
}

/// Writes `value(i)` (a vector) at every interior node `i` of `out`, rows in
/// parallel.
fn fill_vector(grid: &Grid, out: &mut VectorField, value: impl Fn(usize) -> [f64; 3] + Sync) {
    let nx = grid.n()[0];
    let h = grid.halo();
    for_rows_mut(
        grid,
        out.comp.each_mut().map(|c| c.as_mut_slice()),
        |row, first| {
            for x in 0..nx {
                let v = value(first + x);
                for a in 0..3 {
                    row.slices[a][h + x] = v[a];
                }
            }
        },
    );
}

/// The neighbours of one interior row of a vector field that central differences need: for
/// each component, the row with one cell either side in x, and the rows at `y ± 1`, `z ± 1`.
struct RowStencil<'a> {
    /// Interior nodes of the row.
    nx: usize,
    x: [&'a [f64]; 3],
    y: [(&'a [f64], &'a [f64]); 3],
    z: [(&'a [f64], &'a [f64]); 3],
}

impl<'a> RowStencil<'a> {
    /// The stencil of the row whose `x = 0` is at allocated index `first`.
    #[inline(always)]
    fn new(grid: &Grid, u: &'a VectorField, first: usize) -> Self {
        let nx = grid.n()[0];
        let [_, sy, sz] = steps(grid);
        let run = |a: usize, start: usize, len: usize| &u.comp[a][start..start + len];
        Self {
            nx,
            x: std::array::from_fn(|a| run(a, first - 1, nx + 2)),
            y: std::array::from_fn(|a| (run(a, first + sy, nx), run(a, first - sy, nx))),
            z: std::array::from_fn(|a| (run(a, first + sz, nx), run(a, first - sz, nx))),
        }
    }

    /// The same rows cut to their lengths for `nx` nodes (`nx + 2` and `nx`), where the loop
    /// over the row sees them: its indices then need no bounds checks.
    #[inline(always)]
    fn exact(&self, nx: usize) -> Self {
        Self {
            nx,
            x: self.x.map(|r| &r[..nx + 2]),
            y: self.y.map(|(p, m)| (&p[..nx], &m[..nx])),
            z: self.z.map(|(p, m)| (&p[..nx], &m[..nx])),
        }
    }

    /// `g[b][a] = ∂_b u_a` at `x` of the row (second-order central differences).
    #[inline(always)]
    fn gradient<T: RowValue>(&self, x: usize) -> [[T; 3]; 3] {
        assert!(x + T::NODES <= self.nx, "nodes beyond the row");
        // SAFETY: the x runs hold nx + 2 values, the y and z rows nx (`new`, `exact`), and the
        // nodes read end at x + NODES + 1 ≤ nx + 1 and x + NODES − 1 < nx (the assertion)
        let at = |row, x| unsafe { T::at(row, x) };
        [
            std::array::from_fn(|a| half_difference(at(self.x[a], x + 2), at(self.x[a], x))),
            std::array::from_fn(|a| half_difference(at(self.y[a].0, x), at(self.y[a].1, x))),
            std::array::from_fn(|a| half_difference(at(self.z[a].0, x), at(self.z[a].1, x))),
        ]
    }

    /// u* at `x` of the row (the centre of its x run).
    #[inline(always)]
    fn centre<T: RowValue>(&self, x: usize) -> [T; 3] {
        assert!(x + T::NODES <= self.nx, "nodes beyond the row");
        // SAFETY: the x runs hold nx + 2 values, and x + 1 + NODES ≤ nx + 1 (the assertion)
        self.x.map(|c| unsafe { T::at(c, x + 1) })
    }
}

/// `g[b][a] = ∂_b u_a` at allocated index `i` (central differences; `s` = index steps).
#[inline(always)]
fn velocity_gradient(u: &VectorField, i: usize, s: [usize; 3]) -> [[f64; 3]; 3] {
    std::array::from_fn(|b| std::array::from_fn(|a| central(&u.comp[a], i, s[b])))
}

/// `∇ × u` from the velocity gradient `g[b][a] = ∂_b u_a`.
#[inline(always)]
fn curl<T: Real>(g: &[[T; 3]; 3]) -> [T; 3] {
    [g[1][2] - g[2][1], g[2][0] - g[0][2], g[0][1] - g[1][0]]
}

/// `(v·∇)u` from the velocity gradient `g[b][a] = ∂_b u_a`.
#[inline(always)]
fn advect<T: Real>(v: [T; 3], g: &[[T; 3]; 3]) -> [T; 3] {
    std::array::from_fn(|a| v[0] * g[0][a] + v[1] * g[1][a] + v[2] * g[2][a])
}

/// `ω = ∇ × u` at every interior node.
pub fn vorticity(grid: &Grid, u: &VectorField, out: &mut VectorField) {
    let s = steps(grid);
    fill_vector(grid, out, |i| curl(&velocity_gradient(u, i, s)));
}

/// `(u·∇)u` at every interior node.
pub fn advective_acceleration(grid: &Grid, u: &VectorField, out: &mut VectorField) {
    let s = steps(grid);
    fill_vector(grid, out, |i| advect(u.at(i), &velocity_gradient(u, i, s)));
}

/// In one pass over the interior: `ω = ∇ × u`, and the fluid acceleration `∂_t u + (u·∇)u`
/// with `∂_t u = (u − u_prev)/Δt` (zero without `u_prev`, the first step) and the advective
/// part only if `advective`.
pub fn vorticity_and_acceleration(
    grid: &Grid,
    u: &VectorField,
    u_prev: Option<&VectorField>,
    advective: bool,
    dt: f64,
    omega: &mut VectorField,
    accel: &mut VectorField,
) {
    let nx = grid.n()[0];
    let h = grid.halo();
    let [wx, wy, wz] = omega.comp.each_mut().map(|c| c.as_mut_slice());
    let [ax, ay, az] = accel.comp.each_mut().map(|c| c.as_mut_slice());
    for_rows_mut(grid, [wx, wy, wz, ax, ay, az], |row, first| {
        let st = RowStencil::new(grid, u, first);
        for x in 0..nx {
            let i = first + x;
            let prev = u_prev.map(|p| [0, 1, 2].map(|a| p.comp[a][i]));
            let (w, acc) = node_gradients::<f64>(&st, x, prev, advective, dt);
            for a in 0..3 {
                row.slices[a][h + x] = w[a];
                row.slices[3 + a][h + x] = acc[a];
            }
        }
    });
}

/// `(ω, ∂_t u + (u·∇)u)` at `x` of a row: the advective part only if `advective`, `∂_t u =
/// (u − u_prev)/Δt` with `prev` the previous u there (zero without one, the first step).
#[inline(always)]
fn node_gradients<T: RowValue>(
    st: &RowStencil,
    x: usize,
    prev: Option<[T; 3]>,
    advective: bool,
    dt: f64,
) -> ([T; 3], [T; 3]) {
    let zero = T::splat(0.0);
    let g = st.gradient(x);
    let w = curl(&g);
    let v = st.centre(x);
    let adv = if advective { advect(v, &g) } else { [zero; 3] };
    let acc = std::array::from_fn(|a| prev.map_or(zero, |p| (v[a] - p[a]) / dt) + adv[a]);
    (w, acc)
}

/// Values packed per node for the fast particle path: `u*, ω, D_t u` (3 each), `φ_p` and two
/// zeros, so that a node is three 4-wide SIMD vectors (issue #16: the stencil walk then adds
/// whole vectors per corner instead of ten scalars).
pub const PACKED: usize = 12;

/// One node's packed values, aligned so that each of its three 4-wide vectors lies within one
/// cache line.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct PackedNode(pub [f64; PACKED]);

// the flat view below relies on a node being exactly `PACKED` doubles
const _: () = assert!(std::mem::size_of::<PackedNode>() == PACKED * 8);

/// The packed values as one flat array (`PACKED` per node), e.g. for a halo exchange.
pub fn packed_flat_mut(nodes: &mut [PackedNode]) -> &mut [f64] {
    // SAFETY: `PackedNode` is `repr(C)` around `[f64; PACKED]`, whose size (96 bytes) is a
    // multiple of its alignment (32): no padding, so `len` nodes are `len·PACKED` doubles
    unsafe {
        std::slice::from_raw_parts_mut(nodes.as_mut_ptr().cast::<f64>(), nodes.len() * PACKED)
    }
}

/// What [`pack_node_fields`] reads.
pub struct PackInputs<'a> {
    /// u* (halo filled).
    pub u: &'a VectorField,
    /// u* of the previous step, if any.
    pub u_prev: Option<&'a VectorField>,
    /// How `D_t u` is formed.
    pub acceleration: FluidAcceleration,
    /// Time step.
    pub dt: f64,
    /// φ_p (halo filled).
    pub phi: &'a ScalarField,
}

/// One interior row's inputs of [`pack_node_fields`].
struct PackRow<'a> {
    st: RowStencil<'a>,
    /// The row's u* of the previous step, if `D_t u` has a time derivative.
    prev: Option<[&'a [f64]; 3]>,
    phi: &'a [f64],
    advective: bool,
    dt: f64,
}

/// Packs one interior row into `out` (its `nx` nodes): the arithmetic of
/// [`vorticity_and_acceleration`] per node, u* from the row stencil's centre; [`WIDTH`] nodes
/// at a time in [`Lanes`] (each with its own bits), the row's last `nx mod WIDTH` one by one.
/// The baseline form; with AVX2 the blocks run as [`pack_row_avx2`] (the same bits), since
/// the compiler built these lanes largely of 2-wide and scalar instructions.
#[inline(always)]
fn pack_row(row: &PackRow, out: &mut [PackedNode]) {
    let nx = out.len();
    let st = row.st.exact(nx);
    let phi = &row.phi[..nx];
    let prev = row.prev.map(|p| p.map(|c| &c[..nx]));
    let whole = nx - nx % WIDTH;
    for x in (0..whole).step_by(WIDTH) {
        let values = packed_values::<Lanes>(row, &st, phi, prev, x);
        for (j, node) in out[x..x + WIDTH].iter_mut().enumerate() {
            *node = PackedNode(std::array::from_fn(|q| values[q].0[j]));
        }
    }
    for (x, node) in out.iter_mut().enumerate().skip(whole) {
        *node = PackedNode(packed_values::<f64>(row, &st, phi, prev, x));
    }
}

/// One node's packed values, or [`WIDTH`] nodes' from `x` on ([`RowValue`]).
#[inline(always)]
fn packed_values<T: RowValue>(
    row: &PackRow,
    st: &RowStencil,
    phi: &[f64],
    prev: Option<[&[f64]; 3]>,
    x: usize,
) -> [T; PACKED] {
    let fits = |c: &[f64]| x + T::NODES <= c.len();
    assert!(
        fits(phi) && prev.is_none_or(|p| p.iter().all(|c| fits(c))),
        "nodes beyond the row"
    );
    // SAFETY: x + NODES ≤ the rows' lengths (the assertion)
    let at = |c, x| unsafe { T::at(c, x) };
    let prev = prev.map(|p| p.map(|c| at(c, x)));
    let (w, acc) = node_gradients(st, x, prev, row.advective, row.dt);
    let u = st.centre::<T>(x);
    let zero = T::splat(0.0);
    [
        u[0],
        u[1],
        u[2],
        w[0],
        w[1],
        w[2],
        acc[0],
        acc[1],
        acc[2],
        at(phi, x),
        zero,
        zero,
    ]
}

/// [`pack_row`] with its blocks of four nodes in AVX2 instructions (issue #16: from the
/// generic lanes the compiler built the arithmetic largely of 2-wide and scalar instructions
/// and stored the packed nodes value by value, ~90 instructions per node): the operations of
/// [`packed_values`] in the same order, none fused, so every value has the same bits; the
/// block's 12 vectors of four nodes transposed in registers into its four packed nodes.
///
/// # Safety
/// The CPU supports AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn pack_row_avx2(row: &PackRow, out: &mut [PackedNode]) {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_div_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_permute2f128_pd,
        _mm256_set1_pd, _mm256_setzero_pd, _mm256_store_pd, _mm256_sub_pd, _mm256_unpackhi_pd,
        _mm256_unpacklo_pd,
    };
    let nx = out.len();
    // every run cut to the row (the x runs to nx + 2: x − 1 ..= nx), so each block's reads,
    // x .. x + 4 (x .. x + 6 on the x runs) with x + 4 ≤ nx, lie within them
    let st = row.st.exact(nx);
    let phi = &row.phi[..nx];
    let prev = row.prev.map(|p| p.map(|c| &c[..nx]));
    // blocks of four nodes, one AVX2 register each, whatever the particle lanes' width
    const BLOCK: usize = 4;
    let whole = nx - nx % BLOCK;
    let (half, dt, zero) = (
        _mm256_set1_pd(0.5),
        _mm256_set1_pd(row.dt),
        _mm256_setzero_pd(),
    );
    // no closures here: one kept out of line would be compiled without AVX2
    macro_rules! at {
        ($c:expr, $i:expr) => {
            _mm256_loadu_pd($c.as_ptr().add($i))
        };
    }
    macro_rules! diff {
        ($plus:expr, $minus:expr) => {
            _mm256_mul_pd(_mm256_sub_pd($plus, $minus), half)
        };
    }
    for x in (0..whole).step_by(BLOCK) {
        // SAFETY: the reads lie within the runs (above); `PackedNode` is 32-byte aligned and
        // holds three vectors
        unsafe {
            // RowStencil::gradient: g[b][a] = ∂_b u_a as (plus − minus) · 0.5
            let mut g = [[zero; 3]; 3];
            let mut v = [zero; 3];
            for a in 0..3 {
                g[0][a] = diff!(at!(st.x[a], x + 2), at!(st.x[a], x));
                g[1][a] = diff!(at!(st.y[a].0, x), at!(st.y[a].1, x));
                g[2][a] = diff!(at!(st.z[a].0, x), at!(st.z[a].1, x));
                v[a] = at!(st.x[a], x + 1);
            }
            // curl
            let w = [
                _mm256_sub_pd(g[1][2], g[2][1]),
                _mm256_sub_pd(g[2][0], g[0][2]),
                _mm256_sub_pd(g[0][1], g[1][0]),
            ];
            // D_t u: (u − u_prev)/Δt (or 0) + (u·∇)u (or 0), left to right
            let mut acc = [zero; 3];
            for a in 0..3 {
                let local = match prev {
                    Some(p) => _mm256_div_pd(_mm256_sub_pd(v[a], at!(p[a], x)), dt),
                    None => zero,
                };
                let adv = if row.advective {
                    let first =
                        _mm256_add_pd(_mm256_mul_pd(v[0], g[0][a]), _mm256_mul_pd(v[1], g[1][a]));
                    _mm256_add_pd(first, _mm256_mul_pd(v[2], g[2][a]))
                } else {
                    zero
                };
                acc[a] = _mm256_add_pd(local, adv);
            }
            let values = [
                [v[0], v[1], v[2], w[0]],
                [w[1], w[2], acc[0], acc[1]],
                [acc[2], at!(phi, x), zero, zero],
            ];
            // each group of four values: four vectors of the four nodes into the nodes' parts
            for (part, r) in values.iter().enumerate() {
                let lo01 = _mm256_unpacklo_pd(r[0], r[1]);
                let hi01 = _mm256_unpackhi_pd(r[0], r[1]);
                let lo23 = _mm256_unpacklo_pd(r[2], r[3]);
                let hi23 = _mm256_unpackhi_pd(r[2], r[3]);
                let nodes = [
                    _mm256_permute2f128_pd::<0x20>(lo01, lo23),
                    _mm256_permute2f128_pd::<0x20>(hi01, hi23),
                    _mm256_permute2f128_pd::<0x31>(lo01, lo23),
                    _mm256_permute2f128_pd::<0x31>(hi01, hi23),
                ];
                for (j, node) in nodes.iter().enumerate() {
                    _mm256_store_pd(out[x + j].0.as_mut_ptr().add(4 * part), *node);
                }
            }
        }
    }
    for (x, node) in out.iter_mut().enumerate().skip(whole) {
        *node = PackedNode(packed_values::<f64>(row, &st, phi, prev, x));
    }
}

/// [`pack_row`] where the CPU has AVX2 (the same bits).
///
/// # Safety
/// The CPU supports AVX2 (ignored off x86-64).
#[inline(always)]
unsafe fn pack_row_wide(row: &PackRow, out: &mut [PackedNode]) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: the caller guarantees AVX2
    unsafe {
        pack_row_avx2(row, out)
    };
    #[cfg(not(target_arch = "x86_64"))]
    pack_row(row, out);
}

simd_variants! {
    /// [`pack_row`] compiled for each instruction-set level, the blocks of four nodes in AVX2
    /// instructions where the CPU has them ([`pack_row_avx2`]; no product and sum fused, so
    /// the same bits at every level).
    pack_row_variants ['a, 'b] (row: &'a PackRow<'a>, out: &'b mut [PackedNode]) {
        baseline: pack_row(row, out),
        // SAFETY: these variants run only on CPUs with AVX2
        avx2: unsafe { pack_row_wide(row, out) },
        avx512: unsafe { pack_row_wide(row, out) },
    }
}

/// `[u*, ω, D_t u, φ_p]` for every interior node in one pass (the same arithmetic as
/// [`vorticity_and_acceleration`], written where the particles read it); the halo is the
/// caller's to fill (`Halo::fill_wide` with [`PACKED`] values per node).
pub fn pack_node_fields(
    grid: &Grid,
    inp: &PackInputs,
    level: SimdLevel,
    packed: &mut Vec<PackedNode>,
) {
    packed.resize(grid.len(), PackedNode::default());
    let [nx, ny, nz] = grid.n();
    let (h, plane) = (grid.halo(), grid.plane_len());
    let advective = inp.acceleration == FluidAcceleration::Material;
    let level = level.supported_or_baseline();
    // without a time derivative and the advective part, D_t u is zero
    let u_prev = inp
        .u_prev
        .filter(|_| inp.acceleration != FluidAcceleration::Zero);
    let work = |(zi, out): (usize, &mut [PackedNode])| {
        if zi < h || zi >= nz + h {
            return;
        }
        for y in 0..ny {
            let first = grid.interior_index(0, y, zi - h);
            let row = PackRow {
                st: RowStencil::new(grid, inp.u, first),
                prev: u_prev.map(|p| p.comp.each_ref().map(|c| &c[first..first + nx])),
                phi: &inp.phi.data[first..first + nx],
                advective,
                dt: inp.dt,
            };
            let start = first - zi * plane;
            // SAFETY: `level` is supported by this CPU (`supported_or_baseline`)
            unsafe { pack_row_variants::run(level, &row, &mut out[start..start + nx]) };
        }
    };
    if grid.len() >= PARALLEL_MIN_NODES {
        packed.par_chunks_mut(plane).enumerate().for_each(work);
    } else {
        packed.chunks_mut(plane).enumerate().for_each(work);
    }
}

/// `∇q` at allocated index `idx` of an interior node: the per-node formula that the mass
/// source's row pass (`volume_fraction::source_row`) replaced, kept as its tests' reference.
#[cfg(test)]
pub(crate) fn gradient_at(grid: &Grid, q: &ScalarField, idx: usize) -> [f64; 3] {
    let s = steps(grid);
    std::array::from_fn(|b| central(&q.data, idx, s[b]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::mapping::fill_halo;
    use std::f64::consts::PI;

    /// The packed values equal the separate fields of the reference path, halo included, bit
    /// for bit, for every way of forming `D_t u`, at every instruction-set level (those this
    /// CPU lacks run as the baseline), in a row's blocks (of `WIDTH` = 8 nodes in the generic
    /// lanes, of 4 in AVX2) and in its remainder (nx = 11: one block of 8 and three nodes one
    /// by one, or two of 4 and three; nx = 18: two of 8 and two, or four of 4 and two).
    #[test]
    fn packed_values_equal_the_reference_fields() {
        // (not 1: a time step that divides every time derivative's last bits)
        const DT: f64 = 0.7;
        for n in [[11, 4, 5], [18, 5, 4]] {
            let grid = Grid::periodic_box(n);
            assert!(grid.n()[0] % WIDTH >= 2 && grid.n()[0] % 4 >= 2);
            let pairs = grid.periodic_halo_pairs();
            let wave = |x: [usize; 3], s: f64| {
                let [a, b, c] = x.map(|v| v as f64);
                [
                    (0.3 * b + s).sin() * 1e-3,
                    (0.5 * c - s).cos() * 2e-3,
                    (0.7 * a + b).sin() * 1e-3,
                ]
            };
            let mut u = VectorField::from_fn(&grid, |x| wave(x, 0.0));
            let mut prev = VectorField::from_fn(&grid, |x| wave(x, 0.1));
            for a in 0..3 {
                fill_halo(&mut u.comp[a], &pairs);
                fill_halo(&mut prev.comp[a], &pairs);
            }
            let mut phi = ScalarField::from_fn(&grid, |x| 0.01 * (1.0 + x[0] as f64));
            fill_halo(&mut phi.data, &pairs);
            for mode in [
                FluidAcceleration::Material,
                FluidAcceleration::Local,
                FluidAcceleration::Zero,
            ] {
                let mut w = VectorField::filled(&grid, [0.0; 3]);
                let mut acc = VectorField::filled(&grid, [0.0; 3]);
                let reference_prev = (mode != FluidAcceleration::Zero).then_some(&prev);
                let advective = mode == FluidAcceleration::Material;
                vorticity_and_acceleration(
                    &grid,
                    &u,
                    reference_prev,
                    advective,
                    DT,
                    &mut w,
                    &mut acc,
                );
                for a in 0..3 {
                    fill_halo(&mut w.comp[a], &pairs);
                    fill_halo(&mut acc.comp[a], &pairs);
                }
                let inputs = PackInputs {
                    u: &u,
                    u_prev: Some(&prev),
                    acceleration: mode,
                    dt: DT,
                    phi: &phi,
                };
                for level in [SimdLevel::Baseline, SimdLevel::Avx2, SimdLevel::Avx512] {
                    let mut packed = Vec::new();
                    pack_node_fields(&grid, &inputs, level, &mut packed);
                    crate::coupling::decomposition::Halo::new(&grid, None).fill_wide(
                        &grid,
                        PACKED,
                        &mut [packed_flat_mut(&mut packed)],
                        crate::coupling::decomposition::Faces::Both,
                    );
                    let mut checked = 0;
                    let halo: Vec<usize> = pairs.iter().map(|p| p.0).collect();
                    let interior = grid
                        .interior()
                        .map(|x| grid.interior_index(x[0], x[1], x[2]));
                    for i in interior.chain(halo) {
                        let want = [
                            u.comp[0][i],
                            u.comp[1][i],
                            u.comp[2][i],
                            w.comp[0][i],
                            w.comp[1][i],
                            w.comp[2][i],
                            acc.comp[0][i],
                            acc.comp[1][i],
                            acc.comp[2][i],
                            phi.data[i],
                            0.0,
                            0.0,
                        ];
                        assert_eq!(
                            packed[i].0.map(f64::to_bits),
                            want.map(f64::to_bits),
                            "{mode:?} {level:?} node {i}"
                        );
                        checked += 1;
                    }
                    assert!(checked > grid.interior_len());
                    assert_eq!(
                        packed.as_ptr() as usize % 32,
                        0,
                        "nodes on 32-byte boundaries"
                    );
                    if mode == FluidAcceleration::Zero {
                        assert!(packed.iter().all(|p| p.0[6..9] == [0.0; 3]));
                    } else {
                        assert!(packed.iter().any(|p| p.0[6] != 0.0));
                    }
                }
            }
        }
    }

    #[test]
    fn vorticity_and_advection_of_a_shear_wave() {
        let n = 64;
        let grid = Grid::periodic_box([4, n, 4]);
        let pairs = grid.periodic_halo_pairs();
        let k = 2.0 * PI / n as f64;
        let mut u = VectorField::from_fn(&grid, |x| [1e-3 * (k * x[1] as f64).sin(), 2e-3, 0.0]);
        for a in 0..3 {
            fill_halo(&mut u.comp[a], &pairs);
        }
        let mut w = VectorField::filled(&grid, [0.0; 3]);
        let mut adv = VectorField::filled(&grid, [0.0; 3]);
        vorticity(&grid, &u, &mut w);
        advective_acceleration(&grid, &u, &mut adv);
        // discrete derivative of sin: sin(k)/k · k cos(ky)
        let factor = k.sin();
        for [x, y, z] in grid.interior() {
            let i = grid.interior_index(x, y, z);
            let c = (k * y as f64).cos();
            assert!((w.comp[2][i] + 1e-3 * factor * c).abs() < 1e-15);
            assert!((adv.comp[0][i] - 2e-3 * 1e-3 * factor * c).abs() < 1e-17);
            assert_eq!(w.comp[0][i], 0.0);
        }
    }
}
