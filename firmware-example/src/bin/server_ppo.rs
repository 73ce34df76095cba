//! The server of `server.rs` with the controller PPO trained (the paper's
//! budget, `docs/runs/ppo-ncap-n5/`, baked into `src/weights_ppo.rs`):
//! the same protocol, so the parity test and `ncap hil --firmware` run it
//! against ncap-core on the host. Shows that any trainer's NCAP weights
//! bake into firmware unchanged.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use ncap_firmware::hostio::{self, exit, HostIn, HostOut};
use ncap_firmware::ppo_controller;

#[entry]
fn main() -> ! {
    let mut out = HostOut::open();
    let Some(mut input) = HostIn::open() else {
        out.write(b"ERR no host input\n");
        exit(false)
    };
    let mut ncap = ppo_controller();
    out.write(b"READY\n");
    let clean = hostio::serve(&mut ncap, None, &mut input, &mut out);
    exit(clean)
}
