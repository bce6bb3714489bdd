//! One coupled step of [`CoupledSystem`], phase by phase in the order of the module
//! documentation of [`super::system`] (steps 1–6); the grid passes of steps 1, 4 and 6 are in
//! [`super::step_passes`].

use super::decomposition::Faces;
use super::fast_particles::ParticleInputs;
use super::grid_ops::{vorticity_and_acceleration, PackInputs};
use super::mapping::stencil;
use super::step_passes::{lagged_velocity, source_sweep, LaggedInputs, SweepInputs};
use super::system::{
    Compensation, CoupledSystem, CouplingError, CouplingOptions, ReferenceFields, StepBudget,
};
use super::SelfInteraction;
use crate::fluid::{FluidKernel, Forcing, VectorField};
use crate::particles::closures::FluidAcceleration;
use crate::particles::motion::FluidSample;
use crate::particles::store::{components, wrap};
use std::time::Instant;

/// The self-interaction correction, if on: only a particle that acts on the fluid disturbs
/// it.
fn correction<'a>(
    options: &CouplingOptions,
    si: &'a Option<SelfInteraction>,
) -> Option<&'a SelfInteraction> {
    si.as_ref()
        .filter(|_| options.self_correction && options.two_way)
}

/// Seconds since `clock`, which is reset to now.
fn lap(clock: &mut Instant) -> f64 {
    let now = Instant::now();
    let dt = (now - *clock).as_secs_f64();
    *clock = now;
    dt
}

impl CoupledSystem {
    /// Performs one coupled step (see the module documentation of [`super::system`]).
    ///
    /// On error the step has been carried out part way (velocities and fluid forces of some or
    /// all particles overwritten, on the reference path some positions moved): the system must
    /// not be stepped again; restart from a saved state instead.
    pub fn step(&mut self, kernel: &dyn FluidKernel) -> Result<(), CouplingError> {
        let dt = 1.0;
        let fast = kernel.fast_coupling();
        let mut clock = Instant::now();
        assert!(
            fast || self.work.halo.comm.is_none(),
            "a decomposed system steps with the fast kernel"
        );
        if fast {
            let w = &self.work;
            let time = self.fluid.time();
            self.fast
                .maybe_sort(&w.grid, &mut self.particles, time, &w.halo);
        }
        self.phase_times.sort += lap(&mut clock);

        // 1.–2. u*, then ω and D_t u on the grid
        self.node_velocity();
        self.grid_fields(fast, dt);
        self.phase_times.grid += lap(&mut clock);

        // 3. particles: sample, advance, distribute the interphase impulse
        let mut budget = StepBudget::default();
        // the fast path's spread of the interphase force overwrites the arrays (issue #16: no
        // serial fill of them first); the reference path adds particle by particle, and
        // one-way coupling leaves them zero
        if !(fast && self.options.two_way) {
            for c in &mut self.work.force.comp {
                c.fill(0.0);
            }
        }
        if fast {
            self.advance_fast(dt, &mut budget)?;
        } else {
            self.advance_reference(dt, &mut budget)?;
        }
        self.phase_times.particles += lap(&mut clock);
        let w = &mut self.work;
        w.halo.fold(
            &w.grid,
            &mut w.force.comp.each_mut().map(|c| c.as_mut_slice()),
        );

        // 4.–5. φ_p at x^{n+1}, spread in slabs on either path (as at the start, so that ∂_t φ
        // has no round-off part from two summation orders); force density; mass source
        let volume = self.model.sphere.volume();
        // (the spread overwrites φ_p^{n+1}: each slab zeroes its own planes first)
        self.fast.bucket(&w.grid, &self.particles);
        self.fast
            .distribute_scalar(&w.grid, &self.particles, |_| volume, &mut w.phi_next.data);
        w.halo.fold(&w.grid, &mut [&mut w.phi_next.data]);
        w.halo.fill(&w.grid, &mut [&mut w.phi_next.data]);
        self.phase_times.spreading += lap(&mut clock);
        let sums = self.force_density_and_sources(dt, &mut budget)?;

        // 6. the compensating force and the fluid step
        self.work.uniform = self.compensating_force(&budget, &sums);
        let nodes = self.work.grid.global_len() as f64;
        budget.compensation = self.work.uniform.map(|c| c * nodes);
        if self.options.two_way {
            // Σ f^φ, and Σ u f^φ = A + B F_c with the collision's u (Eq. 10)
            budget.mass_source = sums[4];
            budget.source_momentum =
                std::array::from_fn(|c| sums[c] + sums[3] * self.work.uniform[c]);
        }
        self.phase_times.sources += lap(&mut clock);
        self.fluid_step(kernel);
        self.phase_times.fluid += lap(&mut clock);
        self.phase_times.communication = self.work.halo.communication_seconds();
        self.phase_times.steps += 1;
        self.budget = budget;
        Ok(())
    }

    /// Step 1: `u*` with the lagged half force from the arriving moments `ρ⁻, j⁻`, halo
    /// filled (its density `ρ*` is formed where read, by the mass source).
    fn node_velocity(&mut self) {
        let level = self.fast.level();
        let w = &mut self.work;
        self.fluid
            .arriving_moments_into(&mut w.rho_minus, &mut w.j_minus);
        let inputs = LaggedInputs {
            rho_minus: &w.rho_minus,
            j_minus: &w.j_minus,
            force: &w.force,
            uniform: w.uniform,
        };
        lagged_velocity(&w.grid, &inputs, level, &mut w.u_star);
        w.halo.fill(
            &w.grid,
            &mut w.u_star.comp.each_mut().map(|c| c.as_mut_slice()),
        );
    }

    /// Step 2: vorticity and fluid acceleration on the grid (the fast path packs them per node
    /// with u* and φ_p as it computes them; the reference path keeps them as fields), and the
    /// lift's vorticity filtered at the Oseen length where asked for.
    fn grid_fields(&mut self, fast: bool, dt: f64) {
        let w = &mut self.work;
        let grid = &w.grid;
        if fast {
            let inputs = PackInputs {
                u: &w.u_star,
                u_prev: w.u_prev.as_ref(),
                acceleration: self.model.options.fluid_acceleration,
                dt,
                phi: &w.phi_p,
            };
            self.fast.pack(grid, &inputs, &w.halo);
        } else {
            // without a time derivative and the advective part, D_t u is zero
            let mode = self.model.options.fluid_acceleration;
            let ReferenceFields { vorticity, accel } =
                w.reference_fields.get_or_insert_with(|| ReferenceFields {
                    vorticity: VectorField::filled(grid, [0.0; 3]),
                    accel: VectorField::filled(grid, [0.0; 3]),
                });
            vorticity_and_acceleration(
                grid,
                &w.u_star,
                w.u_prev
                    .as_ref()
                    .filter(|_| mode != FluidAcceleration::Zero),
                mode == FluidAcceleration::Material,
                dt,
                vorticity,
                accel,
            );
            w.halo.fill(
                grid,
                &mut vorticity.comp.each_mut().map(|c| c.as_mut_slice()),
            );
            w.halo
                .fill(grid, &mut accel.comp.each_mut().map(|c| c.as_mut_slice()));
        }
        let Some(filter) = &self.vorticity_filter else {
            return;
        };
        let mut omega = VectorField::filled(grid, [0.0; 3]);
        match &w.halo.comm {
            Some(comm) => filter.vorticity_on_slab(
                grid,
                &w.u_star,
                &mut omega,
                &w.halo.bounds,
                comm.rank(),
                |local| w.halo.all_gather(local),
            ),
            None => filter.vorticity(grid, &w.u_star, &mut omega),
        }
        if fast {
            // as the packed values: the x, y halo, and on a slab the top z-halo plane only
            // (all a stencil reads beyond its slab)
            let mut comps = omega.comp.each_mut().map(|c| c.as_mut_slice());
            w.halo.fill_wide(grid, 1, &mut comps, Faces::Top);
            self.fast.overwrite_vorticity(&omega);
        } else if let Some(r) = &mut w.reference_fields {
            r.vorticity = omega;
            w.halo.fill(
                grid,
                &mut r.vorticity.comp.each_mut().map(|c| c.as_mut_slice()),
            );
        }
    }

    /// Step 3 on the fast path: the particles in chunks, the step's sums by slab in slab order
    /// over all ranks, the interphase force spread, the particles moved and migrated.
    fn advance_fast(&mut self, dt: f64, budget: &mut StepBudget) -> Result<(), CouplingError> {
        let w = &mut self.work;
        let grid = &w.grid;
        let inputs = ParticleInputs {
            grid,
            model: &self.model,
            integrator: self.options.integrator,
            correction: correction(&self.options, &self.self_interaction),
            volume_fraction_terms: self.options.two_way && self.options.volume_fraction_terms,
        };
        let non_finite = self.fast.advance(&inputs, &mut self.particles, dt);
        self.fast.bucket(grid, &self.particles);
        let sums = self
            .fast
            .slab_sums(&self.particles, self.model.g, non_finite.is_some());
        let total = w.halo.ordered_total(&sums);
        if total[6] != 0.0 {
            return Err(CouplingError::NonFinite {
                particle: non_finite.unwrap_or(usize::MAX),
                step: self.fluid.time(),
            });
        }
        budget.gravity = [total[0], total[1], total[2]];
        budget.interphase = [total[3], total[4], total[5]];
        if self.options.two_way {
            let ff = components(&self.particles.fluid_force, self.particles.len());
            let [fx, fy, fz] = &mut w.force.comp;
            self.fast.distribute_vector(
                grid,
                &self.particles,
                |p| [ff[0][p], ff[1][p], ff[2][p]],
                [fx, fy, fz],
            );
        }
        self.fast.move_particles(&mut self.particles);
        self.fast
            .migrate(grid, &mut self.particles, &w.halo)
            .map_err(CouplingError::Migration)
    }

    /// Step 3 on the reference path: particle by particle, Eq. (17) sampling, the integrator,
    /// and the spreading of Eq. (18) as it goes.
    fn advance_reference(&mut self, dt: f64, budget: &mut StepBudget) -> Result<(), CouplingError> {
        let two_way = self.options.two_way;
        let vf = two_way && self.options.volume_fraction_terms;
        let volume = self.model.sphere.volume();
        let correction = correction(&self.options, &self.self_interaction);
        let w = &mut self.work;
        let grid = &w.grid;
        let box_length = grid.global().map(|n| n as f64);
        let ReferenceFields { vorticity, accel } = w
            .reference_fields
            .as_ref()
            .expect("allocated by the grid phase of this step");
        let p = &mut self.particles;
        for k in 0..p.len() {
            let x = p.position(k);
            let st = stencil(grid, x);
            let mut sample = FluidSample {
                u: st.interpolate_vector(&w.u_star),
                omega: st.interpolate_vector(vorticity),
                accel: st.interpolate_vector(accel),
                phi: st.interpolate_scalar(&w.phi_p),
            };
            if let Some(si) = correction {
                let given = [0, 1, 2].map(|a| p.fluid_force[a][k]);
                si.correct(&st, x, given, vf, volume, &mut sample);
            }
            let v0 = p.velocity(k);
            let step = self.model.advance(self.options.integrator, v0, &sample, dt);
            if !step.v.iter().all(|v| v.is_finite()) {
                return Err(CouplingError::NonFinite {
                    particle: k,
                    step: self.fluid.time(),
                });
            }
            let to_fluid = step.impulse.map(|i| -i / dt);
            if two_way {
                st.spread_vector(&mut w.force, to_fluid);
            }
            for a in 0..3 {
                p.fluid_force[a][k] = to_fluid[a];
                p.v[a][k] = step.v[a];
                p.x[a][k] = wrap(x[a] + step.dx[a], box_length[a]);
                budget.gravity[a] += step.gravity[a];
                budget.interphase[a] -= to_fluid[a];
            }
        }
        Ok(())
    }

    /// Steps 4–6 in one sweep ([`source_sweep`]): the force density `f = F/φ_l` with its sums
    /// (φ_l = 1 without the volume-fraction terms; reading P11), the external body force, the
    /// mass source of Eq. (7) over the step, and the totals `[A (3), B, Σ f^φ]` of the
    /// compensation sums over the whole domain, which are returned (zero where the step
    /// spreads no mass source: one-way coupling, or the volume-fraction terms off, when `f^φ`
    /// is zero at every node).
    fn force_density_and_sources(
        &mut self,
        dt: f64,
        budget: &mut StepBudget,
    ) -> Result<[f64; 5], CouplingError> {
        let vf = self.options.two_way && self.options.volume_fraction_terms;
        let level = self.fast.level();
        let w = &mut self.work;
        let grid = &w.grid;
        let inputs = SweepInputs {
            phi_old: &w.phi_p,
            phi_new: &w.phi_next,
            rho_minus: &w.rho_minus,
            j_minus: &w.j_minus,
            u: &w.u_star,
            body: self.body_force.as_ref(),
            vf,
            dt,
        };
        let planes = source_sweep(grid, &inputs, level, &mut w.force, &mut w.mass_source);
        let sums = w.halo.ordered_total(&planes);
        if sums[6] != 0.0 {
            // the flag is global; the node is on one rank
            let found = grid
                .interior()
                .map(|x| (x, w.phi_p.data[grid.interior_index(x[0], x[1], x[2])]))
                .find(|(_, p)| (1.0 - p).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater));
            return Err(CouplingError::VolumeFraction {
                node: found.map(|(x, _)| grid.global_coordinates(x)),
                phi: found.map_or(f64::NAN, |(_, p)| p),
            });
        }
        // (the body force is added after the force density's sums, which are the particles')
        budget.back_coupling_liquid_weighted = [sums[0], sums[1], sums[2]];
        budget.back_coupling = [sums[3], sums[4], sums[5]];
        Ok(std::array::from_fn(|k| sums[7 + k]))
    }

    /// Step 6: the uniform compensating force of Sec. III ([`Compensation`]), from the step's
    /// budget so far and the mass source's compensation sums `ab`
    /// ([`Self::force_density_and_sources`]).
    fn compensating_force(&self, budget: &StepBudget, ab: &[f64; 5]) -> [f64; 3] {
        let nodes = self.work.grid.global_len() as f64;
        if !self.options.two_way {
            return [0.0; 3];
        }
        match self.options.compensation {
            Compensation::Weight => budget.gravity.map(|g| -g / nodes),
            Compensation::Paper => {
                let m = &self.model;
                let excess = m.phi_domain * (m.sphere.rho_p - m.sphere.rho_l);
                m.g.map(|g| -excess * g)
            }
            Compensation::TotalMomentum => {
                // Σ u f^φ with u = (j⁻ + (f + F_c)/2)/ρ⁻ = A + B F_c
                std::array::from_fn(|c| {
                    let excess = budget.back_coupling[c] - budget.back_coupling_liquid_weighted[c];
                    -(budget.gravity[c] + excess + ab[c]) / (nodes + ab[3])
                })
            }
        }
    }

    /// Step 6: the fluid step with `f`, `F_c` and `f^φ`, and the fields kept for the next step
    /// (u* for the next ∂_t u, not formed with a zero fluid acceleration; the new volume
    /// fraction).
    fn fluid_step(&mut self, kernel: &dyn FluidKernel) {
        let two_way = self.options.two_way;
        let w = &mut self.work;
        let forcing = if two_way {
            Forcing {
                force: Some(&w.force),
                uniform_force: w.uniform,
                mass_source: Some(&w.mass_source),
            }
        } else if self.body_force.is_some() {
            // one-way: the body force alone (the particles spread nothing)
            Forcing {
                force: Some(&w.force),
                ..Forcing::none()
            }
        } else {
            Forcing::none()
        };
        kernel.step(&mut self.fluid, &forcing);
        w.halo.exchange_populations(&mut self.fluid);
        if self.model.options.fluid_acceleration != FluidAcceleration::Zero {
            match &mut w.u_prev {
                Some(prev) => std::mem::swap(prev, &mut w.u_star),
                None => w.u_prev = Some(w.u_star.clone()),
            }
        }
        std::mem::swap(&mut w.phi_p, &mut w.phi_next);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::setup::{build_system, initial_positions};
    use crate::cases::{derive, CaseInputs};
    use crate::fluid::kernel_by_name;

    /// A small paper-like system (L/d_p = 32) before its first step.
    fn system() -> CoupledSystem {
        let inputs = CaseInputs {
            l_over_dp: 32.0,
            ..CaseInputs::paper_base()
        };
        let case = derive(&inputs).unwrap();
        build_system(&inputs, &case, &initial_positions(&inputs, &case))
    }

    /// A particle velocity that is not finite stops the step with that particle (its index in
    /// storage order, which the fast path's sort may have changed) on either path, and a
    /// node with no liquid stops it with the node and its φ_p.
    #[test]
    fn a_step_that_cannot_be_carried_out_says_where() {
        for name in ["fast", "reference"] {
            let kernel = kernel_by_name(name).unwrap();
            let mut s = system();
            // the highest particle: last after the sort by cell, so in the last chunk (626
            // particles, chunks of 512), whose index offset the error must include
            let k = (0..s.particles.len())
                .max_by(|&a, &b| s.particles.x[2][a].total_cmp(&s.particles.x[2][b]))
                .unwrap();
            let id = s.particles.id[k];
            s.particles.v[1][k] = f64::NAN;
            match s.step(kernel.as_ref()) {
                Err(CouplingError::NonFinite { particle, step: 0 }) => {
                    assert_eq!(s.particles.id[particle], id, "{name}");
                    if name == "fast" {
                        assert!(
                            particle >= super::super::fast_particles::CHUNK,
                            "{particle}"
                        );
                    }
                    assert!(s.particles.v[1][particle].is_nan(), "{name}");
                }
                other => panic!("{name}: {other:?}"),
            }
            let mut s = system();
            let grid = s.work.grid.clone();
            let node = grid.interior_index(3, 5, 7);
            s.work.phi_p.data[node] = 1.0;
            match s.step(kernel.as_ref()) {
                Err(CouplingError::VolumeFraction { node, phi }) => {
                    assert_eq!(node, Some([3, 5, 7]), "{name}");
                    assert_eq!(phi, 1.0, "{name}");
                }
                other => panic!("{name}: {other:?}"),
            }
        }
    }
}
