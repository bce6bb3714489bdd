//! Suspension statistics: particle velocities in the zero-volume-flux frame and their moments.
//!
//! The frame (validation note Table 0.5): sedimentation experiments observe velocities relative
//! to the frame in which the total volume flux of both phases vanishes,
//! `U = [V_p Σ_p V_p + Σ_j φ_l,j u_j V_l] / L³`. A particle's velocity in that frame is
//! `V − U`. "Parallel" means along gravity (positive when settling), "perpendicular" pools the
//! two horizontal components.

pub mod correlation;
pub mod microstructure;
pub mod realisations;
pub mod series;
pub mod slice;
pub mod window;

use crate::cases::setup::GRAVITY_DIRECTION;
use crate::coupling::CoupledSystem;

use serde::{Deserialize, Serialize};

/// One sample of the suspension.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Snapshot {
    /// Time in steps.
    pub step: u64,
    /// `⟨V_∥⟩`, along gravity, zero-volume-flux frame.
    pub v_par: f64,
    /// `⟨V_⊥⟩`, both horizontal components pooled.
    pub v_perp: f64,
    /// `ΔV_∥ = ⟨(V_∥ − ⟨V_∥⟩)²⟩^{1/2}`.
    pub dv_par: f64,
    /// `ΔV_⊥`, both horizontal components pooled.
    pub dv_perp: f64,
    /// Frame velocity `U` (lattice frame components).
    pub frame: [f64; 3],
    /// Fluid momentum `Σ_x Σ_i c_i N_i` along gravity.
    pub fluid_momentum: f64,
    /// Particle momentum `Σ_p m_p V` along gravity.
    pub particle_momentum: f64,
    /// Fluid mass `Σ_x Σ_i N_i`.
    pub mass: f64,
}

/// The velocity of the zero-volume-flux frame, with the fluid velocity, the particle velocities
/// and the volume fraction all at the current time.
pub fn zero_volume_flux_frame(system: &CoupledSystem) -> [f64; 3] {
    let grid = system.fluid.grid();
    let phi = system.volume_fraction();
    let u = &system.fluid_velocity_now();
    // over the whole domain (on a slab, collectively)
    let fluid = system.global_sum(|i| {
        let phi_l = 1.0 - phi.data[i];
        [
            phi_l * u.comp[0][i],
            phi_l * u.comp[1][i],
            phi_l * u.comp[2][i],
        ]
    });
    let vp = system.model.sphere.volume();
    let volume = grid.global_len() as f64;
    std::array::from_fn(|a| (vp * system.particles.v[a].iter().sum::<f64>() + fluid[a]) / volume)
}

/// Per-particle velocities in the zero-volume-flux frame, in storage order.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameVelocities {
    /// The frame velocity `U` (lattice frame components).
    pub frame: [f64; 3],
    /// Along gravity, positive when settling.
    pub par: Vec<f64>,
    /// The two horizontal components (x, y).
    pub horizontal: [Vec<f64>; 2],
}

/// The particle velocities relative to [`zero_volume_flux_frame`].
pub fn frame_velocities(system: &CoupledSystem) -> FrameVelocities {
    let frame = zero_volume_flux_frame(system);
    let p = &system.particles;
    let rel = |a: usize, k: usize| p.v[a][k] - frame[a];
    FrameVelocities {
        frame,
        par: (0..p.len())
            .map(|k| (0..3).map(|a| rel(a, k) * GRAVITY_DIRECTION[a]).sum())
            .collect(),
        // horizontal axes for gravity along z
        horizontal: [0, 1].map(|a| (0..p.len()).map(|k| rel(a, k)).collect()),
    }
}

/// Samples the suspension at the current time.
pub fn snapshot(system: &CoupledSystem) -> Snapshot {
    snapshot_of(system, &frame_velocities(system))
}

/// [`snapshot`] from the frame velocities of the current time (computed once per sample by a
/// caller that also accumulates them).
pub fn snapshot_of(system: &CoupledSystem, v: &FrameVelocities) -> Snapshot {
    let p = &system.particles;
    let n = p.len().max(1) as f64;
    let g = GRAVITY_DIRECTION;
    let v_par = v.par.iter().sum::<f64>() / n;
    let dv_par = (v.par.iter().map(|w| (w - v_par).powi(2)).sum::<f64>() / n).sqrt();
    let v_perp = v
        .horizontal
        .iter()
        .map(|h| h.iter().sum::<f64>())
        .sum::<f64>()
        / (2.0 * n);
    let dv_perp = (v
        .horizontal
        .iter()
        .map(|h| h.iter().map(|w| (w - v_perp).powi(2)).sum::<f64>())
        .sum::<f64>()
        / (2.0 * n))
        .sqrt();
    let t = system.fluid_totals();
    let mp = system.model.sphere.mass();
    Snapshot {
        step: system.fluid.time(),
        v_par,
        v_perp,
        dv_par,
        dv_perp,
        frame: v.frame,
        fluid_momentum: (0..3).map(|a| t.momentum[a] * g[a]).sum(),
        particle_momentum: (0..3).map(|a| mp * p.v[a].iter().sum::<f64>() * g[a]).sum(),
        mass: t.mass,
    }
}
