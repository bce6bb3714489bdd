//! `particles/hasimoto/...`: one two-way coupled particle in Stokes flow (Re_p = 0.001,
//! d_p/h = 0.25) in periodic boxes of L/h ∈ {8, 12, 16, 24, 32} (the full suite adds 48 and
//! 64), settling velocity averaged over
//! one cell of vertical travel in the face-centre column (x, y at the centre of a cell face).
//!
//! Expected (validation note Table B, D2): `V/V_t = a − 1.4187 d_p/L + c (d_p/L)³`, the slope
//! being Hasimoto's periodic-image coefficient, `c` the next term of the image expansion
//! (Hasimoto's series runs in `1/L`, `1/L³`, ...; it is visible at L/h = 8), and `a` the
//! self-induced velocity of the column (the particle sampling its own disturbance) minus its own
//! volume in the hindrance and the mixture density. The three are fitted by least squares; `a` is
//! reported against the continuum estimate `1 + Λ·0.55` and against the prediction of this
//! lattice's own Green's function (`SelfInteraction`), averaged over the column.

use super::{single_particle, system};
use crate::coupling::mapping::stencil;
use crate::coupling::SelfInteraction;
use crate::fluid::{FluidKernel, Grid};
use crate::verification::{Case, Row, Suite};
use std::f64::consts::PI;

/// Steps per Stokes time: ν = 31.25/S = 0.3125, V_t = 1.25e-3 (one cell in 800 steps).
const STEPS_PER_STOKES: f64 = 100.0;
const RE: f64 = 0.001;
const DP_OVER_H: f64 = 0.25;
/// Horizontal position in the cell: the face-centre column.
const COLUMN: [f64; 2] = [0.5, 0.5];

/// Mean settling velocity over one cell of travel, over `V_t`, in a box of `l` nodes.
pub fn settling_ratio(kernel: &dyn FluidKernel, l: usize) -> f64 {
    let inputs = single_particle(RE, DP_OVER_H, l as f64 / DP_OVER_H, STEPS_PER_STOKES);
    let start = [
        l as f64 / 2.0 + COLUMN[0],
        l as f64 / 2.0 + COLUMN[1],
        l as f64 - 0.3,
    ];
    let (case, mut s) = system(&inputs, &[start]);
    // five e-foldings of the slowest box mode, then one cell of travel
    let settle = (5.0 * (l * l) as f64 / (4.0 * PI * PI * case.nu)).ceil() as u64 + 200;
    for _ in 0..settle {
        s.step(kernel).expect("valid step");
    }
    let (z0, t0) = (s.particles.x[2][0], s.fluid.time());
    let mut travelled = 0.0;
    let mut last = z0;
    while travelled < 1.0 {
        s.step(kernel).expect("valid step");
        let z = s.particles.x[2][0];
        let dz = (last - z).rem_euclid(l as f64);
        travelled += dz;
        last = z;
        if s.fluid.time() - t0 > 100_000 {
            return f64::NAN;
        }
    }
    let steps = (s.fluid.time() - t0) as f64;
    travelled / steps / case.v_t
}

/// The intercept this lattice predicts for the column, from its calibrated self-mobility and
/// the particle's own volume: `1 + 3πμ d ⟨M_zz⟩ − (2.65 + 1)·V_p ⟨Σ w²⟩` (the hindrance and the
/// local mixture density of F_G both see the own volume), averaged along the column.
pub fn lattice_intercept(l: usize) -> f64 {
    let inputs = single_particle(RE, DP_OVER_H, l as f64 / DP_OVER_H, STEPS_PER_STOKES);
    let case = crate::cases::derive(&inputs).expect("valid");
    let params = case.scheme();
    let si = SelfInteraction::calibrate(&params, l, 0.0, 1.0);
    let grid = Grid::periodic_box([l, l, l]);
    let samples = 64;
    let (mut m, mut overlap) = (0.0, 0.0);
    for k in 0..samples {
        let z = 1.0 + (k as f64 + 0.5) / samples as f64;
        let st = stencil(&grid, [1.0 + COLUMN[0], 1.0 + COLUMN[1], z]);
        m += si.static_mobility(&st)[2][2] / samples as f64;
        overlap += st.self_overlap() / samples as f64;
    }
    1.0 + 3.0 * PI * case.nu * case.d_p * m - 3.65 * case.particle_volume * overlap
}

fn rows(kernel: &dyn FluidKernel, sizes: &[usize], name: &str) -> Vec<Row> {
    let ratios: Vec<f64> = sizes.iter().map(|&l| settling_ratio(kernel, l)).collect();
    let x: Vec<f64> = sizes.iter().map(|&l| DP_OVER_H / l as f64).collect();
    let [intercept, slope, cubic] = fit_image_expansion(&x, &ratios);
    let mut rows: Vec<Row> = sizes
        .iter()
        .zip(&ratios)
        .map(|(l, r)| {
            Row::report(
                format!("{name}/L={l}"),
                "V/V_t, one cell of travel (info)",
                *r,
                0.0,
            )
        })
        .collect();
    rows.push(Row::within(
        format!("{name}/slope"),
        "d(V/V_t)/d(d_p/L) vs Hasimoto",
        slope,
        -1.4187,
        0.05 * 1.4187,
    ));
    rows.push(Row::report(
        format!("{name}/intercept"),
        "intercept vs continuum 1 + 0.25*0.55 (info)",
        intercept,
        1.0 + DP_OVER_H * 0.55,
    ));
    rows.push(Row::report(
        format!("{name}/cubic"),
        "coefficient of (d_p/L)^3 (info)",
        cubic,
        0.0,
    ));
    let largest = *sizes.last().expect("sizes");
    // The lattice's own steady Green's function predicts the intercept; the moving particle is
    // quasi-steady (h²/ν ≈ 3 steps against ~700 steps per cell), so they must agree to the
    // accuracy of the fit (±0.002).
    rows.push(Row::within(
        format!("{name}/intercept_lattice"),
        "intercept vs this lattice's Green's function",
        intercept,
        lattice_intercept(largest),
        2e-3,
    ));
    rows
}

/// Least-squares `[a, b, c]` of `y = a + b x + c x³` (normal equations, nalgebra).
fn fit_image_expansion(x: &[f64], y: &[f64]) -> [f64; 3] {
    let mut m = nalgebra::Matrix3::<f64>::zeros();
    let mut r = nalgebra::Vector3::<f64>::zeros();
    for (&xi, &yi) in x.iter().zip(y) {
        let basis = [1.0, xi, xi * xi * xi];
        for i in 0..3 {
            r[i] += basis[i] * yi;
            for j in 0..3 {
                m[(i, j)] += basis[i] * basis[j];
            }
        }
    }
    m.lu()
        .solve(&r)
        .map_or([f64::NAN; 3], |c| [c[0], c[1], c[2]])
}

/// The Hasimoto cases: L/h = 8…32 in the quick suite, up to 64 in the full suite.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for (suite, name, sizes) in [
        (
            Suite::Quick,
            "particles/hasimoto",
            vec![8usize, 12, 16, 24, 32],
        ),
        (
            Suite::Full,
            "particles/hasimoto_64",
            vec![8usize, 12, 16, 24, 32, 48, 64],
        ),
    ] {
        let mut ids: Vec<String> = sizes.iter().map(|l| format!("{name}/L={l}")).collect();
        ids.extend(
            ["slope", "intercept", "cubic", "intercept_lattice"].map(|s| format!("{name}/{s}")),
        );
        let n = name.to_string();
        cases.push(Case::new(name, ids, suite, move |kernel| {
            rows(kernel, &sizes, &n)
        }));
    }
    cases
}
