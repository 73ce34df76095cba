//! The server of `server.rs` with the navigating controller (ES-trained on
//! the Control Suite's target-reaching task, baked with its steering law
//! into `src/weights_nav.rs`): the host sends `G x y q0 …` (the target in
//! the head frame and the joint angles), the steering law sets the turn and
//! speed commands on the chip, and the firmware replies with actions. Used
//! by `ncap hil --task navigate` and the parity test.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use ncap_firmware::{hostio, nav_controller, weights_nav};

#[entry]
fn main() -> ! {
    hostio::run_server(nav_controller(), Some(&weights_nav::STEERING))
}
