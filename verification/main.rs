//! The verification harness for `cargo test`: every quick-suite case of `sedlbm verify`, run
//! on the reference kernel, must pass; plus the goldens of `golden/` and the run-control
//! tests of the binary (`run_control.rs`: restarts, bad input).

mod cluster;
mod golden;
#[cfg(feature = "mpi")]
mod mpi;
mod run_control;

use sedlbm::fluid::ReferenceKernel;
use sedlbm::verification::report::{table_header, table_row};
use sedlbm::verification::{all_cases, run_cases, Suite};

/// Case-name prefixes, one test each below.
const FAMILIES: &[&str] = &[
    "shear_wave/x/",
    "shear_wave/xy/",
    "taylor_green/",
    "abc_flow/",
    "kolmogorov/",
    "poiseuille/",
    "conservation",
    "sources",
    "stability/",
    "particles/closures",
    "particles/mapping",
    "particles/one_way/",
    "particles/momentum/",
    "particles/hasimoto",
    "particles/self_correction/",
    "particles/caflisch_luke",
    "kernels/fluid",
    "kernels/coupled/",
    "determinism/",
    "statistics/",
    "suspension/",
    "particles/lift",
    "timestep/",
];

/// Runs the quick cases whose name starts with `prefix` and fails with the table if any row fails.
fn assert_family_passes(prefix: &str) {
    let kernel = ReferenceKernel::new();
    let rows = run_cases(Suite::Quick, Some(&format!("{prefix}*")), &kernel, |_| {});
    assert!(!rows.is_empty(), "no rows for {prefix}");
    let table: Vec<String> = rows.iter().map(table_row).collect();
    let failed = rows.iter().filter(|r| !r.pass).count();
    assert!(
        failed == 0,
        "{failed} row(s) failed:\n{}\n{}",
        table_header(),
        table.join("\n")
    );
    println!("{}\n{}", table_header(), table.join("\n"));
}

#[test]
fn every_quick_case_belongs_to_a_tested_family() {
    for case in all_cases().iter().filter(|c| c.in_suite(Suite::Quick)) {
        assert!(
            FAMILIES.iter().any(|f| case.name.starts_with(f)),
            "case {} is not covered by a test",
            case.name
        );
    }
}

#[test]
fn shear_wave_x() {
    assert_family_passes(FAMILIES[0]);
}

#[test]
fn shear_wave_xy() {
    assert_family_passes(FAMILIES[1]);
}

#[test]
fn taylor_green() {
    assert_family_passes(FAMILIES[2]);
}

#[test]
fn abc_flow() {
    assert_family_passes(FAMILIES[3]);
}

#[test]
fn kolmogorov() {
    assert_family_passes(FAMILIES[4]);
}

#[test]
fn poiseuille() {
    assert_family_passes(FAMILIES[5]);
}

#[test]
fn conservation() {
    assert_family_passes(FAMILIES[6]);
}

#[test]
fn sources() {
    assert_family_passes(FAMILIES[7]);
}

#[test]
fn stability() {
    assert_family_passes(FAMILIES[8]);
}

#[test]
fn particle_closures() {
    assert_family_passes(FAMILIES[9]);
}

#[test]
fn particle_mapping() {
    assert_family_passes(FAMILIES[10]);
}

#[test]
fn particle_one_way() {
    assert_family_passes(FAMILIES[11]);
}

#[test]
fn particle_momentum() {
    assert_family_passes(FAMILIES[12]);
}

#[test]
fn particle_hasimoto() {
    assert_family_passes(FAMILIES[13]);
}

#[test]
fn particle_self_correction() {
    assert_family_passes(FAMILIES[14]);
}

#[test]
fn particle_caflisch_luke() {
    assert_family_passes(FAMILIES[15]);
}

#[test]
fn kernels_fluid() {
    assert_family_passes(FAMILIES[16]);
}

#[test]
fn kernels_coupled() {
    assert_family_passes(FAMILIES[17]);
}

#[test]
fn determinism() {
    assert_family_passes(FAMILIES[18]);
}

#[test]
fn statistics() {
    assert_family_passes(FAMILIES[19]);
}

#[test]
fn suspension() {
    assert_family_passes(FAMILIES[20]);
}

#[test]
fn particle_lift() {
    assert_family_passes(FAMILIES[21]);
}

#[test]
fn timestep() {
    assert_family_passes(FAMILIES[22]);
}
