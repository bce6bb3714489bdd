fn main() {
    let kernel = sedlbm::fluid::ReferenceKernel::new();
    let pattern = std::env::args().nth(1);
    println!("{}", sedlbm::verification::report::table_header());
    let t = std::time::Instant::now();
    sedlbm::verification::run_cases(
        sedlbm::verification::Suite::Quick,
        pattern.as_deref(),
        &kernel,
        |r| {
            println!(
                "{}  [{:.1}s]",
                sedlbm::verification::report::table_row(r),
                t.elapsed().as_secs_f64()
            );
        },
    );
}
