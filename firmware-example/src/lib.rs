//! Firmware support for the NCAP controller on every Cortex-M class (M0 to
//! M55, one source tree; build.rs picks the board's memory): host I/O over
//! semihosting, a line protocol for stepping the controller from the host,
//! and the weights baked by `ncap bake`: the ES-trained controller
//! (`weights`, the default), a PPO-trained one (`weights_ppo`) and an
//! ES-trained navigator with its steering law (`weights_nav`, the Control
//! Suite's target-reaching task), and the reference's PyTorch circuit
//! imported from a Tonic checkpoint (`weights_tonic`, `ncap import tonic`).
//!
//! Everything here is panic-free by construction (no indexing that can fail,
//! no `core::fmt`), so the release build links with `panic-never`: any
//! reachable panic would be a link error.
#![no_std]
#![deny(missing_docs)]

// The panic handler, chosen by feature, for every binary of the crate:
// exactly one, or the link fails with a message far from the cause.
#[cfg(all(feature = "panic-halt", feature = "panic-never"))]
compile_error!("features `panic-halt` and `panic-never` both select a panic handler: choose one");
#[cfg(not(any(feature = "panic-halt", feature = "panic-never")))]
compile_error!("no panic handler: enable `panic-never` (release) or `panic-halt` (debug)");
#[cfg(feature = "panic-halt")]
use panic_halt as _;
#[cfg(feature = "panic-never")]
use panic_never as _;

#[cfg(feature = "defmt")]
mod defmt_logger;
pub mod hostio;
pub mod mlp;
pub mod probe;
pub mod protocol;
pub mod stack;
pub mod text;
#[allow(missing_docs)]
pub mod weights;
#[allow(missing_docs)]
pub mod weights_nav;
#[allow(missing_docs)]
pub mod weights_ppo;
#[allow(missing_docs)]
pub mod weights_tonic;

/// The board this firmware was built for (a name of `scripts/boards.tsv`).
pub const BOARD: &str = env!("NCAP_BOARD");

/// The firmware's controller: the baked weights' capacity.
pub type Controller = ncap_core::Controller<{ weights::CAPACITY }>;

/// The controller with the baked weights and oscillator.
pub fn baked_controller() -> Controller {
    ncap_core::Controller::new(weights::WEIGHTS, weights::OSCILLATOR)
}

/// The navigating controller (`weights_nav`: turn and speed inputs on), at
/// the same capacity; it steps with [`weights_nav::STEERING`] (`G` requests).
pub fn nav_controller() -> Controller {
    ncap_core::Controller::new(weights_nav::WEIGHTS, weights_nav::OSCILLATOR)
}

/// The controller PPO trained (`weights_ppo`), at the same capacity.
pub fn ppo_controller() -> Controller {
    ncap_core::Controller::new(weights_ppo::WEIGHTS, weights_ppo::OSCILLATOR)
}

/// The reference's circuit imported from its Tonic checkpoint
/// (`weights_tonic`), at the same capacity.
pub fn tonic_controller() -> Controller {
    ncap_core::Controller::new(weights_tonic::WEIGHTS, weights_tonic::OSCILLATOR)
}
