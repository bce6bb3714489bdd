//! `sedlbm trajectories`: a case stepped on the ranks of this job (one process without MPI;
//! `mpirun -np N` with the `mpi` feature), writing what must not depend on the rank count —
//! the particles' final positions and velocities, and sampled statistics — and the time each
//! phase took, communication included (issue #7, items 3 and 4).
//!
//! `statistics.csv` has the columns of `sedlbm run`'s `timeseries.csv` (the zero-volume-flux
//! frame). They are formed from the particles of all ranks gathered in the order of the one
//! list of all particles, and the fluid sums from per-plane sums added in plane order, so
//! that they too are the same bits on any rank count.

use super::atomic;
use super::ranks::{checkpoint_name, checkpoint_steps, RunRanks};
use crate::cases::setup::{build_rank_system, initial_positions};
use crate::cases::{derive, file::CaseFile};
use crate::coupling::decomposition::Communicator;
use crate::coupling::{CoupledSystem, PhaseTimes};
use crate::fluid::parallel::with_workers_awake;
use crate::fluid::FastKernel;
use crate::io::run::{csv_line, CSV_HEADER};
use crate::statistics::{snapshot, Snapshot};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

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
    /// The fingerprint of the final state ([`CoupledSystem::state_hash`], the same on any
    /// rank count).
    pub state_hash: String,
}

/// The sample of one step, as `sedlbm run` takes it ([`snapshot`]: zero-volume-flux frame,
/// from the particles of all ranks in the one order).
fn sample(system: &mut CoupledSystem) -> Snapshot {
    system.with_all_particles(snapshot)
}

/// `particles.csv`: id, position and velocity of every particle (of all ranks), in id order.
fn particles_csv(system: &CoupledSystem) -> String {
    let p = &system.particles;
    let order = p.id_order();
    let mut text = String::from("id,x,y,z,vx,vy,vz\n");
    for k in order {
        text.push_str(&format!(
            "{},{:e},{:e},{:e},{:e},{:e},{:e}\n",
            p.id[k], p.x[0][k], p.x[1][k], p.x[2][k], p.v[0][k], p.v[1][k], p.v[2][k]
        ));
    }
    text
}

/// Checkpoints of a run on the ranks (per rank; see [`run_on_ranks`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RanksCheckpoints {
    /// Steps between two checkpoints (each rank writes its own file).
    pub every: Option<u64>,
    /// Continue from the newest step that every rank has a checkpoint of.
    pub resume: bool,
}

/// `result` where every rank succeeded; otherwise on every rank the first failing rank's error
/// (collective: a rank that stopped alone would leave the others waiting in their next
/// exchange).
fn agree<T>(ranks: &RunRanks, result: Result<T, String>) -> Result<T, String> {
    ranks
        .agree(result.map_err(|e| (1, e)))
        .map_err(|e| match ranks.size() {
            1 => e.message,
            n => format!("rank {} of {n}: {}", e.rank, e.message),
        })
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
    let mut samples: Vec<Snapshot> = Vec::new();
    let job = RunRanks::new(comm.clone());
    let (saved, other_counts) = checkpoint_steps(out, rank, ranks);
    if checkpoints.resume {
        // the newest step that every rank has
        let Some(step) = job.newest_common_step(&saved) else {
            let hint = if other_counts.is_empty() {
                String::new()
            } else {
                format!(
                    "; it holds checkpoints of {} ranks: resume on that many (mpirun -np N)",
                    other_counts
                        .iter()
                        .map(|n| n.to_string())
                        .collect::<Vec<_>>()
                        .join(" or ")
                )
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
        let c = agree(&job, restored)?;
        samples = c.samples;
    }
    let write_checkpoint = |system: &CoupledSystem, samples: &[Snapshot]| -> Result<(), String> {
        let step = system.fluid.time();
        let path = out.join(checkpoint_name(rank, ranks, step));
        let written = super::checkpoint::Checkpoint {
            state: system.save_state(),
            samples: samples.to_vec(),
            accumulators: Vec::new(),
            case_hash: case_hash.clone(),
            seed: inputs.seed,
        }
        .write(&path)
        .map_err(|e| format!("{}: {e}", path.display()));
        // once every rank has written this step's file, the older ones may go
        agree(&job, written)?;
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
    let mut last = None;
    for n in start + 1..=steps {
        // as a run steps (`io::run`): the pool's workers polling through the step
        with_workers_awake(|| system.step(&kernel)).map_err(|e| format!("step {n}: {e}"))?;
        if n % every == 0 || n == steps {
            let snap = sample(&mut system);
            if n % every == 0 {
                samples.push(snap);
            } else {
                last = Some(snap);
            }
        }
        if checkpoints.every.is_some_and(|k| n % k == 0) {
            write_checkpoint(&system, &samples)?;
        }
    }
    samples.extend(last);
    // the columns of `sedlbm run`'s timeseries.csv
    let mut stats = format!("{CSV_HEADER}\n");
    for snap in &samples {
        stats.push_str(&csv_line(snap, file.numerics.steps_per_stokes, case.v_t));
        stats.push('\n');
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
    let text = system.with_all_particles(particles_csv);
    let state_hash = format!("{:016x}", system.state_hash());
    if !root {
        return Ok(None);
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
        state_hash,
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
