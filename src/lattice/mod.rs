//! The lattice: the 18 FCHC velocities and their weights, the normalised moment basis of
//! Eq. (A14) with its exact inverse, and the analytic expansion of Eq. (12) / (A15).

pub mod equilibrium;
pub mod moments;
pub mod velocities;

pub use moments::{Matrix18, NM};
pub use velocities::{opposite, C, M, M_SUM, Q};
