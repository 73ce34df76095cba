//! The baked controller as a server on semihosting stdin/stdout (see
//! `ncap_firmware::protocol`): the host sends joint angles, the firmware
//! replies with actions. Used by the parity test and `ncap hil`.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use ncap_firmware::baked_controller;
use ncap_firmware::hostio::{self, exit, HostIn, HostOut};

#[entry]
fn main() -> ! {
    let mut out = HostOut::open();
    let Some(mut input) = HostIn::open() else {
        out.write(b"ERR no host input\n");
        exit(false)
    };
    let mut ncap = baked_controller();
    out.write(b"READY\n");
    let clean = hostio::serve(&mut ncap, None, &mut input, &mut out);
    exit(clean)
}
