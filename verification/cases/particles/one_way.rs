//! `particles/one_way/re={Re}/...`: one particle settling from rest in fluid held at rest
//! (no back-coupling), against the ODE of the validation note's Table A,
//! `m_eff dV/dt = (ρ_p − ρ_l)V_p g − 3πμd f(Re) V`, integrated independently here with RK4 at
//! 2000 steps per response time. Both integrators at 1000 steps per Stokes time, the stable one
//! also at 20 (where the response time is shorter than a step at Re ≤ 0.5).

use super::single_particle;
use crate::cases::derive;
use crate::cases::setup::particle_model;
use crate::particles::motion::{FluidSample, Integrator, ParticleModel};
use crate::verification::measure::{id_number, sticky_max};
use crate::verification::{Case, Row, Suite};

/// Times of the comparison in response times `τ_m` (Table A).
pub const TIMES: [f64; 5] = [0.5, 1.0, 2.0, 3.0, 5.0];

/// The particle model of the test: the case's physics with the fluid held at rest and no
/// suspension around the particle (φ = 0).
fn model(re: f64, steps_per_stokes: f64) -> ParticleModel {
    let inputs = single_particle(re, 0.25, 40.0, steps_per_stokes);
    let case = derive(&inputs).expect("valid");
    ParticleModel {
        phi_domain: 0.0,
        ..particle_model(&inputs, &case)
    }
}

/// Settling speed `|V_z|` of the reference ODE at time `t` (steps), RK4 with step `h`.
pub fn reference_speed(m: &ParticleModel, t: f64, h: f64) -> f64 {
    let w = (m.sphere.rho_p - m.sphere.rho_l) * m.sphere.volume() * m.g[2].abs();
    let meff = m.effective_mass();
    let rhs = |v: f64| (w - m.sphere.drag_factor(v.abs(), 0.0, &m.options) * v) / meff;
    let steps = (t / h).ceil().max(1.0) as usize;
    let h = t / steps as f64;
    let mut v = 0.0;
    for _ in 0..steps {
        let k1 = rhs(v);
        let k2 = rhs(v + 0.5 * h * k1);
        let k3 = rhs(v + 0.5 * h * k2);
        let k4 = rhs(v + h * k3);
        v += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
    }
    v
}

/// Stokes response time `τ_m = (ρ_p + C_m ρ_l) d²/(18μ)` in steps.
fn tau_m(m: &ParticleModel) -> f64 {
    m.sphere.response_time(m.options.added_mass)
}

/// `(max_t |V/V_ode − 1| over TIMES, |V(50 τ_m)/V_t − 1|)` for one integrator.
pub fn errors(re: f64, steps_per_stokes: f64, integrator: Integrator) -> (f64, f64) {
    let m = model(re, steps_per_stokes);
    let vt = 0.125 / steps_per_stokes;
    let tm = tau_m(&m);
    let h_ref = tm / 2000.0;
    let targets: Vec<u64> = TIMES
        .iter()
        .map(|t| ((t * tm).round() as u64).max(1))
        .collect();
    let end = ((50.0 * tm).round() as u64).max(targets[4] + 1);
    let mut v = [0.0; 3];
    let mut transient = 0.0f64;
    for n in 1..=end {
        v = m.advance(integrator, v, &FluidSample::default(), 1.0).v;
        if targets.contains(&n) {
            let exact = reference_speed(&m, n as f64, h_ref);
            transient = sticky_max(transient, (-v[2] / exact - 1.0).abs());
        }
    }
    (transient, (-v[2] / vt - 1.0).abs())
}

/// A particle whose gravity puts `Re_St = 0.52` inside the band of Table A (no steady state with
/// the piecewise law): `(time-mean Re over the last 20 τ_m, peak-to-peak Re there)` with the
/// stable integrator at 1000 steps per Stokes time. It settles into a sliding mode about the
/// jump, whose mean is Re = 0.5 (validation note Table A).
pub fn band_behaviour() -> (f64, f64) {
    let mut m = model(0.52, 1000.0);
    // gravity for Re_St = 0.52: (ρ_r − 1) g d³/(18 ν²) = 0.52
    let s = m.sphere;
    m.g[2] = -0.52 * 18.0 * s.nu * s.nu / ((s.rho_p / s.rho_l - 1.0) * s.d.powi(3));
    let tm = tau_m(&m);
    let steps = (60.0 * tm) as u64;
    let window = (20.0 * tm) as u64;
    let mut v = [0.0; 3];
    let (mut sum, mut lo, mut hi) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
    for n in 0..steps {
        v = m
            .advance(Integrator::Exponential, v, &FluidSample::default(), 1.0)
            .v;
        if n >= steps - window {
            let re = s.reynolds(v[2].abs());
            sum += re;
            lo = lo.min(re);
            hi = hi.max(re);
        }
    }
    (sum / window as f64, hi - lo)
}

/// The quick-suite one-way cases.
pub fn cases() -> Vec<Case> {
    let configs: [(&str, f64, Integrator); 3] = [
        ("explicit_1000", 1000.0, Integrator::ExplicitRk2),
        ("stable_1000", 1000.0, Integrator::Exponential),
        ("stable_20", 20.0, Integrator::Exponential),
    ];
    let mut cases = vec![Case::new(
        "particles/one_way/band",
        vec![
            "particles/one_way/band/mean_re".to_string(),
            "particles/one_way/band/swing".to_string(),
        ],
        Suite::Quick,
        |_kernel| {
            let (mean, swing) = band_behaviour();
            vec![
                Row::within(
                    "particles/one_way/band/mean_re",
                    "Re_St = 0.52 (no steady state): mean Re",
                    mean,
                    0.5,
                    5e-3,
                ),
                Row::report(
                    "particles/one_way/band/swing",
                    "peak-to-peak Re of the sliding mode (info)",
                    swing,
                    0.0,
                ),
            ]
        },
    )];
    for re in [0.05, 0.52, 1.0, 2.53] {
        let name = format!("particles/one_way/re={}", id_number(re));
        let mut ids = Vec::new();
        for (tag, _, _) in configs {
            ids.push(format!("{name}/{tag}/transient"));
            ids.push(format!("{name}/{tag}/terminal"));
        }
        ids.push(format!("{name}/ode_vs_table_a"));
        let n = name.clone();
        cases.push(Case::new(name, ids, Suite::Quick, move |_kernel| {
            let mut rows = Vec::new();
            for (tag, s, integrator) in configs {
                let (transient, terminal) = errors(re, s, integrator);
                rows.push(Row::at_most(
                    format!("{n}/{tag}/transient"),
                    "max |V/V_ode - 1| at t/tau_m=.5,1,2,3,5",
                    transient,
                    1e-3,
                ));
                rows.push(Row::at_most(
                    format!("{n}/{tag}/terminal"),
                    "|V(50 tau_m)/V_t - 1|",
                    terminal,
                    1e-3,
                ));
            }
            // the reference ODE itself against the validation note's Table A (4 digits)
            let table: [f64; 5] = if re == 0.05 {
                [0.3935, 0.6321, 0.8647, 0.9502, 0.9933]
            } else if re == 0.52 {
                [0.4311, 0.6926, 0.9474, 0.9865, 0.9987]
            } else if re == 1.0 {
                [0.4525, 0.7036, 0.9140, 0.9753, 0.9980]
            } else {
                [0.4902, 0.7488, 0.9415, 0.9866, 0.9993]
            };
            let m = model(re, 1000.0);
            // Table A measures time in τ_m built on Stokes drag and C_m = 0.5; the ODE in
            // t/τ_m does not depend on C_m.
            let tm = tau_m(&m);
            let dev = TIMES
                .iter()
                .zip(table)
                .map(|(t, v)| (reference_speed(&m, t * tm, tm / 2000.0) / 0.125e-3 - v).abs())
                .fold(0.0, sticky_max);
            rows.push(Row::at_most(
                format!("{n}/ode_vs_table_a"),
                "max |V_ode/V_t - Table A| (4 digits)",
                dev,
                1e-4,
            ));
            rows
        }));
    }
    cases
}
