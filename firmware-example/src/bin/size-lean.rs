//! The controller alone through its lean step (`step_lean`, no activity
//! record), as a firmware that only needs actions would link it. Compare
//! with `size-empty` and `size-ncap`.
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m_rt::entry;

#[entry]
fn main() -> ! {
    let mut c = ncap_firmware::baked_controller();
    let mut a = [0.0f32; 8];
    let q: [f32; 8] = black_box([0.1; 8]);
    let mut ok = c.step_lean(&q[..5], &mut a[..5]).is_ok();
    ok &= c.set_modules(black_box(8)).is_ok();
    ok &= c.step_lean(&q, &mut a).is_ok();
    black_box(&a);
    ncap_firmware::hostio::exit(ok)
}
