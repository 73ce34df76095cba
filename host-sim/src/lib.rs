//! # host-sim — the std side of the NCAP swimmer
//!
//! MuJoCo 2.2.2 through our own FFI ([`mujoco`]), the Control Suite swimmer
//! and swim task ([`swimmer`]), policies ([`policy`]), the one episode loop
//! ([`episode`]) and the `ncap` command built on them.
//!
//! Data flows one way: ncap-core (the circuit) → [`swimmer`] → [`policy`]
//! → [`episode`] → evaluation, transfer, tracing and rendering.

#![deny(missing_docs)]

pub mod atomic;
pub mod bake;
pub mod cli;
pub mod episode;
pub mod eval;
pub mod hil;
pub mod mujoco;
pub mod parallel;
pub mod plot;
pub mod policy;
pub mod random;
pub mod recording;
pub mod render;
pub mod swimmer;
pub mod trace;
pub mod train;
pub mod weights_file;
