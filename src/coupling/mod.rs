//! Coupling of fluid and particles (Sec. II.B, Eqs. 7, 10, 17–18): the trilinear mapping, the
//! grid operators the closures need, the volume fraction and mass source, the self-interaction
//! correction, and the coupled time step.

mod coupled_step;
pub mod decomposition;
pub mod fast_particles;
pub mod filtered_vorticity;
pub mod fingerprint;
pub mod grid_ops;
mod halo_planes;
pub mod mapping;
#[cfg(feature = "mpi")]
pub mod mpi_ranks;
pub mod saved_state;
pub mod self_interaction;
pub mod slab_spreading;
pub mod step_passes;
pub mod system;
pub mod thread_ranks;
pub mod volume_fraction;

pub use self_interaction::SelfInteraction;
pub use system::{
    Compensation, CoupledSystem, CouplingError, CouplingOptions, PhaseTimes, StepBudget,
};
