//! `determinism/ranks/run_folder/{2,4,resumed}` (issue #19): `sedlbm run`'s folder of a small
//! case with VTK output, written on 2 and on 4 ranks (threads of this process talking through
//! the channels of [`crate::coupling::thread_ranks::ThreadRank`], the calls of the MPI
//! communicator), holds the files of the one-process folder byte for byte — time series,
//! window statistics, correlation, histograms, velocities, microstructure, VTK, plots —
//! `summary.json` and `case.resolved.toml` but for the wall times and the rank count
//! ([`crate::io::run::rank_independent_files`]); so does a 2-rank run that a SIGTERM on rank 1
//! alone stopped after step 25 and that was resumed from the per-rank checkpoints. Each row
//! counts the files of the one-process folder that the other lacks or holds otherwise: 0.

use crate::cases::file::CaseFile;
use crate::io::run::{rank_independent_files, run_on_thread_ranks, RunOutcome};
use crate::verification::{Case, Row, Suite};
use std::path::Path;

/// 16³ nodes, 1 200 particles, 50 steps: samples every 5, checkpoints every 20, VTK every 25
/// (also the case of the run-folder tests of [`crate::io::run`]).
pub fn case() -> CaseFile {
    let mut c = CaseFile::default();
    c.physics.re_p = 0.3;
    c.physics.l_over_dp = 64.0;
    c.physics.particles = Some(1200);
    c.physics.seed = 5;
    c.numerics.steps_per_stokes = 100.0;
    c.run.duration_stokes = 0.5;
    c.run.average_from_stokes = Some(0.2);
    c.run.sample_every_stokes = 0.05;
    c.run.checkpoint_every_stokes = 0.2;
    c.run.output_every_stokes = Some(0.25);
    c
}

/// Files of `one` that `other` lacks or holds otherwise (infinite where `one` cannot be read
/// or lacks the files the comparison is about).
fn differing_files(one: &Path, other: &Path) -> f64 {
    let Ok(a) = rank_independent_files(one) else {
        return f64::INFINITY;
    };
    let wanted = [
        "timeseries.csv",
        "correlation.csv",
        "vtk/fluid_000000050.vti",
        "timeseries.png",
    ];
    if !wanted.iter().all(|w| a.contains_key(Path::new(w))) {
        return f64::INFINITY;
    }
    let b = rank_independent_files(other).unwrap_or_default();
    a.iter()
        .filter(|(name, bytes)| b.get(*name) != Some(*bytes))
        .count() as f64
}

/// The quick-suite case.
pub fn cases() -> Vec<Case> {
    let name = "determinism/ranks/run_folder".to_string();
    let ids: Vec<String> = ["2", "4", "resumed"]
        .iter()
        .map(|r| format!("{name}/{r}"))
        .collect();
    let rows = ids.clone();
    vec![Case::new(name, ids, Suite::Quick, move |_| {
        let file = case();
        let root =
            std::env::temp_dir().join(format!("sedlbm-verify-run-folder-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dir = |n: &str| root.join(n);
        let done = |r: Result<RunOutcome, _>| matches!(r, Ok(RunOutcome::Completed(_)));
        let mut measured = vec![f64::INFINITY; 3];
        if done(run_on_thread_ranks(&file, &dir("1"), 1, false, None)) {
            for (k, size) in [2, 4].into_iter().enumerate() {
                let out = dir(&size.to_string());
                if done(run_on_thread_ranks(&file, &out, size, false, None)) {
                    measured[k] = differing_files(&dir("1"), &out);
                }
            }
            let cut = dir("cut");
            let stopped = run_on_thread_ranks(&file, &cut, 2, false, Some((1, 25)));
            if matches!(stopped, Ok(RunOutcome::Interrupted { step: 25, .. }))
                && done(run_on_thread_ranks(&file, &cut, 2, true, None))
            {
                measured[2] = differing_files(&dir("1"), &cut);
            }
        }
        let _ = std::fs::remove_dir_all(&root);
        let what = [
            "files of the 1-rank run folder (16^3, 1200 particles, VTK) that differ on 2 ranks",
            "files of the 1-rank run folder that differ on 4 ranks",
            "files that differ on 2 ranks stopped by SIGTERM on rank 1 at step 25, resumed",
        ];
        rows.iter()
            .zip(what)
            .zip(measured)
            .map(|((id, q), m)| Row::within(id.clone(), q, m, 0.0, 0.0).with_kernel("fast"))
            .collect()
    })]
}
