//! The fast particle path of the coupled step: the same operations as the reference loop
//! (`advance_reference` in `coupled_step.rs`), arranged for the cache and the thread pool.
//!
//! * Every `SORT_INTERVAL` steps the particles are reordered by cell (a stable sort of the
//!   cell index), so that consecutive particles sample neighbouring nodes.
//! * What the closures need from the fluid is packed per node, `[u*, ω, D_t u, φ_p, 0, 0]` (96
//!   bytes on a 32-byte boundary), so one stencil walk reads two cache lines per corner instead
//!   of ten arrays, as three 4-wide vectors with AVX2.
//! * Particles are advanced in fixed chunks on the thread pool; per-chunk sums are combined in
//!   chunk order. Within a chunk they go in batches of [`WIDTH`] in SIMD lanes: the closures,
//!   the integrator and the self-interaction correction ([`SelfInteraction::correct_at`]) are
//!   each one formula over one particle or a batch, with each particle's bits in any lane.
//! * Distribution to the grid runs by slabs of cell planes ([`super::slab_spreading`]).
//!
//! Chunks, slabs and orders are fixed independently of the number of threads, so results are
//! bit-identical for any thread count. They differ from the reference loop at round-off level
//! (the order of the sums that distribute the particles' forces differs).

use super::decomposition::{Faces, Halo};
use super::grid_ops::{pack_node_fields, packed_flat_mut, PackInputs, PackedNode, PACKED};
use super::mapping::{Stencil, StencilBatch, StencilMap};
use super::self_interaction::{Own, SelfInteraction};
use super::slab_spreading::Interleaved;
use crate::fluid::fast::SimdLevel;
use crate::fluid::simd::{prefetch, simd_variants, PREFETCH_AHEAD};
use crate::fluid::Grid;
use crate::memory::PlacedArray;
use crate::particles::lanes::{Lanes, Mask, Real, WIDTH};
use crate::particles::motion::FluidSample;
use crate::particles::store::wrap;
use crate::particles::{Integrator, ParticleModel, Particles};
use rayon::prelude::*;

/// Steps between two sorts of the particles by cell.
pub const SORT_INTERVAL: u64 = 64;
/// Particles per work chunk.
pub(super) const CHUNK: usize = 512;
/// Fewest particles for which a pass of a few ns per particle (bucketing them by slab) is
/// worth a parallel loop.
pub(crate) const PARALLEL_MIN_BUCKETING: usize = 32_768;

/// Work buffers of the fast path.
#[derive(Clone, Debug, Default)]
pub struct FastParticles {
    /// Instruction-set level of the chunk and spreading code, and of the step's grid passes
    /// (`step_passes.rs`, the mass source) on either path (`None`: the CPU's widest).
    pub(super) level: Option<SimdLevel>,
    pub(super) packed: Vec<PackedNode>,
    /// The positions at the step's end, wrapped into the box, written by the chunks and
    /// swapped into the particles by [`Self::move_particles`] once the step's spreading at the
    /// old positions is done (issue #16: no separate pass over the displacements).
    pub(super) x_next: Option<[PlacedArray; 3]>,
    /// Each particle's net weight per unit gravity of the step, `F_G = w g` (one value per
    /// particle where `F_G` took three and a transposition out of the lanes; `F_G` is formed
    /// from it, with the same bits, in [`Self::slab_sums`]).
    pub(super) weight: Vec<f64>,
    pub(super) slab_of: Vec<u32>,
    pub(super) slab_order: Vec<u32>,
    pub(super) slab_start: Vec<usize>,
    /// Each chunk's particles by slab, and each chunk's slab offsets (work of `bucket`).
    pub(super) bucket_local: Vec<u32>,
    pub(super) bucket_offsets: Vec<usize>,
    /// Each slab's private copy of the plane it shares with the next (see `distribute`).
    pub(super) tops: Vec<f64>,
    /// The same for a vector distribution.
    pub(super) vector_tops: Vec<Interleaved>,
    /// A vector distribution's target, `[x, y, z, 0]` per allocated node (each slab zeroes its
    /// planes as it starts).
    pub(super) interleaved: Vec<Interleaved>,
    /// On a slab of a decomposition: each particle's place in the one list of all ranks'
    /// particles, ascending in storage order (empty on a whole box).
    pub(super) keys: Vec<u64>,
}

/// Doubles per migrating particle: position, velocity, fluid force, id, order key.
const MIGRANT: usize = 11;

/// What the particle phase reads from the coupled system.
pub struct ParticleInputs<'a> {
    /// The grid.
    pub grid: &'a Grid,
    /// Particle physics.
    pub model: &'a ParticleModel,
    /// Integrator.
    pub integrator: Integrator,
    /// Self-interaction correction, if applied.
    pub correction: Option<&'a SelfInteraction>,
    /// Whether the back-coupling is divided by φ_l (for the correction's own force).
    pub volume_fraction_terms: bool,
}

/// One chunk's slices of the per-particle outputs of [`FastParticles::advance`].
struct ChunkOutputs<'a> {
    /// Index of the chunk's first particle.
    first: usize,
    /// The chunk's slices of the positions at the step's end.
    x_next: [&'a mut [f64]; 3],
    weight: &'a mut [f64],
    v: [&'a mut [f64]; 3],
    fluid_force: [&'a mut [f64]; 3],
}

/// Eq. (17) over the packed node values: each value's sum over the 8 corners, in corner order,
/// starting from zero, each term added with one rounding (`w.mul_add(v, sum)`: a fused
/// multiply-add, which issue #16 allows on the fast path; the C library's correctly rounded
/// `fma` where the CPU has none), for any instruction set.
#[inline(always)]
fn gather_scalar(packed: &[PackedNode], st: &Stencil) -> [f64; PACKED] {
    let mut acc = [0.0; PACKED];
    for corner in 0..8 {
        let node = &packed[st.idx[corner]].0;
        let w = st.w[corner];
        acc = std::array::from_fn(|q| w.mul_add(node[q], acc[q]));
    }
    acc
}

/// The distances in bytes of a stencil's corners from its base corner in the packed nodes
/// ([`StencilMap::offsets`] times the size of a [`PackedNode`]), and the last corner's offset
/// in nodes, which bounds them all (the offsets grow with the corner): the same for every
/// stencil of a map, so formed once per chunk.
#[derive(Clone, Copy, Debug)]
struct CornerBytes {
    bytes: [usize; 8],
    last: usize,
}

impl CornerBytes {
    fn new(map: &StencilMap) -> Self {
        let offsets = map.offsets();
        assert!(
            offsets.windows(2).all(|w| w[0] <= w[1]),
            "corner offsets grow"
        );
        Self {
            bytes: offsets.map(|o| o * std::mem::size_of::<PackedNode>()),
            last: offsets[7],
        }
    }
}

/// [`gather_scalar`] of particle `j` of a batch of stencils, as three 4-wide AVX2 vectors per
/// corner (issue #16): the same fused multiply-adds in the same order, so the same bits, in a
/// third of the instructions (left to itself the compiler splits the sums into ten scalar
/// chains); the corners and weights read from the batch rather than from a formed [`Stencil`],
/// and one test of the last corner for all eight (the offsets grow with the corner).
///
/// # Safety
/// The CPU supports AVX2 and FMA.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn gather_avx2(
    packed: &[PackedNode],
    b: &StencilBatch,
    j: usize,
    bytes: &CornerBytes,
) -> [f64; PACKED] {
    use std::arch::x86_64::{
        _mm256_fmadd_pd, _mm256_load_pd, _mm256_set1_pd, _mm256_setzero_pd, _mm256_store_pd,
    };
    let mut acc = [_mm256_setzero_pd(); 3];
    let first = b.first(j);
    // corner 7 is the last: first + last < len, without an overflow (the wrapped index of a
    // position outside the allocation is beyond any length); the test and the addresses below
    // read the same offsets, `bytes`, so the reads stay in bounds whatever the batch holds
    assert!(
        first < packed.len().saturating_sub(bytes.last),
        "a stencil corner outside the packed nodes"
    );
    // (the batch's stencils are of the same map: its offsets are these)
    debug_assert!((0..8).all(|c| bytes.bytes[c] == b.offset(c) * std::mem::size_of::<PackedNode>()));
    // the corners as the base corner's node plus each offset's distance in bytes, formed once
    // per chunk (issue #16: the compiler formed `(first + offset) · size` per corner, ~15
    // instructions per particle)
    let base = packed.as_ptr().wrapping_add(first);
    for corner in 0..8 {
        // SAFETY: the byte distance of corner c is offset(c)·size ≤ last·size, and
        // first + last < len (the assertion above), so the node lies in `packed`
        let node = unsafe { &*base.byte_add(bytes.bytes[corner]) };
        let w = _mm256_set1_pd(b.weight(corner, j));
        for (v, part) in acc.iter_mut().enumerate() {
            // SAFETY: `PackedNode` is 32-byte aligned and holds 3·4 doubles
            let values = unsafe { _mm256_load_pd(node.0.as_ptr().add(4 * v)) };
            *part = _mm256_fmadd_pd(w, values, *part);
        }
    }
    let mut out = PackedNode::default();
    for (v, part) in acc.into_iter().enumerate() {
        // SAFETY: as above
        unsafe { _mm256_store_pd(out.0.as_mut_ptr().add(4 * v), part) };
    }
    out.0
}

/// What particle `j` of a batch of stencils sees of the fluid: Eq. (17) over the packed node
/// values, before any self-interaction correction (applied to the whole batch). `AVX2`:
/// gather with [`gather_avx2`] (only where the CPU has it; the same bits).
#[inline(always)]
fn sample_particle<const AVX2: bool>(
    packed: &[PackedNode],
    stencils: &StencilBatch,
    j: usize,
    bytes: &CornerBytes,
) -> FluidSample {
    #[cfg(target_arch = "x86_64")]
    let acc = if AVX2 {
        // SAFETY: `AVX2` is set only in the variants compiled for, and run on, CPUs with AVX2
        // and FMA
        unsafe { gather_avx2(packed, stencils, j, bytes) }
    } else {
        gather_scalar(packed, &stencils.get(j))
    };
    #[cfg(not(target_arch = "x86_64"))]
    let acc = gather_scalar(packed, &stencils.get(j));
    FluidSample {
        u: [acc[0], acc[1], acc[2]],
        omega: [acc[3], acc[4], acc[5]],
        accel: [acc[6], acc[7], acc[8]],
        phi: acc[9],
    }
}

/// Samples and advances one chunk, [`WIDTH`] particles at a time in SIMD lanes (the last
/// batch is padded with copies of its last particle, whose results are dropped). Returns the
/// chunk's first particle with a non-finite velocity, if any (the step's sums are formed by
/// slab afterwards, [`FastParticles::slab_sums`]).
#[inline(always)]
fn advance_chunk<const AVX2: bool>(
    inp: &ParticleInputs,
    packed: &[PackedNode],
    x: &[PlacedArray; 3],
    out: ChunkOutputs,
    volume: f64,
    dt: f64,
) -> Option<usize> {
    let ChunkOutputs {
        first,
        x_next,
        weight,
        v,
        fluid_force: f,
    } = out;
    let mut non_finite = None;
    let len = weight.len();
    let map = StencilMap::new(inp.grid);
    let bytes = CornerBytes::new(&map);
    let box_length = inp.grid.global().map(|n| n as f64);
    // the chunk's positions, and every per-particle slice cut to the chunk's length where the
    // batches index them (one bounds check each per chunk instead of per particle)
    let pos: [&[f64]; 3] = x.each_ref().map(|c| &c[first..first + len]);
    let mut f = f.map(|c| &mut c[..len]);
    let mut v = v.map(|c| &mut c[..len]);
    let mut x_next = x_next.map(|c| &mut c[..len]);
    // the particle streams the batches read and write: the positions, velocities, forces, new
    // positions and weights (addresses only, formed once per chunk: issue #16, an iterator
    // chain over the slices cost ~20 instructions per particle)
    let mut streams = [std::ptr::null::<f64>(); 13];
    let slices = pos
        .iter()
        .copied()
        .chain(v.iter().chain(&f).chain(&x_next).map(|c| &**c));
    for (s, c) in streams.iter_mut().zip(slices.chain([&weight[..]])) {
        *s = c.as_ptr();
    }
    for batch in (0..len).step_by(WIDTH) {
        let filled = (len - batch).min(WIDTH);
        // each stream asked for `PREFETCH_AHEAD` values ahead, once per cache line (a batch's
        // [`WIDTH`] values): with the packed nodes' walk ~14 streams, as the fluid kernel's 18
        // that needed the hint (issue #16: particle phase 0.91× at 1 thread, 0.97× at 2,
        // alternated builds)
        let ahead = batch + PREFETCH_AHEAD;
        for c in streams {
            prefetch(c.wrapping_add(ahead));
        }
        let mut sample = FluidSample::<Lanes>::default();
        let mut weights = [Lanes::default(); 8];
        // the batch's positions and velocities as whole vectors (one bounds test each)
        let x = [
            batch_lanes(pos[0], batch),
            batch_lanes(pos[1], batch),
            batch_lanes(pos[2], batch),
        ];
        let v0 = [
            batch_lanes(v[0], batch),
            batch_lanes(v[1], batch),
            batch_lanes(v[2], batch),
        ];
        // the batch's stencils at once, each with the bits of its own (a partial batch's
        // padding lanes repeat its last particle)
        let stencils = map.stencils([x[0].0, x[1].0, x[2].0]);
        // (the weights, a batch's lanes per corner, only where the correction reads them)
        if inp.correction.is_some() {
            for (k, corner) in weights.iter_mut().enumerate() {
                *corner = Lanes(stencils.weights(k));
            }
        }
        for lane in 0..WIDTH {
            let one = sample_particle::<AVX2>(packed, &stencils, lane, &bytes);
            for a in 0..3 {
                sample.u[a].0[lane] = one.u[a];
                sample.omega[a].0[lane] = one.omega[a];
                sample.accel[a].0[lane] = one.accel[a];
            }
            sample.phi.0[lane] = one.phi;
        }
        if let Some(si) = inp.correction {
            // in lanes: each particle's own correction, bit for bit (issue #16: per particle
            // it was a third of a corrected step's instructions); its last force read only here
            let own = Own {
                w: &weights,
                s: [x[0], x[1]],
                given: [
                    batch_lanes(f[0], batch),
                    batch_lanes(f[1], batch),
                    batch_lanes(f[2], batch),
                ],
            };
            si.correct_at(own, inp.volume_fraction_terms, volume, &mut sample);
        }
        let step = inp.model.advance(inp.integrator, v0, &sample, dt);
        // the force on the fluid, −I/Δt, lane by lane in one division per component
        let to_fluid = step.impulse.map(|c| -c / dt);
        let finite = step.v[0].is_finite() & step.v[1].is_finite() & step.v[2].is_finite();
        // (one whole-mask test per batch; the lanes are searched only where one failed)
        if non_finite.is_none() && !finite.all() {
            non_finite = (0..filled)
                .find(|&lane| !finite.lane(lane))
                .map(|lane| first + batch + lane);
        }
        // a whole batch with its count known to the compiler (whole-register stores), the
        // chunk's last one with its own
        let outputs = BatchOutputs {
            v: &mut v,
            f: &mut f,
            x_next: &mut x_next,
            weight: &mut weight[..],
            x,
            box_length,
        };
        if filled == WIDTH {
            store_batch(outputs, &step, &to_fluid, batch, WIDTH);
        } else {
            store_batch(outputs, &step, &to_fluid, batch, filled);
        }
    }
    non_finite
}

/// A batch's values of a per-particle slice of the chunk, `c[batch + lane]`, the last
/// particle's repeated in a partial batch's padding.
#[inline(always)]
fn batch_lanes(c: &[f64], batch: usize) -> Lanes {
    // a whole batch as one vector load; the chunk's partial last batch out of line (issue #16:
    // with both forms inline the compiler merged them into eight scalar loads and stores per
    // slice and batch, reassembled into a vector later, ~18 instructions per particle)
    match c.get(batch..batch + WIDTH).map(<&[f64; WIDTH]>::try_from) {
        Some(Ok(whole)) => Lanes(*whole),
        _ => padded_lanes(c, batch),
    }
}

/// [`batch_lanes`] of a partial batch: the lanes past the slice's end repeat its last value.
#[cold]
#[inline(never)]
fn padded_lanes(c: &[f64], batch: usize) -> Lanes {
    let mut out = Lanes::default();
    for (lane, v) in out.0.iter_mut().enumerate() {
        *v = c[(batch + lane).min(c.len() - 1)];
    }
    out
}

/// The per-particle outputs of a chunk and what their positions are formed from: the batch's
/// positions `x` (in lanes, as the batch read them) and the box.
struct BatchOutputs<'c, 'o> {
    v: &'c mut [&'o mut [f64]; 3],
    f: &'c mut [&'o mut [f64]; 3],
    x_next: &'c mut [&'o mut [f64]; 3],
    weight: &'c mut [f64],
    x: [Lanes; 3],
    box_length: [f64; 3],
}

/// Stores the first `filled` lanes of a batch's step at particles `batch..batch + filled` of
/// the chunk.
#[inline(always)]
fn store_batch(
    out: BatchOutputs,
    step: &crate::particles::motion::Step<Lanes>,
    to_fluid: &[Lanes; 3],
    batch: usize,
    filled: usize,
) {
    let at = batch..batch + filled;
    for a in 0..3 {
        out.v[a][at.clone()].copy_from_slice(&step.v[a].0[..filled]);
        out.f[a][at.clone()].copy_from_slice(&to_fluid[a].0[..filled]);
        let moved = out.x[a] + step.dx[a];
        let l = out.box_length[a];
        // within the box in every lane (the usual case): `wrap` is the identity there
        // (`0 ≤ x < l` as two lane comparisons and one whole-mask test, where a test that
        // stops at the first failing lane compiled to ~20 scalar instructions per particle;
        // issue #16)
        let inside = Lanes::splat(0.0).cmp_le(moved) & moved.cmp_lt(Lanes::splat(l));
        let (moved, x_next) = (moved.0, &mut out.x_next[a][at.clone()]);
        if inside.all() {
            x_next.copy_from_slice(&moved[..filled]);
        } else {
            for (x, &m) in x_next.iter_mut().zip(&moved) {
                *x = wrap(m, l);
            }
        }
    }
    out.weight[at].copy_from_slice(&step.weight.0[..filled]);
}

simd_variants! {
    /// [`advance_chunk`] compiled for each instruction-set level. The lanes give the same bits
    /// at every level (no product and sum are fused), so this only chooses the register width.
    chunk_variants ['a, 'b] (
        inp: &'a ParticleInputs<'a>,
        packed: &'a [PackedNode],
        x: &'a [PlacedArray; 3],
        out: ChunkOutputs<'b>,
        volume: f64,
        dt: f64,
    ) -> Option<usize> {
        baseline: advance_chunk::<false>(inp, packed, x, out, volume, dt),
        avx2: advance_chunk::<true>(inp, packed, x, out, volume, dt),
        avx512: advance_chunk::<true>(inp, packed, x, out, volume, dt),
    }
}

impl FastParticles {
    /// Bytes of heap memory held: `(per-node buffers, per-particle buffers)`.
    pub fn heap_bytes(&self) -> (usize, usize) {
        let grid = self.packed.capacity() * std::mem::size_of::<PackedNode>()
            + self.tops.capacity() * 8
            + (self.vector_tops.capacity() + self.interleaved.capacity())
                * std::mem::size_of::<Interleaved>()
            + self.slab_start.capacity() * std::mem::size_of::<usize>();
        let next = self.x_next.iter().flatten().map(|c| c.heap_bytes());
        let particles = next.sum::<usize>()
            + self.weight.capacity() * 8
            + self.keys.capacity() * 8
            + (self.slab_order.capacity() + self.slab_of.capacity() + self.bucket_local.capacity())
                * std::mem::size_of::<u32>()
            + self.bucket_offsets.capacity() * std::mem::size_of::<usize>();
        (grid, particles)
    }

    /// The instruction-set level the particle code runs at.
    pub fn level(&self) -> SimdLevel {
        self.level.unwrap_or_else(SimdLevel::detect)
    }

    /// Runs the particle code and the step's grid passes at `level` (one this CPU supports;
    /// otherwise the baseline). The lanes, the spreading and the passes fuse no product and
    /// sum, so every level gives the same bits: `determinism/simd` compares them.
    pub fn set_level(&mut self, level: SimdLevel) {
        self.level = Some(level.supported_or_baseline());
    }

    /// Sorts the particles by cell if `time` is a multiple of [`SORT_INTERVAL`]: a stable sort
    /// of the cell index, ties in the order of the last sort (the storage order on a whole box;
    /// on a slab the order keys, which number the particles of all ranks as one list).
    pub fn maybe_sort(&mut self, grid: &Grid, particles: &mut Particles, time: u64, halo: &Halo) {
        if time % SORT_INTERVAL != 0 {
            return;
        }
        let n = grid.n();
        let origin = grid.origin();
        // positions lie in [0, L): truncation is the floor
        let key = |p: usize| {
            let c: [usize; 3] = std::array::from_fn(|a| {
                ((particles.x[a][p] - origin[a] as f64) as usize).min(n[a] - 1)
            });
            ((c[2] * n[1] + c[1]) * n[0] + c[0]) as u64
        };
        let before = |p: usize| self.keys.get(p).copied().unwrap_or(p as u64);
        // (cell, order before) is unique: sorting it is the stable sort by cell, in any
        // number of threads (on the pool: issue #16)
        let mut keyed: Vec<(u64, u32)> = (0..particles.len())
            .into_par_iter()
            .map(|p| ((key(p) << 32) | before(p), p as u32))
            .collect();
        keyed.par_sort_unstable();
        let order: Vec<u32> = keyed.par_iter().map(|&(_, p)| p).collect();
        if order.par_iter().enumerate().any(|(k, &p)| k as u32 != p) {
            particles.permute(&order);
        }
        if let Some(comm) = &halo.comm {
            // the slabs' cells follow each other in rank order: the particles of the ranks
            // below come first in the one list
            let counts = halo.all_gather(&[particles.len() as f64]);
            let offset: f64 = counts[..comm.rank()].iter().sum();
            self.keys = (0..particles.len() as u64)
                .map(|k| offset as u64 + k)
                .collect();
        }
    }

    /// Gives the particles of a slab their order keys: their places in the one list of all
    /// ranks' particles (ascending in storage order).
    pub fn set_order_keys(&mut self, keys: Vec<u64>) {
        debug_assert!(keys.windows(2).all(|w| w[0] < w[1]));
        self.keys = keys;
    }

    /// The order keys of a slab's particles (empty on a whole box, where the storage order
    /// is the order).
    pub fn order_keys(&self) -> &[u64] {
        &self.keys
    }

    /// Sends the particles that left this slab to the neighbour that now holds them and
    /// merges those that arrived, in order of their keys (so that the storage order stays
    /// the order of the one list). Nothing to do on a whole box.
    ///
    /// # Errors
    /// If a particle moved beyond a neighbour's slab in one step.
    pub fn migrate(
        &mut self,
        grid: &Grid,
        particles: &mut Particles,
        halo: &Halo,
    ) -> Result<(), String> {
        let Some(comm) = &halo.comm else {
            return Ok(());
        };
        let (z0, z1) = (
            grid.origin()[2] as f64,
            (grid.origin()[2] + grid.n()[2]) as f64,
        );
        let (rank, size) = (comm.rank(), comm.size());
        let below = (rank + size - 1) % size;
        let above = (rank + 1) % size;
        let owner = |z: f64| halo.bounds.partition_point(|&b| b as f64 <= z) - 1;
        let mut to_below = Vec::new();
        let mut to_above = Vec::new();
        let mut stay = Vec::with_capacity(particles.len());
        let mut jumped = None;
        for p in 0..particles.len() {
            let z = particles.x[2][p];
            if (z0..z1).contains(&z) {
                stay.push(p);
                continue;
            }
            let dest = owner(z);
            let out = if dest == below {
                &mut to_below
            } else if dest == above {
                &mut to_above
            } else {
                jumped.get_or_insert(format!(
                    "particle {} moved from the slab of rank {rank} to that of rank {dest} in one step (the slabs are too thin for its speed)",
                    particles.id[p]
                ));
                continue;
            };
            for a in 0..3 {
                out.push(particles.x[a][p]);
            }
            for a in 0..3 {
                out.push(particles.v[a][p]);
            }
            for a in 0..3 {
                out.push(particles.fluid_force[a][p]);
            }
            out.push(particles.id[p] as f64);
            out.push(self.keys[p] as f64);
        }
        let (from_below, from_above) = halo.shift(&to_below, &to_above);
        // every rank stops if one cannot hand a particle on (the next exchange would wait)
        let stops = halo.all_gather(&[if jumped.is_some() { 1.0 } else { 0.0 }]);
        if let Some(r) = stops.iter().position(|&f| f != 0.0) {
            return Err(jumped.unwrap_or_else(|| {
                format!("a particle of rank {r}'s slab moved beyond a neighbouring slab in one step (the slabs are too thin for its speed)")
            }));
        }
        if stay.len() == particles.len() && from_below.is_empty() && from_above.is_empty() {
            return Ok(());
        }
        // merge the staying particles (ascending keys) with the arrivals by key
        let mut arrived: Vec<&[f64]> = from_below
            .chunks_exact(MIGRANT)
            .chain(from_above.chunks_exact(MIGRANT))
            .collect();
        arrived.sort_unstable_by_key(|m| m[10] as u64);
        let n = stay.len() + arrived.len();
        let mut next = Particles::at_rest(&vec![[0.0; 3]; n], grid.global().map(|g| g as f64));
        let mut keys = Vec::with_capacity(n);
        let (mut i, mut j) = (0, 0);
        for k in 0..n {
            let take_stay = j == arrived.len()
                || (i < stay.len() && self.keys[stay[i]] < arrived[j][10] as u64);
            if take_stay {
                let p = stay[i];
                for a in 0..3 {
                    next.x[a][k] = particles.x[a][p];
                    next.v[a][k] = particles.v[a][p];
                    next.fluid_force[a][k] = particles.fluid_force[a][p];
                }
                next.id[k] = particles.id[p];
                keys.push(self.keys[p]);
                i += 1;
            } else {
                let m = arrived[j];
                for a in 0..3 {
                    next.x[a][k] = m[a];
                    next.v[a][k] = m[3 + a];
                    next.fluid_force[a][k] = m[6 + a];
                }
                next.id[k] = m[9] as u32;
                keys.push(m[10] as u64);
                j += 1;
            }
        }
        *particles = next;
        self.keys = keys;
        Ok(())
    }

    /// Packs `[u*, ω, D_t u, φ_p]` per allocated node, computing ω and D_t u on the way
    /// ([`pack_node_fields`]); [`Self::advance`] samples from it.
    pub fn pack(&mut self, grid: &Grid, inputs: &PackInputs, halo: &Halo) {
        pack_node_fields(grid, inputs, self.level(), &mut self.packed);
        // a particle's stencil reads its cell's planes z and z + 1: on a slab the top halo
        // plane only
        halo.fill_wide(
            grid,
            PACKED,
            &mut [packed_flat_mut(&mut self.packed)],
            Faces::Top,
        );
    }

    /// Replaces the vorticity of the packed node values by `omega` at every allocated node
    /// (its halo filled, as the packed values' own).
    pub fn overwrite_vorticity(&mut self, omega: &crate::fluid::VectorField) {
        for (i, node) in self.packed.iter_mut().enumerate() {
            for a in 0..3 {
                node.0[3 + a] = omega.comp[a][i];
            }
        }
    }

    /// Samples, advances and stores every particle's new velocity, its end-of-step position
    /// (kept here until [`Self::move_particles`]) and the force it gives the fluid; the
    /// positions are not yet moved. Returns the first particle with a non-finite velocity, if
    /// any (the step's sums: [`Self::slab_sums`]).
    pub fn advance(
        &mut self,
        inp: &ParticleInputs,
        particles: &mut Particles,
        dt: f64,
    ) -> Option<usize> {
        let n = particles.len();
        if self.x_next.as_ref().is_none_or(|x| x[0].len() != n) {
            self.x_next = Some([0; 3].map(|_| PlacedArray::new(n, 0.0)));
        }
        self.weight.resize(n, 0.0);
        let packed = &self.packed;
        let volume = inp.model.sphere.volume();
        let level = self.level();
        let x = &particles.x;
        let [v0, v1, v2] = &mut particles.v;
        let [f0, f1, f2] = &mut particles.fluid_force;
        let [n0, n1, n2] = self.x_next.as_mut().expect("allocated above");
        let work: Vec<_> = n0
            .chunks_mut(CHUNK)
            .zip(n1.chunks_mut(CHUNK))
            .zip(n2.chunks_mut(CHUNK))
            .zip(self.weight.chunks_mut(CHUNK))
            .zip(
                v0.chunks_mut(CHUNK)
                    .zip(v1.chunks_mut(CHUNK))
                    .zip(v2.chunks_mut(CHUNK)),
            )
            .zip(
                f0.chunks_mut(CHUNK)
                    .zip(f1.chunks_mut(CHUNK))
                    .zip(f2.chunks_mut(CHUNK)),
            )
            .enumerate()
            .collect();
        let non_finite: Vec<Option<usize>> = work
            .into_par_iter()
            .map(
                |(c, (((((n0, n1), n2), weight), ((v0, v1), v2)), ((f0, f1), f2)))| {
                    let chunk = ChunkOutputs {
                        first: c * CHUNK,
                        x_next: [n0, n1, n2],
                        weight,
                        v: [v0, v1, v2],
                        fluid_force: [f0, f1, f2],
                    };
                    // SAFETY: `level` is detected or checked against this CPU (`set_level`)
                    unsafe { chunk_variants::run(level, inp, packed, x, chunk, volume, dt) }
                },
            )
            .collect();
        non_finite.into_iter().flatten().next()
    }

    /// Moves the particles to the positions at the step's end that [`Self::advance`] wrote
    /// (their arrays swapped in; the old positions are the next step's work space).
    ///
    /// # Panics
    /// If no [`Self::advance`] for these particles came before.
    pub fn move_particles(&mut self, particles: &mut Particles) {
        let next = self
            .x_next
            .as_mut()
            .filter(|x| x[0].len() == particles.len())
            .expect("advance wrote the positions of these particles");
        for (x, n) in particles.x.iter_mut().zip(next.iter_mut()) {
            std::mem::swap(x, n);
        }
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::*;
    use crate::coupling::mapping::stencil;

    /// A whole batch's lanes are the slice's values; a partial batch's (the chunk's last)
    /// repeat its last value in the padding, which is what every lane of a chunk's last batch
    /// then computes with (its results dropped).
    #[test]
    fn batch_lanes_pad_a_partial_batch_with_its_last_value() {
        let c: Vec<f64> = (0..2 * WIDTH + 3).map(|i| 0.5 + i as f64).collect();
        assert_eq!(batch_lanes(&c, WIDTH).0[..], c[WIDTH..2 * WIDTH]);
        let last = batch_lanes(&c, 2 * WIDTH).0;
        assert_eq!(last[..3], c[2 * WIDTH..]);
        assert!(last[3..].iter().all(|&v| v == c[c.len() - 1]));
    }

    /// The AVX2 stencil walk gives the scalar walk's bits for every packed value (issue #16:
    /// the same fused multiply-adds in the same order), on values of mixed signs and
    /// magnitudes and stencils with zero weights.
    #[test]
    fn vector_gather_equals_the_scalar_gather_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        {
            if !(std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma"))
            {
                return;
            }
            let grid = Grid::periodic_box([5, 4, 6]);
            let packed: Vec<PackedNode> = (0..grid.len())
                .map(|i| {
                    PackedNode(std::array::from_fn(|q| {
                        let t = (i * PACKED + q) as f64;
                        (t * 0.731).sin() * 10f64.powi((q as i32 % 7) - 3)
                    }))
                })
                .collect();
            let positions = [
                [0.0, 0.0, 0.0],
                [4.999, 3.5, 5.25],
                [2.0, 1.0, 3.0],
                [1.3, 2.7, 0.123_456_789],
                [3.75, 0.001, 4.5],
                [0.5, 3.999, 2.25],
                [4.0, 2.0, 0.0],
                [2.6, 1.4, 5.9],
            ];
            let map = StencilMap::new(&grid);
            let batch = map.stencils(std::array::from_fn(|a| {
                std::array::from_fn(|j| positions[j][a])
            }));
            let bytes = CornerBytes::new(&map);
            for (j, x) in positions.into_iter().enumerate() {
                let scalar = gather_scalar(&packed, &stencil(&grid, x));
                // SAFETY: AVX2 and FMA were detected above
                let vector = unsafe { gather_avx2(&packed, &batch, j, &bytes) };
                assert_eq!(
                    scalar.map(f64::to_bits),
                    vector.map(f64::to_bits),
                    "at {x:?}"
                );
            }
        }
    }
}
