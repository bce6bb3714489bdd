//! Running a study ([`crate::studies`]): every point is a run folder under
//! `OUT/STUDY/runs/LABEL` (a finished run is never recomputed, an interrupted one resumes from
//! its checkpoint), independent points run in parallel (`jobs`), and the study's results are
//! written as `summary.json`, `results.csv`, `report.md` and one plot per quantity.

use super::atomic;
use super::plots;
use super::progress::{LogMode, Progress};
use super::run::{run_case, RunOptions, RunOutcome};
use crate::studies::fit_report::{fit_report, significant, Eq20Summary, FitReport, PointResult};
use crate::studies::prediction::predicted_exponent;
use crate::studies::{quantity, ratio, FitKind, Point, Study};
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

/// The run folder of a point under the folder of the study that holds its runs.
pub(crate) fn run_dir(study_dir: &Path, p: &Point) -> PathBuf {
    study_dir.join("runs").join(&p.label)
}

fn read_summary(dir: &Path) -> Option<Value> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// What a point's run folder holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FolderState {
    /// Nothing of this run yet (or a run that stopped before its first checkpoint).
    Empty,
    /// A checkpoint to resume from.
    Resumable,
    /// The finished run (its `summary.json`).
    Finished,
}

/// The state of the run folder `dir` of a point with `case`; an error when the folder holds a
/// run of another case (say, of the other preset), which is never taken for this one.
pub fn folder_state(
    dir: &Path,
    case: &crate::cases::file::CaseFile,
) -> Result<FolderState, String> {
    let resolved = dir.join(super::run::RESOLVED_CASE);
    let finished = read_summary(dir).is_some();
    if resolved.exists() {
        let there = crate::cases::file::CaseFile::read(&resolved).map_err(|e| e.to_string())?;
        let same_run = |a: &crate::cases::file::CaseFile| {
            (
                a.physics_fingerprint(),
                a.run.average_from(),
                a.run.sample_every_stokes,
            )
        };
        let longer = there.run.duration_stokes >= case.run.duration_stokes;
        if same_run(&there) != same_run(case) || (finished && !longer) {
            // the one difference an older build's folder can have (issue #15): name the fix
            let mut with_ghosts = case.clone();
            with_ghosts.numerics.ghost_relaxation = there.numerics.ghost_relaxation;
            if there.numerics.ghost_relaxation != case.numerics.ghost_relaxation
                && same_run(&there) == same_run(&with_ghosts)
            {
                return Err(format!(
                    "{} holds a run made with numerics.ghost_relaxation = \"{name}\" (\"fixed\" was the only reading before issue #15); add --set numerics.ghost_relaxation={name} to the study (or to its study.json settings) to reuse it, or use another --out folder",
                    dir.display(),
                    name = match there.numerics.ghost_relaxation {
                        crate::fluid::GhostRelaxation::Fixed => "fixed",
                        crate::fluid::GhostRelaxation::StepInvariant => "step_invariant",
                    }
                ));
            }
            return Err(format!(
                "{} holds a run of another case (another preset?); use another --out folder or remove it",
                dir.display()
            ));
        }
    }
    Ok(if finished {
        FolderState::Finished
    } else if super::ranks::has_checkpoint(dir) {
        FolderState::Resumable
    } else {
        FolderState::Empty
    })
}

/// Runs one point to its end (or to a signal); `Ok(None)` when it finished.
fn run_point(
    study_dir: &Path,
    p: &Point,
    threads: usize,
    stop: &(dyn Fn() -> Option<i32> + Sync),
) -> Result<Option<i32>, String> {
    let dir = run_dir(study_dir, p);
    let state = folder_state(&dir, &p.case)?;
    if state == FolderState::Finished {
        return Ok(None);
    }
    let resume = state == FolderState::Resumable;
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
    Manifest::of(study).write(&study_dir)?;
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

/// The file in a study's folder that names the study, its preset and its runs, so that
/// `sedlbm collect` can rebuild the study and check the runs against it.
pub const MANIFEST: &str = "study.json";

/// The contents of a study's [`MANIFEST`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    /// The study's name.
    pub study: String,
    /// Its preset.
    pub preset: String,
    /// The study whose run folders hold its runs.
    pub runs_of: String,
    /// The labels of its runs (their folders under `RUNS_OF/runs/`).
    pub runs: Vec<String>,
    /// The `--set KEY=VALUE` settings applied to every run (none in a manifest written before
    /// they existed).
    #[serde(default)]
    pub settings: Vec<String>,
}

impl Manifest {
    /// The manifest of `study`.
    pub fn of(study: &Study) -> Self {
        Self {
            study: study.name.to_string(),
            preset: study.preset.name().to_string(),
            runs_of: study.runs_of.to_string(),
            runs: study.points.iter().map(|p| p.label.clone()).collect(),
            settings: study.settings.iter().map(|s| s.text.clone()).collect(),
        }
    }

    /// Writes it into the study's folder.
    pub fn write(&self, study_dir: &Path) -> Result<(), String> {
        let path = study_dir.join(MANIFEST);
        let value = serde_json::to_value(self).expect("a manifest serialises");
        atomic::write_json(&path, &value).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Reads the manifest of the study folder `study_dir`.
    pub fn read(study_dir: &Path) -> Result<Self, String> {
        let path = study_dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            format!(
                "{}: {e} (not a study folder written by `sedlbm reproduce`?)",
                path.display()
            )
        })?;
        serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Checks that `study` (rebuilt from the manifest by this binary) has the runs the manifest
    /// names: a binary whose study differs would report on other runs.
    pub fn check(&self, study: &Study) -> Result<(), String> {
        let mine = Self::of(study);
        if mine != *self {
            return Err(format!(
                "the study {} ({} preset) of this sedlbm has the runs [{}] in {}, but the folder's manifest names [{}] in {}: collect with the sedlbm that wrote it",
                mine.study,
                mine.preset,
                mine.runs.join(", "),
                mine.runs_of,
                self.runs.join(", "),
                self.runs_of
            ));
        }
        Ok(())
    }
}

/// Writes the report of `study` into `out/STUDY` from its run folders under `out/RUNS_OF/runs`
/// (the report [`reproduce`] writes), for runs that ran elsewhere, e.g. as the tasks of a
/// cluster's job array ([`super::cluster`]). Every run must have finished: the error lists
/// those that have not. With `partial`, the report is written from the finished runs alone
/// (a suspension run whose single-particle run has not finished is left out with it) and
/// names the runs it leaves out; the study's manifest stays the whole study's.
pub fn collect(study: &Study, out: &Path, partial: bool) -> Result<Vec<PathBuf>, String> {
    let began = Instant::now();
    let study_dir = out.join(study.name);
    let runs_root = out.join(study.runs_of);
    // each folder's state once, so that a run finishing meanwhile is either in or out
    let states = study
        .points
        .iter()
        .map(|p| folder_state(&run_dir(&runs_root, p), &p.case))
        .collect::<Result<Vec<_>, _>>()?;
    let mut unfinished = Vec::new();
    for (p, state) in study.points.iter().zip(&states) {
        match state {
            FolderState::Finished => {}
            FolderState::Resumable => {
                unfinished.push(format!("{} (stopped at a checkpoint)", p.label))
            }
            FolderState::Empty => unfinished.push(format!("{} (not started)", p.label)),
        }
    }
    if !unfinished.is_empty() && !partial {
        return Err(format!(
            "{} of the {} runs of {} have not finished: {} (`sedlbm collect --partial` reports the finished ones)",
            unfinished.len(),
            study.points.len(),
            study.name,
            unfinished.join(", ")
        ));
    }
    let mut kept = study.clone();
    if !unfinished.is_empty() {
        // by label: the retained points are the clone's
        let done: std::collections::HashSet<&str> = study
            .points
            .iter()
            .zip(&states)
            .filter(|(_, s)| **s == FolderState::Finished)
            .map(|(p, _)| p.label.as_str())
            .collect();
        let finished = |p: &Point| done.contains(p.label.as_str());
        // a finished suspension run is left out with its unfinished single-particle run
        let waiting: Vec<String> = study
            .points
            .iter()
            .filter(|p| {
                !p.single
                    && finished(p)
                    && study
                        .points
                        .iter()
                        .any(|q| q.single && q.normalises(p) && !finished(q))
            })
            .map(|p| format!("{} (waits for its single-particle run)", p.label))
            .collect();
        kept.points.retain(|p| {
            finished(p)
                && (p.single
                    || study
                        .points
                        .iter()
                        .filter(|q| q.single && q.normalises(p))
                        .all(finished))
        });
        kept.left_out = unfinished.into_iter().chain(waiting).collect();
        if kept.points.iter().all(|p| p.single) {
            return Err(format!(
                "no suspension run of {} has finished with its single-particle run",
                study.name
            ));
        }
    }
    super::run::check_writable(&study_dir).map_err(|e| e.to_string())?;
    Manifest::of(study).write(&study_dir)?;
    write_report(&kept, &runs_root, &study_dir, began.elapsed().as_secs_f64())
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

fn result_rows<'a>(study: &'a Study, study_dir: &Path) -> Result<Vec<ResultRow<'a>>, String> {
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
                    .find(|q| q.normalises(p))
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

/// The rows of each point as the fits read them (a point's rows are adjacent).
fn fit_points(rows: &[ResultRow]) -> Vec<PointResult> {
    rows.chunk_by(|a, b| std::ptr::eq(a.point, b.point))
        .map(|rs| {
            let (p, c) = (rs[0].point, &rs[0].point.case.physics);
            PointResult {
                label: p.label.clone(),
                group: p.group.clone(),
                re_p: c.re_p,
                phi: c.phi,
                phi_actual: rs[0].phi,
                l_over_dp: c.l_over_dp,
                x: p.x,
                values: rs
                    .iter()
                    .map(|r| (r.quantity, (r.value, r.stderr)))
                    .collect(),
            }
        })
        .collect()
}

/// The `eq20` study's summary beside this study's folder `dir` (other studies' results lie
/// beside it), read only for a study whose fits compare against it.
fn eq20_summary(study: &Study, dir: &Path) -> Eq20Summary {
    let eq20_dir = dir.parent().unwrap_or(dir).join("eq20");
    let wanted = study.fits.contains(&FitKind::Eq20ClosedForm);
    Eq20Summary {
        location: eq20_dir.join("summary.json").display().to_string(),
        // a partial eq20 report (`collect --partial`) is no fit to compare against
        contents: wanted
            .then(|| read_summary(&eq20_dir))
            .flatten()
            .filter(|s| s["left_out"].as_array().is_none_or(|a| a.is_empty())),
    }
}

fn write_report(
    study: &Study,
    runs_root: &Path,
    dir: &Path,
    wall_s: f64,
) -> Result<Vec<PathBuf>, String> {
    let rows = result_rows(study, runs_root)?;
    let FitReport {
        markdown: fit_md,
        json: fit_json,
    } = fit_report(study, &fit_points(&rows), &eq20_summary(study, dir));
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
        "wall_s": wall_s, "quick_preset_changes": study.changes, "left_out": study.left_out, "points": points,
        "settings": study.settings.iter().map(|s| s.text.clone()).collect::<Vec<_>>(),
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
    if !study.settings.is_empty() {
        md.push_str("Set for every run (`--set`): ");
        let texts: Vec<String> = study
            .settings
            .iter()
            .map(|s| format!("`{}`", s.text))
            .collect();
        md.push_str(&texts.join(", "));
        md.push_str(".\n\n");
    }
    if !study.left_out.is_empty() {
        md.push_str(&format!(
            "**A partial report**: {} run(s) had not finished and are left out: {}.\n\n",
            study.left_out.len(),
            study.left_out.join(", ")
        ));
    }
    md.push_str(&readings_line(study));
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

/// The readings of the buoyancy, hindrance and compensation the study's runs use, with the
/// exponent each set of them predicts (a line per distinct set; `verification/README.md` S4).
fn readings_line(study: &Study) -> String {
    let mut seen: Vec<(String, String)> = Vec::new();
    for p in study.points.iter().filter(|p| !p.single) {
        let pr = predicted_exponent(&p.case);
        let n = match pr.unsteady {
            None => format!(
                "predicted n = {:.3} in the zero-volume-flux frame, {:.3} relative to the mean fluid velocity",
                pr.zero_volume_flux, pr.mean_fluid
            ),
            Some(why) => format!("no steady state: {why}"),
        };
        if !seen.iter().any(|s| s.0 == pr.readings) {
            seen.push((pr.readings, n));
        }
    }
    let mut md = String::from("Readings of the runs (the exponent they predict for a uniform suspension in steady Stokes settling, verification/README.md S4):\n\n");
    for (r, n) in seen {
        md.push_str(&format!("* {r}: {n}\n"));
    }
    md.push('\n');
    md
}

fn finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run folder of an older build (its resolved case has no `ghost_relaxation`, so it
    /// ran with the fixed factors) is refused for a step-invariant point with the setting that
    /// reuses it named, and taken when the point asks for `fixed`.
    #[test]
    fn an_older_builds_folder_names_the_ghost_setting() {
        let dir = std::env::temp_dir().join(format!("sedlbm-ghosts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut case = CaseFile::default();
        case.numerics.steps_per_stokes = 20.0;
        let text = toml::to_string(&case)
            .unwrap()
            .replace("ghost_relaxation = \"step_invariant\"\n", "");
        std::fs::write(
            dir.join(super::super::run::RESOLVED_CASE),
            format!("{text}\n[derived]\nnu = 0.03\n"),
        )
        .unwrap();
        let err = folder_state(&dir, &case).unwrap_err();
        assert!(
            err.contains("--set numerics.ghost_relaxation=fixed"),
            "{err}"
        );
        case.numerics.ghost_relaxation = crate::fluid::GhostRelaxation::Fixed;
        assert!(folder_state(&dir, &case).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn compact_numbers_and_quoted_fields() {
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
            settings: Vec::new(),
            left_out: Vec::new(),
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

    /// `--set`: the settings reach every run, the manifest carries them, and the study that
    /// `sedlbm collect` rebuilds from it has the same runs; a key the study varies is refused.
    #[test]
    fn a_manifest_carries_the_settings_and_collect_rebuilds_them() {
        use crate::cases::settings::Setting;
        use crate::particles::closures::StressGradientGravity;
        let text = "physics.closures.stress_gradient_gravity=domain_average";
        let fig13 = || crate::studies::study("fig13", Preset::Quick).unwrap();
        let s = fig13()
            .with_settings(&[Setting::parse(text).unwrap()])
            .unwrap();
        assert!(s
            .points
            .iter()
            .all(|p| p.case.physics.closures.stress_gradient_gravity
                == StressGradientGravity::DomainAverage));
        let m = Manifest::of(&s);
        assert_eq!(m.settings, [text]);
        let back: Manifest = serde_json::from_str(&serde_json::to_string(&m).unwrap()).unwrap();
        let settings: Vec<Setting> = back
            .settings
            .iter()
            .map(|t| Setting::parse(t).unwrap())
            .collect();
        let rebuilt = crate::studies::study(&back.study, Preset::parse(&back.preset).unwrap())
            .unwrap()
            .with_settings(&settings)
            .unwrap();
        back.check(&rebuilt).unwrap();
        assert!(
            back.check(&fig13()).is_err(),
            "the settings are part of the manifest"
        );
        let old: Manifest = serde_json::from_str(
            r#"{"study":"fig13","preset":"quick","runs_of":"fig13","runs":[]}"#,
        )
        .unwrap();
        assert!(old.settings.is_empty());
        let e = fig13()
            .with_settings(&[Setting::parse("physics.phi=0.01").unwrap()])
            .unwrap_err();
        assert!(e.contains("varies physics.phi"), "{e}");
        let e = fig13()
            .with_settings(&[Setting::parse("physics.closures.lift=sideways").unwrap()])
            .unwrap_err();
        assert!(e.contains("unknown variant"), "{e}");
    }
}
