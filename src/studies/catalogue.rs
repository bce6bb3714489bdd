//! The catalogue of the paper's studies (Sec. III): for each figure the runs it needs in the
//! paper's sizes (`paper`) or reduced ones (`quick`, which says what it changed), the quantities
//! read from each run and their references.

use super::{eq20, FitKind, Point, Preset, Reference, Study, StudyEntry};
use crate::cases::file::CaseFile;
use crate::particles::closures::{
    DragDensity, FluidAcceleration, LiftModel, LiftVorticity, MixtureDensity, StressGradientGravity,
};

/// One change to a case (a variant of `fig6a-variants`).
type Change = Box<dyn Fn(&mut CaseFile)>;

/// The studies available.
pub const STUDIES: &[StudyEntry] = &[
    StudyEntry {
        name: "fig3",
        what: "histograms of V and dV over the window, Re_p = 0.05, phi_p = 0.01 (in runs/*/histogram.png)",
        runs_of: "fig3",
        fits: &[],
    },
    StudyEntry {
        name: "fig4",
        what: "time development of <V_par>/V_t and the amplitudes, Re_p = 0.52",
        runs_of: "fig4",
        fits: &[],
    },
    StudyEntry {
        name: "fig5",
        what: "<V_par> over V_t and over the single-particle V_1 versus phi_p at Re_p = 0.05 and 0.33, against Richardson-Zaki n = 4.65",
        runs_of: "fig5",
        fits: &[
            FitKind::RichardsonZaki("v_par_over_v1"),
            FitKind::RichardsonZaki("v_par_over_vt"),
        ],
    },
    // the same cases as fig5's suspension runs: either study makes and reuses them
    StudyEntry {
        name: "fig6",
        what: "fluctuation amplitudes over <V_par> versus phi_p at Re_p = 0.05 and 0.33, against 3 phi^(1/3) and phi^(1/3)",
        runs_of: "fig5",
        fits: &[],
    },
    // Sec. III E checks the fitted functions against the Re_p sweeps of Fig. 7 as well
    StudyEntry {
        name: "fig7",
        what: "fluctuation amplitudes versus Re_p at phi_p = 0.01 and 0.005, d_p/h = 0.1 and 0.25, against the eq20 functions where eq20 has run",
        runs_of: "fig7",
        fits: &[FitKind::Eq20ClosedForm],
    },
    StudyEntry {
        name: "fig8",
        what: "fluctuation amplitudes versus the Stokes number at Re_p = 0.33",
        runs_of: "fig8",
        fits: &[],
    },
    StudyEntry {
        name: "fig9",
        what: "fluctuation amplitudes versus Re_p at St = 0.09",
        runs_of: "fig9",
        fits: &[],
    },
    StudyEntry {
        name: "fig10",
        what: "correlation of dV_par and its length xi versus Re_p",
        runs_of: "fig10",
        fits: &[],
    },
    StudyEntry {
        name: "fig11",
        what: "fluctuation amplitudes versus the domain size, four sets",
        runs_of: "fig11",
        fits: &[],
    },
    StudyEntry {
        name: "eq20",
        what: "fit of Eq. (20) to the fig11 sets: C_1, C_2 per set, then a Re^b phi^c for C_1,par, C_2 and gamma_a (uses fig11's runs)",
        runs_of: "fig11",
        fits: &[FitKind::Eq20],
    },
    // fig5's suspension runs, against the functions eq20 fitted
    StudyEntry {
        name: "fig12",
        what: "fluctuation amplitudes versus phi_p at Re_p = 0.05 and 0.33 against the eq20 functions, perpendicular ones scaled by gamma_a (uses fig5's runs and eq20's fit)",
        runs_of: "fig5",
        fits: &[FitKind::Eq20ClosedForm],
    },
    StudyEntry {
        name: "fig13",
        what: "ordered (FCC) suspensions with and without the volume-fraction terms: <V_par>/V_t versus phi_p",
        runs_of: "fig13",
        fits: &[FitKind::RichardsonZaki("v_par_over_vt")],
    },
    StudyEntry {
        name: "fig14",
        what: "xi and the amplitudes versus Re_p with and without the volume-fraction terms",
        runs_of: "fig14",
        fits: &[],
    },
    // issue #17: what sets the Fig. 6a amplitudes in these equations
    StudyEntry {
        name: "fig6a-variants",
        what: "Fig. 6a's point (Re_p = 0.05, phi_p = 0.01) with one reading or parameter changed per run (lift, buoyancy, forces, coupling, grid, box), each normalised by its own single particle (issue #17)",
        runs_of: "fig6a-variants",
        fits: &[],
    },
];

/// Richardson–Zaki `(1 − φ)^4.65` (Eq. 1 with k = 1, the paper's Fig. 5 line).
fn richardson_zaki(c: &CaseFile) -> Option<(f64, &'static str)> {
    Some(((1.0 - c.physics.phi).powf(4.65), "Richardson-Zaki n=4.65"))
}

/// Segrè et al. as the paper states it at low Re_p: `ΔV_∥/⟨V_∥⟩ = 3φ^{1/3}` (Fig. 6a).
fn segre_par(c: &CaseFile) -> Option<(f64, &'static str)> {
    Some((3.0 * c.physics.phi.cbrt(), "3 phi^(1/3) (Fig. 6a)"))
}

/// `ΔV_⊥/⟨V_∥⟩ = φ^{1/3}` (Fig. 6a).
fn segre_perp(c: &CaseFile) -> Option<(f64, &'static str)> {
    Some((c.physics.phi.cbrt(), "phi^(1/3) (Fig. 6a)"))
}

/// Experiments at low Re_p: ξ ≈ 20 interparticle separations (Sec. III C; validation note
/// Table D).
fn xi_experiment(_: &CaseFile) -> Option<(f64, &'static str)> {
    Some((20.0, "about 20 separations, experiments at low Re_p"))
}

/// The case of a point: the paper's base case with changes.
fn base(preset: Preset) -> CaseFile {
    let mut f = CaseFile::default();
    f.physics.seed = 1;
    if preset == Preset::Quick {
        f.physics.l_over_dp = 80.0;
        f.numerics.steps_per_stokes = 20.0;
        f.run.duration_stokes = 300.0;
        f.run.average_from_stokes = Some(100.0);
        f.run.sample_every_stokes = 1.0;
        f.run.checkpoint_every_stokes = 50.0;
    }
    if preset == Preset::Converged {
        f.numerics.steps_per_stokes = super::CONVERGED_STEPS_PER_STOKES;
    }
    f
}

/// The distinct values of `f` over the points, in order, as text.
pub(super) fn distinct(points: &[Point], f: &dyn Fn(&CaseFile) -> String) -> String {
    let mut v: Vec<String> = Vec::new();
    for p in points {
        let x = f(&p.case);
        if !v.contains(&x) {
            v.push(x);
        }
    }
    v.join(", ")
}

/// What a preset changes from the paper's set-up, read off the study's points (so a study that
/// sweeps L or runs shorter says so); for the quick preset against the points of the same
/// study in the paper preset (`paper`), plus the study's own `extra` notes.
fn quick_changes(preset: Preset, points: &[Point], paper: &[Point], extra: &[&str]) -> Vec<String> {
    let distinct = |f: &dyn Fn(&CaseFile) -> String| distinct(points, f);
    let in_paper = |f: &dyn Fn(&CaseFile) -> String| self::distinct(paper, f);
    if preset == Preset::Paper {
        // the paper's set-up, except where a study's runs are shorter by design
        let durations = distinct(&|c| c.run.duration_stokes.to_string());
        return if durations == "5000" {
            Vec::new()
        } else {
            vec![format!(
                "durations {durations} Stokes times, averaged from {}: ordered arrays and single particles reach their steady state well within the random suspensions' 5000",
                distinct(&|c| c.run.average_from().to_string())
            )]
        };
    }
    let l = |c: &CaseFile| c.physics.l_over_dp.to_string();
    let steps = |c: &CaseFile| c.numerics.steps_per_stokes.to_string();
    let duration = |c: &CaseFile| c.run.duration_stokes.to_string();
    let from = |c: &CaseFile| c.run.average_from().to_string();
    let every = |c: &CaseFile| c.run.sample_every_stokes.to_string();
    let differs = |f: &dyn Fn(&CaseFile) -> String| distinct(f) != in_paper(f);
    let mut c = Vec::new();
    if differs(&l) {
        c.push(format!(
            "L/d_p = {} instead of the paper preset's {} for this study (amplitudes grow with L up to L_s, Sec. III D)",
            distinct(&l),
            in_paper(&l)
        ));
    }
    if differs(&steps) {
        c.push(format!(
            "{} steps per Stokes time instead of {} (README, \"Time-step independence\"; the converged preset's count is the one timestep/* and issue #15's equivalence runs verify)",
            distinct(&steps),
            in_paper(&steps)
        ));
    }
    if differs(&duration) || differs(&from) || differs(&every) {
        c.push(format!(
            "durations {} Stokes times, averaged from {}, sampled every {}, instead of {}, from {}, every {}",
            distinct(&duration),
            distinct(&from),
            distinct(&every),
            in_paper(&duration),
            in_paper(&from),
            in_paper(&every)
        ));
    }
    // the studies' own notes describe their quick runs; the converged preset keeps the paper's
    if preset == Preset::Quick {
        c.extend(extra.iter().map(|s| s.to_string()));
    }
    c
}

fn point(label: String, group: String, x: f64, case: CaseFile) -> Point {
    Point {
        label,
        group,
        x,
        case,
        single: false,
    }
}

fn amplitudes() -> Vec<(&'static str, Option<Reference>)> {
    vec![
        ("v_par_over_vt", None),
        ("dv_par_over_v_par", Some(segre_par as Reference)),
        ("dv_perp_over_v_par", Some(segre_perp as Reference)),
    ]
}

/// A sweep of `values` at each of `groups`: `set(case, group, value)` makes each point.
fn sweep(
    preset: Preset,
    groups: &[(&str, f64)],
    values: &[f64],
    set: impl Fn(&mut CaseFile, f64, f64),
) -> Vec<Point> {
    let mut points = Vec::new();
    for &(gname, g) in groups {
        for &v in values {
            let mut c = base(preset);
            set(&mut c, g, v);
            points.push(point(format!("{gname}_x={v}"), gname.to_string(), v, c));
        }
    }
    points
}

/// The study `name` in `preset`.
pub fn study(name: &str, preset: Preset) -> Result<Study, String> {
    let quick = preset == Preset::Quick;
    let phis: &[f64] = if quick {
        &[0.001, 0.005, 0.01]
    } else {
        &[0.001, 0.0025, 0.005, 0.0075, 0.01]
    };
    let res: &[f64] = if quick {
        &[0.05, 0.33, 1.0]
    } else {
        &[0.02, 0.05, 0.1, 0.2, 0.33, 0.52, 1.0, 2.53]
    };
    let (title, x_name, quantities, points, extra): (_, _, _, Vec<Point>, Vec<&str>) = match name {
        "fig3" => (
            "velocity histograms over the window, Re_p = 0.05, phi_p = 0.01",
            "Re_p",
            vec![
                ("v_par_over_vt", None),
                ("v_perp_over_vt", None),
                ("dv_par_over_v_par", Some(segre_par as Reference)),
                ("dv_perp_over_v_par", Some(segre_perp as Reference)),
            ],
            vec![point(
                "re=0.05".into(),
                "Re_p = 0.05".into(),
                0.05,
                base(preset),
            )],
            vec![],
        ),
        "fig4" => {
            let mut c = base(preset);
            c.physics.re_p = 0.52;
            (
                "time development, Re_p = 0.52, phi_p = 0.01",
                "t / tau_s",
                amplitudes(),
                vec![point("re=0.52".into(), "Re_p = 0.52".into(), 0.52, c)],
                vec![],
            )
        }
        "fig5" | "fig6" | "fig12" => {
            let mut points = sweep(
                preset,
                &[("re=0.05", 0.05), ("re=0.33", 0.33)],
                phis,
                |c, re, phi| {
                    c.physics.re_p = re;
                    c.physics.phi = phi;
                },
            );
            let quantities = if name == "fig5" {
                for re in [0.05, 0.33] {
                    let mut c = base(preset);
                    c.physics.re_p = re;
                    c.physics.particles = Some(1);
                    // a single particle reaches its terminal velocity within a few τ_s
                    c.run.duration_stokes = if quick { 50.0 } else { 200.0 };
                    c.run.average_from_stokes = Some(if quick { 20.0 } else { 100.0 });
                    c.run.sample_every_stokes = 1.0;
                    points.push(Point {
                        single: true,
                        ..point(format!("re={re}_single"), format!("re={re}"), 0.0, c)
                    });
                }
                vec![
                    ("v_par_over_vt", Some(richardson_zaki as Reference)),
                    ("v_par_over_v1", Some(richardson_zaki as Reference)),
                ]
            } else {
                amplitudes()
            };
            for p in &mut points {
                p.group = format!("Re_p = {}", p.case.physics.re_p);
            }
            (
                match name {
                    "fig5" => "hindered settling versus phi_p (Richardson-Zaki)",
                    "fig6" => "fluctuation amplitudes versus phi_p (Segre scaling)",
                    _ => "fluctuation amplitudes versus phi_p against the fitted Eq. (20)",
                },
                "phi_p",
                quantities,
                points,
                vec!["phi_p in {0.001, 0.005, 0.01} only"],
            )
        }
        "fig7" => {
            let mut points = Vec::new();
            for phi in [0.01, 0.005] {
                for dp in [0.1, 0.25] {
                    for &re in res {
                        let mut c = base(preset);
                        c.physics.re_p = re;
                        c.physics.phi = phi;
                        c.physics.dp_over_h = dp;
                        points.push(point(
                            format!("phi={phi}_dp={dp}_re={re}"),
                            format!("phi_p = {phi}, d_p/h = {dp}"),
                            re,
                            c,
                        ));
                    }
                }
            }
            (
                "fluctuation amplitudes versus Re_p",
                "Re_p",
                amplitudes(),
                points,
                vec!["Re_p in {0.05, 0.33, 1} only"],
            )
        }
        "fig8" => (
            "fluctuation amplitudes versus St = rho_r Re_p/9 at Re_p = 0.33",
            "St",
            amplitudes(),
            // the densities the text names, at their computed St = ρ_r Re_p/9 (0.073–0.147;
            // the printed "St 0.07–0.11" ends at ρ_r = 3): reading S7, validation note 0.7
            [2.0, 2.5, 3.0, 4.0]
                .iter()
                .map(|&rho| {
                    let mut c = base(preset);
                    c.physics.re_p = 0.33;
                    c.physics.density_ratio = rho;
                    let st = rho * 0.33 / 9.0;
                    point(format!("rho={rho}"), "Re_p = 0.33".into(), st, c)
                })
                .collect(),
            vec![],
        ),
        "fig9" => (
            "fluctuation amplitudes versus Re_p at St = 0.09",
            "Re_p",
            amplitudes(),
            [0.2, 0.33, 0.45]
                .iter()
                .map(|&re| {
                    let mut c = base(preset);
                    c.physics.re_p = re;
                    // St = ρ_r Re_p / 9 (Sec. III C)
                    c.physics.density_ratio = 9.0 * 0.09 / re;
                    point(format!("re={re}"), "St = 0.09".into(), re, c)
                })
                .collect(),
            vec![],
        ),
        "fig10" | "fig14" => {
            let res10: &[f64] = if quick {
                &[0.05, 0.33]
            } else {
                &[0.03, 0.05, 0.1, 0.2, 0.33, 0.52]
            };
            let groups: &[(&str, bool)] = if name == "fig14" {
                &[("vf=on", true), ("vf=off", false)]
            } else {
                &[("vf=on", true)]
            };
            let mut points = Vec::new();
            for &(g, vf) in groups {
                for &re in res10 {
                    let mut c = base(preset);
                    c.physics.re_p = re;
                    c.physics.volume_fraction_terms = vf;
                    points.push(point(format!("{g}_re={re}"), g.to_string(), re, c));
                }
            }
            let mut q = vec![
                ("xi_over_separation", Some(xi_experiment as Reference)),
                ("xi_vertical_over_separation", None),
            ];
            if name == "fig14" {
                q.extend(amplitudes());
            }
            (
                "correlation length of dV_par versus Re_p",
                "Re_p",
                q,
                points,
                vec!["Re_p in {0.05, 0.33} only; in a 20^3 box the correlation may not cross zero (xi is then not reported)"],
            )
        }
        "fig11" | "eq20" => {
            let sizes: &[f64] = if quick {
                &[40.0, 80.0, 120.0]
            } else {
                &[40.0, 80.0, 120.0, 160.0, 200.0, 240.0, 280.0]
            };
            let sets = [
                ("a: phi=0.01 Re=0.33", 0.01, 0.33),
                ("b: phi=0.01 Re=0.05", 0.01, 0.05),
                ("c: phi=0.005 Re=0.33", 0.005, 0.33),
                ("d: phi=0.001 Re=0.33", 0.001, 0.33),
            ];
            let mut points = Vec::new();
            for (g, phi, re) in sets {
                for &l in sizes {
                    let mut c = base(preset);
                    c.physics.phi = phi;
                    c.physics.re_p = re;
                    c.physics.l_over_dp = l;
                    let x = eq20::separations(l, phi);
                    points.push(point(format!("{}_l={l}", &g[..1]), g.to_string(), x, c));
                }
            }
            (
                "fluctuation amplitudes versus L/(r_p phi^(-1/3))",
                "L / (r_p phi^(-1/3))",
                amplitudes(),
                points,
                vec!["L/d_p in {40, 80, 120} only"],
            )
        }
        "fig13" => {
            let phis13: &[f64] = if quick {
                &[0.005, 0.02, 0.05]
            } else {
                &[0.001, 0.005, 0.01, 0.02, 0.05, 0.1]
            };
            let mut points = Vec::new();
            for (g, vf) in [("vf=on", true), ("vf=off", false)] {
                for &phi in phis13 {
                    let mut c = base(preset);
                    c.physics.placement = crate::cases::PlacementKind::Fcc;
                    c.physics.phi = phi;
                    c.physics.volume_fraction_terms = vf;
                    // an ordered array settles steadily: short runs suffice
                    c.run.duration_stokes = if quick { 50.0 } else { 500.0 };
                    c.run.average_from_stokes = Some(if quick { 25.0 } else { 250.0 });
                    points.push(point(format!("{g}_phi={phi}"), g.to_string(), 1.0 - phi, c));
                }
            }
            (
                "ordered suspensions: <V_par>/V_t versus 1 - phi_p",
                "1 - phi_p",
                vec![("v_par_over_vt", Some(richardson_zaki as Reference))],
                points,
                vec!["phi_p in {0.005, 0.02, 0.05}, 50 Stokes times"],
            )
        }
        "fig6a-variants" => {
            // one change per run from the defaults; the homogenisation takes ~1000 τ_s, so the
            // quick preset runs 3000 τ_s averaged from 1000 (the paper preset: the paper's)
            let mut base6 = base(preset);
            if quick {
                base6.run.duration_stokes = 3000.0;
                base6.run.average_from_stokes = Some(1000.0);
                base6.run.sample_every_stokes = 5.0;
                base6.run.checkpoint_every_stokes = 250.0;
            }
            let l_box = base6.physics.l_over_dp;
            let variants: Vec<(&str, Change)> = vec![
                ("default", Box::new(|_| {})),
                (
                    "lift_off",
                    Box::new(|c| c.physics.closures.lift = LiftModel::Off),
                ),
                (
                    "lift_mclaughlin",
                    Box::new(|c| c.physics.closures.lift = LiftModel::MclaughlinMei),
                ),
                // a diagnostic, not a closure: the lift's lateral drift without its push along g
                (
                    "lift_lateral",
                    Box::new(|c| c.physics.closures.lift = LiftModel::SaffmanMeiLateral),
                ),
                (
                    "lift_oseen_filtered",
                    Box::new(|c| c.physics.closures.lift_vorticity = LiftVorticity::OseenFiltered),
                ),
                (
                    "fs_gravity_as_printed",
                    Box::new(|c| {
                        c.physics.closures.stress_gradient_gravity =
                            StressGradientGravity::DomainAverage
                    }),
                ),
                // F_A and the D_t u part of F_S need the fluid acceleration: without it both vanish
                (
                    "added_mass_and_stress_gradient_off",
                    Box::new(|c| c.physics.closures.fluid_acceleration = FluidAcceleration::Zero),
                ),
                (
                    "vf_terms_off",
                    Box::new(|c| c.physics.volume_fraction_terms = false),
                ),
                (
                    "self_correction_on",
                    Box::new(|c| c.physics.self_correction = true),
                ),
                (
                    "compensation_paper",
                    Box::new(|c| c.physics.compensation = crate::coupling::Compensation::Paper),
                ),
                ("dp_h_0.1", Box::new(|c| c.physics.dp_over_h = 0.1)),
                // Table I's ρ_p drag with the gravity re-derived: the terminal slip stays V_t,
                // but each particle pushes the fluid ρ_p/ρ_l times harder and its lift is that
                // much weaker against the drag (reading P1)
                (
                    "drag_rho_p_same_vt",
                    Box::new(|c| c.physics.closures.drag_density = DragDensity::ParticleSameVt),
                ),
                (
                    "hindrance_domain_phi",
                    Box::new(|c| {
                        c.physics.closures.hindrance_volume_fraction = MixtureDensity::DomainAverage
                    }),
                ),
                (
                    "box_half",
                    Box::new(move |c| c.physics.l_over_dp = 0.5 * l_box),
                ),
                (
                    "box_double",
                    Box::new(move |c| c.physics.l_over_dp = 2.0 * l_box),
                ),
            ];
            let mut points = Vec::new();
            for (k, (label, change)) in variants.iter().enumerate() {
                let mut c = base6.clone();
                change(&mut c);
                let mut one = c.clone();
                one.physics.particles = Some(1);
                one.run.duration_stokes = 200.0;
                one.run.average_from_stokes = Some(100.0);
                one.run.sample_every_stokes = 1.0;
                points.push(point(label.to_string(), label.to_string(), k as f64, c));
                points.push(Point {
                    single: true,
                    ..point(format!("{label}_single"), label.to_string(), k as f64, one)
                });
            }
            let mut q = amplitudes();
            q.push(("v_par_over_v1", Some(richardson_zaki as Reference)));
            q.push(("xi_over_separation", Some(xi_experiment as Reference)));
            (
                "Fig. 6a's point with one change per run (issue #17)",
                "variant",
                q,
                points,
                vec!["3000 Stokes times averaged from 1000, sampled every 5: the homogenisation the issue reports takes ~1000"],
            )
        }
        other => {
            return Err(format!(
                "unknown study '{other}'; available: {}",
                STUDIES
                    .iter()
                    .map(|s| s.name)
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
    };
    let entry = STUDIES
        .iter()
        .find(|s| s.name == name)
        .ok_or_else(|| format!("study '{name}' has runs but no entry in STUDIES (a defect)"))?;
    let paper = if preset == Preset::Paper {
        Vec::new()
    } else {
        study(name, Preset::Paper)?.points
    };
    let changes = quick_changes(preset, &points, &paper, &extra);
    Ok(Study {
        name: entry.name,
        runs_of: entry.runs_of,
        fits: entry.fits.to_vec(),
        title,
        preset,
        x_name,
        quantities,
        points,
        changes,
        settings: Vec::new(),
        left_out: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_study_has_valid_unique_points() {
        for preset in [Preset::Quick, Preset::Paper] {
            for StudyEntry { name, .. } in STUDIES {
                let s = study(name, preset).unwrap();
                let mut labels: Vec<&str> = s.points.iter().map(|p| p.label.as_str()).collect();
                labels.sort();
                let n = labels.len();
                labels.dedup();
                assert_eq!(n, labels.len(), "{name}: labels must be unique");
                for p in &s.points {
                    crate::cases::derive(&p.case.inputs())
                        .unwrap_or_else(|e| panic!("{name}/{}: {e}", p.label));
                }
                assert!(preset == Preset::Paper || !s.changes.is_empty());
            }
        }
        assert!(study("fig99", Preset::Quick).unwrap_err().contains("fig5"));
    }

    /// A study that analyses another's runs must ask for exactly those runs: each of its points
    /// is one of that study's, with the same folder name and the same case.
    #[test]
    fn studies_that_reuse_runs_have_the_points_of_the_study_they_read() {
        for preset in [Preset::Quick, Preset::Paper] {
            for StudyEntry { name, .. } in STUDIES {
                let s = study(name, preset).unwrap();
                if s.runs_of == s.name {
                    continue;
                }
                let owner = study(s.runs_of, preset).unwrap();
                assert_eq!(
                    owner.runs_of, owner.name,
                    "{name}: reads a study that reads another"
                );
                for p in &s.points {
                    let same = owner.points.iter().find(|q| q.label == p.label);
                    let q = same.unwrap_or_else(|| {
                        panic!("{name}/{}: not a run of {}", p.label, s.runs_of)
                    });
                    assert_eq!(
                        q.case, p.case,
                        "{name}/{}: another case than {}'s",
                        p.label, s.runs_of
                    );
                    assert_eq!(q.single, p.single, "{name}/{}", p.label);
                }
            }
        }
    }

    /// Every suspension run of a study with `V_1` normalisation has exactly one
    /// single-particle run that matches it in everything but the particles.
    #[test]
    fn each_suspension_run_has_its_single_particle_run() {
        for preset in [Preset::Quick, Preset::Paper] {
            for StudyEntry { name, .. } in STUDIES {
                let s = study(name, preset).unwrap();
                if !s.points.iter().any(|p| p.single) {
                    continue;
                }
                for p in s.points.iter().filter(|p| !p.single) {
                    let n = s.points.iter().filter(|q| q.normalises(p)).count();
                    assert_eq!(n, 1, "{name}/{}", p.label);
                }
            }
        }
        // another resolution is not normalised by it, nor is a single-particle run
        let s = study("fig5", Preset::Quick).unwrap();
        let run = s.points.iter().find(|p| !p.single).unwrap();
        let single = s.points.iter().find(|q| q.normalises(run)).unwrap();
        let mut other = run.clone();
        other.case.physics.dp_over_h = 0.1;
        assert!(!single.normalises(&other));
        assert!(!single.normalises(single));
    }

    /// The quick preset's notes compare with the same study's paper preset: fig11 sweeps the
    /// box in both, fig13's paper runs are 500 Stokes times long.
    #[test]
    fn quick_notes_name_the_paper_presets_values() {
        let fig11 = study("fig11", Preset::Quick).unwrap();
        let paper = study("fig11", Preset::Paper).unwrap();
        let sweep = distinct(&paper.points, &|c| c.physics.l_over_dp.to_string());
        assert!(sweep.contains(", "), "{sweep}");
        assert!(fig11.changes[0].contains(&format!("instead of the paper preset's {sweep} ")));
        let fig13 = study("fig13", Preset::Quick).unwrap();
        assert!(
            fig13.changes[2].contains("instead of 500,"),
            "{:?}",
            fig13.changes
        );
        assert!(study("fig5", Preset::Quick).unwrap().changes[1].contains("instead of 1000"));
    }

    /// The converged preset is the paper preset at the converged step count: the same points,
    /// sizes, durations and sampling, and one note (the count).
    #[test]
    fn converged_preset_is_the_paper_at_fewer_steps() {
        assert_eq!(Preset::parse("converged").unwrap(), Preset::Converged);
        for name in ["fig5", "fig11", "fig6a-variants"] {
            let paper = study(name, Preset::Paper).unwrap();
            let conv = study(name, Preset::Converged).unwrap();
            assert_eq!(paper.points.len(), conv.points.len());
            for (p, c) in paper.points.iter().zip(&conv.points) {
                assert_eq!(p.label, c.label);
                let mut c = c.case.clone();
                assert_eq!(
                    c.numerics.steps_per_stokes,
                    crate::studies::CONVERGED_STEPS_PER_STOKES
                );
                c.numerics.steps_per_stokes = p.case.numerics.steps_per_stokes;
                assert_eq!(c, p.case);
            }
            assert_eq!(conv.changes.len(), 1, "{:?}", conv.changes);
            assert!(conv.changes[0].contains("steps per Stokes time instead of 1000"));
        }
    }

    /// Reading S7: Fig. 8 runs ρ_r = 2, 2.5, 3, 4 at Re_p = 0.33, each at St = ρ_r Re_p/9.
    #[test]
    fn fig8_runs_the_named_densities_at_their_computed_stokes_numbers() {
        for preset in [Preset::Quick, Preset::Paper] {
            let s = study("fig8", preset).unwrap();
            let rho: Vec<f64> = s
                .points
                .iter()
                .map(|p| p.case.physics.density_ratio)
                .collect();
            assert_eq!(rho, [2.0, 2.5, 3.0, 4.0]);
            for p in &s.points {
                assert_eq!(p.case.physics.re_p, 0.33);
                assert!((p.x - p.case.physics.density_ratio * 0.33 / 9.0).abs() < 1e-15);
            }
            assert!((s.points[3].x - 0.14667).abs() < 1e-5);
        }
    }
}
