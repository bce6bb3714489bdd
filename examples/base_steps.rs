//! Runs `N` coupled steps of the paper's base case (50³ nodes, 152 789 particles, the fast
//! path) and nothing else: the workload for counting instructions per step with
//! `valgrind --tool=cachegrind`, which is deterministic where wall-clock timing on a shared
//! machine is not (issue #16; README, performance). The count of one step is the difference
//! between runs of `N` and `0` steps, divided by `N` (with `N = 4`, a quarter of the particle
//! sort that runs every 64 steps, at step 0, is in it). Run with `RAYON_NUM_THREADS=1` for the
//! README's counts:
//!
//! `RAYON_NUM_THREADS=1 valgrind --tool=cachegrind --cache-sim=no target/release/examples/base_steps 4`
//!
//! A second argument, `self_correction`, counts the base case with `self_correction = true`.
//! The steps are the bench's: without the collision's node values (since the 20th session;
//! the README's earlier counts stored them every step).

use sedlbm::benchmark::{base_case_variant, BaseVariant};
use sedlbm::fluid::kernel_by_name;

fn main() {
    let steps: usize = match std::env::args().nth(1).map(|s| s.parse()) {
        None => 1,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("base_steps: the number of steps must be a whole number ({e})");
            std::process::exit(2);
        }
    };
    let variant = match std::env::args().nth(2).as_deref() {
        None | Some("default") => BaseVariant::Default,
        Some("self_correction") => BaseVariant::SelfCorrection,
        Some(other) => {
            eprintln!("base_steps: unknown variant {other:?} (default, self_correction)");
            std::process::exit(2);
        }
    };
    let kernel = kernel_by_name("fast").expect("the fast kernel is registered");
    let mut system = base_case_variant(200.0, variant);
    // as `sedlbm bench` times the step, and a run takes nine steps in ten: without storing the
    // collision's node values
    system.fluid.write_node_values = false;
    let start = std::time::Instant::now();
    for _ in 0..steps {
        if let Err(e) = system.step(kernel.as_ref()) {
            eprintln!("base_steps: the base case failed to step: {e}");
            std::process::exit(1);
        }
    }
    // the wall clock of the steps alone (the set-up excluded), for alternated timings
    let seconds = start.elapsed().as_secs_f64();
    if steps > 0 {
        eprintln!(
            "base_steps: {steps} steps in {seconds:.3} s, {:.2} ms per step",
            1e3 * seconds / steps as f64
        );
    }
}
