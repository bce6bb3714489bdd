//! Goldens: short deterministic runs snapshotted as rounded numbers (insta, under `golden/`),
//! so that any change to the scheme's numbers shows up in review.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use sedlbm::fluid::diagnostics::{kinetic_energy, totals};
use sedlbm::fluid::{
    FluidKernel, FluidLattice, Forcing, Grid, ReferenceKernel, ScalarField, SchemeParams,
    VectorField, YBoundary,
};
use sedlbm::lattice::equilibrium::NodeState;
use std::f64::consts::PI;
use std::fmt::Write;

/// 10 significant digits.
fn sig(v: f64) -> String {
    format!("{v:.9e}")
}

fn with_golden_settings(f: impl FnOnce()) {
    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("../golden");
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(f);
}

/// 16³ Taylor–Green vortex (U = 0.01, ν = 0.02) with a random force field and mass source,
/// 20 steps of the reference kernel.
fn taylor_green_forced_summary(kernel: &dyn FluidKernel) -> String {
    let n = 16;
    let grid = Grid::periodic_box([n, n, n]);
    let k = 2.0 * PI / n as f64;
    let mut rng = Pcg64::seed_from_u64(7);
    let draws: Vec<[f64; 4]> = grid
        .interior()
        .map(|_| [0; 4].map(|_| 2.0 * rng.random::<f64>() - 1.0))
        .collect();
    let at = |x: [usize; 3]| draws[(x[2] * n + x[1]) * n + x[0]];
    let force = VectorField::from_fn(&grid, |x| {
        let d = at(x);
        [1e-5 * d[0], 1e-5 * d[1], 1e-5 * d[2]]
    });
    let source = ScalarField::from_fn(&grid, |x| 1e-5 * at(x)[3]);
    let forcing = Forcing {
        force: Some(&force),
        uniform_force: [0.0, 0.0, -1e-6],
        mass_source: Some(&source),
    };
    let mut lattice =
        FluidLattice::new(grid.clone(), SchemeParams::paper(0.02), YBoundary::Periodic)
            .expect("valid");
    let u0 = 0.01;
    lattice.initialise(|x| {
        let (sx, cx) = (k * x[0] as f64).sin_cos();
        let (sy, cy) = (k * x[1] as f64).sin_cos();
        let cz = (k * x[2] as f64).cos();
        NodeState {
            rho: 1.0,
            u: [u0 * sx * cy * cz, -u0 * cx * sy * cz, 0.0],
            ..NodeState::default()
        }
    });
    for _ in 0..20 {
        kernel.step(&mut lattice, &forcing);
    }
    let t = totals(&lattice);
    let mut out = String::new();
    writeln!(
        out,
        "case: 16^3 Taylor-Green U=0.01 nu=0.02, random f and f_phi (seed 7), 20 steps"
    )
    .unwrap();
    writeln!(out, "kernel: {}", kernel.name()).unwrap();
    writeln!(out, "mass = {}", sig(t.mass)).unwrap();
    writeln!(
        out,
        "momentum = [{}, {}, {}]",
        sig(t.momentum[0]),
        sig(t.momentum[1]),
        sig(t.momentum[2])
    )
    .unwrap();
    writeln!(
        out,
        "kinetic energy (t=19) = {}",
        sig(kinetic_energy(&grid, &lattice.rho, &lattice.u))
    )
    .unwrap();
    for node in [[0, 0, 0], [3, 5, 7], [15, 8, 1]] {
        let idx = grid.interior_index(node[0], node[1], node[2]);
        let u = lattice.u.at(idx);
        writeln!(
            out,
            "node {node:?}: rho = {}, u = [{}, {}, {}]",
            sig(lattice.rho.data[idx]),
            sig(u[0]),
            sig(u[1]),
            sig(u[2])
        )
        .unwrap();
        let pops = lattice.populations().node(idx);
        let shown: Vec<String> = pops.iter().take(6).map(|v| sig(*v)).collect();
        writeln!(out, "node {node:?}: N_0..5 - w_i = [{}]", shown.join(", ")).unwrap();
    }
    out
}

#[test]
fn golden_taylor_green_forced() {
    let summary = taylor_green_forced_summary(&ReferenceKernel::new());
    with_golden_settings(|| insta::assert_snapshot!("fluid_taylor_green_forced", summary));
}

/// 50 particles, two-way coupled with the volume-fraction terms, 16³ nodes (Re_p = 0.33,
/// d_p/h = 0.25, 50 steps per Stokes time), 40 steps of the reference kernel.
fn coupled_summary() -> String {
    use sedlbm::cases::setup::{build_system, initial_positions};
    use sedlbm::cases::{derive, CaseInputs};
    let inputs = CaseInputs {
        re_p: 0.33,
        l_over_dp: 64.0,
        steps_per_stokes: 50.0,
        particles: Some(50),
        phi: 0.0,
        seed: 42,
        ..CaseInputs::paper_base()
    };
    let case = derive(&inputs).expect("valid");
    let mut s = build_system(&inputs, &case, &initial_positions(&inputs, &case));
    let kernel = ReferenceKernel::new();
    for _ in 0..40 {
        s.step(&kernel).expect("valid step");
    }
    let t = totals(&s.fluid);
    let mut out = String::new();
    writeln!(
        out,
        "case: 50 particles, 16^3, Re_p 0.33, d_p/h 0.25, 50 steps/tau_s, seed 42, 40 steps"
    )
    .unwrap();
    writeln!(out, "mass = {}", sig(t.mass)).unwrap();
    writeln!(
        out,
        "fluid momentum = [{}, {}, {}]",
        sig(t.momentum[0]),
        sig(t.momentum[1]),
        sig(t.momentum[2])
    )
    .unwrap();
    let mp = s.model.sphere.mass();
    let pm: Vec<String> = (0..3)
        .map(|a| sig(mp * s.particles.v[a].iter().sum::<f64>()))
        .collect();
    writeln!(out, "particle momentum = [{}]", pm.join(", ")).unwrap();
    for p in [0, 17, 49] {
        let x = s.particles.position(p).map(sig);
        let v = s.particles.velocity(p).map(sig);
        writeln!(
            out,
            "particle {p}: x = [{}], V = [{}]",
            x.join(", "),
            v.join(", ")
        )
        .unwrap();
    }
    let b = s.budget;
    writeln!(
        out,
        "last step: sum F_G = {}, sum f^phi = {}",
        sig(b.gravity[2]),
        sig(b.mass_source)
    )
    .unwrap();
    out
}

#[test]
fn golden_coupled_50_particles() {
    let summary = coupled_summary();
    with_golden_settings(|| insta::assert_snapshot!("coupled_50_particles", summary));
}

/// The summary tables of the quick-preset reports of fig5 and fig6 (`sedlbm reproduce fig5 |
/// fig6 --preset quick`: 6 suspension runs shared by both and 2 single-particle runs, 300 τ_s
/// each, a few minutes on 2 cores), as printed: every value ± standard error to the report's
/// four decimals.
///
/// A suspension is chaotic: a change at round-off level anywhere in the step (another order
/// of a sum, another libm) changes these numbers at the level of their standard errors after
/// 300 τ_s, not only in the last digit. The runs are bit-identical for any thread or job count
/// and for both FMA builds of the fast kernel (AVX2, AVX-512), which the golden pins; on a CPU
/// with neither the kernel's baseline build differs at round-off and this test says so. When
/// a change moves these numbers on purpose, check that every row moved by no more than its
/// standard errors allow before accepting the new snapshot (`cargo insta review`).
#[test]
fn golden_quick_fig5_fig6_reports() {
    use sedlbm::fluid::fast::SimdLevel;
    use sedlbm::io::campaign::{reproduce, StudyOutcome};
    use sedlbm::studies::{study, Preset};
    assert_ne!(
        SimdLevel::detect(),
        SimdLevel::Baseline,
        "these goldens are pinned for the AVX2/AVX-512 FMA builds of the fast kernel; this CPU \
         runs its baseline build, whose round-off differs"
    );
    let out = std::env::temp_dir().join(format!("sedlbm-golden-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    for name in ["fig5", "fig6"] {
        let s = study(name, Preset::Quick).expect("a listed study");
        let outcome = reproduce(&s, &out, 2, &|| None, &|_| {}).expect("the study runs");
        assert!(matches!(outcome, StudyOutcome::Completed { .. }));
        let report = std::fs::read_to_string(out.join(name).join("report.md")).expect("report");
        let table: Vec<&str> = report.lines().filter(|l| l.starts_with('|')).collect();
        assert!(table.len() > 2, "{name}: no table in\n{report}");
        let summary = format!("{name}, preset quick\n{}\n", table.join("\n"));
        with_golden_settings(|| insta::assert_snapshot!(format!("quick_{name}_report"), summary));
    }
    let _ = std::fs::remove_dir_all(&out);
}
