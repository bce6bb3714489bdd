//! The Lagrangian particles of Sec. II.B: storage and placement, the closures of Table I, and
//! the integration of Newton's equations (Eqs. 15–16).

pub mod closures;
pub mod lane_math;
pub mod lanes;
pub mod motion;
pub mod store;

pub use closures::{ClosureOptions, SpherePhysics};
pub use motion::{FluidSample, Integrator, ParticleModel};
pub use store::{place, Particles, Placement};
