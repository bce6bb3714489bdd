//! The peer comparison: lbmpy's in-place D3Q19 kernels (AA, f64, generated C with the CPU's
//! widest SIMD intrinsics and OpenMP; `../shared/bench/lbmpy_bench.py --pattern aa
//! --kernel-only`) against the fast kernel on the same grid and thread count, alternated in one
//! run so the ratio of medians holds on a shared, noisy machine. Two variants (issue #16): MRT
//! with Guo forcing from a force field (`--method mrt --force guo`, the same class of scheme as
//! this one: moment-space relaxation with a force field) and SRT without force, the fastest. The fast kernel's figure is its whole
//! periodic step without node values (the periodic images are handled inside the step); the
//! peer's excludes its ghost-layer exchange, which favours the peer.

use super::timing::{median, Sampling};
use super::{fluid_step_time, mlups};
use crate::fluid::FluidKernel;
use serde::Serialize;
use std::path::PathBuf;
use std::process::Command;

/// How to run the peer.
#[derive(Clone, Debug)]
pub struct PeerSetup {
    /// The Python interpreter with lbmpy installed.
    pub python: PathBuf,
    /// The benchmark script.
    pub script: PathBuf,
    /// Grid edges.
    pub sizes: Vec<usize>,
}

/// One lbmpy kernel: its collision operator and forcing.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PeerVariant {
    /// Name in the tables.
    pub name: &'static str,
    /// `--method` of the script.
    pub method: &'static str,
    /// `--force` of the script.
    pub force: &'static str,
}

/// The variants compared, the yardstick first.
pub const VARIANTS: [PeerVariant; 2] = [
    PeerVariant {
        name: "MRT + Guo force",
        method: "mrt",
        force: "guo",
    },
    PeerVariant {
        name: "SRT, no force",
        method: "srt",
        force: "none",
    },
];

/// One thread count of the comparison.
#[derive(Clone, Debug, Serialize)]
pub struct PeerRound {
    /// Threads of both codes.
    pub threads: usize,
    /// The fast kernel's MLUPS, one per round.
    pub sedlbm_mlups: Vec<f64>,
    /// The peer's MLUPS, one per round (NaN where a run failed).
    pub peer_mlups: Vec<f64>,
    /// Median of `sedlbm_mlups` over median of `peer_mlups`.
    pub ratio_of_medians: f64,
}

/// The comparison of one variant on one grid at 1 thread and at the run's thread count.
#[derive(Clone, Debug, Serialize)]
pub struct PeerComparison {
    /// Grid edge.
    pub n: usize,
    /// The lbmpy kernel.
    pub variant: PeerVariant,
    /// The peer's command line (with `{threads}`).
    pub command: String,
    /// One entry per thread count.
    pub rounds: Vec<PeerRound>,
}

/// Runs the peer once and returns its MLUPS (its last line is `MLUPS <value>`).
fn run_peer(
    setup: &PeerSetup,
    n: usize,
    variant: PeerVariant,
    threads: usize,
) -> Result<f64, String> {
    let out = Command::new(&setup.python)
        .arg(&setup.script)
        .args(["--n", &n.to_string()])
        .args(["--threads", &threads.to_string()])
        .args(["--method", variant.method, "--force", variant.force])
        .args(["--precision", "f64", "--pattern", "aa", "--kernel-only"])
        .output()
        .map_err(|e| format!("cannot start {}: {e}", setup.python.display()))?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines()
        .rev()
        .find_map(|l| l.strip_prefix("MLUPS ").and_then(|v| v.trim().parse().ok()))
        .ok_or_else(|| {
            format!(
                "the peer printed no MLUPS line (exit {}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr)
                    .lines()
                    .last()
                    .unwrap_or("")
            )
        })
}

/// Every variant on every grid of `setup`.
pub fn compare_all(
    setup: &PeerSetup,
    fast: &dyn FluidKernel,
    threads: usize,
    quick: bool,
    progress: &mut impl FnMut(&str),
) -> Vec<PeerComparison> {
    let mut out = Vec::new();
    for &n in &setup.sizes {
        for variant in VARIANTS {
            out.push(compare(setup, n, variant, fast, threads, quick, progress));
        }
    }
    out
}

/// Alternates the fast kernel and the peer's `variant` on `n³`, `rounds` times per thread
/// count.
pub fn compare(
    setup: &PeerSetup,
    n: usize,
    variant: PeerVariant,
    fast: &dyn FluidKernel,
    threads: usize,
    quick: bool,
    progress: &mut impl FnMut(&str),
) -> PeerComparison {
    let rounds = if quick { 1 } else { 3 };
    let sampling = Sampling {
        warmup_steps: 4,
        step_multiple: 2,
        min_sample_s: 0.5,
        samples: 5,
    };
    let mut counts = vec![1];
    if threads > 1 {
        counts.push(threads);
    }
    let mut out = Vec::new();
    for t in counts {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .expect("a thread pool");
        let (mut ours, mut theirs) = (Vec::new(), Vec::new());
        for _ in 0..rounds {
            let st = pool.install(|| fluid_step_time(fast, n, false, sampling));
            ours.push(mlups(n, st.median_ms));
            let peer = run_peer(setup, n, variant, t).unwrap_or_else(|e| {
                progress(&format!("peer failed: {e}"));
                f64::NAN
            });
            theirs.push(peer);
            progress(&format!(
                "peer {n}³, {t} thread(s): sedlbm fast {:.1} MLUPS, lbmpy AA {} {:.1} MLUPS",
                ours.last().unwrap(),
                variant.name,
                peer
            ));
        }
        let finite: Vec<f64> = theirs.iter().copied().filter(|v| v.is_finite()).collect();
        out.push(PeerRound {
            threads: t,
            ratio_of_medians: median(&ours) / median(&finite),
            sedlbm_mlups: ours,
            peer_mlups: theirs,
        });
    }
    PeerComparison {
        n,
        variant,
        command: format!(
            "{} {} --n {n} --threads {{threads}} --method {} --force {} --precision f64 --pattern aa --kernel-only",
            setup.python.display(),
            setup.script.display(),
            variant.method,
            variant.force,
        ),
        rounds: out,
    }
}

/// The comparisons as one markdown table.
pub fn markdown(all: &[PeerComparison]) -> String {
    let mut s = String::from(
        "| grid, f64 | lbmpy kernel (AA, kernel alone) | threads | sedlbm fast, MLUPS (median) | lbmpy, MLUPS (median) | ratio |\n|---|---|---|---|---|---|\n",
    );
    for p in all {
        s.push_str(&rows(p));
    }
    if let Some(p) = all.first() {
        s.push_str(&format!("\nPeer command (e.g.): `{}`\n", p.command));
    }
    s
}

/// The rows of one comparison.
fn rows(p: &PeerComparison) -> String {
    let mut s = String::new();
    for r in &p.rounds {
        let finite: Vec<f64> = r
            .peer_mlups
            .iter()
            .copied()
            .filter(|v| v.is_finite())
            .collect();
        s.push_str(&format!(
            "| {}³ | {} | {} | {:.1} | {:.1} | {:.2} |\n",
            p.n,
            p.variant.name,
            r.threads,
            median(&r.sedlbm_mlups),
            median(&finite),
            r.ratio_of_medians
        ));
    }
    s
}
