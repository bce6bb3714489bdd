//! Newton's equations for one particle, Eqs. (15)–(16), with the closures of Table I:
//! `(m_p + C_m ρ_l V_p) dV/dt = F_G + F_S + F_D + F_L + C_m ρ_l V_p D_t u` (the added-mass
//! force `F_A = C_m ρ_l V_p (D_t u − dV/dt)` with its `dV/dt` part moved to the left).
//!
//! The fluid quantities at the particle are frozen over a step. Two integrators:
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
use serde::{Deserialize, Serialize};

/// What a particle sees of the fluid (interpolated with Eq. 17).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FluidSample {
    /// Fluid velocity `u`.
    pub u: [f64; 3],
    /// Vorticity `ω = ∇ × u`.
    pub omega: [f64; 3],
    /// Fluid acceleration `D_t u` (already reduced according to [`FluidAcceleration`]).
    pub accel: [f64; 3],
    /// Local particle volume fraction `φ_p`.
    pub phi: f64,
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

/// The result of one step for one particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// New velocity `V^{n+1}`.
    pub v: [f64; 3],
    /// Displacement over the step.
    pub dx: [f64; 3],
    /// Interphase impulse received by the particle over the step, `m_p ΔV − Δt F_G`.
    pub impulse: [f64; 3],
}

impl ParticleModel {
    /// Effective inertia `m_p + C_m ρ_l V_p`.
    pub fn effective_mass(&self) -> f64 {
        self.sphere.mass() + self.options.added_mass * self.sphere.rho_l * self.sphere.volume()
    }

    /// `F_G` at a particle seeing `sample` (Table I).
    pub fn gravity_force(&self, sample: &FluidSample) -> [f64; 3] {
        let phi = match self.options.gravity_mixture {
            MixtureDensity::Local => sample.phi,
            MixtureDensity::DomainAverage => self.phi_domain,
        };
        self.sphere.gravity_force(self.g, phi)
    }

    /// The fluid acceleration used in `F_S` and `F_A` (zero if so chosen).
    fn acceleration(&self, sample: &FluidSample) -> [f64; 3] {
        match self.options.fluid_acceleration {
            FluidAcceleration::Zero => [0.0; 3],
            _ => sample.accel,
        }
    }

    /// Forces that do not depend on `V`: `F_G + F_S + C_m ρ_l V_p D_t u`.
    fn velocity_independent_forces(&self, sample: &FluidSample) -> [f64; 3] {
        let phi_s = match self.options.stress_gradient_gravity {
            StressGradientGravity::DomainAverage => self.phi_domain,
            StressGradientGravity::Local => sample.phi,
            StressGradientGravity::Dropped => 0.0,
        };
        let a = self.acceleration(sample);
        let fg = self.gravity_force(sample);
        let fs = self.sphere.stress_gradient_force(a, self.g, phi_s);
        let am = self.options.added_mass * self.sphere.rho_l * self.sphere.volume();
        std::array::from_fn(|k| fg[k] + fs[k] + am * a[k])
    }

    /// Right-hand side `dV/dt` at velocity `v`.
    fn rhs(&self, v: [f64; 3], fixed: [f64; 3], sample: &FluidSample) -> [f64; 3] {
        let slip = sub(sample.u, v);
        let fd = self.sphere.drag_force(slip, sample.phi, &self.options);
        let fl = self.sphere.lift_force(slip, sample.omega, &self.options);
        let m = self.effective_mass();
        std::array::from_fn(|k| (fixed[k] + fd[k] + fl[k]) / m)
    }

    /// Advances one particle by `dt`.
    pub fn advance(
        &self,
        integrator: Integrator,
        v0: [f64; 3],
        sample: &FluidSample,
        dt: f64,
    ) -> Step {
        let fixed = self.velocity_independent_forces(sample);
        let (v1, dx) = match integrator {
            Integrator::ExplicitRk2 => {
                let k1 = self.rhs(v0, fixed, sample);
                let v_star: [f64; 3] = std::array::from_fn(|k| v0[k] + dt * k1[k]);
                let k2 = self.rhs(v_star, fixed, sample);
                let v1: [f64; 3] = std::array::from_fn(|k| v0[k] + 0.5 * dt * (k1[k] + k2[k]));
                (v1, std::array::from_fn(|k| 0.5 * dt * (v0[k] + v1[k])))
            }
            Integrator::Exponential => self.exponential(v0, fixed, sample, dt),
        };
        let fg = self.gravity_force(sample);
        let mp = self.sphere.mass();
        Step {
            v: v1,
            dx,
            impulse: std::array::from_fn(|k| mp * (v1[k] - v0[k]) - dt * fg[k]),
        }
    }

    /// The exponential step. With Stokes drag (`f` constant over the step) one exact
    /// relaxation covers the step; where `f` varies with the slip, the step is divided into
    /// sub-steps of at most `τ/20` (at most 32 of them: beyond that the particle has relaxed
    /// within the step and its end state is the self-consistent fixed point anyway), each
    /// relaxing exactly with the drag factor iterated at its mean slip. Lift is explicit per
    /// sub-step.
    fn exponential(
        &self,
        v0: [f64; 3],
        fixed: [f64; 3],
        sample: &FluidSample,
        dt: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let m = self.effective_mass();
        // the slip-independent part of the drag factor (with the hindrance) once per step
        let pre = self.sphere.drag_prefactor(sample.phi, &self.options);
        let start = |v: [f64; 3]| {
            let slip = sub(sample.u, v);
            let lift = self.sphere.lift_force(slip, sample.omega, &self.options);
            (
                lift,
                self.sphere.drag_factor_with(pre, norm(slip), &self.options),
            )
        };
        let (lift0, k0) = start(v0);
        let (v_one, dx_one) = self.relax(pre, v0, fixed, sample, dt, lift0, k0);
        let k1 = self
            .sphere
            .drag_factor_with(pre, norm(sub(sample.u, v_one)), &self.options);
        if k0 == k1 {
            return (v_one, dx_one);
        }
        let substeps = ((dt * k0.max(k1) / (m * 0.05)).ceil() as usize).clamp(1, 32);
        let h = dt / substeps as f64;
        let (mut v, mut dx) = (v0, [0.0; 3]);
        for s in 0..substeps {
            let (lift, k) = if s == 0 { (lift0, k0) } else { start(v) };
            let (v1, d) = self.relax(pre, v, fixed, sample, h, lift, k);
            v = v1;
            for k in 0..3 {
                dx[k] += d[k];
            }
        }
        (v, dx)
    }

    /// One exact relaxation over `h` from `v0`, where the lift is `lift` and the drag factor
    /// `k_start`: the drag factor is iterated at the mean slip (at most four times; it stops
    /// when the factor repeats, at once for Stokes drag).
    #[allow(clippy::too_many_arguments)]
    fn relax(
        &self,
        pre: f64,
        v0: [f64; 3],
        fixed: [f64; 3],
        sample: &FluidSample,
        h: f64,
        lift: [f64; 3],
        k_start: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let other: [f64; 3] = std::array::from_fn(|k| fixed[k] + lift[k]);
        let m = self.effective_mass();
        let mut kd = k_start;
        let mut result = (v0, [0.0; 3]);
        for iteration in 0..4 {
            let tau = m / kd;
            // e^{−h/τ} − 1, accurate for small h/τ; the decay e^{−h/τ} and the mean factor
            // (1 − e^{−h/τ})/(h/τ) follow from it
            let em1 = (-h / tau).exp_m1();
            let decay = 1.0 + em1;
            let mean_factor = -em1 * tau / h;
            let v_inf: [f64; 3] = std::array::from_fn(|k| sample.u[k] + other[k] / kd);
            let v1 = std::array::from_fn(|k| v_inf[k] + (v0[k] - v_inf[k]) * decay);
            let v_mean: [f64; 3] =
                std::array::from_fn(|k| v_inf[k] + (v0[k] - v_inf[k]) * mean_factor);
            result = (v1, v_mean.map(|v| v * h));
            if iteration == 3 {
                break;
            }
            let next =
                self.sphere
                    .drag_factor_with(pre, norm(sub(sample.u, v_mean)), &self.options);
            if next == kd {
                break;
            }
            kd = next;
        }
        result
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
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
