//! Criterion benchmarks of the fluid kernels (the same steps as `sedlbm bench`): one whole
//! periodic step (collision, periodic images, propagation) on n³ nodes for n = 32, 64, 128,
//! and for the fast kernel also the cache-cliff grids n = 62, 126, with and without the node
//! values ρ, u written; throughput in nodes, so MLUPS = elements/s.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sedlbm::benchmark::{CLIFF_SIZES, FLUID_SIZES};
use sedlbm::fluid::{
    kernel_by_name, FluidLattice, Forcing, Grid, SchemeParams, YBoundary, KERNEL_NAMES,
};
use std::hint::black_box;

fn fluid_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("fluid_step");
    group.sample_size(10);
    // each step runs on a worker of the pool, as on the command line (one wake-up per step
    // instead of one per parallel loop)
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .expect("a thread pool");
    for &name in KERNEL_NAMES {
        let kernel = kernel_by_name(name).expect("registered kernel");
        let cliff: &[usize] = if name == "fast" { &CLIFF_SIZES } else { &[] };
        for &n in FLUID_SIZES.iter().chain(cliff) {
            for node_values in [true, false] {
                let mut lattice = FluidLattice::new(
                    Grid::periodic_box([n, n, n]),
                    SchemeParams::paper(0.01),
                    YBoundary::Periodic,
                )
                .expect("valid");
                lattice.write_node_values = node_values;
                let id = if node_values {
                    name.to_string()
                } else {
                    format!("{name}/no_node_values")
                };
                group.throughput(Throughput::Elements((n * n * n) as u64));
                group.bench_with_input(BenchmarkId::new(id, n), &n, |b, _| {
                    b.iter(|| {
                        pool.install(|| kernel.step(black_box(&mut lattice), &Forcing::none()))
                    })
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, fluid_step);
criterion_main!(benches);
