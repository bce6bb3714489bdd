//! `sedlbm trajectories`: a case stepped on the ranks of this job (one process without MPI;
//! `mpirun -np N` with the `mpi` feature), writing what must not depend on the rank count —
//! the particles' final positions and velocities, and sampled statistics — and the time each
//! phase took, communication included (issue #7, items 3 and 4).
//!
//! The statistics are formed on rank 0 from the particles of all ranks gathered in the order
//! of the one list of all particles, and the fluid momentum from per-plane sums added in plane
//! order, so that they too are the same bits on any rank count.

use super::atomic;
use crate::cases::setup::{build_rank_system, initial_positions};
use crate::cases::{derive, file::CaseFile};
use crate::coupling::decomposition::Communicator;
use crate::coupling::{CoupledSystem, PhaseTimes};
use crate::fluid::FastKernel;
use crate::lattice::{C, Q};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// The checkpoint accumulator of the statistics rows so far (`[step, 9 values]` each).
const STATISTICS_ROWS: &str = "trajectory_statistics";

/// Header of `statistics.csv`.
pub const STATISTICS_HEADER: &str =
    "step,mean_vx,mean_vy,mean_vz,rms_dvx,rms_dvy,rms_dvz,fluid_px,fluid_py,fluid_pz";

/// Wall-clock figures of a run on some ranks (each phase the largest over the ranks).
#[derive(Clone, Debug, Serialize)]
pub struct RanksTiming {
    /// Ranks.
    pub ranks: usize,
    /// Worker threads per rank.
    pub threads: usize,
    /// Nodes of the whole box.
    pub nodes: usize,
    /// Particles.
    pub particles: usize,
    /// Steps timed.
    pub steps: u64,
    /// Seconds per step, slowest rank.
    pub seconds_per_step: f64,
    /// Phase seconds per step, slowest rank per phase.
    pub phases: PhaseTimes,
    /// Share of the step spent exchanging with other ranks (slowest rank).
    pub communication_share: f64,
    /// Doubles each rank sent per step through the communicator, largest rank.
    pub doubles_sent_per_step: f64,
}

/// The sample of one step: mean velocity and rms fluctuation of the particles, fluid momentum.
fn sample(system: &CoupledSystem, order_and_v: &[f64]) -> [f64; 9] {
    // [key, vx, vy, vz] per particle of every rank, put in the one list's order
    let mut rows: Vec<&[f64]> = order_and_v.chunks_exact(4).collect();
    rows.sort_unstable_by_key(|r| r[0] as u64);
    let n = rows.len().max(1) as f64;
    let mut mean = [0.0; 3];
    for r in &rows {
        for a in 0..3 {
            mean[a] += r[1 + a];
        }
    }
    let mean = mean.map(|m| m / n);
    let mut var = [0.0; 3];
    for r in &rows {
        for a in 0..3 {
            var[a] += (r[1 + a] - mean[a]).powi(2);
        }
    }
    let pops = system.fluid.populations();
    let p = system.global_sum(|idx| {
        let mut m = [0.0; 3];
        for i in 0..Q {
            for a in 0..3 {
                m[a] += C[i][a] as f64 * pops.dir(i)[idx];
            }
        }
        m
    });
    [
        mean[0],
        mean[1],
        mean[2],
        (var[0] / n).sqrt(),
        (var[1] / n).sqrt(),
        (var[2] / n).sqrt(),
        p[0],
        p[1],
        p[2],
    ]
}

/// `[key, vx, vy, vz]` (or `[key, id, x, y, z, vx, vy, vz]` with `full`) of this rank's
/// particles; the key is the place in the one list (the storage index on a whole box).
fn local_rows(system: &CoupledSystem, full: bool) -> Vec<f64> {
    let p = &system.particles;
    let keys = system.order_keys();
    let mut out = Vec::with_capacity(p.len() * 8);
    for k in 0..p.len() {
        out.push(keys.get(k).map_or(k as f64, |&key| key as f64));
        if full {
            out.push(p.id[k] as f64);
            out.extend([0, 1, 2].map(|a| p.x[a][k]));
        }
        out.extend([0, 1, 2].map(|a| p.v[a][k]));
    }
    out
}

/// Checkpoints of a run on the ranks (per rank; see [`run_on_ranks`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RanksCheckpoints {
    /// Steps between two checkpoints (each rank writes its own file).
    pub every: Option<u64>,
    /// Continue from the newest step that every rank has a checkpoint of.
    pub resume: bool,
}

/// `result` where every rank succeeded; otherwise an error on every rank (collective: a rank
/// that stopped alone would leave the others waiting in their next exchange).
fn agree<T>(system: &CoupledSystem, result: Result<T, String>) -> Result<T, String> {
    let flags = system.gather(&[if result.is_ok() { 0.0 } else { 1.0 }]);
    match (result, flags.iter().position(|&f| f != 0.0)) {
        (Err(e), _) => Err(e),
        (Ok(_), Some(r)) => Err(format!("rank {r} failed (see its message)")),
        (Ok(v), None) => Ok(v),
    }
}

/// The checkpoint file of `rank` of `ranks` at `step`.
fn checkpoint_name(rank: usize, ranks: usize, step: u64) -> String {
    format!("checkpoint.rank{rank:04}-of-{ranks:04}.step{step:012}.bin")
}

/// The steps of this rank's checkpoint files in `out`, and the rank counts of any others.
fn checkpoint_steps(out: &Path, rank: usize, ranks: usize) -> (Vec<u64>, Vec<usize>) {
    let mine = format!("checkpoint.rank{rank:04}-of-{ranks:04}.step");
    let mut steps = Vec::new();
    let mut counts = Vec::new();
    for entry in std::fs::read_dir(out).into_iter().flatten().flatten() {
        let name = entry.file_name().to_string_lossy().to_string();
        if let Some(step) = name
            .strip_prefix(&mine)
            .and_then(|r| r.strip_suffix(".bin"))
            .and_then(|r| r.parse().ok())
        {
            steps.push(step);
        } else if let Some(n) = name
            .strip_prefix("checkpoint.rank")
            .and_then(|r| r.get(8..12))
            .and_then(|r| r.parse().ok())
        {
            counts.push(n);
        }
    }
    steps.sort_unstable();
    counts.sort_unstable();
    counts.dedup();
    (steps, counts)
}

/// Steps `file` for `steps` steps on the ranks of `comm` (`None`: the whole box in this
/// process) and, on rank 0, writes `particles.csv`, `statistics.csv` (every `every` steps)
/// and `timing.json` into `out`. With checkpoints, every rank writes its state to its own
/// file every `checkpoints.every` steps (the files of the step before are removed once all
/// ranks have written theirs); a resumed run continues from the newest step all ranks have,
/// on the same rank count, to the same bits as a run without the interruption. Returns rank
/// 0's timing.
pub fn run_on_ranks(
    file: &CaseFile,
    steps: u64,
    every: u64,
    out: &Path,
    comm: Option<Arc<dyn Communicator>>,
    checkpoints: &RanksCheckpoints,
) -> Result<Option<RanksTiming>, String> {
    let inputs = file.inputs();
    let case = derive(&inputs).map_err(|e| e.to_string())?;
    if every == 0 || steps == 0 || checkpoints.every == Some(0) {
        return Err("--steps, --every and --checkpoint-every must be positive".into());
    }
    if file.numerics.kernel != "fast" {
        return Err(format!(
            "numerics.kernel = \"{}\": a run on ranks steps the fast kernel (set numerics.kernel = \"fast\")",
            file.numerics.kernel
        ));
    }
    let ranks = comm.as_ref().map_or(1, |c| c.size());
    let rank = comm.as_ref().map_or(0, |c| c.rank());
    let root = rank == 0;
    if ranks > 1 {
        crate::coupling::decomposition::slab_bounds(case.nodes_per_side, ranks)?;
    }
    // one rank probes the folder (their probes would share a name); all stop if it fails
    let writable = if root {
        super::run::check_writable(out).map_err(|e| e.to_string())
    } else {
        Ok(())
    };
    if let Some(c) = &comm {
        let ok = c.all_gather(&[if writable.is_ok() { 1.0 } else { 0.0 }]);
        if ok[0] == 0.0 {
            return Err(writable
                .err()
                .unwrap_or_else(|| format!("{} cannot be written (rank 0)", out.display())));
        }
    }
    writable?;
    let positions = initial_positions(&inputs, &case);
    let mut system = build_rank_system(&inputs, &case, &positions, comm.clone());
    let kernel = FastKernel::new();
    let case_hash = super::checkpoint::case_hash(&file.physics_fingerprint());
    let mut rows: Vec<f64> = Vec::new();
    let (saved, other_counts) = checkpoint_steps(out, rank, ranks);
    if checkpoints.resume {
        // the newest step that every rank has
        let all = system.gather(&[saved.len() as f64]);
        let lists: Vec<f64> = system.gather(&saved.iter().map(|&s| s as f64).collect::<Vec<_>>());
        let mut offset = 0;
        let mut common: Option<Vec<u64>> = None;
        for &count in &all {
            let list: Vec<u64> = lists[offset..offset + count as usize]
                .iter()
                .map(|&s| s as u64)
                .collect();
            offset += count as usize;
            common = Some(match common {
                None => list,
                Some(c) => c.into_iter().filter(|s| list.contains(s)).collect(),
            });
        }
        let Some(&step) = common.unwrap_or_default().last() else {
            let hint = if other_counts.iter().any(|&n| n != ranks) {
                format!(
                    "; it holds checkpoints of {} ranks: resume on that many (mpirun -np N)",
                    other_counts
                        .iter()
                        .map(|n| n.to_string())
                        .collect::<Vec<_>>()
                        .join(" or ")
                )
            } else {
                String::new()
            };
            return Err(format!(
                "{} has no checkpoint that all {ranks} ranks wrote{hint}",
                out.display()
            ));
        };
        let path = out.join(checkpoint_name(rank, ranks, step));
        let restored = super::checkpoint::Checkpoint::read(&path, Some(&case_hash))
            .map_err(|e| e.to_string())
            .and_then(|c| {
                system
                    .restore_state(&c.state)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                Ok(c)
            });
        let c = agree(&system, restored)?;
        rows = c
            .accumulators
            .iter()
            .find(|(k, _)| k == STATISTICS_ROWS)
            .map(|(_, v)| v.clone())
            .unwrap_or_default();
    }
    let write_checkpoint = |system: &CoupledSystem, rows: &[f64]| -> Result<(), String> {
        let step = system.fluid.time();
        let path = out.join(checkpoint_name(rank, ranks, step));
        let written = super::checkpoint::Checkpoint {
            state: system.save_state(),
            samples: Vec::new(),
            accumulators: vec![(STATISTICS_ROWS.to_string(), rows.to_vec())],
            case_hash: case_hash.clone(),
            seed: inputs.seed,
        }
        .write(&path)
        .map_err(|e| format!("{}: {e}", path.display()));
        // once every rank has written this step's file, the older ones may go
        agree(system, written)?;
        for old in checkpoint_steps(out, rank, ranks).0 {
            if old < step {
                let _ = std::fs::remove_file(out.join(checkpoint_name(rank, ranks, old)));
            }
        }
        Ok(())
    };
    let start = system.fluid.time();
    if start > steps {
        return Err(format!(
            "the checkpoint is at step {start}, beyond --steps {steps}"
        ));
    }
    let began = Instant::now();
    // the last step's sample, when it is not on the sampling grid: written, not checkpointed
    // (a run continued later samples on the grid only)
    let mut last = Vec::new();
    for n in start + 1..=steps {
        system.step(&kernel).map_err(|e| format!("step {n}: {e}"))?;
        if n % every == 0 || n == steps {
            let gathered = system.gather(&local_rows(&system, false));
            let target = if n % every == 0 { &mut rows } else { &mut last };
            target.push(n as f64);
            target.extend(sample(&system, &gathered));
        }
        if checkpoints.every.is_some_and(|k| n % k == 0) {
            write_checkpoint(&system, &rows)?;
        }
    }
    rows.extend(last);
    let mut stats = format!("{STATISTICS_HEADER}\n");
    for r in rows.chunks_exact(10) {
        let line: Vec<String> = r[1..].iter().map(|v| format!("{v:e}")).collect();
        stats.push_str(&format!("{},{}\n", r[0] as u64, line.join(",")));
    }
    let steps = steps - start;
    let wall = began.elapsed().as_secs_f64();
    let pt = system.phase_times;
    // the slowest rank per phase
    let slowest = |x: f64| system.gather(&[x]).into_iter().fold(0.0, f64::max);
    let per = |x: f64| slowest(x) / steps.max(1) as f64;
    let phases = PhaseTimes {
        sort: per(pt.sort),
        grid: per(pt.grid),
        particles: per(pt.particles),
        spreading: per(pt.spreading),
        sources: per(pt.sources),
        fluid: per(pt.fluid),
        communication: per(pt.communication),
        steps: pt.steps,
    };
    let seconds_per_step = slowest(wall) / steps.max(1) as f64;
    let sent = slowest(system.doubles_sent() as f64) / steps.max(1) as f64;
    let rows = system.gather(&local_rows(&system, true));
    if !root {
        return Ok(None);
    }
    let mut all: Vec<&[f64]> = rows.chunks_exact(8).collect();
    all.sort_unstable_by_key(|r| r[1] as u64);
    let mut text = String::from("id,x,y,z,vx,vy,vz\n");
    for r in all {
        text.push_str(&format!(
            "{},{:e},{:e},{:e},{:e},{:e},{:e}\n",
            r[1] as u64, r[2], r[3], r[4], r[5], r[6], r[7]
        ));
    }
    let io = |p: PathBuf, e: std::io::Error| format!("{}: {e}", p.display());
    atomic::write(&out.join("particles.csv"), text.as_bytes())
        .map_err(|e| io(out.join("particles.csv"), e))?;
    atomic::write(&out.join("statistics.csv"), stats.as_bytes())
        .map_err(|e| io(out.join("statistics.csv"), e))?;
    let timing = RanksTiming {
        ranks,
        threads: rayon::current_num_threads(),
        nodes: case.nodes_per_side.pow(3),
        particles: case.particles,
        steps,
        seconds_per_step,
        communication_share: phases.communication / seconds_per_step.max(1e-300),
        phases,
        doubles_sent_per_step: sent,
    };
    let value = serde_json::to_value(&timing).expect("serialises");
    atomic::write_json(&out.join("timing.json"), &value)
        .map_err(|e| io(out.join("timing.json"), e))?;
    Ok(Some(timing))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coupling::thread_ranks::ThreadRank;

    fn case(particles: usize) -> CaseFile {
        let mut c = CaseFile::default();
        c.physics.re_p = 0.6;
        c.physics.l_over_dp = 64.0;
        c.physics.particles = Some(particles);
        c.numerics.steps_per_stokes = 100.0;
        c
    }

    /// Runs `file` on `ranks` in-process ranks (1: the whole box) into `out`; rank 0's result.
    fn on_threads(
        file: &CaseFile,
        ranks: usize,
        steps: u64,
        out: &Path,
        checkpoints: &RanksCheckpoints,
    ) -> Result<Option<RanksTiming>, String> {
        if ranks == 1 {
            return run_on_ranks(file, steps, 10, out, None, checkpoints);
        }
        std::thread::scope(|s| {
            let handles: Vec<_> = ThreadRank::ranks(ranks)
                .into_iter()
                .map(|r| {
                    s.spawn(move || {
                        run_on_ranks(file, steps, 10, out, Some(Arc::new(r)), checkpoints)
                    })
                })
                .collect();
            let mut results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
            results.swap_remove(0)
        })
    }

    /// 16³ nodes with 800 particles, and with 6 (slabs without particles), on 2 and 4 ranks,
    /// stopped off the sampling grid and resumed from the per-rank checkpoints, write the
    /// files of the whole box; another rank count is refused.
    #[test]
    fn ranks_and_resumed_ranks_write_the_whole_box_files() {
        let root = std::env::temp_dir().join(format!("sedlbm-ranks-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let none = RanksCheckpoints {
            every: None,
            resume: false,
        };
        let every = RanksCheckpoints {
            every: Some(20),
            resume: false,
        };
        let resume = RanksCheckpoints {
            every: Some(20),
            resume: true,
        };
        for (particles, ranks) in [(800, 2), (6, 4)] {
            let file = case(particles);
            let dir = root.join(format!("p{particles}"));
            on_threads(&file, 1, 60, &dir.join("whole"), &none).unwrap();
            on_threads(&file, 4, 60, &dir.join("four"), &none).unwrap();
            // stopped at step 45 (checkpoint at 40, last sample at 45 not on the grid)
            let cut = dir.join("cut");
            on_threads(&file, ranks, 45, &cut, &every).unwrap();
            on_threads(&file, ranks, 60, &cut, &resume).unwrap();
            let read = |d: &str, f: &str| std::fs::read_to_string(dir.join(d).join(f)).unwrap();
            for f in ["particles.csv", "statistics.csv"] {
                assert_eq!(read("four", f), read("whole", f), "{particles}: {f}");
                assert_eq!(read("cut", f), read("whole", f), "{particles}: {f}");
            }
            assert_eq!(read("whole", "statistics.csv").lines().count(), 7);
            // the checkpoints of this rank count cannot resume 3 ranks
            let err = on_threads(&file, 3, 80, &cut, &resume).unwrap_err();
            assert!(
                err.contains(&format!("checkpoints of {ranks} ranks")),
                "{err}"
            );
        }
        std::fs::remove_dir_all(&root).unwrap();
    }
}
