//! Cost probes for `scripts/mcu-cost.sh`: controller steps at N = 5, 13 and
//! the full capacity, and an MLP(64, 64) forward pass, each inside
//! instruction-counting windows (see `ncap_firmware::probe`), in this order:
//!
//! 1. 8 empty windows (the probe's own overhead),
//! 2. for N in [5, 13, CAPACITY]: 120 windows of one controller step each,
//! 3. the same for the lean step (`step_lean`, no activity record),
//! 4. 8 windows of one MLP(64, 64) forward pass.
//!
//! Inputs come through `black_box` so nothing is computed at compile time.
#![no_std]
#![no_main]

use core::hint::black_box;
use cortex_m_rt::entry;
use ncap_firmware::hostio::{exit, HostOut};
use ncap_firmware::probe::measure;
use ncap_firmware::text::Text;
use ncap_firmware::{baked_controller, mlp, stack, weights};

#[entry]
fn main() -> ! {
    let mut out = HostOut::open();
    for _ in 0..8 {
        measure(|| black_box(()));
    }
    let mut ok = true;
    let mut a = [0.0f32; weights::CAPACITY];
    let sizes = [5usize, 13, weights::CAPACITY];
    for (lean, n) in sizes
        .map(|n| (false, n))
        .into_iter()
        .chain(sizes.map(|n| (true, n)))
    {
        let mut c = baked_controller();
        ok &= c.set_modules(n).is_ok();
        for t in 0..120u32 {
            let q: [f32; weights::CAPACITY] =
                core::array::from_fn(|j| black_box(0.5 * libm::sinf(t as f32 * 0.1 - j as f32)));
            let (Some(q), Some(act)) = (q.get(..n), a.get_mut(..n)) else {
                exit(false)
            };
            ok &= if lean {
                measure(|| c.step_lean(black_box(q), act))
            } else {
                measure(|| c.step(black_box(q), act))
            }
            .is_ok();
            black_box(&act);
        }
    }
    let obs: [f32; mlp::INPUTS] = core::array::from_fn(|i| black_box(i as f32 * 0.01));
    let mut act = [0.0f32; mlp::OUTPUTS];
    for _ in 0..8 {
        measure(|| mlp::forward(black_box(&obs), &mut act));
        black_box(&act);
    }
    let mut t = Text::<120>::new();
    t.str("controller RAM ")
        .u32(core::mem::size_of::<ncap_firmware::Controller>() as u32)
        .str(" bytes, stack high-water mark ")
        .u32(stack::high_water_mark() as u32)
        .str(" bytes\n");
    out.write(t.as_bytes());
    exit(ok)
}
