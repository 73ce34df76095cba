//! # ncap-hil — the firmware side, from the host
//!
//! The boards we run on and their QEMU machines ([`board`]), baking a
//! weights file into the firmware's const arrays ([`bake`]), and the
//! firmware in the loop: MuJoCo here, every action from the firmware in
//! QEMU over a line protocol ([`hil`]).
//!
//! Above `ncap-sim` (policies, episodes, the weights file); it needs
//! neither training nor the lab.

#![deny(missing_docs)]

// The simulation layer's modules, as this crate's code names them.
use ncap_sim::{atomic, episode, policy, recording, swimmer, weights_file};

pub mod bake;
pub mod board;
pub mod hil;
