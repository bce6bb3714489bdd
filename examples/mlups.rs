fn main() {
    use sedlbm::fluid::*;
    let kernel = ReferenceKernel::new();
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(32);
    let mut lat = FluidLattice::new(
        Grid::periodic_box([n, n, n]),
        SchemeParams::paper(0.01),
        YBoundary::Periodic,
    )
    .unwrap();
    let steps = 50;
    let t = std::time::Instant::now();
    for _ in 0..steps {
        kernel.step(&mut lat, &Forcing::none());
    }
    let dt = t.elapsed().as_secs_f64();
    println!("{n}^3: {:.2} MLUPS", (n * n * n * steps) as f64 / dt / 1e6);
}
