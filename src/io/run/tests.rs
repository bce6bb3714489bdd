//! A run folder written on 1, 2 and 4 in-process ranks ([`ThreadRank`]), with one of them
//! interrupted by a signal on one rank and resumed: every file but the checkpoints is the
//! same bytes, and `summary.json` and `case.resolved.toml` differ only in the wall times and
//! the rank count (issue #19 items 1–3; `verification/mpi.rs` does the same under `mpirun`).

use super::*;
use crate::coupling::thread_ranks::ThreadRank;
use crate::io::progress::LogMode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// 16³ nodes, 800 particles, 60 steps: samples every 10, checkpoints every 20, VTK every 30.
fn case() -> CaseFile {
    let mut c = CaseFile::default();
    c.physics.re_p = 0.6;
    c.physics.l_over_dp = 64.0;
    c.physics.particles = Some(800);
    c.numerics.steps_per_stokes = 100.0;
    c.run.duration_stokes = 0.6;
    c.run.average_from_stokes = Some(0.2);
    c.run.sample_every_stokes = 0.1;
    c.run.checkpoint_every_stokes = 0.2;
    c.run.output_every_stokes = Some(0.3);
    c
}

/// Runs `file` into `out` on `size` ranks (1: one process); rank `signalled` receives SIGTERM
/// at its `at`-th poll, if given. Rank 0's outcome.
fn on_ranks(
    file: &CaseFile,
    out: &Path,
    size: usize,
    resume: bool,
    signal: Option<(usize, usize)>,
) -> Result<RunOutcome, RunError> {
    let go = |ranks: RunRanks| {
        let polls = AtomicUsize::new(0);
        let me = ranks.rank();
        let stop = move || {
            let k = polls.fetch_add(1, Ordering::Relaxed) + 1;
            signal.and_then(|(r, at)| (r == me && k >= at).then_some(15))
        };
        run_case_on_ranks(
            file,
            out,
            RunOptions {
                resume,
                stop: &stop,
                progress: Progress::new(LogMode::Quiet),
            },
            &ranks,
        )
    };
    if size == 1 {
        return go(RunRanks::single());
    }
    std::thread::scope(|s| {
        let handles: Vec<_> = ThreadRank::ranks(size)
            .into_iter()
            .map(|r| s.spawn(move || go(RunRanks::new(Some(Arc::new(r))))))
            .collect();
        let mut results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
        results.swap_remove(0)
    })
}

#[test]
fn ranks_write_the_folder_of_one_process() {
    let root = std::env::temp_dir().join(format!("sedlbm-run-ranks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let file = case();
    let one = root.join("one");
    let Ok(RunOutcome::Completed(summary)) = on_ranks(&file, &one, 1, false, None) else {
        panic!("one process did not complete");
    };
    assert_eq!(summary.ranks, 1);
    let whole = rank_independent_files(&one).unwrap();
    for name in [
        "timeseries.csv",
        "summary.json",
        "correlation.csv",
        "histogram.csv",
        "velocities.csv",
        "microstructure_series.csv",
        "vtk/fluid_000000030.vti",
        "vtk/particles_000000060.vtp",
        "fluid.pvd",
        "timeseries.png",
    ] {
        assert!(
            whole.contains_key(Path::new(name)),
            "{name}: {:?}",
            whole.keys()
        );
    }
    assert_eq!(
        std::str::from_utf8(&whole[Path::new("timeseries.csv")])
            .unwrap()
            .lines()
            .count(),
        7
    );
    for size in [2, 4] {
        let dir = root.join(format!("ranks{size}"));
        let Ok(RunOutcome::Completed(s)) = on_ranks(&file, &dir, size, false, None) else {
            panic!("{size} ranks did not complete");
        };
        assert_eq!((s.ranks, &s.state_hash), (size, &summary.state_hash));
        let resolved = std::fs::read_to_string(dir.join(RESOLVED_CASE)).unwrap();
        assert!(
            resolved.contains(&format!("\nranks = {size}\n")),
            "{resolved}"
        );
        let got = rank_independent_files(&dir).unwrap();
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            whole.keys().collect::<Vec<_>>()
        );
        assert_eq!(
            first_difference(&one, &dir, &[]).unwrap(),
            None,
            "{size} ranks"
        );
    }
    // 2 ranks, SIGTERM on rank 1 only, at its 25th step: both stop after step 25 with their
    // checkpoints; another rank count cannot resume them; 2 ranks resume to the same folder
    let cut = root.join("cut");
    let stopped = on_ranks(&file, &cut, 2, false, Some((1, 25)));
    assert!(
        matches!(
            stopped,
            Ok(RunOutcome::Interrupted {
                step: 25,
                signal: 15
            })
        ),
        "{stopped:?}"
    );
    assert!(cut
        .join(crate::io::ranks::checkpoint_name(1, 2, 25))
        .exists());
    assert!(!cut
        .join(crate::io::ranks::checkpoint_name(1, 2, 20))
        .exists());
    for size in [1, 4] {
        let err = on_ranks(&file, &cut, size, true, None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("checkpoints of 2 rank(s)") && err.contains("mpirun -np 2"),
            "{err}"
        );
    }
    let err = on_ranks(&file, &cut, 2, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("holds a run already"), "{err}");
    assert!(matches!(
        on_ranks(&file, &cut, 2, true, None),
        Ok(RunOutcome::Completed(_))
    ));
    assert_eq!(first_difference(&one, &cut, &[]).unwrap(), None, "resumed");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_failure_on_one_rank_stops_all_with_its_message() {
    let root = std::env::temp_dir().join(format!("sedlbm-run-fault-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    // rank 0 cannot write the folder (a file stands where it should be): every rank stops
    std::fs::create_dir_all(&root).unwrap();
    let blocked = root.join("blocked");
    std::fs::write(&blocked, b"").unwrap();
    let err = on_ranks(&case(), &blocked, 2, false, None).unwrap_err();
    assert!(
        matches!(
            &err,
            RunError::OnRank {
                rank: 0,
                size: 2,
                simulation: false,
                ..
            }
        ) && err.to_string().starts_with("rank 0 of 2: cannot write to"),
        "{err}"
    );
    // a run that goes unstable (the explicit integrator at a response time of 0.47 steps,
    // as in verification/run_control.rs): every rank stops with the first failing rank's
    // simulation error, which names the checkpoints kept
    let mut unstable = CaseFile::default();
    unstable.physics.l_over_dp = 48.0;
    unstable.numerics.steps_per_stokes = 34.0;
    unstable.numerics.integrator = crate::particles::motion::Integrator::ExplicitRk2;
    unstable.run.duration_stokes = 50.0;
    unstable.run.sample_every_stokes = 1.0;
    unstable.run.checkpoint_every_stokes = 1.0;
    let err = on_ranks(&unstable, &root.join("unstable"), 2, false, None).unwrap_err();
    let text = err.to_string();
    assert!(err.is_simulation(), "{text}");
    assert!(
        text.starts_with("rank ")
            && text.contains(" of 2: step ")
            && text.contains("stability speed")
            && text.contains("the last good checkpoints of the 2 ranks are kept"),
        "{text}"
    );
    std::fs::remove_dir_all(&root).unwrap();
}
