//! The force closures of Appendix B, Table I, as pure functions.
//!
//! Every misprint of Table I and every modelling choice is a named option in
//! [`ClosureOptions`], whose `Default` is the reading documented per field and in
//! `verification/README.md` (P1–P8, P16). Symbols: `d` particle diameter, `r = d/2`, `V_p = πd³/6`,
//! `ρ_l` fluid density, `ν` kinematic viscosity, `μ = ρ_l ν`, slip `w = u − V`,
//! `Re = |w| d/ν` (S&D's `Re_p = 2|w| r_p/ν`), drag correction `f(Re) = C_D Re/24`.
//!
//! The functions of the particle state are generic over [`Real`]: `f64` for one particle, or
//! a batch of particles in SIMD lanes with the same bits per particle (see `lanes`). Branches
//! of a closure are evaluated as masks and selected per lane.

use super::lanes::{each3, map3, Mask, Real};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

/// The drag coefficient law `C_D(Re)` (Table I).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DragLaw {
    /// Table I as printed: `24/Re` below Re = 0.5, Schiller–Naumann `24/Re (1 + 0.15 Re^0.687)`
    /// for 0.5 ≤ Re ≤ 1000, 0.44 above. `C_D` jumps by +9.32% at Re = 0.5 (validation note,
    /// Table A), so for `0.5 ≤ Re_St < 0.5466` there is no steady state (see
    /// [`terminal_reynolds`]).
    #[default]
    PaperPiecewise,
    /// Schiller–Naumann for all Re ≤ 1000 (0.44 above): continuous, f(0.05) = 1.019.
    SchillerNaumann,
}

/// Which density the drag prefactor of Table I carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DragDensity {
    /// `F_D = ½ ρ_l π r² C_D |w| w · g(φ) = 3πμ d f(Re) g(φ) w` (validation note Table 0.1:
    /// Table I's `(3/8)(m_p/r_p)` carries ρ_p; only ρ_l gives Stokes drag and the paper's V_t).
    #[default]
    Fluid,
    /// Table I literally: `(3/8)(m_p/r_p) g(φ) C_D |w| w`, i.e. ρ_p instead of ρ_l (drag
    /// ρ_p/ρ_l times too large). Kept only to show what the misprint does: the case's gravity
    /// is still set with the physical drag, so a particle settles ρ_p/ρ_l times slower than V_t.
    ParticleAsPrinted,
    /// Table I's ρ_p prefactor with the gravity re-derived from it (ρ_p/ρ_l times the physical
    /// one), so that a particle's slip at its terminal balance is the case's V_t and Re_p
    /// (issue #17). Not the same suspension at another lift: the drag and the weight are
    /// ρ_p/ρ_l times the physical ones, so each particle pushes the fluid that many times
    /// harder (its self-induced velocity, its neighbours' disturbance and the compensating
    /// force scale with it), its response time is that many times shorter and its lift that
    /// many times weaker against the drag.
    ParticleSameVt,
}

impl DragDensity {
    /// The density of the drag prefactor over ρ_l, with which the case derives its gravity
    /// (1 unless the gravity is re-derived with the misprinted ρ_p).
    pub fn gravity_drag_ratio(self, density_ratio: f64) -> f64 {
        match self {
            Self::Fluid | Self::ParticleAsPrinted => 1.0,
            Self::ParticleSameVt => density_ratio,
        }
    }

    /// The density of the drag prefactor over ρ_l (ρ_p/ρ_l for both misprinted readings).
    pub fn drag_ratio(self, density_ratio: f64) -> f64 {
        match self {
            Self::Fluid => 1.0,
            Self::ParticleAsPrinted | Self::ParticleSameVt => density_ratio,
        }
    }
}

/// The hindrance function `g(φ)` multiplying the drag.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Hindrance {
    /// Table I: `(1 − φ)^−2.65` (Di Felice); drag grows with the local φ.
    #[default]
    TableI,
    /// Sec. II.B text as printed: `(1 − φ)^2.65` (drag would fall with φ; a misprint).
    TextAsPrinted,
    /// No hindrance, `g = 1`.
    None,
}

/// The lift closure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LiftModel {
    /// Saffman–Mei with Mei's (1992) correction `f = (1 − 0.3314√β) e^{−0.1 Re} + 0.3314√β`
    /// for Re ≤ 40 and `0.0524 √(β Re)` above (Mei 1992). Table I prints `e^{+0.1 Re}`, which
    /// makes the correction grow as `e^{Re/10}` (×55 at Re = 40) instead of falling towards the
    /// Re > 40 branch; the minus sign is the reading used (reading P4 of
    /// `verification/README.md`).
    #[default]
    SaffmanMei,
    /// Table I exactly as printed, with `e^{+0.1 Re}`.
    SaffmanMeiAsPrinted,
    /// Saffman–Mei times McLaughlin's (1991) weak-shear factor `J(ε)/J(∞)`,
    /// `ε = √(|ω|ν)/|u − V|` ([`mclaughlin_factor`]; issue #17, not in the paper): Saffman's
    /// result is the limit ε → ∞, and for ε of order one and below the lift falls steeply
    /// (and turns negative below ε ≈ 0.19).
    MclaughlinMei,
    /// Saffman–Mei (the default's closure) with its component along gravity removed by the
    /// particle model ([`crate::particles::motion::ParticleModel`]): a diagnostic of issue #17,
    /// not a physical closure, that keeps the lift's lateral drift and drops its push along
    /// gravity, to separate what each does to the mean settling velocity.
    SaffmanMeiLateral,
    /// No lift.
    Off,
}

/// The gravity term of the stress-gradient force `F_S` (Table I, Eq. B5:
/// `F_S = ρ_l V_p D_t u + φ_p (ρ_p − ρ_l) V_p g`).
///
/// Reading P6 (`verification/README.md`, derivation B1–B4): in the periodic box the volume
/// average of `−∇p + ∇·τ` vanishes (p and u are periodic), and the fluid's mean momentum
/// balance is the compensating force `F_B` against the particles' reaction, which (B3) leaves
/// out. The mixture-density buoyancy of `F_G = (ρ_p − ρ̄)V_p g` is then the mean of the stress
/// force, and (B4)–(B5)'s `φ_p(ρ_p − ρ_l)g` counts `F_B` a second time: it cancels that
/// buoyancy and moves the hindered-settling exponent from Richardson–Zaki's 4.65 to 3.65.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StressGradientGravity {
    /// Eq. (B5) as printed, with the domain-average φ of `F_B = −φ_{p,d}(ρ_p − ρ_l) g`
    /// (Eq. B2) substituted into (B3)–(B5).
    DomainAverage,
    /// Eq. (B5) as printed with the local φ at the particle (Table I's symbol read as the
    /// local value).
    Local,
    /// Dropped (the default): `F_S = ρ_l V_p D_t u`, and the mixture-density buoyancy of
    /// `F_G` is the whole buoyancy (validation note D4(ii), n = 4.65).
    #[default]
    Dropped,
}

/// Which vorticity the lift samples (issue #17; the paper: the grid's).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum LiftVorticity {
    /// The vorticity of u* by central differences at the nodes, interpolated with Eq. (17)
    /// (reading P8; the paper).
    #[default]
    Grid,
    /// The same after a Gaussian filter of width ν/V_t, the Oseen length
    /// (`coupling::filtered_vorticity`): the lift of a shear that is coherent over that length,
    /// not of the neighbours' grid-scale disturbances (not in the paper; whole boxes only).
    OseenFiltered,
}

/// Which volume fraction the mixture density of `F_G = (ρ_p − ρ̄) V_p g` (or the hindrance,
/// `hindrance_volume_fraction`) uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum MixtureDensity {
    /// The local-average mixture density `ρ̄ = (1 − φ)ρ_l + φρ_p` with φ at the particle
    /// (Appendix B: "contribution from the local-average density of mixture").
    #[default]
    Local,
    /// The domain-average φ.
    DomainAverage,
}

/// How the fluid acceleration `D_t u` in `F_S` and `F_A` is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FluidAcceleration {
    /// Material derivative on the grid, `∂_t u + (u·∇)u`: `∂_t u` as the backward difference of
    /// the node velocity over one step, `∇u` by central differences; interpolated to the
    /// particle with the weights of Eq. (18).
    #[default]
    Material,
    /// Only the local part `∂_t u` (backward difference).
    Local,
    /// Zero (quasi-steady fluid).
    Zero,
}

/// All closure choices; `Default` is the reading of `verification/README.md` (P1–P8).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClosureOptions {
    /// `C_D(Re)`.
    pub drag_law: DragLaw,
    /// Density in the drag prefactor.
    pub drag_density: DragDensity,
    /// `g(φ)`.
    pub hindrance: Hindrance,
    /// Lift closure.
    pub lift: LiftModel,
    /// Effective added-mass coefficient `C_m` in `F_A = C_m ρ_l V_p (D_t u − dV/dt)`. Table I
    /// writes `½ ρ_l V_p C_A ∂_t(u − V)` with `C_A = 0.5`, i.e. `C_m = 0.25` (the default,
    /// the paper as printed); the standard sphere value is 0.5.
    pub added_mass: f64,
    /// Volume fraction in the gravity part of `F_S`.
    pub stress_gradient_gravity: StressGradientGravity,
    /// Volume fraction of the mixture density in `F_G`.
    pub gravity_mixture: MixtureDensity,
    /// Fluid acceleration in `F_S` and `F_A`.
    pub fluid_acceleration: FluidAcceleration,
    /// The vorticity the lift samples.
    pub lift_vorticity: LiftVorticity,
    /// Volume fraction of the hindrance `g(φ)`: the local one at the particle (Table I, the
    /// default) or the domain average (issue #17's variant: no feedback of the local
    /// microstructure on the drag).
    pub hindrance_volume_fraction: MixtureDensity,
}

impl Default for ClosureOptions {
    fn default() -> Self {
        Self {
            drag_law: DragLaw::PaperPiecewise,
            drag_density: DragDensity::Fluid,
            hindrance: Hindrance::TableI,
            lift: LiftModel::SaffmanMei,
            added_mass: 0.25,
            stress_gradient_gravity: StressGradientGravity::Dropped,
            gravity_mixture: MixtureDensity::Local,
            fluid_acceleration: FluidAcceleration::Material,
            lift_vorticity: LiftVorticity::Grid,
            hindrance_volume_fraction: MixtureDensity::Local,
        }
    }
}

/// Drag correction `f(Re) = C_D Re/24` (Table I), finite at `Re → 0`.
#[inline(always)]
pub fn drag_correction<T: Real>(re: T, law: DragLaw) -> T {
    let one = T::splat(1.0);
    let newton = re.cmp_gt(T::splat(1000.0));
    // Re < 0.5 for the printed law; for Schiller–Naumann Re < −∞, false in every lane (NaN
    // included), as a constant mask would be: one comparison either way, so that the lanes'
    // mask is never carried through a branch (issue #16: that compiled the test below to one
    // extraction and branch per lane; the chunk counted 3 instructions per particle fewer)
    let threshold = if law == DragLaw::PaperPiecewise {
        0.5
    } else {
        f64::NEG_INFINITY
    };
    let stokes = re.cmp_lt(T::splat(threshold));
    if (stokes & !newton).all() {
        return one;
    }
    // C_D = 0.44 above Re = 1000; Schiller–Naumann 1 + 0.15 Re^0.687 between
    let newton_value = re * 0.44 / 24.0;
    let schiller_naumann = re.powf(0.687) * 0.15 + 1.0;
    T::select(
        newton,
        newton_value,
        T::select(stokes, one, schiller_naumann),
    )
}

/// McLaughlin's (1991, J. Fluid Mech. 224) weak-shear factor `J(ε)/J(∞)` of Saffman's lift,
/// `J(∞) = 2.255`: his Eq. (3.27) `J = −32π² ε⁵ ln(1/ε²)` below ε = 0.1, Mei's (1992) fit of his
/// results `0.3 {1 + tanh[2.5 (log₁₀ ε + 0.191)]} {2/3 + tanh[6 (ε − 0.32)]}` for
/// 0.1 ≤ ε ≤ 20, and his Eq. (3.26) `J = 2.255 − 0.6463/ε²` above. The branches meet to 2e-4
/// at ε = 20; at ε = 0.1 they jump from −0.0065 to −0.0021 (both a negligible lift), as in the
/// sources. For Re_p ≪ 1 (McLaughlin's analysis): at Re ≳ 1 Mei's f_CL already holds part of
/// the weak-shear decay, and the product counts it twice.
#[inline(always)]
pub fn mclaughlin_factor<T: Real>(eps: T) -> T {
    let one = T::splat(1.0);
    // tanh from exp: ±1 where e^{2x} over- or underflows
    let tanh = |x: T| one - T::splat(2.0) / ((x * 2.0).exp() + 1.0);
    let j_inf = 2.255;
    let small = eps.powf(5.0) * (eps * eps).ln() * (32.0 * PI * PI / j_inf);
    let log10 = eps.ln() / std::f64::consts::LN_10;
    let mei = (tanh((log10 + 0.191) * 2.5) + 1.0) * (tanh((eps - 0.32) * 6.0) + 2.0 / 3.0) * 0.3;
    let large = one - T::splat(0.6463 / j_inf) / (eps * eps);
    T::select(
        eps.cmp_lt(T::splat(0.1)),
        small,
        T::select(eps.cmp_gt(T::splat(20.0)), large, mei),
    )
}

/// Drag coefficient `C_D(Re) = 24 f(Re)/Re` (Table I).
pub fn drag_coefficient(re: f64, law: DragLaw) -> f64 {
    24.0 * drag_correction(re, law) / re
}

/// Hindrance function `g(φ)` (Table I / Di Felice 1999).
#[inline(always)]
pub fn hindrance<T: Real>(phi: T, form: Hindrance) -> T {
    match form {
        Hindrance::TableI => (T::splat(1.0) - phi).powf(-2.65),
        Hindrance::TextAsPrinted => (T::splat(1.0) - phi).powf(2.65),
        Hindrance::None => T::splat(1.0),
    }
}

/// A spherical particle in a fluid, in consistent units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpherePhysics {
    /// Particle diameter `d_p`.
    pub d: f64,
    /// Particle density `ρ_p`.
    pub rho_p: f64,
    /// Fluid density `ρ_l`.
    pub rho_l: f64,
    /// Fluid kinematic viscosity `ν_l`.
    pub nu: f64,
}

impl SpherePhysics {
    /// Radius `r_p = d_p/2`.
    pub fn radius(&self) -> f64 {
        0.5 * self.d
    }

    /// Volume `V_p = π d³/6`.
    pub fn volume(&self) -> f64 {
        PI * self.d.powi(3) / 6.0
    }

    /// Mass `m_p = ρ_p V_p`.
    pub fn mass(&self) -> f64 {
        self.rho_p * self.volume()
    }

    /// Slip Reynolds number `Re = |w| d/ν`.
    #[inline(always)]
    pub fn reynolds<T: Real>(&self, slip_magnitude: T) -> T {
        slip_magnitude * self.d / self.nu
    }

    /// Drag coefficient `K` with `F_D = K (u − V)` (Table I with [`DragDensity`]):
    /// `K = 3π ρ ν d f(Re) g(φ)`, ρ = ρ_l (default) or ρ_p (as printed).
    pub fn drag_factor<T: Real>(&self, slip_magnitude: T, phi: T, options: &ClosureOptions) -> T {
        self.drag_factor_with(self.drag_prefactor(phi, options), slip_magnitude, options)
    }

    /// The part of the drag factor that does not depend on the slip, `3π ρ ν d g(φ)`.
    #[inline(always)]
    pub fn drag_prefactor<T: Real>(&self, phi: T, options: &ClosureOptions) -> T {
        let rho = match options.drag_density {
            DragDensity::Fluid => self.rho_l,
            DragDensity::ParticleAsPrinted | DragDensity::ParticleSameVt => self.rho_p,
        };
        hindrance(phi, options.hindrance) * (3.0 * PI * rho * self.nu * self.d)
    }

    /// `K = prefactor · f(Re)` for a given slip (see [`Self::drag_prefactor`]).
    #[inline(always)]
    pub fn drag_factor_with<T: Real>(
        &self,
        prefactor: T,
        slip_magnitude: T,
        options: &ClosureOptions,
    ) -> T {
        prefactor * drag_correction(self.reynolds(slip_magnitude), options.drag_law)
    }

    /// Drag force `F_D = K (u − V)` (Table I).
    #[inline(always)]
    pub fn drag_force<T: Real>(&self, slip: [T; 3], phi: T, options: &ClosureOptions) -> [T; 3] {
        let k = self.drag_factor(norm(slip), phi, options);
        map3(slip, |w| k * w)
    }

    /// Saffman–Mei lift `F_L = π ρ_l r³ C_L [(u − V) × ω]` (Table I), with
    /// `C_L = 4.1126 Re_s^{−1/2} f_CL`, `Re_s = 4 r² |ω|/ν`, `β = Re_s/(2 Re)`.
    /// Zero when the slip or the vorticity vanishes. In the limit Re → 0 it is Saffman's
    /// `1.615 μ d² √(|ω|/ν) |w|` (f_CL → 1).
    #[inline(always)]
    pub fn lift_force<T: Real>(
        &self,
        slip: [T; 3],
        omega: [T; 3],
        options: &ClosureOptions,
    ) -> [T; 3] {
        let zero = T::splat(0.0);
        if options.lift == LiftModel::Off {
            return [zero; 3];
        }
        let w = norm(slip);
        let om = norm(omega);
        let vanishes = w.cmp_eq(zero) | om.cmp_eq(zero);
        if vanishes.all() {
            return [zero; 3];
        }
        let r = self.radius();
        let re = self.reynolds(w);
        let re_s = om * (4.0 * r * r) / self.nu;
        let beta = re_s * 0.5 / re;
        let exponent = match options.lift {
            LiftModel::SaffmanMeiAsPrinted => re * 0.1,
            _ => re * -0.1,
        };
        let root_beta = beta.sqrt();
        // Mei's correction: the Re ≤ 40 branch and the one above
        let f_low = (T::splat(1.0) - root_beta * 0.3314) * exponent.exp() + root_beta * 0.3314;
        // (the Re > 40 branch only where a lane takes it: the same bits, a root fewer)
        let low = re.cmp_le(T::splat(40.0));
        let f_cl = if low.all() {
            f_low
        } else {
            T::select(low, f_low, (beta * re).sqrt() * 0.0524)
        };
        let mut c_l = T::splat(4.1126) / re_s.sqrt() * f_cl;
        if options.lift == LiftModel::MclaughlinMei {
            // ε = √(|ω|ν)/|w| = √Re_s/Re (McLaughlin 1991, Eq. 2.7)
            c_l = c_l * mclaughlin_factor(re_s.sqrt() / re);
        }
        let cross = cross(slip, omega);
        let pre = c_l * (PI * self.rho_l * r.powi(3));
        map3(cross, |c| T::select(vanishes, zero, pre * c))
    }

    /// Local-average mixture density `ρ̄ = (1 − φ)ρ_l + φρ_p` (App. B).
    #[inline(always)]
    pub fn mixture_density<T: Real>(&self, phi: T) -> T {
        (T::splat(1.0) - phi) * self.rho_l + phi * self.rho_p
    }

    /// The net weight per unit gravity `(ρ_p − ρ̄) V_p`, `F_G` over `g` (Table I), for the
    /// mixture volume fraction `phi`.
    #[inline(always)]
    pub fn net_weight<T: Real>(&self, phi: T) -> T {
        (T::splat(self.rho_p) - self.mixture_density(phi)) * self.volume()
    }

    /// Net gravity `F_G = (ρ_p − ρ̄) V_p g` (Table I) for the mixture volume fraction `phi`.
    #[inline(always)]
    pub fn gravity_force<T: Real>(&self, g: [f64; 3], phi: T) -> [T; 3] {
        let w = self.net_weight(phi);
        map3(g, |ga| w * ga)
    }

    /// Stress-gradient force `F_S = ρ_l V_p D_t u + φ_S (ρ_p − ρ_l) V_p g` (Table I, Eq. B5),
    /// where `phi_s` is the volume fraction chosen by [`StressGradientGravity`] (0 if dropped).
    #[inline(always)]
    pub fn stress_gradient_force<T: Real>(
        &self,
        fluid_acceleration: [T; 3],
        g: [f64; 3],
        phi_s: T,
    ) -> [T; 3] {
        let vp = self.volume();
        each3(|a| {
            fluid_acceleration[a] * (self.rho_l * vp)
                + phi_s * (self.rho_p - self.rho_l) * vp * g[a]
        })
    }

    /// Stokes response time with added mass, `τ_m = (ρ_p + C_m ρ_l) d²/(18 μ)`.
    pub fn response_time(&self, added_mass: f64) -> f64 {
        (self.rho_p + added_mass * self.rho_l) * self.d * self.d / (18.0 * self.rho_l * self.nu)
    }
}

/// Euclidean norm.
#[inline(always)]
pub fn norm<T: Real>(v: [T; 3]) -> T {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Cross product `a × b`.
#[inline(always)]
pub fn cross<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// A gravity level for which no steady settling state exists with the piecewise drag law.
#[derive(Debug, Error, PartialEq)]
pub enum TerminalError {
    /// `Re_St` lies in a gap between two branches of the law, e.g. `[0.5, 0.5·f(0.5))`
    /// (validation note Table A): below Re = 0.5 the Stokes branch accelerates the particle
    /// beyond 0.5, above it the Schiller–Naumann branch decelerates it below 0.5, so it chatters
    /// about Re = 0.5.
    #[error("Stokes Reynolds number {re_st} lies in a gap of the piecewise drag law of Table I (below {upper:.4}): there is no steady settling state (the particle chatters about the jump); choose another gravity or the continuous Schiller-Naumann law")]
    NoSteadyState {
        /// `Re_St = (ρ_r − 1) g d³/(18 ν²)`.
        re_st: f64,
        /// Upper end of the band, `0.5 f(0.5)`.
        upper: f64,
    },
    /// The input is not a positive finite number.
    #[error("Stokes Reynolds number {0} must be positive and finite")]
    Invalid(f64),
}

/// Terminal Reynolds number for a given `Re_St = (ρ_r − 1) g d³/(18 ν²)`: the solution of
/// `Re f(Re) = Re_St` (validation note D1). `Re f(Re)` increases monotonically on each branch of
/// the law, so the solution is found by bisection on the branch that contains it, to 1e-15
/// relative. With the piecewise law the branches do not join: `Re_St ∈ [0.5, 0.5 f(0.5))` (and
/// the much smaller gap at Re = 1000) has no steady state.
pub fn terminal_reynolds(re_st: f64, law: DragLaw) -> Result<f64, TerminalError> {
    if !(re_st.is_finite() && re_st > 0.0) {
        return Err(TerminalError::Invalid(re_st));
    }
    let g = |re: f64| re * drag_correction(re, law);
    // the branches: [0, 0.5) Stokes (piecewise law only), [0.5, 1000] Schiller–Naumann, (1000, ∞)
    let sn_low = if law == DragLaw::PaperPiecewise {
        0.5
    } else {
        0.0
    };
    if law == DragLaw::PaperPiecewise && re_st < 0.5 {
        return Ok(re_st);
    }
    let bisect = |mut lo: f64, mut hi: f64| {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if g(mid) < re_st {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-15 * hi {
                break;
            }
        }
        0.5 * (lo + hi)
    };
    if re_st < g(sn_low) {
        return Err(TerminalError::NoSteadyState {
            re_st,
            upper: g(sn_low),
        });
    }
    if re_st <= g(1000.0) {
        return Ok(bisect(sn_low, 1000.0));
    }
    // C_D = 0.44: Re f = 0.44 Re²/24
    let re = (24.0 * re_st / 0.44).sqrt();
    if re > 1000.0 {
        Ok(re)
    } else {
        Err(TerminalError::NoSteadyState {
            re_st,
            upper: g(1000.0 + 1e-9),
        })
    }
}

/// Gravity that gives the terminal Reynolds number `re` (validation note Table A):
/// `(ρ_p − ρ_l) V_p g = 3π μ d V_t f(Re)` with `V_t = Re ν/d`, i.e.
/// `g = 18 ν² Re f(Re) / ((ρ_r − 1) d³)`.
pub fn gravity_for_reynolds(re: f64, sphere: &SpherePhysics, law: DragLaw) -> f64 {
    let rho_r = sphere.rho_p / sphere.rho_l;
    18.0 * sphere.nu * sphere.nu * re * drag_correction(re, law)
        / ((rho_r - 1.0) * sphere.d.powi(3))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere() -> SpherePhysics {
        SpherePhysics {
            d: 0.25,
            rho_p: 2.5,
            rho_l: 1.0,
            nu: 6.25e-4,
        }
    }

    /// McLaughlin's factor: his asymptotes (Eqs. 3.26, 3.27), Mei's fit between, whose branches
    /// meet within 2e-4 at ε = 20, the sign change near ε = 0.19 and the value at ε = 1; the
    /// lift with it is Saffman–Mei's times the factor.
    #[test]
    fn mclaughlin_factor_limits_and_lift() {
        assert!((mclaughlin_factor(1e4) - 1.0).abs() < 1e-8);
        let at20 = (mclaughlin_factor(20.0), mclaughlin_factor(20.0 + 1e-9));
        assert!((at20.0 - at20.1).abs() < 2e-4, "{at20:?}");
        // Eq. (3.27) with J(∞) = 2.255: −140 ε⁵ ln(1/ε²)
        let e = 0.05f64;
        let eq327 = -32.0 * PI * PI * e.powi(5) * (1.0 / (e * e)).ln() / 2.255;
        assert!((mclaughlin_factor(e) - eq327).abs() < 1e-15);
        assert!(mclaughlin_factor(0.18) < 0.0 && mclaughlin_factor(0.19) > 0.0);
        // 0.3 (1 + tanh(2.5 × 0.191)) (2/3 + tanh(4.08))
        let one = 0.3 * (1.0 + (2.5f64 * 0.191).tanh()) * (2.0 / 3.0 + 4.08f64.tanh());
        assert!((mclaughlin_factor(1.0) - one).abs() < 1e-14);
        assert!((one - 0.7219).abs() < 1e-4);
        let s = sphere();
        let (slip, omega) = ([0.0, 0.0, 1.25e-4], [0.0, -1e-4, 0.0]);
        let mei = s.lift_force(slip, omega, &ClosureOptions::default());
        let o = ClosureOptions {
            lift: LiftModel::MclaughlinMei,
            ..ClosureOptions::default()
        };
        let eps = (1e-4 * s.nu).sqrt() / 1.25e-4;
        let ml = s.lift_force(slip, omega, &o);
        assert!(
            (ml[0] / mei[0] - mclaughlin_factor(eps)).abs() < 1e-13,
            "{ml:?} {mei:?}"
        );
    }

    #[test]
    fn drag_law_limits_and_jump() {
        let law = DragLaw::PaperPiecewise;
        assert_eq!(drag_correction(0.0, law), 1.0);
        assert_eq!(drag_correction(0.4999, law), 1.0);
        // the +9.32% jump at Re = 0.5 (validation note Table A)
        assert!((drag_correction(0.5, law) - 1.0932).abs() < 5e-5);
        assert!((drag_coefficient(0.1, law) - 240.0).abs() < 1e-12);
        // C_D is continuous to 0.4% at Re = 1000 (Schiller–Naumann gives 0.4383 there, not 0.44)
        let below = drag_coefficient(1000.0, law);
        let above = drag_coefficient(1000.0 + 1e-9, law);
        assert!(
            (below - 0.4383).abs() < 1e-4 && (above - 0.44).abs() < 1e-9,
            "{below} vs {above}"
        );
        // Schiller–Naumann everywhere is continuous at 0.5 and gives f(0.05) = 1.019
        let sn = DragLaw::SchillerNaumann;
        assert!((drag_correction(0.05, sn) - 1.019).abs() < 5e-4);
        assert!((drag_correction(0.5 - 1e-12, sn) - drag_correction(0.5, sn)).abs() < 1e-10);
    }

    #[test]
    fn hindrance_forms() {
        assert_eq!(hindrance(0.0, Hindrance::TableI), 1.0);
        assert!((hindrance(0.01, Hindrance::TableI) - 0.99f64.powf(-2.65)).abs() < 1e-15);
        assert!(hindrance(0.05, Hindrance::TableI) > hindrance(0.01, Hindrance::TableI));
        assert!(hindrance(0.05, Hindrance::TextAsPrinted) < 1.0);
        assert_eq!(hindrance(0.3, Hindrance::None), 1.0);
    }

    #[test]
    fn stokes_drag_and_density_misprint() {
        let s = sphere();
        let o = ClosureOptions::default();
        let slip = [0.0, 0.0, 1e-5];
        let f = s.drag_force(slip, 0.0, &o);
        let stokes = 3.0 * PI * s.rho_l * s.nu * s.d * 1e-5;
        assert!((f[2] / stokes - 1.0).abs() < 1e-14);
        let printed = ClosureOptions {
            drag_density: DragDensity::ParticleAsPrinted,
            ..o
        };
        assert!((s.drag_force(slip, 0.0, &printed)[2] / f[2] - 2.5).abs() < 1e-14);
        // Table I's prefactor (3/8)(m_p/r_p) C_D |w| w equals the ρ_p form
        let re = s.reynolds(1e-5);
        let table =
            3.0 / 8.0 * s.mass() / s.radius() * drag_coefficient(re, o.drag_law) * 1e-5 * 1e-5;
        assert!((table / s.drag_force(slip, 0.0, &printed)[2] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn saffman_limit_and_mei_correction() {
        let s = sphere();
        let o = ClosureOptions::default();
        // Re → 0: Saffman 1.615 μ d² √(|ω|/ν) |w|, perpendicular to w and ω
        let slip = [1e-9, 0.0, 0.0];
        let omega = [0.0, 0.0, 1e-3];
        let f = s.lift_force(slip, omega, &o);
        let saffman = 1.615 * s.rho_l * s.nu * s.d * s.d * (1e-3 / s.nu).sqrt() * 1e-9;
        assert!(f[0].abs() < 1e-30 && f[2].abs() < 1e-30);
        assert!(
            (f[1].abs() / saffman - 1.0).abs() < 1e-3,
            "{} vs {saffman}",
            f[1]
        );
        // direction (u − V) × ω: x × z = −y
        assert!(f[1] < 0.0);
        // zero without vorticity or without slip
        assert_eq!(s.lift_force(slip, [0.0; 3], &o), [0.0; 3]);
        assert_eq!(s.lift_force([0.0; 3], omega, &o), [0.0; 3]);
        // Mei's correction decreases lift at finite Re; the printed e^{+0.1Re} increases it
        let slip = [s.nu * 5.0 / s.d, 0.0, 0.0]; // Re = 5
        let mei = s.lift_force(slip, omega, &o)[1].abs();
        let printed = s.lift_force(
            slip,
            omega,
            &ClosureOptions {
                lift: LiftModel::SaffmanMeiAsPrinted,
                ..o
            },
        )[1]
        .abs();
        assert!(printed > mei);
        // At Re = 40 and β = 0.2 (inside Mei's range 0.005–0.4) Mei's branches differ by
        // (1 − 0.3314√β)e^{−4} = 0.0156 on f_CL = 0.148 (+10.6%); the printed plus sign makes
        // the lower branch ~20× larger.
        let s40 = [s.nu * 40.0 / s.d, 0.0, 0.0];
        let omega40 = [
            0.0,
            0.0,
            0.2 * 2.0 * 40.0 * s.nu / (4.0 * s.radius().powi(2)),
        ];
        let below = s.lift_force(s40, omega40, &o)[1];
        let above = s.lift_force(s40.map(|v| v * (1.0 + 1e-12)), omega40, &o)[1];
        assert!((below / above - 1.106).abs() < 2e-3, "{below} {above}");
        let as_printed = ClosureOptions {
            lift: LiftModel::SaffmanMeiAsPrinted,
            ..o
        };
        assert!(s.lift_force(s40, omega40, &as_printed)[1] / above > 20.0);
    }

    #[test]
    fn net_weight_in_a_uniform_suspension() {
        // F_G + F_S(gravity) = (ρ_p − ρ_l) V_p g when the local and domain φ agree (Table 0.4)
        let s = sphere();
        let g = [0.0, 0.0, -1.5e-5];
        let phi = 0.01;
        let fg = s.gravity_force(g, phi);
        let fs = s.stress_gradient_force([0.0; 3], g, phi);
        let net = (s.rho_p - s.rho_l) * s.volume() * g[2];
        assert!(((fg[2] + fs[2]) / net - 1.0).abs() < 1e-14);
        // and F_G alone carries the mixture-density buoyancy (1 − φ)(ρ_p − ρ_l)
        assert!((fg[2] / net - (1.0 - phi)).abs() < 1e-14);
    }

    #[test]
    fn schiller_naumann_fixed_point() {
        let law = DragLaw::PaperPiecewise;
        assert_eq!(terminal_reynolds(0.3, law), Ok(0.3));
        for re in [0.5, 0.500001, 0.52, 1.0, 2.53, 10.0, 300.0, 2000.0] {
            let re_st = re * drag_correction(re, law);
            let found = terminal_reynolds(re_st, law).unwrap();
            assert!((found / re - 1.0).abs() < 1e-12, "{re}: {found}");
        }
        assert!(matches!(
            terminal_reynolds(0.52, law),
            Err(TerminalError::NoSteadyState { .. })
        ));
        assert!(terminal_reynolds(-1.0, law).is_err());
        // just above the band the solution is on the Schiller–Naumann branch, just above 0.5
        let re = terminal_reynolds(0.5467, law).unwrap();
        assert!(re >= 0.5 && (re * drag_correction(re, law) / 0.5467 - 1.0).abs() < 1e-14);
        // the continuous law has no band
        let sn = DragLaw::SchillerNaumann;
        let re = terminal_reynolds(0.52, sn).unwrap();
        assert!((re * drag_correction(re, sn) / 0.52 - 1.0).abs() < 1e-14);
        // V_t/V_Stokes = 1/f(Re): 0.8696 at Re = 1 and 0.7789 at 2.53 (Table A)
        assert!((1.0 / drag_correction(1.0, law) - 0.8696).abs() < 1e-4);
        assert!((1.0 / drag_correction(2.53, law) - 0.7789).abs() < 1e-4);
    }

    #[test]
    fn gravity_for_target_reynolds() {
        let s = sphere();
        let law = DragLaw::PaperPiecewise;
        // Table A: at Re = 0.05, d/h = 0.25, ν = 6.25e-4: g = 1.5e-5
        let g = gravity_for_reynolds(0.05, &s, law);
        assert!((g / 1.5e-5 - 1.0).abs() < 1e-12, "{g}");
        // round trip through the force balance
        for re in [0.05, 0.52, 2.53] {
            let s = SpherePhysics {
                nu: 3.125e-5 / re,
                ..s
            };
            let g = gravity_for_reynolds(re, &s, law);
            let re_st = (s.rho_p / s.rho_l - 1.0) * g * s.d.powi(3) / (18.0 * s.nu * s.nu);
            assert!((terminal_reynolds(re_st, law).unwrap() / re - 1.0).abs() < 1e-12);
        }
    }
}
