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

/// Steps `file` for `steps` steps on the ranks of `comm` (`None`: the whole box in this
/// process) and, on rank 0, writes `particles.csv`, `statistics.csv` (every `every` steps)
/// and `timing.json` into `out`. Returns rank 0's timing.
pub fn run_on_ranks(
    file: &CaseFile,
    steps: u64,
    every: u64,
    out: &Path,
    comm: Option<Arc<dyn Communicator>>,
) -> Result<Option<RanksTiming>, String> {
    let inputs = file.inputs();
    let case = derive(&inputs).map_err(|e| e.to_string())?;
    if every == 0 || steps == 0 {
        return Err("--steps and --every must be positive".into());
    }
    let ranks = comm.as_ref().map_or(1, |c| c.size());
    let root = comm.as_ref().is_none_or(|c| c.rank() == 0);
    if ranks > 1 {
        crate::coupling::decomposition::slab_bounds(case.nodes_per_side, ranks)?;
    }
    if root {
        super::run::check_writable(out).map_err(|e| e.to_string())?;
    }
    let positions = initial_positions(&inputs, &case);
    let mut system = build_rank_system(&inputs, &case, &positions, comm.clone());
    let kernel = FastKernel::new();
    let mut stats = format!("{STATISTICS_HEADER}\n");
    let began = Instant::now();
    for n in 1..=steps {
        system.step(&kernel).map_err(|e| format!("step {n}: {e}"))?;
        if n % every == 0 || n == steps {
            let rows = system.gather(&local_rows(&system, false));
            let s = sample(&system, &rows);
            let line: Vec<String> = s.iter().map(|v| format!("{v:e}")).collect();
            stats.push_str(&format!("{n},{}\n", line.join(",")));
        }
    }
    let wall = began.elapsed().as_secs_f64();
    let pt = system.phase_times;
    // the slowest rank per phase
    let slowest = |x: f64| system.gather(&[x]).into_iter().fold(0.0, f64::max);
    let per = |x: f64| slowest(x) / steps as f64;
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
    let seconds_per_step = slowest(wall) / steps as f64;
    let sent = slowest(system.doubles_sent() as f64) / steps as f64;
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
