//! The 18-velocity projection of the four-dimensional face-centred-hyper-cubic (FCHC) lattice
//! (Sec. II.A of Sungkorn & Derksen 2012; Somers 1993).
//!
//! Six face neighbours `(±1,0,0), (0,±1,0), (0,0,±1)` carry the multiplicity `m_i = 2` (each is
//! the projection of two 4D vectors `(c, ±1)`), twelve edge neighbours `(±1,±1,0), ...` carry
//! `m_i = 1`. There is no rest population and `Σ m_i = 24`.
//!
//! Ordering used throughout the crate: faces first, then edges, and every direction is followed
//! by its opposite, so that `opposite(i) == i ^ 1`.

/// Number of discrete velocities.
pub const Q: usize = 18;

/// The discrete velocities `c_i`, in lattice units (`h = Δt = 1`).
pub const C: [[i32; 3]; Q] = [
    [1, 0, 0],
    [-1, 0, 0],
    [0, 1, 0],
    [0, -1, 0],
    [0, 0, 1],
    [0, 0, -1],
    [1, 1, 0],
    [-1, -1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [1, 0, 1],
    [-1, 0, -1],
    [1, 0, -1],
    [-1, 0, 1],
    [0, 1, 1],
    [0, -1, -1],
    [0, 1, -1],
    [0, -1, 1],
];

/// FCHC multiplicities `m_i` (2 for faces, 1 for edges); the lattice weights are `m_i / 24`.
pub const M: [f64; Q] = [
    2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0,
];

/// Sum of the multiplicities, `Σ m_i = 24` (Eq. A1).
pub const M_SUM: f64 = 24.0;

/// Lattice speed of sound squared, `c_s² = Σ (m_i/24) c_ix² = 1/2`; the pressure is `P = ρ/2`
/// in the incompressible limit (Eq. A6).
pub const CS2: f64 = 0.5;

/// Index of the velocity opposite to `i` (`c_opposite(i) = −c_i`).
#[inline]
pub const fn opposite(i: usize) -> usize {
    i ^ 1
}

/// The velocity `c_i` as floating-point components.
#[inline]
pub fn c_f64(i: usize) -> [f64; 3] {
    [C[i][0] as f64, C[i][1] as f64, C[i][2] as f64]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Σ over i of m_i times the product of the listed components of c_i.
    fn lattice_sum(components: &[usize]) -> f64 {
        (0..Q)
            .map(|i| M[i] * components.iter().map(|&a| C[i][a] as f64).product::<f64>())
            .sum()
    }

    fn delta(a: usize, b: usize) -> f64 {
        if a == b {
            1.0
        } else {
            0.0
        }
    }

    #[test]
    fn opposite_pairs() {
        for i in 0..Q {
            let j = opposite(i);
            assert_ne!(i, j);
            for a in 0..3 {
                assert_eq!(C[i][a], -C[j][a]);
            }
            assert_eq!(M[i], M[j]);
        }
    }

    #[test]
    fn velocities_are_the_fchc_projection() {
        for i in 0..Q {
            let norm2: i32 = C[i].iter().map(|c| c * c).sum();
            let expected_m = if norm2 == 1 { 2.0 } else { 1.0 };
            assert!(norm2 == 1 || norm2 == 2);
            assert_eq!(M[i], expected_m);
        }
        // all distinct
        for i in 0..Q {
            for j in 0..i {
                assert_ne!(C[i], C[j]);
            }
        }
    }

    /// Eq. (A1): the lattice sums up to fourth order.
    #[test]
    fn lattice_sums_eq_a1() {
        assert_eq!(lattice_sum(&[]), 24.0);
        for a in 0..3 {
            assert_eq!(lattice_sum(&[a]), 0.0);
            for b in 0..3 {
                assert_eq!(lattice_sum(&[a, b]), 12.0 * delta(a, b));
                for c in 0..3 {
                    assert_eq!(lattice_sum(&[a, b, c]), 0.0);
                    for d in 0..3 {
                        let expected = 4.0
                            * (delta(a, b) * delta(c, d)
                                + delta(a, c) * delta(b, d)
                                + delta(a, d) * delta(b, c));
                        assert_eq!(lattice_sum(&[a, b, c, d]), expected);
                    }
                }
            }
        }
        // c_s² = 1/2 and the fourth-moment coefficient w4 = 1/6 (not c_s⁴ = 1/4): scheme note §1.
        assert_eq!(lattice_sum(&[0, 0]) / M_SUM, CS2);
        assert_eq!(lattice_sum(&[0, 0, 1, 1]) / M_SUM, 1.0 / 6.0);
    }
}
