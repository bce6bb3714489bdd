//! Builds the coupled system of a case: fluid at rest, particles at rest at their initial
//! positions (Sec. III: "The simulations start with quiescent fluid and particles at rest"),
//! gravity along −z.

use super::{CaseInputs, LatticeCase, PlacementKind};
use crate::coupling::decomposition::{slab_grid, Communicator};
use crate::coupling::filtered_vorticity::VorticityFilter;
use crate::coupling::{CoupledSystem, SelfInteraction};
use crate::fluid::{FluidLattice, YBoundary};
use crate::particles::closures::{LiftModel, LiftVorticity};
use crate::particles::store::{place, Particles, Placement};
use crate::particles::{ParticleModel, SpherePhysics};
use std::sync::Arc;

/// The direction of gravity (unit vector); "parallel" quantities are along it.
pub const GRAVITY_DIRECTION: [f64; 3] = [0.0, 0.0, -1.0];

/// The particle physics of a case in lattice units.
pub fn particle_model(inputs: &CaseInputs, case: &LatticeCase) -> ParticleModel {
    ParticleModel {
        sphere: SpherePhysics {
            d: case.d_p,
            rho_p: case.rho_p,
            rho_l: 1.0,
            nu: case.nu,
        },
        g: GRAVITY_DIRECTION.map(|c| c * case.g),
        phi_domain: case.phi,
        options: inputs.closures,
    }
}

/// Initial particle positions of a case.
pub fn initial_positions(inputs: &CaseInputs, case: &LatticeCase) -> Vec<[f64; 3]> {
    let l = case.nodes_per_side as f64;
    let placement = match inputs.placement {
        PlacementKind::Random => Placement::Random { seed: inputs.seed },
        PlacementKind::Fcc => Placement::FaceCentredCubic { offset: [0.0; 3] },
    };
    place(placement, case.particles, l)
}

/// The coupled system at t = 0, with particles at `positions` (e.g. from
/// [`initial_positions`]).
pub fn build_system(
    inputs: &CaseInputs,
    case: &LatticeCase,
    positions: &[[f64; 3]],
) -> CoupledSystem {
    build_rank_system(inputs, case, positions, None)
}

/// The coupled system at t = 0 of one rank of a z-decomposition ([`crate::coupling::decomposition`]):
/// the fluid of its slab and the particles of `positions` (the whole list, in its order) that
/// lie in it, numbered by their places in the list. `comm = None` builds the whole box.
///
/// # Panics
/// If the box has fewer than two z-planes per rank.
pub fn build_rank_system(
    inputs: &CaseInputs,
    case: &LatticeCase,
    positions: &[[f64; 3]],
    comm: Option<Arc<dyn Communicator>>,
) -> CoupledSystem {
    let n = case.nodes_per_side;
    let params = case.scheme();
    let size = comm.as_ref().map_or(1, |c| c.size());
    let rank = comm.as_ref().map_or(0, |c| c.rank());
    let grid = slab_grid([n; 3], size, rank).expect("enough z-planes per rank");
    let fluid = FluidLattice::new(grid.clone(), params, YBoundary::Periodic)
        .expect("derive() only yields valid viscosities");
    let l = [n as f64; 3];
    let all = Particles::at_rest(positions, l);
    let z = grid.origin()[2] as f64..(grid.origin()[2] + grid.n()[2]) as f64;
    let mine: Vec<usize> = (0..all.len())
        .filter(|&p| comm.is_none() || z.contains(&all.x[2][p]))
        .collect();
    let mut particles = Particles::at_rest(
        &mine.iter().map(|&p| all.position(p)).collect::<Vec<_>>(),
        l,
    );
    for (k, &p) in mine.iter().enumerate() {
        particles.id[k] = all.id[p];
    }
    let keys = mine.iter().map(|&p| p as u64).collect();
    let model = particle_model(inputs, case);
    let mut system = CoupledSystem::on_rank(fluid, particles, model, inputs.coupling, comm, keys);
    if inputs.coupling.self_correction {
        // calibrated for a particle settling along gravity (−z) at V_t
        system.self_interaction = Some(SelfInteraction::calibrate(&params, n, case.v_t, 1.0));
    }
    if inputs.closures.lift_vorticity == LiftVorticity::OseenFiltered
        && inputs.closures.lift != LiftModel::Off
    {
        // the Oseen length ν/V_t, in lattice units
        system.vorticity_filter = Some(VorticityFilter::new([n; 3], case.nu / case.v_t));
    }
    system
}
