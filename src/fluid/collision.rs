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

    /// The paper's scheme as it is at viscosity `nu_reference` (its factors `g3 = −0.8`,
    /// `g4 = 0`), carried to viscosity `nu` so that its steady states stay the same in
    /// physical units ([`GhostRelaxation::StepInvariant`]; issue #15).
    ///
    /// Write each relaxation as `Λ = 1/s − 1/2` with `s = 1 − g` (post = g × pre). A two-rate
    /// (TRT) scheme's steady solutions depend on its rates only through the product of the
    /// even and the odd `Λ` (Ginzburg, Verhaeghe & d'Humières, Commun. Comput. Phys. 3, 427,
    /// 2008; d'Humières & Ginzburg, Comput. Math. Appl. 58, 823, 2009, "viscosity
    /// independent numerical errors"). Here the even
    /// non-conserved moments are the stresses (`Λ_ν = 3ν`) and the fourth-order ghosts `F`,
    /// the odd ones the third-order ghosts `T`: scaling `Λ_F` with `ν` and `Λ_T` with `1/ν`
    /// keeps the products `Λ_ν Λ_T` and `Λ_F Λ_T`, and the steady linear response per unit
    /// force then scales exactly as `1/ν` (verified to round-off by `timestep/steady/*`). With
    /// the paper's factors fixed, `Λ_ν Λ_T ∝ ν` and the grid-scale response of a point force
    /// changes with the step count (by 38% at the particle from 1000 to 20 steps per τ_s).
    pub fn paper_step_invariant(nu: f64, nu_reference: f64) -> Self {
        let paper = Self::paper(nu);
        if nu == nu_reference {
            return paper;
        }
        let ratio = nu / nu_reference;
        Self {
            nu,
            third_order_ghost: carried_factor(paper.third_order_ghost, 1.0 / ratio),
            fourth_order_ghost: carried_factor(paper.fourth_order_ghost, ratio),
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

/// The factor `g` whose `Λ = 1/(1 − g) − 1/2` is `ratio` times that of `g0`:
/// `(1 + g)/(1 − g) = ratio · (1 + g0)/(1 − g0)`.
fn carried_factor(g0: f64, ratio: f64) -> f64 {
    let q = ratio * (1.0 + g0) / (1.0 - g0);
    (q - 1.0) / (q + 1.0)
}

/// How the ghost moments relax when the number of steps per Stokes time changes (issue #15).
///
/// The paper gives the ghost factors (`T⁺ = −0.8 T⁻`, `F⁺ = 0`) at its 1000 steps per τ_s.
/// Another count changes the lattice viscosity `ν ∝ Δt`; with the factors fixed, the
/// scheme's steady response to a point force changes with it at the grid scale (its
/// products `Λ_ν Λ_T`, see [`SchemeParams::paper_step_invariant`]), and so does every
/// suspension statistic that grid-scale interactions carry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GhostRelaxation {
    /// The ghost rates of the paper's scheme at 1000 steps per τ_s carried to the count used,
    /// so that steady states are those of the paper's count at every count (identical to
    /// `fixed` at 1000 steps per τ_s).
    #[default]
    StepInvariant,
    /// The printed factors `−0.8` and `0` at every count.
    Fixed,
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

    /// `Λ = 1/s − 1/2` of a factor `g` (post = g × pre, s = 1 − g).
    fn lambda(g: f64) -> f64 {
        1.0 / (1.0 - g) - 0.5
    }

    /// The step-invariant ghosts are the paper's at the reference viscosity, keep the products
    /// `Λ_ν Λ_T` and `Λ_F Λ_T` at any other, and stay damped (|g| < 1).
    #[test]
    fn step_invariant_ghosts_keep_the_relaxation_products() {
        let nu_ref = 6.25e-4; // Re_p = 0.05, d_p/h = 0.25, 1000 steps per τ_s
        assert_eq!(
            SchemeParams::paper_step_invariant(nu_ref, nu_ref),
            SchemeParams::paper(nu_ref)
        );
        let paper = SchemeParams::paper(nu_ref);
        let products = |p: &SchemeParams| {
            let l_nu = 1.0 / p.stress_rate() - 0.5;
            let l_t = lambda(p.third_order_ghost);
            [l_nu * l_t, lambda(p.fourth_order_ghost) * l_t]
        };
        let want = products(&paper);
        for ratio in [0.1, 2.0, 20.0, 50.0, 100.0, 1000.0] {
            let p = SchemeParams::paper_step_invariant(ratio * nu_ref, nu_ref);
            p.validate().unwrap();
            let got = products(&p);
            for k in 0..2 {
                assert!(
                    (got[k] / want[k] - 1.0).abs() < 1e-12,
                    "ratio {ratio}: {got:?} vs {want:?}"
                );
            }
        }
        // 20 steps per τ_s: g3 = (1 − 9·50)/(1 + 9·50), g4 = (50 − 1)/(50 + 1)
        let p20 = SchemeParams::paper_step_invariant(50.0 * nu_ref, nu_ref);
        assert!((p20.third_order_ghost - (1.0 - 450.0) / 451.0).abs() < 1e-14);
        assert!((p20.fourth_order_ghost - 49.0 / 51.0).abs() < 1e-14);
    }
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
