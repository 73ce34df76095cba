//! An MLP(64, 64) policy alone, for contrast with `size-ncap`.
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m_rt::entry;
use ncap_firmware::mlp;

#[entry]
fn main() -> ! {
    let obs: [f32; mlp::INPUTS] = black_box([0.1; mlp::INPUTS]);
    let mut a = [0.0f32; mlp::OUTPUTS];
    mlp::forward(&obs, &mut a);
    black_box(&a);
    ncap_firmware::hostio::exit(true)
}
