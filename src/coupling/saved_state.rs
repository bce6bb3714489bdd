//! The complete state of a coupled system as named arrays, for checkpoints: everything the next
//! step reads that is not rebuilt from the case (populations in their stored layout, node
//! values, the lagged force density, mass source and uniform force, the previous `u*` of the
//! `∂_t u` difference, the volume fraction, and every particle array in storage order).
//! Restoring it into a system built from the same case continues the run bit for bit.

use super::system::CoupledSystem;
use crate::fluid::layout::Layout;

/// A saved state.
#[derive(Clone, Debug, PartialEq)]
pub struct SavedState {
    /// Completed steps.
    pub time: u64,
    /// Whether the populations are stored in the swapped layout of the AA pattern.
    pub swapped: bool,
    /// The uniform (compensating) force density of the last step.
    pub uniform: [f64; 3],
    /// Named arrays of doubles, in a fixed order.
    pub arrays: Vec<(String, Vec<f64>)>,
    /// Particle ids in storage order.
    pub ids: Vec<u32>,
}

const COMPONENTS: [&str; 3] = ["x", "y", "z"];
/// The array of a slab's order keys (exact as doubles below 2⁵³ particles).
const ORDER_KEYS: &str = "particle_order_key";

impl CoupledSystem {
    /// The state, copied.
    pub fn save_state(&self) -> SavedState {
        let mut arrays: Vec<(String, Vec<f64>)> = Vec::new();
        let mut push = |name: String, data: &[f64]| arrays.push((name, data.to_vec()));
        push("populations".into(), &self.fluid.pops.to_direction_major());
        push("rho".into(), &self.fluid.rho.data);
        let w = &self.work;
        for a in 0..3 {
            let c = COMPONENTS[a];
            push(format!("u_{c}"), &self.fluid.u.comp[a]);
            push(format!("force_{c}"), &w.force.comp[a]);
            if let Some(prev) = &w.u_prev {
                push(format!("u_prev_{c}"), &prev.comp[a]);
            }
        }
        push("mass_source".into(), &w.mass_source.data);
        push("phi_p".into(), &w.phi_p.data);
        let p = &self.particles;
        for a in 0..3 {
            let c = COMPONENTS[a];
            push(format!("particle_x_{c}"), &p.x[a]);
            push(format!("particle_v_{c}"), &p.v[a]);
            push(format!("particle_fluid_force_{c}"), &p.fluid_force[a]);
        }
        // a slab's particles: their places in the one list of all ranks' particles
        // (written on every slab, also one that holds no particle now)
        if self.communicator().is_some() {
            let keys: Vec<f64> = self.order_keys().iter().map(|&k| k as f64).collect();
            push(ORDER_KEYS.into(), &keys);
        }
        SavedState {
            time: self.fluid.time(),
            swapped: self.fluid.layout() == Layout::Swapped,
            uniform: w.uniform,
            arrays,
            ids: p.id.clone(),
        }
    }

    /// Restores `state` into a system built from the same case (same grid and particle count;
    /// on a slab of a decomposition, the same slab: its particles are the saved ones, however
    /// many have migrated).
    pub fn restore_state(&mut self, state: &SavedState) -> Result<(), String> {
        let n = self.particles.len();
        let keys = state.arrays.iter().find(|(k, _)| k == ORDER_KEYS);
        if self.communicator().is_some() != keys.is_some() {
            return Err(
                "the saved state is of a whole box and the system a slab of a decomposition, or the other way round"
                    .into(),
            );
        }
        if let Some((_, keys)) = keys {
            if keys.len() != state.ids.len() {
                return Err(format!(
                    "the saved state holds {} order keys for {} particles",
                    keys.len(),
                    state.ids.len()
                ));
            }
            let box_length = self.fluid.grid().global().map(|g| g as f64);
            self.particles =
                crate::particles::Particles::at_rest(&vec![[0.0; 3]; keys.len()], box_length);
            self.set_order_keys(keys.iter().map(|&k| k as u64).collect());
        } else if state.ids.len() != n {
            return Err(format!(
                "the saved state holds {} particles, the case {n}",
                state.ids.len()
            ));
        }
        let get = |name: &str, target: &mut [f64]| -> Result<(), String> {
            let (_, data) = state
                .arrays
                .iter()
                .find(|(k, _)| k == name)
                .ok_or_else(|| format!("the saved state has no array '{name}'"))?;
            if data.len() != target.len() {
                return Err(format!(
                    "array '{name}' holds {} values, the case needs {}",
                    data.len(),
                    target.len()
                ));
            }
            target.copy_from_slice(data);
            Ok(())
        };
        let mut populations = vec![0.0; crate::lattice::Q * self.fluid.pops.nodes()];
        get("populations", &mut populations)?;
        self.fluid.pops.copy_from_direction_major(&populations);
        get("rho", &mut self.fluid.rho.data)?;
        let has_prev = state.arrays.iter().any(|(k, _)| k == "u_prev_x");
        let w = &mut self.work;
        if has_prev && w.u_prev.is_none() {
            w.u_prev = Some(w.u_star.clone());
        }
        if !has_prev {
            w.u_prev = None;
        }
        for a in 0..3 {
            let c = COMPONENTS[a];
            get(&format!("u_{c}"), &mut self.fluid.u.comp[a])?;
            get(&format!("force_{c}"), &mut w.force.comp[a])?;
            if let Some(prev) = &mut w.u_prev {
                get(&format!("u_prev_{c}"), &mut prev.comp[a])?;
            }
        }
        get("mass_source", &mut w.mass_source.data)?;
        get("phi_p", &mut w.phi_p.data)?;
        let p = &mut self.particles;
        for a in 0..3 {
            let c = COMPONENTS[a];
            get(&format!("particle_x_{c}"), &mut p.x[a])?;
            get(&format!("particle_v_{c}"), &mut p.v[a])?;
            get(&format!("particle_fluid_force_{c}"), &mut p.fluid_force[a])?;
        }
        p.id.copy_from_slice(&state.ids);
        w.uniform = state.uniform;
        self.fluid.set_layout(if state.swapped {
            Layout::Swapped
        } else {
            Layout::Natural
        });
        self.fluid.set_time(state.time);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::cases::setup::{build_system, initial_positions};
    use crate::cases::{derive, CaseInputs};
    use crate::fluid::FastKernel;

    /// A run saved after 7 steps and restored into a fresh system continues bit for bit.
    #[test]
    fn restored_state_continues_bit_for_bit() {
        let inputs = CaseInputs {
            l_over_dp: 48.0,
            phi: 0.02,
            steps_per_stokes: 50.0,
            ..CaseInputs::paper_base()
        };
        let case = derive(&inputs).unwrap();
        let positions = initial_positions(&inputs, &case);
        let kernel = FastKernel::default();
        let mut a = build_system(&inputs, &case, &positions);
        for _ in 0..7 {
            a.step(&kernel).unwrap();
        }
        let saved = a.save_state();
        let mut b = build_system(&inputs, &case, &positions);
        b.restore_state(&saved).unwrap();
        assert_eq!(b.save_state(), saved);
        for _ in 0..9 {
            a.step(&kernel).unwrap();
            b.step(&kernel).unwrap();
        }
        assert_eq!(a.state_hash(), b.state_hash());
        assert_eq!(a.save_state(), b.save_state());
    }
}
