//! Running cases and writing their results: run folders ([`run`]), atomic writes
//! ([`atomic`]), checkpoints ([`checkpoint`]), VTK output for ParaView ([`vtk`]), plots
//! ([`plots`]) and progress reporting ([`progress`]).

pub mod atomic;
pub mod campaign;
pub mod checkpoint;
pub mod cluster;
pub mod plots;
pub mod progress;
pub mod ranks;
pub mod run;
pub mod trajectories;
pub mod vtk;

pub use run::{run_case, RunError, RunOptions, RunOutcome, RunSummary};
