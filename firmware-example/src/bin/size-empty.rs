//! Size baseline: the same runtime, semihosting exit and panic handler as
//! `size-ncap`, without the controller. `arm-none-eabi-size` of
//! `size-ncap` minus this one is the controller's own cost.
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m_rt::entry;

#[entry]
fn main() -> ! {
    let q: [f32; 5] = black_box([0.0; 5]);
    let a = black_box(q);
    ncap_firmware::hostio::exit(a[0] == 0.0)
}
