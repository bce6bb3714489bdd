//! The two-way coupled Euler–Lagrange system and its time step.
//!
//! One coupled step from `t_n` to `t_{n+1}` (Δt = 1):
//! 1. fluid velocity at `t_n` with the half force of the last step,
//!    `u* = (j⁻ + f^{n−1}/2)/ρ⁻` (scheme note §8.9; the force of step n depends on the
//!    particles, which need u first, so the half force is lagged one step; in a steady state
//!    `u* = u`);
//! 2. on the grid: `ω = ∇ × u*`, `D_t u = (u* − u*_{n−1})/Δt + (u*·∇)u*` (central differences);
//! 3. every particle samples `u*, ω, D_t u, φ_p` with Eq. (17) at `x^n`, is advanced by its
//!    integrator, and its interphase impulse `I_p = m_p ΔV − Δt F_G` is distributed with the
//!    weights of Eq. (18) at `x^n`: the fluid receives exactly `−Σ I_p` (Sec. II.B: drag, lift,
//!    added mass, pressure and stress gradients — everything but `F_G`);
//! 4. the back-coupling force density `f = −Σ w I/Δt / (φ_l V_l)` (Eq. 10; φ_l at `x^n`, where
//!    the force is spread; `φ_l = 1` with the volume-fraction terms off);
//! 5. `φ_p` at `x^{n+1}` and the mass source `f^φ` of Eq. (7) over the step (the mass that the
//!    change of the particle volume over this step displaces is added in this step's collision);
//! 6. the uniform compensating force (Sec. III, [`Compensation`]; by default recomputed so that
//!    the total momentum is conserved exactly) and one fluid step with `f`, `F_c` and `f^φ`.

use super::decomposition::{Communicator, Faces, Halo};
use super::fast_particles::{FastParticles, ParticleInputs};
use super::filtered_vorticity::VorticityFilter;
use super::grid_ops::{for_rows_mut, plane_sums_rows_mut, vorticity_and_acceleration, PackInputs};
use super::mapping::stencil;
use super::self_interaction::SelfInteraction;
use super::volume_fraction::{mass_source, MassSourceInputs};
use crate::fluid::diagnostics::{plane_sums, source_plane_sums};
use crate::fluid::{FluidKernel, FluidLattice, Forcing, Grid, ScalarField, VectorField};
use crate::memory::PlacedArray;
use crate::particles::closures::FluidAcceleration;
use crate::particles::motion::FluidSample;
use crate::particles::store::wrap;
use crate::particles::{Integrator, ParticleModel, Particles};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use std::time::Instant;
use thiserror::Error;

/// How the uniform compensating body force of Sec. III is set. It exists to "prevent an
/// unbounded acceleration due to the periodic nature of the domain".
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Compensation {
    /// Recomputed every step so that the total momentum `Σ_x Σ_i c_i N_i + Σ_p m_p V_p` is
    /// conserved exactly: it cancels the particles' net weight `Σ F_G` and, with the
    /// volume-fraction terms on, the scheme's own net momentum source of the step (the
    /// `Σ(1/φ_l − 1)F` of the back-coupling and the `Σ u f^φ` of the mass source; the half of
    /// the compensating force in the node velocity is included, so the balance is exact). In a
    /// uniform suspension it equals the paper's `(ρ̄_d − ρ_l)g` against gravity up to the
    /// particles' own-volume overlap.
    #[default]
    TotalMomentum,
    /// `−Σ_p F_G,p / (nodes)`: cancels the net weight only (with the volume-fraction terms on
    /// the box then drifts along gravity).
    Weight,
    /// The paper's constant `F_x = (ρ̄_d − ρ_l) g` (Sec. III, Eq. B2 `F_B = −φ_{p,d}(ρ_p − ρ_l)g`)
    /// directed against gravity.
    Paper,
}

/// Switches of the coupling.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CouplingOptions {
    /// The particles act on the fluid (back-coupling force, compensating force, mass source).
    /// Off: one-way coupling, the fluid evolves without them.
    pub two_way: bool,
    /// The volume-fraction terms of the fluid equations: `φ_l` in the back-coupling
    /// `f = −F_p/(φ_l V_l)` and the mass source `f^φ` of Eq. (7) (Sec. II.A). Off: `φ_l = 1`
    /// and `f^φ = 0` there (Sec. III F compares both). The hindrance `g(φ)` and the mixture
    /// density of the closures use the local φ either way.
    pub volume_fraction_terms: bool,
    /// Remove each particle's own disturbance from the velocity and volume fraction it samples
    /// (not in the paper; see [`SelfInteraction`]).
    pub self_correction: bool,
    /// Particle time integrator.
    pub integrator: Integrator,
    /// The compensating body force.
    pub compensation: Compensation,
}

impl Default for CouplingOptions {
    fn default() -> Self {
        Self {
            two_way: true,
            volume_fraction_terms: true,
            self_correction: false,
            integrator: Integrator::Exponential,
            compensation: Compensation::TotalMomentum,
        }
    }
}

/// A coupled step that cannot be carried out.
#[derive(Debug, Error, PartialEq)]
pub enum CouplingError {
    /// The particles fill a node completely, so `φ_l = 1 − φ_p ≤ 0`.
    #[error("particle volume fraction {phi:.4} at node {} leaves no liquid (phi_l <= 0); the suspension is too dense for this grid (lower phi_p or d_p/h)", node.map_or("of another rank's slab".to_string(), |n| format!("{n:?}")))]
    VolumeFraction {
        /// Global coordinates of the node (`None` on the ranks whose slabs do not hold it).
        node: Option<[usize; 3]>,
        /// `φ_p` there.
        phi: f64,
    },
    /// A particle velocity became NaN or infinite.
    #[error("particle {particle} has a non-finite velocity at step {step}")]
    NonFinite {
        /// Particle index (on this rank; the first in storage order).
        particle: usize,
        /// Time step.
        step: u64,
    },
    /// A particle crossed more than one slab of a decomposition in one step.
    #[error("{0}")]
    Migration(String),
}

/// Momentum bookkeeping of the last step (forces, i.e. impulse per Δt = 1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepBudget {
    /// `Σ_p F_G`: the external force on the particles.
    pub gravity: [f64; 3],
    /// The compensating force on the fluid, summed over the nodes.
    pub compensation: [f64; 3],
    /// `Σ_p I_p/Δt`: interphase force received by the particles.
    pub interphase: [f64; 3],
    /// `Σ_j f_j V_l`: back-coupling force received by the fluid.
    pub back_coupling: [f64; 3],
    /// `Σ_j φ_l f_j V_l` (equals `−interphase` by construction of Eq. 10).
    pub back_coupling_liquid_weighted: [f64; 3],
    /// `Σ_j f^φ_j` (mass added to the fluid).
    pub mass_source: f64,
    /// `Σ_j u_j f^φ_j` (momentum that comes with the added mass, Eq. 10).
    pub source_momentum: [f64; 3],
}

/// Work fields reused every step.
#[derive(Clone, Debug)]
pub(super) struct Work {
    pub(super) grid: Grid,
    /// Halo operations (on a slab, with the neighbouring ranks).
    pub(super) halo: Halo,
    pub(super) rho_star: ScalarField,
    pub(super) rho_minus: ScalarField,
    pub(super) j_minus: VectorField,
    pub(super) u_star: VectorField,
    pub(super) u_prev: Option<VectorField>,
    /// ω and D_t u as fields, allocated on the first reference-path step (the fast path packs
    /// them per node instead).
    pub(super) reference_fields: Option<ReferenceFields>,
    pub(super) phi_p: ScalarField,
    pub(super) phi_next: ScalarField,
    pub(super) liquid_mean: ScalarField,
    pub(super) force: VectorField,
    pub(super) mass_source: ScalarField,
    pub(super) uniform: [f64; 3],
}

/// The fields only the reference path's interpolation reads.
#[derive(Clone, Debug)]
pub(super) struct ReferenceFields {
    pub(super) vorticity: VectorField,
    pub(super) accel: VectorField,
}

/// Wall-clock seconds spent in each phase of the coupled steps since the last reset (for
/// `sedlbm bench` and progress reports; measuring costs a few clock reads per step).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PhaseTimes {
    /// Sorting the particles by cell (fast path, every 64 steps).
    pub sort: f64,
    /// Node velocity u*, vorticity and fluid acceleration on the grid, with halos.
    pub grid: f64,
    /// Sampling the fluid, the closures and the particle update.
    pub particles: f64,
    /// Spreading the particles' forces and volumes to the grid.
    pub spreading: f64,
    /// Force density, mass source and compensating force.
    pub sources: f64,
    /// The fluid kernel's step and its source totals.
    pub fluid: f64,
    /// Of all the above, the time spent exchanging with other ranks (zero on one).
    pub communication: f64,
    /// Steps measured.
    pub steps: u64,
}

impl PhaseTimes {
    /// Total seconds.
    pub fn total(&self) -> f64 {
        self.sort + self.grid + self.particles + self.spreading + self.sources + self.fluid
    }
}

/// Seconds since `clock`, which is reset to now.
fn lap(clock: &mut Instant) -> f64 {
    let now = Instant::now();
    let dt = (now - *clock).as_secs_f64();
    *clock = now;
    dt
}

/// Fluid, particles and the coupling between them.
#[derive(Clone, Debug)]
pub struct CoupledSystem {
    /// The fluid.
    pub fluid: FluidLattice,
    /// The particles.
    pub particles: Particles,
    /// Particle physics.
    pub model: ParticleModel,
    /// Coupling switches.
    pub options: CouplingOptions,
    /// The self-interaction correction (used when `options.self_correction`).
    pub self_interaction: Option<SelfInteraction>,
    /// Bookkeeping of the last step.
    pub budget: StepBudget,
    /// Time spent per phase (reset it to measure a window of steps).
    pub phase_times: PhaseTimes,
    pub(super) work: Work,
    fast: FastParticles,
    /// The filter of the lift's vorticity (`lift_vorticity = "oseen_filtered"`).
    pub vorticity_filter: Option<VorticityFilter>,
    /// A steady body-force density on the fluid, on this system's grid, added to the
    /// particles' force density every step (a sustained shear for the verification of the
    /// lift, `particles/lift_shear/*`; not in the paper, never set by `sedlbm run`, not in a
    /// checkpoint). Its sum over the nodes must vanish: the compensating force does not see
    /// it, and it is not in the momentum budget.
    pub body_force: Option<VectorField>,
}

impl CoupledSystem {
    /// Couples `particles` to `fluid` (a fully periodic lattice).
    pub fn new(
        fluid: FluidLattice,
        particles: Particles,
        model: ParticleModel,
        options: CouplingOptions,
    ) -> Self {
        Self::on_rank(fluid, particles, model, options, None, Vec::new())
    }

    /// Couples the particles of one rank's slab to its fluid: `fluid` on the slab's grid
    /// ([`super::decomposition::slab_grid`]), `particles` those of the slab in the order of
    /// the one list of all ranks' particles, `keys` their places in that list, and `comm` the
    /// other ranks. With `comm = None` the lattice is the whole box (as [`Self::new`]). Every
    /// rank steps with the fast kernel, collectively; the results equal those of the whole
    /// box bit for bit.
    pub fn on_rank(
        fluid: FluidLattice,
        particles: Particles,
        model: ParticleModel,
        options: CouplingOptions,
        comm: Option<Arc<dyn Communicator>>,
        keys: Vec<u64>,
    ) -> Self {
        let grid = fluid.grid().clone();
        // the population exchange of a slab knows no walls
        assert!(
            comm.is_none() || fluid.y_boundary() == crate::fluid::YBoundary::Periodic,
            "a decomposed box is periodic in y"
        );
        let halo = Halo::new(&grid, comm);
        let mut fast = FastParticles::default();
        if halo.comm.is_some() {
            fast.set_order_keys(keys);
        }
        // φ_p at the start, spread as every step spreads it
        let mut phi_p = ScalarField::filled(&grid, 0.0);
        let volume = model.sphere.volume();
        fast.bucket(&grid, &particles);
        fast.distribute_scalar(&grid, &particles, |_| volume, &mut phi_p.data);
        halo.fold(&grid, &mut [&mut phi_p.data]);
        halo.fill(&grid, &mut [&mut phi_p.data]);
        let zero_v = VectorField::filled(&grid, [0.0; 3]);
        let zero_s = ScalarField::filled(&grid, 0.0);
        let work = Work {
            rho_star: zero_s.clone(),
            rho_minus: zero_s.clone(),
            j_minus: zero_v.clone(),
            u_star: zero_v.clone(),
            u_prev: None,
            reference_fields: None,
            phi_next: phi_p.clone(),
            phi_p,
            liquid_mean: zero_s.clone(),
            force: zero_v,
            mass_source: zero_s,
            uniform: [0.0; 3],
            grid,
            halo,
        };
        Self {
            fluid,
            particles,
            model,
            options,
            self_interaction: None,
            budget: StepBudget::default(),
            phase_times: PhaseTimes::default(),
            work,
            fast,
            vorticity_filter: None,
            body_force: None,
        }
    }

    /// The order keys of a slab's particles ([`Self::on_rank`]; empty on a whole box).
    pub fn order_keys(&self) -> &[u64] {
        self.fast.order_keys()
    }

    /// Sets the order keys of a slab's particles (when restoring a saved state).
    pub(super) fn set_order_keys(&mut self, keys: Vec<u64>) {
        self.fast.set_order_keys(keys);
    }

    /// `Σ f(idx)` over the interior nodes of the whole domain, in the plane order of
    /// [`plane_sums`] (on a slab, collective over all ranks: the same bits on any rank count).
    pub fn global_sum<const K: usize>(&self, f: impl Fn(usize) -> [f64; K] + Sync) -> [f64; K] {
        self.work
            .halo
            .ordered_total(&plane_sums(self.fluid.grid(), f))
    }

    /// The fluid's mass and momentum over the whole domain ([`crate::fluid::diagnostics::totals`];
    /// on a slab collective, the same bits on any rank count).
    pub fn fluid_totals(&self) -> crate::fluid::diagnostics::Totals {
        use crate::fluid::diagnostics::{totals_from, totals_plane_sums};
        let t = self
            .work
            .halo
            .ordered_total(&totals_plane_sums(&self.fluid));
        totals_from(t, self.fluid.grid().global_len())
    }

    /// Runs `f` with `self.particles` holding every particle of the domain in the order of
    /// the one list (on a slab they are gathered from all ranks, collectively, and the slab's
    /// own are put back afterwards; on a whole box these are its particles as stored). For
    /// statistics, which then see the particles of a whole-box run in its storage order.
    pub fn with_all_particles<R>(&mut self, f: impl FnOnce(&Self) -> R) -> R {
        if self.work.halo.comm.is_none() {
            return f(self);
        }
        const ROW: usize = 11;
        let p = &self.particles;
        let keys = self.fast.order_keys();
        let mut local = Vec::with_capacity(p.len() * ROW);
        for k in 0..p.len() {
            local.push(keys[k] as f64);
            local.push(p.id[k] as f64);
            for arrays in [&p.x, &p.v, &p.fluid_force] {
                local.extend([0, 1, 2].map(|a| arrays[a][k]));
            }
        }
        let gathered = self.work.halo.all_gather(&local);
        let mut rows: Vec<&[f64]> = gathered.chunks_exact(ROW).collect();
        rows.sort_unstable_by_key(|r| r[0] as u64);
        let box_length = self.fluid.grid().global().map(|g| g as f64);
        let mut all = Particles::at_rest(&vec![[0.0; 3]; rows.len()], box_length);
        for (k, r) in rows.iter().enumerate() {
            all.id[k] = r[1] as u32;
            for a in 0..3 {
                all.x[a][k] = r[2 + a];
                all.v[a][k] = r[5 + a];
                all.fluid_force[a][k] = r[8 + a];
            }
        }
        let own = std::mem::replace(&mut self.particles, all);
        let out = f(self);
        self.particles = own;
        out
    }

    /// Every rank's `local`, concatenated in rank order (collective on a slab; `local` itself
    /// on a whole box).
    pub fn gather(&self, local: &[f64]) -> Vec<f64> {
        match &self.work.halo.comm {
            Some(_) => self.work.halo.all_gather(local),
            None => local.to_vec(),
        }
    }

    /// Doubles this rank has sent to the others (zero on a whole box).
    pub fn doubles_sent(&self) -> u64 {
        self.work.halo.doubles_sent()
    }

    /// The communicator of a slab's rank, if decomposed.
    pub fn communicator(&self) -> Option<&Arc<dyn Communicator>> {
        self.work.halo.comm.as_ref()
    }

    /// Runs the fast particle path at an instruction-set level (see [`FastParticles::set_level`];
    /// for the tests that compare levels).
    pub fn set_particle_simd_level(&mut self, level: crate::fluid::fast::SimdLevel) {
        self.fast.set_level(level);
    }

    /// Bytes of heap memory held: `(fluid and coupling fields, particles and their buffers)`.
    pub fn heap_bytes(&self) -> (usize, usize) {
        let w = &self.work;
        let scalars = [
            &w.rho_star,
            &w.rho_minus,
            &w.phi_p,
            &w.phi_next,
            &w.liquid_mean,
            &w.mass_source,
        ];
        let vectors = [
            Some(&w.j_minus),
            Some(&w.u_star),
            w.u_prev.as_ref(),
            w.reference_fields.as_ref().map(|r| &r.vorticity),
            w.reference_fields.as_ref().map(|r| &r.accel),
            Some(&w.force),
        ];
        let (fast_grid, fast_particles) = self.fast.heap_bytes();
        let grid = self.fluid.heap_bytes()
            + scalars.iter().map(|f| f.heap_bytes()).sum::<usize>()
            + vectors
                .iter()
                .flatten()
                .map(|f| f.heap_bytes())
                .sum::<usize>()
            + w.halo.heap_bytes()
            + fast_grid;
        let p = &self.particles;
        let per_array = |v: &[PlacedArray; 3]| v.iter().map(|c| c.heap_bytes()).sum::<usize>();
        let particles = per_array(&p.x)
            + per_array(&p.v)
            + per_array(&p.fluid_force)
            + p.id.capacity() * 4
            + fast_particles;
        (grid, particles)
    }

    /// The particle volume fraction field at the current positions (halo filled).
    pub fn volume_fraction(&self) -> &ScalarField {
        &self.work.phi_p
    }

    /// The back-coupling force density applied in the last fluid step.
    pub fn force_density(&self) -> &VectorField {
        &self.work.force
    }

    /// The mass source applied in the last fluid step.
    pub fn mass_source(&self) -> &ScalarField {
        &self.work.mass_source
    }

    /// The fluid velocity at the current time as the particles would sample it,
    /// `(j⁻ + f/2)/ρ⁻` with the force of the last step (interior nodes).
    pub fn fluid_velocity_now(&self) -> VectorField {
        let lagged = Forcing {
            force: Some(&self.work.force),
            uniform_force: self.work.uniform,
            mass_source: Some(&self.work.mass_source),
        };
        self.fluid.current_node_values(&lagged).1
    }

    /// Performs one coupled step (see the module documentation).
    ///
    /// On error the step has been carried out part way (some particles moved): the system must
    /// not be stepped again; restart from a saved state instead.
    pub fn step(&mut self, kernel: &dyn FluidKernel) -> Result<(), CouplingError> {
        let dt = 1.0;
        let fast = kernel.fast_coupling();
        let time = self.fluid.time();
        let mut clock = Instant::now();
        assert!(
            fast || self.work.halo.comm.is_none(),
            "a decomposed system steps with the fast kernel"
        );
        let pt = &mut self.phase_times;
        if fast {
            self.fast
                .maybe_sort(&self.work.grid, &mut self.particles, time, &self.work.halo);
        }
        pt.sort += lap(&mut clock);
        let w = &mut self.work;
        let grid = &w.grid;
        let nx = grid.n()[0];
        let h = grid.halo();

        // 1. u* with the lagged half force, from the arriving moments ρ⁻, j⁻.
        self.fluid
            .arriving_moments_into(&mut w.rho_minus, &mut w.j_minus);
        {
            let (rho_minus, j_minus, force, source, uniform) = (
                &w.rho_minus,
                &w.j_minus,
                &w.force,
                &w.mass_source,
                w.uniform,
            );
            let [ux, uy, uz] = w.u_star.comp.each_mut().map(|c| c.as_mut_slice());
            for_rows_mut(grid, [&mut w.rho_star.data, ux, uy, uz], |row, first| {
                for x in 0..nx {
                    let i = first + x;
                    let rho = rho_minus.data[i];
                    row.slices[0][h + x] = rho + 0.5 * source.data[i];
                    for a in 0..3 {
                        row.slices[1 + a][h + x] =
                            (j_minus.comp[a][i] + 0.5 * (force.comp[a][i] + uniform[a])) / rho;
                    }
                }
            });
        }
        w.halo.fill(
            grid,
            &mut w.u_star.comp.each_mut().map(|c| c.as_mut_slice()),
        );

        // 2. Vorticity and fluid acceleration on the grid (the fast path packs them per node
        // with u* and φ_p as it computes them).
        if fast {
            let inputs = PackInputs {
                u: &w.u_star,
                u_prev: w.u_prev.as_ref(),
                acceleration: self.model.options.fluid_acceleration,
                dt,
                phi: &w.phi_p,
                pairs: &w.halo.fill_pairs,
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
        // the lift's vorticity filtered at the Oseen length, where asked for
        if let Some(filter) = &self.vorticity_filter {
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
                for c in comps.iter_mut() {
                    crate::coupling::mapping::fill_halo(c, &w.halo.fill_pairs);
                }
                w.halo.fill_planes(grid, 1, &mut comps, Faces::Top);
                self.fast.overwrite_vorticity(&omega);
            } else if let Some(r) = &mut w.reference_fields {
                r.vorticity = omega;
                w.halo.fill(
                    grid,
                    &mut r.vorticity.comp.each_mut().map(|c| c.as_mut_slice()),
                );
            }
        }
        pt.grid += lap(&mut clock);

        // 3. Particles: sample, advance, distribute the interphase impulse.
        let two_way = self.options.two_way;
        let volume = self.model.sphere.volume();
        let box_length = grid.global().map(|n| n as f64);
        // only a particle that acts on the fluid disturbs it
        let correction = if self.options.self_correction && two_way {
            self.self_interaction.as_ref()
        } else {
            None
        };
        let vf = two_way && self.options.volume_fraction_terms;
        for c in &mut w.force.comp {
            c.fill(0.0);
        }
        let mut budget = StepBudget::default();
        if fast {
            let inputs = ParticleInputs {
                grid,
                model: &self.model,
                integrator: self.options.integrator,
                correction,
                volume_fraction_terms: vf,
            };
            let sums = self.fast.advance(&inputs, &mut self.particles, dt);
            // the step's sums by slab, in slab order over all ranks
            self.fast.bucket(grid, &self.particles);
            let total = w.halo.ordered_total(&self.fast.slab_sums(&self.particles));
            if total[6] != 0.0 {
                return Err(CouplingError::NonFinite {
                    particle: sums.non_finite.unwrap_or(usize::MAX),
                    step: time,
                });
            }
            budget.gravity = [total[0], total[1], total[2]];
            budget.interphase = [total[3], total[4], total[5]];
            pt.particles += lap(&mut clock);
            if two_way {
                let ff = &self.particles.fluid_force;
                let [fx, fy, fz] = &mut w.force.comp;
                self.fast.distribute_vector(
                    grid,
                    &self.particles,
                    |p| [ff[0][p], ff[1][p], ff[2][p]],
                    [fx, fy, fz],
                );
            }
            self.fast.move_particles(&mut self.particles, box_length);
            self.fast
                .migrate(grid, &mut self.particles, &w.halo)
                .map_err(CouplingError::Migration)?;
            pt.particles += lap(&mut clock);
        } else {
            let ReferenceFields { vorticity, accel } = w
                .reference_fields
                .as_ref()
                .expect("allocated by the grid phase of this step");
            for p in 0..self.particles.len() {
                let x = self.particles.position(p);
                let st = stencil(grid, x);
                let mut sample = FluidSample {
                    u: st.interpolate_vector(&w.u_star),
                    omega: st.interpolate_vector(vorticity),
                    accel: st.interpolate_vector(accel),
                    phi: st.interpolate_scalar(&w.phi_p),
                };
                if let Some(si) = correction {
                    let given = [0, 1, 2].map(|a| self.particles.fluid_force[a][p]);
                    si.correct(&st, x, given, vf, volume, &mut sample);
                }
                let v0 = self.particles.velocity(p);
                let step = self.model.advance(self.options.integrator, v0, &sample, dt);
                if !step.v.iter().all(|v| v.is_finite()) {
                    return Err(CouplingError::NonFinite {
                        particle: p,
                        step: time,
                    });
                }
                let fg = step.gravity;
                let to_fluid = step.impulse.map(|i| -i / dt);
                if two_way {
                    st.spread_vector(&mut w.force, to_fluid);
                }
                for a in 0..3 {
                    self.particles.fluid_force[a][p] = to_fluid[a];
                    self.particles.v[a][p] = step.v[a];
                    self.particles.x[a][p] = wrap(x[a] + step.dx[a], box_length[a]);
                    budget.gravity[a] += fg[a];
                    budget.interphase[a] -= to_fluid[a];
                }
            }
        }
        w.halo
            .fold(grid, &mut w.force.comp.each_mut().map(|c| c.as_mut_slice()));

        // 4.–5. Volume fraction at the new positions, force density, mass source.
        if !fast {
            // the reference loop spreads as it goes
            pt.particles += lap(&mut clock);
        }
        // φ_p at x^{n+1}, spread in slabs on either path (as at the start, so that ∂_t φ has
        // no round-off part from two summation orders)
        w.phi_next.data.fill(0.0);
        self.fast.bucket(grid, &self.particles);
        self.fast
            .distribute_scalar(grid, &self.particles, |_| volume, &mut w.phi_next.data);
        w.halo.fold(grid, &mut [&mut w.phi_next.data]);
        w.halo.fill(grid, &mut [&mut w.phi_next.data]);
        pt.spreading += lap(&mut clock);
        // force density f = F/φ_l (φ_l = 1 without the volume-fraction terms; reading P11),
        // with its sums
        let phi_p = &w.phi_p;
        let planes = plane_sums_rows_mut(
            grid,
            w.force.comp.each_mut().map(|c| c.as_mut_slice()),
            |row, first| {
                let mut acc = [0.0f64; 7];
                for x in 0..nx {
                    let i = first + x;
                    let phi_l = 1.0 - phi_p.data[i];
                    if phi_l.is_nan() || phi_l <= 0.0 {
                        acc[6] = 1.0; // flag: some node has no liquid
                        continue;
                    }
                    for a in 0..3 {
                        let raw = row.slices[a][h + x];
                        acc[a] += raw;
                        let f = if vf { raw / phi_l } else { raw };
                        row.slices[a][h + x] = f;
                        acc[3 + a] += f;
                    }
                }
                acc
            },
        );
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
        budget.back_coupling_liquid_weighted = [sums[0], sums[1], sums[2]];
        budget.back_coupling = [sums[3], sums[4], sums[5]];
        // the external body force (after the budget's sums, which are the particles')
        if let Some(body) = &self.body_force {
            for (f, b) in w.force.comp.iter_mut().zip(&body.comp) {
                for (fi, bi) in f.iter_mut().zip(b.iter()) {
                    *fi += bi;
                }
            }
        }
        if vf {
            let inputs = MassSourceInputs {
                phi_old: &w.phi_p,
                phi_new: &w.phi_next,
                rho: &w.rho_star,
                u: &w.u_star,
                dt,
            };
            mass_source(
                grid,
                &w.halo.fill_pairs,
                &inputs,
                &mut w.liquid_mean,
                &mut w.mass_source,
            );
        } else {
            w.mass_source.data.fill(0.0);
        }
        let nodes = grid.global_len() as f64;
        w.uniform = if !two_way {
            [0.0; 3]
        } else {
            match self.options.compensation {
                Compensation::Weight => budget.gravity.map(|g| -g / nodes),
                Compensation::Paper => {
                    let m = &self.model;
                    let excess = m.phi_domain * (m.sphere.rho_p - m.sphere.rho_l);
                    m.g.map(|g| -excess * g)
                }
                Compensation::TotalMomentum => {
                    // Σ u f^φ with u = (j⁻ + (f + F_c)/2)/ρ⁻ = A + B F_c
                    let ab = w.halo.ordered_total(&plane_sums(grid, |i| {
                        let s = w.mass_source.data[i];
                        let rho = w.rho_minus.data[i];
                        let a: [f64; 3] = std::array::from_fn(|c| {
                            (w.j_minus.comp[c][i] + 0.5 * w.force.comp[c][i]) * s / rho
                        });
                        [a[0], a[1], a[2], 0.5 * s / rho]
                    }));
                    std::array::from_fn(|c| {
                        let excess =
                            budget.back_coupling[c] - budget.back_coupling_liquid_weighted[c];
                        -(budget.gravity[c] + excess + ab[c]) / (nodes + ab[3])
                    })
                }
            }
        };
        budget.compensation = w.uniform.map(|c| c * nodes);

        pt.sources += lap(&mut clock);

        // 6. The fluid step.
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
        if two_way {
            let source = Forcing {
                force: None,
                uniform_force: [0.0; 3],
                mass_source: Some(&w.mass_source),
            };
            let t = w
                .halo
                .ordered_total(&source_plane_sums(grid, &self.fluid.u, &source));
            budget.mass_source = t[0];
            budget.source_momentum = [t[1], t[2], t[3]];
        }

        // Keep u* for the next ∂_t u (not formed with a zero fluid acceleration), and the new
        // volume fraction.
        if self.model.options.fluid_acceleration != FluidAcceleration::Zero {
            match &mut w.u_prev {
                Some(prev) => std::mem::swap(prev, &mut w.u_star),
                None => w.u_prev = Some(w.u_star.clone()),
            }
        }
        std::mem::swap(&mut w.phi_p, &mut w.phi_next);
        pt.fluid += lap(&mut clock);
        pt.communication = w.halo.communication_seconds();
        pt.steps += 1;
        self.budget = budget;
        Ok(())
    }
}
