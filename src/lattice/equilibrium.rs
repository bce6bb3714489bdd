//! The multi-scale expansion of the populations, Eq. (12), the collision operator of Eq. (A11),
//! and the solution vectors `α^±` of Eq. (A15).
//!
//! These are the *analytic* objects the scheme is derived from. The time-marching code does not
//! evaluate them per node (it relaxes moments, see `fluid::collision`); they are used to
//! initialise populations from macroscopic fields and to test the basis.

use super::moments::{NM, PI, PI_PAIRS};
use super::velocities::{c_f64, M, M_SUM};

/// Which side of the collision a solution vector of (A15) describes (scheme note §3):
/// `Minus` = arriving (pre-collision) populations, `Plus` = leaving (post-collision) ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    /// `α⁻`: the populations that arrive at the node (lower signs of Eq. A15).
    Minus,
    /// `α⁺`: the populations that leave the node (upper signs of Eq. A15).
    Plus,
}

impl Side {
    fn sign(self) -> f64 {
        match self {
            Side::Minus => -1.0,
            Side::Plus => 1.0,
        }
    }
}

/// Macroscopic state at a node from which `α^±` is built.
#[derive(Clone, Copy, Debug, Default)]
pub struct NodeState {
    /// Node-centred density `ρ_l` (time t).
    pub rho: f64,
    /// Node velocity `u`.
    pub u: [f64; 3],
    /// Velocity gradient, `grad_u[a][b] = ∂_a u_b`.
    pub grad_u: [[f64; 3]; 3],
    /// Body-force density `f` acting at the node.
    pub force: [f64; 3],
    /// Mass source `f^φ` (Eq. 7).
    pub mass_source: f64,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Strain rate `S_ab = ∂_a u_b + ∂_b u_a` from a velocity gradient.
pub fn strain_from_gradient(grad_u: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut s = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            s[a][b] = grad_u[a][b] + grad_u[b][a];
        }
    }
    s
}

/// Eq. (12): `N_i = (m_i ρ/24){1 + 2c·u + 3(c·u)² − (3/2)u² − 6ν[(c·∇)(c·u) − ½∇·u]}`.
pub fn population_eq12(i: usize, s: &NodeState, nu: f64) -> f64 {
    let c = c_f64(i);
    let cu = dot(c, s.u);
    let u2 = dot(s.u, s.u);
    let (ccgrad, div) = gradient_terms(c, &s.grad_u);
    M[i] * s.rho / M_SUM
        * (1.0 + 2.0 * cu + 3.0 * cu * cu - 1.5 * u2 - 6.0 * nu * (ccgrad - 0.5 * div))
}

/// Eq. (A11): `Ω_i = (m_i ρ/12)[(c·∇)(c·u) − ½∇·u] + (m_i/12) c·f + (m_i/24)(1 + 2c·u) f^φ`.
pub fn collision_a11(i: usize, s: &NodeState) -> f64 {
    let c = c_f64(i);
    let (ccgrad, div) = gradient_terms(c, &s.grad_u);
    M[i] * s.rho / 12.0 * (ccgrad - 0.5 * div)
        + M[i] / 12.0 * dot(c, s.force)
        + M[i] / 24.0 * (1.0 + 2.0 * dot(c, s.u)) * s.mass_source
}

/// `(c·∇)(c·u) = c_a c_b ∂_a u_b` and `∇·u`.
fn gradient_terms(c: [f64; 3], g: &[[f64; 3]; 3]) -> (f64, f64) {
    let mut ccgrad = 0.0;
    for a in 0..3 {
        for b in 0..3 {
            ccgrad += c[a] * c[b] * g[a][b];
        }
    }
    (ccgrad, g[0][0] + g[1][1] + g[2][2])
}

/// Eq. (A15): the solution vector `α^±` (ghost moments `T = F = 0`).
///
/// `ρ ± f^φ/2`, `ρu ± f/2 ± u f^φ/2`, and `ρ u_a u_b + ρ((±1 − 6ν)/6) S_ab` for the six
/// second-order moments, with `S_ab = ∂_a u_b + ∂_b u_a` (diagonal: `2∂_a u_a`).
pub fn solution_vector_a15(side: Side, s: &NodeState, nu: f64) -> [f64; NM] {
    let pm = side.sign();
    let mut alpha = [0.0; NM];
    alpha[0] = s.rho + pm * 0.5 * s.mass_source;
    for a in 0..3 {
        alpha[1 + a] = s.rho * s.u[a] + pm * 0.5 * s.force[a] + pm * 0.5 * s.u[a] * s.mass_source;
    }
    let strain = strain_from_gradient(&s.grad_u);
    for (m, &(a, b)) in PI_PAIRS.iter().enumerate() {
        alpha[PI[m]] = s.rho * s.u[a] * s.u[b] + s.rho * (pm - 6.0 * nu) / 6.0 * strain[a][b];
    }
    alpha
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::moments::moments_to_populations;
    use crate::lattice::velocities::Q;
    use proptest::prelude::*;

    fn node_state() -> impl Strategy<Value = (NodeState, f64)> {
        (
            0.5f64..2.0,
            proptest::array::uniform3(-0.1f64..0.1),
            proptest::array::uniform3(proptest::array::uniform3(-0.05f64..0.05)),
            proptest::array::uniform3(-1e-3f64..1e-3),
            -1e-3f64..1e-3,
            1e-4f64..0.5,
        )
            .prop_map(|(rho, u, grad_u, force, mass_source, nu)| {
                (
                    NodeState {
                        rho,
                        u,
                        grad_u,
                        force,
                        mass_source,
                    },
                    nu,
                )
            })
    }

    proptest! {
        /// With the normalisation factors, `N = (m/24)·E·α^±` reproduces Eq. (12) ± Ω/2 of
        /// Eq. (A11) exactly (scheme note §2), for random ρ, u, strain, force and mass source.
        #[test]
        fn solution_vectors_reproduce_eq12_and_a11((s, nu) in node_state()) {
            let p = moments_to_populations();
            for side in [Side::Minus, Side::Plus] {
                let alpha = nalgebra::SVector::<f64, 18>::from(solution_vector_a15(side, &s, nu));
                let n = p * alpha;
                for i in 0..Q {
                    let expected = population_eq12(i, &s, nu) + side.sign() * 0.5 * collision_a11(i, &s);
                    prop_assert!((n[i] - expected).abs() < 1e-15, "i = {i}: {} vs {}", n[i], expected);
                }
            }
        }

        /// The second moment of Eq. (12) is Eq. (A5): ρ/2[1 − ½u²]δ + ρuu − ρν[∇u + ∇uᵀ] + ½ρν(∇·u)δ.
        #[test]
        fn second_moment_is_a5((s, nu) in node_state()) {
            for a in 0..3 {
                for b in 0..3 {
                    let pi: f64 = (0..Q).map(|i| {
                        let c = c_f64(i);
                        c[a] * c[b] * population_eq12(i, &s, nu)
                    }).sum();
                    let u2 = dot(s.u, s.u);
                    let div = s.grad_u[0][0] + s.grad_u[1][1] + s.grad_u[2][2];
                    let kd = if a == b { 1.0 } else { 0.0 };
                    let expected = 0.5 * s.rho * (1.0 - 0.5 * u2) * kd + s.rho * s.u[a] * s.u[b]
                        - s.rho * nu * (s.grad_u[a][b] + s.grad_u[b][a]) + 0.5 * s.rho * nu * div * kd;
                    prop_assert!((pi - expected).abs() < 1e-15);
                }
            }
        }
    }
}
