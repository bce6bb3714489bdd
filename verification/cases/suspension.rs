//! `suspension/*`: settling statistics of whole suspensions against the paper's statements and
//! against the exponent the implemented equations predict (issue #5, items 3 and 4). They are
//! the statistics of `sedlbm reproduce` campaigns, computed by the same code, on the fast path
//! (the default of every case; `kernels/*` proves it equal to the reference).
//!
//! * `suspension/fcc/{gravity}/{compensation}/vf={on|off}/n` (quick suite): the
//!   Richardson–Zaki-like fit `V/V_t = k (1 − φ)^n` over the ordered (FCC) suspensions of
//!   `fig13 --preset quick` (φ = 0.005, 0.02, 0.05, with and without the volume-fraction
//!   terms), once per reading of F_S's gravity term and compensation (issue #18), against the
//!   n those readings predict (`verification/README.md`, S4 and B1–B4), within 0.1: the
//!   precision the issue asks for, a tenth of the distance between the two buoyancy readings.
//!   `.../n_stderr`: the fit's standard error, at most 0.1. `.../n_on_minus_off`: what the
//!   volume-fraction terms add to n (Fig. 13's question), against S4's prediction 0 within
//!   three standard errors of the difference with the exact compensation, reported otherwise.
//! * `suspension/rz/re={Re}/phi={φ}` (full suite): ⟨V_par⟩ over the single-particle velocity
//!   V_1 (S3) in the paper-size runs of `fig5 --preset paper`, within 1% of `(1 − φ)^4.65`,
//!   as the paper reports for Fig. 5. S4 predicts `(1 − φ)^4.65` with the default readings
//!   (`(1 − φ)^3.65` with Eq. B5 as printed, 1.0% above it at φ = 0.01); `.../s4` checks the
//!   prediction within three standard errors of the point.
//! * `suspension/segre/phi={φ}/{par|perp}` (full suite): ΔV_par/⟨V_par⟩ and ΔV_perp/⟨V_par⟩ at
//!   Re_p = 0.05 in the same runs within 20% of `3φ^{1/3}` and `φ^{1/3}` (Fig. 6a), and
//!   `.../anisotropy/{lower|upper}`: their ratio between 2 and 4.
//!
//! The full-suite runs are the paper's (L/d_p = 200, 1000 steps per τ_s, 5000 τ_s averaged over
//! the last 2500): about 25 h each on this 2-core machine. They run as a campaign in the
//! folder set by `sedlbm verify --runs DIR` ([`set_runs_folder`]), so an interrupted
//! verification resumes them from their checkpoints and never recomputes a finished run; the
//! runs of `sedlbm reproduce fig5 --preset paper --out DIR` (made on a cluster, say) are the
//! same runs and count.

use crate::cases::settings::Setting;
use crate::io::campaign::{reproduce, StudyOutcome};
use crate::studies::prediction::{predicted_exponent, ExponentPrediction};
use crate::studies::{study, Preset, Study};
use crate::verification::{Case, Row, Suite};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

/// The kernel label of the rows (the campaigns run on the case files' default kernel).
const KERNEL: &str = "fast";
/// `Re_p` of the Richardson–Zaki checks.
const RZ_RE: [f64; 2] = [0.05, 0.33];
/// `φ` of the Fig. 5 and Fig. 6a checks.
const PHIS: [f64; 3] = [0.001, 0.005, 0.01];
/// The exponent S4 predicts for fig5's paper runs (their readings; 4.65 with the defaults).
fn predicted_n() -> f64 {
    study("fig5", Preset::Paper).map_or(f64::NAN, |s| {
        predicted_exponent(&s.points[0].case).zero_volume_flux
    })
}
/// Richardson–Zaki's exponent as the paper uses it.
const RZ_N: f64 = 4.65;

/// Where the long runs of the full suite live, and how they run.
#[derive(Clone)]
pub struct RunsFolder {
    /// The campaign folder (`DIR/fig5/runs/...`).
    pub path: PathBuf,
    /// Runs at a time.
    pub jobs: usize,
    /// The preset of the runs: `paper` (1000 steps per τ_s) or `converged` (issue #15).
    pub preset: Preset,
    /// Polled between steps: `Some(signal)` stops the runs after a checkpoint.
    pub stop: Arc<dyn Fn() -> Option<i32> + Send + Sync>,
}

static RUNS: OnceLock<RunsFolder> = OnceLock::new();

/// Sets the runs folder of the full suite (once per process; `sedlbm verify --runs`).
pub fn set_runs_folder(folder: RunsFolder) {
    let _ = RUNS.set(folder);
}

fn runs_folder() -> RunsFolder {
    RUNS.get().cloned().unwrap_or(RunsFolder {
        path: PathBuf::from("sedlbm-full-suite-runs"),
        jobs: 1,
        preset: Preset::Paper,
        stop: Arc::new(|| None),
    })
}

/// Runs `name` at `preset` as a campaign in `out` and returns its `summary.json`, or why not.
fn campaign(
    name: &str,
    preset: Preset,
    out: &Path,
    jobs: usize,
    stop: &(dyn Fn() -> Option<i32> + Sync),
) -> Result<Value, String> {
    campaign_of(&study(name, preset)?, out, jobs, stop)
}

/// Runs the study `s` as a campaign in `out` and returns its `summary.json`, or why not.
fn campaign_of(
    s: &Study,
    out: &Path,
    jobs: usize,
    stop: &(dyn Fn() -> Option<i32> + Sync),
) -> Result<Value, String> {
    if let Some(signal) = stop() {
        return Err(format!("interrupted by signal {signal} before it started"));
    }
    let name = s.name;
    let log = |line: &str| eprintln!("{line}");
    match reproduce(s, out, jobs, stop, &log)? {
        StudyOutcome::Completed { .. } => {}
        StudyOutcome::Interrupted { signal } => {
            return Err(format!("interrupted by signal {signal}; the runs resume"))
        }
    }
    let path = out.join(name).join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// The value of `quantity` at the point with `re_p` and nominal `phi` (NaN if absent).
fn point_value(summary: &Value, quantity: &str, re: f64, phi: f64) -> f64 {
    point_estimate(summary, quantity, re, phi).0
}

/// The point of `quantity` at `(re, φ)` in a campaign summary.
fn find_point<'a>(summary: &'a Value, quantity: &str, re: f64, phi: f64) -> Option<&'a Value> {
    summary["points"]
        .as_array()
        .into_iter()
        .flatten()
        .find(|p| {
            p["quantity"] == quantity
                && p["re_p"].as_f64() == Some(re)
                && p["phi"].as_f64() == Some(phi)
        })
}

/// `(value, standard error)` of `quantity` at `(re, φ)` in a campaign summary (NaN if absent).
fn point_estimate(summary: &Value, quantity: &str, re: f64, phi: f64) -> (f64, f64) {
    let point = find_point(summary, quantity, re, phi);
    let field = |name: &str| point.and_then(|p| p[name].as_f64()).unwrap_or(f64::NAN);
    (field("value"), field("stderr"))
}

/// Whether that point's standard error comes from a plateau of its block averages (reading
/// S2; a summary without the flag, written before it existed, does not say so and counts as
/// not converged).
fn stderr_converged(summary: &Value, quantity: &str, re: f64, phi: f64) -> bool {
    find_point(summary, quantity, re, phi)
        .and_then(|p| p["stderr_converged"].as_bool())
        .unwrap_or(false)
}

/// The Richardson–Zaki fit `(n, n_stderr)` of `V_par/V_t` in group `group` (NaN if absent).
fn fitted_n(summary: &Value, group: &str) -> (f64, f64) {
    summary["fits"]
        .as_array()
        .into_iter()
        .flatten()
        .find(|f| {
            f["fit"] == "richardson_zaki" && f["group"] == group && f["quantity"] == "v_par_over_vt"
        })
        .map_or((f64::NAN, f64::NAN), |f| {
            (
                f["n"].as_f64().unwrap_or(f64::NAN),
                f["n_stderr"].as_f64().unwrap_or(f64::NAN),
            )
        })
}

/// The rows `rows(summary)` of a finished campaign, or NaN rows with `ids` (a NaN never
/// passes) and the reason on stderr when it did not finish.
fn rows_of(
    summary: Result<&Value, &String>,
    what: &str,
    ids: &[String],
    rows: fn(&Value) -> Vec<Row>,
) -> Vec<Row> {
    match summary {
        Ok(summary) => rows(summary),
        Err(e) => {
            eprintln!("suspension/{what}: the campaign did not finish: {e}");
            ids.iter()
                .map(|id| {
                    Row::at_least(id.clone(), "campaign did not finish", f64::NAN, 0.0)
                        .with_kernel(KERNEL)
                })
                .collect()
        }
    }
}

/// One set of readings the FCC exponent rows run (`fig13 --preset quick` with these
/// `--set` values), and the groups of fig13 (`vf=on`, `vf=off`) it needs.
struct FccVariant {
    /// `physics.closures.stress_gradient_gravity`.
    gravity: &'static str,
    /// `physics.compensation`.
    compensation: &'static str,
    /// The fig13 groups it runs.
    groups: &'static [&'static str],
}

/// Every reading of F_S's gravity term with the compensations that have a steady state with
/// the volume-fraction terms on (`total_momentum`, `paper`) and, for the default reading, all
/// three compensations both ways (the combinations without a steady state are reported).
const FCC_VARIANTS: &[FccVariant] = &[
    FccVariant {
        gravity: "dropped",
        compensation: "total_momentum",
        groups: &["vf=on", "vf=off"],
    },
    FccVariant {
        gravity: "dropped",
        compensation: "weight",
        groups: &["vf=on", "vf=off"],
    },
    FccVariant {
        gravity: "dropped",
        compensation: "paper",
        groups: &["vf=on", "vf=off"],
    },
    FccVariant {
        gravity: "domain_average",
        compensation: "total_momentum",
        groups: &["vf=on", "vf=off"],
    },
    FccVariant {
        gravity: "domain_average",
        compensation: "paper",
        groups: &["vf=on"],
    },
    FccVariant {
        gravity: "local",
        compensation: "total_momentum",
        groups: &["vf=on", "vf=off"],
    },
    FccVariant {
        gravity: "local",
        compensation: "paper",
        groups: &["vf=on"],
    },
];

impl FccVariant {
    fn id(&self) -> String {
        format!("suspension/fcc/{}/{}", self.gravity, self.compensation)
    }

    /// The fig13 quick study with this variant's readings, restricted to its groups.
    fn study(&self) -> Result<Study, String> {
        let settings = [
            format!("physics.closures.stress_gradient_gravity={}", self.gravity),
            format!("physics.compensation={}", self.compensation),
        ]
        .iter()
        .map(|t| Setting::parse(t))
        .collect::<Result<Vec<_>, _>>()?;
        let mut s = study("fig13", Preset::Quick)?.with_settings(&settings)?;
        s.points.retain(|p| self.groups.contains(&p.group.as_str()));
        Ok(s)
    }

    fn ids(&self) -> Vec<String> {
        let mut ids: Vec<String> = self
            .groups
            .iter()
            .flat_map(|g| {
                [
                    format!("{}/{g}/n", self.id()),
                    format!("{}/{g}/n_stderr", self.id()),
                ]
            })
            .collect();
        if self.groups.len() == 2 {
            ids.push(format!("{}/n_on_minus_off", self.id()));
        }
        ids
    }
}

fn fcc_ids() -> Vec<String> {
    FCC_VARIANTS.iter().flat_map(FccVariant::ids).collect()
}

/// The FCC exponent rows of one variant from its fig13 summary (`study` gives the readings).
/// Each group's n is checked against what its readings predict (S4 and B1–B4) within 0.1 —
/// the precision the issue asks for, a tenth of the distance between the two buoyancy
/// readings — where they predict a steady state, and reported where they do not (the box
/// then accelerates as a whole). `n_on_minus_off`: what the volume-fraction terms add to n
/// (Fig. 13's question); with the exact total-momentum compensation S4 predicts 0 (they change
/// how the fluid carries the reaction, not the slip; with particles on a lattice f^φ = 0),
/// checked within three standard errors of the difference (the fits are of independent runs);
/// reported for the other compensations.
fn fcc_rows(variant: &FccVariant, s: &Study, summary: &Value) -> Vec<Row> {
    let mut rows = Vec::new();
    let mut fits = Vec::new();
    for g in variant.groups {
        let (n, se) = fitted_n(summary, g);
        let prediction = s
            .points
            .iter()
            .find(|p| p.group == *g)
            .map(|p| predicted_exponent(&p.case));
        let id = format!("{}/{g}/n", variant.id());
        rows.push(match prediction {
            Some(ExponentPrediction {
                zero_volume_flux,
                unsteady: None,
                ..
            }) => Row::within(
                id,
                "RZ exponent n, FCC (pred. S4)",
                n,
                zero_volume_flux,
                0.1,
            ),
            // no steady state: the steady prediction is only a reference
            Some(p) => Row::report(
                id,
                "RZ exponent n, FCC (no steady state)",
                n,
                p.zero_volume_flux,
            ),
            None => Row::at_least(id, "RZ exponent n, FCC: no run", f64::NAN, 0.0),
        });
        rows.push(Row::at_most(
            format!("{}/{g}/n_stderr", variant.id()),
            "standard error of n",
            se,
            0.1,
        ));
        fits.push((n, se));
    }
    if let [(on, se_on), (off, se_off)] = fits[..] {
        let id = format!("{}/n_on_minus_off", variant.id());
        rows.push(if variant.compensation == "total_momentum" {
            Row::within(
                id,
                "n(vf on) - n(vf off), FCC (pred. S4: 0, tol 3 sigma)",
                on - off,
                0.0,
                3.0 * se_on.hypot(se_off),
            )
        } else {
            Row::report(id, "n(vf on) - n(vf off), FCC", on - off, 0.0)
        });
    }
    rows.into_iter().map(|r| r.with_kernel(KERNEL)).collect()
}

fn rz_ids() -> Vec<String> {
    ["", "/s4"]
        .iter()
        .flat_map(|suffix| {
            RZ_RE.iter().flat_map(move |re| {
                PHIS.map(|phi| format!("suspension/rz/re={re}/phi={phi}{suffix}"))
            })
        })
        .collect()
}

/// The Richardson–Zaki rows from a fig5 summary: ⟨V_par⟩/V_1 within 1% of `(1 − φ)^4.65`, as
/// the paper states for Fig. 5; and (`.../s4`) against S4's `(1 − φ)^n` (n = 4.65 with the
/// default readings) within three of
/// the point's standard errors (V_1's included, S3). The two buoyancy readings' lines lie
/// 1.0% apart at φ = 0.01, so the paper's 1% cannot tell them apart; the standard error of a
/// paper-size run can.
pub fn rz_rows(summary: &Value) -> Vec<Row> {
    let paper = RZ_RE.iter().flat_map(|&re| {
        PHIS.map(|phi| {
            let expected = (1.0 - phi).powf(RZ_N);
            Row::within(
                format!("suspension/rz/re={re}/phi={phi}"),
                "<V_par>/V_1 vs (1-phi)^4.65",
                point_value(summary, "v_par_over_v1", re, phi),
                expected,
                0.01 * expected,
            )
        })
    });
    let n = predicted_n();
    let s4 = RZ_RE.iter().flat_map(|&re| {
        PHIS.map(|phi| {
            let (value, stderr) = point_estimate(summary, "v_par_over_v1", re, phi);
            // a standard error without a plateau of the block averages is only a lower bound:
            // no significance test can rest on it
            let stderr = if stderr_converged(summary, "v_par_over_v1", re, phi) {
                stderr
            } else {
                f64::NAN
            };
            Row::within(
                format!("suspension/rz/re={re}/phi={phi}/s4"),
                "<V_par>/V_1 vs (1-phi)^n, n of S4 (tol 3 sigma)",
                value,
                (1.0 - phi).powf(n),
                3.0 * stderr,
            )
        })
    });
    paper.chain(s4).map(|r| r.with_kernel(KERNEL)).collect()
}

fn segre_ids() -> Vec<String> {
    PHIS.iter()
        .flat_map(|phi| {
            ["par", "perp", "anisotropy/lower", "anisotropy/upper"]
                .map(|q| format!("suspension/segre/phi={phi}/{q}"))
        })
        .collect()
}

/// The Segre-scaling rows (Re_p = 0.05) from a fig6 summary.
pub fn segre_rows(summary: &Value) -> Vec<Row> {
    let re = 0.05;
    PHIS.iter()
        .flat_map(|&phi| {
            let id = format!("suspension/segre/phi={phi}");
            let par = point_value(summary, "dv_par_over_v_par", re, phi);
            let perp = point_value(summary, "dv_perp_over_v_par", re, phi);
            let cube = phi.cbrt();
            [
                Row::within(
                    format!("{id}/par"),
                    "dV_par/<V_par> vs 3 phi^(1/3)",
                    par,
                    3.0 * cube,
                    0.2 * 3.0 * cube,
                ),
                Row::within(
                    format!("{id}/perp"),
                    "dV_perp/<V_par> vs phi^(1/3)",
                    perp,
                    cube,
                    0.2 * cube,
                ),
                Row::at_least(
                    format!("{id}/anisotropy/lower"),
                    "dV_par/dV_perp",
                    par / perp,
                    2.0,
                ),
                Row::at_most(
                    format!("{id}/anisotropy/upper"),
                    "dV_par/dV_perp",
                    par / perp,
                    4.0,
                ),
            ]
            .map(|r| r.with_kernel(KERNEL))
        })
        .collect()
}

/// The cases.
pub fn cases() -> Vec<Case> {
    vec![
        Case::new("suspension/fcc", fcc_ids(), Suite::Quick, |_| {
            // the campaigns run once per process (on the fast path whatever `--kernel` says)
            static ROWS: OnceLock<Vec<Row>> = OnceLock::new();
            ROWS.get_or_init(|| {
                let out =
                    std::env::temp_dir().join(format!("sedlbm-verify-fcc-{}", std::process::id()));
                let _ = std::fs::remove_dir_all(&out);
                let stop = runs_folder().stop;
                let rows = FCC_VARIANTS
                    .iter()
                    .flat_map(|v| {
                        let dir = out.join(format!("{}_{}", v.gravity, v.compensation));
                        let run = v.study().and_then(|s| {
                            campaign_of(&s, &dir, 2, &*stop).map(|summary| (s, summary))
                        });
                        match run {
                            Ok((s, summary)) => fcc_rows(v, &s, &summary),
                            Err(e) => rows_of(Err(&e), "fcc", &v.ids(), |_| Vec::new()),
                        }
                    })
                    .collect();
                let _ = std::fs::remove_dir_all(&out);
                rows
            })
            .clone()
        }),
        Case::new("suspension/rz", rz_ids(), Suite::Full, |_| {
            let f = runs_folder();
            let summary = campaign("fig5", f.preset, &f.path, f.jobs, &*f.stop);
            rows_of(summary.as_ref(), "rz", &rz_ids(), rz_rows)
        }),
        Case::new("suspension/segre", segre_ids(), Suite::Full, |_| {
            let f = runs_folder();
            let summary = campaign("fig6", f.preset, &f.path, f.jobs, &*f.stop);
            rows_of(summary.as_ref(), "segre", &segre_ids(), segre_rows)
        }),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verification::Check;

    /// The rows read the right points of a summary: a fig5/fig6-shaped summary with the
    /// predicted values passes, one with the wrong exponent fails where it should.
    #[test]
    fn rows_read_their_points() {
        let mut points = Vec::new();
        for re in RZ_RE {
            for phi in PHIS {
                let c = phi.cbrt();
                for (q, v) in [
                    ("v_par_over_v1", (1.0 - phi).powf(4.2)),
                    ("dv_par_over_v_par", 2.5 * c),
                    ("dv_perp_over_v_par", 0.9 * c),
                ] {
                    points.push(
                        serde_json::json!({"quantity": q, "re_p": re, "phi": phi, "value": v}),
                    );
                }
            }
        }
        let summary = serde_json::json!({"points": points});
        let rz = rz_rows(&summary);
        assert_eq!(rz.len(), 12);
        // (1 − φ)^4.2 lies within 1% of the 4.65 line; the S4 rows need standard errors
        assert!(rz[..6].iter().all(|r| r.pass), "{rz:?}");
        assert!(rz[6..].iter().all(|r| !r.pass && r.id.ends_with("/s4")));
        // S4 predicts 4.65 with the default readings (B1–B4); values on Eq. (B5)'s 3.65 line
        // with standard errors of 0.1%: S4's rows fail them where the lines lie more than 0.3%
        // apart (φ = 0.005: 0.5%, φ = 0.01: 1.0%)
        assert!((predicted_n() - 4.65).abs() < 1e-12);
        let paper = serde_json::json!({"points": PHIS.map(|phi| serde_json::json!(
            {"quantity": "v_par_over_v1", "re_p": 0.05, "phi": phi,
             "value": (1.0 - phi).powf(3.65), "stderr": 0.001, "stderr_converged": true}
        ))});
        let pass: Vec<bool> = rz_rows(&paper)[6..9].iter().map(|r| r.pass).collect();
        assert_eq!(pass, [true, false, false]);
        let on_s4 = serde_json::json!({"points": PHIS.map(|phi| serde_json::json!(
            {"quantity": "v_par_over_v1", "re_p": 0.05, "phi": phi,
             "value": (1.0 - phi).powf(4.65) + 0.002, "stderr": 0.001, "stderr_converged": true}
        ))});
        let pass: Vec<bool> = rz_rows(&on_s4)[6..9].iter().map(|r| r.pass).collect();
        assert_eq!(pass, [true, true, true]);
        // the same points with standard errors that are only lower bounds decide nothing
        let lower_bounds = serde_json::json!({"points": PHIS.map(|phi| serde_json::json!(
            {"quantity": "v_par_over_v1", "re_p": 0.05, "phi": phi,
             "value": (1.0 - phi).powf(4.65) + 0.002, "stderr": 0.001,
             "stderr_converged": phi != 0.005}
        ))});
        let pass: Vec<bool> = rz_rows(&lower_bounds)[6..9]
            .iter()
            .map(|r| r.pass)
            .collect();
        assert_eq!(pass, [true, false, true]);
        // nor do those of a summary that does not say (written before the flag existed)
        let unflagged = serde_json::json!({"points": PHIS.map(|phi| serde_json::json!(
            {"quantity": "v_par_over_v1", "re_p": 0.05, "phi": phi,
             "value": (1.0 - phi).powf(4.65), "stderr": 0.001}
        ))});
        assert!(rz_rows(&unflagged)[6..9].iter().all(|r| !r.pass));
        // Eq. (B5)'s (1 − φ)^3.65 lies (1 − φ)^−1 − 1 above 4.65's: 1.01% at φ = 0.01, just
        // outside the paper's 1%
        let s4 = serde_json::json!({"points": [
            {"quantity": "v_par_over_v1", "re_p": 0.05, "phi": 0.005, "value": 0.995f64.powf(3.65)},
            {"quantity": "v_par_over_v1", "re_p": 0.05, "phi": 0.01, "value": 0.99f64.powf(3.65)},
        ]});
        let rows = rz_rows(&s4);
        let pass: Vec<bool> = rows.iter().take(3).map(|r| r.pass).collect();
        assert_eq!(pass, [false, true, false]);
        // without standard errors no S4 row can pass
        assert!(rows[6..].iter().all(|r| !r.pass));
        let segre = segre_rows(&summary);
        assert_eq!(segre.len(), 12);
        // 2.5/3 is 17% low (passes), the anisotropy 2.78 lies in [2, 4]
        assert!(segre.iter().all(|r| r.pass), "{segre:?}");
        let missing = rz_rows(&serde_json::json!({"points": []}));
        assert!(missing.iter().all(|r| !r.pass && r.measured.is_nan()));
        // FCC rows: each group against its readings' prediction (4.65 for the default), the
        // difference with the exact compensation against 0 within 3 sigma
        let tm = &FCC_VARIANTS[0];
        let s = tm.study().unwrap();
        let fits = serde_json::json!({"fits": [
            {"fit": "richardson_zaki", "quantity": "v_par_over_vt", "group": "vf=on", "n": 4.70, "n_stderr": 0.02},
            {"fit": "richardson_zaki", "quantity": "v_par_over_v1", "group": "vf=off", "n": 4.65, "n_stderr": 0.01},
            {"fit": "richardson_zaki", "quantity": "v_par_over_vt", "group": "vf=off", "n": 5.65, "n_stderr": 0.2},
        ]});
        let fcc = fcc_rows(tm, &s, &fits);
        let pass: Vec<bool> = fcc.iter().map(|r| r.pass).collect();
        // the difference −0.95 lies beyond 3 × 0.201
        assert_eq!(pass, [true, true, false, false, false]);
        assert!((fcc[4].measured + 0.95).abs() < 1e-12 && (fcc[4].tolerance - 0.603).abs() < 1e-3);
        assert_eq!(fcc[0].expected, 4.65);
        let close = serde_json::json!({"fits": [
            {"fit": "richardson_zaki", "quantity": "v_par_over_vt", "group": "vf=on", "n": 4.66, "n_stderr": 0.01},
            {"fit": "richardson_zaki", "quantity": "v_par_over_vt", "group": "vf=off", "n": 4.65, "n_stderr": 0.01},
        ]});
        assert!(fcc_rows(tm, &s, &close)[4].pass);
        // F_S's gravity part as printed predicts 3.65, and 4.65 fails it
        let printed = FCC_VARIANTS
            .iter()
            .find(|v| v.gravity == "domain_average")
            .unwrap();
        let rows = fcc_rows(printed, &printed.study().unwrap(), &close);
        assert_eq!(rows[0].expected, 3.65);
        assert!(!rows[0].pass && !rows[2].pass);
        // without a steady state (weight, vf on; paper, vf off) the exponent is reported
        for v in FCC_VARIANTS
            .iter()
            .filter(|v| v.compensation != "total_momentum")
        {
            let rows = fcc_rows(v, &v.study().unwrap(), &close);
            let kinds: Vec<_> = rows.iter().map(|r| r.check).collect();
            let unsteady = |g: &str| {
                (v.compensation == "weight" && g == "vf=on")
                    || (v.compensation == "paper" && g == "vf=off")
            };
            for (k, g) in v.groups.iter().enumerate() {
                assert_eq!(kinds[2 * k] == Check::Report, unsteady(g), "{} {g}", v.id());
            }
            if v.groups.len() == 2 {
                assert_eq!(kinds[4], Check::Report);
            }
        }
        let ids = fcc_ids();
        let mut unique = ids.clone();
        unique.dedup();
        assert_eq!(unique.len(), ids.len());
    }
}
