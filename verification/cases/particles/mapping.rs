//! `particles/mapping/...`: the weights of Eq. (18) at random positions, including positions
//! exactly on nodes, on cell faces and next to the periodic seam.

use crate::coupling::mapping::{fold_halo, stencil};
use crate::fluid::{Grid, ScalarField, VectorField};
use crate::verification::fluid::random::rng;
use crate::verification::measure::{sticky_max, sticky_min};
use crate::verification::{Case, Row, Suite};
use rand::Rng;

const SAMPLES: usize = 20_000;

/// (min weight, max |Σw − 1|, max interpolation error of a tri-linear field, max relative
/// error of the distributed total force and volume).
pub fn measure() -> (f64, f64, f64, f64) {
    let grid = Grid::periodic_box([7, 5, 6]);
    let n = grid.n().map(|v| v as f64);
    let pairs = grid.periodic_halo_pairs();
    let mut r = rng(11);
    // a tri-linear field continued into the halo (what interpolation near the seam reads)
    let (a, b, c) = (0.31, -0.72, 0.45);
    let mut field = ScalarField::filled(&grid, 0.0);
    let h = grid.halo() as isize;
    for z in -h..grid.n()[2] as isize + h {
        for y in -h..grid.n()[1] as isize + h {
            for x in -h..grid.n()[0] as isize + h {
                let (xf, yf, zf) = (x as f64, y as f64, z as f64);
                field.data[grid.index(x, y, z)] =
                    1.0 + a * xf + b * yf + c * zf + a * b * xf * yf * zf;
            }
        }
    }
    let mut force = VectorField::filled(&grid, [0.0; 3]);
    let mut volume = ScalarField::filled(&grid, 0.0);
    let (mut min_w, mut sum_err, mut interp_err) = (f64::INFINITY, 0.0f64, 0.0f64);
    for k in 0..SAMPLES {
        let x: [f64; 3] = std::array::from_fn(|d| match k % 5 {
            0 => r.random_range(0..grid.n()[d]) as f64, // on nodes
            1 => r.random_range(0..grid.n()[d]) as f64 + 0.5, // face and cell centres
            2 => n[d] - 1e-12 * (1.0 + r.random::<f64>()), // just below the seam
            _ => n[d] * r.random::<f64>(),              // anywhere
        });
        let s = stencil(&grid, x);
        min_w = s.w.iter().cloned().fold(min_w, sticky_min);
        sum_err = sticky_max(sum_err, (s.w.iter().sum::<f64>() - 1.0).abs());
        let exact = 1.0 + a * x[0] + b * x[1] + c * x[2] + a * b * x[0] * x[1] * x[2];
        interp_err = sticky_max(interp_err, (s.interpolate_scalar(&field) - exact).abs());
        s.spread_vector(&mut force, [1.0, -2.0, 0.5]);
        s.spread_scalar(&mut volume, 1e-3);
    }
    for comp in &mut force.comp {
        fold_halo(comp, &pairs);
    }
    fold_halo(&mut volume.data, &pairs);
    let total = |d: &[f64]| d.iter().sum::<f64>();
    let conserve = [
        (total(&force.comp[0]) - SAMPLES as f64).abs() / SAMPLES as f64,
        (total(&force.comp[1]) + 2.0 * SAMPLES as f64).abs() / (2.0 * SAMPLES as f64),
        (total(&volume.data) - 1e-3 * SAMPLES as f64).abs() / (1e-3 * SAMPLES as f64),
    ]
    .into_iter()
    .fold(0.0, sticky_max);
    (min_w, sum_err, interp_err, conserve)
}

/// The quick-suite mapping case (the same properties are property-tested in the unit tests).
pub fn cases() -> Vec<Case> {
    let ids = [
        "weights_non_negative",
        "weights_sum",
        "linear_exact",
        "conservation",
    ]
    .map(|s| format!("particles/mapping/{s}"))
    .to_vec();
    vec![Case::new(
        "particles/mapping",
        ids,
        Suite::Quick,
        |_kernel| {
            let (min_w, sum_err, interp, conserve) = measure();
            vec![
                Row::at_least(
                    "particles/mapping/weights_non_negative",
                    "min weight, 2e4 positions",
                    min_w,
                    0.0,
                ),
                Row::at_most(
                    "particles/mapping/weights_sum",
                    "max |sum w - 1|",
                    sum_err,
                    1e-14,
                ),
                Row::at_most(
                    "particles/mapping/linear_exact",
                    "max error, tri-linear field",
                    interp,
                    1e-12,
                ),
                Row::at_most(
                    "particles/mapping/conservation",
                    "max rel. error of distributed totals",
                    conserve,
                    1e-12,
                ),
            ]
        },
    )]
}
