use super::collide::ChunkForcing;
use super::*;
use crate::fluid::collision::collide;
use crate::fluid::collision::SchemeParams;
use crate::fluid::{ReferenceKernel, ScalarField, VectorField};
use crate::lattice::equilibrium::NodeState;
use crate::lattice::moments::{moments_to_populations, populations_to_moments};
use nalgebra::SVector;

/// One node through the factored transforms equals D·N → collide → P·α.
#[test]
fn factored_collision_equals_the_matrix_form() {
    let params = SchemeParams::paper(0.037);
    let k = Coeffs::new(&params);
    let d = populations_to_moments();
    let p = moments_to_populations();
    for seed in 0..20u64 {
        let v = |i: u64| ((seed * 31 + i * 17) as f64 * 0.618).sin() * 1e-2;
        let n0: [f64; Q] = std::array::from_fn(|i| v(i as u64));
        let force = [v(40) * 0.1, v(41) * 0.1, v(42) * 0.1];
        let source = v(43) * 0.1;
        // matrix form
        let a = d * SVector::<f64, Q>::from(n0);
        let mut alpha: [f64; Q] = std::array::from_fn(|k| a[k]);
        let nv = collide(&mut alpha, force, source, &params);
        let expected = p * SVector::<f64, Q>::from(alpha);
        // factored form
        let mut n = [[0.0; 1]; Q];
        for i in 0..Q {
            n[i][0] = n0[i];
        }
        let cf = ChunkForcing::<1> {
            f: [[force[0]], [force[1]], [force[2]]],
            s: [source],
        };
        let mut rho = [0.0];
        let mut u = [[0.0]; 3];
        collide_lanes::<1, false>(&mut n, &cf, &k, &mut rho, &mut u);
        for i in 0..Q {
            assert!(
                (n[i][0] - expected[i]).abs() < 1e-17,
                "i = {i}: {} vs {}",
                n[i][0],
                expected[i]
            );
        }
        assert!((rho[0] - nv.rho).abs() < 1e-15);
        for a in 0..3 {
            assert!((u[a][0] - nv.u[a]).abs() < 1e-16);
        }
    }
}

fn forced_state(walls: bool) -> (FluidLattice, VectorField, ScalarField) {
    let grid = Grid::periodic_box([11, 9, 7]);
    let force = VectorField::from_fn(&grid, |x| {
        let s = (x[0] * 5 + x[1] * 3 + x[2]) as f64;
        [1e-4 * s.sin(), -1e-4 * s.cos(), 2e-5]
    });
    let source = ScalarField::from_fn(&grid, |x| 5e-5 * ((x[0] + 2 * x[2] + x[1]) as f64).cos());
    let yb = if walls {
        YBoundary::BounceBackWalls
    } else {
        YBoundary::Periodic
    };
    let mut lattice = FluidLattice::new(grid, SchemeParams::paper(0.03), yb).unwrap();
    lattice.initialise(|x| NodeState {
        rho: 1.0 + 0.01 * (x[1] as f64 * 0.7).sin(),
        u: [
            0.01 * (x[2] as f64).cos(),
            0.02 * (x[0] as f64).sin(),
            -0.01 * (x[1] as f64).cos(),
        ],
        ..NodeState::default()
    });
    (lattice, force, source)
}

/// Both steps of the AA pattern, with and without walls, equal the reference kernel.
#[test]
fn fast_equals_reference_to_round_off() {
    for walls in [false, true] {
        let (mut a, force, source) = forced_state(walls);
        let mut b = a.clone();
        let forcing = Forcing {
            force: Some(&force),
            uniform_force: [1e-5, 0.0, -2e-5],
            mass_source: Some(&source),
        };
        for steps in [1usize, 6] {
            for _ in 0..steps {
                FastKernel::new().step(&mut a, &forcing);
                ReferenceKernel::new().step(&mut b, &forcing);
            }
            let pa = a.populations().to_direction_major();
            let pb = b.populations().to_direction_major();
            let max = pb.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let diff = pa
                .iter()
                .zip(&pb)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(
                diff <= 1e-13 * max,
                "walls {walls}, after {} steps: {diff} vs {max}",
                a.time()
            );
            for idx in 0..a.grid().len() {
                if a.grid().coordinates(idx).is_some() {
                    assert!((a.u.comp[1][idx] - b.u.comp[1][idx]).abs() < 1e-15);
                }
            }
        }
    }
}

/// The AVX2 and AVX-512 builds (both with FMA) give identical bits; the baseline build
/// (without FMA) agrees to round-off. Each level is compared only where this CPU has it
/// (an unsupported level runs the baseline).
#[test]
fn simd_levels_agree() {
    let (start, force, source) = forced_state(false);
    let forcing = Forcing {
        force: Some(&force),
        uniform_force: [0.0; 3],
        mass_source: Some(&source),
    };
    let run = |level: SimdLevel| {
        let mut l = start.clone();
        for _ in 0..5 {
            FastKernel::with_level(level).step(&mut l, &forcing);
        }
        l.populations()
            .to_direction_major()
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    };
    let best = SimdLevel::detect();
    let base = run(SimdLevel::Baseline);
    if best == SimdLevel::Baseline {
        return;
    }
    let avx2 = run(SimdLevel::Avx2);
    if best == SimdLevel::Avx512 {
        assert_eq!(avx2, run(SimdLevel::Avx512));
    }
    for (a, b) in base.iter().zip(&avx2) {
        let (a, b) = (f64::from_bits(*a), f64::from_bits(*b));
        assert!((a - b).abs() <= 1e-16, "{a} vs {b}");
    }
}

/// Steps taken without storing the node values give the same populations, bit for bit, leave
/// `rho`, `u` as they were and say so; the next step that stores them gives the bits of a run
/// that stored them every step.
#[test]
fn node_values_can_be_skipped_without_changing_the_populations() {
    let (start, force, source) = forced_state(true);
    let forcing = Forcing {
        force: Some(&force),
        uniform_force: [1e-5, 0.0, -2e-5],
        mass_source: Some(&source),
    };
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let mut every = start.clone();
    let mut skipping = start.clone();
    for step in 0..5 {
        FastKernel::new().step(&mut every, &forcing);
        skipping.write_node_values = step == 4;
        let before = skipping.u.comp[0].clone();
        FastKernel::new().step(&mut skipping, &forcing);
        assert_eq!(skipping.node_values_are_current(), step == 4, "step {step}");
        if step < 4 {
            assert_eq!(bits(&skipping.u.comp[0]), bits(&before), "step {step}");
        }
        assert_eq!(
            bits(&skipping.populations().to_direction_major()),
            bits(&every.populations().to_direction_major()),
            "step {step}"
        );
    }
    assert!(every.node_values_are_current());
    assert_eq!(bits(&skipping.rho.data), bits(&every.rho.data));
    for a in 0..3 {
        assert_eq!(bits(&skipping.u.comp[a]), bits(&every.u.comp[a]));
    }
}
