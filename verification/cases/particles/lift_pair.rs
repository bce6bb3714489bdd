//! `particles/lift/...` (issue #17): what the lift does to one particle and to a pair on this
//! lattice, at the paper's Re_p = 0.05 and d_p/h = 0.25, at the converged preset's 50 steps per
//! τ_s (issue #15: at 20 steps per τ_s the step-invariant ghosts relax over ~11 τ_s, longer
//! than a particle takes to cross a cell, 8 τ_s, and a pair's resolved inertial drift is 45%
//! low; at 50 it is within 8% of the paper's 1000 steps, its lift part within 0.1%; the
//! quick-box runs of `results/fig6a-variants-quick` ran at 20 with the fixed ghosts, whose
//! pair drifts are 40% and 26% high).
//!
//! Physics: in Stokes flow two equal spheres settling side by side keep their separation
//! (reversibility and symmetry), and at Re_p = 0.05 the inertial correction (Vasseur & Cox
//! 1977) is of relative order Re_p times a function of the separation over the Oseen length
//! ν/V_t = 20 d_p, well below 1e-3 V_t at a few diameters. A single particle in quiescent fluid
//! settles straight down. The Saffman lift of Table I, fed the grid vorticity, sees instead
//!
//! * the vorticity of its own spread force wherever it is not on a symmetry point of the cell
//!   (`.../self/x=...`: the horizontal drift of one particle started off a node), and
//! * the vorticity of a neighbour's regularised Stokeslet, `|ω| ≈ 3 d V_t/(8 s²)` at
//!   separation s (Oseen 1927's Stokeslet), which the closure turns into `F_L/F_D ≈ 0.171 √Re_s`
//!   (`0.171 = 4.1126/24`: Table I's `π ρ r³ C_L |w||ω|` over `3πμd|w|` with `f_CL = 1`), with
//!   `Re_s = d²|ω|/ν = (3/8) Re_p (d/s)²` (≈ 0.6% at the mean separation 3.7 d_p), directed
//!   away from the neighbour for a particle that falls faster than the fluid
//!   (`.../pair/s=...`: the rate of change of the pair's horizontal separation).
//!
//! Saffman's result needs the shear to be uniform over the Saffman length `√(ν/|ω|)`, here
//! `d/√Re_s ≈ 27 d_p`, while a neighbour's shear varies over the separation. The rows report
//! the drifts with the lift on; with the lift off they must vanish (the lattice and the
//! coupling alone do not push particles sideways), which is checked.

use super::system;
use crate::cases::CaseInputs;
use crate::fluid::FluidKernel;
use crate::particles::closures::{LiftModel, LiftVorticity};
use crate::verification::{Case, Row, Suite};

/// The paper's Re_p of the base case.
pub(super) const RE: f64 = 0.05;
/// The paper's d_p/h of the base case.
pub(super) const DP_OVER_H: f64 = 0.25;
/// The converged preset's step count.
pub(super) const STEPS_PER_STOKES: f64 = crate::studies::CONVERGED_STEPS_PER_STOKES;
/// Box edge in nodes.
const L: usize = 16;
/// Stokes times before the drift is measured (the pair's near field forms in s²/ν ≈ 6.4 τ_s).
pub(super) const SETTLE_STOKES: f64 = 20.0;
/// Stokes times over which it is measured.
pub(super) const MEASURE_STOKES: f64 = 100.0;

/// A duration in Stokes times as steps at [`STEPS_PER_STOKES`].
pub(super) fn steps(stokes: f64) -> u64 {
    (stokes * STEPS_PER_STOKES).round() as u64
}
/// Bound on a lone particle's horizontal drift with the lift off, in V_t (by symmetry of
/// the stencil along y and the absence of any horizontal force, only round-off and the
/// transient of the start remain).
const NO_LIFT_BOUND: f64 = 1e-5;

/// How the lift is applied in a measurement.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Lift {
    /// Off.
    Off,
    /// Table I on the grid vorticity (the paper).
    Grid,
    /// Table I on the vorticity filtered at the Oseen length.
    OseenFiltered,
    /// Table I times McLaughlin's weak-shear factor, on the grid vorticity.
    Mclaughlin,
}

/// The inputs of `particles` particles at `re` in a box of `box_nodes` nodes with the lift
/// applied as `lift`.
pub(super) fn lift_inputs(particles: usize, lift: Lift, re: f64, box_nodes: usize) -> CaseInputs {
    let mut i = CaseInputs {
        re_p: re,
        dp_over_h: DP_OVER_H,
        l_over_dp: box_nodes as f64 / DP_OVER_H,
        steps_per_stokes: STEPS_PER_STOKES,
        particles: Some(particles),
        phi: 0.0,
        ..CaseInputs::paper_base()
    };
    i.closures.lift = match lift {
        Lift::Off => LiftModel::Off,
        Lift::Mclaughlin => LiftModel::MclaughlinMei,
        Lift::Grid | Lift::OseenFiltered => LiftModel::SaffmanMei,
    };
    if lift == Lift::OseenFiltered {
        i.closures.lift_vorticity = LiftVorticity::OseenFiltered;
    }
    i
}

/// Mean horizontal velocity (x) of particle 0, or the rate of change of the x-separation of
/// particles 1 and 0, over `MEASURE_STOKES` after `SETTLE_STOKES`, in V_t.
fn drift(kernel: &dyn FluidKernel, positions: &[[f64; 3]], lift: Lift, re: f64) -> f64 {
    let (case, mut s) = system(&lift_inputs(positions.len(), lift, re, L), positions);
    let measure = |s: &crate::coupling::CoupledSystem| {
        let x = &s.particles.x[0];
        // the particles are stored by id here (no sort has run)
        let k = |id: u32| s.particles.id.iter().position(|&i| i == id).expect("id");
        if positions.len() == 1 {
            x[k(0)]
        } else {
            x[k(1)] - x[k(0)]
        }
    };
    for _ in 0..steps(SETTLE_STOKES) {
        s.step(kernel).expect("valid step");
    }
    let a = measure(&s);
    let m = steps(MEASURE_STOKES);
    for _ in 0..m {
        s.step(kernel).expect("valid step");
    }
    (measure(&s) - a) / m as f64 / case.v_t
}

/// Offsets in the cell for the single particle (node at 0, cell centre at 0.5).
const SELF_X: [f64; 2] = [0.25, 0.375];
/// Separations of the pair in h (symmetric about a cell centre: both on nodes at integer s).
const PAIR_S: [f64; 2] = [1.0, 2.0];
/// The share of the neighbour-induced lift that the Oseen-length filter may leave: a pair has no
/// shear coherent over ν/V_t = 5 h (its flow is the two regularised Stokeslets), so nearly
/// all of it must go.
const FILTERED_BOUND: f64 = 0.1;
/// Reynolds numbers of the scan at s = 1 h (a factor 4 apart).
const SCAN_RE: [f64; 3] = [0.0125, 0.05, 0.2];
/// The orders in Re_p expected for the two parts of the pair's separation rate at s ≪ ν/V_t:
/// the resolved inertial interaction is a regular O(Re) correction of Stokes flow (as the
/// Vasseur–Cox wall migration `v/U = (3/32) Re_a`), the closure's lift `∝ √Re_s ∝ Re^{1/2}`.
const ORDERS: [(&str, f64); 2] = [("lift_off", 1.0), ("lift_part", 0.5)];
/// Tolerance on those orders (the scan's rates carry the transient of the start and the
/// finite separation change over the measurement).
const ORDER_TOL: f64 = 0.15;

fn ids() -> Vec<String> {
    let mut v = Vec::new();
    for x in SELF_X {
        v.push(format!("particles/lift/self/x={x}/lift_on"));
        v.push(format!("particles/lift/self/x={x}/lift_off"));
    }
    for s in PAIR_S {
        v.push(format!("particles/lift/pair/s={s}/lift_on"));
        v.push(format!("particles/lift/pair/s={s}/lift_off"));
        v.push(format!("particles/lift/pair/s={s}/lift_part"));
        v.push(format!("particles/lift/pair/s={s}/oseen_filtered_part"));
        v.push(format!("particles/lift/pair/s={s}/mclaughlin_part"));
        v.push(format!("particles/lift/pair/s={s}/closure_estimate"));
    }
    for (part, _) in ORDERS {
        v.push(format!("particles/lift/pair/re_scan/{part}/order"));
    }
    v
}

fn rows(kernel: &dyn FluidKernel) -> Vec<Row> {
    let c = L as f64 / 2.0;
    let z = L as f64 - 0.5;
    let mut rows = Vec::new();
    for x in SELF_X {
        let at = [[c + x, c, z]];
        let id = format!("particles/lift/self/x={x}");
        rows.push(Row::report(
            format!("{id}/lift_on"),
            "horizontal drift of one particle off a node, lift on (V_t; physics: 0)",
            drift(kernel, &at, Lift::Grid, RE),
            0.0,
        ));
        let off = drift(kernel, &at, Lift::Off, RE);
        rows.push(Row::at_most(
            format!("{id}/lift_off"),
            "|horizontal drift|, lift off (V_t)",
            off.abs(),
            NO_LIFT_BOUND,
        ));
    }
    for s in PAIR_S {
        let at = [[c + 0.5 - s / 2.0, c, z], [c + 0.5 + s / 2.0, c, z]];
        let id = format!("particles/lift/pair/s={s}");
        rows.push(Row::report(
            format!("{id}/lift_on"),
            "d(separation)/dt of a side-by-side pair, lift on (V_t; physics: ~0)",
            drift(kernel, &at, Lift::Grid, RE),
            0.0,
        ));
        let on = rows.last().map_or(f64::NAN, |r| r.measured);
        let off = drift(kernel, &at, Lift::Off, RE);
        rows.push(Row::report(
            format!("{id}/lift_off"),
            "d(separation)/dt, lift off: the resolved inertial (Oseen) interaction (V_t)",
            off,
            0.0,
        ));
        rows.push(Row::report(
            format!("{id}/lift_part"),
            "d(separation)/dt, lift on minus lift off (V_t)",
            on - off,
            0.0,
        ));
        // the lift of the vorticity filtered at the Oseen length: what is left of the part
        let filtered = drift(kernel, &at, Lift::OseenFiltered, RE) - off;
        // checked at the nearest separation, where the neighbour's shear is least coherent
        // over ν/V_t; the share left grows with s towards ν/V_t = 5 h (s = 2 h: 0.108 with the
        // paper's near field, reported; 0.095 with the fixed ghosts at 20 steps per τ_s)
        let id_filtered = format!("{id}/oseen_filtered_part");
        let q = "|lift part| with the vorticity filtered at nu/V_t, over the grid vorticity's";
        let share = (filtered / (on - off)).abs();
        rows.push(if s == PAIR_S[0] {
            Row::at_most(id_filtered, q, share, FILTERED_BOUND)
        } else {
            Row::report(id_filtered, q, share, 0.0)
        });
        // McLaughlin's weak-shear factor: the neighbour's shear has ε of order one and below
        let mclaughlin = drift(kernel, &at, Lift::Mclaughlin, RE) - off;
        rows.push(Row::report(
            format!("{id}/mclaughlin_part"),
            "lift part with McLaughlin's factor J(eps)/J(inf), over the grid vorticity's",
            mclaughlin / (on - off),
            0.0,
        ));
        // the closure with an unregularised neighbour Stokeslet: 2 × 0.171 √Re_s (both move)
        let sd = s / DP_OVER_H;
        let re_s = 3.0 / 8.0 * RE / (sd * sd);
        rows.push(Row::report(
            format!("{id}/closure_estimate"),
            "2 x 0.171 sqrt(Re_s), Re_s = (3/8) Re_p (d/s)^2 (point Stokeslet)",
            2.0 * 0.171 * re_s.sqrt(),
            0.0,
        ));
    }
    // the scan in Re_p at s = 1 h: observed orders of the two parts
    let at = [[c, c, z], [c + 1.0, c, z]];
    let rates: Vec<(f64, f64)> = SCAN_RE
        .iter()
        .map(|&re| {
            let on = drift(kernel, &at, Lift::Grid, re);
            let off = drift(kernel, &at, Lift::Off, re);
            (off, on - off)
        })
        .collect();
    for (k, (part, expected)) in ORDERS.iter().enumerate() {
        let v: Vec<f64> = rates
            .iter()
            .map(|r| if k == 0 { r.0 } else { r.1 })
            .collect();
        // least-squares slope of ln(rate) against ln(Re) (NaN unless every rate is positive)
        let x: Vec<f64> = SCAN_RE.iter().map(|r| r.ln()).collect();
        let y: Vec<f64> = v
            .iter()
            .map(|r| if *r > 0.0 { r.ln() } else { f64::NAN })
            .collect();
        let (mx, my) = (x.iter().sum::<f64>() / 3.0, y.iter().sum::<f64>() / 3.0);
        let slope = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - mx) * (b - my))
            .sum::<f64>()
            / x.iter().map(|a| (a - mx).powi(2)).sum::<f64>();
        rows.push(Row::within(
            format!("particles/lift/pair/re_scan/{part}/order"),
            &format!(
                "order in Re_p of d(separation)/dt, s = 1 h, Re_p = 0.0125-0.2 ({})",
                v.iter()
                    .map(|r| format!("{r:.2e}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            slope,
            *expected,
            ORDER_TOL,
        ));
    }
    rows
}

/// The case (quick suite: about 10 s).
pub fn cases() -> Vec<Case> {
    vec![Case::new("particles/lift", ids(), Suite::Quick, rows)]
}
