//! Running a study ([`crate::studies`]): every point is a run folder under
//! `OUT/STUDY/runs/LABEL` (a finished run is never recomputed, an interrupted one resumes from
//! its checkpoint), independent points run in parallel (`jobs`), and the study's results are
//! written as `summary.json`, `results.csv`, `report.md` and one plot per quantity.

use super::atomic;
use super::plots;
use super::progress::{LogMode, Progress};
use super::run::{run_case, RunOptions, RunOutcome};
use crate::studies::eq20::{closed_form, separations, PowerLaw};
use crate::studies::fits::{
    eq20_global, power_law, richardson_zaki, segre_saturation, Fit, SetPoint,
};
use crate::studies::{quantity, ratio, FitKind, Point, Preset, Study};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// How a study ended.
#[derive(Debug)]
pub enum StudyOutcome {
    /// Every point ran; the report is written.
    Completed {
        /// Files of the report.
        files: Vec<PathBuf>,
    },
    /// A signal stopped the points after their checkpoints.
    Interrupted {
        /// The signal.
        signal: i32,
    },
}

/// `x` to `digits` significant digits (the exact value is in `results.csv` and `summary.json`).
fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (digits as i32 - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// A CSV field, quoted (RFC 4180) where it holds a comma, a quote or a line break.
fn quoted(field: &str) -> String {
    if field.contains([',', '"', '\n']) {
        format!("\"{}\"", field.replace('"', "\"\""))
    } else {
        field.to_string()
    }
}

/// `x` as written when that is short (a nominal value like 0.005), else to 4 significant digits.
fn compact(x: f64) -> String {
    let plain = format!("{x}");
    if plain.len() <= 8 {
        plain
    } else {
        significant(x, 4)
    }
}

fn run_dir(study_dir: &Path, p: &Point) -> PathBuf {
    study_dir.join("runs").join(&p.label)
}

fn read_summary(dir: &Path) -> Option<Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// Runs one point to its end (or to a signal); `Ok(None)` when it finished.
fn run_point(
    study_dir: &Path,
    p: &Point,
    threads: usize,
    stop: &(dyn Fn() -> Option<i32> + Sync),
) -> Result<Option<i32>, String> {
    let dir = run_dir(study_dir, p);
    let resolved = dir.join(super::run::RESOLVED_CASE);
    if resolved.exists() {
        // a folder of another case (say, the other preset) is never taken for this one
        let there = crate::cases::file::CaseFile::read(&resolved).map_err(|e| e.to_string())?;
        let same_run = |a: &crate::cases::file::CaseFile| {
            (
                a.physics_fingerprint(),
                a.run.average_from(),
                a.run.sample_every_stokes,
            )
        };
        let longer = there.run.duration_stokes >= p.case.run.duration_stokes;
        if same_run(&there) != same_run(&p.case) || (read_summary(&dir).is_some() && !longer) {
            return Err(format!(
                "{} holds a run of another case (another preset?); use another --out folder or remove it",
                dir.display()
            ));
        }
    }
    if read_summary(&dir).is_some() {
        return Ok(None);
    }
    let resume = dir.join(super::checkpoint::FILE_NAME).exists();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    let outcome = pool.install(|| {
        run_case(
            &p.case,
            &dir,
            RunOptions {
                resume,
                stop,
                // a line per run every 10 minutes: paper-size runs take hours
                progress: Progress::new(LogMode::Plain)
                    .labelled(&p.label, std::time::Duration::from_secs(600)),
            },
        )
    });
    match outcome {
        Ok(RunOutcome::Completed(_)) => Ok(None),
        Ok(RunOutcome::Interrupted { signal, .. }) => Ok(Some(signal)),
        Err(e) => Err(format!("{}: {e}", p.label)),
    }
}

/// Runs every point of `study` into `out/STUDY` with `jobs` points at a time (the worker
/// threads are shared among them), then writes the report. `log` receives one line per event.
pub fn reproduce(
    study: &Study,
    out: &Path,
    jobs: usize,
    stop: &(dyn Fn() -> Option<i32> + Sync),
    log: &(dyn Fn(&str) + Sync),
) -> Result<StudyOutcome, String> {
    let study_dir = out.join(study.name);
    let runs_root = out.join(study.runs_of);
    super::run::check_writable(&study_dir).map_err(|e| e.to_string())?;
    let began = Instant::now();
    let total = study.points.len();
    let jobs = jobs.clamp(1, total.max(1));
    let threads = (rayon::current_num_threads() / jobs).max(1);
    log(&format!(
        "{} ({} preset): {total} runs, {jobs} at a time with {threads} threads each, in {}",
        study.name,
        study.preset.name(),
        study_dir.display()
    ));
    for c in &study.changes {
        log(&format!("{} preset: {c}", study.preset.name()));
    }
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let failure: Mutex<Option<String>> = Mutex::new(None);
    let interrupted: Mutex<Option<i32>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| loop {
                if failure.lock().expect("lock").is_some()
                    || interrupted.lock().expect("lock").is_some()
                {
                    return;
                }
                let k = next.fetch_add(1, Ordering::SeqCst);
                let Some(p) = study.points.get(k) else {
                    return;
                };
                let start = Instant::now();
                match run_point(&runs_root, p, threads, stop) {
                    Ok(None) => {
                        let d = done.fetch_add(1, Ordering::SeqCst) + 1;
                        log(&format!(
                            "run {} done ({d}/{total}, {:.0} s)",
                            p.label,
                            start.elapsed().as_secs_f64()
                        ));
                    }
                    Ok(Some(signal)) => {
                        *interrupted.lock().expect("lock") = Some(signal);
                    }
                    Err(e) => {
                        *failure.lock().expect("lock") = Some(e);
                    }
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().expect("lock") {
        return Err(e);
    }
    if let Some(signal) = interrupted.into_inner().expect("lock") {
        log(&format!(
            "interrupted by signal {signal}: the runs keep their checkpoints; run the same command again to continue"
        ));
        return Ok(StudyOutcome::Interrupted { signal });
    }
    let files = write_report(study, &runs_root, &study_dir, began.elapsed().as_secs_f64())?;
    log(&format!(
        "report: {}",
        study_dir.join("report.md").display()
    ));
    Ok(StudyOutcome::Completed { files })
}

/// One row of the study's results.
struct ResultRow<'a> {
    point: &'a Point,
    quantity: &'static str,
    value: f64,
    stderr: f64,
    /// Whether the block analysis reached a plateau (otherwise the error is a lower bound).
    converged: bool,
    reference: Option<(f64, &'static str)>,
    /// The run's actual φ (random placement rounds the count, FCC to whole cells).
    phi: f64,
}

fn collect<'a>(study: &'a Study, study_dir: &Path) -> Result<Vec<ResultRow<'a>>, String> {
    let summary = |p: &Point| {
        read_summary(&run_dir(study_dir, p)).ok_or_else(|| format!("{}: no summary.json", p.label))
    };
    let mut rows = Vec::new();
    for p in study.points.iter().filter(|p| !p.single) {
        let s = summary(p)?;
        let mut actual = p.case.clone();
        actual.physics.phi = s["lattice"]["phi"].as_f64().unwrap_or(p.case.physics.phi);
        for &(name, reference) in &study.quantities {
            let plateau =
                |s: &Value, q: &str| s["window"][q]["converged"].as_bool().unwrap_or(true);
            let mut converged = plateau(&s, name);
            let value = if name == "v_par_over_v1" {
                // the single-particle run of the same Re_p, grid and box
                let single = study
                    .points
                    .iter()
                    .find(|q| q.single && q.case.physics.re_p == p.case.physics.re_p)
                    .ok_or_else(|| format!("{}: no single-particle run", p.label))?;
                let single = summary(single)?;
                converged = plateau(&s, "v_par_over_vt") && plateau(&single, "v_par_over_vt");
                let v1 = quantity(&single, "v_par_over_vt");
                quantity(&s, "v_par_over_vt")
                    .zip(v1)
                    .map(|(a, b)| ratio(a, b))
            } else {
                quantity(&s, name)
            };
            let (value, stderr) = value.unwrap_or((f64::NAN, f64::NAN));
            rows.push(ResultRow {
                point: p,
                quantity: name,
                value,
                stderr,
                converged,
                // references at the run's actual φ (the particle count is rounded, to whole
                // FCC cells for ordered placement)
                reference: reference.and_then(|r| r(&actual)),
                phi: actual.physics.phi,
            });
        }
    }
    Ok(rows)
}

fn write_report(
    study: &Study,
    runs_root: &Path,
    dir: &Path,
    wall_s: f64,
) -> Result<Vec<PathBuf>, String> {
    let rows = collect(study, runs_root)?;
    let (fit_md, fit_json) = fits(study, &rows, dir);
    let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    let window = |p: &Point| [p.case.run.average_from(), p.case.run.duration_stokes];
    let points: Vec<Value> = rows
        .iter()
        .map(|r| {
            let c = &r.point.case;
            json!({
                "run": r.point.label, "re_p": c.physics.re_p, "phi": c.physics.phi, "phi_actual": r.phi,
                "l_over_dp": c.physics.l_over_dp, "dp_over_h": c.physics.dp_over_h,
                "density_ratio": c.physics.density_ratio,
                "volume_fraction_terms": c.physics.volume_fraction_terms,
                "steps_per_stokes": c.numerics.steps_per_stokes,
                "duration_stokes": c.run.duration_stokes, "window_stokes": window(r.point),
                "quantity": r.quantity, "value": finite(r.value), "stderr": finite(r.stderr),
                "stderr_converged": r.converged,
                "reference": r.reference.map(|x| x.0), "reference_source": r.reference.map(|x| x.1),
            })
        })
        .collect();
    let summary = json!({
        "study": study.name, "preset": study.preset.name(), "title": study.title,
        "wall_s": wall_s, "quick_preset_changes": study.changes, "points": points,
        "fits": fit_json,
    });
    let mut files = Vec::new();
    let path = dir.join("summary.json");
    atomic::write_json(&path, &summary).map_err(|e| io(&path, e))?;
    files.push(path);

    let mut csv = String::from("run,group,x,re_p,phi,l_over_dp,dp_over_h,quantity,value,stderr,reference,reference_source\n");
    let mut md = format!(
        "# {}: {}\n\nPreset `{}`; wall time of this invocation {:.0} s. Values are window means ± block-averaging standard errors (`-`: none, e.g. ξ from the averaged correlation; `*`: the block analysis found no plateau, the series is short for its correlation time and the error is a lower bound).\n\n",
        study.name,
        study.title,
        study.preset.name(),
        wall_s
    );
    md.push_str("Each run's folder `runs/LABEL/` holds its time series, plots (`timeseries.png`, `histogram.png`, `correlation.png`), VTK output if any, and `summary.json`.\n\n");
    if !study.changes.is_empty() {
        md.push_str(&format!(
            "The {} preset changed from the paper's set-up:\n\n",
            study.preset.name()
        ));
        for c in &study.changes {
            md.push_str(&format!("* {c}\n"));
        }
        md.push('\n');
    }
    md.push_str(&format!("| run | x = {} | Re_p | phi_p (actual) | L/d_p | d_p/h | steps/tau_s | duration, window (tau_s) | quantity | value ± SE | reference | ratio |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n", study.x_name));
    for r in &rows {
        let c = &r.point.case;
        let w = window(r.point);
        let reference = r
            .reference
            .map_or("-".to_string(), |(v, s)| format!("{v:.4} ({s})"));
        let ratio = r
            .reference
            .map_or("-".to_string(), |(v, _)| format!("{:.3}", r.value / v));
        let se = match (r.stderr.is_finite(), r.converged) {
            (false, _) => "-".to_string(),
            (true, true) => format!("{:.4}", r.stderr),
            // no plateau: the block error is a lower bound
            (true, false) => format!("{:.4}*", r.stderr),
        };
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {}, [{}, {}] | {} | {:.4} ± {se} | {reference} | {ratio} |\n",
            r.point.label, compact(r.point.x), c.physics.re_p, significant(r.phi, 4), c.physics.l_over_dp,
            c.physics.dp_over_h, c.numerics.steps_per_stokes, c.run.duration_stokes, w[0], w[1],
            r.quantity, r.value
        ));
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{}\n",
            quoted(&r.point.label),
            quoted(&r.point.group),
            r.point.x,
            c.physics.re_p,
            c.physics.phi,
            c.physics.l_over_dp,
            c.physics.dp_over_h,
            r.quantity,
            r.value,
            r.stderr,
            r.reference.map_or(String::new(), |x| x.0.to_string()),
            quoted(r.reference.map_or("", |x| x.1))
        ));
    }
    md.push_str(&fit_md);
    for (name, content) in [("results.csv", csv), ("report.md", md)] {
        let path = dir.join(name);
        atomic::write(&path, content.as_bytes()).map_err(|e| io(&path, e))?;
        files.push(path);
    }
    // one plot per quantity: a series per group with error bars, the references as lines
    for &(q, _) in &study.quantities {
        let mut groups: Vec<plots::Series3> = Vec::new();
        let mut lines: Vec<plots::Series3> = Vec::new();
        for r in rows.iter().filter(|r| r.quantity == q) {
            let g = &r.point.group;
            match groups.iter_mut().find(|s| &s.0 == g) {
                Some(s) => s.1.push((r.point.x, r.value, r.stderr)),
                None => groups.push((g.clone(), vec![(r.point.x, r.value, r.stderr)])),
            }
            if let Some((v, src)) = r.reference {
                let name = format!("{src}, {g}");
                match lines.iter_mut().find(|s| s.0 == name) {
                    Some(s) => s.1.push((r.point.x, v, 0.0)),
                    None => lines.push((name, vec![(r.point.x, v, 0.0)])),
                }
            }
        }
        // identical reference lines of several groups are drawn once
        lines.dedup_by(|a, b| a.1 == b.1);
        let stem = dir.join(q);
        files.extend(plots::points_plot(
            &stem,
            &format!("{}: {}", study.name, q),
            study.x_name,
            q,
            &groups,
            &lines,
        )?);
    }
    Ok(files)
}

/// The groups of the rows of `quantity`, in order of appearance.
fn groups<'r, 'a>(
    rows: &'r [ResultRow<'a>],
    quantity: &str,
) -> Vec<(String, Vec<&'r ResultRow<'a>>)> {
    let mut out: Vec<(String, Vec<&ResultRow>)> = Vec::new();
    for r in rows
        .iter()
        .filter(|r| r.quantity == quantity && r.value.is_finite())
    {
        match out.iter_mut().find(|g| g.0 == r.point.group) {
            Some(g) => g.1.push(r),
            None => out.push((r.point.group.clone(), vec![r])),
        }
    }
    out
}

fn pm(f: &Fit, k: usize) -> String {
    format!("{:.4} ± {:.4}", f.params[k], f.stderr[k])
}

/// The fits of the study: markdown and JSON.
/// The fits of `study` over `rows`, as a markdown section and JSON entries (`dir`: the
/// study's output folder; other studies' results lie beside it).
fn fits(study: &Study, rows: &[ResultRow], dir: &Path) -> (String, Value) {
    let mut md = String::new();
    let mut js = Vec::new();
    // points without a standard error (too few window samples) cannot be weighted: left out
    let err = |r: &ResultRow| (r.stderr.is_finite() && r.stderr > 0.0).then_some(r.stderr);
    let left_out = rows.iter().filter(|r| err(r).is_none()).count();
    if !study.fits.is_empty() && left_out > 0 {
        md.push_str(&format!(
            "\n{left_out} result(s) without a standard error (fewer than 8 window samples) are left out of the fits.\n"
        ));
    }
    for kind in &study.fits {
        match *kind {
            FitKind::RichardsonZaki(q) => {
                md.push_str(&format!("\n## Fit: {q} = k (1 - phi)^n\n\nWeighted by the standard errors, with each run's actual phi. The paper's line is n = 4.65; the implemented equations predict n = 3.65 in this frame (verification/README.md, S4).\n\n| group | k | n | reduced chi^2 |\n|---|---|---|---|\n"));
                for (g, rs) in groups(rows, q) {
                    let pts: Vec<(f64, f64, f64)> = rs
                        .iter()
                        .filter_map(|r| Some((r.phi, r.value, err(r)?)))
                        .collect();
                    match richardson_zaki(&pts) {
                        Ok(f) => {
                            md.push_str(&format!(
                                "| {g} | {} | {} | {:.2} |\n",
                                pm(&f, 0),
                                pm(&f, 1),
                                f.reduced_chi2
                            ));
                            js.push(json!({"fit": "richardson_zaki", "quantity": q, "group": g, "k": f.params[0], "k_stderr": f.stderr[0], "n": f.params[1], "n_stderr": f.stderr[1], "reduced_chi2": f.reduced_chi2}));
                        }
                        Err(e) => md.push_str(&format!("| {g} | - | - | {e} |\n")),
                    }
                }
            }
            FitKind::Eq20ClosedForm => {
                let eq20_dir = dir.parent().unwrap_or(dir).join("eq20");
                eq20_closed_form(rows, study.preset, &eq20_dir, &mut md, &mut js);
            }
            FitKind::Eq20 => {
                md.push_str("\n## Fit: Eq. (20) per set\n\n`dV/<V_par> = C_1 phi^(1/3) [1 - exp(-x/C_2)]`, x = L/(r_p phi^(-1/3)); C_1,par and C_2 from the parallel amplitude, C_1,perp (with its own C_2) from the perpendicular one; gamma_a = C_1,par/C_1,perp; a set whose parallel or perpendicular fit did not converge, or whose C_2 is not determined, is reported so, with the reason.\n\n| set | Re_p | phi | C_1,par | C_2 | C_1,perp | gamma_a |\n|---|---|---|---|---|---|---|\n");
                let mut c1 = Vec::new();
                let mut c2 = Vec::new();
                let mut ga = Vec::new();
                let (mut c1p, mut c2p) = (Vec::new(), Vec::new());
                // every set's points, for the fit of all sets at once
                let (mut par_all, mut perp_all): (Vec<SetPoint>, Vec<SetPoint>) = (vec![], vec![]);
                let perp = groups(rows, "dv_perp_over_v_par");
                for (g, rs) in groups(rows, "dv_par_over_v_par") {
                    let (re, phi) = (rs[0].point.case.physics.re_p, rs[0].point.case.physics.phi);
                    let pts: Vec<(f64, f64, f64)> = rs
                        .iter()
                        .filter_map(|r| Some((r.point.x, r.value, err(r)?)))
                        .collect();
                    let pp: Vec<(f64, f64, f64)> = perp
                        .iter()
                        .find(|p| p.0 == g)
                        .map(|p| {
                            p.1.iter()
                                .filter_map(|r| Some((r.point.x, r.value, err(r)?)))
                                .collect()
                        })
                        .unwrap_or_default();
                    par_all.extend(pts.iter().map(|p| (re, phi, p.0, p.1, p.2)));
                    perp_all.extend(pp.iter().map(|p| (re, phi, p.0, p.1, p.2)));
                    let xmax = pts.iter().fold(0.0f64, |m, p| m.max(p.0));
                    match (segre_saturation(phi, &pts), segre_saturation(phi, &pp)) {
                        (Ok(a), Ok(b)) if set_undetermined(&a, &b, xmax).is_some() => {
                            md.push_str(&format!(
                                "| {g} | {re} | {phi} | undetermined: {} | - | - | - |\n",
                                set_undetermined(&a, &b, xmax).unwrap_or_default()
                            ))
                        }
                        (Ok(a), Ok(b)) => {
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
                        (a, b) => md.push_str(&format!(
                            "| {g} | {re} | {phi} | {} | - | {} | - |\n",
                            a.err().unwrap_or_default(),
                            b.err().unwrap_or_default()
                        )),
                    }
                }
                md.push_str("\n## Fit: a Re_p^b phi^c across the sets\n\n| function | a | b | c | reduced chi^2 |\n|---|---|---|---|---|\n");
                let mut laws: Vec<(&str, Option<Fit>)> = Vec::new();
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
                            power_law_row(&mut md, &mut js, "power_law", name, &f);
                            laws.push((name, Some(f)));
                        }
                        Err(e) => {
                            md.push_str(&format!("| {name} | {e} | | | |\n"));
                            laws.push((name, None));
                        }
                    }
                }
                eq20_all_sets(&par_all, &perp_all, &laws, &mut md, &mut js);
            }
        }
    }
    (md, Value::Array(js))
}

/// Why the per-set Eq. (20) fits of a set's parallel and perpendicular amplitudes (params
/// `[C₁, C₂]`, boxes up to `xmax`) do not determine `C₁` and `C₂`, if they do not: a fit that
/// did not converge, or a `C₂` far beyond the largest box or unknown to 100% (the amplitudes
/// do not saturate within the sizes run, and `C₁`, `C₂` are not determined separately).
fn set_undetermined(par: &Fit, perp: &Fit, xmax: f64) -> Option<String> {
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
    let unsaturated =
        |f: &Fit| f.params[1] > 10.0 * xmax || f.stderr[1].is_nan() || f.stderr[1] > f.params[1];
    if unsaturated(par) || unsaturated(perp) {
        why.push(format!(
            "the amplitudes do not saturate up to x = {xmax:.1}"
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
    let pm = |j: usize| format!("{:.4} ± {:.4}", f.params[j], f.stderr[j]);
    let chi2 = if f.reduced_chi2.is_finite() {
        format!("{:.2}", f.reduced_chi2)
    } else {
        "-".to_string()
    };
    md.push_str(&format!(
        "| {name} | {} | {} | {} | {chi2} |\n",
        pm(0),
        pm(1),
        pm(2)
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
    let law = |n: &str| laws.iter().find(|l| l.0 == n).and_then(|l| l.1.clone());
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
    md.push_str("\n## Fit: Eq. (20) with the power laws inside, all sets at once\n\nStarted from the power laws above (or from constant laws where fewer than four sets were determined), `C_1 = a Re_p^b phi^c` and `C_2` likewise inside Eq. (20) are fitted to every set's amplitudes together, which is where the iteration of Sec. III E ends (functions that fit all sets); gamma_a = C_1,par/C_1,perp is the ratio of the two C_1 laws. Standard errors of predictions use the full covariance of (ln a, b, c). Fig. 12 (`sedlbm reproduce fig12`) uses these.\n\n| function | a | b | c | reduced chi^2 |\n|---|---|---|---|---|\n");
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
        // ln γ_a = ln C₁,∥ − ln C₁,⊥: the two fits are of different data, their covariances add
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

/// Fig. 12 (reading S6): the functions fitted by the `eq20` study (its `summary.json` in
/// `eq20_dir`) against each run's amplitudes, each box against `L_s`.
fn eq20_closed_form(
    rows: &[ResultRow],
    preset: Preset,
    eq20_dir: &Path,
    md: &mut String,
    js: &mut Vec<Value>,
) {
    md.push_str("\n## Eq. (20) with the fitted functions\n\nSaturated amplitude `C_1,par(Re_p, phi) phi^(1/3)` (Eq. 20 with L >> L_s) against dV_par/<V_par> and against gamma_a(Re_p, phi) dV_perp/<V_par>; L_s = 2.5 C_2 interparticle separations. Standard errors propagate the power laws' parameter covariances; phi is each run's nominal value, as in eq20's fits.\n\n");
    let path = eq20_dir.join("summary.json");
    let summary = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok());
    let Some(summary) = summary else {
        md.push_str(&format!("Not available: {} does not exist; run `sedlbm reproduce eq20` with the same preset and `--out` first.\n", path.display()));
        return;
    };
    if summary["preset"] != preset.name() {
        md.push_str(&format!(
            "Not available: the eq20 study in {} ran with preset {}, this one with {}.\n",
            path.display(),
            summary["preset"],
            preset.name()
        ));
        return;
    }
    let fits = &summary["fits"];
    let laws: Vec<Option<PowerLaw>> = ["C_1,par", "gamma_a", "C_2"]
        .iter()
        .map(|f| PowerLaw::from_fits(fits, f))
        .collect();
    let [Some(c1), Some(gamma), Some(c2)] = [&laws[0], &laws[1], &laws[2]] else {
        md.push_str(&format!("Not available: the eq20 fit in {} left C_1,par, gamma_a or C_2 undetermined (see its report.md: the amplitudes of its runs must saturate within their box sizes).\n", path.display()));
        return;
    };
    md.push_str("| run | Re_p | phi_p | L / separation | L_s / separation | dV_par/<V_par> | C_1,par phi^(1/3) | ratio | gamma_a | gamma_a dV_perp/<V_par> | ratio |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    let value = |label: &str, q: &str| {
        rows.iter()
            .find(|r| r.point.label == label && r.quantity == q)
            .map(|r| (r.value, r.stderr))
    };
    let mut seen: Vec<&str> = Vec::new();
    for r in rows {
        let label = r.point.label.as_str();
        if seen.contains(&label) {
            continue;
        }
        seen.push(label);
        let (Some(par), Some(perp)) = (
            value(label, "dv_par_over_v_par"),
            value(label, "dv_perp_over_v_par"),
        ) else {
            continue;
        };
        let c = &r.point.case.physics;
        let cf = closed_form(c1, gamma, c2, c.re_p, c.phi);
        let x = separations(c.l_over_dp, c.phi);
        let (g, p) = (cf.gamma_a, perp);
        let product = g.0 * p.0;
        let scaled = (
            product,
            product.abs() * ((g.1 / g.0).powi(2) + (p.1 / p.0).powi(2)).sqrt(),
        );
        let size = if x < cf.saturation_x {
            " (box below L_s)"
        } else {
            ""
        };
        md.push_str(&format!(
            "| {label} | {} | {} | {x:.1}{size} | {:.1} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:.3} | {:.3} ± {:.3} | {:.4} ± {:.4} | {:.3} |\n",
            c.re_p, significant(r.phi, 4), cf.saturation_x, par.0, par.1,
            cf.saturated_par.0, cf.saturated_par.1, par.0 / cf.saturated_par.0,
            cf.gamma_a.0, cf.gamma_a.1, scaled.0, scaled.1, scaled.0 / cf.saturated_par.0
        ));
        js.push(
            json!({"fit": "eq20_closed_form", "run": label, "re_p": c.re_p, "phi": r.phi,
            "separations": x, "saturation_separations": cf.saturation_x,
            "dv_par_over_v_par": par.0, "dv_par_over_v_par_stderr": par.1,
            "saturated_par": cf.saturated_par.0, "saturated_par_stderr": cf.saturated_par.1,
            "gamma_a": cf.gamma_a.0, "gamma_a_stderr": cf.gamma_a.1,
            "scaled_dv_perp_over_v_par": scaled.0, "scaled_dv_perp_over_v_par_stderr": scaled.1}),
        );
    }
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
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
        assert_eq!(compact(0.005), "0.005");
        assert_eq!(compact(17.23547752025507), "17.24");
        assert_eq!(
            quoted("phi_p = 0.01, d_p/h = 0.1"),
            "\"phi_p = 0.01, d_p/h = 0.1\""
        );
        assert_eq!(quoted("plain"), "plain");
        assert_eq!(quoted("a \"b\", c"), "\"a \"\"b\"\", c\"");
    }
    use crate::cases::file::CaseFile;
    use crate::studies::Preset;

    /// Fig. 12's section: absent without an eq20 summary; with one, each run's amplitudes
    /// against the saturated form and the γ_a-scaled perpendicular amplitude.
    #[test]
    fn eq20_functions_against_amplitudes() {
        let point = Point {
            label: "r".into(),
            group: "g".into(),
            x: 0.01,
            case: tiny(0.05, 0.01),
            single: false,
        };
        let row = |quantity, value| ResultRow {
            point: &point,
            quantity,
            value,
            stderr: 0.01,
            converged: true,
            reference: None,
            phi: 0.01,
        };
        let rows = [
            row("dv_par_over_v_par", 0.5),
            row("dv_perp_over_v_par", 0.2),
        ];
        let dir = std::env::temp_dir().join(format!("sedlbm-eq20cf-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let (mut md, mut js) = (String::new(), Vec::new());
        eq20_closed_form(&rows, Preset::Quick, &dir, &mut md, &mut js);
        assert!(md.contains("Not available") && js.is_empty(), "{md}");
        std::fs::create_dir_all(&dir).unwrap();
        let law = |f: &str, a: f64| json!({"fit": "power_law", "function": f, "a": a, "a_stderr": 0.0, "b": 0.0, "b_stderr": 0.0, "c": 0.0, "c_stderr": 0.0});
        let summary = json!({"preset": "paper", "fits": [law("C_1,par", 2.0)]});
        std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
        let (mut md, mut js) = (String::new(), Vec::new());
        eq20_closed_form(&rows, Preset::Quick, &dir, &mut md, &mut js);
        assert!(md.contains("ran with preset") && js.is_empty(), "{md}");
        let summary = json!({"preset": "quick", "fits": [law("C_1,par", 2.0), law("gamma_a", 2.5), law("C_2", 10.0)]});
        std::fs::write(dir.join("summary.json"), summary.to_string()).unwrap();
        let (mut md, mut js) = (String::new(), Vec::new());
        eq20_closed_form(&rows, Preset::Quick, &dir, &mut md, &mut js);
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
        let _ = std::fs::remove_dir_all(&dir);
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
        let mut rows = Vec::new();
        for p in &s.points {
            let (re, phi) = (p.case.physics.re_p, p.case.physics.phi);
            for (q, c) in [
                ("dv_par_over_v_par", par(re, phi)),
                ("dv_perp_over_v_par", perp(re, phi)),
            ] {
                let value = amp(c, phi, p.x);
                rows.push(ResultRow {
                    point: p,
                    quantity: q,
                    value,
                    stderr: 1e-4 * value,
                    converged: true,
                    reference: None,
                    phi,
                });
            }
        }
        let (md, js) = fits(&s, &rows, Path::new("/nonexistent"));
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
            rows.iter()
                .filter(|r| r.quantity == q)
                .map(|r| {
                    (
                        r.point.case.physics.re_p,
                        r.point.case.physics.phi,
                        r.point.x,
                        r.value,
                        r.stderr,
                    )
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
        let sat: Vec<(f64, f64, f64)> = [17.0, 30.0, 50.0, 80.0, 120.0]
            .iter()
            .map(|&x| (x, 2.5 * phi.cbrt() * (1.0 - (-x / 40.0f64).exp()), 1e-3))
            .collect();
        let a = segre_saturation(phi, &sat).unwrap();
        assert!(a.converged, "{a:?}");
        assert_eq!(set_undetermined(&a, &a, 120.0), None);
        let stuck = Fit {
            converged: false,
            iterations: 500,
            ..a.clone()
        };
        let why = set_undetermined(&a, &stuck, 120.0).unwrap();
        assert_eq!(
            why,
            "the perpendicular fit did not converge (stopped after 500 iterations)"
        );
        let why = set_undetermined(&stuck, &a, 3.0).unwrap();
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
    }

    fn tiny(re: f64, phi: f64) -> CaseFile {
        let mut c = CaseFile::default();
        c.physics.re_p = re;
        c.physics.phi = phi;
        c.physics.l_over_dp = 32.0;
        c.numerics.steps_per_stokes = 10.0;
        c.run.duration_stokes = 20.0;
        c.run.sample_every_stokes = 1.0;
        c.run.checkpoint_every_stokes = 2.0;
        c
    }

    /// Two points and a single-particle run: the report holds both quantities per point with the
    /// reference, and a second invocation recomputes nothing.
    #[test]
    fn a_study_runs_reports_and_is_not_recomputed() {
        let mut single = tiny(0.05, 0.01);
        single.physics.particles = Some(1);
        let study = Study {
            name: "fig5",
            title: "test",
            preset: Preset::Quick,
            x_name: "phi_p",
            quantities: crate::studies::study("fig5", Preset::Quick)
                .unwrap()
                .quantities,
            points: vec![
                Point {
                    label: "a".into(),
                    group: "g".into(),
                    x: 0.01,
                    case: tiny(0.05, 0.01),
                    single: false,
                },
                Point {
                    label: "b".into(),
                    group: "g".into(),
                    x: 0.02,
                    case: tiny(0.05, 0.02),
                    single: false,
                },
                Point {
                    label: "s".into(),
                    group: "g".into(),
                    x: 0.0,
                    case: single,
                    single: true,
                },
            ],
            changes: vec!["tiny".into()],
            runs_of: "fig5",
            fits: vec![FitKind::RichardsonZaki("v_par_over_v1")],
        };
        let out = std::env::temp_dir().join(format!("sedlbm-study-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let never = || None;
        let quiet = |_: &str| {};
        let outcome = reproduce(&study, &out, 2, &never, &quiet).unwrap();
        assert!(matches!(outcome, StudyOutcome::Completed { .. }));
        let dir = out.join("fig5");
        let summary: Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        let points = summary["points"].as_array().unwrap();
        assert_eq!(points.len(), 4);
        for p in points {
            assert!(p["value"].as_f64().unwrap() > 0.5, "{p}");
            assert!(p["stderr"].as_f64().is_some(), "{p}");
            assert_eq!(p["reference_source"], "Richardson-Zaki n=4.65");
            assert_eq!(p["window_stokes"], json!([10.0, 20.0]));
        }
        for f in [
            "report.md",
            "results.csv",
            "v_par_over_vt.png",
            "v_par_over_v1.svg",
        ] {
            assert!(dir.join(f).exists(), "{f}");
        }
        // two points cannot determine k and n: the fit section says so instead of a number
        let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
        assert!(
            report.contains("2 data points cannot fit 2 parameters"),
            "{report}"
        );
        let stamp = |l: &str| {
            std::fs::metadata(dir.join("runs").join(l).join("summary.json"))
                .unwrap()
                .modified()
                .unwrap()
        };
        let before = stamp("a");
        reproduce(&study, &out, 1, &never, &quiet).unwrap();
        assert_eq!(stamp("a"), before, "a finished run was recomputed");
        std::fs::remove_dir_all(&out).unwrap();
    }
}
