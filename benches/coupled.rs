//! Criterion benchmarks of the coupled step (the same systems as `sedlbm bench`): the paper's
//! base case (50³, 152 789 particles) and the quarter-size box (32³, 40 053 particles) on the
//! fast path, and the quarter box on the reference path. Each iteration is one coupled step.
//! `vorticity_filter`: the Oseen-filtered vorticity of `lift_vorticity = "oseen_filtered"`
//! alone on the base case's 50³ box (issue #17's reading for Fig. 6a), one call per iteration.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sedlbm::benchmark::base_case_system;
use sedlbm::coupling::filtered_vorticity::VorticityFilter;
use sedlbm::fluid::{kernel_by_name, Grid, VectorField};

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

fn vorticity_filter(c: &mut Criterion) {
    let mut group = c.benchmark_group("vorticity_filter");
    group.sample_size(20);
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .expect("a thread pool");
    let grid = Grid::periodic_box([50; 3]);
    // a smooth field with every component and axis present; σ = 5 h, the base case's ν/V_t
    let u = VectorField::from_fn(&grid, |x| {
        let [a, b, c] = x.map(|v| v as f64 * 2.0 * std::f64::consts::PI / 50.0);
        [(b + 2.0 * c).sin(), (3.0 * a).cos(), (a - b).sin()]
    });
    let filter = VorticityFilter::new(grid.n(), 5.0);
    let mut out = VectorField::filled(&grid, [0.0; 3]);
    group.throughput(Throughput::Elements(grid.interior_len() as u64));
    group.bench_function("50", |b| {
        b.iter(|| pool.install(|| filter.vorticity(&grid, &u, &mut out)))
    });
    group.finish();
}

criterion_group!(benches, coupled_step, vorticity_filter);
criterion_main!(benches);
