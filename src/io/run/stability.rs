//! The stability check of a run: the fluid and the particles finite and below the scheme's
//! stability speed (reading C4 of `verification/README.md`), every few steps and always
//! before a sample or a checkpoint, so that no checkpoint holds an unstable state.

use super::observer::{Observation, Observer, Role, RunContext, SampleSteps};
use super::RunError;
use crate::coupling::CoupledSystem;
use rayon::prelude::*;

/// Steps between the stability checks of the fluid and the particles (a full pass costs ~5%
/// of a base-case step; particle velocities are checked for non-finite values in every step).
pub const STABILITY_CHECK_EVERY: u64 = 10;

/// Checks that the fluid and the particles are finite and below the scheme's stability speed;
/// says where they are not.
///
/// The fluid's node values are those of the last collision; where the step did not store
/// them ([`crate::fluid::FluidLattice::write_node_values`] off: the run loop switches it on
/// before every step that a check follows), those of the current populations.
pub fn check_stability(system: &CoupledSystem, limit: f64) -> Result<(), String> {
    let fluid = &system.fluid;
    let grid = fluid.grid();
    let now;
    let (rho, u) = if fluid.node_values_are_current() {
        (&fluid.rho, &fluid.u)
    } else {
        now = system.node_values_now();
        (&now.0, &now.1)
    };
    let bad_node = |i: usize| {
        let rho = rho.data[i];
        let u = [0, 1, 2].map(|a| u.comp[a][i]);
        !(rho.is_finite() && rho > 0.0 && u.iter().all(|c| c.abs() <= limit))
    };
    let n = grid.n();
    let rows: Vec<(usize, usize)> = (0..n[2])
        .flat_map(|z| (0..n[1]).map(move |y| (y, z)))
        .collect();
    let found = rows
        .par_iter()
        .find_first(|&&(y, z)| (0..n[0]).any(|x| bad_node(grid.interior_index(x, y, z))));
    if let Some(&(y, z)) = found {
        let x = (0..n[0])
            .find(|&x| bad_node(grid.interior_index(x, y, z)))
            .expect("a bad node in the row");
        let i = grid.interior_index(x, y, z);
        return Err(format!(
            "the fluid went unstable at node {:?}: rho = {:e}, u = ({:e}, {:e}, {:e}) (stability speed {limit})",
            grid.global_coordinates([x, y, z]),
            rho.data[i],
            u.comp[0][i],
            u.comp[1][i],
            u.comp[2][i]
        ));
    }
    let p = &system.particles;
    let bad = (0..p.len())
        .into_par_iter()
        .find_first(|&k| !(0..3).all(|a| p.v[a][k].abs() <= limit && p.x[a][k].is_finite()));
    if let Some(k) = bad {
        return Err(format!(
            "particle {} at ({:.3}, {:.3}, {:.3}) has velocity ({:e}, {:e}, {:e}), beyond the stability speed {limit}",
            p.id[k], p.x[0][k], p.x[1][k], p.x[2][k], p.v[0][k], p.v[1][k], p.v[2][k]
        ));
    }
    Ok(())
}

/// The check as an observer: on every rank, of its own slab and particles.
pub struct StabilityCheck {
    limit: f64,
    samples: SampleSteps,
    checkpoint_every: u64,
}

impl StabilityCheck {
    /// The check of the run `ctx`.
    pub fn new(ctx: &RunContext) -> Self {
        Self {
            limit: ctx.case.stability_speed,
            samples: ctx.samples(),
            checkpoint_every: ctx.checkpoint_every,
        }
    }
}

impl Observer for StabilityCheck {
    fn role(&self) -> Role {
        Role::EveryRank
    }

    fn due(&self, n: u64, stopping: bool) -> bool {
        n % STABILITY_CHECK_EVERY == 0
            || self.samples.contains(n)
            || n % self.checkpoint_every == 0
            || stopping
    }

    fn observe(&mut self, at: &Observation) -> Result<(), RunError> {
        check_stability(at.system, self.limit).map_err(|message| RunError::Simulation {
            step: at.step,
            message,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::setup::{build_system, initial_positions};
    use crate::cases::{derive, CaseInputs, LatticeCase};

    /// The base case at L/d_p = 32 before its first step.
    fn small_base_case() -> (LatticeCase, CoupledSystem) {
        let inputs = CaseInputs {
            l_over_dp: 32.0,
            ..CaseInputs::paper_base()
        };
        let case = derive(&inputs).unwrap();
        let system = build_system(&inputs, &case, &initial_positions(&inputs, &case));
        (case, system)
    }

    #[test]
    fn instability_is_found_with_its_place() {
        let (case, mut system) = small_base_case();
        assert!(check_stability(&system, case.stability_speed).is_ok());
        let grid = system.fluid.grid().clone();
        let i = grid.interior_index(3, 5, 7);
        system.fluid.u.comp[1][i] = f64::NAN;
        let err = check_stability(&system, case.stability_speed).unwrap_err();
        assert!(err.contains("node [3, 5, 7]"), "{err}");
        system.fluid.u.comp[1][i] = 0.0;
        system.particles.v[2][10] = 0.5;
        let err = check_stability(&system, case.stability_speed).unwrap_err();
        assert!(
            err.contains(&format!("particle {}", system.particles.id[10])),
            "{err}"
        );
    }

    /// After a step that did not store the node values, the check reads the current state:
    /// stale node values, poisoned here, do not fail it, and an unstable current state does.
    #[test]
    fn stale_node_values_are_not_read() {
        let (case, mut system) = small_base_case();
        let kernel = crate::fluid::kernel_by_name("fast").unwrap();
        let grid = system.fluid.grid().clone();
        let i = grid.interior_index(3, 5, 7);
        system.fluid.write_node_values = false;
        system.step(kernel.as_ref()).unwrap();
        assert!(!system.fluid.node_values_are_current());
        system.fluid.u.comp[1][i] = f64::NAN;
        assert!(check_stability(&system, case.stability_speed).is_ok());
        // a population far beyond the stability speed at the node
        let mut n = [0.0; crate::lattice::Q];
        n[1] = 10.0;
        system.fluid.set_node_populations([3, 5, 7], &n);
        let err = check_stability(&system, case.stability_speed).unwrap_err();
        assert!(err.contains("node [3, 5, 7]"), "{err}");
    }
}
