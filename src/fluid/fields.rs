//! Structure-of-arrays fields on a [`Grid`]: scalars, 3-vectors and the 18 populations.

use super::grid::Grid;
use crate::lattice::Q;

/// A scalar per allocated node.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarField {
    /// Values in the grid's layout (length `grid.len()`).
    pub data: Vec<f64>,
}

impl ScalarField {
    /// A field filled with `value`.
    pub fn filled(grid: &Grid, value: f64) -> Self {
        Self {
            data: vec![value; grid.len()],
        }
    }

    /// A field with `f(global coordinates)` at every interior node and zero in the halo.
    pub fn from_fn(grid: &Grid, f: impl Fn([usize; 3]) -> f64) -> Self {
        let mut field = Self::filled(grid, 0.0);
        for local in grid.interior() {
            field.data[grid.interior_index(local[0], local[1], local[2])] =
                f(grid.global_coordinates(local));
        }
        field
    }
}

/// A 3-vector per allocated node, one array per component.
#[derive(Clone, Debug, PartialEq)]
pub struct VectorField {
    /// The x, y and z components in the grid's layout.
    pub comp: [Vec<f64>; 3],
}

impl VectorField {
    /// A field filled with `value`.
    pub fn filled(grid: &Grid, value: [f64; 3]) -> Self {
        Self {
            comp: [
                vec![value[0]; grid.len()],
                vec![value[1]; grid.len()],
                vec![value[2]; grid.len()],
            ],
        }
    }

    /// A field with `f(global coordinates)` at every interior node and zero in the halo.
    pub fn from_fn(grid: &Grid, f: impl Fn([usize; 3]) -> [f64; 3]) -> Self {
        let mut field = Self::filled(grid, [0.0; 3]);
        for local in grid.interior() {
            let idx = grid.interior_index(local[0], local[1], local[2]);
            let v = f(grid.global_coordinates(local));
            for a in 0..3 {
                field.comp[a][idx] = v[a];
            }
        }
        field
    }

    /// The vector at allocated index `idx`.
    #[inline]
    pub fn at(&self, idx: usize) -> [f64; 3] {
        [self.comp[0][idx], self.comp[1][idx], self.comp[2][idx]]
    }
}

/// The 18 populations `N_i`, one contiguous array per direction (SoA).
#[derive(Clone, Debug, PartialEq)]
pub struct Populations {
    len: usize,
    data: Vec<f64>,
}

impl Populations {
    /// Zero populations on `grid`.
    pub fn zeros(grid: &Grid) -> Self {
        Self {
            len: grid.len(),
            data: vec![0.0; Q * grid.len()],
        }
    }

    /// Number of nodes per direction array.
    pub fn nodes(&self) -> usize {
        self.len
    }

    /// The array of direction `i`.
    #[inline]
    pub fn dir(&self, i: usize) -> &[f64] {
        &self.data[i * self.len..(i + 1) * self.len]
    }

    /// The mutable array of direction `i`.
    #[inline]
    pub fn dir_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.data[i * self.len..(i + 1) * self.len]
    }

    /// The 18 populations at node `idx`.
    #[inline]
    pub fn node(&self, idx: usize) -> [f64; Q] {
        std::array::from_fn(|i| self.data[i * self.len + idx])
    }

    /// Stores the 18 populations of node `idx`.
    #[inline]
    pub fn set_node(&mut self, idx: usize, values: &[f64; Q]) {
        for (i, v) in values.iter().enumerate() {
            self.data[i * self.len + idx] = *v;
        }
    }

    /// All direction arrays as mutable slices, in direction order.
    pub fn dirs_mut(&mut self) -> Vec<&mut [f64]> {
        self.data.chunks_mut(self.len).collect()
    }

    /// The whole buffer (direction-major), e.g. for hashing or checkpoints.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }
}

/// Regroups arrays that share a grid layout into z-planes: element `p` of the result holds,
/// for allocated plane `p`, the slice of every input array (in input order).
///
/// This is how kernels hand disjoint planes of many SoA arrays to parallel workers without
/// `unsafe`.
pub fn split_planes<'a>(arrays: Vec<&'a mut [f64]>, plane_len: usize) -> Vec<Vec<&'a mut [f64]>> {
    let n_planes = arrays.first().map_or(0, |a| a.len() / plane_len);
    let mut planes: Vec<Vec<&'a mut [f64]>> = (0..n_planes)
        .map(|_| Vec::with_capacity(arrays.len()))
        .collect();
    for array in arrays {
        assert_eq!(
            array.len(),
            n_planes * plane_len,
            "arrays must share one layout"
        );
        for (p, chunk) in array.chunks_mut(plane_len).enumerate() {
            planes[p].push(chunk);
        }
    }
    planes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_planes_regroups_by_plane() {
        let grid = Grid::periodic_box([2, 2, 2]);
        let mut a = vec![0.0; grid.len()];
        let mut b = vec![0.0; grid.len()];
        let planes = split_planes(vec![&mut a, &mut b], grid.plane_len());
        assert_eq!(planes.len(), 4);
        for (p, mut arrays) in planes.into_iter().enumerate() {
            arrays[0][0] = p as f64;
            arrays[1][1] = 10.0 * p as f64;
        }
        assert_eq!(a[2 * grid.plane_len()], 2.0);
        assert_eq!(b[3 * grid.plane_len() + 1], 30.0);
    }
}
