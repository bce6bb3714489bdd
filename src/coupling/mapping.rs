//! The Euler–Lagrange mapping of Eqs. (17)–(18): volume-weighted trilinear interpolation from
//! the 8 nodes around a particle, and distribution to the same nodes with the same weights.
//!
//! With `V_l = h³` (h = 1), `ζ_j/V_l = Π_a (1 − |x_ja − x_pa|)` over the 8 corners of the cell
//! that contains `x_p`: the weights are non-negative and sum to one, so interpolation is exact
//! for fields linear in each coordinate, and distribution conserves what is distributed.
//!
//! Corners on the far side of the box lie in the halo: interpolation reads periodic images
//! there (fill the halo first), distribution writes there and [`fold_halo`] adds the halo
//! back onto the interior nodes it images. The coupled step folds through
//! [`super::decomposition::Halo::fold`] (the z planes whole, then these pairs for x and y),
//! the same on a whole box and on a slab of a decomposition.

use crate::fluid::{Grid, ScalarField, VectorField};
use crate::particles::lanes::Real;

/// The 8 nodes around a particle and their weights (Eq. 18).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stencil {
    /// Allocated indices of the corners, in the order `(dx, dy, dz)` with dx fastest.
    pub idx: [usize; 8],
    /// Weights `ζ_j / V_l`.
    pub w: [f64; 8],
}

/// The stencil of a particle at global position `x` (each component in `[0, L)`).
#[inline]
pub fn stencil(grid: &Grid, x: [f64; 3]) -> Stencil {
    StencilMap::new(grid).stencil(x)
}

/// What [`stencil`] needs of the grid, converted to `f64` once: a loop over many particles
/// forms it once instead of once per particle (issue #16: the conversions of the grid's
/// integers were a fifth of a stencil's instructions).
#[derive(Clone, Copy, Debug)]
pub struct StencilMap {
    origin: [f64; 3],
    halo: f64,
    alloc: [f64; 2],
    /// The allocated extent along each axis (`n + 2·halo`), for the debug assertion only.
    bound: [f64; 3],
    sy: usize,
    sz: usize,
}

impl StencilMap {
    /// The map of `grid`.
    #[inline]
    pub fn new(grid: &Grid) -> Self {
        let (origin, alloc, n, halo) = (grid.origin(), grid.alloc(), grid.n(), grid.halo());
        Self {
            origin: origin.map(|o| o as f64),
            halo: halo as f64,
            alloc: [alloc[0] as f64, alloc[1] as f64],
            bound: std::array::from_fn(|a| (n[a] + 2 * halo) as f64),
            sy: alloc[0],
            sz: grid.plane_len(),
        }
    }

    /// The stencil of a particle at global position `x` (each component in `[0, L)`).
    #[inline(always)]
    pub fn stencil(&self, x: [f64; 3]) -> Stencil {
        // the base corner's allocated coordinates and the fractions, in f64, with one
        // float-to-integer conversion (saturating in Rust) for the index instead of one per axis
        // (issue #16; the gain measured within the machine's noise, the bits unchanged)
        let mut corner = [0.0; 3];
        let mut frac = [0.0; 3];
        for a in 0..3 {
            let local = x[a] - self.origin[a];
            // the floor of the local coordinate (a halo-adjacent position of a subdomain may be
            // as low as −1); `+ 0.0` turns the floor of −0.0 into +0.0, as truncating to an
            // integer does, so `frac` keeps that sign too
            let i0 = local.floor() + 0.0;
            frac[a] = local - i0;
            corner[a] = i0 + self.halo;
        }
        // the far corners must lie in the allocation (a position at or beyond L is not wrapped)
        debug_assert!((0..3).all(|a| corner[a] >= 0.0 && corner[a] + 1.0 < self.bound[a]));
        // the corner (dx, dy, dz) is `dx + dy·sy + dz·sz` beyond the base corner (whose index
        // is formed exactly in f64, then converted by `node_index`), and its weight the
        // product over a of frac_a (d_a = 1) or 1 − frac_a (d_a = 0), multiplied in x, y, z
        // order
        let first = node_index((corner[2] * self.alloc[1] + corner[1]) * self.alloc[0] + corner[0]);
        let f: [[f64; 2]; 3] = std::array::from_fn(|a| [1.0 - frac[a], frac[a]]);
        let idx = self.offsets().map(|o| first + o);
        let w = std::array::from_fn(|k| f[0][k & 1] * f[1][(k >> 1) & 1] * f[2][k >> 2]);
        Stencil { idx, w }
    }
}

/// `2^52`: a whole number `0 ≤ v < 2^52` added to it is exact and lies in the low bits of the
/// sum's mantissa.
const TWO_52: f64 = 4_503_599_627_370_496.0;

/// The allocated index a base corner's whole-number `f64` index `v` stands for, without a
/// float-to-integer conversion (issue #16: Rust's saturating `as` conversion took a scalar
/// convert, two comparisons and two conditional moves per particle and stencil, ~32
/// instructions per particle and step over the gather and the two spreads; this is one
/// vector addition and one integer subtraction for a batch). Exactly `v` for every whole `v`
/// in `[0, 2^52)`, so for every index of an allocation. A negative, infinite or NaN `v` (of a
/// position outside the allocation), or one of 2^52 or more, gives an index of at least 2^51,
/// beyond any allocation, so the caller's bounds check fails (where `as` turned a NaN into
/// node 0). `v` is whole by construction (a floor plus whole numbers).
#[inline(always)]
pub(crate) fn node_index(v: f64) -> usize {
    (v + TWO_52).to_bits().wrapping_sub(TWO_52.to_bits()) as usize
}

/// The stencils of [`BATCH`] particles formed at once (issue #16): [`StencilMap::stencil`]'s
/// operations lane by lane over arrays of [`BATCH`], which the compiler turns into SIMD
/// instructions, so each particle's stencil has the bits of its own
/// (`batched_stencils_equal_the_single_ones_bit_for_bit`). A stencil's corner `k` lies at
/// the base corner's index plus an offset that is the same for every particle.
#[derive(Clone, Copy, Debug)]
pub struct StencilBatch {
    /// Each particle's base-corner index.
    first: [usize; BATCH],
    /// `w[k][j]`: the weight of corner `k` of particle `j`.
    w: [[f64; BATCH]; 8],
    /// The corners' offsets from the base corner, `dx + dy·sy + dz·sz`.
    offsets: [usize; 8],
}

/// Particles per [`StencilBatch`]: the particle batch of the fast path.
pub const BATCH: usize = crate::particles::lanes::WIDTH;

impl StencilBatch {
    /// Particle `j`'s base-corner index (its corner 0).
    #[inline(always)]
    pub fn first(&self, j: usize) -> usize {
        self.first[j]
    }
    /// The weight of corner `k` of particle `j`.
    #[inline(always)]
    pub fn weight(&self, k: usize, j: usize) -> f64 {
        self.w[k][j]
    }
    /// The weights of corner `k` of the batch's particles.
    #[inline(always)]
    pub fn weights(&self, k: usize) -> [f64; BATCH] {
        self.w[k]
    }
    /// The offset of corner `k` from the base corner (the same for every particle; growing with
    /// `k`).
    #[inline(always)]
    pub fn offset(&self, k: usize) -> usize {
        self.offsets[k]
    }
    /// The stencil of particle `j` of the batch.
    #[inline(always)]
    pub fn get(&self, j: usize) -> Stencil {
        let mut st = Stencil {
            idx: [self.first[j]; 8],
            w: [0.0; 8],
        };
        for k in 0..8 {
            st.idx[k] += self.offsets[k];
            st.w[k] = self.w[k][j];
        }
        st
    }
}

impl StencilMap {
    /// The stencils of the [`BATCH`] particles at `x[a][j]` (axis a, particle j), each with the
    /// bits of [`Self::stencil`].
    #[inline(always)]
    pub fn stencils(&self, x: [[f64; BATCH]; 3]) -> StencilBatch {
        let mut corner = [[0.0; BATCH]; 3];
        let mut frac = [[0.0; BATCH]; 3];
        for a in 0..3 {
            for j in 0..BATCH {
                // as in `stencil`, lane by lane
                let local = x[a][j] - self.origin[a];
                let i0 = local.floor() + 0.0;
                frac[a][j] = local - i0;
                corner[a][j] = i0 + self.halo;
            }
        }
        debug_assert!(
            (0..3)
                .all(|a| (0..BATCH)
                    .all(|j| corner[a][j] >= 0.0 && corner[a][j] + 1.0 < self.bound[a]))
        );
        // plain loops: the array constructors' closures are not always inlined into the
        // instruction-set variants that call this
        let mut first = [0; BATCH];
        for j in 0..BATCH {
            first[j] = node_index(
                (corner[2][j] * self.alloc[1] + corner[1][j]) * self.alloc[0] + corner[0][j],
            );
        }
        let mut f = [[[0.0; BATCH]; 2]; 3];
        for a in 0..3 {
            for j in 0..BATCH {
                f[a][0][j] = 1.0 - frac[a][j];
                f[a][1][j] = frac[a][j];
            }
        }
        let mut w = [[0.0; BATCH]; 8];
        for (k, wk) in w.iter_mut().enumerate() {
            for j in 0..BATCH {
                wk[j] = f[0][k & 1][j] * f[1][(k >> 1) & 1][j] * f[2][k >> 2][j];
            }
        }
        StencilBatch {
            first,
            w,
            offsets: self.offsets(),
        }
    }

    /// The corners' offsets from the base corner, `dx + dy·sy + dz·sz` (dx fastest).
    #[inline(always)]
    pub fn offsets(&self) -> [usize; 8] {
        let mut offsets = [0; 8];
        for (k, o) in offsets.iter_mut().enumerate() {
            *o = (k & 1) + ((k >> 1) & 1) * self.sy + (k >> 2) * self.sz;
        }
        offsets
    }
}

impl Stencil {
    /// Eq. (17) for a scalar field.
    #[inline]
    pub fn interpolate_scalar(&self, field: &ScalarField) -> f64 {
        (0..8).map(|k| self.w[k] * field.data[self.idx[k]]).sum()
    }

    /// Eq. (17) for a vector field.
    #[inline]
    pub fn interpolate_vector(&self, field: &VectorField) -> [f64; 3] {
        std::array::from_fn(|a| (0..8).map(|k| self.w[k] * field.comp[a][self.idx[k]]).sum())
    }

    /// Adds `w_j · value` to the 8 nodes of a scalar field.
    #[inline]
    pub fn spread_scalar(&self, field: &mut ScalarField, value: f64) {
        for k in 0..8 {
            field.data[self.idx[k]] += self.w[k] * value;
        }
    }

    /// Adds `w_j · value` to the 8 nodes of a vector field.
    #[inline]
    pub fn spread_vector(&self, field: &mut VectorField, value: [f64; 3]) {
        for a in 0..3 {
            for k in 0..8 {
                field.comp[a][self.idx[k]] += self.w[k] * value[a];
            }
        }
    }

    /// `Σ_j w_j²`: how much of what a particle distributes it reads back itself.
    #[inline(always)]
    pub fn self_overlap(&self) -> f64 {
        self_overlap(&self.w)
    }
}

/// `Σ_j w_j²` of stencil weights `w`, summed in corner order (the bits of `Iterator::sum`,
/// whose −0 start leaves the first term's), for one particle or a batch in lanes.
#[inline(always)]
pub fn self_overlap<R: Real>(w: &[R; 8]) -> R {
    w[1..].iter().fold(w[0] * w[0], |acc, &v| acc + v * v)
}

/// Copies the periodic images of the interior into the halo (`pairs` from
/// [`Grid::periodic_halo_pairs`]).
pub fn fill_halo(data: &mut [f64], pairs: &[(usize, usize)]) {
    fill_halo_from(data, pairs, 0);
}

/// [`fill_halo`] on a piece of an array that starts at index `base` (the pairs' indices are
/// the whole array's).
pub fn fill_halo_from(data: &mut [f64], pairs: &[(usize, usize)], base: usize) {
    for &(dst, src) in pairs {
        data[dst - base] = data[src - base];
    }
}

/// Adds every halo value onto the interior node it images and clears the halo.
pub fn fold_halo(data: &mut [f64], pairs: &[(usize, usize)]) {
    fold_halo_from(data, pairs, 0);
}

/// [`fold_halo`] on a piece of an array that starts at index `base` (the pairs' indices are
/// the whole array's).
pub fn fold_halo_from(data: &mut [f64], pairs: &[(usize, usize)], base: usize) {
    for &(dst, src) in pairs {
        data[src - base] += data[dst - base];
        data[dst - base] = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// `node_index` is the saturating conversion on every whole index below 2^52, and puts
    /// every value that is not one beyond any allocation (`usize` at least 2^51).
    #[test]
    fn node_indices_are_the_whole_numbers_and_nothing_else_fits() {
        let mut whole = vec![0.0, 1.0, 2.0, 49.0, 52.0 * 52.0 * 52.0, 1e9, 1e15];
        whole.extend((0..=52).map(|k| 2f64.powi(k) - 1.0));
        whole.extend((0..52).map(|k| 2f64.powi(k)));
        for v in whole {
            assert_eq!(node_index(v), v as i64 as usize, "{v}");
        }
        let outside = [
            -1.0,
            -2.0,
            -1e6,
            -TWO_52,
            -1e300,
            TWO_52,
            2.0 * TWO_52,
            1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -0.0,
        ];
        for v in outside {
            if v == 0.0 {
                // −0.0 is the whole number 0
                assert_eq!(node_index(v), 0);
            } else {
                assert!(node_index(v) >= 1 << 51, "{v}: {}", node_index(v));
            }
        }
    }

    fn grid() -> Grid {
        Grid::periodic_box([5, 4, 6])
    }

    fn position() -> impl Strategy<Value = [f64; 3]> {
        // uniform positions, plus positions exactly on nodes, on faces and next to the seam
        let n = [5.0, 4.0, 6.0];
        let coord = |l: f64| {
            prop_oneof![
                0.0..l,
                (0..(l as i32)).prop_map(|i| i as f64),
                Just(l - 1e-12),
                Just(0.0),
                (0..(l as i32)).prop_map(|i| i as f64 + 0.5),
            ]
        };
        (coord(n[0]), coord(n[1]), coord(n[2])).prop_map(|(x, y, z)| [x, y, z])
    }

    /// The stencil by integer indexing, as `grid.index` addresses nodes: the f64 index of
    /// [`stencil`] must give the same corners, and its fractions the same weights, bit for bit.
    fn stencil_by_integers(g: &Grid, x: [f64; 3]) -> Stencil {
        let local: [f64; 3] = std::array::from_fn(|a| x[a] - g.origin()[a] as f64);
        let base: [isize; 3] = std::array::from_fn(|a| local[a].floor() as isize);
        let frac: [f64; 3] = std::array::from_fn(|a| local[a] - base[a] as f64);
        let f: [[f64; 2]; 3] = std::array::from_fn(|a| [1.0 - frac[a], frac[a]]);
        Stencil {
            idx: std::array::from_fn(|k| {
                let d = [k & 1, (k >> 1) & 1, k >> 2].map(|d| d as isize);
                g.index(base[0] + d[0], base[1] + d[1], base[2] + d[2])
            }),
            w: std::array::from_fn(|k| f[0][k & 1] * f[1][(k >> 1) & 1] * f[2][k >> 2]),
        }
    }

    #[test]
    fn a_negative_zero_coordinate_has_the_weights_of_zero() {
        let g = grid();
        let s = stencil(&g, [-0.0, 1.5, 2.0]);
        let t = stencil_by_integers(&g, [0.0, 1.5, 2.0]);
        assert_eq!(s.idx, t.idx);
        // the x fraction keeps the sign of −0.0 − 0: −0.0; its weights are ±0 or the others
        for k in 0..8 {
            assert_eq!(s.w[k].abs().to_bits(), t.w[k].abs().to_bits());
        }
        // a subdomain's halo-adjacent position (local coordinate in [−1, 0))
        let slab = Grid::z_slab([5, 4, 6], 2, 3);
        let below = [1.25, 0.5, 1.75];
        assert_eq!(stencil(&slab, below), stencil_by_integers(&slab, below));
    }

    proptest! {
        #[test]
        fn corners_and_weights_are_those_of_integer_indexing(x in position()) {
            let g = grid();
            let (s, t) = (stencil(&g, x), stencil_by_integers(&g, x));
            prop_assert_eq!(s.idx, t.idx);
            prop_assert_eq!(s.w.map(f64::to_bits), t.w.map(f64::to_bits));
        }

        #[test]
        fn batched_stencils_equal_the_single_ones_bit_for_bit(
            xs in proptest::array::uniform8(position()),
            on_slab in any::<bool>(),
        ) {
            // a whole box, or a slab of a decomposition (positions up to a plane below it)
            let g = if on_slab { Grid::z_slab([5, 4, 6], 2, 3) } else { grid() };
            let map = StencilMap::new(&g);
            let xs = xs.map(|x| if on_slab { [x[0], x[1], x[2] * 0.5 + 1.0] } else { x });
            let batch = map.stencils(std::array::from_fn(|a| xs.map(|x| x[a])));
            for (j, x) in xs.into_iter().enumerate() {
                let (b, s) = (batch.get(j), map.stencil(x));
                prop_assert_eq!(b.idx, s.idx);
                prop_assert_eq!(b.w.map(f64::to_bits), s.w.map(f64::to_bits));
            }
        }

        #[test]
        fn weights_are_non_negative_and_sum_to_one(x in position()) {
            let s = stencil(&grid(), x);
            prop_assert!(s.w.iter().all(|&w| w >= 0.0));
            prop_assert!((s.w.iter().sum::<f64>() - 1.0).abs() < 1e-14);
        }

        #[test]
        fn linear_fields_are_interpolated_exactly(x in position(), a in -1.0f64..1.0, b in -1.0f64..1.0, c in -1.0f64..1.0) {
            // a field linear in each coordinate within one cell (the halo holds the continued
            // field, which is what the periodic image of a linear field is up to the seam jump)
            let g = grid();
            let mut f = ScalarField::filled(&g, 0.0);
            let h = g.halo() as isize;
            let n = g.n();
            for z in -h..n[2] as isize + h {
                for y in -h..n[1] as isize + h {
                    for xx in -h..n[0] as isize + h {
                        f.data[g.index(xx, y, z)] = 0.3 + a * xx as f64 + b * y as f64 + c * z as f64 + a * b * (xx * y) as f64;
                    }
                }
            }
            let s = stencil(&g, x);
            let exact = 0.3 + a * x[0] + b * x[1] + c * x[2] + a * b * x[0] * x[1];
            prop_assert!((s.interpolate_scalar(&f) - exact).abs() < 1e-12);
        }

        #[test]
        fn distribution_conserves_what_it_distributes(xs in proptest::collection::vec(position(), 1..20), v in proptest::array::uniform3(-1.0f64..1.0)) {
            let g = grid();
            let pairs = g.periodic_halo_pairs();
            let mut f = VectorField::filled(&g, [0.0; 3]);
            let mut vol = ScalarField::filled(&g, 0.0);
            for x in &xs {
                let s = stencil(&g, *x);
                s.spread_vector(&mut f, v);
                s.spread_scalar(&mut vol, 0.01);
            }
            for a in 0..3 {
                fold_halo(&mut f.comp[a], &pairs);
            }
            fold_halo(&mut vol.data, &pairs);
            let n = xs.len() as f64;
            for a in 0..3 {
                let total: f64 = f.comp[a].iter().sum();
                prop_assert!((total - n * v[a]).abs() < 1e-12);
                // nothing left in the halo
                prop_assert!(pairs.iter().all(|&(h, _)| f.comp[a][h] == 0.0));
            }
            prop_assert!((vol.data.iter().sum::<f64>() - 0.01 * n).abs() < 1e-14);
        }
    }

    #[test]
    fn on_a_node_all_weight_goes_to_that_node() {
        let g = grid();
        let s = stencil(&g, [2.0, 3.0, 0.0]);
        assert_eq!(s.w[0], 1.0);
        assert_eq!(s.idx[0], g.interior_index(2, 3, 0));
        assert_eq!(s.self_overlap(), 1.0);
        // cell centre: 8 × 1/8, overlap 1/8
        let s = stencil(&g, [2.5, 0.5, 5.5]);
        assert!(s.w.iter().all(|&w| (w - 0.125).abs() < 1e-15));
        assert!((s.self_overlap() - 0.125).abs() < 1e-15);
    }
}
