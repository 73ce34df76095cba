//! The firmware's line protocol (`firmware-example/src/protocol.rs`),
//! built for the host: any sequence of request lines gets a non-empty
//! reply to each, never a panic, and a request answered `ERR …` changes
//! nothing in the controller.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../../firmware-example/src/protocol.rs"]
mod protocol;
#[path = "../../firmware-example/src/text.rs"]
#[allow(dead_code)]
mod text;
#[path = "../../firmware-example/src/weights.rs"]
#[allow(dead_code, missing_docs)]
mod weights;

/// As the firmware's `Controller`: the baked weights' capacity.
type Controller = ncap_core::Controller<{ weights::CAPACITY }>;

fuzz_target!(|data: &[u8]| {
    let mut c: Controller = ncap_core::Controller::new(weights::WEIGHTS, weights::OSCILLATOR);
    // The swim weights have no turn or speed input: `G` lines parse, then
    // are refused by the controller, and must change nothing.
    let law = Some(&ncap_core::Steering::FIXED);
    for line in data.split(|&b| b == b'\n') {
        let before = c;
        let mut reply = text::Text::<{ protocol::REPLY }>::new();
        if protocol::handle(&mut c, law, line, &mut reply).is_none() {
            return; // Q
        }
        let r = reply.as_bytes();
        assert!(!r.is_empty(), "no reply to {line:?}");
        if r.starts_with(b"ERR") {
            assert!(
                c == before,
                "{line:?} was refused but changed the controller"
            );
        }
    }
});
