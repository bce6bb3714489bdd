//! `determinism/threads`: the same coupled run on 1 and on 2 threads ends in bit-identical
//! states (equal [`CoupledSystem::state_hash`]) after 200 steps, for each kernel. Every
//! parallel reduction of the code sums per-row or per-chunk partial results in a fixed order
//! and every parallel write goes to a disjoint part of the fields, so the thread count cannot
//! change a bit; this case proves it on the dense system of `kernels/coupled` with the
//! self-interaction correction on (the branch with the most parallel passes).

use super::coupled_system;
use crate::coupling::{CoupledSystem, CouplingOptions};
use crate::fluid::{kernel_by_name, FluidKernel};
use crate::verification::{Case, Row, Suite};

const STEPS: usize = 200;

/// The state hash after `steps` steps of `kernel` on a pool of `threads` threads.
pub fn hash_after(kernel: &dyn FluidKernel, threads: usize, steps: usize) -> u64 {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool");
    pool.install(|| {
        let mut s: CoupledSystem = coupled_system(CouplingOptions {
            self_correction: true,
            ..CouplingOptions::default()
        });
        for _ in 0..steps {
            s.step(kernel).expect("valid step");
        }
        s.state_hash()
    })
}

/// The quick-suite case: one row per kernel (measured 1 when the hashes agree).
pub fn cases() -> Vec<Case> {
    let name = "determinism/threads".to_string();
    let ids: Vec<String> = ["reference", "fast"]
        .iter()
        .map(|k| format!("{name}/{k}"))
        .collect();
    let rows = ids.clone();
    vec![Case::new(name, ids, Suite::Quick, move |_| {
        ["reference", "fast"]
            .iter()
            .zip(&rows)
            .map(|(k, id)| {
                let kernel = kernel_by_name(k).expect("built-in kernel");
                let one = hash_after(kernel.as_ref(), 1, STEPS);
                let two = hash_after(kernel.as_ref(), 2, STEPS);
                Row::within(
                    id.clone(),
                    "state hash, 1 thread == 2 threads after 200 steps (1 = equal)",
                    if one == two { 1.0 } else { 0.0 },
                    1.0,
                    0.0,
                )
                .with_kernel(k)
            })
            .collect()
    })]
}
