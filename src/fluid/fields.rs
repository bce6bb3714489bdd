//! Structure-of-arrays fields on a [`Grid`]: scalars, 3-vectors and the 18 populations.

use super::grid::{Grid, HALO};
use crate::lattice::Q;
use crate::memory::{PlacedArray, LINE};

/// A scalar per allocated node.
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarField {
    /// Values in the grid's layout (length `grid.len()`).
    pub data: PlacedArray,
}

impl ScalarField {
    /// Bytes of heap memory held.
    pub fn heap_bytes(&self) -> usize {
        self.data.heap_bytes()
    }

    /// A field filled with `value`.
    pub fn filled(grid: &Grid, value: f64) -> Self {
        Self {
            data: PlacedArray::new(grid.len(), value),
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
    pub comp: [PlacedArray; 3],
}

impl VectorField {
    /// Bytes of heap memory held.
    pub fn heap_bytes(&self) -> usize {
        self.comp.iter().map(|c| c.heap_bytes()).sum()
    }

    /// A field filled with `value`.
    pub fn filled(grid: &Grid, value: [f64; 3]) -> Self {
        Self {
            comp: value.map(|v| PlacedArray::new(grid.len(), v)),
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

/// The 18 populations `N_i`, one array per direction (SoA), in one allocation.
///
/// The direction arrays are placed so that the kernels' 36 streams (a node reads 18 and writes
/// 18) do not compete for the same cache sets: each array starts on a cache line at its first
/// interior node (allocated index [`HALO`]), and consecutive arrays lie an odd number of cache
/// lines apart modulo 4 KiB, so that the same node of all 18 falls in 18 different sets of the
/// L1 cache. Packed back to back instead, grids whose allocated extent is a multiple of 8
/// (`n ≡ 6 mod 8`: 46, 54, 62, …, 126) put all 18 at the same offset within a 4 KiB page, and
/// the fast kernel ran at about half speed there (1 thread, measured: 33–37 against 54–60
/// MLUPS at n = 46 and 62 once spread out; no change at n = 50 or 64).
#[derive(Debug)]
pub struct Populations {
    len: usize,
    /// Doubles from the start of one direction array to the next.
    stride: usize,
    /// Index in `data` where direction 0 starts.
    offset: usize,
    data: Vec<f64>,
}

impl Populations {
    /// Bytes of heap memory held.
    pub fn heap_bytes(&self) -> usize {
        self.data.capacity() * std::mem::size_of::<f64>()
    }

    /// Zero populations on `grid`.
    pub fn zeros(grid: &Grid) -> Self {
        let mut p = Self::unallocated(grid);
        p.ensure_allocated();
        p
    }

    /// No storage yet (see [`Populations::ensure_allocated`]).
    pub fn unallocated(grid: &Grid) -> Self {
        Self {
            len: grid.len(),
            stride: 0,
            offset: 0,
            data: Vec::new(),
        }
    }

    /// Allocates the zero populations of an [`Populations::unallocated`] buffer (see the
    /// type's documentation for the placement).
    pub fn ensure_allocated(&mut self) {
        if !self.data.is_empty() {
            return;
        }
        // whole cache lines per array, an odd number of them
        let mut lines = self.len.div_ceil(LINE);
        if lines % 2 == 0 {
            lines += 1;
        }
        self.stride = lines * LINE;
        self.data = vec![0.0; Q * self.stride + LINE];
        let start = self.data.as_ptr() as usize + HALO * std::mem::size_of::<f64>();
        let line_bytes = LINE * std::mem::size_of::<f64>();
        self.offset = (line_bytes - start % line_bytes) % line_bytes / std::mem::size_of::<f64>();
    }

    /// Number of nodes per direction array.
    pub fn nodes(&self) -> usize {
        self.len
    }

    /// Index in `data` of node `idx` of direction `i`.
    #[inline(always)]
    fn at(&self, i: usize, idx: usize) -> usize {
        self.offset + i * self.stride + idx
    }

    /// The array of direction `i`.
    #[inline]
    pub fn dir(&self, i: usize) -> &[f64] {
        let start = self.at(i, 0);
        &self.data[start..start + self.len]
    }

    /// The mutable array of direction `i`.
    #[inline]
    pub fn dir_mut(&mut self, i: usize) -> &mut [f64] {
        let start = self.at(i, 0);
        &mut self.data[start..start + self.len]
    }

    /// The 18 populations at node `idx`.
    #[inline]
    pub fn node(&self, idx: usize) -> [f64; Q] {
        std::array::from_fn(|i| self.data[self.at(i, idx)])
    }

    /// Stores the 18 populations of node `idx`.
    #[inline]
    pub fn set_node(&mut self, idx: usize, values: &[f64; Q]) {
        for (i, v) in values.iter().enumerate() {
            let at = self.at(i, idx);
            self.data[at] = *v;
        }
    }

    /// All direction arrays as mutable slices, in direction order.
    pub fn dirs_mut(&mut self) -> [&mut [f64]; Q] {
        let len = self.len;
        array_of(
            self.data[self.offset..]
                .chunks_mut(self.stride.max(1))
                .map(|c| &mut c[..len]),
        )
    }

    /// The direction arrays one after another (direction-major, `Q · nodes` values), e.g. for
    /// checkpoints.
    pub fn to_direction_major(&self) -> Vec<f64> {
        (0..Q).flat_map(|i| self.dir(i).iter().copied()).collect()
    }

    /// Overwrites the populations from [`Populations::to_direction_major`]'s layout.
    ///
    /// # Panics
    /// If `values` does not hold `Q · nodes` values.
    pub fn copy_from_direction_major(&mut self, values: &[f64]) {
        assert_eq!(values.len(), Q * self.len, "Q values per node expected");
        self.ensure_allocated();
        let len = self.len;
        for (dst, src) in self.dirs_mut().into_iter().zip(values.chunks(len)) {
            dst.copy_from_slice(src);
        }
    }
}

impl Clone for Populations {
    /// A copy with the same placement rules (its own alignment).
    fn clone(&self) -> Self {
        let mut copy = Self {
            data: Vec::new(),
            ..*self
        };
        if !self.data.is_empty() {
            copy.ensure_allocated();
            for (i, dst) in copy.dirs_mut().into_iter().enumerate() {
                dst.copy_from_slice(self.dir(i));
            }
        }
        copy
    }
}

impl PartialEq for Populations {
    /// The same nodes and values (the placement in memory aside).
    fn eq(&self, other: &Self) -> bool {
        self.len == other.len
            && self.data.is_empty() == other.data.is_empty()
            && (self.data.is_empty() || (0..Q).all(|i| self.dir(i) == other.dir(i)))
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
    for array in &arrays {
        assert_eq!(
            array.len(),
            grid.len(),
            "arrays must share the grid's layout"
        );
    }
    // the interior rows in allocation order, each reached by skipping the rows before it
    // (`nth` on the chunks is a slicing, not a walk: issue #16, the serial row lists of every
    // pass had cost ~0.2 ms of a step)
    let mut chunks = arrays.map(|a| a.chunks_mut(row_len));
    let mut next = 0;
    let mut rows = Vec::with_capacity(ny * nz);
    for z in 0..nz {
        for y in 0..ny {
            let r = (z + h) * rows_per_plane + y + h;
            let skip = r - next;
            next = r + 1;
            rows.push(RowSlices {
                yz: [y, z],
                slices: std::array::from_fn(|k| {
                    chunks[k]
                        .nth(skip)
                        .expect("every array has the same interior rows")
                }),
            });
        }
    }
    rows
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

    /// Every direction array starts on a cache line at its first interior node, and the 18
    /// lie at 18 different offsets within a 4 KiB page — for grids whose allocated extent is a
    /// multiple of 8, where packing them back to back would put all 18 at the same offset.
    /// Clones and checkpoints see the values, not the placement.
    #[test]
    fn direction_arrays_are_aligned_and_spread_over_the_page() {
        for n in [6, 13, 46, 50, 62, 64] {
            let grid = Grid::periodic_box([n; 3]);
            let mut p = Populations::zeros(&grid);
            let starts: Vec<usize> = (0..Q).map(|i| p.dir(i).as_ptr() as usize).collect();
            for &s in &starts {
                assert_eq!((s + 8 * HALO) % 64, 0, "n = {n}");
            }
            let mut offsets: Vec<usize> = starts.iter().map(|s| s % 4096).collect();
            offsets.sort_unstable();
            offsets.dedup();
            assert_eq!(offsets.len(), Q, "n = {n}");
            for i in 0..Q {
                for (k, v) in p.dir_mut(i).iter_mut().enumerate() {
                    *v = (i * 1000 + k) as f64;
                }
            }
            let copy = p.clone();
            assert_eq!(copy, p);
            assert_eq!(copy.node(7), p.node(7));
            let flat = p.to_direction_major();
            assert_eq!(flat.len(), Q * grid.len());
            assert_eq!(flat[grid.len() + 3], 1003.0);
            let mut restored = Populations::unallocated(&grid);
            restored.copy_from_direction_major(&flat);
            assert_eq!(restored, p);
            restored.dir_mut(17)[0] = -1.0;
            assert_ne!(restored, p);
        }
    }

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
