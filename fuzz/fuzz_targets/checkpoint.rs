//! Checkpoint text of each trainer: the checksum, format and field checks
//! must return errors, never panic, abort or allocate without bound.
#![no_main]

use std::path::Path;

use host_sim::train::rl::{ddpg, ppo};
use host_sim::train::run::parse_checkpoint;
use host_sim::train::{es, Checkpoint};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let path = Path::new("fuzz/checkpoint.json");
    if let Ok(c) = parse_checkpoint(text, path, es::CHECKPOINT_FORMAT, |c: &Checkpoint| {
        &c.format
    }) {
        let _ = c.config.validate();
    }
    if let Ok(c) = parse_checkpoint(
        text,
        path,
        ppo::CHECKPOINT_FORMAT,
        |c: &ppo::PpoCheckpoint| &c.format,
    ) {
        let _ = c.config.validate();
    }
    if let Ok(c) = parse_checkpoint(
        text,
        path,
        ddpg::CHECKPOINT_FORMAT,
        |c: &ddpg::DdpgCheckpoint| &c.format,
    ) {
        let _ = c.config.validate();
    }
});
