//! Criterion benchmarks of the coupled step (the same systems as `sedlbm bench`): the paper's
//! base case (50³, 152 789 particles) and the quarter-size box (32³, 40 053 particles) on the
//! fast path, and the quarter box on the reference path. Each iteration is one coupled step.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sedlbm::benchmark::base_case_system;
use sedlbm::fluid::kernel_by_name;

fn coupled_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("coupled_step");
    group.sample_size(10);
    // each step runs on a worker of the pool, as on the command line (one wake-up per step
    // instead of one per parallel loop)
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .expect("a thread pool");
    let cases = [
        ("fast", "base", 200.0),
        ("fast", "quarter", 128.0),
        ("reference", "quarter", 128.0),
    ];
    for (kernel_name, case, l_over_dp) in cases {
        let kernel = kernel_by_name(kernel_name).expect("registered kernel");
        let mut system = base_case_system(l_over_dp);
        group.throughput(Throughput::Elements(system.particles.len() as u64));
        group.bench_function(BenchmarkId::new(kernel_name, case), |b| {
            b.iter(|| pool.install(|| system.step(kernel.as_ref()).expect("the base case steps")))
        });
    }
    group.finish();
}

criterion_group!(benches, coupled_step);
criterion_main!(benches);
