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
    /// Bytes of heap memory held.
    pub fn heap_bytes(&self) -> usize {
        self.data.capacity() * std::mem::size_of::<f64>()
    }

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
    /// Bytes of heap memory held.
    pub fn heap_bytes(&self) -> usize {
        self.comp.iter().map(|c| c.capacity()).sum::<usize>() * std::mem::size_of::<f64>()
    }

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
    /// Bytes of heap memory held.
    pub fn heap_bytes(&self) -> usize {
        self.data.capacity() * std::mem::size_of::<f64>()
    }

    /// Zero populations on `grid`.
    pub fn zeros(grid: &Grid) -> Self {
        Self {
            len: grid.len(),
            data: vec![0.0; Q * grid.len()],
        }
    }

    /// No storage yet (see [`Populations::ensure_allocated`]).
    pub fn unallocated(grid: &Grid) -> Self {
        Self {
            len: grid.len(),
            data: Vec::new(),
        }
    }

    /// Allocates the zero populations of an [`Populations::unallocated`] buffer.
    pub fn ensure_allocated(&mut self) {
        if self.data.is_empty() {
            self.data = vec![0.0; Q * self.len];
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
    pub fn dirs_mut(&mut self) -> [&mut [f64]; Q] {
        array_of(self.data.chunks_mut(self.len))
    }

    /// The whole buffer (direction-major), e.g. for hashing or checkpoints.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The whole buffer, mutable (restoring a checkpoint).
    pub(crate) fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }
}

/// Regroups arrays that share a grid layout into allocated x-rows and keeps the interior rows:
/// each item holds the local `(y, z)` of the row and, for every input array (in input order),
/// the slice of that row (the whole allocated row, so interior `x` is at offset `halo + x`).
///
/// This is how kernels hand disjoint rows of many SoA arrays to parallel workers without
/// `unsafe`. The number of arrays `K` is fixed at compile time, so a pass allocates only the
/// list of rows, not one list of slices per row.
///
/// # Panics
/// If an array does not have the grid's length.
pub fn split_rows<'a, const K: usize>(
    arrays: [&'a mut [f64]; K],
    grid: &Grid,
) -> Vec<RowSlices<'a, K>> {
    let row_len = grid.alloc()[0];
    let rows_per_plane = grid.alloc()[1];
    let h = grid.halo();
    let [_, ny, nz] = grid.n();
    let interior = move |r: usize| {
        let (y, z) = (r % rows_per_plane, r / rows_per_plane);
        (y >= h && y < ny + h && z >= h && z < nz + h).then(|| [y - h, z - h])
    };
    for array in &arrays {
        assert_eq!(
            array.len(),
            grid.len(),
            "arrays must share the grid's layout"
        );
    }
    let mut chunks = arrays.map(|a| {
        a.chunks_mut(row_len)
            .enumerate()
            .filter_map(move |(r, c)| interior(r).map(|_| c))
    });
    (0..grid.len() / row_len)
        .filter_map(interior)
        .map(|yz| RowSlices {
            yz,
            slices: std::array::from_fn(|k| {
                chunks[k]
                    .next()
                    .expect("every array has the same interior rows")
            }),
        })
        .collect()
}

/// The first `K` items of `items` as an array.
///
/// # Panics
/// If `items` yields fewer than `K`.
pub fn array_of<T, const K: usize>(items: impl IntoIterator<Item = T>) -> [T; K] {
    let mut it = items.into_iter();
    std::array::from_fn(|k| {
        it.next()
            .unwrap_or_else(|| panic!("expected {K} items, got {k}"))
    })
}

/// One interior x-row of `K` arrays (see [`split_rows`]).
pub struct RowSlices<'a, const K: usize> {
    /// Local `(y, z)` of the row.
    pub yz: [usize; 2],
    /// The row's slice of every array.
    pub slices: [&'a mut [f64]; K],
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn split_rows_hands_out_each_interior_row_once() {
        let grid = Grid::periodic_box([3, 2, 2]);
        let mut a = vec![0.0; grid.len()];
        let mut b = vec![0.0; grid.len()];
        let rows = split_rows([&mut a, &mut b], &grid);
        assert_eq!(rows.len(), 4);
        for row in rows {
            let [y, z] = row.yz;
            for x in 0..3 {
                row.slices[0][grid.halo() + x] = (100 * z + 10 * y + x) as f64;
                row.slices[1][grid.halo() + x] = 1.0;
            }
        }
        for [x, y, z] in grid.interior() {
            assert_eq!(
                a[grid.interior_index(x, y, z)],
                (100 * z + 10 * y + x) as f64
            );
        }
        assert_eq!(b.iter().sum::<f64>(), grid.interior_len() as f64);
    }
}
