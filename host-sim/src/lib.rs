//! # host-sim — the std side of the NCAP swimmer
//!
//! One crate that names the host crates' modules as the `ncap` command and
//! the tests use them, and the command itself ([`cli`]). The crates, in
//! their layers (each depends only on those below it; `cargo tree` shows
//! it):
//!
//! | crate | modules here |
//! |---|---|
//! | `ncap-lab` | [`experiment`], [`curves`], [`plot`], [`render`], [`trace`] |
//! | `ncap-hil` | [`board`], [`bake`], [`hil`] |
//! | `ncap-train` | [`train`], [`ranks`] |
//! | `ncap-sim` | [`swimmer`], [`joints`], [`policy`], [`episode`], [`eval`], [`recording`], [`weights_file`], [`reference`](mod@reference), [`atomic`], [`files`], [`limits`], [`parallel`], [`random`] |
//! | `ncap-mujoco` | [`mujoco`] |
//!
//! Data flows one way: ncap-core (the circuit) → [`swimmer`] → [`policy`]
//! → [`episode`] → [`eval`] / [`train`] → [`weights_file`] → [`bake`] →
//! firmware. Nothing outside [`mujoco`] touches a raw pointer.

#![deny(missing_docs)]

pub use ncap_hil::{bake, board, hil};
pub use ncap_lab::{curves, experiment, plot, render, trace};
pub use ncap_sim::{
    atomic, episode, eval, files, joints, limits, mujoco, parallel, policy, random, recording,
    reference, swimmer, weights_file,
};
pub use ncap_train as train;
pub use ncap_train::ranks;

pub mod cli;
pub mod commands;
