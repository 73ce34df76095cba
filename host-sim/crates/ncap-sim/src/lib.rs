//! # ncap-sim — the swimmer and everything that runs on it
//!
//! The Control Suite swimmer for any joint count and its tasks
//! ([`swimmer`]; a task on a body is a [`swimmer::Scenario`]), the one
//! joint-count type ([`joints`]), the policies
//! ([`policy`]: NCAP from ncap-core, MLPs, the dense circuit), the one
//! episode loop ([`episode`]), evaluation and zero-shot transfer
//! ([`eval`]), recording an episode unit by unit ([`recording`]), a
//! picture of the body as RGB pixels ([`frame`]) and the
//! weights file ([`weights_file`]) and the reference's checkpoints read
//! into it ([`reference`](mod@reference)); with the file, limit and randomness
//! helpers they share ([`atomic`], [`files`], [`limits`], [`parallel`],
//! [`random`]).
//!
//! Above MuJoCo ([`mujoco`], re-exported from `ncap-mujoco`) and
//! ncap-core; below training, the lab and the firmware tools, none of which
//! it knows: it builds and tests without the autodiff library or the
//! plotting one. Within it, data flows swimmer → policy → episode → eval.

#![deny(missing_docs)]

pub use ncap_mujoco as mujoco;

pub mod atomic;
pub mod episode;
pub mod eval;
pub mod files;
pub mod frame;
pub mod joints;
pub mod limits;
pub mod parallel;
pub mod policy;
pub mod random;
pub mod recording;
pub mod reference;
pub mod swimmer;
pub mod weights_file;
