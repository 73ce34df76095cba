//! # ncap-core — the NCAP swimmer controller, for microcontrollers
//!
//! A neural controller wired like the *C. elegans* locomotion circuit
//! ("Neural Circuit Architectural Priors for Embodied Control", §3.3), for a
//! swimmer with `N` joints: proprioceptive B-neurons, a head oscillator,
//! muscles with ipsilateral excitation and contralateral inhibition, and
//! optional turn and speed command inputs.
//!
//! ## The contract
//! * **Fixed size.** A [`Controller<CAP>`] holds every weight, state and unit
//!   activity for up to `CAP` modules inline; its size is known at compile
//!   time. The module count `N` (`1 ≤ N ≤ CAP`) is chosen at run time and can
//!   change on a live controller ([`Controller::set_modules`]) to transfer to
//!   a longer or shorter body.
//! * **No heap.** `#![no_std]`, no `alloc`: it links into bare-metal firmware.
//! * **No panics.** Every fallible call returns [`Error`] (small and `Copy`)
//!   and leaves its receiver unchanged. Any joint angle — NaN and infinities
//!   included — gives finite actions in `[-1, 1]`; non-finite weights and
//!   out-of-range commands are rejected when set.
//! * **Same bits everywhere.** Only IEEE `+ − × ÷` and comparisons in the
//!   step (the optional sine oscillator included), so host and Cortex-M
//!   produce identical actions.
//!
//! ## Example
//! ```
//! use ncap_core::Controller;
//!
//! // Capacity 16 modules, the standard 5-joint swimmer, the paper's 4 initial weights.
//! let mut ncap = Controller::<16>::swim(5)?;
//! let joint_angles = [0.1, -0.2, 0.0, 0.3, f32::NAN];
//! let mut actions = [0.0; 5];
//! ncap.step(&joint_angles, &mut actions)?;
//! assert!(actions.iter().all(|a| a.is_finite() && a.abs() <= 1.0));
//! assert_eq!(actions[0], 1.0); // head muscle follows the oscillator at t = 0
//!
//! // Transfer to a 9-joint body: same weights, more modules.
//! ncap.set_modules(9)?;
//! let mut longer = [0.0; 9];
//! ncap.step(&[0.0; 9], &mut longer)?;
//! # Ok::<(), ncap_core::Error>(())
//! ```
//!
//! ## Modules
//! * [`synapse`] — activation `f` and sign constraints `c⁺`, `c⁻`.
//! * [`oscillator`] — anti-phase square (or sine) waves from the step counter.
//! * [`observation`] — joint-angle normalisation and dorsal/ventral split.
//! * [`weights`] — layouts (shared/unshared), signs, initialisation, flat view.
//! * [`controller`] — the step.
//! * [`activity`] — every unit's activity after a step.
//! * [`embedding`] — Appendix B: the same circuit as a sparse MLP.
//! * [`rng`] — the seeded generator behind random initialisation.
//! * [`steering`] — a steering law from the target's position to the turn
//!   and speed commands (target reaching): the bearing, measured without
//!   trigonometry, and the distance along the body; three trainable
//!   parameters; commands in `[0, 1]` for any input.
//! * [`names`] — the one spelling of every switch (`shared`, `square`, …),
//!   for files and command lines.
//!
//! ## Features
//! * `defmt` — derive `defmt::Format` for errors and configuration types.
//! * `serde` — serialise the configuration enums by their [`Named`] names
//!   (no `alloc` needed).
#![cfg_attr(not(test), no_std)]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod activity;
pub mod commands;
pub mod controller;
pub mod embedding;
pub mod error;
pub mod names;
pub mod observation;
pub mod oscillator;
pub mod rng;
pub mod steering;
pub mod synapse;
pub mod weights;

pub use activity::{Activity, ModuleActivity};
pub use commands::Commands;
pub use controller::Controller;
pub use embedding::{MlpEmbedding, SwimMlp5};
pub use error::{CommandInput, Error};
pub use names::{Named, UnknownName};
pub use oscillator::{Oscillator, Waveform};
pub use steering::Steering;
pub use synapse::Sign;
pub use weights::{Architecture, Init, ParamInfo, Sharing, Side, SignConstraint, Synapse, Weights};
