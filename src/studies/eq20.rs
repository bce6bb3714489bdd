//! The fitted functions of Eq. (20) (Sec. III E) applied to other runs, as Fig. 12 does: the
//! saturated amplitude `ΔV_∥/⟨V_∥⟩ = C₁,∥(Re_p, φ) φ^{1/3}` (the bracket of Eq. 20 tends to 1 for
//! `L ≫ L_s`), the perpendicular amplitude scaled by the anisotropy `γ_a(Re_p, φ)`, and the
//! saturation length `L_s ≈ 2.5 C₂ r_p φ^{−1/3}` that says whether a box is large enough.

use crate::statistics::correlation::separation;
use serde_json::Value;

/// `L_s ≈ 2.5 C₂ r_p φ^{−1/3}`: where Eq. (20)'s bracket reaches 1 − e^{−2.5} ≈ 0.92 (Sec. III E).
pub const SATURATION_FACTOR: f64 = 2.5;

/// A power law `a Re^b φ^c` fitted by the `eq20` study, with its standard errors.
#[derive(Clone, Debug, PartialEq)]
pub struct PowerLaw {
    /// `[a, b, c]`.
    pub params: [f64; 3],
    /// Their standard errors.
    pub stderr: [f64; 3],
    /// The covariance of `ln a, b, c`, where the fit reported it.
    pub covariance: Option<Vec<Vec<f64>>>,
}

impl PowerLaw {
    /// The power laws named `functions` (`C_1,par`, `C_2`, `gamma_a`) among the `fits` of an
    /// `eq20` summary, all from one kind of fit, with that kind: the fit of all sets at once
    /// (`eq20_global`) where it determined every one of them, else the power laws through the
    /// per-set values (`power_law`); `None` where neither has them all (the two are never
    /// mixed).
    pub fn all_from_fits(fits: &Value, functions: &[&str]) -> Option<(Vec<Self>, &'static str)> {
        ["eq20_global", "power_law"].into_iter().find_map(|kind| {
            let laws: Option<Vec<Self>> = functions
                .iter()
                .map(|f| Self::from_fit(fits, f, kind))
                .collect();
            laws.map(|l| (l, kind))
        })
    }

    /// The power law named `function` in the fit of kind `kind` (`eq20_global` or `power_law`)
    /// among the `fits` of an `eq20` summary, if that fit determined it.
    pub fn from_fit(fits: &Value, function: &str, kind: &str) -> Option<Self> {
        let f = fits
            .as_array()?
            .iter()
            .find(|f| f["fit"] == kind && f["function"] == function)?;
        let get = |k: &str| f[k].as_f64();
        let covariance = f["covariance_ln_a_b_c"].as_array().and_then(|rows| {
            let m: Option<Vec<Vec<f64>>> = rows
                .iter()
                .map(|r| r.as_array()?.iter().map(|v| v.as_f64()).collect())
                .collect();
            m.filter(|m| m.len() == 3 && m.iter().all(|r| r.len() == 3))
        });
        Some(Self {
            params: [get("a")?, get("b")?, get("c")?],
            stderr: [get("a_stderr")?, get("b_stderr")?, get("c_stderr")?],
            covariance,
        })
    }

    /// `(value, standard error)` at `(re, phi)`: `σ(ln C)² = gᵀ Σ g` with `g = (1, ln Re,
    /// ln φ)` and `Σ` the covariance of `ln a, b, c` (without one, the three errors in
    /// quadrature).
    pub fn eval(&self, re: f64, phi: f64) -> (f64, f64) {
        let [a, b, c] = self.params;
        let v = a * re.powf(b) * phi.powf(c);
        let g = [1.0, re.ln(), phi.ln()];
        let var = match &self.covariance {
            Some(s) => (0..3)
                .map(|i| (0..3).map(|j| g[i] * s[i][j] * g[j]).sum::<f64>())
                .sum::<f64>(),
            None => {
                let [sa, sb, sc] = self.stderr;
                (sa / a).powi(2) + (g[1] * sb).powi(2) + (g[2] * sc).powi(2)
            }
        };
        (v, v * var.max(0.0).sqrt())
    }
}

/// What Eq. (20) says about one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosedForm {
    /// The saturated parallel amplitude `C₁,∥ φ^{1/3}` and its standard error.
    pub saturated_par: (f64, f64),
    /// `γ_a` and its standard error.
    pub gamma_a: (f64, f64),
    /// The saturation length over the interparticle separation, `2.5 C₂`.
    pub saturation_x: f64,
}

/// Eq. (20)'s prediction at `(re, phi)` from the fitted functions.
pub fn closed_form(
    c1: &PowerLaw,
    gamma: &PowerLaw,
    c2: &PowerLaw,
    re: f64,
    phi: f64,
) -> ClosedForm {
    let (c1v, c1s) = c1.eval(re, phi);
    let cube = phi.cbrt();
    ClosedForm {
        saturated_par: (c1v * cube, c1s * cube),
        gamma_a: gamma.eval(re, phi),
        saturation_x: SATURATION_FACTOR * c2.eval(re, phi).0,
    }
}

/// `L/(r_p φ^{−1/3})`, the box size in interparticle separations, from `L/d_p` (in units of
/// `d_p`, so `r_p = 1/2`).
pub fn separations(l_over_dp: f64, phi: f64) -> f64 {
    l_over_dp / separation(0.5, phi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_laws_from_a_summary() {
        let fits = serde_json::json!([
            {"fit": "eq20_set", "group": "a"},
            {"fit": "power_law", "function": "C_1,par", "a": 2.0, "a_stderr": 0.2, "b": -0.5, "b_stderr": 0.0, "c": 0.1, "c_stderr": 0.0},
            {"fit": "power_law", "function": "gamma_a", "a": 3.0, "a_stderr": 0.0, "b": 0.0, "b_stderr": 0.0, "c": 0.0, "c_stderr": 0.0},
            {"fit": "power_law", "function": "C_2", "a": 20.0, "a_stderr": 0.0, "b": 0.0, "b_stderr": 0.0, "c": 0.0, "c_stderr": 0.0},
        ]);
        let (laws, kind) = PowerLaw::all_from_fits(&fits, &["C_1,par", "gamma_a", "C_2"]).unwrap();
        assert_eq!(kind, "power_law");
        let [c1, g, c2] = [&laws[0], &laws[1], &laws[2]];
        let (v, s) = c1.eval(0.25, 0.01);
        let want = 2.0 * 0.25f64.powf(-0.5) * 0.01f64.powf(0.1);
        assert!((v - want).abs() < 1e-14 && (s - 0.1 * want).abs() < 1e-14);
        let cf = closed_form(c1, g, c2, 0.25, 0.01);
        assert!((cf.saturated_par.0 - want * 0.01f64.cbrt()).abs() < 1e-14);
        assert_eq!(cf.gamma_a, (3.0, 0.0));
        assert_eq!(cf.saturation_x, 50.0);
        assert!(PowerLaw::all_from_fits(&fits, &["C_1,par", "C_3"]).is_none());
        let global = serde_json::json!([
            {"fit": "power_law", "function": "C_2", "a": 20.0, "a_stderr": 0.0, "b": 0.0, "b_stderr": 0.0, "c": 0.0, "c_stderr": 0.0},
            {"fit": "eq20_global", "function": "C_2", "a": 25.0, "a_stderr": 0.0, "b": 0.0, "b_stderr": 0.0, "c": 0.0, "c_stderr": 0.0},
        ]);
        let (laws, kind) = PowerLaw::all_from_fits(&global, &["C_2"]).unwrap();
        assert_eq!((laws[0].params[0], kind), (25.0, "eq20_global"));
        // the global fit lacks gamma_a: all three come from the per-set power laws
        let mut mixed = fits.as_array().unwrap().clone();
        mixed.push(global[1].clone());
        let (laws, kind) =
            PowerLaw::all_from_fits(&Value::Array(mixed), &["C_1,par", "gamma_a", "C_2"]).unwrap();
        assert_eq!((laws[2].params[0], kind), (20.0, "power_law"));
        // with a covariance: σ(ln C)² = gᵀΣg; perfectly anticorrelated ln a and b cancel at Re = e
        let law = PowerLaw {
            params: [1.0, 1.0, 0.0],
            stderr: [0.1, 0.1, 0.0],
            covariance: Some(vec![
                vec![0.01, -0.01, 0.0],
                vec![-0.01, 0.01, 0.0],
                vec![0.0; 3],
            ]),
        };
        let (v, s) = law.eval(std::f64::consts::E, 0.5);
        assert!(
            (v - std::f64::consts::E).abs() < 1e-15 && s.abs() < 1e-15,
            "{v} {s}"
        );
        // L/d_p = 200 at φ = 0.01 is 86.2 separations
        assert!((separations(200.0, 0.01) - 86.177).abs() < 1e-3);
    }
}
