//! Propagation, Eq. (8): `N_i(x + c_i, t + 1) = N⁺_i(x, t)`, with periodic images in the halo
//! and half-way bounce-back walls in y (scheme note §4 step 7: wall rules act on `N⁺`).

use super::fields::Populations;
use super::grid::Grid;
use super::parallel::{for_each, PARALLEL_MIN_NODES};
use super::state::YBoundary;
use crate::lattice::{opposite, C};

/// Copies periodic images into the halo of every direction array (a single-box "exchange").
pub fn fill_periodic_halo(pops: &mut Populations, pairs: &[(usize, usize)]) {
    let parallel = pops.nodes() >= PARALLEL_MIN_NODES;
    for_each(Vec::from(pops.dirs_mut()), parallel, |dir| {
        for &(dst, src) in pairs {
            dir[dst] = dir[src];
        }
    });
}

/// Pull-streaming of the post-collision populations `post` (halo filled) into `arriving`:
/// `arriving_i(x) = post_i(x − c_i)`, except across a bounce-back wall, where
/// `arriving_i(x) = post_opposite(i)(x)` (the population that left x towards the wall returns
/// reversed, which places the wall half-way between the node and its missing neighbour).
///
/// Works direction by direction and row by row (x-rows are contiguous in every array).
pub fn stream(post: &Populations, arriving: &mut Populations, grid: &Grid, y_boundary: YBoundary) {
    let [nx, ny, nz] = grid.n();
    let global_ny = grid.global()[1] as isize;
    let y0 = grid.origin()[1] as isize;
    let parallel = grid.len() >= PARALLEL_MIN_NODES;
    let dirs: Vec<(usize, &mut [f64])> = arriving.dirs_mut().into_iter().enumerate().collect();
    for_each(dirs, parallel, |(i, dst)| {
        let offset = grid.offset(C[i]);
        let reflected = post.dir(opposite(i));
        let src = post.dir(i);
        for z in 0..nz as isize {
            for y in 0..ny as isize {
                let row = grid.index(0, y, z);
                let src_y = y0 + y - C[i][1] as isize;
                let through_wall =
                    y_boundary == YBoundary::BounceBackWalls && !(0..global_ny).contains(&src_y);
                let out = &mut dst[row..row + nx];
                if through_wall {
                    out.copy_from_slice(&reflected[row..row + nx]);
                } else {
                    let from = (row as isize - offset) as usize;
                    out.copy_from_slice(&src[from..from + nx]);
                }
            }
        }
    });
}
