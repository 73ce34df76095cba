//! `--config` JSON for each trainer and experiment files: parsing and
//! validation must return errors, never panic, abort or allocate without
//! bound; a configuration that validates must give its parameter count.
#![no_main]

use host_sim::experiment::Experiment;
use host_sim::train::config::overlay;
use host_sim::train::rl::{DdpgConfig, PpoConfig};
use host_sim::train::EsConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(value) = serde_json::from_str::<serde_json::Value>(text) {
        let es_base = serde_json::to_value(EsConfig::default()).unwrap();
        if let Ok(c) = overlay::<EsConfig>(es_base, value.clone()) {
            if c.validate().is_ok() {
                let _ = c.param_count();
            }
        }
        let ppo_base = serde_json::to_value(PpoConfig::default()).unwrap();
        if let Ok(c) = overlay::<PpoConfig>(ppo_base, value.clone()) {
            let _ = c.validate();
        }
        let ddpg_base = serde_json::to_value(DdpgConfig::default()).unwrap();
        if let Ok(c) = overlay::<DdpgConfig>(ddpg_base, value) {
            let _ = c.validate();
        }
    }
    let _ = Experiment::parse(text, "fuzz.json");
});
