//! Low-viscosity stability: ν = 1e-4 on 32³ from a band-limited (|m| ≤ 3) solenoidal random
//! velocity of rms 0.01, 20 000 steps. The kinetic energy may wobble (acoustic exchange with
//! the density field) but must never exceed 1.001× its initial value, and must have decayed by
//! the end; a NaN fails both rows.

use super::random::band_limited_solenoidal;
use crate::fluid::diagnostics::kinetic_energy;
use crate::fluid::{FluidKernel, FluidLattice, Forcing, Grid, SchemeParams, YBoundary};
use crate::verification::measure::sticky_max;
use crate::verification::{Case, Row, Suite};

const NU: f64 = 1e-4;
const STEPS: u64 = 20_000;

/// `(max_t KE(t)/KE(0), KE(end)/KE(0))`.
pub fn energy_history(kernel: &dyn FluidKernel) -> (f64, f64) {
    let grid = Grid::periodic_box([32, 32, 32]);
    let states = band_limited_solenoidal(&grid, 3, 0.01, 5);
    let mut lattice = FluidLattice::new(grid.clone(), SchemeParams::paper(NU), YBoundary::Periodic)
        .expect("valid");
    lattice.initialise(|x| states[(x[2] * 32 + x[1]) * 32 + x[0]]);
    let ke0 = kinetic_energy(&grid, &lattice.rho, &lattice.u);
    let forcing = Forcing::none();
    let mut max_ratio = 0.0f64;
    let mut last = f64::NAN;
    for _ in 0..STEPS {
        kernel.step(&mut lattice, &forcing);
        last = kinetic_energy(&grid, &lattice.rho, &lattice.u) / ke0;
        max_ratio = sticky_max(max_ratio, last);
    }
    (max_ratio, last)
}

/// The quick-suite stability case.
pub fn cases() -> Vec<Case> {
    let id = "stability/nu=0.0001".to_string();
    vec![Case::new(
        id.clone(),
        vec![id.clone()],
        Suite::Quick,
        move |kernel| {
            let (max_ratio, last) = energy_history(kernel);
            vec![
                Row::at_most(id.clone(), "max KE(t)/KE(0), 20000 steps", max_ratio, 1.001),
                Row::at_most(id.clone(), "KE(end)/KE(0)", last, 1.0),
            ]
        },
    )]
}
