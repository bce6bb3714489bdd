//! Distribution of the particles' values to the grid with the weights of Eq. (18), by slabs
//! of `SLAB` cell planes (issue #16's fast path; the reference loop spreads particle by
//! particle with [`super::mapping::Stencil`]).
//!
//! Slab `k` writes its planes `kS .. kS + S` and a private copy of plane `kS + S`, so all slabs
//! run in parallel; the copies are then added plane by plane. Each step a counting sort assigns
//! the particles to the slab of their current cell; within a slab they are taken in storage
//! order. A node's sum is thus formed the same way whether the slab below is on this subdomain
//! or another, and for any thread count. A vector is spread as one `[x, y, z, 0]` per node
//! (one 4-wide update and one cache line per corner instead of three), then written to its
//! three arrays: each component gets the bits of a spread into its own zeroed array. A spread
//! overwrites its target (each slab zeroes its own planes first), so no caller zeroes one.

use super::fast_particles::{FastParticles, CHUNK, PARALLEL_MIN_BUCKETING};
use super::mapping::{StencilBatch, StencilMap, BATCH};
use crate::fluid::simd::simd_variants;
use crate::fluid::Grid;
use crate::particles::store::components;
use crate::particles::Particles;
use rayon::prelude::*;

/// Fewest particles for which spreading them is worth parallel slabs (tens of ns each).
pub(super) const PARALLEL_MIN_SPREADS: usize = 4096;
/// Cell planes per distribution slab.
pub(super) const SLAB: usize = 2;

/// One plane of the interleaved buffer and the same plane of the three target arrays.
type PlaneParts<'a> = (&'a mut [Interleaved], [&'a mut [f64]; 3]);

/// What a node of a distribution target holds: a scalar (φ_p), or the three components of a
/// vector with a zero, interleaved so that a corner's update is one 4-wide operation and one
/// cache line instead of three (issue #16).
pub trait NodeValue: Copy + Default + Send + Sync {
    /// `self += w · v`, component by component (the same product and sum per component as a
    /// scalar field's, so the same bits).
    fn add_weighted(&mut self, w: f64, v: &Self);
    /// [`Self::add_weighted`] in AVX2 instructions where the type has them (the same bits).
    ///
    /// # Safety
    /// The CPU supports AVX2.
    #[inline(always)]
    unsafe fn add_weighted_avx2(&mut self, w: f64, v: &Self) {
        self.add_weighted(w, v)
    }
    /// `self += other`, component by component.
    fn add(&mut self, other: &Self);
    /// The work buffer of the private copies of the shared planes for this node type.
    fn tops(buffers: &mut FastParticles) -> &mut Vec<Self>;
}

impl NodeValue for f64 {
    // (the compiler pairs a stencil row's two corners into one 16-byte access; single 8-byte
    // accesses, tried in the 23rd session so that the next particle's pair, one node on,
    // would not overlap this store in part, made the spread slower: README, performance)
    #[inline(always)]
    fn add_weighted(&mut self, w: f64, v: &f64) {
        *self += w * v;
    }
    #[inline(always)]
    fn add(&mut self, other: &f64) {
        *self += other;
    }
    fn tops(buffers: &mut FastParticles) -> &mut Vec<f64> {
        &mut buffers.tops
    }
}

/// A node of a vector distribution: `[x, y, z, 0]` on a 32-byte boundary, so that a corner's
/// update is one cache line and, with AVX2, one 4-wide multiply, add and store (issue #16).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct Interleaved(pub [f64; 4]);

impl NodeValue for Interleaved {
    #[inline(always)]
    fn add_weighted(&mut self, w: f64, v: &Interleaved) {
        for q in 0..4 {
            self.0[q] += w * v.0[q];
        }
    }
    #[inline(always)]
    unsafe fn add_weighted_avx2(&mut self, w: f64, v: &Self) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the caller guarantees AVX2
        unsafe {
            add_weighted_avx2(self, w, v)
        };
        #[cfg(not(target_arch = "x86_64"))]
        self.add_weighted(w, v);
    }
    #[inline(always)]
    fn add(&mut self, other: &Interleaved) {
        for q in 0..4 {
            self.0[q] += other.0[q];
        }
    }
    fn tops(buffers: &mut FastParticles) -> &mut Vec<Interleaved> {
        &mut buffers.vector_tops
    }
}

/// [`Interleaved::add_weighted`] as one AVX2 multiply and add (each lane the same unfused
/// product and sum, so the same bits).
///
/// # Safety
/// The CPU supports AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
unsafe fn add_weighted_avx2(node: &mut Interleaved, w: f64, v: &Interleaved) {
    use std::arch::x86_64::{
        _mm256_add_pd, _mm256_load_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_store_pd,
    };
    // SAFETY: `Interleaved` is 32-byte aligned and holds 4 doubles
    unsafe {
        let product = _mm256_mul_pd(_mm256_set1_pd(w), _mm256_load_pd(v.0.as_ptr()));
        let sum = _mm256_add_pd(_mm256_load_pd(node.0.as_ptr()), product);
        _mm256_store_pd(node.0.as_mut_ptr(), sum);
    }
}

/// One slab's share of [`FastParticles::distribute_scalar`] / [`FastParticles::distribute_vector`]:
/// its particles in order, and the allocated index `lo` where its piece of the target starts.
/// Corners beyond the piece (the target slice of [`spread_slab`]) lie on the plane it shares
/// with the next slab, which it writes to a plane of its own (`top`, added by the caller
/// afterwards).
struct SlabSpread<'a, V> {
    map: StencilMap,
    particles: &'a Particles,
    order: &'a [u32],
    value: &'a V,
    lo: usize,
}

/// Adds each particle's `value` with the weights of Eq. (18) to the slab's piece `field`, or
/// to `top` for corners on the next slab's first plane.
///
/// # Safety
/// With `AVX2`, the CPU supports AVX2.
#[inline(always)]
unsafe fn spread_slab<const AVX2: bool, E: NodeValue, V: Fn(usize) -> E>(
    s: &SlabSpread<V>,
    field: &mut [E],
    top: &mut [E],
) {
    let coords = components(&s.particles.x, s.particles.len());
    // the stencils of BATCH particles at a time (the last batch padded with its last
    // particle, whose stencil is not used), each with the bits of its own
    for batch in s.order.chunks(BATCH) {
        let particle = |j: usize| batch[j.min(batch.len() - 1)] as usize;
        let mut x = [[0.0; BATCH]; 3];
        for j in 0..BATCH {
            let p = particle(j);
            for a in 0..3 {
                x[a][j] = coords[a][p];
            }
        }
        let stencils = s.map.stencils(x);
        for j in 0..batch.len() {
            // SAFETY: the caller guarantees AVX2 where `AVX2`
            unsafe {
                spread_particle::<AVX2, E>(&stencils, j, (s.value)(particle(j)), s.lo, field, top)
            };
        }
    }
}

/// One particle's share of [`spread_slab`], particle `j` of a batch of stencils, read from the
/// batch (issue #16: forming each particle's [`super::mapping::Stencil`] first cost ~10
/// instructions per particle and spread): `v` with the stencil's weights to `field` (which
/// starts at allocated index `lo`) or, for corners beyond it, to `top`.
///
/// # Safety
/// With `AVX2`, the CPU supports AVX2.
#[inline(always)]
unsafe fn spread_particle<const AVX2: bool, E: NodeValue>(
    b: &StencilBatch,
    j: usize,
    v: E,
    lo: usize,
    field: &mut [E],
    top: &mut [E],
) {
    let len = field.len();
    let (o3, o4, o7) = (b.offset(3), b.offset(4), b.offset(7));
    // corner 0 relative to the piece: below it (or the wrapped index of a position outside
    // the allocation) this wraps beyond any length; the offsets grow with the corner number,
    // so one test of the last corner covers the four (issue #16: one subtraction and one
    // comparison, where testing both ends against the piece took ~11 instructions)
    let rel = b.first(j).wrapping_sub(lo);
    // corners 0–3 (dz = 0) lie on the particle's own cell plane, which is in the piece:
    // rel + o3 < len, without an overflow
    assert!(
        rel < len.saturating_sub(o3),
        "the particle's cell plane is the slab's"
    );
    for c in 0..4 {
        // SAFETY: rel + offset(c) ≤ rel + o3 < len (the assertion above); the caller
        // guarantees AVX2 where `AVX2`
        unsafe { add_weighted::<AVX2, E>(field, rel + b.offset(c), b.weight(c, j), &v) };
    }
    // corners 4–7 (dz = 1) on the next plane (a stencil's corners never leave their two
    // planes), which is in the piece too or, for a particle in the slab's last cell plane,
    // the shared plane `top` (which continues the piece): one choice per particle instead of
    // one per corner (issue #16: half the particles take each side, so a per-corner test was
    // a mispredicted branch per particle); rel < len, so `up` does not overflow
    let up = rel + o4;
    let (upper, at4) = if up < len {
        (&mut *field, up)
    } else {
        (&mut *top, up - len)
    };
    assert!(
        at4 < upper.len().saturating_sub(o7 - o4),
        "the particle's upper corners are the slab's or its shared plane's"
    );
    for c in 4..8 {
        // SAFETY: at4 + offset(c) − o4 ≤ at4 + o7 − o4 < upper.len() (the assertion above)
        unsafe { add_weighted::<AVX2, E>(upper, at4 + (b.offset(c) - o4), b.weight(c, j), &v) };
    }
}

/// `nodes[at] += w · v`, with AVX2 where `AVX2`.
///
/// # Safety
/// `at < nodes.len()`; with `AVX2`, the CPU supports AVX2.
#[inline(always)]
unsafe fn add_weighted<const AVX2: bool, E: NodeValue>(nodes: &mut [E], at: usize, w: f64, v: &E) {
    debug_assert!(at < nodes.len());
    // SAFETY: the caller guarantees `at < nodes.len()`
    let node = unsafe { nodes.get_unchecked_mut(at) };
    if AVX2 {
        // SAFETY: the caller guarantees AVX2
        unsafe { node.add_weighted_avx2(w, v) };
    } else {
        node.add_weighted(w, v);
    }
}

/// The distribution slab (of [`SLAB`] cell planes) of a particle at height `z`: its cell
/// plane, the position truncated (the floor: positions lie in `[0, L)`) and clamped to
/// `[0, last]`, a NaN at 0 as in a conversion to an integer. `origin`: the subdomain's lowest
/// plane, `last = nz − 1`. In f64 and through i32 without saturation, so that a loop of it
/// becomes SIMD instructions ([`find_slabs`]; issue #16: the conversion to usize, then the
/// saturating one to i32, kept it scalar): `max` and `min` return the other operand for a NaN,
/// so the height clamped to `[0, last]`, then to `[0, i32::MAX]`, is finite and in range for
/// any arguments, and for `0 ≤ last ≤ i32::MAX` it converts as the saturating conversion would.
#[inline(always)]
fn slab_of_height(z: f64, origin: f64, last: f64) -> u32 {
    let height = (z - origin)
        .max(0.0)
        .min(last)
        .min(i32::MAX as f64)
        .max(0.0);
    // SAFETY: `height` is finite and in [0, i32::MAX] (above)
    (unsafe { height.to_int_unchecked::<i32>() } as u32) / SLAB as u32
}

/// Writes each particle's slab, [`slab_of_height`] of its height `z`, into `slabs`, and says
/// whether any of them differs from what `slabs` held (the flag an integer or-ed over the
/// particles, so that the loop becomes SIMD instructions; before, with the saturating
/// conversion and the flag a `bool`, ~20 scalar instructions per particle and 3.2% of the
/// samples of a `perf` profile of the base case, 0.9–1.1% after; issue #16).
#[inline(always)]
fn find_slabs(z: &[f64], slabs: &mut [u32], origin: f64, last: f64) -> bool {
    let mut differs = 0u32;
    for (s, &zp) in slabs.iter_mut().zip(z) {
        let new = slab_of_height(zp, origin, last);
        differs |= new ^ *s;
        *s = new;
    }
    differs != 0
}

simd_variants! {
    /// [`find_slabs`] compiled for each instruction-set level (no arithmetic beyond a
    /// subtraction and comparisons: the same values at every level).
    find_slabs_variants [] (z: &[f64], slabs: &mut [u32], origin: f64, last: f64) -> bool {
        baseline: find_slabs(z, slabs, origin, last),
        avx2: find_slabs(z, slabs, origin, last),
        avx512: find_slabs(z, slabs, origin, last),
    }
}

simd_variants! {
    /// [`spread_slab`] compiled for each instruction-set level (the same operations, no
    /// product and sum fused, so the same bits at every level).
    spread_variants [E: NodeValue, V: Fn(usize) -> E] (
        s: &SlabSpread<V>,
        f: &mut [E],
        t: &mut [E],
    ) {
        // SAFETY: the variants run only on CPUs with their features (`run`)
        baseline: unsafe { spread_slab::<false, _, _>(s, f, t) },
        avx2: unsafe { spread_slab::<true, _, _>(s, f, t) },
        avx512: unsafe { spread_slab::<true, _, _>(s, f, t) },
    }
}

impl FastParticles {
    /// Per slab, in slab order: `[Σ F_G (3), Σ I/Δt received by the particles (3), a flag]`
    /// over its particles in storage order (after [`Self::bucket`] at the positions of the
    /// step's start), each `F_G = w g` formed here from the particle's net weight per unit
    /// gravity `w` (kept by [`Self::advance`]) and the gravity `g`, with the bits of the
    /// particle step's own `F_G`; the flag is 1 in the first slab where `non_finite` (this
    /// subdomain's particle phase found a velocity that is not finite, [`Self::advance`]), 0
    /// elsewhere.
    /// Added in slab order over all ranks, these are the step's sums on any decomposition, and
    /// the flag's sum is nonzero where any rank found one.
    pub fn slab_sums(&self, particles: &Particles, g: [f64; 3], non_finite: bool) -> Vec<[f64; 7]> {
        let slabs = self.slab_start.len() - 1;
        let (order, starts, weight) = (&self.slab_order, &self.slab_start, &self.weight);
        // the per-particle arrays cut to one length (one bounds check per particle and array)
        let n = particles.len();
        let weight = &weight[..n];
        let ff = components(&particles.fluid_force, n);
        let sum = |k: usize| {
            let mut acc = [0.0; 7];
            for &p in &order[starts[k]..starts[k + 1]] {
                let p = p as usize;
                for a in 0..3 {
                    acc[a] += weight[p] * g[a];
                    acc[3 + a] -= ff[a][p];
                }
            }
            acc[6] = if non_finite && k == 0 { 1.0 } else { 0.0 };
            acc
        };
        if particles.len() < PARALLEL_MIN_SPREADS {
            (0..slabs).map(sum).collect()
        } else {
            (0..slabs).into_par_iter().map(sum).collect()
        }
    }

    /// Assigns the particles to the slabs of their current cells (counting sort, storage order
    /// kept within a slab); `Self::distribute` and [`Self::slab_sums`] read it. The slab of
    /// each particle is found, and the counting and placing done, in chunks of `CHUNK`
    /// particles (in parallel from `PARALLEL_MIN_BUCKETING` on), the chunks' pieces joined in
    /// chunk order: the order of one serial stable sort by slab. The order is a function of the
    /// slabs alone (`slab_of`), so where no particle's slab changed since the last call it is
    /// kept as it is (issue #16: the step's first bucketing, at the positions where the last step's
    /// volume spread bucketed them, then costs one comparison per particle).
    pub fn bucket(&mut self, grid: &Grid, particles: &Particles) {
        let nz = grid.n()[2];
        let slabs = nz.div_ceil(SLAB);
        let origin = grid.origin()[2] as f64;
        let z = &particles.x[2];
        let last = (nz - 1) as f64;
        let level = self.level();
        let same_particles = self.slab_of.len() == particles.len()
            && self.slab_order.len() == particles.len()
            && self.slab_start.len() == slabs + 1;
        self.slab_of.resize(particles.len(), 0);
        // whether any slab in the chunk changed (every chunk is written: no short cut)
        let find = |(c, out): (usize, &mut [u32])| {
            let heights = &z[c * CHUNK..c * CHUNK + out.len()];
            // SAFETY: `level` is detected or checked against this CPU (`set_level`), as in
            // `FastParticles::advance`
            unsafe { find_slabs_variants::run(level, heights, out, origin, last) }
        };
        let changed = if particles.len() < PARALLEL_MIN_BUCKETING {
            self.slab_of
                .chunks_mut(CHUNK)
                .enumerate()
                .map(find)
                .fold(false, |a, b| a | b)
        } else {
            self.slab_of
                .par_chunks_mut(CHUNK)
                .enumerate()
                .map(find)
                .reduce(|| false, |a, b| a | b)
        };
        if same_particles && !changed {
            return;
        }
        let n = particles.len();
        let parallel = n >= PARALLEL_MIN_BUCKETING;
        // a counting sort per chunk of CHUNK particles (their storage order kept within each
        // slab), then each slab's range of the order filled from the chunks in chunk order:
        // the storage order within each slab, as one counting sort over all particles
        let width = slabs + 1;
        let chunks = n.div_ceil(CHUNK);
        let mut local = std::mem::take(&mut self.bucket_local);
        local.resize(n, 0);
        let mut offsets = std::mem::take(&mut self.bucket_offsets);
        offsets.clear();
        offsets.resize(chunks * width, 0);
        let of = &self.slab_of;
        let sort_chunk = |(c, (out, off)): (usize, (&mut [u32], &mut [usize]))| {
            let first = c * CHUNK;
            let slab = &of[first..first + out.len()];
            for &s in slab {
                off[s as usize + 1] += 1;
            }
            for k in 0..slabs {
                off[k + 1] += off[k];
            }
            // `off[k]` runs up to the start of slab k + 1 as the chunk's particles are placed,
            // and is set back after
            for (j, &s) in slab.iter().enumerate() {
                let k = s as usize;
                out[off[k]] = (first + j) as u32;
                off[k] += 1;
            }
            for k in (1..width).rev() {
                off[k] = off[k - 1];
            }
            off[0] = 0;
        };
        if parallel {
            local
                .par_chunks_mut(CHUNK)
                .zip(offsets.par_chunks_mut(width))
                .enumerate()
                .for_each(sort_chunk);
        } else {
            local
                .chunks_mut(CHUNK)
                .zip(offsets.chunks_mut(width))
                .enumerate()
                .for_each(sort_chunk);
        }
        let mut start = vec![0usize; width];
        for k in 0..slabs {
            let in_slab: usize = (0..chunks)
                .map(|c| offsets[c * width + k + 1] - offsets[c * width + k])
                .sum();
            start[k + 1] = start[k] + in_slab;
        }
        self.slab_order.resize(n, 0);
        let mut ranges: Vec<&mut [u32]> = Vec::with_capacity(slabs);
        let mut rest = self.slab_order.as_mut_slice();
        for k in 0..slabs {
            let (mine, after) = rest.split_at_mut(start[k + 1] - start[k]);
            ranges.push(mine);
            rest = after;
        }
        let fill = |(k, out): (usize, &mut &mut [u32])| {
            let mut at = 0;
            for c in 0..chunks {
                let base = c * CHUNK;
                let piece =
                    &local[base + offsets[c * width + k]..base + offsets[c * width + k + 1]];
                out[at..at + piece.len()].copy_from_slice(piece);
                at += piece.len();
            }
        };
        if parallel {
            ranges.par_iter_mut().enumerate().for_each(fill);
        } else {
            ranges.iter_mut().enumerate().for_each(fill);
        }
        self.slab_start = start;
        self.bucket_local = local;
        self.bucket_offsets = offsets;
    }

    /// Writes `value(p)` spread with the weights of Eq. (18) at each particle's current
    /// position into the scalar field `target` (one array in the grid's layout; what it held is
    /// overwritten: the bits of a spread into a zeroed array).
    pub fn distribute_scalar(
        &mut self,
        grid: &Grid,
        particles: &Particles,
        value: impl Fn(usize) -> f64 + Sync,
        target: &mut [f64],
    ) {
        self.distribute(grid, particles, value, target);
    }

    /// Writes `value(p)` spread with the weights of Eq. (18) at each particle's current position
    /// into the three fields `targets` (what they held is overwritten): spread as one array of
    /// `[x, y, z, 0]` per node, then written component by component as `0 + s`, so that each
    /// component gets the bits of a spread into its own zeroed array (and the coupled step
    /// zeroes no force arrays before it: issue #16).
    pub fn distribute_vector(
        &mut self,
        grid: &Grid,
        particles: &Particles,
        value: impl Fn(usize) -> [f64; 3] + Sync,
        targets: [&mut [f64]; 3],
    ) {
        let len = grid.len();
        let mut nodes = std::mem::take(&mut self.interleaved);
        if nodes.len() != len {
            nodes.clear();
            nodes.resize(len, Interleaved::default());
        }
        self.distribute(
            grid,
            particles,
            |p| {
                let v = value(p);
                Interleaved([v[0], v[1], v[2], 0.0])
            },
            &mut nodes,
        );
        // into the targets; by planes on the pool
        let plane = grid.plane_len();
        let [tx, ty, tz] = targets;
        let work: Vec<PlaneParts> = nodes
            .chunks_mut(plane)
            .zip(
                tx.chunks_mut(plane)
                    .zip(ty.chunks_mut(plane))
                    .zip(tz.chunks_mut(plane)),
            )
            .map(|(n, ((x, y), z))| (n, [x, y, z]))
            .collect();
        let unpack = |(n, [x, y, z]): PlaneParts| {
            for (i, node) in n.iter().enumerate() {
                // `0 + s`: a zeroed array's sum (−0 becomes +0, as it would there)
                x[i] = 0.0 + node.0[0];
                y[i] = 0.0 + node.0[1];
                z[i] = 0.0 + node.0[2];
            }
        };
        if particles.len() < PARALLEL_MIN_SPREADS {
            work.into_iter().for_each(unpack);
        } else {
            work.into_par_iter().for_each(unpack);
        }
        self.interleaved = nodes;
    }

    /// Writes `value(p)` spread with the weights of Eq. (18) at each particle's current position
    /// into `target` (one node value per allocated node, in the grid's layout), overwriting it:
    /// each slab zeroes its own planes before it spreads (in parallel, and into its cache,
    /// instead of a serial fill of the whole array before the call: issue #16), the planes
    /// outside every slab (the halo planes below, any above the shared top plane) are zeroed
    /// here.
    ///
    /// Slab `k` (cell planes `kS .. kS + S`) adds its particles, in storage order, to its own
    /// planes `kS .. kS + S` and to a private copy of plane `kS + S`, which it shares with the
    /// next slab; all slabs run at once, then each copy is added onto its plane. The last
    /// slab's shared plane is the top halo plane, which the caller folds: a node's value is
    /// therefore the sum over its own slab's particles plus one sum from the slab below,
    /// whether that slab is on this subdomain or the one below it.
    fn distribute<E: NodeValue>(
        &mut self,
        grid: &Grid,
        particles: &Particles,
        value: impl Fn(usize) -> E + Sync,
        target: &mut [E],
    ) {
        debug_assert_eq!(self.slab_order.len(), particles.len(), "bucket first");
        let level = self.level();
        let plane = grid.plane_len();
        let halo = grid.halo();
        let nz = grid.n()[2];
        let slabs = self.slab_start.len() - 1;
        // the private copies of the shared planes: one plane per slab but the last
        let shared = slabs - 1;
        // (each slab zeroes its own copy, in parallel: issue #16)
        let mut tops_buffer = std::mem::take(E::tops(self));
        tops_buffer.resize(shared * plane, E::default());
        let order = &self.slab_order;
        let starts = &self.slab_start;
        let map = StencilMap::new(grid);
        let mut tops = tops_buffer.chunks_mut(plane);
        // the disjoint plane ranges [kS, kS + S) (the last slab's up to the top halo plane)
        let mut pieces: Vec<(usize, usize, &mut [E], &mut [E])> = Vec::with_capacity(slabs);
        let (below, mut rest) = target.split_at_mut(halo * plane);
        below.fill(E::default());
        for k in 0..slabs {
            let lo = (k * SLAB + halo) * plane;
            let hi = if k + 1 == slabs {
                (nz + halo + 1) * plane
            } else {
                lo + SLAB * plane
            };
            let (mine, after) = rest.split_at_mut(hi - lo);
            rest = after;
            let top: &mut [E] = if k < shared {
                tops.next().expect("one private plane per shared plane")
            } else {
                &mut []
            };
            pieces.push((k, lo, mine, top));
        }
        rest.fill(E::default());
        let spread = |(k, lo, field, top): &mut (usize, usize, &mut [E], &mut [E])| {
            field.fill(E::default());
            top.fill(E::default());
            let slab = SlabSpread {
                map,
                particles,
                order: &order[starts[*k]..starts[*k + 1]],
                value: &value,
                lo: *lo,
            };
            // SAFETY: `level` is detected or checked against this CPU (`set_level`), as in
            // `FastParticles::advance`
            unsafe { spread_variants::run(level, &slab, field, top) };
        };
        let parallel = particles.len() >= PARALLEL_MIN_SPREADS;
        if parallel {
            pieces.par_iter_mut().for_each(spread);
        } else {
            pieces.iter_mut().for_each(spread);
        }
        // each private copy onto the first plane of the next slab (each plane by one task)
        let (fields, tops): (Vec<&mut [E]>, Vec<&mut [E]>) =
            pieces.into_iter().map(|(_, _, f, t)| (f, t)).unzip();
        let add = |(f, t): (&mut &mut [E], &&mut [E])| {
            for (f, t) in f[..plane].iter_mut().zip(t.iter()) {
                f.add(t);
            }
        };
        let (mut next, copies) = (
            fields.into_iter().skip(1).collect::<Vec<_>>(),
            &tops[..shared],
        );
        if parallel {
            next.par_iter_mut().zip(copies.par_iter()).for_each(add);
        } else {
            next.iter_mut().zip(copies.iter()).for_each(add);
        }
        *E::tops(self) = tops_buffer;
    }
}

#[cfg(test)]
mod tests;
