//! PyTorch checkpoints (`ncap import tonic`): the zip archive, the pickle
//! machine and the Tonic mapping must return errors, never panic, abort or
//! allocate without bound.
#![no_main]

use host_sim::reference::tonic::{self, ImportOptions};
use host_sim::reference::torch_file::{self, StateDict};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(dict) = StateDict::from_bytes(data) {
        let _ = tonic::convert(&dict, "fuzz.pt", ImportOptions::default());
    }
    let _ = torch_file::check_pickle(data);
});
