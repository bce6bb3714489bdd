//! Newton's equations for one particle, Eqs. (15)–(16), with the closures of Table I:
//! `(m_p + C_m ρ_l V_p) dV/dt = F_G + F_S + F_D + F_L + C_m ρ_l V_p D_t u` (the added-mass
//! force `F_A = C_m ρ_l V_p (D_t u − dV/dt)` with its `dV/dt` part moved to the left).
//!
//! The fluid quantities at the particle are frozen over a step. Two integrators (the paper
//! states none: reading P13 of `verification/README.md`):
//! * [`Integrator::ExplicitRk2`]: Heun's second-order explicit method. Accurate when the
//!   response time is many steps (the paper's 1000 steps per Stokes time); unstable once
//!   `Δt > 2τ_m` or so.
//! * [`Integrator::Exponential`]: the drag is linear in `V` for a given drag factor `K`, so with
//!   `K` and the other forces frozen the velocity relaxes exactly as
//!   `V(t) = V_∞ + (V_0 − V_∞) e^{−t/τ}`, `τ = m_eff/K`, `V_∞ = u + F_other/K`. `K` is evaluated
//!   at the slip of the step-mean velocity, iterated four times, on sub-steps of at most τ/20
//!   where the drag is nonlinear. Unconditionally stable and exact for Stokes drag, so a step
//!   may be much longer than the response time.
//!
//! Either way the step reports the interphase impulse `I = m_p ΔV − Δt F_G` (everything but
//! gravity): the fluid receives exactly `−I` (Sec. II.B, momentum coupling).

use super::closures::{
    norm, ClosureOptions, FluidAcceleration, MixtureDensity, SpherePhysics, StressGradientGravity,
};
use super::lanes::{each3, map3, Mask, Real};
use serde::{Deserialize, Serialize};

/// What a particle sees of the fluid (interpolated with Eq. 17); `T` is `f64` for one
/// particle or a batch in SIMD lanes (see `lanes`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluidSample<T = f64> {
    /// Fluid velocity `u`.
    pub u: [T; 3],
    /// Vorticity `ω = ∇ × u`.
    pub omega: [T; 3],
    /// Fluid acceleration `D_t u` (already reduced according to [`FluidAcceleration`]).
    pub accel: [T; 3],
    /// Local particle volume fraction `φ_p`.
    pub phi: T,
}

/// The time integrator of the particle equations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Heun (explicit second-order Runge–Kutta) with frozen fluid.
    ExplicitRk2,
    /// Exponential (exact relaxation for a frozen drag factor); stable for any step.
    #[default]
    Exponential,
}

/// The physics shared by all particles of a case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParticleModel {
    /// Particle and fluid properties.
    pub sphere: SpherePhysics,
    /// Gravitational acceleration vector.
    pub g: [f64; 3],
    /// Domain-average particle volume fraction `φ_{p,d}`.
    pub phi_domain: f64,
    /// Closure choices.
    pub options: ClosureOptions,
}

/// The result of one step for one particle (or a batch of them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step<T = f64> {
    /// New velocity `V^{n+1}`.
    pub v: [T; 3],
    /// Displacement over the step.
    pub dx: [T; 3],
    /// Interphase impulse received by the particle over the step, `m_p ΔV − Δt F_G`.
    pub impulse: [T; 3],
    /// The net gravity `F_G` used in the step (Table I).
    pub gravity: [T; 3],
    /// Its net weight per unit gravity `w`: `F_G = w g`, component by component.
    pub weight: T,
}

impl ParticleModel {
    /// Effective inertia `m_p + C_m ρ_l V_p`.
    pub fn effective_mass(&self) -> f64 {
        self.sphere.mass() + self.options.added_mass * self.sphere.rho_l * self.sphere.volume()
    }

    /// The net weight per unit gravity at a particle seeing `sample`: `F_G = w g` (Table I).
    #[inline(always)]
    pub fn net_weight<T: Real>(&self, sample: &FluidSample<T>) -> T {
        let phi = match self.options.gravity_mixture {
            MixtureDensity::Local => sample.phi,
            MixtureDensity::DomainAverage => T::splat(self.phi_domain),
        };
        self.sphere.net_weight(phi)
    }

    /// `F_G` at a particle seeing `sample` (Table I).
    #[inline(always)]
    pub fn gravity_force<T: Real>(&self, sample: &FluidSample<T>) -> [T; 3] {
        self.gravity_of(self.net_weight(sample))
    }

    /// `F_G = w g` for the net weight per unit gravity `w`.
    #[inline(always)]
    fn gravity_of<T: Real>(&self, w: T) -> [T; 3] {
        map3(self.g, |ga| w * ga)
    }

    /// The lift closure `F_L` (Table I) at `slip` and `omega`; with
    /// [`super::closures::LiftModel::SaffmanMeiLateral`] (issue #17's diagnostic) its component along `g` is
    /// removed, `F_L − (F_L·ĝ)ĝ`, which with `g` along an axis zeroes that component exactly.
    #[inline(always)]
    fn lift_force<T: Real>(&self, slip: [T; 3], omega: [T; 3]) -> [T; 3] {
        let fl = self.sphere.lift_force(slip, omega, &self.options);
        if self.options.lift != super::closures::LiftModel::SaffmanMeiLateral {
            return fl;
        }
        let g2: f64 = self.g.iter().map(|c| c * c).sum();
        if g2 == 0.0 {
            return fl;
        }
        let ghat = map3(self.g, |c| c / g2.sqrt());
        let along = fl[0] * ghat[0] + fl[1] * ghat[1] + fl[2] * ghat[2];
        each3(|k| fl[k] - along * ghat[k])
    }

    /// The volume fraction of the drag's hindrance `g(φ)`: the particle's (Table I) or the
    /// domain's (`hindrance_volume_fraction`, issue #17).
    #[inline(always)]
    fn hindrance_phi<T: Real>(&self, sample: &FluidSample<T>) -> T {
        match self.options.hindrance_volume_fraction {
            MixtureDensity::Local => sample.phi,
            MixtureDensity::DomainAverage => T::splat(self.phi_domain),
        }
    }

    /// The fluid acceleration used in `F_S` and `F_A` (zero if so chosen).
    #[inline(always)]
    fn acceleration<T: Real>(&self, sample: &FluidSample<T>) -> [T; 3] {
        match self.options.fluid_acceleration {
            FluidAcceleration::Zero => [T::splat(0.0); 3],
            _ => sample.accel,
        }
    }

    /// Forces that do not depend on `V`: `F_G + F_S + C_m ρ_l V_p D_t u`, given `fg` = `F_G`.
    #[inline(always)]
    fn velocity_independent_forces<T: Real>(&self, sample: &FluidSample<T>, fg: [T; 3]) -> [T; 3] {
        let phi_s = match self.options.stress_gradient_gravity {
            StressGradientGravity::DomainAverage => T::splat(self.phi_domain),
            StressGradientGravity::Local => sample.phi,
            StressGradientGravity::Dropped => T::splat(0.0),
        };
        let a = self.acceleration(sample);
        let fs = self.sphere.stress_gradient_force(a, self.g, phi_s);
        let am = self.options.added_mass * self.sphere.rho_l * self.sphere.volume();
        each3(|k| fg[k] + fs[k] + a[k] * am)
    }

    /// Right-hand side `dV/dt` at velocity `v`.
    #[inline(always)]
    fn rhs<T: Real>(&self, v: [T; 3], fixed: [T; 3], sample: &FluidSample<T>) -> [T; 3] {
        let slip = sub(sample.u, v);
        let fd = self
            .sphere
            .drag_force(slip, self.hindrance_phi(sample), &self.options);
        let fl = self.lift_force(slip, sample.omega);
        let m = self.effective_mass();
        each3(|k| (fixed[k] + fd[k] + fl[k]) / m)
    }

    /// Advances one particle (or a batch: every lane gives the bits it would alone) by `dt`.
    #[inline(always)]
    pub fn advance<T: Real>(
        &self,
        integrator: Integrator,
        v0: [T; 3],
        sample: &FluidSample<T>,
        dt: f64,
    ) -> Step<T> {
        let weight = self.net_weight(sample);
        let fg = self.gravity_of(weight);
        let fixed = self.velocity_independent_forces(sample, fg);
        let (v1, dx) = match integrator {
            Integrator::ExplicitRk2 => {
                let k1 = self.rhs(v0, fixed, sample);
                let v_star: [T; 3] = each3(|k| v0[k] + k1[k] * dt);
                let k2 = self.rhs(v_star, fixed, sample);
                let v1: [T; 3] = each3(|k| v0[k] + (k1[k] + k2[k]) * (0.5 * dt));
                (v1, each3(|k| (v0[k] + v1[k]) * (0.5 * dt)))
            }
            Integrator::Exponential => self.exponential(v0, fixed, sample, dt),
        };
        let mp = self.sphere.mass();
        Step {
            v: v1,
            dx,
            impulse: each3(|k| (v1[k] - v0[k]) * mp - fg[k] * dt),
            gravity: fg,
            weight,
        }
    }

    /// The exponential step. With Stokes drag (`f` constant over the step) one exact
    /// relaxation covers the step; where `f` varies with the slip, the step is divided into
    /// sub-steps of at most `τ/20` (at most 32 of them: beyond that the particle has relaxed
    /// within the step and its end state is the self-consistent fixed point anyway), each
    /// relaxing exactly with the drag factor iterated at its mean slip. Lift is explicit per
    /// sub-step. A single sub-step is the first relaxation itself. In a batch, each lane takes
    /// its own number of sub-steps (the others are held).
    #[inline(always)]
    fn exponential<T: Real>(
        &self,
        v0: [T; 3],
        fixed: [T; 3],
        sample: &FluidSample<T>,
        dt: f64,
    ) -> ([T; 3], [T; 3]) {
        let m = self.effective_mass();
        // the slip-independent part of the drag factor (with the hindrance) once per step
        let pre = self
            .sphere
            .drag_prefactor(self.hindrance_phi(sample), &self.options);
        let (lift0, k0) = self.lift_and_drag_factor(pre, v0, sample);
        let whole = T::splat(dt);
        let (v_one, dx_one) = self.relax(pre, v0, fixed, sample, whole, lift0, k0);
        let k1 = self
            .sphere
            .drag_factor_with(pre, norm(sub(sample.u, v_one)), &self.options);
        let linear = k0.cmp_eq(k1);
        if linear.all() {
            return (v_one, dx_one);
        }
        // ceil(Δt K/(m/20)) clamped to [1, 32] (a NaN count becomes 1)
        let substeps = ((k0.max(k1) * dt) / (m * 0.05))
            .ceil()
            .max(T::splat(1.0))
            .min(T::splat(32.0));
        let single = linear | substeps.cmp_eq(T::splat(1.0));
        if single.all() {
            return (v_one, dx_one);
        }
        let h = whole / substeps;
        let (mut v, mut dx) = (v0, [T::splat(0.0); 3]);
        for s in 0..substeps.max_lane() as usize {
            let active = T::splat(s as f64).cmp_lt(substeps);
            let (lift, k) = if s == 0 {
                (lift0, k0)
            } else {
                self.lift_and_drag_factor(pre, v, sample)
            };
            let (v1, d) = self.relax(pre, v, fixed, sample, h, lift, k);
            for a in 0..3 {
                v[a] = T::select(active, v1[a], v[a]);
                dx[a] = T::select(active, dx[a] + d[a], dx[a]);
            }
        }
        (
            each3(|a| T::select(single, v_one[a], v[a])),
            each3(|a| T::select(single, dx_one[a], dx[a])),
        )
    }

    /// The lift and the drag factor at velocity `v` (`pre`: the drag prefactor).
    #[inline(always)]
    fn lift_and_drag_factor<T: Real>(
        &self,
        pre: T,
        v: [T; 3],
        sample: &FluidSample<T>,
    ) -> ([T; 3], T) {
        let slip = sub(sample.u, v);
        let lift = self.lift_force(slip, sample.omega);
        let k = self.sphere.drag_factor_with(pre, norm(slip), &self.options);
        (lift, k)
    }

    /// One exact relaxation over `h` from `v0`, where the lift is `lift` and the drag factor
    /// `k_start`: the drag factor is iterated at the mean slip (at most four times; it stops
    /// when the factor repeats, at once for Stokes drag; in a batch, per lane).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn relax<T: Real>(
        &self,
        pre: T,
        v0: [T; 3],
        fixed: [T; 3],
        sample: &FluidSample<T>,
        h: T,
        lift: [T; 3],
        k_start: T,
    ) -> ([T; 3], [T; 3]) {
        let other: [T; 3] = each3(|k| fixed[k] + lift[k]);
        let m = self.effective_mass();
        let mut kd = k_start;
        let mut iterating = T::splat_mask(true);
        let mut result = (v0, [T::splat(0.0); 3]);
        for iteration in 0..4 {
            let tau = T::splat(m) / kd;
            // e^{−h/τ} − 1, accurate for small h/τ; the decay e^{−h/τ} and the mean factor
            // (1 − e^{−h/τ})/(h/τ) follow from it
            let em1 = (-h / tau).exp_m1();
            let decay = em1 + 1.0;
            let mean_factor = -em1 * tau / h;
            let v_inf: [T; 3] = each3(|k| sample.u[k] + other[k] / kd);
            let v_mean: [T; 3] = each3(|k| v_inf[k] + (v0[k] - v_inf[k]) * mean_factor);
            for k in 0..3 {
                let v1 = v_inf[k] + (v0[k] - v_inf[k]) * decay;
                result.0[k] = T::select(iterating, v1, result.0[k]);
                result.1[k] = T::select(iterating, v_mean[k] * h, result.1[k]);
            }
            if iteration == 3 {
                break;
            }
            let next =
                self.sphere
                    .drag_factor_with(pre, norm(sub(sample.u, v_mean)), &self.options);
            iterating = iterating & !next.cmp_eq(kd);
            if !iterating.any() {
                break;
            }
            kd = T::select(iterating, next, kd);
        }
        result
    }
}

#[inline(always)]
fn sub<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::closures::gravity_for_reynolds;

    fn model(re: f64) -> ParticleModel {
        let d = 0.25;
        let vt = 0.125 / 1000.0;
        let sphere = SpherePhysics {
            d,
            rho_p: 2.5,
            rho_l: 1.0,
            nu: vt * d / re,
        };
        let options = ClosureOptions::default();
        let g = gravity_for_reynolds(re, &sphere, options.drag_law);
        ParticleModel {
            sphere,
            g: [0.0, 0.0, -g],
            phi_domain: 0.0,
            options,
        }
    }

    /// `lift = "saffman_mei_lateral"` (issue #17's diagnostic): the default's lift with its
    /// component along gravity removed — exactly zero along z for g along −z with the lateral
    /// components' bits kept, orthogonal to a tilted g to round-off, and the removed part the
    /// full lift's projection on ĝ; and a step with it differs from the default's only through
    /// the vertical lift (the same horizontal velocity bit for bit under Stokes drag).
    #[test]
    fn lateral_lift_drops_the_component_along_gravity() {
        use crate::particles::closures::LiftModel;
        let mut m = model(0.05);
        let vt = 0.125 / 1000.0;
        let (slip, omega) = ([0.9 * vt, 0.2 * vt, 0.3 * vt], [1e-6, 3e-6, 0.0]);
        let full = m.sphere.lift_force(slip, omega, &m.options);
        let size = full.iter().map(|c| c * c).sum::<f64>().sqrt();
        assert!(
            full[2].abs() > 0.2 * size,
            "the test lift has a vertical part: {full:?}"
        );
        let default = m;
        m.options.lift = LiftModel::SaffmanMeiLateral;
        let lateral = m.lift_force(slip, omega);
        assert_eq!(lateral, [full[0], full[1], 0.0]);
        let g = m.g[2].abs();
        m.g = [0.3 * g, -0.4 * g, -0.8 * g];
        let tilted = m.lift_force(slip, omega);
        let gn = m.g.iter().map(|c| c * c).sum::<f64>().sqrt();
        let ghat = m.g.map(|c| c / gn);
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        assert!(dot(tilted, ghat).abs() < 1e-15 * size);
        for k in 0..3 {
            let rebuilt = tilted[k] + dot(full, ghat) * ghat[k];
            assert!((rebuilt - full[k]).abs() < 1e-15 * size, "component {k}");
        }
        // one step from rest in a sheared sample: the vertical lift is what differs
        m.g = default.g;
        let sample = FluidSample {
            u: [0.1 * vt, 0.0, 0.0],
            omega,
            accel: [0.0; 3],
            phi: 0.0,
        };
        let v0 = [0.0, 0.0, -vt];
        let a = default.advance(Integrator::Exponential, v0, &sample, 1.0);
        let b = m.advance(Integrator::Exponential, v0, &sample, 1.0);
        assert_eq!([a.v[0], a.v[1]], [b.v[0], b.v[1]]);
        assert_ne!(a.v[2], b.v[2]);
    }

    /// `hindrance_volume_fraction = "domain_average"` (issue #17): the drag's g(φ) takes the
    /// domain's φ, whatever the particle samples, so a step at the local φ = 0.1 equals, bit for
    /// bit, the step of the default reading at φ = φ_domain (the other φ-dependent forces held
    /// at the domain φ in both).
    #[test]
    fn domain_hindrance_ignores_the_local_volume_fraction() {
        use crate::particles::closures::MixtureDensity;
        let mut m = model(0.05);
        m.phi_domain = 0.01;
        m.options.gravity_mixture = MixtureDensity::DomainAverage;
        let sample = |phi: f64| FluidSample {
            u: [1e-5, -2e-5, 3e-5],
            omega: [1e-4, 2e-4, -1e-4],
            phi,
            ..FluidSample::default()
        };
        let mut domain = m;
        domain.options.hindrance_volume_fraction = MixtureDensity::DomainAverage;
        for integrator in [Integrator::ExplicitRk2, Integrator::Exponential] {
            let v0 = [2e-5, 0.0, -1e-4];
            let a = domain.advance(integrator, v0, &sample(0.1), 1.0);
            let b = m.advance(integrator, v0, &sample(0.01), 1.0);
            assert_eq!(a, b);
            // and the local reading does see the local φ
            assert_ne!(m.advance(integrator, v0, &sample(0.1), 1.0).v, b.v);
        }
    }

    /// A batch in SIMD lanes gives every particle the bits it gets alone in a batch (its
    /// sample in every lane), and within 1e-12 of the scalar `f64` path (the lanes' polynomial
    /// `exp`, `expm1` and `powf` against the C library's, issue #16): across the drag
    /// regimes (Stokes, Schiller–Naumann with sub-steps, Newton), both integrators, the lifts
    /// as printed and with McLaughlin's factor, and with lanes of zero slip, zero vorticity or a non-finite state beside
    /// ordinary ones (which must stay unaffected by it).
    #[test]
    fn lanes_give_each_particle_its_scalar_bits() {
        use crate::particles::closures::{DragLaw, LiftModel};
        use crate::particles::lanes::{Lanes, WIDTH};
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut checked = 0;
        for re in [0.05, 0.52, 2.53, 50.0, 2000.0] {
            for (law, lift) in [
                (DragLaw::PaperPiecewise, LiftModel::SaffmanMei),
                (DragLaw::SchillerNaumann, LiftModel::SaffmanMeiAsPrinted),
                (DragLaw::PaperPiecewise, LiftModel::MclaughlinMei),
            ] {
                let mut m = model(re);
                m.options.drag_law = law;
                m.options.lift = lift;
                m.phi_domain = 0.01;
                let vt = re * m.sphere.nu / m.sphere.d;
                for integrator in [Integrator::ExplicitRk2, Integrator::Exponential] {
                    for dt in [1.0, 20.0] {
                        let mut scalar = [FluidSample::default(); WIDTH];
                        let mut v0 = [[0.0; 3]; WIDTH];
                        for (lane, (s, v)) in scalar.iter_mut().zip(&mut v0).enumerate() {
                            let mut r = || rng.random_range(-1.0..1.0);
                            *s = FluidSample {
                                u: [r() * vt, r() * vt, r() * vt],
                                omega: [r() * 1e-3, r() * 1e-3, r() * 1e-3],
                                accel: [r() * 1e-7, r() * 1e-7, r() * 1e-7],
                                phi: 0.01 * (1.0 + r()),
                            };
                            *v = [r() * vt, r() * vt, -vt * (1.0 + r())];
                            match lane {
                                0 => *v = s.u,                     // no slip
                                1 => s.omega = [0.0; 3],           // no vorticity
                                2 if dt > 1.0 => s.phi = f64::NAN, // a broken state
                                _ => {}
                            }
                        }
                        let lanes = |f: &dyn Fn(usize) -> f64| Lanes(std::array::from_fn(f));
                        let batch = FluidSample {
                            u: std::array::from_fn(|a| lanes(&|l| scalar[l].u[a])),
                            omega: std::array::from_fn(|a| lanes(&|l| scalar[l].omega[a])),
                            accel: std::array::from_fn(|a| lanes(&|l| scalar[l].accel[a])),
                            phi: lanes(&|l| scalar[l].phi),
                        };
                        let bv = std::array::from_fn(|a| lanes(&|l| v0[l][a]));
                        let together = m.advance(integrator, bv, &batch, dt);
                        for lane in 0..WIDTH {
                            let one = |x: Lanes| Lanes([x.0[lane]; WIDTH]);
                            let replicas = FluidSample {
                                u: batch.u.map(one),
                                omega: batch.omega.map(one),
                                accel: batch.accel.map(one),
                                phi: one(batch.phi),
                            };
                            let alone = m.advance(integrator, bv.map(one), &replicas, dt);
                            let scalar = m.advance(integrator, v0[lane], &scalar[lane], dt);
                            // the bits, with every NaN alike (its sign and payload may
                            // differ between SIMD and scalar instructions)
                            let bits = |x: [f64; 3]| {
                                x.map(|c| if c.is_nan() { u64::MAX } else { c.to_bits() })
                            };
                            let at = |x: [Lanes; 3], l: usize| x.map(|c| c.0[l]);
                            let what =
                                format!("Re {re} {law:?} {integrator:?} dt {dt} lane {lane}");
                            let pairs = [
                                (together.v, alone.v, scalar.v, vt),
                                (together.dx, alone.dx, scalar.dx, vt * dt),
                                (
                                    together.impulse,
                                    alone.impulse,
                                    scalar.impulse,
                                    m.sphere.mass() * vt,
                                ),
                            ];
                            for (t, a, sc, scale) in pairs {
                                assert_eq!(bits(at(t, lane)), bits(at(a, 0)), "{what}");
                                for (g, w) in at(t, lane).into_iter().zip(sc) {
                                    let close = (g - w).abs() <= 1e-12 * (w.abs() + scale);
                                    assert!(close || (g.is_nan() && w.is_nan()), "{what}: {g} {w}");
                                }
                            }
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(checked, 5 * 3 * 2 * 2 * WIDTH);
    }

    #[test]
    fn both_integrators_reach_the_terminal_velocity() {
        for re in [0.05, 2.53] {
            let m = model(re);
            let vt = 0.125 / 1000.0;
            for integrator in [Integrator::ExplicitRk2, Integrator::Exponential] {
                let mut v = [0.0; 3];
                for _ in 0..200_000 {
                    v = m.advance(integrator, v, &FluidSample::default(), 1.0).v;
                }
                assert!(
                    (-v[2] / vt - 1.0).abs() < 1e-9,
                    "{re} {integrator:?}: {}",
                    v[2]
                );
            }
        }
    }

    #[test]
    fn exponential_step_is_stable_for_steps_beyond_the_response_time() {
        // Re = 0.001: τ_m = 0.3 steps
        let m = model(0.001);
        let mut v = [0.0; 3];
        for _ in 0..50 {
            v = m
                .advance(Integrator::Exponential, v, &FluidSample::default(), 1.0)
                .v;
        }
        assert!((-v[2] / 1.25e-4 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn impulse_is_momentum_change_minus_gravity() {
        let m = model(0.5);
        let sample = FluidSample {
            u: [1e-5, -2e-5, 3e-5],
            omega: [1e-4, 0.0, -2e-4],
            accel: [1e-8, 0.0, 0.0],
            phi: 0.01,
        };
        let v0 = [2e-5, 0.0, -1e-4];
        let s = m.advance(Integrator::ExplicitRk2, v0, &sample, 1.0);
        let fg = m.gravity_force(&sample);
        for k in 0..3 {
            let expected = m.sphere.mass() * (s.v[k] - v0[k]) - fg[k];
            assert_eq!(s.impulse[k], expected);
        }
    }
}
