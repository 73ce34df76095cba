//! Files of the reference implementation (PyTorch + Tonic), read here so
//! what it trained can be evaluated, transferred, baked and flashed.
//!
//! [`torch_file`] reads a PyTorch state dict without PyTorch (and without
//! running the code a pickle can name); [`tonic`] finds the reference's
//! actors (NCAP swimmer, MLP baselines) in one and converts them into our
//! weights file.

pub mod tonic;
pub mod torch_file;
