//! Exact conservation of mass and momentum without sources: a random state (random ρ and u
//! plus population noise that excites every moment) on 16³, no force, 10 000 steps.

use super::random::randomise;
use crate::fluid::diagnostics::{mass_deviation, totals};
use crate::fluid::{FluidKernel, FluidLattice, Forcing, Grid, SchemeParams, YBoundary};
use crate::verification::measure::sticky_max;
use crate::verification::{Case, Row, Suite};

const STEPS: u64 = 10_000;

/// Largest `|ΔM|/M` and `|ΔP|/M` over the run (checked every 100 steps).
pub fn drifts(kernel: &dyn FluidKernel) -> (f64, f64) {
    let mut lattice = FluidLattice::new(
        Grid::periodic_box([16, 16, 16]),
        SchemeParams::paper(0.05),
        YBoundary::Periodic,
    )
    .expect("valid");
    randomise(&mut lattice, 2, 0.01, 0.01, 1e-3);
    let start = totals(&lattice);
    let start_dev = mass_deviation(&lattice);
    let (mut dm, mut dp) = (0.0f64, 0.0f64);
    let forcing = Forcing::none();
    for step in 1..=STEPS {
        kernel.step(&mut lattice, &forcing);
        if step % 100 == 0 {
            let now = totals(&lattice);
            let dev = mass_deviation(&lattice);
            let p: f64 = (0..3)
                .map(|a| (now.momentum[a] - start.momentum[a]).powi(2))
                .sum::<f64>()
                .sqrt();
            // A NaN is kept and fails the row.
            dm = sticky_max(dm, (dev - start_dev).abs() / start.mass);
            dp = sticky_max(dp, p / start.mass);
        }
    }
    (dm, dp)
}

/// The quick-suite conservation case.
pub fn cases() -> Vec<Case> {
    let ids = vec![
        "conservation/mass".to_string(),
        "conservation/momentum".to_string(),
    ];
    vec![Case::new("conservation", ids, Suite::Quick, |kernel| {
        let (dm, dp) = drifts(kernel);
        vec![
            Row::at_most("conservation/mass", "max |dM|/M over 10^4 steps", dm, 1e-11),
            Row::at_most(
                "conservation/momentum",
                "max |dP|/M over 10^4 steps",
                dp,
                1e-11,
            ),
        ]
    })]
}
