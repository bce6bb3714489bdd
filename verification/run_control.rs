//! Run control through the real binary: a run killed with SIGKILL during a checkpoint write and
//! stopped with SIGINT, resumed each time, ends bit-identical to an uninterrupted run on another
//! thread count, and `sedlbm stats` recomputes its window statistics from the time series;
//! bad input fails before any work with exit code 2 and a message that names the problem.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_sedlbm");

/// 12³ nodes, 2112 particles, 6000 steps: a few seconds, a checkpoint every 40 steps.
const CASE: &str = "[physics]\nl_over_dp = 48\n[numerics]\nsteps_per_stokes = 20\n[run]\nduration_stokes = 300\nsample_every_stokes = 1\ncheckpoint_every_stokes = 2\noutput_every_stokes = 100\n";

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sedlbm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn sedlbm(args: &[&str]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args).stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

fn wait_for(path: &Path, timeout: Duration) {
    let start = Instant::now();
    while !path.exists() {
        assert!(
            start.elapsed() < timeout,
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_micros(200));
    }
}

fn state_hash(dir: &Path) -> String {
    let s = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&s).unwrap();
    v["state_hash"].as_str().unwrap().to_string()
}

#[test]
fn interrupted_and_resumed_runs_end_bit_identical() {
    let root = scratch("restart");
    let case = root.join("case.toml");
    std::fs::write(&case, CASE).unwrap();
    let whole = root.join("whole");
    let status = sedlbm(&[
        "--threads",
        "1",
        "run",
        case.to_str().unwrap(),
        "--out",
        whole.to_str().unwrap(),
        "--quiet",
    ])
    .status()
    .unwrap();
    assert!(status.success());

    let cut = root.join("cut");
    let ckpt = cut.join("checkpoint.bin");
    let partial = cut.join("checkpoint.bin.partial");
    let out = cut.to_str().unwrap();
    let mut kills = 0;
    for round in 0..3 {
        let mut child = if round == 0 {
            sedlbm(&["run", case.to_str().unwrap(), "--out", out, "--quiet"])
                .spawn()
                .unwrap()
        } else {
            sedlbm(&["run", "--resume", out, "--quiet"])
                .spawn()
                .unwrap()
        };
        // the first kill needs a checkpoint to resume from; every kill lands while the
        // next checkpoint is being written (its temporary file exists)
        wait_for(&ckpt, Duration::from_secs(60));
        let _ = std::fs::remove_file(&partial);
        wait_for(&partial, Duration::from_secs(60));
        child.kill().unwrap(); // SIGKILL
        let status = child.wait().unwrap();
        if !status.success() {
            kills += 1;
        }
        // the surviving checkpoint is whole
        let status = sedlbm(&["case", cut.join("case.resolved.toml").to_str().unwrap()])
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(status.success());
    }
    assert_eq!(kills, 3, "the run finished before it could be killed");
    // SIGINT: a checkpoint, then exit 130
    let child = sedlbm(&["run", "--resume", out, "--quiet"])
        .spawn()
        .unwrap();
    let _ = std::fs::remove_file(&partial);
    wait_for(&partial, Duration::from_secs(60));
    // SAFETY: kill(2) on the pid of a child that has not been waited for yet
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let result = child.wait_with_output().unwrap();
    let code = result.status.code();
    assert_eq!(
        code,
        Some(130),
        "{}",
        String::from_utf8_lossy(&result.stderr)
    );
    let status = sedlbm(&["run", "--resume", out, "--quiet"])
        .status()
        .unwrap();
    assert!(status.success());

    for file in [
        "timeseries.csv",
        "velocities.csv",
        "correlation.csv",
        "histogram.csv",
        "microstructure_series.csv",
        "microstructure.csv",
        "pair_distribution.csv",
        "fluid.pvd",
        "vtk/particles_000006000.vtp",
    ] {
        let a = std::fs::read(whole.join(file)).unwrap();
        let b = std::fs::read(cut.join(file)).unwrap();
        assert!(a == b, "{file} differs after interruptions");
    }
    assert_eq!(state_hash(&whole), state_hash(&cut));
    let window = |dir: &Path| {
        let s = std::fs::read_to_string(dir.join("summary.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&s).unwrap()["window"].to_string()
    };
    assert_eq!(window(&whole), window(&cut));

    // `sedlbm stats` recomputes the run's window statistics from timeseries.csv: the means over
    // V_t are the same numbers (the CSV holds every double in its shortest exact form), the
    // ratios to <V_par> are formed from the normalised columns and agree to round-off
    let stats = Command::new(BIN)
        .args(["stats", whole.to_str().unwrap(), "--from", "150", "--json"])
        .output()
        .unwrap();
    assert!(
        stats.status.success(),
        "{}",
        String::from_utf8_lossy(&stats.stderr)
    );
    let stats: serde_json::Value = serde_json::from_slice(&stats.stdout).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(whole.join("summary.json")).unwrap())
            .unwrap();
    let run = &summary["window"];
    assert_eq!(stats["from_stokes"], run["from_stokes"]);
    for name in [
        "v_par_over_vt",
        "v_perp_over_vt",
        "dv_par_over_vt",
        "dv_perp_over_vt",
    ] {
        assert_eq!(stats[name], run[name], "{name}");
    }
    for name in ["dv_par_over_v_par", "dv_perp_over_v_par"] {
        for field in ["mean", "stderr"] {
            let (a, b) = (
                stats[name][field].as_f64().unwrap(),
                run[name][field].as_f64().unwrap(),
            );
            assert!(
                (a - b).abs() <= 1e-12 * b.abs(),
                "{name}.{field}: {a} vs {b}"
            );
        }
    }
    // `--to` ends the window at the last sample at or before it: the mean over those samples
    let series = std::fs::read_to_string(whole.join("timeseries.csv")).unwrap();
    let rows: Vec<Vec<f64>> = series
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let to = rows[rows.len() - 3][0];
    let kept: Vec<f64> = rows
        .iter()
        .filter(|r| r[0] >= 150.0 && r[0] <= to)
        .map(|r| r[1])
        .collect();
    let direct = kept.iter().sum::<f64>() / kept.len() as f64;
    let short = Command::new(BIN)
        .args(["stats", whole.to_str().unwrap(), "--from", "150", "--to"])
        .arg(to.to_string())
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        short.status.success(),
        "{}",
        String::from_utf8_lossy(&short.stderr)
    );
    let short: serde_json::Value = serde_json::from_slice(&short.stdout).unwrap();
    assert_eq!(short["to_stokes"].as_f64(), Some(to));
    let mean = short["v_par_over_vt"]["mean"].as_f64().unwrap();
    assert!(
        (mean - direct).abs() <= 1e-14 * direct.abs(),
        "{mean} vs {direct}"
    );
    std::fs::remove_dir_all(&root).unwrap();
}

/// Runs the binary on a case text and returns (exit code, standard error).
fn run_text(dir: &Path, name: &str, text: &str, out: &Path) -> (Option<i32>, String) {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let o = sedlbm(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ])
    .output()
    .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).to_string(),
    )
}

#[test]
fn bad_input_fails_before_any_work_with_a_clear_message() {
    let root = scratch("errors");
    let out = root.join("out");
    let blocker = root.join("a-file");
    std::fs::write(&blocker, "").unwrap();
    let cases: &[(&str, &str, &Path)] = &[
        ("[physics\nre_p = 1\n", "line 1", &out),
        ("[physics]\nre = 0.1\n", "did you mean `re_p`?", &out),
        ("[physics]\nphi = 0.5\n", "phi = 0.5", &out),
        ("[physics]\ndp_over_h = 1.0\n", "dp_over_h = 1", &out),
        (
            "[physics]\nre_p = 5\n[numerics]\nsteps_per_stokes = 1\n",
            "stability limit",
            &out,
        ),
        ("[physics]\nre_p = 1e-5\n", "lattice viscosity", &out),
        ("[physics]\nl_over_dp = 20000\n", "GiB", &out),
        (
            "[numerics]\nkernel = \"fastest\"\n",
            "unknown fluid kernel",
            &out,
        ),
        ("[run]\nduration_stokes = 0\n", "positive", &out),
        (
            "[physics]\nl_over_dp = 48\n",
            "cannot write",
            &blocker.join("sub"),
        ),
    ];
    for (i, (text, expected, out)) in cases.iter().enumerate() {
        let (code, err) = run_text(&root, &format!("case{i}.toml"), text, out);
        assert_eq!(code, Some(2), "{text}: {err}");
        assert!(
            err.contains(expected),
            "{text}: expected '{expected}' in: {err}"
        );
        assert!(
            !out.join("checkpoint.bin").exists(),
            "{text}: work was done"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
    // a folder with a run is not overwritten, and a checkpoint of another case is refused
    let (code, _) = run_text(&root, "small.toml", "[physics]\nl_over_dp = 32\n[numerics]\nsteps_per_stokes = 10\n[run]\nduration_stokes = 2\nsample_every_stokes = 1\n", &out);
    assert_eq!(code, Some(0));
    let (code, err) = run_text(&root, "again.toml", "[physics]\nl_over_dp = 32\n", &out);
    assert_eq!(code, Some(2));
    assert!(err.contains("--resume"), "{err}");
    let resolved = out.join("case.resolved.toml");
    let text = std::fs::read_to_string(&resolved).unwrap();
    std::fs::write(&resolved, text.replacen("re_p = 0.05", "re_p = 0.06", 1)).unwrap();
    let o = sedlbm(&["run", "--resume", out.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("another case"), "{err}");
    // a run that goes unstable anyway (the explicit integrator at a response time of 0.47
    // steps, which `sedlbm case` warns about) stops at once and keeps its last checkpoint
    let unstable = root.join("unstable");
    let (code, err) = run_text(&root, "unstable.toml", "[physics]\nl_over_dp = 48\n[numerics]\nsteps_per_stokes = 34\nintegrator = \"explicit_rk2\"\n[run]\nduration_stokes = 50\nsample_every_stokes = 1\ncheckpoint_every_stokes = 1\n", &unstable);
    assert_eq!(code, Some(1), "{err}");
    assert!(
        err.contains("stability speed") && err.contains("the last good checkpoint is kept"),
        "{err}"
    );
    assert!(unstable.join("checkpoint.bin").exists());
    std::fs::remove_dir_all(&root).unwrap();
}

/// Every command that prints goes on quietly when its reader has gone (`sedlbm case | head
/// -3`): standard output is a pipe whose reading end is closed before the command starts, so
/// its first write fails with EPIPE; the command finishes with its own status (0 here), no
/// panic, and a `verify` still writes its `--json` report.
#[test]
fn a_closed_pipe_ends_the_printing_commands_quietly() {
    use std::os::fd::{FromRawFd, OwnedFd};
    let root = scratch("pipe");
    let case = root.join("case.toml");
    std::fs::write(&case, CASE).unwrap();
    let dir = root.join("run");
    let (code, err) = run_text(&root, "short.toml", &CASE.replace("300", "20"), &dir);
    assert_eq!(code, Some(0), "{err}");
    let json = root.join("verify.json");
    let json_arg = json.to_str().unwrap();
    let commands: [&[&str]; 7] = [
        &["case"],
        &["case", case.to_str().unwrap()],
        &["init", "--reference"],
        &["init", "--list"],
        &["reproduce", "--list"],
        &["stats", dir.to_str().unwrap(), "--from", "1"],
        &[
            "verify",
            "--only",
            "particles/closures/drag/stokes",
            "--json",
            json_arg,
        ],
    ];
    for args in commands {
        let mut fds = [0; 2];
        // SAFETY: pipe(2) fills two new descriptors, each owned once below.
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        let (read, write) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
        drop(read);
        let o = Command::new(BIN)
            .args(args)
            .stdout(Stdio::from(write))
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    }
    assert!(
        json.exists(),
        "verify wrote no --json report after its output closed"
    );
    std::fs::remove_dir_all(&root).unwrap();
}

/// `sedlbm stats A B C`: each run's window statistics are those of `sedlbm stats` on the run
/// alone, and over the runs the mean of the window means, their sample standard deviation and
/// its `1/√N` (three synthetic series whose window means are 0.9, 1.0 and 1.2 V_t:
/// mean 1.03333, s = 0.152753).
#[test]
fn stats_over_realisations_is_the_mean_and_spread_of_the_window_means() {
    let root = scratch("realisations");
    let dirs: Vec<PathBuf> = [0.9, 1.0, 1.2]
        .iter()
        .enumerate()
        .map(|(k, level)| {
            let dir = root.join(format!("seed{}", k + 1));
            std::fs::create_dir_all(&dir).unwrap();
            let mut csv = String::from(
                "t_over_tau_s,v_par_over_vt,v_perp_over_vt,dv_par_over_vt,dv_perp_over_vt\n",
            );
            for i in 0..200 {
                // a zero-mean wiggle of period 8 samples on the level
                let w = [0.01, 0.02, 0.01, 0.0, -0.01, -0.02, -0.01, 0.0][i % 8];
                let t = i as f64;
                csv.push_str(&format!("{t},{},{w},{},{}\n", level + w, 0.3 + w, 0.1 - w));
            }
            std::fs::write(dir.join("timeseries.csv"), csv).unwrap();
            dir
        })
        .collect();
    let json = |args: &[&Path]| {
        let out = Command::new(BIN)
            .arg("stats")
            .args(args)
            .args(["--from", "0", "--to", "199", "--json"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let paths: Vec<&Path> = dirs.iter().map(|d| d.as_path()).collect();
    let all = json(&paths);
    for (k, dir) in paths.iter().enumerate() {
        let alone = json(&[dir]);
        assert_eq!(all["runs"][k]["v_par_over_vt"], alone["v_par_over_vt"]);
        assert_eq!(
            all["runs"][k]["dv_par_over_v_par"],
            alone["dv_par_over_v_par"]
        );
    }
    let over = &all["over_runs"]["v_par_over_vt"];
    let get = |f: &str| over[f].as_f64().unwrap();
    assert_eq!(over["runs"], 3);
    assert!((get("mean") - 3.1 / 3.0).abs() < 1e-12, "{over}");
    let s = ((0.9f64 - 3.1 / 3.0).powi(2)
        + (1.0f64 - 3.1 / 3.0).powi(2)
        + (1.2f64 - 3.1 / 3.0).powi(2))
        / 2.0;
    assert!((get("spread") - s.sqrt()).abs() < 1e-12, "{over}");
    assert!(
        (get("stderr") - s.sqrt() / 3f64.sqrt()).abs() < 1e-12,
        "{over}"
    );
    // the same folder twice, or runs averaged over other windows, are refused
    for (extra, expect) in [
        (vec!["--from", "0", "--to", "199"], "same run folder"),
        (vec![], "give --from and --to"),
    ] {
        let other = if extra.is_empty() {
            // a shorter series: its default window (its second half) is another
            let short = root.join("short");
            std::fs::create_dir_all(&short).unwrap();
            let csv = std::fs::read_to_string(dirs[1].join("timeseries.csv")).unwrap();
            let lines: Vec<&str> = csv.lines().take(101).collect();
            std::fs::write(short.join("timeseries.csv"), lines.join("\n") + "\n").unwrap();
            short
        } else {
            dirs[0].clone()
        };
        let out = Command::new(BIN)
            .arg("stats")
            .arg(&dirs[0])
            .arg(&other)
            .args(&extra)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expect), "{err}");
    }
    // a folder without a time series is an error naming it, not a panic
    let missing = Command::new(BIN)
        .arg("stats")
        .arg(&dirs[0])
        .arg(root.join("nothing"))
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nothing"));
    std::fs::remove_dir_all(&root).unwrap();
}
