//! # host-sim — the std side of the NCAP swimmer
//!
//! MuJoCo 2.2.2 through our own FFI ([`mujoco`]), the Control Suite swimmer
//! and swim task ([`swimmer`]), policies ([`policy`]), the one episode loop
//! ([`episode`]), evaluation and transfer ([`eval`]), ES, PPO and DDPG training
//! ([`train`]), baking weights into firmware constants ([`bake`]), the
//! firmware in the loop ([`hil`]), grids of runs over seeds with
//! confidence intervals ([`experiment`]), and the `ncap` command ([`cli`]).
//!
//! Data flows one way: ncap-core (the circuit) → [`swimmer`] → [`policy`]
//! → [`episode`] → [`eval`] / [`train`] → [`weights_file`] → [`bake`] →
//! firmware. Nothing outside [`mujoco`] touches a raw pointer.

#![deny(missing_docs)]

pub mod atomic;
pub mod bake;
pub mod board;
pub mod cli;
pub mod curves;
pub mod episode;
pub mod eval;
pub mod experiment;
pub mod files;
pub mod hil;
pub mod joints;
pub mod limits;
pub mod mujoco;
pub mod parallel;
pub mod plot;
pub mod policy;
pub mod random;
pub mod ranks;
pub mod recording;
pub mod render;
pub mod swimmer;
pub mod trace;
pub mod train;
pub mod weights_file;
