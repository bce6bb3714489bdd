//! Builds the coupled system of a case: fluid at rest, particles at rest at their initial
//! positions (Sec. III: "The simulations start with quiescent fluid and particles at rest"),
//! gravity along −z.

use super::{CaseInputs, LatticeCase, PlacementKind};
use crate::coupling::{CoupledSystem, SelfInteraction};
use crate::fluid::{FluidLattice, Grid, SchemeParams, YBoundary};
use crate::particles::store::{place, Particles, Placement};
use crate::particles::{ParticleModel, SpherePhysics};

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
    let n = case.nodes_per_side;
    let params = SchemeParams::paper(case.nu);
    let fluid = FluidLattice::new(Grid::periodic_box([n, n, n]), params, YBoundary::Periodic)
        .expect("derive() only yields valid viscosities");
    let particles = Particles::at_rest(positions, [n as f64; 3]);
    let model = particle_model(inputs, case);
    let mut system = CoupledSystem::new(fluid, particles, model, inputs.coupling);
    if inputs.coupling.self_correction {
        // calibrated for a particle settling along gravity (−z) at V_t
        system.self_interaction = Some(SelfInteraction::calibrate(&params, n, case.v_t, 1.0));
    }
    system
}
