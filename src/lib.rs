//! # sedlbm
//!
//! A verification-first reference implementation of the Euler–Lagrange lattice-Boltzmann
//! method of Sungkorn & Derksen (Phys. Fluids 24, 123303, 2012) for dilute sedimenting
//! suspensions.
//!
//! Rooms, with imports flowing one way: [`lattice`] (velocities, moment basis) → [`fluid`]
//! (the scheme and its kernels) → [`verification`] (the cases shared by `cargo test` and
//! `sedlbm verify`).

// Index loops mirror the tensor notation of the equations (c_ia, S_ab, ...); keep them.
#![allow(clippy::needless_range_loop)]

pub mod benchmark;
pub mod cases;
pub mod cli;
pub mod coupling;
pub mod fluid;
pub mod io;
pub mod lattice;
pub mod memory;
pub mod particles;
pub mod provenance;
pub mod statistics;
pub mod studies;

#[path = "../verification/cases/mod.rs"]
pub mod verification;
