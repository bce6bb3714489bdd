//! Rank-count independence under MPI (issue #7, item 3; `mpi` feature only): the 48³ case
//! with 20 000 particles stepped 500 times by `mpirun -np 1`, `-np 2` and `-np 4`
//! (oversubscribed on 2 cores, one thread per rank) writes the same particle positions and
//! velocities and the same statistics, bit for bit (the files are compared as text, every
//! double written in its shortest exact form) and the same state fingerprint; so does a
//! 2-rank run stopped at step 250 and resumed from its per-rank checkpoints.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_sedlbm");

/// 48³ nodes (`L/d_p = 192`, `d_p/h = 0.25`), 20 000 random particles.
const CASE: &str = "[physics]\nre_p = 0.6\nl_over_dp = 192\nparticles = 20000\nseed = 7\n[numerics]\nsteps_per_stokes = 100\nkernel = \"fast\"\n";

fn run(np: usize, case: &Path, out: &Path, extra: &[&str]) {
    let o = Command::new("mpirun")
        .args([
            "--oversubscribe",
            "-np",
            &np.to_string(),
            BIN,
            "--threads",
            "1",
        ])
        .arg("trajectories")
        .arg(case)
        .args(["--every", "50", "--out"])
        .arg(out)
        .args(extra)
        .env("OMPI_ALLOW_RUN_AS_ROOT", "1")
        .env("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
        .output()
        .expect("mpirun (install openmpi-bin)");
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
