//! Measurement helpers shared by the cases: projections, fits and observed orders.

use crate::fluid::diagnostics::sum_interior;
use crate::fluid::{FluidKernel, FluidLattice, Forcing, Grid, VectorField};

/// Amplitude of `u` along the mode `shape`: `Σ u·s / Σ s·s` over interior nodes
/// (the projected mode amplitude, insensitive to other modes and to acoustic noise).
pub fn projection(grid: &Grid, u: &VectorField, shape: &VectorField) -> f64 {
    let [num, den] = sum_interior(grid, |idx| {
        let a = u.at(idx);
        let s = shape.at(idx);
        [
            a[0] * s[0] + a[1] * s[1] + a[2] * s[2],
            s[0] * s[0] + s[1] * s[1] + s[2] * s[2],
        ]
    });
    num / den
}

/// Least-squares slope of `y` against `x`.
pub fn least_squares_slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Observed order of convergence from errors at resolutions that double each time: the
/// smallest of the pairwise orders `log2(e_k / e_{k+1})` (the strictest reading). NaN if any
/// error is zero or not finite (a failed run must not look convergent).
pub fn observed_order(errors: &[f64]) -> f64 {
    if errors.iter().any(|e| !e.is_finite() || *e == 0.0) {
        return f64::NAN;
    }
    errors
        .windows(2)
        .map(|w| (w[0].abs() / w[1].abs()).log2())
        .fold(f64::INFINITY, sticky_min)
}

/// Runs `t0 + window` unforced steps and fits `ln A(t)` over `t ∈ [t0, t0 + window)`, where
/// `A` is the projection of the node velocity on `shape`. Returns the decay rate per step
/// (`−d ln A/dt`); NaN if the amplitude is not positive and finite.
pub fn fitted_decay_rate(
    kernel: &dyn FluidKernel,
    lattice: &mut FluidLattice,
    shape: &VectorField,
    t0: u64,
    window: u64,
) -> f64 {
    let mut ts = Vec::with_capacity(window as usize);
    let mut logs = Vec::with_capacity(window as usize);
    let forcing = Forcing::none();
    while lattice.time() < t0 + window {
        kernel.step(lattice, &forcing);
        // After the step, lattice.u holds the node values of time `time − 1`.
        let t = lattice.time() - 1;
        if t >= t0 {
            let a = projection(lattice.grid(), &lattice.u, shape);
            if !(a.is_finite() && a > 0.0) {
                return f64::NAN;
            }
            ts.push(t as f64);
            logs.push(a.ln());
        }
    }
    -least_squares_slope(&ts, &logs)
}

/// Formats a parameter for a case id the way `{}` does (e.g. `0.0001`).
pub fn id_number(v: f64) -> String {
    format!("{v}")
}

/// `min(a, b)` that keeps a NaN once one appears.
pub fn sticky_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

/// `max(a, b)` that keeps a NaN once one appears (a failed run must not look clean).
pub fn sticky_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_and_order() {
        let x = [0.0, 1.0, 2.0, 3.0];
        let y = [1.0, 3.0, 5.0, 7.0];
        assert!((least_squares_slope(&x, &y) - 2.0).abs() < 1e-14);
        assert!((observed_order(&[0.04, 0.01, 0.0025]) - 2.0).abs() < 1e-12);
        assert_eq!(id_number(1e-4), "0.0001");
        assert_eq!(id_number(0.1), "0.1");
        assert!(sticky_max(sticky_max(0.0, f64::NAN), 1.0).is_nan());
        assert!(observed_order(&[0.01, f64::NAN, 0.001]).is_nan());
        assert!(observed_order(&[f64::NAN, f64::NAN]).is_nan());
    }
}
