//! A study as a cluster's job array: one self-contained case file per run and a Slurm
//! job-array script whose task `k` runs line `k` of the run list (resuming a run that has a
//! checkpoint, skipping one that has finished), so that a study's runs spread over a cluster's
//! nodes with the scheduler's own means; `sedlbm collect` ([`super::campaign::collect`]) then
//! writes the study's report from the finished folders.
//!
//! The script is plain bash: outside Slurm, `SLURM_ARRAY_TASK_ID=k bash array.sh` runs task
//! `k` (the test of this module does so).

use super::atomic;
use super::campaign::{folder_state, run_dir, FolderState, Manifest};
use crate::studies::Study;
use std::path::{Path, PathBuf};

/// The case file written into each run folder.
pub const CASE_FILE: &str = "case.toml";

/// What the job array asks of the scheduler.
#[derive(Clone, Debug, PartialEq)]
pub struct SlurmOptions {
    /// Cores per rank of a run (`--cpus-per-task`; the rank's worker threads).
    pub cpus_per_task: usize,
    /// Ranks (MPI processes, `--ntasks`) per run: 1 runs `sedlbm run` directly; more launch it
    /// with `srun` (the script's `SEDLBM_LAUNCH` overrides the launcher, e.g. `mpirun -np 4`),
    /// which needs a binary built with the `mpi` feature.
    pub ranks_per_run: usize,
    /// Wall-time limit per task (`--time`, Slurm's format), if any. A task stopped at its
    /// limit checkpoints on the SIGTERM Slurm sends first (asked for 5 minutes before the
    /// limit); submitting the script again continues it.
    pub time: Option<String>,
    /// Partition (`--partition`), if any.
    pub partition: Option<String>,
    /// The `sedlbm` binary the tasks run (absolute; the script's `SEDLBM` overrides it).
    pub binary: PathBuf,
}

/// What [`emit_slurm`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Emitted {
    /// The job-array script.
    pub script: PathBuf,
    /// Runs, in task order, with the state of each folder.
    pub runs: Vec<(String, FolderState)>,
}

/// A bash word for `s` (single-quoted).
fn shell_quoted(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

/// Writes `out/RUNS_OF/runs/LABEL/case.toml` for every run of `study`, the run list
/// `out/STUDY/slurm/runs.txt` and the job-array script `out/STUDY/slurm/array.sh`, and the
/// study's manifest. A folder that holds a run of another case is an error (as for
/// `reproduce`); finished and resumable runs are listed and their tasks skip or resume them.
pub fn emit_slurm(study: &Study, out: &Path, opts: &SlurmOptions) -> Result<Emitted, String> {
    if opts.cpus_per_task == 0 {
        return Err("--cpus-per-task must be at least 1".into());
    }
    if opts.ranks_per_run == 0 {
        return Err("--ranks-per-run must be at least 1".into());
    }
    if opts.ranks_per_run > 1 {
        for p in &study.points {
            let n = crate::cases::derive(&p.case.inputs())
                .map_err(|e| format!("{}: {e}", p.label))?
                .nodes_per_side;
            crate::coupling::decomposition::slab_bounds(n, opts.ranks_per_run)
                .map_err(|e| format!("run {}: {e} (--ranks-per-run)", p.label))?;
        }
    }
    let io = |p: &Path, e: std::io::Error| format!("{}: {e}", p.display());
    let study_dir = out.join(study.name);
    let slurm_dir = study_dir.join("slurm");
    super::run::check_writable(&slurm_dir).map_err(|e| e.to_string())?;
    let root = std::fs::canonicalize(out).map_err(|e| io(out, e))?;
    let root_text = root
        .to_str()
        .ok_or_else(|| format!("{}: not a UTF-8 path", root.display()))?;
    // #SBATCH lines are not shell words: a blank or '%' (a Slurm file pattern) would change them
    let plain = |what: &str, v: &str| {
        if v.is_empty() || v.contains(|c: char| c.is_whitespace() || c == '%') {
            Err(format!(
                "{what} '{v}' holds a blank or '%', which an #SBATCH line cannot take"
            ))
        } else {
            Ok(())
        }
    };
    plain("the output folder", root_text)?;
    for (what, v) in [("--time", &opts.time), ("--partition", &opts.partition)] {
        if let Some(v) = v {
            plain(what, v)?;
        }
    }
    let runs_root = out.join(study.runs_of);
    let mut list = String::new();
    let mut runs = Vec::new();
    for p in &study.points {
        let dir = run_dir(&runs_root, p);
        let state = folder_state(&dir, &p.case)?;
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
        let case = dir.join(CASE_FILE);
        let text = format!(
            "# Written by `sedlbm reproduce {} --preset {} --emit-slurm`: run {} of the study.\n# Run it with `sedlbm run {CASE_FILE} --out .` in this folder, or as a task of ../../../{}/slurm/array.sh.\n\n{}",
            study.name,
            study.preset.name(),
            p.label,
            study.name,
            toml::to_string_pretty(&p.case).expect("case files serialise")
        );
        atomic::write(&case, text.as_bytes()).map_err(|e| io(&case, e))?;
        list.push_str(&format!("{}/runs/{}\n", study.runs_of, p.label));
        runs.push((p.label.clone(), state));
    }
    let list_path = slurm_dir.join("runs.txt");
    atomic::write(&list_path, list.as_bytes()).map_err(|e| io(&list_path, e))?;
    let binary = opts
        .binary
        .to_str()
        .ok_or_else(|| format!("{}: not a UTF-8 path", opts.binary.display()))?;
    let mut directives = vec![
        format!("--job-name=sedlbm-{}", study.name),
        format!("--array=0-{}", study.points.len().saturating_sub(1)),
        format!("--ntasks={}", opts.ranks_per_run),
        format!("--cpus-per-task={}", opts.cpus_per_task),
        format!("--output={root_text}/{}/slurm/task-%A_%a.out", study.name),
        // SIGTERM to the script (which is the run, by exec) 5 minutes before the limit: the
        // run writes its checkpoint and exits with 143
        "--signal=B:TERM@300".to_string(),
    ];
    if let Some(t) = &opts.time {
        directives.push(format!("--time={t}"));
    }
    if let Some(p) = &opts.partition {
        directives.push(format!("--partition={p}"));
    }
    let sbatch: String = directives
        .iter()
        .map(|d| format!("#SBATCH {d}\n"))
        .collect();
    // a decomposed run: launched over its ranks, resumed from the per-rank checkpoints
    let (launch_note, launch_override, launch_line, launch, has_checkpoint) =
        if opts.ranks_per_run == 1 {
            (
                String::new(),
                String::new(),
                String::new(),
                "",
                format!("[ -f \"$DIR/{}\" ]", super::checkpoint::FILE_NAME),
            )
        } else {
            (
                ", launched by srun (the binary needs the mpi feature)".to_string(),
                "; SEDLBM_LAUNCH the launcher (e.g. \"mpirun -np N\")".to_string(),
                "export SRUN_CPUS_PER_TASK=\"$THREADS\"\nLAUNCH=\"${SEDLBM_LAUNCH:-srun}\"\n"
                    .to_string(),
                "$LAUNCH ",
                format!(
                    "compgen -G \"$DIR/{}\" > /dev/null",
                    super::ranks::checkpoint_name(0, opts.ranks_per_run, 0)
                        .replace("step000000000000", "step*")
                ),
            )
        };
    let script = format!(
        r#"#!/usr/bin/env bash
# Written by `sedlbm reproduce {name} --preset {preset} --emit-slurm`: a Slurm job array with
# one task per run of the study ({count} runs). Submit it with `sbatch {root}/{name}/slurm/array.sh`.
# Task k runs line k+1 of runs.txt: it skips a finished run, resumes one that has a checkpoint
# and starts the others from their case.toml. A task stopped at its time limit checkpoints;
# submit the script again to continue (finished tasks end at once). When every run has
# finished, `sedlbm collect {root}/{name}` writes the study's report.
# Each run is {ranks} rank(s){launch_note}.
# Outside Slurm: SLURM_ARRAY_TASK_ID=k bash array.sh. SEDLBM and SEDLBM_ROOT override the
# binary and the folder the runs lie in{launch_override}.
{sbatch}
set -euo pipefail
DEFAULT_SEDLBM={binary}
DEFAULT_ROOT={root_q}
SEDLBM="${{SEDLBM:-$DEFAULT_SEDLBM}}"
ROOT="${{SEDLBM_ROOT:-$DEFAULT_ROOT}}"
TASK="${{SLURM_ARRAY_TASK_ID:?set SLURM_ARRAY_TASK_ID to the run to do (0-{last})}}"
RUN="$(sed -n "$((TASK + 1))p" "$ROOT/{name}/slurm/runs.txt")"
if [ -z "$RUN" ]; then
    echo "task $TASK: no such run (runs.txt has {count})" >&2
    exit 2
fi
DIR="$ROOT/$RUN"
THREADS="${{SLURM_CPUS_PER_TASK:-1}}"
{launch_line}if [ -f "$DIR/summary.json" ]; then
    echo "$RUN: finished already"
    exit 0
elif {has_checkpoint}; then
    exec {launch}"$SEDLBM" --threads "$THREADS" run --resume "$DIR"
else
    exec {launch}"$SEDLBM" --threads "$THREADS" run "$DIR/{case}" --out "$DIR"
fi
"#,
        name = study.name,
        preset = study.preset.name(),
        count = study.points.len(),
        last = study.points.len().saturating_sub(1),
        root = root_text,
        root_q = shell_quoted(root_text),
        binary = shell_quoted(binary),
        case = CASE_FILE,
        ranks = opts.ranks_per_run,
        launch_note = launch_note,
        launch_override = launch_override,
        launch_line = launch_line,
        launch = launch,
        has_checkpoint = has_checkpoint,
    );
    let script_path = slurm_dir.join("array.sh");
    atomic::write(&script_path, script.as_bytes()).map_err(|e| io(&script_path, e))?;
    Manifest::of(study).write(&study_dir)?;
    Ok(Emitted {
        script: script_path,
        runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shell_words_survive_quotes() {
        assert_eq!(shell_quoted("/a b/c"), "'/a b/c'");
        assert_eq!(shell_quoted("it's"), "'it'\\''s'");
    }
}
