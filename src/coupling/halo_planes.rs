//! The halo copies and adds of [`super::decomposition::Halo`] plane by plane on the thread
//! pool (issue #16: as one serial loop over the halo pairs they were ~0.4 ms of a 7.8 ms step
//! at 2 threads, during which the other worker waited).
//!
//! A pair of [`Grid::xy_halo_pairs`] joins two nodes of one plane, and the pairs come plane
//! by plane, the same number for every plane: each plane's pairs touch that plane alone, so the
//! planes are independent and each is done by one task in the pairs' order — the values of the
//! serial loop, bit for bit (a fold's sums included: a node's halo images are added in the same
//! order). On a whole box the z-halo planes are then whole-plane copies of the interior planes
//! they image, their x and y halo included: the values that [`Grid::periodic_halo_pairs`]
//! copies node by node (every value a copy of one interior node's).

use super::mapping::{fill_halo_from, fold_halo_from};
use crate::fluid::parallel::PARALLEL_MIN_NODES;
use crate::fluid::Grid;
use rayon::prelude::*;

/// The interior planes of `fields` (`width` values per node), each as its fields' slices in
/// the fields' order, with the plane's first allocated node.
fn interior_planes<'a>(
    grid: &Grid,
    width: usize,
    fields: &'a mut [&mut [f64]],
) -> Vec<(usize, Vec<&'a mut [f64]>)> {
    let (plane, h, nz) = (grid.plane_len(), grid.halo(), grid.n()[2]);
    let mut planes: Vec<(usize, Vec<&'a mut [f64]>)> = (0..nz)
        .map(|z| ((z + h) * plane, Vec::with_capacity(fields.len())))
        .collect();
    for f in fields.iter_mut() {
        assert_eq!(f.len(), grid.len() * width, "a field of the grid");
        for (z, p) in f.chunks_mut(plane * width).skip(h).take(nz).enumerate() {
            planes[z].1.push(p);
        }
    }
    planes
}

/// Runs `work(pairs of the plane, first node of the plane, the plane's slices)` for every
/// interior plane, in parallel on a grid of [`PARALLEL_MIN_NODES`] nodes or more.
fn for_each_plane(
    grid: &Grid,
    xy_pairs: &[(usize, usize)],
    width: usize,
    fields: &mut [&mut [f64]],
    work: impl Fn(&[(usize, usize)], usize, &mut [&mut [f64]]) + Sync,
) {
    let nz = grid.n()[2];
    let per = xy_pairs.len() / nz;
    assert_eq!(
        per * nz,
        xy_pairs.len(),
        "the x and y halo pairs, plane by plane"
    );
    let mut planes = interior_planes(grid, width, fields);
    let run = |(z, (base, slices)): (usize, &mut (usize, Vec<&mut [f64]>))| {
        work(&xy_pairs[z * per..(z + 1) * per], *base, slices)
    };
    if grid.len() >= PARALLEL_MIN_NODES {
        planes.par_iter_mut().enumerate().for_each(run);
    } else {
        planes.iter_mut().enumerate().for_each(run);
    }
}

/// Copies node `src` onto node `dst` of a plane of `W` values per node.
#[inline(always)]
fn copy_node<const W: usize>(plane: &mut [f64], dst: usize, src: usize) {
    let v: [f64; W] = plane[src * W..src * W + W]
        .try_into()
        .expect("W values per node");
    plane[dst * W..dst * W + W].copy_from_slice(&v);
}

/// One plane's halo copies at `W` values per node.
fn fill_plane<const W: usize>(pairs: &[(usize, usize)], base: usize, slices: &mut [&mut [f64]]) {
    for p in slices.iter_mut() {
        for &(dst, src) in pairs {
            copy_node::<W>(p, dst - base, src - base);
        }
    }
}

/// Fills the x and y halo of every interior plane of each of `fields` (`width` values per
/// node; 1 or [`crate::coupling::grid_ops::PACKED`] at full speed) with the plane's periodic
/// images (`xy_pairs`: [`Grid::xy_halo_pairs`]).
pub fn fill_xy(grid: &Grid, xy_pairs: &[(usize, usize)], width: usize, fields: &mut [&mut [f64]]) {
    use crate::coupling::grid_ops::PACKED;
    for_each_plane(
        grid,
        xy_pairs,
        width,
        fields,
        |pairs, base, slices| match width {
            1 => slices
                .iter_mut()
                .for_each(|p| fill_halo_from(p, pairs, base)),
            PACKED => fill_plane::<PACKED>(pairs, base, slices),
            w => {
                for p in slices.iter_mut() {
                    for &(dst, src) in pairs {
                        let (d, s) = ((dst - base) * w, (src - base) * w);
                        p.copy_within(s..s + w, d);
                    }
                }
            }
        },
    );
}

/// Adds the x and y halo of every interior plane of each of `fields` (one value per node)
/// onto the interior nodes it images, in the pairs' order, and clears it
/// ([`super::mapping::fold_halo`] plane by plane).
pub fn fold_xy(grid: &Grid, xy_pairs: &[(usize, usize)], fields: &mut [&mut [f64]]) {
    for_each_plane(grid, xy_pairs, 1, fields, |pairs, base, slices| {
        for p in slices.iter_mut() {
            fold_halo_from(p, pairs, base);
        }
    });
}

/// On a whole periodic box, copies into each z-halo plane of each of `fields` (`width`
/// values per node) the interior plane it images, x and y halo included (fill those first);
/// the planes in parallel on a grid of [`PARALLEL_MIN_NODES`] nodes or more.
pub fn copy_z_halo(grid: &Grid, width: usize, fields: &mut [&mut [f64]]) {
    let (h, nz) = (grid.halo(), grid.n()[2]);
    assert_eq!(grid.n(), grid.global(), "a whole box");
    assert!(nz >= h, "a halo no deeper than the box");
    let plane = grid.plane_len() * width;
    let mut copies: Vec<(&mut [f64], &[f64])> = Vec::with_capacity(2 * h * fields.len());
    for f in fields.iter_mut() {
        assert_eq!(f.len(), grid.len() * width, "a field of the grid");
        let (below, rest) = f.split_at_mut(h * plane);
        let (interior, above) = rest.split_at_mut(nz * plane);
        let interior = &*interior;
        // z = −1 − k (allocated plane h − 1 − k) images z = nz − 1 − k
        for (k, dst) in below.chunks_mut(plane).rev().enumerate() {
            copies.push((dst, &interior[(nz - 1 - k) * plane..(nz - k) * plane]));
        }
        // z = nz + k images z = k
        for (k, dst) in above.chunks_mut(plane).enumerate() {
            copies.push((dst, &interior[k * plane..(k + 1) * plane]));
        }
    }
    let copy = |(dst, src): (&mut [f64], &[f64])| dst.copy_from_slice(src);
    if grid.len() >= PARALLEL_MIN_NODES {
        copies.into_par_iter().for_each(copy);
    } else {
        copies.into_iter().for_each(copy);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::mapping::{fill_halo, fold_halo};

    /// A field of distinct, non-round values.
    fn field(grid: &Grid, width: usize, seed: f64) -> Vec<f64> {
        (0..grid.len() * width)
            .map(|i| ((i as f64 + seed) * 0.618_033_988_7).sin() * 1e-3)
            .collect()
    }

    /// Plane by plane, in parallel or not, at widths 1, 12 and 3 (the general path), the
    /// halo holds the bits of the node-by-node copy with the periodic pairs, and a fold the
    /// bits of the serial fold with the x and y pairs.
    #[test]
    fn plane_by_plane_gives_the_serial_loops_bits() {
        use crate::coupling::grid_ops::PACKED;
        // 24³ reaches the parallel path, 5 × 4 × 3 not
        for n in [[5, 4, 3], [24, 24, 24]] {
            let grid = Grid::periodic_box(n);
            let (periodic, xy) = (grid.periodic_halo_pairs(), grid.xy_halo_pairs());
            for width in [1, PACKED, 3] {
                let mut want = field(&grid, width, 0.5);
                let mut got = want.clone();
                for &(dst, src) in &periodic {
                    want.copy_within(src * width..(src + 1) * width, dst * width);
                }
                fill_xy(&grid, &xy, width, &mut [&mut got]);
                copy_z_halo(&grid, width, &mut [&mut got]);
                assert_eq!(
                    got.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    want.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    "{n:?} width {width}"
                );
            }
            let (mut a, mut b) = (field(&grid, 1, 1.5), field(&grid, 1, 2.5));
            let (mut a2, mut b2) = (a.clone(), b.clone());
            fold_halo(&mut a, &xy);
            fold_halo(&mut b, &xy);
            fold_xy(&grid, &xy, &mut [&mut a2, &mut b2]);
            assert!(a.iter().zip(&a2).all(|(x, y)| x.to_bits() == y.to_bits()));
            assert!(b.iter().zip(&b2).all(|(x, y)| x.to_bits() == y.to_bits()));
            // and the copy equals the library's one-value fill
            let mut c = field(&grid, 1, 3.5);
            let mut c2 = c.clone();
            fill_halo(&mut c, &periodic);
            fill_xy(&grid, &xy, 1, &mut [&mut c2]);
            copy_z_halo(&grid, 1, &mut [&mut c2]);
            assert_eq!(c, c2);
        }
    }
}
