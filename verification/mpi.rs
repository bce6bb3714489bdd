//! Rank-count independence under MPI (issue #7, item 3; `mpi` feature only): the 48³ case
//! with 20 000 particles stepped 500 times by `mpirun -np 1`, `-np 2` and `-np 4`
//! (oversubscribed on 2 cores, one thread per rank) writes the same particle positions and
//! velocities and the same statistics, bit for bit (the files are compared as text, every
//! double written in its shortest exact form) and the same state fingerprint; so does a
//! 2-rank run stopped at step 250 and resumed from its per-rank checkpoints.
//!
//! `sedlbm run` on the ranks (issue #19): the 32³ case with 4 000 particles run into a folder
//! by `mpirun -np 1, 2, 4` writes the same folder — time series, window statistics,
//! correlation, histograms, velocities, microstructure, VTK, plots — byte for byte, but for
//! the wall times and the rank count ([`rank_independent_files`]); so does a 2-rank run
//! extended from a shorter one by `--resume`; 4 ranks cannot resume the 2-rank checkpoints.

use sedlbm::io::run::{first_difference, rank_independent_files};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_sedlbm");

/// 48³ nodes (`L/d_p = 192`, `d_p/h = 0.25`), 20 000 random particles.
const CASE: &str = "[physics]\nre_p = 0.6\nl_over_dp = 192\nparticles = 20000\nseed = 7\n[numerics]\nsteps_per_stokes = 100\nkernel = \"fast\"\n";

/// `mpirun --oversubscribe -np NP sedlbm --threads 1 ARGS...`.
fn mpirun(np: usize, args: &[&std::ffi::OsStr]) -> Output {
    Command::new("mpirun")
        .args([
            "--oversubscribe",
            "-np",
            &np.to_string(),
            BIN,
            "--threads",
            "1",
        ])
        .args(args)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("mpirun (install openmpi-bin)")
}

fn run(np: usize, case: &Path, out: &Path, extra: &[&str]) {
    let mut args: Vec<&std::ffi::OsStr> = vec!["trajectories".as_ref(), case.as_os_str()];
    args.extend([
        "--every".as_ref(),
        "50".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    args.extend(extra.iter().map(std::ffi::OsStr::new));
    let o = mpirun(np, &args);
    assert!(
        o.status.success(),
        "np {np}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn one_two_and_four_ranks_write_the_same_bits() {
    let root: PathBuf = std::env::temp_dir().join(format!("sedlbm-mpi-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let case = root.join("case.toml");
    std::fs::write(&case, CASE).unwrap();
    let read =
        |np: usize, f: &str| std::fs::read_to_string(root.join(format!("np{np}")).join(f)).unwrap();
    for np in [1, 2, 4] {
        run(
            np,
            &case,
            &root.join(format!("np{np}")),
            &["--steps", "500"],
        );
    }
    // 2 ranks stopped at step 250 and resumed from their checkpoints
    let cut = root.join("cut");
    run(
        2,
        &case,
        &cut,
        &["--steps", "250", "--checkpoint-every", "50"],
    );
    run(2, &case, &cut, &["--steps", "500", "--resume"]);
    let particles = read(1, "particles.csv");
    assert_eq!(particles.lines().count(), 20_001);
    let stats = read(1, "statistics.csv");
    assert_eq!(stats.lines().count(), 11);
    for np in [2, 4] {
        assert!(
            read(np, "particles.csv") == particles,
            "np {np}: particles differ"
        );
        assert!(
            read(np, "statistics.csv") == stats,
            "np {np}: statistics differ"
        );
        let timing: serde_json::Value = serde_json::from_str(&read(np, "timing.json")).unwrap();
        assert_eq!(timing["ranks"], np);
        let one: serde_json::Value = serde_json::from_str(&read(1, "timing.json")).unwrap();
        assert_eq!(
            timing["state_hash"], one["state_hash"],
            "np {np}: state hash"
        );
        assert!(timing["doubles_sent_per_step"].as_f64().unwrap() > 0.0);
    }
    let resumed = |f: &str| std::fs::read_to_string(cut.join(f)).unwrap();
    assert!(
        resumed("particles.csv") == particles,
        "resumed: particles differ"
    );
    assert!(
        resumed("statistics.csv") == stats,
        "resumed: statistics differ"
    );
    std::fs::remove_dir_all(&root).unwrap();
}

/// 32³ nodes (`L/d_p = 128`), 4 000 particles, 300 steps: samples every 25, VTK every 150.
const RUN_CASE: &str = "[physics]\nre_p = 0.6\nl_over_dp = 128\nparticles = 4000\nseed = 3\n[numerics]\nsteps_per_stokes = 100\n[run]\nduration_stokes = 3\naverage_from_stokes = 1\nsample_every_stokes = 0.25\ncheckpoint_every_stokes = 0.5\noutput_every_stokes = 1.5\n";

#[test]
fn sedlbm_run_writes_the_same_folder_on_one_two_and_four_ranks() {
    let root: PathBuf = std::env::temp_dir().join(format!("sedlbm-mpi-run-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let case = root.join("case.toml");
    std::fs::write(&case, RUN_CASE).unwrap();
    let ok = |np: usize, args: &[&std::ffi::OsStr]| {
        let o = mpirun(np, args);
        assert!(
            o.status.success(),
            "np {np}: {}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let dir = |name: &str| root.join(name);
    for np in [1, 2, 4] {
        let out = dir(&format!("np{np}"));
        ok(
            np,
            &[
                "run".as_ref(),
                case.as_os_str(),
                "--quiet".as_ref(),
                "--out".as_ref(),
                out.as_os_str(),
            ],
        );
    }
    let one = rank_independent_files(&dir("np1")).unwrap();
    assert!(
        one.contains_key(Path::new("vtk/fluid_000000300.vti")),
        "{:?}",
        one.keys()
    );
    assert!(one.contains_key(Path::new("correlation.csv")));
    for np in [2, 4] {
        let other = rank_independent_files(&dir(&format!("np{np}"))).unwrap();
        assert_eq!(
            other.keys().collect::<Vec<_>>(),
            one.keys().collect::<Vec<_>>()
        );
        let differs = first_difference(&dir("np1"), &dir(&format!("np{np}")), &[]).unwrap();
        assert_eq!(differs, None, "np {np}");
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir(&format!("np{np}")).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(summary["ranks"], np);
    }
    // 2 ranks to 1.5 tau_s, then extended to 3 by --resume from their per-rank checkpoints
    let cut = dir("cut");
    let short = root.join("short.toml");
    std::fs::write(
        &short,
        RUN_CASE.replace("duration_stokes = 3", "duration_stokes = 1.5"),
    )
    .unwrap();
    ok(
        2,
        &[
            "run".as_ref(),
            short.as_os_str(),
            "--quiet".as_ref(),
            "--out".as_ref(),
            cut.as_os_str(),
        ],
    );
    let resolved = cut.join("case.resolved.toml");
    let text = std::fs::read_to_string(&resolved).unwrap();
    assert!(text.contains("\nranks = 2\n"), "{text}");
    std::fs::write(
        &resolved,
        text.replace("duration_stokes = 1.5", "duration_stokes = 3.0"),
    )
    .unwrap();
    let refused = mpirun(
        4,
        &[
            "run".as_ref(),
            "--quiet".as_ref(),
            "--resume".as_ref(),
            cut.as_os_str(),
        ],
    );
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(2), "{err}");
    assert!(err.contains("checkpoints of 2 rank(s)"), "{err}");
    assert_eq!(err.matches("error:").count(), 1, "one message: {err}");
    ok(
        2,
        &[
            "run".as_ref(),
            "--quiet".as_ref(),
            "--resume".as_ref(),
            cut.as_os_str(),
        ],
    );
    // the resolved case of the extended run names its own duration
    let differs = first_difference(&dir("np1"), &cut, &["case.resolved.toml"]).unwrap();
    assert_eq!(differs, None, "resumed");
    std::fs::remove_dir_all(&root).unwrap();
}

/// A study's job array with two ranks per run (`--ranks-per-run 2`), its tasks launched by
/// `mpirun -np 2` in place of `srun`, writes the run folders of one process, which `sedlbm
/// collect` reports as the study run in one process.
#[test]
fn a_job_array_with_two_ranks_per_run_reports_what_one_process_reports() {
    use sedlbm::io::campaign::{collect, reproduce};
    use sedlbm::io::cluster::{emit_slurm, SlurmOptions};
    let root: PathBuf =
        std::env::temp_dir().join(format!("sedlbm-mpi-array-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let study = super::cluster::tiny_study();
    let local = root.join("local");
    reproduce(&study, &local, 1, &|| None, &|_: &str| {}).unwrap();
    let opts = SlurmOptions {
        cpus_per_task: 1,
        ranks_per_run: 2,
        time: None,
        partition: None,
        binary: PathBuf::from(BIN),
    };
    let ranked = root.join("ranked");
    let emitted = emit_slurm(&study, &ranked, &opts).unwrap();
    for k in 0..study.points.len() {
        let (code, out) = super::cluster::task_with(
            &emitted.script,
            k,
            &[
                ("SEDLBM_LAUNCH", "mpirun --oversubscribe -np 2"),
                ("OMPI_ALLOW_RUN_AS_ROOT", "1"),
                ("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1"),
            ],
        );
        assert_eq!(code, Some(0), "task {k}: {out}");
    }
    for p in &study.points {
        let dir = |r: &Path| r.join("fig5/runs").join(&p.label);
        let summary: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir(&ranked).join("summary.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(summary["ranks"], 2, "{}", p.label);
        // (the job array's folders hold their case.toml besides)
        let differs = first_difference(&dir(&local), &dir(&ranked), &[]).unwrap();
        assert_eq!(differs, None, "{}", p.label);
    }
    collect(&study, &ranked, false).unwrap();
    let csv = |d: &Path| std::fs::read_to_string(d.join("fig5/results.csv")).unwrap();
    assert_eq!(csv(&ranked), csv(&local));
    std::fs::remove_dir_all(&root).unwrap();
}
