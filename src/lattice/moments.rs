//! The moment basis of Eqs. (A13)–(A15): the 18 basis functions of (A14), the normalisation
//! factors the printed table leaves out, the matrix `E` and its exact inverse.
//!
//! Populations and moments are related by Eq. (A13),
//! `N_i = (m_i/24) Σ_k E_ik α_k`, with the moment vector `α` ordered as in (A15):
//! `ρ, j_x, j_y, j_z, xx, xy, yy, xz, yz, zz, T1..T6, F1, F2` (0-based index `k` below).
//!
//! Two readings of the appendix are fixed here (scheme note §2, §8.1–8.2):
//! * (A14) lists the *shapes* of the basis functions. The normalised matrix is
//!   `E_ik = factor_k · φ_k(c_i)` with factors `1` (ρ), `2` (j), `3/2` (xx, yy, zz) and
//!   `6` (xy, xz, yz); only then does `N = (m/24)·E·α` reproduce Eq. (12) and (A5).
//! * The basis is *not* orthogonal: the weighted Gram matrix has the off-diagonal entries
//!   `-8` between xx, yy and zz. The inverse is therefore not `Eᵀ` over the norms; it is the
//!   set of dual rows `d_k(c_i)` given by [`dual_row`], exact in rational arithmetic.

use super::velocities::{c_f64, M, M_SUM, Q};
use nalgebra::SMatrix;

/// An 18×18 matrix (nalgebra, stack allocated).
pub type Matrix18 = SMatrix<f64, Q, Q>;

/// Number of moments (equal to the number of velocities).
pub const NM: usize = Q;

/// Index of the density moment `ρ`.
pub const RHO: usize = 0;
/// Indices of the momentum moments `j_x, j_y, j_z`.
pub const J: [usize; 3] = [1, 2, 3];
/// Indices of the second-order moments in the order `xx, xy, yy, xz, yz, zz` of (A15).
pub const PI: [usize; 6] = [4, 5, 6, 7, 8, 9];
/// For each of the six second-order moments of [`PI`], the Cartesian pair `(a, b)`.
pub const PI_PAIRS: [(usize, usize); 6] = [(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)];
/// Index of the second-order moment for the Cartesian pair `(a, b)` (symmetric).
pub const PI_INDEX: [[usize; 3]; 3] = [[4, 5, 7], [5, 6, 8], [7, 8, 9]];
/// Indices of the six third-order non-hydrodynamic ("ghost") moments `T1..T6`.
pub const T: [usize; 6] = [10, 11, 12, 13, 14, 15];
/// Indices of the two fourth-order ghost moments `F1, F2`.
pub const F: [usize; 2] = [16, 17];

/// Names of the moments, for diagnostics.
pub const NAMES: [&str; NM] = [
    "rho", "jx", "jy", "jz", "xx", "xy", "yy", "xz", "yz", "zz", "T1", "T2", "T3", "T4", "T5",
    "T6", "F1", "F2",
];

/// The basis function `φ_k(c)` exactly as printed in Eq. (A14) (without normalisation).
pub fn basis_function(k: usize, c: [f64; 3]) -> f64 {
    let [x, y, z] = c;
    match k {
        0 => 1.0,
        1 => x,
        2 => y,
        3 => z,
        4 => 2.0 * x * x - 1.0,
        5 => x * y,
        6 => 2.0 * y * y - 1.0,
        7 => x * z,
        8 => y * z,
        9 => 2.0 * z * z - 1.0,
        10 => x * (3.0 * y * y - 1.0),
        11 => y * (3.0 * x * x - 1.0),
        12 => x * (2.0 * z * z + y * y - 1.0),
        13 => y * (2.0 * z * z + x * x - 1.0),
        14 => z * (3.0 * x * x + 3.0 * y * y - 2.0),
        15 => z * (y * y - x * x),
        16 => 3.0 * (x * x - y * y).powi(2) - 2.0,
        17 => (x * x - y * y) * (1.0 - 2.0 * z * z),
        _ => panic!("moment index {k} out of range 0..18"),
    }
}

/// The normalisation factor of mode `k` missing from the printed (A14) (scheme note §2):
/// 1 for ρ and the ghosts, 2 for j, 3/2 for xx/yy/zz, 6 for xy/xz/yz.
pub const fn normalisation(k: usize) -> f64 {
    match k {
        1..=3 => 2.0,
        4 | 6 | 9 => 1.5,
        5 | 7 | 8 => 6.0,
        _ => 1.0,
    }
}

/// The dual row `d_k(c)`: `α_k = Σ_i N_i d_k(c_i)` inverts Eq. (A13) exactly (scheme note §2,
/// last column). For xx/yy/zz it is `c_a² + |c|² − 2` because the basis is not orthogonal.
pub fn dual_row(k: usize, c: [f64; 3]) -> f64 {
    let [x, y, z] = c;
    let c2 = x * x + y * y + z * z;
    match k {
        0 => 1.0,
        1 => x,
        2 => y,
        3 => z,
        4 => x * x + c2 - 2.0,
        5 => x * y,
        6 => y * y + c2 - 2.0,
        7 => x * z,
        8 => y * z,
        9 => z * z + c2 - 2.0,
        10 | 11 | 14 => basis_function(k, c),
        12 | 13 | 15 => 3.0 * basis_function(k, c),
        16 => 0.5 * basis_function(k, c),
        17 => 1.5 * basis_function(k, c),
        _ => panic!("moment index {k} out of range 0..18"),
    }
}

/// The normalised matrix `E_ik = factor_k · φ_k(c_i)` (row = velocity `i`, column = mode `k`).
pub fn e_matrix() -> Matrix18 {
    Matrix18::from_fn(|i, k| normalisation(k) * basis_function(k, c_f64(i)))
}

/// The map from moments to populations of Eq. (A13): `N = P·α` with `P_ik = (m_i/24) E_ik`.
pub fn moments_to_populations() -> Matrix18 {
    let e = e_matrix();
    Matrix18::from_fn(|i, k| M[i] / M_SUM * e[(i, k)])
}

/// The exact inverse of [`moments_to_populations`]: `α = D·N` with `D_ki = d_k(c_i)`.
pub fn populations_to_moments() -> Matrix18 {
    Matrix18::from_fn(|k, i| dual_row(k, c_f64(i)))
}

/// The weighted Gram matrix of the printed basis functions, `G_kl = Σ_i m_i φ_k(c_i) φ_l(c_i)`.
pub fn gram_matrix() -> Matrix18 {
    Matrix18::from_fn(|k, l| {
        (0..Q)
            .map(|i| M[i] * basis_function(k, c_f64(i)) * basis_function(l, c_f64(i)))
            .sum()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;

    /// Weighted norms n_k of the printed basis functions (scheme note §2, column n_k).
    const NORMS: [f64; NM] = [
        24.0, 12.0, 12.0, 12.0, 24.0, 4.0, 24.0, 4.0, 4.0, 24.0, 24.0, 24.0, 8.0, 8.0, 24.0, 8.0,
        48.0, 16.0,
    ];

    #[test]
    fn gram_matrix_has_the_documented_norms_and_is_not_diagonal() {
        let g = gram_matrix();
        for k in 0..NM {
            for l in 0..NM {
                let diag_pair = [4, 6, 9].contains(&k) && [4, 6, 9].contains(&l) && k != l;
                let expected = if k == l {
                    NORMS[k]
                } else if diag_pair {
                    -8.0
                } else {
                    0.0
                };
                assert_eq!(
                    g[(k, l)],
                    expected,
                    "Gram entry ({}, {})",
                    NAMES[k],
                    NAMES[l]
                );
            }
        }
    }

    #[test]
    fn dual_rows_are_the_exact_inverse() {
        let p = moments_to_populations();
        let d = populations_to_moments();
        let id = Matrix18::identity();
        assert_abs_diff_eq!(d * p, id, epsilon = 1e-15);
        assert_abs_diff_eq!(p * d, id, epsilon = 1e-15);
        // and agrees with a numerical inverse
        let numerical = p.try_inverse().expect("E is invertible");
        assert_abs_diff_eq!(numerical, d, epsilon = 1e-12);
    }

    /// The explicit inverse for two directions given in the scheme note §2 (a check of the
    /// factors against an independent implementation).
    #[test]
    fn explicit_inverse_rows_match_the_note() {
        let p = moments_to_populations();
        // N_{+x} = (2/24)[ρ + 2j_x + 1.5(α_xx − α_yy − α_zz) − T1 − T3 + F1 + F2]
        let mut row = [0.0; NM];
        row[0] = 1.0;
        row[1] = 2.0;
        row[4] = 1.5;
        row[6] = -1.5;
        row[9] = -1.5;
        row[10] = -1.0;
        row[12] = -1.0;
        row[16] = 1.0;
        row[17] = 1.0;
        for k in 0..NM {
            assert_abs_diff_eq!(p[(0, k)], 2.0 / 24.0 * row[k], epsilon = 1e-16);
        }
        // N_{(+x,+y)} = (1/24)[ρ + 2j_x + 2j_y + 1.5(α_xx + α_yy − α_zz) + 6α_xy + 2T1 + 2T2 − 2F1]
        let mut row = [0.0; NM];
        row[0] = 1.0;
        row[1] = 2.0;
        row[2] = 2.0;
        row[4] = 1.5;
        row[6] = 1.5;
        row[9] = -1.5;
        row[5] = 6.0;
        row[10] = 2.0;
        row[11] = 2.0;
        row[16] = -2.0;
        for k in 0..NM {
            assert_abs_diff_eq!(p[(6, k)], 1.0 / 24.0 * row[k], epsilon = 1e-16);
        }
    }
}
