//! Equivalence of the fast path and the reference path, and determinism across thread counts
//! (issue #4, item 3). These cases always run both kernels, whatever `--kernel` says.

pub mod coupled;
pub mod determinism;
pub mod fluid;
pub mod ranks;
pub mod run_folder_ranks;

use crate::cases::setup::{build_system, initial_positions};
use crate::cases::{derive, CaseInputs, PlacementKind};
use crate::coupling::{CoupledSystem, CouplingOptions};
use crate::verification::Case;

/// The label of rows that compare the two kernels.
pub const BOTH: &str = "fast|reference";

/// All kernel cases of the table.
pub fn cases() -> Vec<Case> {
    let mut cases = fluid::cases();
    cases.extend(coupled::cases());
    cases.extend(determinism::cases());
    cases.extend(ranks::cases());
    cases.extend(run_folder_ranks::cases());
    cases
}

/// 10 000 particles on 32³ (`L/d_p = 128`, `d_p/h = 0.25`), `Re_p = 0.6`, 100 steps per
/// Stokes time (the particle response time is then 17 steps), random placement, with the given
/// coupling options: a dense exercise of every closure and of the two-way coupling.
pub fn coupled_system(coupling: CouplingOptions) -> CoupledSystem {
    coupled_system_of(coupling, 10_000)
}

/// [`coupled_system`] with another number of particles.
pub fn coupled_system_of(coupling: CouplingOptions, particles: usize) -> CoupledSystem {
    let mut inputs = CaseInputs {
        re_p: 0.6,
        l_over_dp: 128.0,
        steps_per_stokes: 100.0,
        particles: Some(particles),
        placement: PlacementKind::Random,
        seed: 11,
        ..CaseInputs::paper_base()
    };
    inputs.coupling = coupling;
    let case = derive(&inputs).expect("valid");
    let positions = initial_positions(&inputs, &case);
    build_system(&inputs, &case, &positions)
}
