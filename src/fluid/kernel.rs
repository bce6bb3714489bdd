//! The interface every fluid kernel implements, and the registry of kernels by name.

use super::forcing::Forcing;
use super::reference::ReferenceKernel;
use super::state::FluidLattice;
use thiserror::Error;

/// One time step of the scheme of Appendix A (scheme note §4).
///
/// Contract: on entry the lattice holds the arriving populations `N⁻(x, t)`; on return it holds
/// `N⁻(x, t+1)`, its `rho`/`u` fields hold the node values of time `t` used in the collision,
/// and its time has advanced by one. Every kernel must give the same numbers as the reference
/// kernel to round-off.
pub trait FluidKernel: Send + Sync {
    /// Name used on the command line and in verification reports.
    fn name(&self) -> &'static str;

    /// Advances the fluid by one time step under the given per-node inputs.
    fn step(&self, lattice: &mut FluidLattice, forcing: &Forcing);

    /// Whether a coupled step run with this kernel takes the fast particle path (sorted,
    /// packed, multi-threaded) instead of the explicit reference loop.
    fn fast_coupling(&self) -> bool {
        false
    }
}

/// Names of the kernels this build provides.
pub const KERNEL_NAMES: &[&str] = &["reference", "fast"];

/// A kernel name that this build does not provide.
#[derive(Debug, Error)]
#[error("unknown fluid kernel '{name}'; available: {}", KERNEL_NAMES.join(", "))]
pub struct UnknownKernel {
    /// The name that was asked for.
    pub name: String,
}

/// The kernel called `name`.
pub fn kernel_by_name(name: &str) -> Result<Box<dyn FluidKernel>, UnknownKernel> {
    match name {
        "reference" => Ok(Box::new(ReferenceKernel::new())),
        "fast" => Ok(Box::new(super::fast::FastKernel::new())),
        _ => Err(UnknownKernel {
            name: name.to_string(),
        }),
    }
}
