//! `determinism/threads`: the same coupled run on 1 and on 2 threads ends in bit-identical
//! states (equal [`CoupledSystem::state_hash`]) after 200 steps, for each kernel. Every
//! parallel reduction of the code sums per-row or per-chunk partial results in a fixed order
//! and every parallel write goes to a disjoint part of the fields, so the thread count cannot
//! change a bit; this case proves it on the dense system of `kernels/coupled` with the
//! self-interaction correction on (the branch with the most parallel passes), and on the fast
//! path with 40 000 particles, where the slab bucketing takes its parallel branch too (from
//! 32 768 particles; the end positions are written by the parallel chunks).
//!
//! `determinism/simd/particles`: the fast particle path (closures in SIMD lanes, spreading)
//! run at every instruction-set level this CPU has ends in the same state: its code fuses no
//! product and sum, so the level only chooses the register width. The fluid kernel is the
//! fast one at the CPU's own level throughout (its baseline build differs at round-off, by
//! design: it has no fused multiply-add).

use super::{coupled_system, coupled_system_of};
use crate::coupling::{CoupledSystem, CouplingOptions};
use crate::fluid::fast::SimdLevel;
use crate::fluid::{kernel_by_name, FluidKernel};
use crate::verification::{Case, Row, Suite};

const STEPS: usize = 200;
/// Particles of the run that reaches the parallel bucketing.
const MANY: usize = 40_000;
// the many-particle row must take the parallel branches of the bucketing
const _: () = assert!(MANY > crate::coupling::fast_particles::PARALLEL_MIN_BUCKETING);
/// Steps of that run.
const MANY_STEPS: usize = 100;

/// The options of these runs: the self-interaction correction on.
fn options() -> CouplingOptions {
    CouplingOptions {
        self_correction: true,
        ..CouplingOptions::default()
    }
}

/// The state hash after `steps` steps of `kernel` on a pool of `threads` threads, from the
/// system `make` builds (on that pool).
fn hash_of(
    kernel: &dyn FluidKernel,
    threads: usize,
    steps: usize,
    make: impl FnOnce() -> CoupledSystem + Send,
) -> u64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool");
    pool.install(|| {
        let mut s = make();
        for _ in 0..steps {
            s.step(kernel).expect("valid step");
        }
        s.state_hash()
    })
}

/// The state hash after `steps` steps of `kernel` on a pool of `threads` threads.
pub fn hash_after(kernel: &dyn FluidKernel, threads: usize, steps: usize) -> u64 {
    hash_of(kernel, threads, steps, || coupled_system(options()))
}

/// 1 where the hashes agree, 0 where they do not.
fn equal(a: u64, b: u64) -> f64 {
    if a == b {
        1.0
    } else {
        0.0
    }
}

/// The quick-suite cases: one thread-count row per kernel, one with many particles, and one
/// row for the instruction-set levels (measured 1 when the hashes agree).
pub fn cases() -> Vec<Case> {
    let name = "determinism/threads".to_string();
    let mut ids: Vec<String> = ["reference", "fast"]
        .iter()
        .map(|k| format!("{name}/{k}"))
        .collect();
    ids.push(format!("{name}/fast/particles={MANY}"));
    let rows = ids.clone();
    let threads = Case::new(name, ids, Suite::Quick, move |_| {
        let mut out: Vec<Row> = ["reference", "fast"]
            .iter()
            .zip(&rows)
            .map(|(k, id)| {
                let kernel = kernel_by_name(k).expect("built-in kernel");
                let one = hash_after(kernel.as_ref(), 1, STEPS);
                let two = hash_after(kernel.as_ref(), 2, STEPS);
                Row::within(
                    id.clone(),
                    "state hash, 1 thread == 2 threads after 200 steps (1 = equal)",
                    equal(one, two),
                    1.0,
                    0.0,
                )
                .with_kernel(k)
            })
            .collect();
        let fast = kernel_by_name("fast").expect("built-in kernel");
        let many = |threads| {
            hash_of(fast.as_ref(), threads, MANY_STEPS, || {
                coupled_system_of(options(), MANY)
            })
        };
        out.push(
            Row::within(
                rows[2].clone(),
                "state hash, 1 thread == 2 threads, 40 000 particles, 100 steps (1 = equal)",
                equal(many(1), many(2)),
                1.0,
                0.0,
            )
            .with_kernel("fast"),
        );
        out
    });
    let id = "determinism/simd/particles".to_string();
    let simd = Case::new(id.clone(), vec![id.clone()], Suite::Quick, move |_| {
        let fast = kernel_by_name("fast").expect("built-in kernel");
        let levels = [SimdLevel::Baseline, SimdLevel::Avx2, SimdLevel::Avx512];
        // the levels this CPU has (an unsupported one falls back to the baseline)
        let mut hashes = Vec::new();
        for level in levels {
            let mut probe = crate::coupling::fast_particles::FastParticles::default();
            probe.set_level(level);
            if probe.level() != level {
                continue;
            }
            hashes.push(hash_of(fast.as_ref(), 2, STEPS, || {
                let mut s = coupled_system(options());
                s.set_particle_simd_level(level);
                s
            }));
        }
        let quantity = format!(
            "state hash equal at the {} instruction-set levels of this CPU, particle path, 200 steps (1 = equal)",
            hashes.len()
        );
        let all_equal = if hashes.iter().all(|&h| h == hashes[0]) {
            1.0
        } else {
            0.0
        };
        // a CPU with the baseline level alone has nothing to compare
        let row = if hashes.len() > 1 {
            Row::within(id.clone(), &quantity, all_equal, 1.0, 0.0)
        } else {
            Row::report(id.clone(), &quantity, all_equal, 1.0)
        };
        vec![row.with_kernel("fast")]
    });
    vec![threads, simd]
}
