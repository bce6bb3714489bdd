//! Fits of the studies' results (faer least squares):
//! * a Richardson–Zaki-like law `V/V_t = k (1 − φ)^n` (Figs. 5, 13), linear in
//!   `ln V = ln k + n ln(1 − φ)`, weighted by the standard errors;
//! * Eq. (20), `ΔV/⟨V⟩ = C₁ φ^{1/3} [1 − exp(−x/C₂)]` with `x = L/(r_p φ^{−1/3})`, per set by
//!   Gauss–Newton with a Levenberg–Marquardt damping, and the power laws `C = a Re^b φ^c` of
//!   Sec. III E across sets, linear in the logarithms.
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
    Ok(Fit {
        params,
        stderr,
        reduced_chi2: reduced,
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
    })
}

/// Eq. (20) for one set: `y = C₁ φ^{1/3} [1 − e^{−x/C₂}]` through `(x, y, SE)`: params
/// `[C₁, C₂]`.
pub fn segre_saturation(phi: f64, points: &[(f64, f64, f64)]) -> Result<Fit, String> {
    let f13 = phi.cbrt();
    let model = |c: [f64; 2], x: f64| c[0] * f13 * (1.0 - (-x / c[1]).exp());
    // start: C₁ from the largest box, C₂ a third of it
    let last = points
        .iter()
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .ok_or("no data")?;
    let mut c = [last.1 / f13, last.0 / 3.0];
    let chi2 = |c: [f64; 2]| -> f64 {
        points
            .iter()
            .map(|p| ((model(c, p.0) - p.1) / p.2).powi(2))
            .sum()
    };
    let mut lambda: f64 = 1e-3;
    for _ in 0..200 {
        // Jacobian rows and residuals, weighted, with the damping rows √λ·diag
        let mut a: Vec<Vec<f64>> = points
            .iter()
            .map(|p| {
                let e = (-p.0 / c[1]).exp();
                vec![
                    f13 * (1.0 - e) / p.2,
                    -c[0] * f13 * e * p.0 / (c[1] * c[1]) / p.2,
                ]
            })
            .collect();
        let mut r: Vec<f64> = points.iter().map(|p| (p.1 - model(c, p.0)) / p.2).collect();
        let scale: Vec<f64> = (0..2)
            .map(|j| a.iter().map(|row| row[j] * row[j]).sum::<f64>().sqrt())
            .collect();
        for (j, s) in scale.iter().enumerate() {
            let mut row = vec![0.0; 2];
            row[j] = lambda.sqrt() * s;
            a.push(row);
            r.push(0.0);
        }
        let step = linear(&a, &r, None)?.params;
        let trial = [c[0] + step[0], c[1] + step[1]];
        if trial[1] > 0.0 && chi2(trial) < chi2(c) {
            let converged = step[0].abs() < 1e-12 * c[0].abs() && step[1].abs() < 1e-12 * c[1];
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
    let a: Vec<Vec<f64>> = points
        .iter()
        .map(|p| {
            let e = (-p.0 / c[1]).exp();
            vec![f13 * (1.0 - e), -c[0] * f13 * e * p.0 / (c[1] * c[1])]
        })
        .collect();
    let y: Vec<f64> = points.iter().map(|p| p.1 - model(c, p.0)).collect();
    let s: Vec<f64> = points.iter().map(|p| p.2).collect();
    let lin = linear(&a, &y, Some(&s))?;
    Ok(Fit {
        params: c.to_vec(),
        stderr: lin.stderr,
        reduced_chi2: chi2(c) / (points.len() as f64 - 2.0),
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
