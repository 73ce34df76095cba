//! `--config` JSON for each trainer and experiment files: parsing and
//! validation must return errors, never panic, abort or allocate without
//! bound; a configuration that validates must give its parameter count.
#![no_main]

use host_sim::experiment::Experiment;
use host_sim::train::config::layered;
use host_sim::train::rl::{DdpgConfig, PpoConfig};
use host_sim::train::EsConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(value) = serde_json::from_str::<serde_json::Value>(text) {
        // The one layering `ncap train --config` and the grids use.
        if let Ok(c) = layered::<EsConfig>(&[&value]) {
            if c.validate().is_ok() {
                let _ = c.param_count();
            }
        }
        if let Ok(c) = layered::<PpoConfig>(&[&value]) {
            let _ = c.validate();
        }
        if let Ok(c) = layered::<DdpgConfig>(&[&value]) {
            let _ = c.validate();
        }
    }
    let _ = Experiment::parse(text, "fuzz.json");
});
