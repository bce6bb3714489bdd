//! The collision of the Somers / Eggels–Somers scheme in moment space (Appendix A, Eq. A15),
//! in the formula-consistent reading of `../shared/notes/scheme.md` §4.
//!
//! One collision maps the moments of the *arriving* populations `α⁻` to those of the *leaving*
//! populations `α⁺` (scheme note §3: "−" = pre-collision, "+" = post-collision; the appendix's
//! closing narrative has the labels the other way round, which is unconditionally unstable).

use crate::lattice::moments::{F, J, NM, PI, PI_PAIRS, RHO, T};
use thiserror::Error;

/// Reference density `ρ₀` of the storage (the lattice unit of density). Populations are stored
/// as deviations `N_i − (m_i/24)ρ₀` from the fluid at rest, and the density moment as
/// `α_ρ − ρ₀`, so that round-off scales with the (tiny) deviations rather than with `ρ₀`: at
/// the paper's velocities (~1e-4) this keeps the momentum budget exact to ~1e-20 per node.
/// The rest state has `α = (ρ₀, 0, …, 0)`, so only the density moment carries the offset.
pub const RHO0: f64 = 1.0;

/// Parameters of the collision that do not vary from node to node.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SchemeParams {
    /// Kinematic viscosity `ν` in lattice units. It is exactly the `ν_l` of Eq. (A15):
    /// `s_ν = 2/(1+6ν)`, `τ = 1/2 + 3ν` (scheme note §5; *not* `c_s²(τ − 1/2)`).
    pub nu: f64,
    /// Third-order ghosts: `T⁺ = g3 · T⁻`. The paper's "T⁺ = −0.8 T⁻" read as
    /// post = −0.8 × pre (scheme note §6, §8.4; the reverse reading has |λ| = 1.25).
    pub third_order_ghost: f64,
    /// Fourth-order ghosts: `F⁺ = g4 · F⁻`; the paper sets them to zero (`g4 = 0`).
    pub fourth_order_ghost: f64,
}

impl SchemeParams {
    /// The paper's scheme (App. A) with viscosity `nu`: `g3 = −0.8`, `g4 = 0`.
    pub fn paper(nu: f64) -> Self {
        Self {
            nu,
            third_order_ghost: -0.8,
            fourth_order_ghost: 0.0,
        }
    }

    /// Checks that the parameters describe a scheme that can run at all: `ν > 0` and finite
    /// (`s_ν = 2/(1+6ν) ∈ (0, 2)`), and ghost factors with magnitude below one (a factor of
    /// magnitude ≥ 1 does not damp the ghosts; scheme note §7d, variant C).
    pub fn validate(&self) -> Result<(), SchemeError> {
        if !(self.nu.is_finite() && self.nu > 0.0) {
            return Err(SchemeError::Viscosity(self.nu));
        }
        for (name, g) in [
            ("third_order_ghost", self.third_order_ghost),
            ("fourth_order_ghost", self.fourth_order_ghost),
        ] {
            if !(g.is_finite() && g.abs() < 1.0) {
                return Err(SchemeError::Ghost(name, g));
            }
        }
        Ok(())
    }

    /// Stress relaxation rate `s_ν = 2/(1+6ν)` (scheme note §5).
    pub fn stress_rate(&self) -> f64 {
        2.0 / (1.0 + 6.0 * self.nu)
    }

    /// The factor `−(1−6ν)/(1+6ν) = 1 − s_ν` by which the non-equilibrium stress is multiplied.
    pub fn stress_factor(&self) -> f64 {
        -(1.0 - 6.0 * self.nu) / (1.0 + 6.0 * self.nu)
    }
}

/// Invalid scheme parameters.
#[derive(Debug, Error, PartialEq)]
pub enum SchemeError {
    /// The viscosity is not a positive finite number.
    #[error("lattice viscosity nu = {0} must be positive and finite")]
    Viscosity(f64),
    /// A ghost factor would not damp its modes.
    #[error("{0} = {1} must satisfy |g| < 1 (post = g * pre); otherwise the ghost modes grow or never decay")]
    Ghost(&'static str, f64),
}

/// Node-centred macroscopic values at time `t` (the midpoint values of scheme note §8.9).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NodeValues {
    /// `ρ = ρ⁻ + f^φ/2`.
    pub rho: f64,
    /// `u = (j⁻ + f/2)/ρ⁻`.
    pub u: [f64; 3],
}

/// Step 2 of the algorithm (scheme note §4): node values from the arriving moments.
///
/// `ρ = ρ⁻ + f^φ/2` and `u = (j⁻ + f/2)/ρ⁻`, the exact solution of
/// `j⁻ = ρu − f/2 − u f^φ/2` (the lower signs of Eq. A15). `alpha_minus[RHO]` is the density
/// deviation `ρ⁻ − ρ₀` (see [`RHO0`]).
#[inline]
pub fn node_values(alpha_minus: &[f64; NM], force: [f64; 3], mass_source: f64) -> NodeValues {
    let rho_minus = RHO0 + alpha_minus[RHO];
    let inv = 1.0 / rho_minus;
    NodeValues {
        rho: rho_minus + 0.5 * mass_source,
        u: [
            (alpha_minus[J[0]] + 0.5 * force[0]) * inv,
            (alpha_minus[J[1]] + 0.5 * force[1]) * inv,
            (alpha_minus[J[2]] + 0.5 * force[2]) * inv,
        ],
    }
}

/// Steps 2–5 of the algorithm (scheme note §4): maps `α⁻` to `α⁺` in place and returns the
/// node values used. The density moment is the deviation from [`RHO0`] on entry and exit.
///
/// * stress (A15, eliminating the strain between the two signs):
///   `α⁺_ab = q_ab − [(1−6ν)/(1+6ν)](α⁻_ab − q_ab)` with `q_ab = ρ u_a u_b`;
/// * mass and momentum (Eq. 10 / A15): `α⁺_ρ = ρ⁻ + f^φ`, `α⁺_j = j⁻ + f + u f^φ`;
/// * ghosts: `T⁺ = g3 T⁻`, `F⁺ = g4 F⁻` (paper: −0.8 and 0).
#[inline]
pub fn collide(
    alpha: &mut [f64; NM],
    force: [f64; 3],
    mass_source: f64,
    params: &SchemeParams,
) -> NodeValues {
    let nv = node_values(alpha, force, mass_source);
    let factor = params.stress_factor();
    for (m, &(a, b)) in PI_PAIRS.iter().enumerate() {
        let q = nv.rho * nv.u[a] * nv.u[b];
        let k = PI[m];
        alpha[k] = q + factor * (alpha[k] - q);
    }
    alpha[RHO] += mass_source;
    for a in 0..3 {
        alpha[J[a]] += force[a] + nv.u[a] * mass_source;
    }
    for &k in &T {
        alpha[k] *= params.third_order_ghost;
    }
    for &k in &F {
        alpha[k] *= params.fourth_order_ghost;
    }
    nv
}

/// The local strain rate `S_ab = ∂_a u_b + ∂_b u_a` recovered from the non-equilibrium
/// stress of the arriving moments (scheme note §4, step 3):
/// `S_ab = −6(α⁻_ab − ρ u_a u_b)/(ρ(1+6ν))`. Returned in the order `xx, xy, yy, xz, yz, zz`.
pub fn strain_rate(alpha_minus: &[f64; NM], nv: &NodeValues, params: &SchemeParams) -> [f64; 6] {
    let mut s = [0.0; 6];
    for (m, &(a, b)) in PI_PAIRS.iter().enumerate() {
        let q = nv.rho * nv.u[a] * nv.u[b];
        s[m] = -6.0 * (alpha_minus[PI[m]] - q) / (nv.rho * (1.0 + 6.0 * params.nu));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lattice::equilibrium::{solution_vector_a15, NodeState, Side};

    /// (A15) with the density moment as a deviation from ρ₀, as the kernels store it.
    fn deviation(mut alpha: [f64; NM]) -> [f64; NM] {
        alpha[RHO] -= RHO0;
        alpha
    }

    fn sample_state() -> NodeState {
        NodeState {
            rho: 1.03,
            u: [0.02, -0.013, 0.007],
            grad_u: [
                [1e-3, 2e-4, -3e-4],
                [-5e-4, -7e-4, 1e-4],
                [6e-4, 4e-4, -3e-4],
            ],
            force: [1e-4, -2e-4, 3e-5],
            mass_source: 2e-4,
        }
    }

    /// A collision maps α⁻ of (A15) exactly onto α⁺ of (A15) with the same ρ, u, S, f, f^φ.
    #[test]
    fn collision_maps_minus_onto_plus() {
        let s = sample_state();
        let params = SchemeParams::paper(0.03);
        let mut alpha = deviation(solution_vector_a15(Side::Minus, &s, params.nu));
        let nv = collide(&mut alpha, s.force, s.mass_source, &params);
        assert!((nv.rho - s.rho).abs() < 1e-15);
        for a in 0..3 {
            assert!((nv.u[a] - s.u[a]).abs() < 1e-15);
        }
        let plus = deviation(solution_vector_a15(Side::Plus, &s, params.nu));
        for k in 0..NM {
            assert!(
                (alpha[k] - plus[k]).abs() < 1e-15,
                "moment {k}: {} vs {}",
                alpha[k],
                plus[k]
            );
        }
    }

    #[test]
    fn strain_rate_is_recovered_locally() {
        let s = sample_state();
        let params = SchemeParams::paper(0.01);
        let alpha = deviation(solution_vector_a15(Side::Minus, &s, params.nu));
        let nv = node_values(&alpha, s.force, s.mass_source);
        let strain = strain_rate(&alpha, &nv, &params);
        for (m, &(a, b)) in PI_PAIRS.iter().enumerate() {
            let expected = s.grad_u[a][b] + s.grad_u[b][a];
            assert!((strain[m] - expected).abs() < 1e-13);
        }
    }

    #[test]
    fn ghost_modes_relax_as_post_equals_factor_times_pre() {
        let params = SchemeParams::paper(0.1);
        let mut alpha = [0.0; NM];
        for &k in &T {
            alpha[k] = 0.5;
        }
        for &k in &F {
            alpha[k] = 0.25;
        }
        collide(&mut alpha, [0.0; 3], 0.0, &params);
        for &k in &T {
            assert_eq!(alpha[k], -0.4);
        }
        for &k in &F {
            assert_eq!(alpha[k], 0.0);
        }
    }

    #[test]
    fn invalid_parameters_are_rejected() {
        assert!(SchemeParams::paper(0.0).validate().is_err());
        assert!(SchemeParams::paper(f64::NAN).validate().is_err());
        let mut p = SchemeParams::paper(0.1);
        p.third_order_ghost = -1.25;
        assert_eq!(
            p.validate(),
            Err(SchemeError::Ghost("third_order_ghost", -1.25))
        );
        assert!(SchemeParams::paper(1e-4).validate().is_ok());
        assert!((SchemeParams::paper(0.1).stress_rate() - 1.25).abs() < 1e-15);
    }
}
