//! Criterion benchmarks of the fluid kernels: one whole periodic step (collision, halo,
//! propagation) on n³ nodes, reported as time per step; MLUPS = n³ / time.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sedlbm::fluid::{
    kernel_by_name, FluidLattice, Forcing, Grid, SchemeParams, YBoundary, KERNEL_NAMES,
};
use std::hint::black_box;

fn fluid_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("fluid_step");
    group.sample_size(10);
    for &name in KERNEL_NAMES {
        let kernel = kernel_by_name(name).expect("registered kernel");
        for n in [32usize, 64] {
            let mut lattice = FluidLattice::new(
                Grid::periodic_box([n, n, n]),
                SchemeParams::paper(0.01),
                YBoundary::Periodic,
            )
            .expect("valid");
            group.throughput(Throughput::Elements((n * n * n) as u64));
            group.bench_with_input(BenchmarkId::new(name, n), &n, |b, _| {
                b.iter(|| kernel.step(black_box(&mut lattice), &Forcing::none()))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, fluid_step);
criterion_main!(benches);
