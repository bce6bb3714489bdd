//! Decomposition of the periodic box into slabs along z, one per rank, and the halo
//! operations of one slab (the paper's box is periodic in x, y and z; only z is split).
//!
//! Rank `r` holds the z-planes `z0(r) .. z0(r + 1)` ([`slab_bounds`]); every boundary is an
//! even plane, so the spreading slabs of two cell planes ([`super::fast_particles`]) are the
//! same slabs on every rank count. The ranks talk through a [`Communicator`]: neighbours on
//! the periodic ring exchange planes and particles, and every rank gathers the partial sums of
//! all, in rank order, so that each sum is formed in the same order whatever the rank count.

use crate::fluid::layout::Layout;
use crate::fluid::Grid;
use crate::lattice::{C, Q};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// The ranks of a decomposed run as seen by one of them. Every rank makes the same calls in
/// the same order (they are collective).
pub trait Communicator: Send + Sync + std::fmt::Debug {
    /// This rank, `0 .. size`.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Sends `to_below` to the rank below and `to_above` to the rank above (on the periodic
    /// ring of ranks) and returns `(from_below, from_above)`: what the rank below sent up and
    /// what the rank above sent down. Lengths may differ between ranks.
    fn shift(&self, to_below: &[f64], to_above: &[f64]) -> (Vec<f64>, Vec<f64>);
    /// Every rank's `local`, concatenated in rank order, on every rank.
    fn all_gather(&self, local: &[f64]) -> Vec<f64>;
}

/// The first z-plane of every rank's slab and, last, the number of planes: `size + 1` values.
/// The planes are shared as evenly as whole pairs of planes allow (every boundary even).
///
/// # Errors
/// If a rank would hold fewer than two planes.
pub fn slab_bounds(nz: usize, size: usize) -> Result<Vec<usize>, String> {
    if size == 0 || nz < 2 * size {
        return Err(format!(
            "{nz} z-planes cannot be shared by {size} ranks (each needs at least 2)"
        ));
    }
    let pairs = nz / 2;
    let mut bounds: Vec<usize> = (0..size).map(|r| 2 * (r * pairs / size)).collect();
    bounds.push(nz);
    Ok(bounds)
}

/// The grid of rank `rank`'s slab of a periodic box of `global` nodes.
pub fn slab_grid(global: [usize; 3], size: usize, rank: usize) -> Result<Grid, String> {
    let b = slab_bounds(global[2], size)?;
    Ok(if size == 1 {
        Grid::periodic_box(global)
    } else {
        Grid::z_slab(global, b[rank], b[rank + 1] - b[rank])
    })
}

/// The halo operations of one (sub)domain: for a whole box from itself, for a slab from its
/// neighbours through the communicator.
#[derive(Clone, Debug)]
pub struct Halo {
    /// `(halo, image)` pairs of the x and y halo of the interior planes, plane by plane
    /// ([`Grid::xy_halo_pairs`]), for fills and folds.
    pub xy_pairs: Vec<(usize, usize)>,
    /// The other ranks, for a slab.
    pub comm: Option<Arc<dyn Communicator>>,
    /// The first z-plane of every rank's slab, then the number of planes ([`slab_bounds`]).
    pub bounds: Vec<usize>,
    /// Nanoseconds spent in the communicator's calls.
    waited: Arc<AtomicU64>,
    /// Doubles sent through the communicator.
    sent: Arc<AtomicU64>,
}

impl Halo {
    /// The halo of `grid`: a slab of a z-decomposition needs `comm`.
    ///
    /// # Panics
    /// If `grid` is a slab and `comm` is `None`, or the other way round.
    pub fn new(grid: &Grid, comm: Option<Arc<dyn Communicator>>) -> Self {
        assert_eq!(
            grid.splits_z(),
            comm.is_some(),
            "a slab of a z-decomposition, and only one, needs a communicator"
        );
        let xy_pairs = grid.xy_halo_pairs();
        let bounds = match &comm {
            Some(c) => slab_bounds(grid.global()[2], c.size()).expect("the grid is a slab"),
            None => vec![0, grid.n()[2]],
        };
        Self {
            xy_pairs,
            comm,
            bounds,
            waited: Arc::default(),
            sent: Arc::default(),
        }
    }

    /// Seconds spent exchanging with the other ranks so far.
    pub fn communication_seconds(&self) -> f64 {
        self.waited.load(Ordering::Relaxed) as f64 * 1e-9
    }

    /// Doubles sent to other ranks so far (an all-gather counts its share once per other rank).
    pub fn doubles_sent(&self) -> u64 {
        self.sent.load(Ordering::Relaxed)
    }

    /// [`Communicator::shift`], timed.
    ///
    /// # Panics
    /// On a whole box (there is no other rank).
    pub fn shift(&self, to_below: &[f64], to_above: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let comm = self.comm.as_ref().expect("a slab's halo");
        let start = Instant::now();
        let out = comm.shift(to_below, to_above);
        self.count(start);
        self.sent
            .fetch_add((to_below.len() + to_above.len()) as u64, Ordering::Relaxed);
        out
    }

    /// [`Communicator::all_gather`], timed.
    ///
    /// # Panics
    /// On a whole box (there is no other rank).
    pub fn all_gather(&self, local: &[f64]) -> Vec<f64> {
        let comm = self.comm.as_ref().expect("a slab's halo");
        let start = Instant::now();
        let out = comm.all_gather(local);
        self.count(start);
        self.sent
            .fetch_add((local.len() * (comm.size() - 1)) as u64, Ordering::Relaxed);
        out
    }

    fn count(&self, start: Instant) {
        self.waited
            .fetch_add(start.elapsed().as_nanos() as u64, Ordering::Relaxed);
    }

    /// Bytes of heap memory held.
    pub fn heap_bytes(&self) -> usize {
        self.xy_pairs.capacity() * std::mem::size_of::<(usize, usize)>()
    }

    /// Fills the halo of each of `fields` with the periodic images of the interior (a slab's
    /// z-halo planes with its neighbours' boundary planes, x and y halo included).
    pub fn fill(&self, grid: &Grid, fields: &mut [&mut [f64]]) {
        self.fill_wide(grid, 1, fields, Faces::Both);
    }

    /// [`Self::fill`] for fields of `width` values per node, on a slab only the z-halo planes
    /// `faces`: the x and y halo plane by plane on the thread pool, then on a whole box the
    /// z-halo planes as copies of whole planes (the values of a node-by-node copy with
    /// [`Grid::periodic_halo_pairs`]: `super::halo_planes`), on a slab from the neighbours.
    pub fn fill_wide(&self, grid: &Grid, width: usize, fields: &mut [&mut [f64]], faces: Faces) {
        self.fill_local(grid, width, fields);
        self.fill_planes(grid, width, fields, faces);
    }

    /// The part of [`Self::fill_wide`] that needs no other rank: the x and y halo of the
    /// interior planes and, on a whole box, the z-halo planes.
    pub fn fill_local(&self, grid: &Grid, width: usize, fields: &mut [&mut [f64]]) {
        super::halo_planes::fill_xy(grid, &self.xy_pairs, width, fields);
        if self.comm.is_none() {
            super::halo_planes::copy_z_halo(grid, width, fields);
        }
    }

    /// On a slab, fills the z-halo planes (`faces`) of each of `fields` (`width` values per
    /// node, x and y halo included) with the neighbours' boundary planes; nothing on a whole
    /// box ([`Self::fill_local`] does it).
    pub fn fill_planes(&self, grid: &Grid, width: usize, fields: &mut [&mut [f64]], faces: Faces) {
        if self.comm.is_none() {
            return;
        }
        let [bottom, top, below, above] =
            plane_ranges(grid).map(|r| r.start * width..r.end * width);
        let send = |r: &std::ops::Range<usize>| -> Vec<f64> {
            fields
                .iter()
                .flat_map(|f| f[r.clone()].iter().copied())
                .collect()
        };
        // the top halo plane holds the bottom plane of the slab above, sent down
        let up = match faces {
            Faces::Both => send(&top),
            Faces::Top => Vec::new(),
        };
        let (from_below, from_above) = self.shift(&send(&bottom), &up);
        let len = grid.plane_len() * width;
        for (k, f) in fields.iter_mut().enumerate() {
            f[above.clone()].copy_from_slice(&from_above[k * len..(k + 1) * len]);
            if faces == Faces::Both {
                f[below.clone()].copy_from_slice(&from_below[k * len..(k + 1) * len]);
            }
        }
    }

    /// Adds every halo value of each of `fields` (spread by particles) onto the interior node
    /// it images and clears the halo: first the top z-halo plane as a whole plane (its x and y
    /// halo included) onto the first plane of the slab above — on a whole box its own first
    /// plane — then the x and y halo of the interior planes. The same sums in the same order
    /// for any decomposition. The bottom halo plane receives nothing: a particle's stencil
    /// starts at its own cell, at or above the slab's first plane.
    pub fn fold(&self, grid: &Grid, fields: &mut [&mut [f64]]) {
        let [bottom, _, below, above] = plane_ranges(grid);
        let plane = grid.plane_len();
        debug_assert!(fields
            .iter()
            .all(|f| f[below.clone()].iter().all(|&v| v == 0.0)));
        let up: Vec<f64> = fields
            .iter()
            .flat_map(|f| f[above.clone()].iter().copied())
            .collect();
        let from_below = match &self.comm {
            Some(_) => self.shift(&[], &up).0,
            // a whole box is its own neighbour
            None => up,
        };
        for (k, f) in fields.iter_mut().enumerate() {
            f[above.clone()].fill(0.0);
            for (v, add) in f[bottom.clone()]
                .iter_mut()
                .zip(&from_below[k * plane..(k + 1) * plane])
            {
                *v += *add;
            }
        }
        // the x and y halo plane by plane on the pool (the serial loop's sums: `halo_planes`)
        super::halo_planes::fold_xy(grid, &self.xy_pairs, fields);
    }

    /// The sum over all ranks of per-plane (or per-slab) partial sums, added in order of the
    /// planes of the whole domain: `((p₀ + p₁) + p₂) + …`, the same bits on any rank count.
    pub fn ordered_total<const K: usize>(&self, partials: &[[f64; K]]) -> [f64; K] {
        let mut total = [0.0; K];
        let mut add = |p: &[f64]| {
            for k in 0..K {
                total[k] += p[k];
            }
        };
        match &self.comm {
            None => partials.iter().for_each(|p| add(p)),
            Some(_) => self
                .all_gather(partials.as_flattened())
                .chunks_exact(K)
                .for_each(add),
        }
        total
    }
}

impl Halo {
    /// After a fluid step on a slab, the populations that cross its z faces (the fast
    /// kernel's AA pattern, [`crate::fluid::layout`]): after a step that leaves them swapped,
    /// the halo planes receive the neighbours' boundary planes in the slots the next step and
    /// the arriving moments read there (`c_z = −1` below, `c_z = +1` above); after a step
    /// that leaves them natural, the slots the nodes wrote into the halo planes go back to the
    /// neighbours, whose boundary nodes they arrive at. Nothing to do on a whole box.
    pub fn exchange_populations(&self, lattice: &mut crate::fluid::FluidLattice) {
        if self.comm.is_none() {
            return;
        }
        let grid = lattice.grid().clone();
        let [bottom, top, below, above] = plane_ranges(&grid);
        let plane = grid.plane_len();
        let down: Vec<usize> = (0..Q).filter(|&i| C[i][2] == -1).collect();
        let up: Vec<usize> = (0..Q).filter(|&i| C[i][2] == 1).collect();
        let swapped = lattice.layout() == Layout::Swapped;
        let mut dirs = lattice.pops.dirs_mut();
        let gather = |dirs: &[&mut [f64]; Q], slots: &[usize], r: &std::ops::Range<usize>| {
            slots
                .iter()
                .flat_map(|&i| dirs[i][r.clone()].iter().copied())
                .collect::<Vec<f64>>()
        };
        let scatter =
            |dirs: &mut [&mut [f64]; Q], slots: &[usize], r: &std::ops::Range<usize>, v: &[f64]| {
                for (k, &i) in slots.iter().enumerate() {
                    dirs[i][r.clone()].copy_from_slice(&v[k * plane..(k + 1) * plane]);
                }
            };
        if swapped {
            // the boundary planes' leaving populations, read across the faces
            let (from_below, from_above) =
                self.shift(&gather(&dirs, &up, &bottom), &gather(&dirs, &down, &top));
            scatter(&mut dirs, &down, &below, &from_below);
            scatter(&mut dirs, &up, &above, &from_above);
        } else {
            // what the boundary nodes wrote into the halo planes belongs to the neighbours
            let (from_below, from_above) =
                self.shift(&gather(&dirs, &down, &below), &gather(&dirs, &up, &above));
            scatter(&mut dirs, &up, &bottom, &from_below);
            scatter(&mut dirs, &down, &top, &from_above);
        }
    }
}

/// Which z-halo planes [`Halo::fill_planes`] fills.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Faces {
    /// Both.
    Both,
    /// The top one only (all that a particle's stencil reads beyond its slab).
    Top,
}

/// Allocated index ranges of the planes: `[first interior, last interior, bottom halo, top
/// halo]`.
fn plane_ranges(grid: &Grid) -> [std::ops::Range<usize>; 4] {
    let plane = grid.plane_len();
    let (h, nz) = (grid.halo(), grid.n()[2]);
    let at = |z: usize| z * plane..(z + 1) * plane;
    [at(h), at(h + nz - 1), at(h - 1), at(h + nz)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slabs_start_on_even_planes_and_cover_the_box() {
        assert_eq!(slab_bounds(48, 4).unwrap(), vec![0, 12, 24, 36, 48]);
        assert_eq!(slab_bounds(50, 4).unwrap(), vec![0, 12, 24, 36, 50]);
        assert_eq!(slab_bounds(13, 3).unwrap(), vec![0, 4, 8, 13]);
        assert_eq!(slab_bounds(8, 1).unwrap(), vec![0, 8]);
        for (nz, size) in [(48, 4), (50, 3), (9, 4), (100, 7)] {
            let b = slab_bounds(nz, size).unwrap();
            assert!(b.windows(2).all(|w| w[1] >= w[0] + 2), "{nz}/{size}: {b:?}");
            assert!(b[..size].iter().all(|z| z % 2 == 0), "{nz}/{size}: {b:?}");
        }
        assert!(slab_bounds(7, 4).unwrap_err().contains("at least 2"));
    }
}
