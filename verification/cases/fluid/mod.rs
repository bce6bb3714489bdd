//! Verification of the fluid core against analytic flows (issue #2, item 5).

pub mod abc_flow;
pub mod conservation;
pub mod kolmogorov;
pub mod poiseuille;
pub mod random;
pub mod shear_wave;
pub mod sources;
pub mod stability;
pub mod taylor_green;

use crate::fluid::{FluidKernel, FluidLattice, Forcing, Grid, SchemeParams, YBoundary};
use crate::lattice::equilibrium::NodeState;
use crate::verification::Case;

/// All fluid cases of the table.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    cases.extend(shear_wave::cases());
    cases.extend(taylor_green::cases());
    cases.extend(abc_flow::cases());
    cases.extend(kolmogorov::cases());
    cases.extend(poiseuille::cases());
    cases.extend(conservation::cases());
    cases.extend(sources::cases());
    cases.extend(stability::cases());
    cases
}

/// A periodic lattice with the paper's scheme at viscosity `nu`, initialised from `state`.
pub(crate) fn lattice_for(
    grid: Grid,
    nu: f64,
    state: impl Fn([usize; 3]) -> NodeState,
) -> FluidLattice {
    let mut lattice = FluidLattice::new(grid, SchemeParams::paper(nu), YBoundary::Periodic)
        .expect("verification viscosities are valid");
    lattice.initialise(state);
    lattice
}

/// Steps to wait before fitting a decay: the slowest non-hydrodynamic mode, the
/// non-equilibrium stress, decays by `|1 − s_ν| = (1−6ν)/(1+6ν) ≈ 1 − 12ν` per step, so
/// `8/(12ν)` steps leave `e⁻⁸` of it (at least 50 steps for the third-order ghosts, 0.8ⁿ).
pub(crate) fn transient_steps(nu: f64) -> u64 {
    ((8.0 / (12.0 * nu)).ceil() as u64).max(50)
}

/// Runs until the monitored quantity `q` is steady and returns its last value.
///
/// `rate` is the decay rate per step of the slowest mode. The quantity is sampled every
/// `0.2/rate` steps; a deviation `d` from the steady value then changes `q` by about `0.18 d`
/// between samples, so stopping when the change is below `tol·|q|` leaves `d ≲ 6·tol·|q|`.
/// Gives up after `200/rate` steps (returns the last value).
pub(crate) fn run_to_steady(
    kernel: &dyn FluidKernel,
    lattice: &mut FluidLattice,
    forcing: &Forcing,
    rate: f64,
    tol: f64,
    q: impl Fn(&FluidLattice) -> f64,
) -> f64 {
    let interval = ((0.2 / rate).ceil() as u64).max(50);
    let max_steps = (200.0 / rate) as u64;
    let mut previous = f64::NAN;
    loop {
        for _ in 0..interval {
            kernel.step(lattice, forcing);
        }
        let value = q(lattice);
        if !value.is_finite()
            || (value - previous).abs() <= tol * value.abs()
            || lattice.time() > max_steps
        {
            return value;
        }
        previous = value;
    }
}
