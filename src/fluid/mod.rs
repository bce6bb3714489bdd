//! The fluid scheme of Sec. II.A and Appendix A: grid and fields, the collision in moment
//! space, propagation with periodic images and bounce-back walls, and the kernels that run it.

pub mod collision;
pub mod diagnostics;
pub mod fast;
pub mod fields;
pub mod forcing;
pub mod grid;
pub mod kernel;
pub mod layout;
pub mod parallel;
pub mod propagation;
pub mod reference;
pub mod simd;
pub mod state;

pub use collision::{GhostRelaxation, NodeValues, SchemeParams};
pub use fast::FastKernel;
pub use fields::{Populations, ScalarField, VectorField};
pub use forcing::Forcing;
pub use grid::Grid;
pub use kernel::{kernel_by_name, FluidKernel, KERNEL_NAMES};
pub use reference::ReferenceKernel;
pub use state::{FluidLattice, YBoundary};
