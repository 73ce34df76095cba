//! A weights file from anywhere: parsing, validation, building the policy
//! it describes and baking it must return errors, never panic, abort or
//! allocate without bound.
#![no_main]

use host_sim::weights_file::WeightsFile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok((file, _policy)) = WeightsFile::parse_loaded(text, "fuzz.json") else {
        return;
    };
    let _ = file.policy();
    let _ = host_sim::bake::bake(&file, "fuzz.json", "ncap bake fuzz.json", 16);
});
