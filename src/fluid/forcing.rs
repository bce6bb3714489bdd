//! Per-node inputs of the collision: the body-force density `f` and the mass source `f^φ`.

use super::fields::{ScalarField, VectorField};

/// What the fluid receives from outside at every node during one collision (Eq. 10):
/// `Σ_i Ω_i = f^φ` and `Σ_i c_i Ω_i = f + u f^φ`.
///
/// The force density is `force[idx] + uniform_force`; a missing field counts as zero.
#[derive(Clone, Copy, Debug, Default)]
pub struct Forcing<'a> {
    /// Body-force density field `f` (e.g. the particle back-coupling `−F_p/(φ_l V_l)`).
    pub force: Option<&'a VectorField>,
    /// A force density added at every node (e.g. the compensating body force of Sec. III).
    pub uniform_force: [f64; 3],
    /// Mass source `f^φ` of Eq. (7).
    pub mass_source: Option<&'a ScalarField>,
}

impl<'a> Forcing<'a> {
    /// No force and no mass source.
    pub fn none() -> Self {
        Self::default()
    }

    /// Only a uniform force density.
    pub fn uniform(force: [f64; 3]) -> Self {
        Self {
            uniform_force: force,
            ..Self::default()
        }
    }

    /// Force density `f` at allocated index `idx`.
    #[inline]
    pub fn force_at(&self, idx: usize) -> [f64; 3] {
        let mut f = self.uniform_force;
        if let Some(field) = self.force {
            for (a, fa) in f.iter_mut().enumerate() {
                *fa += field.comp[a][idx];
            }
        }
        f
    }

    /// Mass source `f^φ` at allocated index `idx`.
    #[inline]
    pub fn mass_source_at(&self, idx: usize) -> f64 {
        self.mass_source.map_or(0.0, |s| s.data[idx])
    }
}
