//! The node layout shared by every field: a box of interior nodes surrounded by halo layers.
//!
//! Arrays are stored x-fastest over the *allocated* box (interior plus `halo` layers on every
//! side), so that a grid can be one subdomain of a decomposed lattice: a halo exchange fills
//! the layers from neighbours (for a single periodic box, from the box itself).

/// Layout of one (sub)domain of nodes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Grid {
    n: [usize; 3],
    halo: usize,
    origin: [usize; 3],
    global: [usize; 3],
    alloc: [usize; 3],
}

/// Width of the halo needed by the 18-velocity lattice (`max |c_ia| = 1`).
pub const HALO: usize = 1;

impl Grid {
    /// A single box of `n` interior nodes that is the whole (periodic) domain.
    ///
    /// # Panics
    /// If any extent is zero.
    pub fn periodic_box(n: [usize; 3]) -> Self {
        assert!(
            n.iter().all(|&v| v > 0),
            "grid extents must be positive, got {n:?}"
        );
        let alloc = [n[0] + 2 * HALO, n[1] + 2 * HALO, n[2] + 2 * HALO];
        Self {
            n,
            halo: HALO,
            origin: [0; 3],
            global: n,
            alloc,
        }
    }

    /// The subdomain of a periodic box of `global` nodes that holds the z-planes
    /// `z0 .. z0 + nz` (a slab of a decomposition along z; x and y stay whole).
    ///
    /// # Panics
    /// If any extent is zero or the slab does not lie in the box.
    pub fn z_slab(global: [usize; 3], z0: usize, nz: usize) -> Self {
        assert!(
            global.iter().all(|&v| v > 0) && nz > 0 && z0 + nz <= global[2],
            "a slab z0 = {z0}, nz = {nz} of a {global:?} box"
        );
        let n = [global[0], global[1], nz];
        let alloc = [n[0] + 2 * HALO, n[1] + 2 * HALO, n[2] + 2 * HALO];
        Self {
            n,
            halo: HALO,
            origin: [0, 0, z0],
            global,
            alloc,
        }
    }

    /// Whether this grid is one slab of a domain decomposed along z (its z-halo planes are
    /// then filled from the neighbouring slabs, not from itself).
    pub fn splits_z(&self) -> bool {
        self.n[2] != self.global[2]
    }

    /// Number of interior nodes of the whole domain.
    pub fn global_len(&self) -> usize {
        self.global.iter().product()
    }

    /// Number of interior nodes along each axis.
    pub fn n(&self) -> [usize; 3] {
        self.n
    }

    /// Halo width.
    pub fn halo(&self) -> usize {
        self.halo
    }

    /// Global coordinates of the first interior node of this subdomain.
    pub fn origin(&self) -> [usize; 3] {
        self.origin
    }

    /// Extents of the whole domain this grid is part of.
    pub fn global(&self) -> [usize; 3] {
        self.global
    }

    /// Allocated extents (interior plus halos).
    pub fn alloc(&self) -> [usize; 3] {
        self.alloc
    }

    /// Number of allocated nodes (the length of every field array).
    pub fn len(&self) -> usize {
        self.alloc[0] * self.alloc[1] * self.alloc[2]
    }

    /// Whether the grid holds no nodes (never true for a constructed grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Number of interior nodes.
    pub fn interior_len(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// Number of allocated nodes in one z-plane.
    pub fn plane_len(&self) -> usize {
        self.alloc[0] * self.alloc[1]
    }

    /// Index of the node with *local interior* coordinates `(x, y, z)`; coordinates in
    /// `-halo..n+halo` address the halo.
    #[inline]
    pub fn index(&self, x: isize, y: isize, z: isize) -> usize {
        let h = self.halo as isize;
        debug_assert!(x >= -h && (x as i64) < (self.n[0] + self.halo) as i64);
        debug_assert!(y >= -h && (y as i64) < (self.n[1] + self.halo) as i64);
        debug_assert!(z >= -h && (z as i64) < (self.n[2] + self.halo) as i64);
        ((z + h) as usize * self.alloc[1] + (y + h) as usize) * self.alloc[0] + (x + h) as usize
    }

    /// Index of an interior node.
    #[inline]
    pub fn interior_index(&self, x: usize, y: usize, z: usize) -> usize {
        self.index(x as isize, y as isize, z as isize)
    }

    /// Index offset of one step along velocity `c`.
    #[inline]
    pub fn offset(&self, c: [i32; 3]) -> isize {
        (c[2] as isize * self.alloc[1] as isize + c[1] as isize) * self.alloc[0] as isize
            + c[0] as isize
    }

    /// Local interior coordinates of the allocated index `idx`, or `None` for a halo node.
    pub fn coordinates(&self, idx: usize) -> Option<[usize; 3]> {
        let x = idx % self.alloc[0];
        let y = (idx / self.alloc[0]) % self.alloc[1];
        let z = idx / self.plane_len();
        let h = self.halo;
        let inside = |v: usize, n: usize| v >= h && v < n + h;
        (inside(x, self.n[0]) && inside(y, self.n[1]) && inside(z, self.n[2]))
            .then(|| [x - h, y - h, z - h])
    }

    /// Global coordinates of an interior node given by local coordinates.
    pub fn global_coordinates(&self, local: [usize; 3]) -> [usize; 3] {
        [
            self.origin[0] + local[0],
            self.origin[1] + local[1],
            self.origin[2] + local[2],
        ]
    }

    /// Allocated z-plane indices that hold interior nodes.
    pub fn interior_planes(&self) -> std::ops::Range<usize> {
        self.halo..self.halo + self.n[2]
    }

    /// Iterator over the local coordinates of all interior nodes, x fastest.
    pub fn interior(&self) -> impl Iterator<Item = [usize; 3]> + '_ {
        let [nx, ny, nz] = self.n;
        (0..nz).flat_map(move |z| (0..ny).flat_map(move |y| (0..nx).map(move |x| [x, y, z])))
    }

    /// Pairs `(halo index, interior index)` for the halo nodes of the interior z-planes (those
    /// beyond an x or y face), each with its periodic image in x and y, in storage order: the
    /// halo that a slab of a z-decomposition fills and folds by itself.
    pub fn xy_halo_pairs(&self) -> Vec<(usize, usize)> {
        assert!(
            self.n[0] == self.global[0] && self.n[1] == self.global[1],
            "x and y must be whole"
        );
        let h = self.halo as isize;
        let n = [self.n[0] as isize, self.n[1] as isize, self.n[2] as isize];
        let mut pairs = Vec::new();
        for z in 0..n[2] {
            for y in -h..n[1] + h {
                for x in -h..n[0] + h {
                    if !((0..n[0]).contains(&x) && (0..n[1]).contains(&y)) {
                        let src = self.index(x.rem_euclid(n[0]), y.rem_euclid(n[1]), z);
                        pairs.push((self.index(x, y, z), src));
                    }
                }
            }
        }
        pairs
    }

    /// For a grid that is the whole periodic domain: pairs `(halo index, interior index)` such
    /// that copying each source to its destination fills every halo node with its periodic image.
    pub fn periodic_halo_pairs(&self) -> Vec<(usize, usize)> {
        assert_eq!(
            self.n, self.global,
            "periodic halo copy is only valid for a grid that is the whole domain"
        );
        let h = self.halo as isize;
        let n = [self.n[0] as isize, self.n[1] as isize, self.n[2] as isize];
        let mut pairs = Vec::new();
        for z in -h..n[2] + h {
            for y in -h..n[1] + h {
                for x in -h..n[0] + h {
                    let interior =
                        (0..n[0]).contains(&x) && (0..n[1]).contains(&y) && (0..n[2]).contains(&z);
                    if !interior {
                        let src =
                            self.index(x.rem_euclid(n[0]), y.rem_euclid(n[1]), z.rem_euclid(n[2]));
                        pairs.push((self.index(x, y, z), src));
                    }
                }
            }
        }
        pairs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_round_trip_and_halo_pairs() {
        let g = Grid::periodic_box([4, 3, 2]);
        assert_eq!(g.len(), 6 * 5 * 4);
        assert_eq!(g.interior_len(), 24);
        for [x, y, z] in g.interior() {
            let idx = g.interior_index(x, y, z);
            assert_eq!(g.coordinates(idx), Some([x, y, z]));
        }
        let pairs = g.periodic_halo_pairs();
        assert_eq!(pairs.len(), g.len() - g.interior_len());
        for (dst, src) in pairs {
            assert!(g.coordinates(dst).is_none());
            assert!(g.coordinates(src).is_some());
        }
        // the image of (-1, 0, 0) is (3, 0, 0)
        let dst = g.index(-1, 0, 0);
        let pair = g
            .periodic_halo_pairs()
            .into_iter()
            .find(|p| p.0 == dst)
            .unwrap();
        assert_eq!(pair.1, g.index(3, 0, 0));
        assert_eq!(
            g.index(1, 1, 1) as isize + g.offset([1, -1, 1]),
            g.index(2, 0, 2) as isize
        );
    }
}
