fn main() {
    use sedlbm::fluid::*;
    let n: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().unwrap())
        .unwrap_or(64);
    let name = std::env::args().nth(2).unwrap_or("fast".into());
    let kernel = kernel_by_name(&name).unwrap();
    let mut lat = FluidLattice::new(
        Grid::periodic_box([n, n, n]),
        SchemeParams::paper(0.01),
        YBoundary::Periodic,
    )
    .unwrap();
    lat.write_node_values = std::env::args().nth(3).is_none();
    for _ in 0..4 {
        kernel.step(&mut lat, &Forcing::none());
    }
    let steps = 400;
    let t = std::time::Instant::now();
    for _ in 0..steps {
        kernel.step(&mut lat, &Forcing::none());
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "{name} {n}^3: {:.1} MLUPS",
        (n * n * n * steps) as f64 / dt / 1e6
    );
}
