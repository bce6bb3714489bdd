//! A study as a cluster's job array (`sedlbm reproduce --emit-slurm`, `sedlbm collect`): the
//! emitted script's tasks, run one by one with bash as Slurm would run them, and the collected
//! report equal the study run in one process; unfinished runs and foreign folders are named.

use sedlbm::cases::file::CaseFile;
use sedlbm::io::campaign::{collect, reproduce, FolderState, MANIFEST};
use sedlbm::io::cluster::{emit_slurm, SlurmOptions, CASE_FILE};
use sedlbm::studies::{FitKind, Point, Preset, Study};
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_sedlbm");

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sedlbm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// 8³ nodes, 200 steps: a fraction of a second per run.
fn tiny(re: f64, phi: f64, particles: Option<usize>) -> CaseFile {
    let mut c = CaseFile::default();
    c.physics.re_p = re;
    c.physics.phi = phi;
    c.physics.particles = particles;
    c.physics.l_over_dp = 32.0;
    c.numerics.steps_per_stokes = 10.0;
    c.run.duration_stokes = 20.0;
    c.run.sample_every_stokes = 1.0;
    c.run.checkpoint_every_stokes = 2.0;
    c
}

/// Three 8³ runs of a study (also run on ranks by `mpi.rs`).
pub(crate) fn tiny_study() -> Study {
    let point = |label: &str, x: f64, case: CaseFile, single: bool| Point {
        label: label.into(),
        group: "g".into(),
        x,
        case,
        single,
    };
    Study {
        name: "fig5",
        title: "cluster test",
        preset: Preset::Quick,
        x_name: "phi_p",
        quantities: sedlbm::studies::study("fig5", Preset::Quick)
            .unwrap()
            .quantities,
        points: vec![
            point("a", 0.01, tiny(0.05, 0.01, None), false),
            point("b", 0.02, tiny(0.05, 0.02, None), false),
            point("s", 0.0, tiny(0.05, 0.01, Some(1)), true),
        ],
        changes: vec!["tiny".into()],
        runs_of: "fig5",
        fits: vec![FitKind::RichardsonZaki("v_par_over_v1")],
        settings: Vec::new(),
        left_out: Vec::new(),
    }
}

/// Runs task `k` of the script as a Slurm array task would (bash, the task id in the
/// environment); returns (exit code, standard output and error).
pub(crate) fn task(script: &Path, k: usize) -> (Option<i32>, String) {
    task_with(script, k, &[])
}

/// [`task`] with further environment variables.
pub(crate) fn task_with(script: &Path, k: usize, env: &[(&str, &str)]) -> (Option<i32>, String) {
    let o = Command::new("bash")
        .arg(script)
        .envs(env.iter().copied())
        .env("SLURM_ARRAY_TASK_ID", k.to_string())
        .env("SLURM_CPUS_PER_TASK", "1")
        .env_remove("SEDLBM")
        .env_remove("SEDLBM_ROOT")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    (o.status.code(), text)
}

/// The report's summary without its wall time (the one field that differs between two
/// invocations).
fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v.as_object_mut().unwrap().remove("wall_s");
    v
}

#[test]
fn a_job_array_of_a_study_reports_what_one_process_reports() {
    let root = scratch("cluster");
    let study = tiny_study();
    let never = || None;
    let quiet = |_: &str| {};
    let local = root.join("local");
    reproduce(&study, &local, 1, &never, &quiet).unwrap();

    let cluster = root.join("cluster");
    let opts = SlurmOptions {
        cpus_per_task: 1,
        ranks_per_run: 1,
        time: Some("00:10:00".into()),
        partition: None,
        binary: PathBuf::from(BIN),
    };
    let emitted = emit_slurm(&study, &cluster, &opts).unwrap();
    assert_eq!(emitted.runs.len(), 3);
    assert!(emitted.runs.iter().all(|r| r.1 == FolderState::Empty));
    let script = std::fs::read_to_string(&emitted.script).unwrap();
    for directive in [
        "--array=0-2",
        "--cpus-per-task=1",
        "--time=00:10:00",
        "--signal=B:TERM@300",
    ] {
        assert!(
            script.contains(&format!("#SBATCH {directive}\n")),
            "{directive}: {script}"
        );
    }
    // each run's case file is self-contained: read back, it is the point's case
    for p in &study.points {
        let file = cluster.join("fig5/runs").join(&p.label).join(CASE_FILE);
        assert_eq!(CaseFile::read(&file).unwrap(), p.case, "{}", p.label);
    }
    assert!(cluster.join("fig5").join(MANIFEST).exists());

    // two of three tasks: the report refuses and names the run that is missing
    for k in [2, 0] {
        let (code, out) = task(&emitted.script, k);
        assert_eq!(code, Some(0), "task {k}: {out}");
    }
    let err = collect(&study, &cluster, false).unwrap_err();
    assert!(
        err.contains("1 of the 3 runs") && err.contains("b (not started)"),
        "{err}"
    );
    // the partial report: the finished runs, naming the one left out
    collect(&study, &cluster, true).unwrap();
    let report = std::fs::read_to_string(cluster.join("fig5/report.md")).unwrap();
    assert!(
        report.contains("A partial report") && report.contains("b (not started)"),
        "{report}"
    );
    assert_eq!(
        summary(&cluster.join("fig5"))["left_out"][0],
        "b (not started)"
    );
    let (code, out) = task(&emitted.script, 1);
    assert_eq!(code, Some(0), "task 1: {out}");
    // a task whose run has finished ends at once; a task beyond the list fails
    let (code, out) = task(&emitted.script, 0);
    assert_eq!(code, Some(0));
    assert!(out.contains("finished already"), "{out}");
    let (code, out) = task(&emitted.script, 3);
    assert_eq!(code, Some(2), "{out}");
    assert!(out.contains("no such run"), "{out}");

    collect(&study, &cluster, false).unwrap();
    assert_eq!(summary(&cluster.join("fig5")), summary(&local.join("fig5")));
    let csv = |d: &Path| std::fs::read_to_string(d.join("fig5/results.csv")).unwrap();
    assert_eq!(csv(&cluster), csv(&local));
    // emitting again lists the finished runs, which the tasks then skip
    let again = emit_slurm(&study, &cluster, &opts).unwrap();
    assert!(again.runs.iter().all(|r| r.1 == FolderState::Finished));
    // an option an #SBATCH line cannot take is refused
    let spaced = SlurmOptions {
        time: Some("1 day".into()),
        ..opts.clone()
    };
    let err = emit_slurm(&study, &cluster, &spaced).unwrap_err();
    assert!(err.contains("--time") && err.contains("#SBATCH"), "{err}");

    // two ranks per run (issue #19): srun over --ntasks=2, resumed from per-rank checkpoints
    let ranked = SlurmOptions {
        ranks_per_run: 2,
        ..opts.clone()
    };
    let emitted = emit_slurm(&study, &root.join("ranked"), &ranked).unwrap();
    let script = std::fs::read_to_string(&emitted.script).unwrap();
    for line in [
        "#SBATCH --ntasks=2\n",
        "LAUNCH=\"${SEDLBM_LAUNCH:-srun}\"\n",
        "elif compgen -G \"$DIR/checkpoint.rank0000-of-0002.step*.bin\" > /dev/null; then\n",
        "    exec $LAUNCH \"$SEDLBM\" --threads \"$THREADS\" run --resume \"$DIR\"\n",
    ] {
        assert!(script.contains(line), "{line}: {script}");
    }
    // a box too thin for the ranks (8 planes, at least 2 per rank) is refused
    let five = SlurmOptions {
        ranks_per_run: 5,
        ..opts.clone()
    };
    let err = emit_slurm(&study, &root.join("five"), &five).unwrap_err();
    assert!(err.contains("--ranks-per-run"), "{err}");

    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn collect_names_unfinished_runs_and_foreign_folders() {
    let root = scratch("collect");
    let out = root.join("studies");
    let o = Command::new(BIN)
        .args([
            "reproduce",
            "fig5",
            "--emit-slurm",
            "--cpus-per-task",
            "2",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let quick = sedlbm::studies::study("fig5", Preset::Quick).unwrap();
    let lines = std::fs::read_to_string(out.join("fig5/slurm/runs.txt")).unwrap();
    assert_eq!(lines.lines().count(), quick.points.len());
    let collect_cli = |dir: &Path| {
        let o = Command::new(BIN).arg("collect").arg(dir).output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).to_string(),
        )
    };
    let (code, err) = collect_cli(&out.join("fig5"));
    assert_eq!(code, Some(1), "{err}");
    let n = quick.points.len();
    assert!(
        err.contains(&format!("{n} of the {n} runs of fig5 have not finished")),
        "{err}"
    );
    // the study's folder given as "fig5/." is the study's folder
    let (code, err) = collect_cli(&out.join("fig5").join("."));
    assert_eq!(code, Some(1), "{err}");
    // a folder that is not a study's, and a manifest in a folder of another name
    let (code, err) = collect_cli(&root);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains(MANIFEST), "{err}");
    let renamed = out.join("renamed");
    std::fs::create_dir_all(&renamed).unwrap();
    std::fs::copy(out.join("fig5").join(MANIFEST), renamed.join(MANIFEST)).unwrap();
    let (code, err) = collect_cli(&renamed);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("must be named fig5"), "{err}");
    // a run folder of the other preset is refused, by emission as by reproduce
    let paper = sedlbm::studies::study("fig5", Preset::Paper).unwrap();
    let label = &quick.points[0].label;
    let dir = out.join("fig5/runs").join(label);
    let other = paper.points.iter().find(|p| &p.label == label).unwrap();
    let mut resolved = other.case.clone();
    resolved.run.average_from_stokes = Some(resolved.run.average_from());
    std::fs::write(
        dir.join("case.resolved.toml"),
        toml::to_string_pretty(&resolved).unwrap(),
    )
    .unwrap();
    let o = Command::new(BIN)
        .args(["reproduce", "fig5", "--emit-slurm", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("another case"), "{err}");
    std::fs::remove_dir_all(&root).unwrap();
}
