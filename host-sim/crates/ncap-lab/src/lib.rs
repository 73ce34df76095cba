//! # ncap-lab — experiments, figures and the paper's claims
//!
//! Grids of training runs over seeds with bootstrap intervals, their
//! reports and the claims checked against them ([`experiment`]); learning
//! curves from run directories ([`curves`]); plots with an embedded font
//! ([`plot`]); renders ([`render`]) and unit-activity traces ([`trace`]).
//!
//! The top library layer: it reads what `ncap-sim` and `ncap-train`
//! produce, and nothing below it depends on it.

#![deny(missing_docs)]

// The layers below, as this crate's code names them.
use ncap_sim::{atomic, episode, eval, files, joints, policy, recording, swimmer, weights_file};
use ncap_train as train;
use ncap_train::ranks;

pub mod curves;
pub mod experiment;
pub mod plot;
pub mod render;
pub mod trace;
