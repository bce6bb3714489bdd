//! `kernels/fluid`: the fast kernel against the reference kernel on a forced, mass-sourced
//! random state of 32³ over 1000 steps. Both evaluate the same algorithm (scheme note §4); they
//! differ only in the order of floating-point operations (factored transforms, FMA, in-place
//! propagation), so the populations agree to round-off: the check is
//! `max |N_fast − N_ref| ≤ 1e-12 · max |N_ref|` over all nodes and directions at the end.

use super::BOTH;
use crate::fluid::collision::RHO0;
use crate::fluid::{
    FastKernel, FluidKernel, FluidLattice, Forcing, Grid, ReferenceKernel, SchemeParams, YBoundary,
};
use crate::lattice::{M, M_SUM, Q};
use crate::verification::fluid::random::{random_forcing, randomise};
use crate::verification::measure::sticky_max;
use crate::verification::{Case, Row, Suite};

const N: usize = 32;
const STEPS: usize = 1000;

/// `(max |N_fast − N_ref|, max |N_ref|)` after `steps` steps from the same random state.
pub fn population_difference(steps: usize) -> (f64, f64) {
    let grid = Grid::periodic_box([N; 3]);
    let mut reference =
        FluidLattice::new(grid.clone(), SchemeParams::paper(0.02), YBoundary::Periodic)
            .expect("valid");
    randomise(&mut reference, 21, 0.02, 0.03, 2e-3);
    let mut fast = reference.clone();
    let (force, source) = random_forcing(&grid, 22, 1e-4, 2e-5, 1e-4);
    let forcing = Forcing {
        force: Some(&force),
        uniform_force: [1e-5, 0.0, -2e-5],
        mass_source: Some(&source),
    };
    let (rk, fk) = (ReferenceKernel::new(), FastKernel::new());
    for _ in 0..steps {
        rk.step(&mut reference, &forcing);
        fk.step(&mut fast, &forcing);
    }
    let (pr, pf) = (reference.populations(), fast.populations());
    // Populations are stored as deviations from the rest state (m_i/24)ρ₀; |N| is of the full
    // populations.
    let (mut diff, mut size) = (0.0f64, 0.0f64);
    for x in grid.interior() {
        let i = grid.interior_index(x[0], x[1], x[2]);
        for q in 0..Q {
            diff = sticky_max(diff, (pf.dir(q)[i] - pr.dir(q)[i]).abs());
            size = sticky_max(size, (pr.dir(q)[i] + M[q] / M_SUM * RHO0).abs());
        }
    }
    (diff, size)
}

/// The quick-suite case.
pub fn cases() -> Vec<Case> {
    let id = "kernels/fluid/n=32".to_string();
    vec![Case::new(
        id.clone(),
        vec![id.clone()],
        Suite::Quick,
        move |_| {
            let (diff, size) = population_difference(STEPS);
            vec![Row::at_most(
                id.clone(),
                "max|N_fast - N_ref|/max|N| after 1000 forced, sourced steps",
                diff / size,
                1e-12,
            )
            .with_kernel(BOTH)]
        },
    )]
}
