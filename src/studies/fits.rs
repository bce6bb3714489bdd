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
}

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
    })
}

/// `V/V_t = k (1 − φ)^n` through points `(φ, V/V_t, SE)`: params `[k, n]`.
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
    })
}

/// Weighted nonlinear least squares `min Σ ((f(θ, i) − y_i)/σ_i)²` by Gauss–Newton with a
/// Levenberg–Marquardt damping (scaled by the Jacobian's column norms), from `start`.
/// `model(θ, i)` returns `f(θ, i)` and its gradient in θ; `valid(θ)` rejects a trial step
/// outside the parameters' domain. The uncertainties are those of the linearised problem at
/// the optimum (see [`linear`]).
pub fn nonlinear(
    y: &[f64],
    sigma: &[f64],
    start: Vec<f64>,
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
    for _ in 0..500 {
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
            let converged = step
                .iter()
                .zip(&c)
                .all(|(s, c)| s.abs() < 1e-12 * c.abs().max(1.0));
            c = trial;
            lambda = (lambda / 10.0).max(1e-12);
            if converged {
                break;
            }
        } else {
            lambda *= 10.0;
            if lambda > 1e12 {
                break;
            }
        }
    }
    // uncertainties from the weighted Jacobian at the optimum
    let (a, residual): (Vec<Vec<f64>>, Vec<f64>) = (0..m)
        .map(|i| {
            let (f, g) = model(&c, i);
            (g, y[i] - f)
        })
        .unzip();
    let lin = linear(&a, &residual, Some(sigma))?;
    Ok(Fit {
        reduced_chi2: chi2(&c) / (m as f64 - n as f64),
        params: c,
        stderr: lin.stderr,
        covariance: lin.covariance,
    })
}

/// Eq. (20) for one set: `y = C₁ φ^{1/3} [1 − e^{−x/C₂}]` through `(x, y, SE)`: params
/// `[C₁, C₂]`.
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
/// amplitudes `a` are fitted as logarithms (positive); their errors are converted back.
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
    })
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
        let sat: Vec<(f64, f64, f64)> = [17.0, 30.0, 50.0, 80.0, 120.0]
            .iter()
            .map(|&x| (x, 2.5 * phi.cbrt() * (1.0 - (-x / 40.0f64).exp()), 1e-3))
            .collect();
        let f = segre_saturation(phi, &sat).unwrap();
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
