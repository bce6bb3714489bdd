//! `particles/self_correction/...`: with the self-interaction correction on, one particle
//! settles at `V_t (1 − 1.4187 d_p/L)` (Hasimoto's periodic images, which are physics) within
//! 1%, whatever its column in the cell, for d_p/h ∈ {0.1, 0.25} and Re_p ∈ {0.05, 1}.
//! The uncorrected velocity is reported beside it.
//!
//! Box of 10 nodes (L/d_p = 100 at d_p/h = 0.1, 40 at 0.25). Columns (x, y) in the cell: node
//! (0, 0), edge (½, 0), face centre (½, ½; it passes the cell centres), and a generic one
//! (¼, 0.4). After six viscous e-foldings of the box mode, the velocity is averaged over one
//! cell of vertical travel.

use super::{single_particle, system};
use crate::coupling::SelfInteraction;
use crate::fluid::FluidKernel;
use crate::particles::closures::{drag_correction, DragLaw};
use crate::verification::measure::id_number;
use crate::verification::{Case, Row, Suite};
use rayon::prelude::*;

/// Nodes per side of the box.
const NODES: f64 = 10.0;
/// Columns: name and (x, y) position within a cell.
pub const COLUMNS: [(&str, [f64; 2]); 4] = [
    ("node", [0.0, 0.0]),
    ("edge", [0.5, 0.0]),
    ("face_centre", [0.5, 0.5]),
    ("generic", [0.25, 0.4]),
];

/// Steps per Stokes time giving V_t = 0.0125 (d/h = 0.25) or 0.01 (d/h = 0.1).
fn steps_per_stokes(dp_over_h: f64) -> f64 {
    if dp_over_h > 0.2 {
        10.0
    } else {
        5.0
    }
}

/// `V/V_t` averaged over one cell of travel after the velocity has settled, with the given
/// self-interaction correction (or none).
pub fn settled_ratio(
    kernel: &dyn FluidKernel,
    re: f64,
    dp_over_h: f64,
    column: [f64; 2],
    correction: Option<&SelfInteraction>,
) -> f64 {
    let inputs = single_particle(
        re,
        dp_over_h,
        NODES / dp_over_h,
        steps_per_stokes(dp_over_h),
    );
    let case = crate::cases::derive(&inputs).expect("valid");
    let l = case.nodes_per_side as f64;
    let start = [
        (l / 2.0).floor() + column[0],
        (l / 2.0).floor() + column[1],
        l - 0.3,
    ];
    let (case, mut s) = system(&inputs, &[start]);
    if let Some(si) = correction {
        s.options.self_correction = true;
        s.self_interaction = Some(si.clone());
    }
    let settle = (6.0 * l * l / (4.0 * std::f64::consts::PI.powi(2) * case.nu)).ceil() as u64;
    for _ in 0..settle {
        s.step(kernel).expect("valid step");
    }
    let t0 = s.fluid.time();
    let mut travelled = 0.0;
    let mut last = s.particles.x[2][0];
    while travelled < 1.0 {
        s.step(kernel).expect("valid step");
        let z = s.particles.x[2][0];
        travelled += (last - z).rem_euclid(l);
        last = z;
    }
    travelled / (s.fluid.time() - t0) as f64 / case.v_t
}

/// The self-correction cases (quick suite).
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for dp in [0.1, 0.25] {
        for re in [0.05, 1.0] {
            let name = format!(
                "particles/self_correction/dp_over_h={}/re={}",
                id_number(dp),
                id_number(re)
            );
            let mut ids = Vec::new();
            for (col, _) in COLUMNS {
                ids.push(format!("{name}/{col}"));
                ids.push(format!("{name}/{col}/image"));
                ids.push(format!("{name}/{col}/uncorrected"));
            }
            let n = name.clone();
            cases.push(Case::new(name, ids, Suite::Quick, move |kernel| {
                let hasimoto = 1.0 - 1.4187 * dp / NODES;
                let inputs = single_particle(re, dp, NODES / dp, steps_per_stokes(dp));
                let case = crate::cases::derive(&inputs).expect("valid");
                let si =
                    SelfInteraction::calibrate(&case.scheme(), case.nodes_per_side, case.v_t, 1.0);
                // the eight small runs are independent: run them side by side
                let runs: Vec<f64> = (0..2 * COLUMNS.len())
                    .into_par_iter()
                    .map(|r| {
                        let correction = (r % 2 == 0).then_some(&si);
                        settled_ratio(kernel, re, dp, COLUMNS[r / 2].1, correction) / hasimoto
                    })
                    .collect();
                // the corrected particle keeps the Stokes image of its own force, f(Re) times
                // the Stokes force: V = V_t (1 − 1.4187 f d/L)
                let f = drag_correction(re, DragLaw::PaperPiecewise);
                let with_f = (1.0 - 1.4187 * f * dp / NODES) / hasimoto;
                let mut rows = Vec::new();
                for (c, (col, _)) in COLUMNS.iter().enumerate() {
                    rows.push(Row::within(
                        format!("{n}/{col}"),
                        "V/(V_t(1 - 1.4187 d/L)), corrected",
                        runs[2 * c],
                        1.0,
                        0.01,
                    ));
                    rows.push(Row::within(
                        format!("{n}/{col}/image"),
                        "V/(V_t(1 - 1.4187 f d/L)): own image only",
                        runs[2 * c] / with_f,
                        1.0,
                        3e-3,
                    ));
                    rows.push(Row::report(
                        format!("{n}/{col}/uncorrected"),
                        "same without the correction (info)",
                        runs[2 * c + 1],
                        1.0,
                    ));
                }
                rows
            }));
        }
    }
    cases
}
