//! The fits a study's report makes over its results ([`FitKind`]), as a markdown section and
//! JSON entries: Richardson–Zaki per group (Figs. 5, 13), Eq. (20) per set, the power laws
//! across the sets and the fit of all sets at once (Sec. III E), and the fitted functions
//! against each run's amplitudes (Figs. 12 and 7). Plain data in, text and JSON out: the campaign
//! (`io::campaign`) collects the results, reads the `eq20` study's summary and writes
//! the files.

use super::eq20::SATURATION_FACTOR;
use super::eq20::{closed_form, separations, PowerLaw};
use super::fits::{eq20_global, power_law, richardson_zaki, segre_saturation, Fit, SetPoint};
use super::prediction::predicted_exponent;
use super::{product, ratio, FitKind, Preset, Study};
use crate::statistics::series::MIN_BLOCKS;
use serde_json::{json, Value};

/// One run of a study as its fits read it.
#[derive(Clone, Debug, PartialEq)]
pub struct PointResult {
    /// Folder name of the run.
    pub label: String,
    /// Series it belongs to (a group, or a set of Eq. 20).
    pub group: String,
    /// `Re_p`.
    pub re_p: f64,
    /// The nominal φ (Eq. 20's fits and functions use it).
    pub phi: f64,
    /// The run's actual φ (random placement rounds the count, FCC to whole cells).
    pub phi_actual: f64,
    /// `L/d_p`.
    pub l_over_dp: f64,
    /// Abscissa in the plots.
    pub x: f64,
    /// `(quantity, (value, standard error))` for each quantity of the study, NaN where the run
    /// has none.
    pub values: Vec<(&'static str, (f64, f64))>,
}

impl PointResult {
    /// `(value, standard error)` of `quantity`, if the study reports it.
    pub fn value(&self, quantity: &str) -> Option<(f64, f64)> {
        self.values.iter().find(|v| v.0 == quantity).map(|v| v.1)
    }
}

/// The `eq20` study's `summary.json`, which [`FitKind::Eq20ClosedForm`] reads.
#[derive(Clone, Debug, PartialEq)]
pub struct Eq20Summary {
    /// Where it lies, as the report names it.
    pub location: String,
    /// Its contents; `None` where it does not exist or is not JSON.
    pub contents: Option<Value>,
}

/// The fits of a study: the report's section and the entries of `fits` in its `summary.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct FitReport {
    /// The markdown section (empty where the study makes no fits).
    pub markdown: String,
    /// A JSON array, an entry per determined fit.
    pub json: Value,
}

/// `x` to `digits` significant digits (the exact value is in `results.csv` and `summary.json`).
pub fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (digits as i32 - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// The standard error a fit weights a point by: none where it is not finite or not positive.
fn weight(stderr: f64) -> Option<f64> {
    (stderr.is_finite() && stderr > 0.0).then_some(stderr)
}

/// The groups of the points with a finite value of `quantity`, in order of appearance, each
/// as its first such point.
fn groups<'p>(points: &'p [PointResult], quantity: &str) -> Vec<&'p PointResult> {
    let mut out: Vec<&PointResult> = Vec::new();
    for p in points {
        let finite = p.value(quantity).is_some_and(|v| v.0.is_finite());
        if finite && !out.iter().any(|g| g.group == p.group) {
            out.push(p);
        }
    }
    out
}

/// `(abscissa, value, standard error)` of `quantity` over the points of `group` that have a
/// finite value and a standard error to weight it by.
fn weighted(
    points: &[PointResult],
    quantity: &str,
    group: &str,
    abscissa: fn(&PointResult) -> f64,
) -> Vec<(f64, f64, f64)> {
    points
        .iter()
        .filter(|p| p.group == group)
        .filter_map(|p| {
            let (v, se) = p.value(quantity).filter(|v| v.0.is_finite())?;
            Some((abscissa(p), v, weight(se)?))
        })
        .collect()
}

/// Parameter `k` of `f` with its standard error.
fn pm(f: &Fit, k: usize) -> String {
    format!("{:.4} ± {:.4}", f.params[k], f.stderr[k])
}

/// The fits of `study` over its `points`, as a markdown section and JSON entries (`eq20`: the
/// `eq20` study's summary, read by [`FitKind::Eq20ClosedForm`] only).
pub fn fit_report(study: &Study, points: &[PointResult], eq20: &Eq20Summary) -> FitReport {
    let mut md = String::new();
    let mut js = Vec::new();
    // results without a standard error (too few window samples) cannot be weighted: left out
    // of the weighted fits (the closed form of Eq. 20 weights nothing)
    let fitted: Vec<&str> = study
        .fits
        .iter()
        .flat_map(|k| match *k {
            FitKind::RichardsonZaki(q) => vec![q],
            FitKind::Eq20ClosedForm => vec![],
            FitKind::Eq20 => vec!["dv_par_over_v_par", "dv_perp_over_v_par"],
        })
        .collect();
    let left_out = points
        .iter()
        .flat_map(|p| &p.values)
        .filter(|(q, (v, se))| fitted.contains(q) && v.is_finite() && weight(*se).is_none())
        .count();
    if left_out > 0 {
        md.push_str(&format!(
            "\n{left_out} result(s) without a standard error (fewer than {MIN_BLOCKS} window samples) are left out of the fits.\n"
        ));
    }
    for kind in &study.fits {
        match *kind {
            FitKind::RichardsonZaki(q) => {
                richardson_zaki_groups(study, points, q, &mut md, &mut js)
            }
            FitKind::Eq20ClosedForm => {
                eq20_closed_form(points, study.preset, eq20, &mut md, &mut js)
            }
            FitKind::Eq20 => {
                let sets = eq20_per_set(points, &mut md, &mut js);
                eq20_all_sets(&sets.par, &sets.perp, &sets.laws, &mut md, &mut js);
            }
        }
    }
    FitReport {
        markdown: md,
        json: Value::Array(js),
    }
}

/// `q = k (1 − φ)^n` per group, with each run's actual φ, beside the exponent the group's
/// readings predict ([`predicted_exponent`]).
fn richardson_zaki_groups(
    study: &Study,
    points: &[PointResult],
    q: &str,
    md: &mut String,
    js: &mut Vec<Value>,
) {
    md.push_str(&format!("\n## Fit: {q} = k (1 - phi)^n\n\nWeighted by the standard errors, with each run's actual phi. The paper's line is n = 4.65. `predicted` is what the group's readings predict for a statistically uniform suspension in steady Stokes settling (verification/README.md, S4 and B1-B4): in the zero-volume-flux frame of these velocities, and relative to the mean fluid velocity (the frame Sec. III describes).\n\n| group | k | n | reduced chi^2 | predicted n | predicted n, mean-fluid frame | readings |\n|---|---|---|---|---|---|---|\n"));
    for first in groups(points, q) {
        let g = &first.group;
        let prediction = study
            .points
            .iter()
            .find(|p| &p.group == g && !p.single)
            .map(|p| predicted_exponent(&p.case));
        let (pred, pred_fluid, readings) = match &prediction {
            Some(p) => (
                match p.unsteady {
                    None => format!("{:.3}", p.zero_volume_flux),
                    Some(_) => "no steady state".to_string(),
                },
                match p.unsteady {
                    None => format!("{:.3}", p.mean_fluid),
                    Some(why) => format!("- ({why})"),
                },
                p.readings.clone(),
            ),
            None => ("-".into(), "-".into(), "-".into()),
        };
        let pred_json = prediction.as_ref().map(|p| {
            json!({"n": p.zero_volume_flux, "n_mean_fluid": p.mean_fluid, "steady": p.unsteady.is_none(), "unsteady_because": p.unsteady, "readings": p.readings})
        });
        match richardson_zaki(&weighted(points, q, g, |p| p.phi_actual)) {
            Ok(f) => {
                md.push_str(&format!(
                    "| {g} | {} | {} | {:.2} | {pred} | {pred_fluid} | {readings} |\n",
                    pm(&f, 0),
                    pm(&f, 1),
                    f.reduced_chi2
                ));
                js.push(json!({"fit": "richardson_zaki", "quantity": q, "group": g, "k": f.params[0], "k_stderr": f.stderr[0], "n": f.params[1], "n_stderr": f.stderr[1], "reduced_chi2": f.reduced_chi2, "predicted": pred_json}));
            }
            Err(e) => md.push_str(&format!(
                "| {g} | - | - | {e} | {pred} | {pred_fluid} | {readings} |\n"
            )),
        }
    }
}

/// What the per-set fits of Eq. (20) hand on to the fit of all sets at once.
struct PerSet {
    /// Every set's parallel amplitudes.
    par: Vec<SetPoint>,
    /// Every set's perpendicular amplitudes.
    perp: Vec<SetPoint>,
    /// The power laws across the sets by name, `None` where not determined.
    laws: Vec<(&'static str, Option<Fit>)>,
}

/// Eq. (20) per set, then `C₁,∥`, `C₂`, `γ_a`, `C₁,⊥` and `C₂,⊥` as `a Re^b φ^c` across the
/// determined sets.
fn eq20_per_set(points: &[PointResult], md: &mut String, js: &mut Vec<Value>) -> PerSet {
    md.push_str("\n## Fit: Eq. (20) per set\n\n`dV/<V_par> = C_1 phi^(1/3) [1 - exp(-x/C_2)]`, x = L/(r_p phi^(-1/3)); C_1,par and C_2 from the parallel amplitude, C_1,perp (with its own C_2) from the perpendicular one; gamma_a = C_1,par/C_1,perp; a set whose parallel or perpendicular fit did not converge, or whose C_2 is not determined, is reported so, with the reason.\n\n| set | Re_p | phi | C_1,par | C_2 | C_1,perp | gamma_a |\n|---|---|---|---|---|---|---|\n");
    let mut c1 = Vec::new();
    let mut c2 = Vec::new();
    let mut ga = Vec::new();
    let (mut c1p, mut c2p) = (Vec::new(), Vec::new());
    // every set's points, for the fit of all sets at once
    let (mut par_all, mut perp_all): (Vec<SetPoint>, Vec<SetPoint>) = (vec![], vec![]);
    for first in groups(points, "dv_par_over_v_par") {
        let (g, re, phi) = (&first.group, first.re_p, first.phi);
        let pts = weighted(points, "dv_par_over_v_par", g, |p| p.x);
        let pp = weighted(points, "dv_perp_over_v_par", g, |p| p.x);
        par_all.extend(pts.iter().map(|p| (re, phi, p.0, p.1, p.2)));
        perp_all.extend(pp.iter().map(|p| (re, phi, p.0, p.1, p.2)));
        let xmax = |v: &[(f64, f64, f64)]| v.iter().fold(0.0f64, |m, p| m.max(p.0));
        match (segre_saturation(phi, &pts), segre_saturation(phi, &pp)) {
            (Ok(a), Ok(b)) => match set_undetermined(&a, &b, xmax(&pts), xmax(&pp)) {
                Some(why) => md.push_str(&format!(
                    "| {g} | {re} | {phi} | undetermined: {why} | - | - | - |\n"
                )),
                None => {
                    let (gam, gam_se) =
                        ratio((a.params[0], a.stderr[0]), (b.params[0], b.stderr[0]));
                    md.push_str(&format!(
                        "| {g} | {re} | {phi} | {} | {} | {} | {gam:.3} ± {gam_se:.3} |\n",
                        pm(&a, 0),
                        pm(&a, 1),
                        pm(&b, 0)
                    ));
                    c1.push((re, phi, a.params[0], a.stderr[0]));
                    c2.push((re, phi, a.params[1], a.stderr[1]));
                    ga.push((re, phi, gam, gam_se));
                    c1p.push((re, phi, b.params[0], b.stderr[0]));
                    c2p.push((re, phi, b.params[1], b.stderr[1]));
                    js.push(json!({"fit": "eq20_set", "group": g, "re_p": re, "phi": phi, "c1_par": a.params[0], "c1_par_stderr": a.stderr[0], "c2": a.params[1], "c2_stderr": a.stderr[1], "c1_perp": b.params[0], "c1_perp_stderr": b.stderr[0], "gamma_a": gam, "gamma_a_stderr": gam_se}));
                }
            },
            (a, b) => md.push_str(&format!(
                "| {g} | {re} | {phi} | {} | - | {} | - |\n",
                a.err().unwrap_or_default(),
                b.err().unwrap_or_default()
            )),
        }
    }
    md.push_str("\n## Fit: a Re_p^b phi^c across the sets\n\n| function | a | b | c | reduced chi^2 |\n|---|---|---|---|---|\n");
    let mut laws = Vec::new();
    for (name, pts) in [
        ("C_1,par", &c1),
        ("C_2", &c2),
        ("gamma_a", &ga),
        ("C_1,perp", &c1p),
        ("C_2,perp", &c2p),
    ] {
        if pts.len() < 4 {
            md.push_str(&format!(
                "| {name} | needs at least 4 determined sets, has {} | | | |\n",
                pts.len()
            ));
            laws.push((name, None));
            continue;
        }
        match power_law(pts) {
            Ok(f) => {
                power_law_row(md, js, "power_law", name, &f);
                laws.push((name, Some(f)));
            }
            Err(e) => {
                md.push_str(&format!("| {name} | {e} | | | |\n"));
                laws.push((name, None));
            }
        }
    }
    PerSet {
        par: par_all,
        perp: perp_all,
        laws,
    }
}

/// Why the per-set Eq. (20) fits of a set's parallel and perpendicular amplitudes (params
/// `[C₁, C₂]`, boxes up to `xmax_par` and `xmax_perp`, the largest each fit saw) do not
/// determine `C₁` and `C₂`, if they do not: a fit that did not converge, or a `C₂` beyond ten
/// times the largest box or unknown to 100% (the amplitudes do not saturate within the sizes
/// run, and `C₁`, `C₂` are not determined separately; reading S5 of `verification/README.md`).
fn set_undetermined(par: &Fit, perp: &Fit, xmax_par: f64, xmax_perp: f64) -> Option<String> {
    let mut why: Vec<String> = [(par, "parallel"), (perp, "perpendicular")]
        .iter()
        .filter(|(f, _)| !f.converged)
        .map(|(f, side)| {
            format!(
                "the {side} fit did not converge (stopped after {} iterations)",
                f.iterations
            )
        })
        .collect();
    let unsaturated = |f: &Fit, xmax: f64| {
        f.params[1] > 10.0 * xmax || f.stderr[1].is_nan() || f.stderr[1] > f.params[1]
    };
    if unsaturated(par, xmax_par) || unsaturated(perp, xmax_perp) {
        why.push(format!(
            "the amplitudes do not saturate up to x = {:.1}",
            xmax_par.max(xmax_perp)
        ));
    }
    (!why.is_empty()).then(|| why.join("; "))
}

/// Why a fit of Eq. (20) to all sets (`f` from [`eq20_global`] through `points`) does not
/// determine its power laws, if it does not: it did not converge, or its `C₂` at some set lies
/// beyond ten times that set's largest box or is unknown to a factor e (the amplitudes do not
/// saturate).
fn global_undetermined(f: &Fit, points: &[SetPoint]) -> Option<String> {
    let mut why = Vec::new();
    if !f.converged {
        why.push(format!(
            "the fit did not converge (stopped after {} iterations)",
            f.iterations
        ));
    }
    // C₂ and σ(ln C₂) at each set against its largest box
    let c2 = PowerLaw {
        params: [f.params[3], f.params[4], f.params[5]],
        stderr: [f.stderr[3], f.stderr[4], f.stderr[5]],
        covariance: Some(block(&f.covariance, 3)),
    };
    let unsaturated = points.iter().find(|p| {
        let xmax = points
            .iter()
            .filter(|q| q.0 == p.0 && q.1 == p.1)
            .fold(0.0f64, |m, q| m.max(q.2));
        let (v, se) = c2.eval(p.0, p.1);
        !(v <= 10.0 * xmax && se <= v)
    });
    if let Some(p) = unsaturated {
        let (v, se) = c2.eval(p.0, p.1);
        why.push(format!(
            "at Re_p = {}, phi = {} the fitted C_2 = {v:.1} ± {se:.1} is not within ten times the largest box (the amplitudes do not saturate)",
            p.0, p.1
        ));
    }
    (!why.is_empty()).then(|| why.join("; "))
}

/// One power law `a Re^b φ^c` (params `[a, b, c]`, covariance of `ln a, b, c`) as a table row
/// and a JSON entry.
fn power_law_row(md: &mut String, js: &mut Vec<Value>, fit: &str, name: &str, f: &Fit) {
    let chi2 = if f.reduced_chi2.is_finite() {
        format!("{:.2}", f.reduced_chi2)
    } else {
        "-".to_string()
    };
    md.push_str(&format!(
        "| {name} | {} | {} | {} | {chi2} |\n",
        pm(f, 0),
        pm(f, 1),
        pm(f, 2)
    ));
    js.push(json!({"fit": fit, "function": name, "a": f.params[0], "a_stderr": f.stderr[0], "b": f.params[1], "b_stderr": f.stderr[1], "c": f.params[2], "c_stderr": f.stderr[2], "covariance_ln_a_b_c": f.covariance}));
}

/// Rows and columns `k..k + 3` of a covariance matrix.
fn block(cov: &[Vec<f64>], k: usize) -> Vec<Vec<f64>> {
    (k..k + 3).map(|i| cov[i][k..k + 3].to_vec()).collect()
}

/// A start for the fit of all sets: the per-set power laws `laws[names]` where both exist,
/// else constant laws through the sets' geometric means (`C₂` from the largest box where no
/// set determined it).
fn global_start(points: &[SetPoint], laws: &[(&str, Option<Fit>)], names: [&str; 2]) -> [f64; 6] {
    let law = |n: &str| laws.iter().find(|l| l.0 == n).and_then(|l| l.1.as_ref());
    if let (Some(a), Some(b)) = (law(names[0]), law(names[1])) {
        return [
            a.params[0],
            a.params[1],
            a.params[2],
            b.params[0],
            b.params[1],
            b.params[2],
        ];
    }
    let xmax = points.iter().fold(1.0f64, |m, p| m.max(p.2));
    let geo = |v: &mut dyn Iterator<Item = f64>| {
        let (sum, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x.ln(), n + 1));
        (n > 0).then(|| (sum / n as f64).exp())
    };
    // C₁ from the amplitudes in the largest boxes, C₂ a third of the largest box
    let c1 = geo(&mut points
        .iter()
        .filter(|p| p.2 >= 0.75 * xmax && p.3 > 0.0)
        .map(|p| p.3 / p.1.cbrt()))
    .unwrap_or(1.0);
    [c1, 0.0, 0.0, xmax / 3.0, 0.0, 0.0]
}

/// The last step of Sec. III E: Eq. (20) with the power laws inside, fitted to all sets at
/// once (started from the per-set power laws `laws`, or from constant laws where fewer than
/// four sets were determined), for the parallel and the perpendicular amplitudes; `γ_a` is the
/// ratio of the two `C₁` laws. A fit that did not converge, or whose `C₂` lies far beyond a
/// set's largest box or is unknown to a factor e, is reported as undetermined, with the reason
/// ([`global_undetermined`]).
fn eq20_all_sets(
    par: &[SetPoint],
    perp: &[SetPoint],
    laws: &[(&str, Option<Fit>)],
    md: &mut String,
    js: &mut Vec<Value>,
) {
    md.push_str("\n## Fit: Eq. (20) with the power laws inside, all sets at once\n\nStarted from the power laws above (or from constant laws where fewer than four sets were determined), `C_1 = a Re_p^b phi^c` and `C_2` likewise inside Eq. (20) are fitted to every set's amplitudes together, which is where the iteration of Sec. III E ends (functions that fit all sets); gamma_a = C_1,par/C_1,perp is the ratio of the two C_1 laws. Standard errors of predictions use the full covariance of (ln a, b, c). Figs. 12 and 7 (`sedlbm reproduce fig12`, `fig7`) compare their runs with these.\n\n| function | a | b | c | reduced chi^2 |\n|---|---|---|---|---|\n");
    let mut global = |points: &[SetPoint], names: [&str; 2]| -> Option<Fit> {
        if points.len() <= 6 {
            md.push_str(&format!(
                "| {} | {} points cannot fit 6 parameters | | | |\n",
                names[0],
                points.len()
            ));
            return None;
        }
        let f = match eq20_global(points, global_start(points, laws, names)) {
            Ok(f) => f,
            Err(e) => {
                md.push_str(&format!("| {} | {e} | | | |\n", names[0]));
                return None;
            }
        };
        if let Some(why) = global_undetermined(&f, points) {
            md.push_str(&format!("| {} | undetermined: {why} | | | |\n", names[0]));
            return None;
        }
        for (k, name) in names.iter().enumerate() {
            let part = Fit {
                params: f.params[3 * k..3 * k + 3].to_vec(),
                stderr: f.stderr[3 * k..3 * k + 3].to_vec(),
                reduced_chi2: f.reduced_chi2,
                covariance: block(&f.covariance, 3 * k),
                converged: f.converged,
                iterations: f.iterations,
            };
            power_law_row(md, js, "eq20_global", name, &part);
        }
        Some(f)
    };
    let p = global(par, ["C_1,par", "C_2"]);
    let q = global(perp, ["C_1,perp", "C_2,perp"]);
    if let (Some(p), Some(q)) = (p, q) {
        // ln γ_a = ln C₁,∥ − ln C₁,⊥: the covariances of the two fits add. Both fits use the
        // same runs (ΔV_∥ and ΔV_⊥ share ⟨V_∥⟩ and the swirls), so their errors are positively
        // correlated and the sum overstates the error of the difference: a conservative bound
        // (reading S5)
        let a = p.params[0] / q.params[0];
        let (cp, cq) = (block(&p.covariance, 0), block(&q.covariance, 0));
        let covariance: Vec<Vec<f64>> = (0..3)
            .map(|i| (0..3).map(|j| cp[i][j] + cq[i][j]).collect())
            .collect();
        let gamma = Fit {
            params: vec![a, p.params[1] - q.params[1], p.params[2] - q.params[2]],
            stderr: vec![
                a * covariance[0][0].sqrt(),
                covariance[1][1].sqrt(),
                covariance[2][2].sqrt(),
            ],
            reduced_chi2: f64::NAN,
            covariance,
            // derived from the two fits, both converged (else undetermined above)
            converged: p.converged && q.converged,
            iterations: 0,
        };
        power_law_row(md, js, "eq20_global", "gamma_a", &gamma);
    }
}

/// Figs. 12 and 7 (reading S6): the functions fitted by the `eq20` study (its summary,
/// `eq20`) against each run's amplitudes, each box against `L_s`.
fn eq20_closed_form(
    points: &[PointResult],
    preset: Preset,
    eq20: &Eq20Summary,
    md: &mut String,
    js: &mut Vec<Value>,
) {
    md.push_str(&format!("\n## Eq. (20) with the fitted functions\n\nSaturated amplitude `C_1,par(Re_p, phi) phi^(1/3)` (Eq. 20 with L >> L_s) against dV_par/<V_par> and against gamma_a(Re_p, phi) dV_perp/<V_par>; L_s = {SATURATION_FACTOR} C_2 interparticle separations. Standard errors propagate the power laws' parameter covariances; phi is each run's nominal value, as in eq20's fits.\n\n"));
    let path = &eq20.location;
    let Some(summary) = &eq20.contents else {
        md.push_str(&format!("Not available: {path} does not exist; run `sedlbm reproduce eq20` with the same preset and `--out` first.\n"));
        return;
    };
    if summary["preset"] != preset.name() {
        md.push_str(&format!(
            "Not available: the eq20 study in {path} ran with preset {}, this one with {}.\n",
            summary["preset"],
            preset.name()
        ));
        return;
    }
    let fits = &summary["fits"];
    let Some((laws, kind)) = PowerLaw::all_from_fits(fits, &["C_1,par", "gamma_a", "C_2"]) else {
        md.push_str(&format!("Not available: the eq20 fit in {path} left C_1,par, gamma_a or C_2 undetermined (see its report.md: the amplitudes of its runs must saturate within their box sizes).\n"));
        return;
    };
    let [c1, gamma, c2] = [&laws[0], &laws[1], &laws[2]];
    md.push_str(&format!(
        "The functions are eq20's {} fits.\n\n",
        if kind == "eq20_global" {
            "all-sets (`eq20_global`)"
        } else {
            "per-set power-law (`power_law`)"
        }
    ));
    md.push_str("| run | Re_p | phi_p | L / separation | L_s / separation | dV_par/<V_par> | C_1,par phi^(1/3) | ratio | gamma_a | gamma_a dV_perp/<V_par> | ratio |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in points {
        let (Some(par), Some(perp)) = (r.value("dv_par_over_v_par"), r.value("dv_perp_over_v_par"))
        else {
            continue;
        };
        if !(par.0.is_finite() && perp.0.is_finite()) {
            continue; // the run has no amplitudes
        }
        let label = &r.label;
        let cf = closed_form(c1, gamma, c2, r.re_p, r.phi);
        let x = separations(r.l_over_dp, r.phi);
        let scaled = product(cf.gamma_a, perp);
        let size = if x < cf.saturation_x {
            " (box below L_s)"
        } else {
            ""
        };
        md.push_str(&format!(
            "| {label} | {} | {} | {x:.1}{size} | {:.1} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:.3} | {:.3} ± {:.3} | {:.4} ± {:.4} | {:.3} |\n",
            r.re_p, significant(r.phi_actual, 4), cf.saturation_x, par.0, par.1,
            cf.saturated_par.0, cf.saturated_par.1, par.0 / cf.saturated_par.0,
            cf.gamma_a.0, cf.gamma_a.1, scaled.0, scaled.1, scaled.0 / cf.saturated_par.0
        ));
        js.push(
            json!({"fit": "eq20_closed_form", "run": label, "re_p": r.re_p, "phi": r.phi, "phi_actual": r.phi_actual,
            "separations": x, "saturation_separations": cf.saturation_x,
            "dv_par_over_v_par": par.0, "dv_par_over_v_par_stderr": par.1,
            "saturated_par": cf.saturated_par.0, "saturated_par_stderr": cf.saturated_par.1,
            "gamma_a": cf.gamma_a.0, "gamma_a_stderr": cf.gamma_a.1,
            "scaled_dv_perp_over_v_par": scaled.0, "scaled_dv_perp_over_v_par_stderr": scaled.1}),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits() {
        assert_eq!(significant(0.001000155473701438, 4), "0.001000");
        assert_eq!(significant(0.0987654, 4), "0.09877");
        assert_eq!(significant(12.345, 3), "12.3");
        assert_eq!(significant(0.0, 4), "0");
    }

    /// Fig. 12's section: absent without an eq20 summary; with one, each run's amplitudes
    /// against the saturated form and the γ_a-scaled perpendicular amplitude.
    #[test]
    fn eq20_functions_against_amplitudes() {
        let points = [PointResult {
            label: "r".into(),
            group: "g".into(),
            re_p: 0.05,
            phi: 0.01,
            phi_actual: 0.01,
            l_over_dp: 32.0,
            x: 0.01,
            values: vec![
                ("dv_par_over_v_par", (0.5, 0.01)),
                ("dv_perp_over_v_par", (0.2, 0.01)),
            ],
        }];
        let section = |contents: Option<Value>| {
            let eq20 = Eq20Summary {
                location: "out/eq20/summary.json".into(),
                contents,
            };
            let (mut md, mut js) = (String::new(), Vec::new());
            eq20_closed_form(&points, Preset::Quick, &eq20, &mut md, &mut js);
            (md, js)
        };
        let (md, js) = section(None);
        assert!(md.contains("Not available") && js.is_empty(), "{md}");
        let law = |f: &str, a: f64| json!({"fit": "power_law", "function": f, "a": a, "a_stderr": 0.0, "b": 0.0, "b_stderr": 0.0, "c": 0.0, "c_stderr": 0.0});
        let summary = json!({"preset": "paper", "fits": [law("C_1,par", 2.0)]});
        let (md, js) = section(Some(summary));
        assert!(md.contains("ran with preset") && js.is_empty(), "{md}");
        let summary = json!({"preset": "quick", "fits": [law("C_1,par", 2.0), law("gamma_a", 2.5), law("C_2", 10.0)]});
        let (md, js) = section(Some(summary));
        assert_eq!(js.len(), 1, "{md}");
        let e = &js[0];
        let sat = 2.0 * 0.01f64.cbrt();
        assert!((e["saturated_par"].as_f64().unwrap() - sat).abs() < 1e-15);
        assert!((e["scaled_dv_perp_over_v_par"].as_f64().unwrap() - 0.5).abs() < 1e-15);
        // σ(γ p) = γ σ_p when γ is exact
        assert!((e["scaled_dv_perp_over_v_par_stderr"].as_f64().unwrap() - 0.025).abs() < 1e-15);
        assert_eq!(e["saturation_separations"], 25.0);
        // L/d_p = 32 at φ = 0.01 is 13.8 separations, below L_s = 25
        assert!(md.contains("(box below L_s)"), "{md}");
    }

    /// The eq20 study's fits on amplitudes made from known power laws (noise-free, with the
    /// paper preset's 28 points): the per-set fits, the power laws through them and the fit of
    /// all sets at once recover the laws, and γ_a is their ratio.
    #[test]
    fn eq20_fits_recover_known_power_laws() {
        let s = crate::studies::study("eq20", Preset::Paper).unwrap();
        let par = |re: f64, phi: f64| [2.5 * re.powf(-0.2) * phi.powf(0.05), 40.0 * re.powf(-0.3)];
        let perp = |re: f64, phi: f64| [0.8 * re.powf(-0.1) * phi.powf(0.02), 30.0 * re.powf(-0.3)];
        let amp = |c: [f64; 2], phi: f64, x: f64| c[0] * phi.cbrt() * (1.0 - (-x / c[1]).exp());
        let points: Vec<PointResult> = s
            .points
            .iter()
            .map(|p| {
                let (re, phi) = (p.case.physics.re_p, p.case.physics.phi);
                let values = [
                    ("dv_par_over_v_par", par(re, phi)),
                    ("dv_perp_over_v_par", perp(re, phi)),
                ]
                .map(|(q, c)| {
                    let value = amp(c, phi, p.x);
                    (q, (value, 1e-4 * value))
                });
                PointResult {
                    label: p.label.clone(),
                    group: p.group.clone(),
                    re_p: re,
                    phi,
                    phi_actual: phi,
                    l_over_dp: p.case.physics.l_over_dp,
                    x: p.x,
                    values: values.to_vec(),
                }
            })
            .collect();
        let eq20 = Eq20Summary {
            location: "/nonexistent/eq20/summary.json".into(),
            contents: None,
        };
        let FitReport {
            markdown: md,
            json: js,
        } = fit_report(&s, &points, &eq20);
        let global = |name: &str| {
            js.as_array()
                .unwrap()
                .iter()
                .find(|f| f["fit"] == "eq20_global" && f["function"] == name)
                .cloned()
                .unwrap_or_else(|| panic!("{name}: {md}"))
        };
        let close = |f: &Value, want: [f64; 3]| {
            for (k, w) in ["a", "b", "c"].iter().zip(want) {
                let got = f[*k].as_f64().unwrap();
                assert!(
                    (got - w).abs() < 1e-6 * w.abs().max(1.0),
                    "{k}: {got} vs {w}\n{md}"
                );
            }
        };
        close(&global("C_1,par"), [2.5, -0.2, 0.05]);
        close(&global("C_2"), [40.0, -0.3, 0.0]);
        close(&global("C_1,perp"), [0.8, -0.1, 0.02]);
        close(&global("gamma_a"), [2.5 / 0.8, -0.1, 0.03]);
        // without per-set power laws (fewer than four determined sets) the fit of all sets
        // starts from constant laws and still finds them
        let sets = |q: &str| -> Vec<SetPoint> {
            points
                .iter()
                .map(|p| {
                    let (value, stderr) = p.value(q).unwrap();
                    (p.re_p, p.phi, p.x, value, stderr)
                })
                .collect()
        };
        let (mut md, mut js) = (String::new(), Vec::new());
        eq20_all_sets(
            &sets("dv_par_over_v_par"),
            &sets("dv_perp_over_v_par"),
            &[],
            &mut md,
            &mut js,
        );
        let found = |name: &str| {
            js.iter()
                .find(|f| f["function"] == name)
                .cloned()
                .unwrap_or_else(|| panic!("{name}: {md}"))
        };
        close(&found("C_1,par"), [2.5, -0.2, 0.05]);
        close(&found("C_2,perp"), [30.0, -0.3, 0.0]);
    }

    /// A fit that did not converge is undetermined, with the reason, per set and for all sets
    /// at once; the same fit converged is not.
    #[test]
    fn non_converged_fits_are_undetermined() {
        let phi: f64 = 0.005;
        let a = segre_saturation(phi, &crate::studies::fits::saturating_set(phi)).unwrap();
        assert!(a.converged, "{a:?}");
        assert_eq!(set_undetermined(&a, &a, 120.0, 120.0), None);
        let stuck = Fit {
            converged: false,
            iterations: 500,
            ..a.clone()
        };
        let why = set_undetermined(&a, &stuck, 120.0, 120.0).unwrap();
        assert_eq!(
            why,
            "the perpendicular fit did not converge (stopped after 500 iterations)"
        );
        let why = set_undetermined(&stuck, &a, 3.0, 3.0).unwrap();
        assert!(
            why.starts_with("the parallel fit did not converge")
                && why.ends_with("the amplitudes do not saturate up to x = 3.0"),
            "{why}"
        );
        let mut points: Vec<SetPoint> = Vec::new();
        for (re, phi) in [(0.05, 0.01), (0.33, 0.01), (0.33, 0.005), (0.33, 0.001)] {
            let (c1, c2) = (2.5 * f64::powf(re, -0.2), 30.0 * f64::powf(re, -0.4));
            for x in [17.0, 34.0, 52.0, 69.0, 86.0, 103.0, 120.0] {
                let y = c1 * f64::cbrt(phi) * (1.0 - f64::exp(-x / c2));
                points.push((re, phi, x, y, 1e-3));
            }
        }
        let f = eq20_global(&points, [2.0, 0.0, 0.0, 20.0, 0.0, 0.0]).unwrap();
        assert!(f.converged, "{f:?}");
        assert_eq!(global_undetermined(&f, &points), None);
        let stuck = Fit {
            converged: false,
            iterations: 37,
            ..f
        };
        assert_eq!(
            global_undetermined(&stuck, &points).as_deref(),
            Some("the fit did not converge (stopped after 37 iterations)")
        );
        // converged, but C₂ beyond ten times the largest box (120) at every set
        let mut far = stuck.clone();
        far.converged = true;
        far.params[3] *= 100.0;
        let why = global_undetermined(&far, &points).unwrap();
        assert!(
            why.starts_with("at Re_p = 0.05, phi = 0.01 the fitted C_2 = ")
                && why.ends_with(
                    "is not within ten times the largest box (the amplitudes do not saturate)"
                ),
            "{why}"
        );
    }

    /// A converged per-set fit whose C₂ is unknown to more than itself (or has no standard
    /// error), or lies beyond ten times the largest box, does not determine the saturation.
    #[test]
    fn unsaturated_set_fits_are_undetermined() {
        let phi: f64 = 0.005;
        let a = segre_saturation(phi, &crate::studies::fits::saturating_set(phi)).unwrap();
        let unsaturated = Some("the amplitudes do not saturate up to x = 120.0".to_string());
        for change in [
            |f: &mut Fit| f.stderr[1] = 1.01 * f.params[1],
            |f: &mut Fit| f.stderr[1] = f64::NAN,
            |f: &mut Fit| f.params[1] = 1201.0,
        ] {
            let mut b = a.clone();
            change(&mut b);
            assert!(b.converged);
            assert_eq!(set_undetermined(&a, &b, 120.0, 120.0), unsaturated, "{b:?}");
            assert_eq!(set_undetermined(&b, &a, 120.0, 120.0), unsaturated, "{b:?}");
        }
        // at the bounds themselves the fit still determines it
        let mut edge = a.clone();
        (edge.params[1], edge.stderr[1]) = (1200.0, 1200.0);
        assert_eq!(set_undetermined(&edge, &a, 120.0, 120.0), None);
        // each side against the boxes its own fit saw
        assert!(a.params[1] > 10.0, "{a:?}");
        assert_eq!(set_undetermined(&a, &a, 120.0, 1.0), unsaturated);
        assert_eq!(set_undetermined(&a, &a, 1.0, 120.0), unsaturated);
    }
}
