//! Fits of the studies' results (faer least squares):
//! * a Richardson–Zaki-like law `V/V_t = k (1 − φ)^n` (Figs. 5, 13), linear in
//!   `ln V = ln k + n ln(1 − φ)`, weighted by the standard errors;
//! * Eq. (20), `ΔV/⟨V⟩ = C₁ φ^{1/3} [1 − exp(−x/C₂)]` with `x = L/(r_p φ^{−1/3})`, per set by
//!   Gauss–Newton with a Levenberg–Marquardt damping, and the power laws `C = a Re^b φ^c` of
//!   Sec. III E across sets, linear in the logarithms; then Eq. (20) with the power laws inside
//!   fitted to all sets at once ([`eq20_global`]), started from those power laws.
//!
//! Parameter uncertainties are the square roots of the diagonal of `(AᵀWA)⁻¹`, scaled by the
//! reduced χ² when it exceeds one (so that a poor fit is not given the errors of a good one).

use faer::linalg::solvers::DenseSolveCore;
use faer::prelude::*;
use faer::Mat;

/// Fitted parameters with their standard errors.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Fit {
    /// Parameters.
    pub params: Vec<f64>,
    /// Their standard errors.
    pub stderr: Vec<f64>,
    /// `χ²/(m − n)` (with unit weights: the residual variance).
    pub reduced_chi2: f64,
    /// The covariance of the parameters as the fit solves for them (scaled like `stderr`),
    /// row by row: for a power law `a Re^b φ^c` and [`eq20_global`] those are `ln a, b, c`,
    /// for [`richardson_zaki`] `ln k, n`.
    pub covariance: Vec<Vec<f64>>,
    /// Whether the parameters are the optimum: always for a direct solve ([`linear`] and the
    /// fits through it); for [`nonlinear`] (so [`segre_saturation`] and [`eq20_global`]),
    /// whether the Gauss–Newton step from where the iteration stopped moves every parameter by
    /// at most [`STEP_TOLERANCE`] of its standard error. A fit that is not converged does not
    /// determine its parameters: they are wherever the iteration gave up.
    pub converged: bool,
    /// Levenberg–Marquardt iterations taken (trial steps, accepted or not); 0 for a direct
    /// solve.
    pub iterations: usize,
}

/// The most iterations [`segre_saturation`] and [`eq20_global`] give [`nonlinear`].
pub const MAX_ITERATIONS: usize = 500;

/// [`nonlinear`] has converged where its Gauss–Newton step is at most this fraction of the
/// parameters' standard errors (in the metric of their covariance).
pub const STEP_TOLERANCE: f64 = 1e-3;

/// Weighted linear least squares `min Σ ((A x − y)_i/σ_i)²` (`sigma`: `None` for unit
/// weights). Needs more rows than parameters.
pub fn linear(a: &[Vec<f64>], y: &[f64], sigma: Option<&[f64]>) -> Result<Fit, String> {
    let (m, n) = (a.len(), a.first().map_or(0, |r| r.len()));
    if m <= n || n == 0 {
        return Err(format!("{m} data points cannot fit {n} parameters"));
    }
    let w = |i: usize| sigma.map_or(1.0, |s| 1.0 / s[i]);
    if (0..m).any(|i| !(w(i).is_finite() && w(i) > 0.0)) {
        return Err("every data point needs a positive finite standard error".into());
    }
    let am = Mat::<f64>::from_fn(m, n, |i, j| a[i][j] * w(i));
    let b = Mat::<f64>::from_fn(m, 1, |i, _| y[i] * w(i));
    let x = am.qr().solve_lstsq(&b);
    let params: Vec<f64> = (0..n).map(|j| x[(j, 0)]).collect();
    let chi2: f64 = (0..m)
        .map(|i| {
            let fit: f64 = (0..n).map(|j| a[i][j] * params[j]).sum();
            ((fit - y[i]) * w(i)).powi(2)
        })
        .sum();
    let reduced = chi2 / (m - n) as f64;
    let normal = am.transpose() * &am;
    let cov = normal.partial_piv_lu().inverse();
    let scale = if sigma.is_some() {
        reduced.max(1.0)
    } else {
        reduced
    };
    let stderr = (0..n).map(|j| (cov[(j, j)] * scale).sqrt()).collect();
    if params.iter().any(|p| !p.is_finite()) {
        return Err("the fit is singular (the data do not determine the parameters)".into());
    }
    let covariance = (0..n)
        .map(|i| (0..n).map(|j| cov[(i, j)] * scale).collect())
        .collect();
    Ok(Fit {
        params,
        stderr,
        reduced_chi2: reduced,
        covariance,
        converged: true,
        iterations: 0,
    })
}

/// `V/V_t = k (1 − φ)^n` (Richardson & Zaki, Trans. Inst. Chem. Eng. 32, 35, 1954; the paper's
/// Eq. 1) through points `(φ, V/V_t, SE)`: params `[k, n]`.
pub fn richardson_zaki(points: &[(f64, f64, f64)]) -> Result<Fit, String> {
    let a: Vec<Vec<f64>> = points.iter().map(|p| vec![1.0, (1.0 - p.0).ln()]).collect();
    let y: Vec<f64> = points.iter().map(|p| p.1.ln()).collect();
    let s: Vec<f64> = points.iter().map(|p| p.2 / p.1).collect();
    let f = linear(&a, &y, Some(&s))?;
    let k = f.params[0].exp();
    Ok(Fit {
        params: vec![k, f.params[1]],
        stderr: vec![k * f.stderr[0], f.stderr[1]],
        reduced_chi2: f.reduced_chi2,
        covariance: f.covariance,
        converged: f.converged,
        iterations: f.iterations,
    })
}

/// Weighted nonlinear least squares `min Σ ((f(θ, i) − y_i)/σ_i)²` by Gauss–Newton with a
/// Levenberg–Marquardt damping (Levenberg, Q. Appl. Math. 2, 164, 1944; Marquardt, SIAM J. Appl. Math. 11, 431, 1963; scaled by the Jacobian's
/// column norms, as in Marquardt's paper), from `start`, for at
/// most `max_iterations` trial steps. `model(θ, i)` returns `f(θ, i)` and its gradient in θ;
/// `valid(θ)` rejects a trial step outside the parameters' domain. The uncertainties are those
/// of the linearised problem where the iteration stopped (see [`linear`]).
///
/// The iteration stops when an accepted step is below `10⁻¹²` of its parameters, when the
/// damping exceeds `10¹²` (no step, however short, lowers χ²), or after `max_iterations`.
/// None of these proves an optimum (a tiny damped step can be accepted far from one, the
/// damping also runs away at the edge of `valid`'s domain, and a χ² whose infimum lies at
/// infinity lowers forever), so the result's [`Fit::converged`] is decided at the end: the
/// Gauss–Newton step from the final parameters, `s`, lowers the linearised χ² by
/// `Δ = sᵀ(JᵀWJ)s`, and the fit has converged where `Δ ≤ STEP_TOLERANCE² · max(1, χ²/(m − n))`,
/// i.e. where `s` is within [`STEP_TOLERANCE`] of the standard errors reported. A fit that
/// has not converged is still returned (its caller decides); one whose Jacobian is singular
/// where it stopped is an error.
pub fn nonlinear(
    y: &[f64],
    sigma: &[f64],
    start: Vec<f64>,
    max_iterations: usize,
    model: impl Fn(&[f64], usize) -> (f64, Vec<f64>),
    valid: impl Fn(&[f64]) -> bool,
) -> Result<Fit, String> {
    let (m, n) = (y.len(), start.len());
    let chi2 = |c: &[f64]| -> f64 {
        (0..m)
            .map(|i| ((model(c, i).0 - y[i]) / sigma[i]).powi(2))
            .sum()
    };
    let mut c = start;
    let mut lambda: f64 = 1e-3;
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        // Jacobian rows and residuals, weighted, with the damping rows √λ·diag
        let mut a: Vec<Vec<f64>> = Vec::with_capacity(m + n);
        let mut r: Vec<f64> = Vec::with_capacity(m + n);
        for i in 0..m {
            let (f, g) = model(&c, i);
            a.push(g.iter().map(|gj| gj / sigma[i]).collect());
            r.push((y[i] - f) / sigma[i]);
        }
        let scale: Vec<f64> = (0..n)
            .map(|j| a.iter().map(|row| row[j] * row[j]).sum::<f64>().sqrt())
            .collect();
        for (j, s) in scale.iter().enumerate() {
            let mut row = vec![0.0; n];
            row[j] = lambda.sqrt() * s;
            a.push(row);
            r.push(0.0);
        }
        let step = linear(&a, &r, None)?.params;
        let trial: Vec<f64> = c.iter().zip(&step).map(|(c, s)| c + s).collect();
        if valid(&trial) && chi2(&trial) < chi2(&c) {
            // relative to the parameter, or absolute for one near zero (an exponent)
            let small = step
                .iter()
                .zip(&c)
                .all(|(s, c)| s.abs() < 1e-12 * c.abs().max(1.0));
            c = trial;
            lambda = (lambda / 10.0).max(1e-12);
            if small {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e12 {
                break;
            }
        }
    }
    // uncertainties from the weighted Jacobian where the iteration stopped; the weighted
    // least-squares solution of J s = y − f there is the Gauss–Newton step s
    let (a, residual): (Vec<Vec<f64>>, Vec<f64>) = (0..m)
        .map(|i| {
            let (f, g) = model(&c, i);
            (g, y[i] - f)
        })
        .unzip();
    let lin = linear(&a, &residual, Some(sigma))?;
    let reduced_chi2 = chi2(&c) / (m as f64 - n as f64);
    // Δ = sᵀ(JᵀWJ)s = Σ ((J s)_i/σ_i)², without the cancellation of χ²(θ) − χ²(θ + s)
    let reduction: f64 = (0..m)
        .map(|i| {
            let js: f64 = a[i].iter().zip(&lin.params).map(|(g, s)| g * s).sum();
            (js / sigma[i]).powi(2)
        })
        .sum();
    let converged = reduction <= STEP_TOLERANCE.powi(2) * reduced_chi2.max(1.0);
    Ok(Fit {
        reduced_chi2,
        params: c,
        stderr: lin.stderr,
        covariance: lin.covariance,
        converged,
        iterations,
    })
}

/// Eq. (20) for one set: `y = C₁ φ^{1/3} [1 − e^{−x/C₂}]` through `(x, y, SE)`: params
/// `[C₁, C₂]`, by [`nonlinear`] (check [`Fit::converged`]).
pub fn segre_saturation(phi: f64, points: &[(f64, f64, f64)]) -> Result<Fit, String> {
    let f13 = phi.cbrt();
    // start: C₁ from the largest box, C₂ a third of it
    let last = points
        .iter()
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .ok_or("no data")?;
    let y: Vec<f64> = points.iter().map(|p| p.1).collect();
    let s: Vec<f64> = points.iter().map(|p| p.2).collect();
    nonlinear(
        &y,
        &s,
        vec![last.1 / f13, last.0 / 3.0],
        MAX_ITERATIONS,
        |c, i| {
            let x = points[i].0;
            let e = (-x / c[1]).exp();
            (
                c[0] * f13 * (1.0 - e),
                vec![f13 * (1.0 - e), -c[0] * f13 * e * x / (c[1] * c[1])],
            )
        },
        |c| c[1] > 0.0,
    )
}

/// One point of a domain-size set for the global Eq. (20) fit: `(Re_p, φ, x, y, SE)` with
/// `x = L/(r_p φ^{−1/3})` and `y` an amplitude over ⟨V_∥⟩.
pub type SetPoint = (f64, f64, f64, f64, f64);

/// Eq. (20) with power laws inside, fitted to every set at once (reading S5: the iteration of
/// Sec. III E carried to its end, functions that fit all sets): `y = C₁ φ^{1/3} [1 − e^{−x/C₂}]` with
/// `C₁ = a₁ Re^{b₁} φ^{c₁}` and `C₂ = a₂ Re^{b₂} φ^{c₂}`. `start` holds `[a₁, b₁, c₁, a₂, b₂,
/// c₂]` (e.g. the power laws through the per-set fits); so do the result's params. The
/// amplitudes `a` are fitted as logarithms (positive); their errors are converted back. By
/// [`nonlinear`] (check [`Fit::converged`]).
pub fn eq20_global(points: &[SetPoint], start: [f64; 6]) -> Result<Fit, String> {
    if start[0] <= 0.0 || start[3] <= 0.0 {
        return Err("the power laws need positive amplitudes to start from".into());
    }
    let y: Vec<f64> = points.iter().map(|p| p.3).collect();
    let s: Vec<f64> = points.iter().map(|p| p.4).collect();
    let theta0 = vec![
        start[0].ln(),
        start[1],
        start[2],
        start[3].ln(),
        start[4],
        start[5],
    ];
    let f = nonlinear(
        &y,
        &s,
        theta0,
        MAX_ITERATIONS,
        |t, i| {
            let (re, phi, x) = (points[i].0, points[i].1, points[i].2);
            let (lr, lp) = (re.ln(), phi.ln());
            let c1 = (t[0] + t[1] * lr + t[2] * lp).exp();
            let c2 = (t[3] + t[4] * lr + t[5] * lp).exp();
            let f13 = phi.cbrt();
            let e = (-x / c2).exp();
            let value = c1 * f13 * (1.0 - e);
            // ∂/∂ ln C₁ = value; ∂/∂ ln C₂ = −C₁ φ^{1/3} e x/C₂
            let d1 = value;
            let d2 = -c1 * f13 * e * x / c2;
            (value, vec![d1, d1 * lr, d1 * lp, d2, d2 * lr, d2 * lp])
        },
        |t| t.iter().all(|v| v.is_finite()),
    )?;
    let (a1, a2) = (f.params[0].exp(), f.params[3].exp());
    Ok(Fit {
        params: vec![a1, f.params[1], f.params[2], a2, f.params[4], f.params[5]],
        stderr: vec![
            a1 * f.stderr[0],
            f.stderr[1],
            f.stderr[2],
            a2 * f.stderr[3],
            f.stderr[4],
            f.stderr[5],
        ],
        reduced_chi2: f.reduced_chi2,
        covariance: f.covariance,
        converged: f.converged,
        iterations: f.iterations,
    })
}

/// `C = a Re^b φ^c` through `(Re, φ, C, SE)`: params `[a, b, c]`.
pub fn power_law(points: &[(f64, f64, f64, f64)]) -> Result<Fit, String> {
    let a: Vec<Vec<f64>> = points
        .iter()
        .map(|p| vec![1.0, p.0.ln(), p.1.ln()])
        .collect();
    let y: Vec<f64> = points.iter().map(|p| p.2.ln()).collect();
    let s: Vec<f64> = points.iter().map(|p| p.3 / p.2).collect();
    let f = linear(&a, &y, Some(&s))?;
    let amp = f.params[0].exp();
    Ok(Fit {
        params: vec![amp, f.params[1], f.params[2]],
        stderr: vec![amp * f.stderr[0], f.stderr[1], f.stderr[2]],
        reduced_chi2: f.reduced_chi2,
        covariance: f.covariance,
        converged: f.converged,
        iterations: f.iterations,
    })
}

/// Test data: noise-free amplitudes of Eq. (20) with `C₁ = 2.5`, `C₂ = 40` at `phi` in five
/// boxes up to `x = 120`, each with a standard error of 10⁻³.
#[cfg(test)]
pub(crate) fn saturating_set(phi: f64) -> Vec<(f64, f64, f64)> {
    [17.0, 30.0, 50.0, 80.0, 120.0]
        .iter()
        .map(|&x| (x, 2.5 * phi.cbrt() * (1.0 - (-x / 40.0f64).exp()), 1e-3))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_data_give_exact_parameters() {
        let rz: Vec<(f64, f64, f64)> = [0.001, 0.01, 0.05, 0.1]
            .iter()
            .map(|&p| (p, 0.97 * (1.0f64 - p).powf(4.2), 1e-3))
            .collect();
        let f = richardson_zaki(&rz).unwrap();
        assert!((f.params[0] - 0.97).abs() < 1e-12 && (f.params[1] - 4.2).abs() < 1e-10);
        let phi: f64 = 0.005;
        let f = segre_saturation(phi, &saturating_set(phi)).unwrap();
        assert!((f.params[0] - 2.5).abs() < 1e-8, "{f:?}");
        assert!((f.params[1] - 40.0).abs() < 1e-6, "{f:?}");
        let pl: Vec<(f64, f64, f64, f64)> =
            [(0.05, 0.01), (0.33, 0.01), (0.33, 0.005), (1.0, 0.001)]
                .iter()
                .map(|&(re, p): &(f64, f64)| (re, p, 3.0 * re.powf(-0.2) * p.powf(0.1), 0.01))
                .collect();
        let f = power_law(&pl).unwrap();
        for (got, want) in f.params.iter().zip([3.0, -0.2, 0.1]) {
            assert!((got - want).abs() < 1e-10, "{f:?}");
        }
        // the global Eq. (20) fit recovers the power laws from a rough start
        let truth = [2.5, -0.2, 0.05, 30.0, -0.4, 0.1];
        let mut sets = Vec::new();
        for (re, phi) in [(0.05, 0.01), (0.33, 0.01), (0.33, 0.005), (0.33, 0.001)] {
            let c1 = truth[0] * f64::powf(re, truth[1]) * f64::powf(phi, truth[2]);
            let c2 = truth[3] * f64::powf(re, truth[4]) * f64::powf(phi, truth[5]);
            for x in [17.0, 34.0, 52.0, 69.0, 86.0, 103.0, 120.0] {
                let y = c1 * f64::cbrt(phi) * (1.0 - f64::exp(-x / c2));
                sets.push((re, phi, x, y, 1e-3));
            }
        }
        let f = eq20_global(&sets, [2.0, 0.0, 0.0, 20.0, 0.0, 0.0]).unwrap();
        for (got, want) in f.params.iter().zip(truth) {
            assert!((got - want).abs() < 1e-8 * want.abs().max(1.0), "{f:?}");
        }
        assert!(
            f.converged && f.iterations > 0 && f.iterations < MAX_ITERATIONS,
            "{f:?}"
        );
    }

    /// `y = A e^{−x/τ}` through noisy points from `A = 3`, `τ = 7`, with `σ = 0.01`:
    /// params `[A, τ]` from `[1, 1]`, in at most `limit` iterations.
    fn decay(limit: usize) -> Fit {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let x: Vec<f64> = (0..20).map(|i| 0.5 * i as f64).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|x| 3.0 * (-x / 7.0f64).exp() + 0.01 * (rng.random::<f64>() - 0.5) * 12f64.sqrt())
            .collect();
        nonlinear(
            &y,
            &vec![0.01; x.len()],
            vec![1.0, 1.0],
            limit,
            |c, i| {
                let e = (-x[i] / c[1]).exp();
                (c[0] * e, vec![e, c[0] * e * x[i] / (c[1] * c[1])])
            },
            |c| c[1] > 0.0,
        )
        .unwrap()
    }

    /// A well-posed problem converges, says so, and lands within its errors of the truth.
    #[test]
    fn a_well_posed_fit_converges() {
        let f = decay(MAX_ITERATIONS);
        assert!(f.converged, "{f:?}");
        assert!(f.iterations > 1 && f.iterations < MAX_ITERATIONS, "{f:?}");
        assert!((f.params[0] - 3.0).abs() < 3.0 * f.stderr[0], "{f:?}");
        assert!((f.params[1] - 7.0).abs() < 3.0 * f.stderr[1], "{f:?}");
        // the direct solves are converged by construction
        let l = linear(&[vec![1.0], vec![1.0]], &[1.0, 2.0], None).unwrap();
        assert!(l.converged && l.iterations == 0, "{l:?}");
    }

    /// The same problem cut off after a few iterations is reported as not converged, with the
    /// iterations it took.
    #[test]
    fn a_fit_stopped_at_its_iteration_limit_is_not_converged() {
        for limit in [1, 2, 3] {
            let f = decay(limit);
            assert!(!f.converged, "{limit}: {f:?}");
            assert_eq!(f.iterations, limit, "{f:?}");
        }
    }

    /// A one-parameter model `(value, derivative)` fitted from θ = 1 to eight points on
    /// `y = −x`, all with unit errors, inside `domain`.
    fn fit_slope_minus_one(
        model: impl Fn(f64, f64) -> (f64, f64),
        domain: impl Fn(f64) -> bool,
    ) -> Fit {
        let x: Vec<f64> = (1..=8).map(f64::from).collect();
        let y: Vec<f64> = x.iter().map(|x| -x).collect();
        nonlinear(
            &y,
            &[1.0; 8],
            vec![1.0],
            MAX_ITERATIONS,
            |c, i| {
                let (v, d) = model(c[0], x[i]);
                (v, vec![d])
            },
            |c| domain(c[0]),
        )
        .unwrap()
    }

    /// `y = x/θ` through points of slope −1: χ² falls as θ → ∞ and has no minimum, so the
    /// iteration cannot converge however long it runs.
    #[test]
    fn a_minimum_at_infinity_is_not_converged() {
        let f = fit_slope_minus_one(|t, x| (x / t, -x / (t * t)), |t| t > 0.0 && t.is_finite());
        assert!(!f.converged, "{f:?}");
        assert!(f.params[0] > 1e3, "{f:?}");
    }

    /// `y = u x` with `u > 0` through points of slope −1: χ² falls towards the edge of the
    /// domain, `u = 0`; there no step inside the domain lowers it and the damping runs away,
    /// but the Gauss–Newton step (out of the domain) still would, so this is no optimum.
    #[test]
    fn a_minimum_outside_the_domain_is_not_converged() {
        let f = fit_slope_minus_one(|u, x| (u * x, x), |u| u > 0.0);
        assert!(!f.converged, "{f:?}");
        assert!(f.params[0] < 1e-3, "{f:?}");
    }

    /// With noise of known size the parameter errors are honest: the estimate lies within
    /// three standard errors of the truth, and the errors match the scatter's scale.
    #[test]
    fn uncertainties_match_the_noise() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let sigma = 2e-3;
        let rz: Vec<(f64, f64, f64)> = (0..12)
            .map(|i| {
                let p = 0.005 + 0.008 * i as f64;
                let noise = sigma * (rng.random::<f64>() - 0.5) * 12f64.sqrt();
                (p, (1.0f64 - p).powf(4.65) + noise, sigma)
            })
            .collect();
        let f = richardson_zaki(&rz).unwrap();
        assert!((f.params[1] - 4.65).abs() < 3.0 * f.stderr[1], "{f:?}");
        assert!(f.stderr[1] > 0.01 && f.stderr[1] < 0.5, "{f:?}");
        assert!(linear(&[vec![1.0]], &[1.0], None).is_err());
    }
}
