//! `kernels/coupled`: the fast coupled step (fast fluid kernel, particles sorted by cell,
//! packed interpolation, batched closures, slab-coloured spreading) against the explicit
//! reference path, 10 000 particles on 32³ over 500 steps. Particles are matched by id (the
//! fast path reorders them). Positions are compared by minimum image relative to the box side,
//! velocities relative to the largest reference speed; both within 1e-10, which leaves room for
//! the round-off growth of a chaotic many-particle system over 500 steps (measured ~1e-15) while
//! any algorithmic difference (a missed neighbour, a term evaluated at another time level)
//! would be orders of magnitude larger.

use super::{coupled_system, BOTH};
use crate::coupling::{CoupledSystem, CouplingOptions};
use crate::fluid::{FastKernel, ReferenceKernel};
use crate::particles::motion::Integrator;
use crate::verification::measure::sticky_max;
use crate::verification::{Case, Row, Suite};

const STEPS: usize = 500;

/// Largest position (relative to the box side) and velocity (relative to the largest reference
/// speed) differences between two systems, particles matched by id.
pub fn particle_differences(fast: &CoupledSystem, reference: &CoupledSystem) -> (f64, f64) {
    let (pf, pr) = (&fast.particles, &reference.particles);
    assert_eq!(pf.len(), pr.len());
    let l = reference.fluid.grid().global()[0] as f64;
    let mut slot = vec![0usize; pr.len()];
    for k in 0..pr.len() {
        slot[pr.id[k] as usize] = k;
    }
    let speed = (0..pr.len())
        .map(|k| {
            let v = pr.velocity(k);
            (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
        })
        .fold(0.0, sticky_max);
    let (mut dx, mut dv) = (0.0f64, 0.0f64);
    for k in 0..pf.len() {
        let r = slot[pf.id[k] as usize];
        for a in 0..3 {
            let d = pf.x[a][k] - pr.x[a][r];
            dx = sticky_max(dx, (d - l * (d / l).round()).abs() / l);
            dv = sticky_max(dv, (pf.v[a][k] - pr.v[a][r]).abs() / speed);
        }
    }
    (dx, dv)
}

/// Runs both paths from the same state for `steps` steps.
pub fn run_both(coupling: CouplingOptions, steps: usize) -> (CoupledSystem, CoupledSystem) {
    let mut reference = coupled_system(coupling);
    let mut fast = reference.clone();
    let (rk, fk) = (ReferenceKernel::new(), FastKernel::new());
    for _ in 0..steps {
        reference.step(&rk).expect("valid step");
        fast.step(&fk).expect("valid step");
    }
    (fast, reference)
}

/// The quick-suite cases: the paper's closures and coupling, and the same with the
/// self-interaction correction and the explicit RK2 integrator (the other branches of the step).
pub fn cases() -> Vec<Case> {
    let variants = [
        ("paper", CouplingOptions::default()),
        (
            "corrected_rk2",
            CouplingOptions {
                self_correction: true,
                integrator: Integrator::ExplicitRk2,
                ..CouplingOptions::default()
            },
        ),
    ];
    variants
        .into_iter()
        .map(|(tag, coupling)| {
            let name = format!("kernels/coupled/{tag}");
            let ids = vec![format!("{name}/position"), format!("{name}/velocity")];
            let rows = ids.clone();
            Case::new(name, ids, Suite::Quick, move |_| {
                let (fast, reference) = run_both(coupling, STEPS);
                let (dx, dv) = particle_differences(&fast, &reference);
                vec![
                    Row::at_most(
                        rows[0].clone(),
                        "max|x_fast - x_ref|/L, 10k particles, 500 steps",
                        dx,
                        1e-10,
                    )
                    .with_kernel(BOTH),
                    Row::at_most(rows[1].clone(), "max|V_fast - V_ref|/max|V_ref|", dv, 1e-10)
                        .with_kernel(BOTH),
                ]
            })
        })
        .collect()
}
