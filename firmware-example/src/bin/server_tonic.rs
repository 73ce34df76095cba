//! The server of `server.rs` with the reference's PyTorch circuit, read
//! from a Tonic checkpoint by `ncap import tonic`
//! (`results/runs/tonic-import/`, baked into `src/weights_tonic.rs`): the
//! same protocol, so `ncap hil --firmware` runs it against ncap-core on the
//! host. Shows that a controller trained with the reference's code reaches
//! the chip unchanged.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use ncap_firmware::{hostio, tonic_controller};

#[entry]
fn main() -> ! {
    hostio::run_server(tonic_controller(), None)
}
