//! The `sedlbm` binary: see `sedlbm --help`.

fn main() -> std::process::ExitCode {
    sedlbm::cli::main()
}
