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
//!
//! The step is in `coupled_step.rs`, phase by phase; its grid passes in [`super::step_passes`]
//! (steps 4–6 in one sweep over the grid, [`super::step_passes::source_sweep`]).

use super::decomposition::{Communicator, Halo};
use super::fast_particles::FastParticles;
use super::filtered_vorticity::VorticityFilter;
use super::self_interaction::SelfInteraction;
use crate::fluid::diagnostics::plane_sums;
use crate::fluid::{FluidLattice, Forcing, Grid, ScalarField, VectorField};
use crate::memory::PlacedArray;
use crate::particles::{Integrator, ParticleModel, Particles};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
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
    /// `Σ_j u_j f^φ_j` (momentum that comes with the added mass, Eq. 10), formed as `A + B F_c`
    /// from the step's compensation sums (`step_passes::source_sweep`).
    pub source_momentum: [f64; 3],
}

/// Work fields reused every step.
#[derive(Clone, Debug)]
pub(super) struct Work {
    pub(super) grid: Grid,
    /// Halo operations (on a slab, with the neighbouring ranks).
    pub(super) halo: Halo,
    pub(super) rho_minus: ScalarField,
    pub(super) j_minus: VectorField,
    pub(super) u_star: VectorField,
    pub(super) u_prev: Option<VectorField>,
    /// ω and D_t u as fields, allocated on the first reference-path step (the fast path packs
    /// them per node instead).
    pub(super) reference_fields: Option<ReferenceFields>,
    pub(super) phi_p: ScalarField,
    pub(super) phi_next: ScalarField,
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
    pub(super) fast: FastParticles,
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
            rho_minus: zero_s.clone(),
            j_minus: zero_v.clone(),
            u_star: zero_v.clone(),
            u_prev: None,
            reference_fields: None,
            phi_next: phi_p.clone(),
            phi_p,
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

    /// Runs the fast particle path and the step's grid passes at an instruction-set level (see
    /// [`FastParticles::set_level`]; for the tests that compare levels).
    pub fn set_particle_simd_level(&mut self, level: crate::fluid::fast::SimdLevel) {
        self.fast.set_level(level);
    }

    /// Bytes of heap memory held: `(fluid and coupling fields, particles and their buffers)`.
    pub fn heap_bytes(&self) -> (usize, usize) {
        let w = &self.work;
        let scalars = [&w.rho_minus, &w.phi_p, &w.phi_next, &w.mass_source];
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
        self.node_values_now().1
    }

    /// The node density and velocity of the current arriving populations with the lagged
    /// forcing ([`Self::fluid_velocity_now`] and its density).
    pub fn node_values_now(&self) -> (ScalarField, VectorField) {
        let lagged = Forcing {
            force: Some(&self.work.force),
            uniform_force: self.work.uniform,
            mass_source: Some(&self.work.mass_source),
        };
        self.fluid.current_node_values(&lagged)
    }
}
