//! The baked controller as a server on semihosting stdin/stdout (see
//! `ncap_firmware::protocol`): the host sends joint angles, the firmware
//! replies with actions. Used by the parity test and `ncap hil`.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use ncap_firmware::{baked_controller, hostio};

#[entry]
fn main() -> ! {
    hostio::run_server(baked_controller(), None)
}
