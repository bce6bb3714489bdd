//! Particles in structure-of-arrays storage, periodic wrapping and deterministic placement.
//!
//! Positions are in lattice units with node `i` at coordinate `i`; the periodic box is
//! `[0, L)³` with `L` the number of nodes per side.

use crate::memory::PlacedArray;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The Lagrangian particles (Eqs. 15–16), one array per component.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Particles {
    /// Positions `x_p`, in `[0, L)` per component.
    pub x: [PlacedArray; 3],
    /// Velocities `V`.
    pub v: [PlacedArray; 3],
    /// Force each particle gave the fluid in the last step (the negative of its interphase
    /// force), kept for the self-interaction correction.
    pub fluid_force: [PlacedArray; 3],
    /// Identity of each particle (its index at creation); the storage order may change when the
    /// fast path sorts the particles by cell.
    pub id: Vec<u32>,
}

impl Particles {
    /// Particles at rest at the given positions (wrapped into the box).
    pub fn at_rest(positions: &[[f64; 3]], box_length: [f64; 3]) -> Self {
        let n = positions.len();
        let mut x = [0; 3].map(|_| PlacedArray::new(n, 0.0));
        for (p, pos) in positions.iter().enumerate() {
            for a in 0..3 {
                x[a][p] = wrap(pos[a], box_length[a]);
            }
        }
        Self {
            x,
            v: [0; 3].map(|_| PlacedArray::new(n, 0.0)),
            fluid_force: [0; 3].map(|_| PlacedArray::new(n, 0.0)),
            id: (0..n as u32).collect(),
        }
    }

    /// Reorders the particles: position `k` receives the particle now at `order[k]`.
    pub fn permute(&mut self, order: &[u32]) {
        let gather = |v: &PlacedArray| {
            let mut out = PlacedArray::new(order.len(), 0.0);
            for (o, &i) in out.iter_mut().zip(order) {
                *o = v[i as usize];
            }
            out
        };
        // the arrays on the thread pool, each gathered whole
        let arrays = self
            .x
            .iter_mut()
            .chain(&mut self.v)
            .chain(&mut self.fluid_force);
        let mut arrays: Vec<&mut PlacedArray> = arrays.collect();
        arrays.par_iter_mut().for_each(|a| **a = gather(a));
        let id = &self.id;
        self.id = order.par_iter().map(|&i| id[i as usize]).collect();
    }

    /// The storage indices of the particles in order of their ids.
    pub fn id_order(&self) -> Vec<usize> {
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_unstable_by_key(|&k| self.id[k]);
        order
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x[0].len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Position of particle `p`.
    pub fn position(&self, p: usize) -> [f64; 3] {
        [self.x[0][p], self.x[1][p], self.x[2][p]]
    }

    /// Velocity of particle `p`.
    pub fn velocity(&self, p: usize) -> [f64; 3] {
        [self.v[0][p], self.v[1][p], self.v[2][p]]
    }
}

/// The three component arrays of a per-particle vector (`x`, `v`, `fluid_force`) cut to one
/// length `n`: indexed together, a particle's three components then take one bounds check
/// instead of three (issue #16).
#[inline]
pub fn components(arrays: &[PlacedArray; 3], n: usize) -> [&[f64]; 3] {
    std::array::from_fn(|a| &arrays[a][..n])
}

/// `x` wrapped into `[0, l)`, robust to the rounding of `rem_euclid` onto `l` itself.
#[inline]
pub fn wrap(x: f64, l: f64) -> f64 {
    // one box away (the usual case): the same value as `rem_euclid`, without a division
    // (x + l rounds as rem_euclid's correction does; x − l is exact for l ≤ x ≤ 2l)
    let w = if (0.0..l).contains(&x) {
        x
    } else if (-l..0.0).contains(&x) {
        x + l
    } else if (l..2.0 * l).contains(&x) {
        x - l
    } else {
        x.rem_euclid(l)
    };
    if w >= l {
        0.0
    } else {
        w
    }
}

/// How particles are placed at the start.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Placement {
    /// Statistically uniform random positions (independent, Poisson-like), PCG-64 from `seed`.
    Random {
        /// Seed of the generator.
        seed: u64,
    },
    /// A face-centred-cubic arrangement (all nearest neighbours at the same distance): `n³`
    /// cubic unit cells of four particles, `n` chosen so that `4n³` is closest to the
    /// requested number; shifted by `offset` (in units of the cell edge) from the origin.
    FaceCentredCubic {
        /// Shift of the whole arrangement, in units of the FCC cell edge.
        offset: [f64; 3],
    },
}

/// Positions of `count` particles in a cubic box of side `l` (for FCC, `count` is rounded to
/// the nearest `4n³`; the number placed is the length of the result).
pub fn place(placement: Placement, count: usize, l: f64) -> Vec<[f64; 3]> {
    match placement {
        Placement::Random { seed } => {
            let mut rng = Pcg64::seed_from_u64(seed);
            (0..count)
                .map(|_| [0; 3].map(|_| wrap(l * rng.random::<f64>(), l)))
                .collect()
        }
        Placement::FaceCentredCubic { offset } => {
            let n = fcc_cells_per_side(count);
            let a = l / n as f64;
            let basis = [
                [0.0, 0.0, 0.0],
                [0.5, 0.5, 0.0],
                [0.5, 0.0, 0.5],
                [0.0, 0.5, 0.5],
            ];
            let mut out = Vec::with_capacity(4 * n * n * n);
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        for b in &basis {
                            let cell = [i, j, k];
                            out.push(std::array::from_fn(|c| {
                                wrap((cell[c] as f64 + b[c] + offset[c]) * a, l)
                            }));
                        }
                    }
                }
            }
            out
        }
    }
}

/// FCC cells per side whose `4n³` particles are closest to `count` (at least 1).
pub fn fcc_cells_per_side(count: usize) -> usize {
    let n = ((count as f64 / 4.0).cbrt().round() as usize).max(1);
    // the rounding of the cube root may miss the closest cube by one
    [n.saturating_sub(1).max(1), n, n + 1]
        .into_iter()
        .min_by_key(|&m| (4 * m * m * m).abs_diff(count))
        .expect("non-empty")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping_stays_inside() {
        assert_eq!(wrap(-1e-18, 10.0), 0.0);
        assert_eq!(wrap(10.0, 10.0), 0.0);
        assert!((wrap(-0.5, 10.0) - 9.5).abs() < 1e-15);
        assert!((wrap(23.25, 10.0) - 3.25).abs() < 1e-14);
    }

    proptest::proptest! {
        #[test]
        fn wrap_equals_the_euclidean_remainder(x in -40.0f64..50.0, l in 1.0f64..20.0) {
            let reference = {
                let w = x.rem_euclid(l);
                if w >= l { 0.0 } else { w }
            };
            // equal values (a zero may differ in sign only)
            proptest::prop_assert!(wrap(x, l) == reference);
        }
    }

    #[test]
    fn random_placement_is_deterministic_and_uniform() {
        let a = place(Placement::Random { seed: 9 }, 20_000, 16.0);
        let b = place(Placement::Random { seed: 9 }, 20_000, 16.0);
        assert_eq!(a, b);
        let c = place(Placement::Random { seed: 10 }, 20_000, 16.0);
        assert_ne!(a, c);
        // mean 8 ± 3σ (σ = 16/√12/√n) per component
        for k in 0..3 {
            let mean = a.iter().map(|p| p[k]).sum::<f64>() / a.len() as f64;
            assert!((mean - 8.0).abs() < 3.0 * 16.0 / 12f64.sqrt() / (a.len() as f64).sqrt());
            assert!(a.iter().all(|p| (0.0..16.0).contains(&p[k])));
        }
    }

    #[test]
    fn fcc_has_equal_nearest_neighbour_distances() {
        let l = 12.0;
        let pos = place(
            Placement::FaceCentredCubic {
                offset: [0.1, 0.2, 0.3],
            },
            108,
            l,
        );
        assert_eq!(pos.len(), 108); // 4·3³
        let a = l / 3.0;
        let expected = a / 2f64.sqrt();
        for p in &pos {
            let mut dists: Vec<f64> = pos
                .iter()
                .map(|q| {
                    (0..3)
                        .map(|k| {
                            let d = (p[k] - q[k]).abs();
                            d.min(l - d).powi(2)
                        })
                        .sum::<f64>()
                        .sqrt()
                })
                .filter(|d| *d > 1e-9)
                .collect();
            dists.sort_by(f64::total_cmp);
            // 12 nearest neighbours at a/√2, the next at a
            for d in &dists[..12] {
                assert!((d - expected).abs() < 1e-12);
            }
            assert!(dists[12] > expected * 1.4);
        }
        assert_eq!(fcc_cells_per_side(1), 1);
        assert_eq!(fcc_cells_per_side(4 * 27), 3);
        assert_eq!(fcc_cells_per_side(4 * 64 + 10), 4);
    }
}
