//! A run folder written on 1, 2 and 4 in-process ranks ([`run_on_thread_ranks`]), with one of them
//! interrupted by a signal on one rank and resumed: every file but the checkpoints is the
//! same bytes, and `summary.json` and `case.resolved.toml` differ only in the wall times and
//! the rank count (issue #19 items 1–3; `verification/mpi.rs` does the same under `mpirun`).

use super::*;

/// The case of `determinism/ranks/run_folder`: 16³ nodes, 1 200 particles, 50 steps, samples
/// every 5, checkpoints every 20, VTK every 25.
fn case() -> CaseFile {
    crate::verification::kernels::run_folder_ranks::case()
}

#[test]
fn ranks_write_the_folder_of_one_process() {
    let root = std::env::temp_dir().join(format!("sedlbm-run-ranks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let file = case();
    let one = root.join("one");
    let Ok(RunOutcome::Completed(summary)) = run_on_thread_ranks(&file, &one, 1, false, None)
    else {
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
        "vtk/fluid_000000025.vti",
        "vtk/particles_000000050.vtp",
        "fluid.pvd",
        "timeseries.png",
        "microstructure_series.png",
        "pair_distribution.png",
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
        11
    );
    for size in [2, 4] {
        let dir = root.join(format!("ranks{size}"));
        let Ok(RunOutcome::Completed(s)) = run_on_thread_ranks(&file, &dir, size, false, None)
        else {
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
    let stopped = run_on_thread_ranks(&file, &cut, 2, false, Some((1, 25)));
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
        let err = run_on_thread_ranks(&file, &cut, size, true, None)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("checkpoints of 2 rank(s)") && err.contains("mpirun -np 2"),
            "{err}"
        );
    }
    let err = run_on_thread_ranks(&file, &cut, 2, false, None)
        .unwrap_err()
        .to_string();
    assert!(err.contains("holds a run already"), "{err}");
    assert!(matches!(
        run_on_thread_ranks(&file, &cut, 2, true, None),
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
    let err = run_on_thread_ranks(&case(), &blocked, 2, false, None).unwrap_err();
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
    let err = run_on_thread_ranks(&unstable, &root.join("unstable"), 2, false, None).unwrap_err();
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
