//! Cases: the dimensionless inputs of a simulation (Sec. III) and their conversion to lattice
//! units — the one place where that conversion happens.
//!
//! Lattice units: grid spacing `h = 1`, time step `Δt = 1`, fluid density `ρ_l = 1`.
//! From `(Re_p, φ_p, ρ_p/ρ_l, L/d_p, d_p/h, steps per Stokes time S)`:
//! * `d_p = d_p/h`, `r_p = d_p/2`, box `L = round((L/d_p)(d_p/h))` nodes per side;
//! * Stokes time `τ_s = r_p/V_t = S` steps (Sec. III: 1000 in the paper), so `V_t = r_p/S`;
//! * `ν = V_t d_p/Re_p` (Re_p = 2V_t r_p/ν, Sec. I);
//! * `g` from the single-particle force balance `(ρ_p − ρ_l) V_p g = K(V_t) V_t` with the
//!   physical (ρ_l) drag factor `K` of the chosen drag law at φ = 0 (validation note Table A:
//!   `g = 18 ν V_t f(Re_p)/((ρ_r − 1) d_p²)`), checked against the terminal Reynolds number
//!   that this gravity gives;
//! * `N_p = round(φ_p L³/V_p)`, `V_p = π d_p³/6` (random placement), or the nearest `4n³` (FCC).

pub mod file;
pub mod reference;
pub mod settings;
pub mod setup;

use crate::coupling::CouplingOptions;
use crate::fluid::{GhostRelaxation, SchemeParams};
use crate::particles::closures::{
    terminal_reynolds, ClosureOptions, DragDensity, DragLaw, SpherePhysics,
};
use crate::particles::store::fcc_cells_per_side;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use thiserror::Error;

/// Lattice speed of sound, `c_s = 1/√2` (scheme note §1).
pub const SOUND_SPEED: f64 = std::f64::consts::FRAC_1_SQRT_2;

/// How the particles are placed initially.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum PlacementKind {
    /// Statistically uniform random positions (Sec. III).
    #[default]
    Random,
    /// Face-centred cubic (Sec. III F).
    Fcc,
}

/// The dimensionless description of a case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseInputs {
    /// Particle Reynolds number `Re_p = V_t d_p/ν`.
    pub re_p: f64,
    /// Particle volume fraction `φ_p` (ignored when `particles` is given).
    pub phi: f64,
    /// Density ratio `ρ_p/ρ_l` (2.5 in the paper).
    pub density_ratio: f64,
    /// Box size over particle diameter `L/d_p`.
    pub l_over_dp: f64,
    /// Particle diameter over grid spacing `d_p/h` (0.1 and 0.25 in the paper).
    pub dp_over_h: f64,
    /// Time steps per Stokes time `τ_s = r_p/V_t` (1000 in the paper).
    pub steps_per_stokes: f64,
    /// Number of particles instead of the one `φ` gives (e.g. 1 for single-particle tests).
    #[serde(default)]
    pub particles: Option<usize>,
    /// Initial placement.
    #[serde(default)]
    pub placement: PlacementKind,
    /// Seed of the random placement.
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Closure choices.
    #[serde(default)]
    pub closures: ClosureOptions,
    /// Coupling switches.
    #[serde(default)]
    pub coupling: CouplingOptions,
    /// How the ghost moments relax at a step count other than the paper's (issue #15).
    #[serde(default)]
    pub ghost_relaxation: GhostRelaxation,
}

/// The paper's time steps per Stokes time (Sec. III), the count at which its ghost factors are
/// given and at which [`GhostRelaxation::StepInvariant`] equals them.
pub const PAPER_STEPS_PER_STOKES: f64 = 1000.0;

/// The range of steps per Stokes time that `timestep/*` compares with the paper's count.
pub const VERIFIED_STEPS: (f64, f64) = (10.0, 1000.0);

fn default_seed() -> u64 {
    1
}

impl CaseInputs {
    /// The paper's base case (Fig. 1): Re_p = 0.05, φ_p = 0.01, ρ_p/ρ_l = 2.5, L/d_p = 200,
    /// d_p/h = 0.25, 1000 steps per Stokes time.
    pub fn paper_base() -> Self {
        Self {
            re_p: 0.05,
            phi: 0.01,
            density_ratio: 2.5,
            l_over_dp: 200.0,
            dp_over_h: 0.25,
            steps_per_stokes: 1000.0,
            particles: None,
            placement: PlacementKind::Random,
            seed: 1,
            closures: ClosureOptions::default(),
            coupling: CouplingOptions::default(),
            ghost_relaxation: GhostRelaxation::default(),
        }
    }
}

/// A case in lattice units (h = Δt = ρ_l = 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatticeCase {
    /// Nodes per side of the periodic box.
    pub nodes_per_side: usize,
    /// Number of particles.
    pub particles: usize,
    /// Particle diameter `d_p`.
    pub d_p: f64,
    /// Particle radius `r_p`.
    pub r_p: f64,
    /// Particle volume `V_p`.
    pub particle_volume: f64,
    /// Terminal velocity of a single unhindered particle `V_t`.
    pub v_t: f64,
    /// Kinematic viscosity `ν`.
    pub nu: f64,
    /// Magnitude of gravity `g` (acting along −z).
    pub g: f64,
    /// Steps per Stokes time `τ_s`.
    pub stokes_time_steps: f64,
    /// Third-order ghost factor `g3` (`T⁺ = g3 T⁻`; −0.8 in the paper, at 1000 steps per τ_s).
    #[serde(default = "paper_third_order_ghost")]
    pub third_order_ghost: f64,
    /// Fourth-order ghost factor `g4` (`F⁺ = g4 F⁻`; 0 in the paper).
    #[serde(default)]
    pub fourth_order_ghost: f64,
    /// Particle response time `τ_m = (ρ_p + C_m ρ_l) d²/(18μ)` in steps (divided by ρ_p/ρ_l
    /// where the drag carries ρ_p, `drag_density`).
    pub response_time_steps: f64,
    /// Mach number `V_t/c_s`.
    pub mach: f64,
    /// Grid Reynolds number `V_t h/ν = Re_p/(d_p/h)`.
    pub grid_reynolds: f64,
    /// Actual particle volume fraction `N_p V_p/L³`.
    pub phi: f64,
    /// Actual `L/d_p` after rounding the box to whole nodes.
    pub l_over_dp: f64,
    /// Stokes Reynolds number `(ρ_r − 1) g d³/(18ν²)` of the computed gravity.
    pub re_stokes: f64,
    /// Particle density `ρ_p` (with `ρ_l = 1`).
    pub rho_p: f64,
    /// Estimated memory in bytes (the reference kernel's, the larger of the two).
    pub memory_bytes: f64,
    /// Largest speed at which the scheme is linearly stable at this viscosity (scheme note
    /// §7d); a run whose fluid or particles exceed it has gone unstable.
    pub stability_speed: f64,
    /// Where the scheme's or the model's limits are stretched.
    pub warnings: Vec<String>,
}

fn paper_third_order_ghost() -> f64 {
    SchemeParams::paper(1.0).third_order_ghost
}

impl LatticeCase {
    /// The collision parameters of the case (viscosity and ghost factors).
    pub fn scheme(&self) -> SchemeParams {
        SchemeParams {
            nu: self.nu,
            third_order_ghost: self.third_order_ghost,
            fourth_order_ghost: self.fourth_order_ghost,
        }
    }
}

/// Inputs that cannot make a case.
#[derive(Debug, Error, PartialEq)]
pub enum CaseError {
    /// A value outside its valid range, with what would fix it.
    #[error("{name} = {value}: {why}")]
    OutOfRange {
        /// Input name as in the case file.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is wrong and what would fix it.
        why: String,
    },
}

fn check(name: &'static str, value: f64, ok: bool, why: &str) -> Result<(), CaseError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(CaseError::OutOfRange {
            name,
            value,
            why: why.to_string(),
        })
    }
}

/// Heap bytes per allocated node that a coupled system holds after a step, with the larger of
/// the two kernels (the reference: a second population buffer and its ω, D_t u fields, against
/// the fast path's packed node values). Tested against a built system
/// (`memory_figures_bound_a_built_system`).
const HELD_BYTES_PER_NODE: f64 = 520.0;
/// Heap bytes per particle held (the fast path's buffers included).
const HELD_BYTES_PER_PARTICLE: f64 = 123.0;
/// Bytes per allocated node of a checkpoint's copy of the state (`saved_state.rs`: 30 doubles).
const CHECKPOINT_BYTES_PER_NODE: f64 = 240.0;
/// Bytes per particle of a checkpoint's copy (9 doubles and an id).
const CHECKPOINT_BYTES_PER_PARTICLE: f64 = 76.0;

/// Memory the run may use before a case is refused (bytes).
pub const MEMORY_LIMIT: f64 = 16.0 * 1024.0 * 1024.0 * 1024.0;

/// Converts dimensionless inputs to lattice units, with warnings where the scheme's limits
/// (scheme note §7d) or the point-particle assumption are stretched.
pub fn derive(inputs: &CaseInputs) -> Result<LatticeCase, CaseError> {
    check(
        "re_p",
        inputs.re_p,
        inputs.re_p > 0.0 && inputs.re_p <= 1000.0,
        "the particle Reynolds number must lie in (0, 1000] (the drag closure's range)",
    )?;
    check(
        "density_ratio",
        inputs.density_ratio,
        inputs.density_ratio > 1.0,
        "particles must be heavier than the fluid (rho_p/rho_l > 1) to settle",
    )?;
    check(
        "l_over_dp",
        inputs.l_over_dp,
        inputs.l_over_dp > 0.0,
        "the box must be larger than a particle",
    )?;
    check("dp_over_h", inputs.dp_over_h, inputs.dp_over_h > 0.0 && inputs.dp_over_h < 1.0, "point particles must be smaller than a grid cell (0 < d_p/h < 1; the paper uses 0.1 and 0.25)")?;
    check(
        "steps_per_stokes",
        inputs.steps_per_stokes,
        inputs.steps_per_stokes >= 1.0,
        "at least one time step per Stokes time",
    )?;
    if inputs.particles.is_none() {
        check(
            "phi",
            inputs.phi,
            inputs.phi > 0.0 && inputs.phi <= 0.3,
            "the particle volume fraction must lie in (0, 0.3] (dilute point-particle model)",
        )?;
    }
    check(
        "added_mass",
        inputs.closures.added_mass,
        inputs.closures.added_mass >= 0.0,
        "the added-mass coefficient cannot be negative",
    )?;

    let mut warnings = Vec::new();
    let n_exact = inputs.l_over_dp * inputs.dp_over_h;
    let n = n_exact.round().max(1.0) as usize;
    check(
        "l_over_dp",
        inputs.l_over_dp,
        n >= 4,
        "the box must be at least 4 nodes wide (l_over_dp * dp_over_h >= 4)",
    )?;
    if (n as f64 - n_exact).abs() > 1e-9 * n_exact {
        warnings.push(format!(
            "L/d_p * d_p/h = {n_exact} is not a whole number of nodes: the box has {n} nodes, L/d_p = {:.4}",
            n as f64 / inputs.dp_over_h
        ));
    }
    let d = inputs.dp_over_h;
    let r = 0.5 * d;
    let v_t = r / inputs.steps_per_stokes;
    let nu = v_t * d / inputs.re_p;
    let rho_p = inputs.density_ratio;
    let sphere = SpherePhysics {
        d,
        rho_p,
        rho_l: 1.0,
        nu,
    };
    let vp = sphere.volume();
    // g from the physical (ρ_l) drag, so that the misprinted ρ_p option shows its effect
    // (a particle ρ_p/ρ_l times slower than V_t) instead of being compensated by g; with
    // `particle_same_vt` from the ρ_p drag, so that V_t stays (reading P1, issue #17)
    let gravity_ratio = inputs.closures.drag_density.gravity_drag_ratio(rho_p);
    let physical = ClosureOptions {
        drag_density: DragDensity::Fluid,
        ..inputs.closures
    };
    let k = gravity_ratio * sphere.drag_factor(v_t, 0.0, &physical);
    let g = k * v_t / ((rho_p - 1.0) * vp);
    // Re f(Re) of the balance (ρ_p − ρ_l) V_p g = ρ_g 3πν d f(Re) w, ρ_g the density g is
    // derived with (the target of a case with the physical g stays Re_p at ρ_l)
    let re_stokes = (rho_p - 1.0) * g * d.powi(3) / (18.0 * nu * nu * gravity_ratio);
    let re_back = terminal_reynolds(re_stokes, inputs.closures.drag_law).map_err(|e| {
        CaseError::OutOfRange {
            name: "re_p",
            value: inputs.re_p,
            why: e.to_string(),
        }
    })?;
    if (re_back / inputs.re_p - 1.0).abs() > 1e-9 {
        return Err(CaseError::OutOfRange {
            name: "re_p",
            value: inputs.re_p,
            why: format!("the gravity for this Re_p gives a terminal Reynolds number {re_back} instead (inconsistent drag law)"),
        });
    }
    if inputs.closures.drag_density == DragDensity::ParticleAsPrinted {
        warnings.push(format!(
            "drag_density = particle_as_printed: the drag is rho_p/rho_l = {rho_p} times the physical one, so particles settle that many times slower than V_t (the misprint of Table I)"
        ));
    }
    if inputs.closures.drag_density == DragDensity::ParticleSameVt {
        warnings.push(format!(
            "drag_density = particle_same_vt: the drag and the gravity are rho_p/rho_l = {rho_p} times the physical ones (Table I's misprint with g re-derived): the terminal slip is the case's V_t and Re_p, but each particle pushes the fluid {rho_p} times harder, its response time is {rho_p} times shorter and its lift {rho_p} times weaker against the drag"
        ));
    }
    let l3 = (n * n * n) as f64;
    let particles = match (inputs.particles, inputs.placement) {
        (Some(count), PlacementKind::Fcc) => {
            let c = fcc_cells_per_side(count);
            4 * c * c * c
        }
        (Some(count), PlacementKind::Random) => count,
        (None, PlacementKind::Random) => (inputs.phi * l3 / vp).round() as usize,
        (None, PlacementKind::Fcc) => {
            let c = fcc_cells_per_side((inputs.phi * l3 / vp).round() as usize);
            4 * c * c * c
        }
    };
    let phi = particles as f64 * vp / l3;
    if inputs.particles.is_none() && (phi / inputs.phi - 1.0).abs() > 0.01 {
        warnings.push(format!(
            "the box holds {particles} particles, phi_p = {phi:.5} instead of {}",
            inputs.phi
        ));
    }
    // the drag's density shortens the response time with it (both misprinted readings)
    let response = sphere.response_time(inputs.closures.added_mass)
        / inputs.closures.drag_density.drag_ratio(rho_p);
    let mach = v_t / SOUND_SPEED;
    let grid_reynolds = v_t / nu;
    // Estimated for the larger kernel at a checkpoint (the system and its saved copy), per
    // allocated node (halo included), with 10% margin (reading C3).
    let alloc = ((n + 2) * (n + 2) * (n + 2)) as f64;
    let per_node = HELD_BYTES_PER_NODE + CHECKPOINT_BYTES_PER_NODE;
    let per_particle = HELD_BYTES_PER_PARTICLE + CHECKPOINT_BYTES_PER_PARTICLE;
    let memory_bytes = 1.1 * (alloc * per_node + particles as f64 * per_particle);
    if memory_bytes > MEMORY_LIMIT {
        return Err(CaseError::OutOfRange {
            name: "l_over_dp",
            value: inputs.l_over_dp,
            why: format!(
                "the case needs about {:.1} GiB, more than the {:.0} GiB allowed; reduce l_over_dp, dp_over_h or phi",
                memory_bytes / 1024f64.powi(3),
                MEMORY_LIMIT / 1024f64.powi(3)
            ),
        });
    }

    // Scheme limits (readings C1 and C2 of verification/README.md; scheme note §7d). Linear
    // stability around a uniform stream: variant A
    // (the one implemented) is stable up to |U| ≈ 0.04 at ν = 1e-4, ≥ 0.10 at ν = 1e-3 and
    // ≥ 0.2 at ν ≥ 1e-2. The settling speed is the velocity scale of a case (fluctuations and
    // the induced flow are a few V_t): above the limit the run would blow up, so it is refused;
    // above a quarter of it, warned about. Viscosities from 1e-4 to 0.1 are verified on flows
    // (note §7b–d) and 0.3 on Stokes suspensions (Hasimoto, Caflisch–Luke); the paper's own
    // cases reach ν ≈ 2e-6 (Re_p = 2.53 at d_p/h = 0.1). So: warnings outside [1e-4, 0.1], a
    // refusal two decades below the lowest verified value or above ν = 1 (τ = 3.5).
    check(
        "re_p",
        inputs.re_p,
        (1e-6..=1.0).contains(&nu),
        &format!("the lattice viscosity nu = V_t d_p/Re_p = {nu:.3e} lies outside [1e-6, 1], far beyond the scheme's verified range (scheme note 7b-d); change steps_per_stokes (nu grows as 1/steps_per_stokes), dp_over_h or re_p"),
    )?;
    // the ghost factors (issue #15): the paper's at its own count, carried to this one
    let scheme = match inputs.ghost_relaxation {
        GhostRelaxation::Fixed => SchemeParams::paper(nu),
        GhostRelaxation::StepInvariant => SchemeParams::paper_step_invariant(
            nu,
            nu * inputs.steps_per_stokes / PAPER_STEPS_PER_STOKES,
        ),
    };
    let u_stable = if nu < 1e-3 {
        0.04
    } else if nu < 1e-2 {
        0.10
    } else {
        0.2
    };
    check(
        "steps_per_stokes",
        inputs.steps_per_stokes,
        v_t <= u_stable,
        &format!("the settling speed V_t = r_p/steps_per_stokes = {v_t:.3e} (Mach {mach:.3}) exceeds {u_stable}, the linear stability limit of the scheme at nu = {nu:.2e} (scheme note 7d); use at least {:.0} steps per Stokes time", (r / u_stable).ceil()),
    )?;
    if nu > 0.1 {
        warnings.push(format!("lattice viscosity nu = {nu:.3e} is above 0.1, the largest viscosity verified on flows (scheme note 7b); Stokes suspensions are verified at 0.3 (Hasimoto, Caflisch-Luke)"));
    }
    if nu < 1e-4 {
        warnings.push(format!("lattice viscosity nu = {nu:.3e} is below 1e-4, the lowest viscosity whose stability is verified (scheme note 7d); use fewer steps per Stokes time or a larger d_p/h"));
    }
    if v_t > 0.25 * u_stable {
        warnings.push(format!("terminal velocity {v_t:.3e} (Mach {mach:.3}) exceeds a quarter of the stability limit {u_stable} at nu = {nu:.2e} (scheme note 7d): fluctuations of a few V_t may reach it; use more steps per Stokes time"));
    }
    // issue #15: timestep/* verifies 10 to 1000 steps per τ_s (step_invariant ghosts)
    if !(VERIFIED_STEPS.0..=VERIFIED_STEPS.1).contains(&inputs.steps_per_stokes) {
        warnings.push(format!("{} steps per Stokes time lie outside {}-{}, the counts whose results timestep/* compares (issue #15): check the statistics you need at a second count", inputs.steps_per_stokes, VERIFIED_STEPS.0, VERIFIED_STEPS.1));
    } else if inputs.ghost_relaxation == GhostRelaxation::Fixed
        && inputs.steps_per_stokes != PAPER_STEPS_PER_STOKES
    {
        warnings.push(format!("ghost_relaxation = \"fixed\" at {} steps per Stokes time: the scheme's grid-scale response to the particles' forces differs from the paper's at 1000 (timestep/steady/*), and so do the fluctuations (timestep/transient/*)", inputs.steps_per_stokes));
    }
    if d > 0.25 {
        warnings.push(format!("d_p/h = {d} exceeds 0.25, the largest value of the paper: the point-particle and local-averaging assumptions are stretched"));
    }
    if response < 2.0 && inputs.coupling.integrator == crate::particles::Integrator::ExplicitRk2 {
        warnings.push(format!("the particle response time is {response:.3} steps: the explicit integrator is unstable below about 2 steps; use integrator = \"exponential\""));
    }
    if inputs.closures.drag_law == DragLaw::PaperPiecewise
        && inputs.re_p > 0.4
        && inputs.re_p < 0.65
    {
        warnings.push("Re_p is near the jump of the piecewise drag law at Re = 0.5 (+9.3% in C_D): hindered or fluctuating slips cross it, and a particle whose Stokes Reynolds number falls in [0.5, 0.5466) has no steady state (validation note Table A)".to_string());
    }
    if particles == 0 {
        warnings.push("the box holds no particle".to_string());
    }
    Ok(LatticeCase {
        nodes_per_side: n,
        particles,
        d_p: d,
        r_p: r,
        particle_volume: vp,
        v_t,
        nu,
        g,
        stokes_time_steps: inputs.steps_per_stokes,
        third_order_ghost: scheme.third_order_ghost,
        fourth_order_ghost: scheme.fourth_order_ghost,
        response_time_steps: response,
        mach,
        grid_reynolds,
        phi,
        l_over_dp: n as f64 / d,
        re_stokes,
        rho_p,
        memory_bytes,
        stability_speed: u_stable,
        warnings,
    })
}

/// The volume of a sphere of diameter `d`.
pub fn sphere_volume(d: f64) -> f64 {
    PI * d.powi(3) / 6.0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The memory check's per-node and per-particle figures bound what a built system holds
    /// after a step with either kernel (and are within 5% of it), and equal what a checkpoint
    /// copies.
    #[test]
    fn memory_figures_bound_a_built_system() {
        use crate::fluid::kernel_by_name;
        let inputs = CaseInputs {
            l_over_dp: 100.0,
            ..CaseInputs::paper_base()
        };
        let case = derive(&inputs).unwrap();
        let positions = setup::initial_positions(&inputs, &case);
        let mut held = [0.0f64; 2];
        let mut per_particle = 0.0f64;
        for (k, name) in ["fast", "reference"].iter().enumerate() {
            let mut system = setup::build_system(&inputs, &case, &positions);
            system.step(kernel_by_name(name).unwrap().as_ref()).unwrap();
            let (grid, particles) = system.heap_bytes();
            let alloc = system.fluid.grid().len() as f64;
            held[k] = grid as f64 / alloc;
            per_particle = per_particle.max(particles as f64 / system.particles.len() as f64);
            let saved = system.save_state();
            let doubles = |particle: bool| {
                saved
                    .arrays
                    .iter()
                    .filter(|(n, _)| n.starts_with("particle_") == particle)
                    .map(|(_, a)| a.len() * 8)
                    .sum::<usize>() as f64
            };
            let checkpoint_node = doubles(false) / alloc;
            let checkpoint_particle =
                (doubles(true) + saved.ids.len() as f64 * 4.0) / system.particles.len() as f64;
            assert_eq!(checkpoint_node, CHECKPOINT_BYTES_PER_NODE, "{name}");
            assert_eq!(checkpoint_particle, CHECKPOINT_BYTES_PER_PARTICLE, "{name}");
        }
        // measured: 508 B per allocated node with the reference kernel at this 27³ allocation
        // (528 until the sweep of the sources dropped the ρ* and step-average liquid fraction
        // fields; the fast path's slab copies of the shared spreading planes add ~12), 122 B per
        // particle (4 KiB of placement padding per array; each particle's net weight of the step
        // is kept for the slab sums (138 B while its F_G was, three doubles), and the
        // bucketing's chunk orders; its chunk offsets add
        // (n_z/2 + 1)·8/512 B, 0.2 here, 4 at n_z = 512, inside the estimate's 10%), 76 B per
        // particle in a checkpoint
        let larger = held[0].max(held[1]);
        assert!(
            larger <= HELD_BYTES_PER_NODE && HELD_BYTES_PER_NODE <= 1.05 * larger,
            "{held:?}"
        );
        assert!(
            per_particle <= HELD_BYTES_PER_PARTICLE
                && HELD_BYTES_PER_PARTICLE <= 1.05 * per_particle,
            "{per_particle}"
        );
    }

    /// Table A's lattice recipe and Table G's base case.
    #[test]
    fn paper_base_case_in_lattice_units() {
        let c = derive(&CaseInputs::paper_base()).unwrap();
        assert_eq!(c.nodes_per_side, 50);
        assert_eq!(c.particles, 152_789);
        assert!((c.v_t - 1.25e-4).abs() < 1e-18);
        assert!((c.nu - 6.25e-4).abs() < 1e-15);
        assert!((c.g / 1.5e-5 - 1.0).abs() < 1e-12);
        assert!((c.response_time_steps - 2.75 * 0.0625 / (18.0 * 6.25e-4)).abs() < 1e-9);
        assert!((c.re_stokes - 0.05).abs() < 1e-12);
        assert!(c.warnings.is_empty(), "{:?}", c.warnings);
    }

    /// Reading P1's variant with the gravity re-derived (issue #17): Table I's ρ_p drag and a
    /// gravity ρ_p/ρ_l times the physical one, so that a lone particle, integrated from rest
    /// in fluid at rest, settles at the case's V_t, with a response time ρ_p/ρ_l times shorter.
    #[test]
    fn particle_drag_with_rederived_gravity_keeps_the_terminal_velocity() {
        use crate::particles::motion::{FluidSample, Integrator};
        let base = CaseInputs {
            steps_per_stokes: 20.0,
            ..CaseInputs::paper_base()
        };
        let mut same = base.clone();
        same.closures.drag_density = DragDensity::ParticleSameVt;
        let (c0, c1) = (derive(&base).unwrap(), derive(&same).unwrap());
        assert!((c1.g / c0.g - 2.5).abs() < 1e-12, "{} {}", c1.g, c0.g);
        assert!((c1.v_t - c0.v_t).abs() < 1e-18);
        assert!((c1.re_stokes - c0.re_stokes).abs() < 1e-12);
        assert!((c0.response_time_steps / c1.response_time_steps - 2.5).abs() < 1e-12);
        assert!(c1.warnings.iter().any(|w| w.contains("particle_same_vt")));
        let model = crate::cases::setup::particle_model(&same, &c1);
        let mut v = [0.0; 3];
        for _ in 0..200 {
            v = model
                .advance(Integrator::Exponential, v, &FluidSample::default(), 1.0)
                .v;
        }
        assert!((-v[2] / c1.v_t - 1.0).abs() < 1e-12, "{v:?}");
    }

    #[test]
    fn finite_reynolds_uses_schiller_naumann() {
        let inputs = CaseInputs {
            re_p: 2.53,
            ..CaseInputs::paper_base()
        };
        let c = derive(&inputs).unwrap();
        // g = 7.5e-7 f/Re (Table A, d/h = 0.25, 1000 steps per τ_s)
        let f = 1.0 + 0.15 * 2.53f64.powf(0.687);
        assert!((c.g / (7.5e-7 * f / 2.53) - 1.0).abs() < 1e-12);
        assert!(c.warnings.iter().any(|w| w.contains("below 1e-4")));
    }

    #[test]
    fn bad_inputs_are_refused_with_the_input_named() {
        for (field, inputs) in [
            (
                "phi",
                CaseInputs {
                    phi: 0.5,
                    ..CaseInputs::paper_base()
                },
            ),
            (
                "phi",
                CaseInputs {
                    phi: 0.0,
                    ..CaseInputs::paper_base()
                },
            ),
            (
                "dp_over_h",
                CaseInputs {
                    dp_over_h: 1.0,
                    ..CaseInputs::paper_base()
                },
            ),
            (
                "re_p",
                CaseInputs {
                    re_p: f64::NAN,
                    ..CaseInputs::paper_base()
                },
            ),
            (
                "density_ratio",
                CaseInputs {
                    density_ratio: 0.9,
                    ..CaseInputs::paper_base()
                },
            ),
            (
                "l_over_dp",
                CaseInputs {
                    l_over_dp: 8.0,
                    ..CaseInputs::paper_base()
                },
            ),
            (
                "l_over_dp",
                CaseInputs {
                    l_over_dp: 40_000.0,
                    ..CaseInputs::paper_base()
                },
            ),
        ] {
            match derive(&inputs) {
                Err(CaseError::OutOfRange { name, .. }) => assert_eq!(name, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }

    /// Step counts outside what `timestep/*` verifies, and the printed ghost factors away from
    /// the paper's count, are warned about; the step-invariant ghosts are the paper's at 1000.
    #[test]
    fn step_counts_and_ghost_readings_are_warned_about() {
        let at = |steps: f64, ghosts: GhostRelaxation| {
            derive(&CaseInputs {
                steps_per_stokes: steps,
                ghost_relaxation: ghosts,
                l_over_dp: 40.0,
                ..CaseInputs::paper_base()
            })
            .unwrap()
        };
        let verified = |c: &LatticeCase| !c.warnings.iter().any(|w| w.contains("outside 10-1000"));
        assert!(verified(&at(50.0, GhostRelaxation::StepInvariant)));
        assert!(!verified(&at(5.0, GhostRelaxation::StepInvariant)));
        assert!(!verified(&at(2000.0, GhostRelaxation::StepInvariant)));
        let fixed = at(50.0, GhostRelaxation::Fixed);
        assert!(fixed
            .warnings
            .iter()
            .any(|w| w.contains("ghost_relaxation")));
        let paper = at(1000.0, GhostRelaxation::StepInvariant);
        assert_eq!(paper.scheme(), SchemeParams::paper(paper.nu));
        assert!(paper.warnings.iter().all(|w| !w.contains("ghost")));
        let fifty = at(50.0, GhostRelaxation::StepInvariant);
        assert_eq!(
            fifty.scheme(),
            SchemeParams::paper_step_invariant(fifty.nu, fifty.nu * 50.0 / PAPER_STEPS_PER_STOKES)
        );
    }

    /// The viscosity band of the scheme limits: ν = V_t d_p / Re_p = r_p d_p / (steps Re_p)
    /// = 0.03125 / (steps_per_stokes · Re_p) at d_p/h = 0.25. Verified up to 0.1 on flows and
    /// at 0.3 on Stokes suspensions: warned above 0.1, refused above 1 and below 1e-6.
    #[test]
    fn viscosity_is_warned_about_above_the_verified_band_and_refused_beyond_it() {
        let at = |re_p: f64, steps_per_stokes: f64| {
            derive(&CaseInputs {
                re_p,
                steps_per_stokes,
                l_over_dp: 20.0,
                ..CaseInputs::paper_base()
            })
        };
        // ν = 0.3125, V_t = 0.0125: within the stability limit, above the verified band
        let c = at(0.01, 10.0).unwrap();
        assert!((c.nu - 0.3125).abs() < 1e-12);
        assert!(
            c.warnings.iter().any(|w| w.contains("above 0.1")),
            "{:?}",
            c.warnings
        );
        // ν = 0.0625: inside the band, no viscosity warning
        let c = at(0.05, 10.0).unwrap();
        assert!(
            !c.warnings.iter().any(|w| w.contains("viscosity")),
            "{:?}",
            c.warnings
        );
        // ν = 1.04 and ν = 6.25e-7: refused, naming re_p
        for (re_p, steps) in [(0.01, 3.0), (5.0, 10_000.0)] {
            match at(re_p, steps) {
                Err(CaseError::OutOfRange { name, why, .. }) => {
                    assert_eq!(name, "re_p");
                    assert!(why.contains("lattice viscosity"), "{why}");
                }
                other => panic!("Re_p {re_p}, {steps} steps: {other:?}"),
            }
        }
    }

    #[test]
    fn fcc_rounds_to_whole_cells_and_single_particles_are_allowed() {
        let c = derive(&CaseInputs {
            placement: PlacementKind::Fcc,
            l_over_dp: 40.0,
            ..CaseInputs::paper_base()
        })
        .unwrap();
        let cells = ((c.particles / 4) as f64).cbrt().round() as usize;
        assert_eq!(4 * cells.pow(3), c.particles);
        let single = derive(&CaseInputs {
            particles: Some(1),
            phi: 0.0,
            ..CaseInputs::paper_base()
        })
        .unwrap();
        assert_eq!(single.particles, 1);
    }
}
