//! The server of `server.rs` with the controller PPO trained (the paper's
//! budget, `results/runs/ppo-ncap-n5/`, baked into `src/weights_ppo.rs`):
//! the same protocol, so the parity test and `ncap hil --firmware` run it
//! against ncap-core on the host. Shows that any trainer's NCAP weights
//! bake into firmware unchanged.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use ncap_firmware::{hostio, ppo_controller};

#[entry]
fn main() -> ! {
    hostio::run_server(ppo_controller(), None)
}
