//! `particles/closures/...`: the closures of Table I at their limits and continuity points.

use crate::cases::{derive, CaseInputs};
use crate::particles::closures::{
    drag_coefficient, drag_correction, hindrance, terminal_reynolds, ClosureOptions, DragDensity,
    DragLaw, Hindrance, SpherePhysics,
};
use crate::particles::motion::ParticleModel;
use crate::verification::{Case, Row, Suite};
use std::f64::consts::PI;

fn sphere() -> SpherePhysics {
    SpherePhysics {
        d: 0.25,
        rho_p: 2.5,
        rho_l: 1.0,
        nu: 6.25e-4,
    }
}

fn rows() -> Vec<Row> {
    let s = sphere();
    let o = ClosureOptions::default();
    let law = DragLaw::PaperPiecewise;
    let w = 1e-7; // Re = 4e-5
    let stokes = 3.0 * PI * s.rho_l * s.nu * s.d * w;
    let printed = ClosureOptions {
        drag_density: DragDensity::ParticleAsPrinted,
        ..o
    };
    // Saffman limit: Re → 0 with a finite shear
    let omega = [0.0, 0.0, 1e-3];
    let lift = s.lift_force([1e-9, 0.0, 0.0], omega, &o)[1].abs();
    let saffman = 1.615 * s.rho_l * s.nu * s.d * s.d * (1e-3 / s.nu).sqrt() * 1e-9;
    let model = ParticleModel {
        sphere: s,
        g: [0.0, 0.0, -1.5e-5],
        phi_domain: 0.01,
        options: o,
    };
    let g = [0.0, 0.0, -1.5e-5];
    let phi = 0.01;
    let net = s.gravity_force(g, phi)[2] + s.stress_gradient_force([0.0; 3], g, phi)[2];
    let re = 2.53;
    let re_back = terminal_reynolds(re * drag_correction(re, law), law).unwrap_or(f64::NAN);
    let base = derive(&CaseInputs::paper_base()).expect("valid");
    let band = terminal_reynolds(0.52, law).is_err() as u8 as f64;
    vec![
        Row::within(
            "particles/closures/drag/stokes",
            "F_D/(3 pi mu d w), Re=4e-5",
            s.drag_force([0.0, 0.0, w], 0.0, &o)[2] / stokes,
            1.0,
            1e-14,
        ),
        Row::within(
            "particles/closures/drag/jump",
            "f(0.5)/f(0.5-), Table A: +9.32%",
            drag_correction(0.5, law) / drag_correction(0.4999999, law),
            1.0932,
            5e-5,
        ),
        Row::within(
            "particles/closures/drag/re1000",
            "C_D(1000-)/0.44 (SN meets 0.44)",
            drag_coefficient(1000.0, law) / 0.44,
            1.0,
            5e-3,
        ),
        Row::within(
            "particles/closures/drag/density",
            "printed (rho_p) / rho_l drag",
            s.drag_force([0.0, 0.0, w], 0.0, &printed)[2] / s.drag_force([0.0, 0.0, w], 0.0, &o)[2],
            2.5,
            1e-12,
        ),
        Row::within(
            "particles/closures/hindrance",
            "g(0.01), Table I (1-phi)^-2.65 = 1.0269912",
            hindrance(0.01, Hindrance::TableI),
            1.0269912,
            1e-7,
        ),
        Row::within(
            "particles/closures/lift/saffman",
            "F_L / Saffman 1.615 mu d^2 sqrt(w/nu)|u-V|",
            lift / saffman,
            1.0,
            1e-3,
        ),
        Row::within(
            "particles/closures/added_mass",
            "C_m from the initial acceleration, Table I: 1/2*0.5",
            added_mass_from_dynamics(&model),
            0.25,
            1e-6,
        ),
        Row::within(
            "particles/closures/net_weight",
            "(F_G + F_S,g)/((rho_p-rho_l) V_p g)",
            net / ((s.rho_p - s.rho_l) * s.volume() * g[2]),
            1.0,
            1e-14,
        ),
        Row::within(
            "particles/closures/schiller_naumann",
            "fixed point Re(Re_St(2.53))/2.53",
            re_back / re,
            1.0,
            1e-12,
        ),
        Row::within(
            "particles/closures/vt_over_vstokes",
            "V_t/V_St = 1/f(2.53), Table A",
            1.0 / drag_correction(re, law),
            0.7789,
            1e-4,
        ),
        Row::within(
            "particles/closures/gravity",
            "g for Re_p=0.05, d/h=0.25, 1000 steps (Table A)",
            base.g / 1.5e-5,
            1.0,
            1e-12,
        ),
        Row::within(
            "particles/closures/band",
            "Re_St = 0.52 in [0.5, 0.5466): no steady state",
            band,
            1.0,
            0.0,
        ),
    ]
}

/// The added-mass coefficient seen in the dynamics: a particle released from rest in fluid at
/// rest starts with `dV/dt = W/(m_p + C_m ρ_l V_p)`; one explicit step of 1e-6 τ_m measures it.
fn added_mass_from_dynamics(model: &ParticleModel) -> f64 {
    // alone in the fluid: no suspension around it (φ = 0)
    let model = &ParticleModel {
        phi_domain: 0.0,
        ..*model
    };
    let s = model.sphere;
    let dt = 1e-6 * s.response_time(model.options.added_mass);
    let step = model.advance(
        crate::particles::Integrator::ExplicitRk2,
        [0.0; 3],
        &crate::particles::FluidSample::default(),
        dt,
    );
    // the drag acting over the first step is O(dt/τ_m) = 1e-6 relative; remove its mean
    let weight = (s.rho_p - s.rho_l) * s.volume() * model.g[2].abs();
    let accel = -step.v[2] / dt / (1.0 - 0.5e-6);
    (weight / accel - s.mass()) / (s.rho_l * s.volume())
}

/// The quick-suite closure case.
pub fn cases() -> Vec<Case> {
    let ids: Vec<String> = rows().into_iter().map(|r| r.id).collect();
    vec![Case::new(
        "particles/closures",
        ids,
        Suite::Quick,
        |_kernel| rows(),
    )]
}
