//! `cargo run --release`: the baked NCAP controller on a Cortex-M under
//! QEMU (the M4F by default; any board: `scripts/firmware.sh BOARD run`).
//! Steps the controller, changes the module count at run time
//! (5 → 8 → 3 joints), exercises the turn and speed inputs, and reports the
//! stack used; exits with status 0 if every check held.
#![no_std]
#![no_main]

use cortex_m_rt::entry;
use ncap_core::{Architecture, Controller, Oscillator, Weights};
use ncap_firmware::hostio::{exit, HostOut};
use ncap_firmware::text::Text;
use ncap_firmware::{baked_controller, stack, weights};

type Line = Text<200>;

fn actions_line(label: &str, a: &[f32]) -> Line {
    let mut t = Line::new();
    t.str(label);
    for v in a {
        t.str(" ").fixed3(*v);
    }
    t.newline();
    t
}

/// A bending wave travelling head to tail, in radians.
fn wave(t: u32, j: usize) -> f32 {
    0.6 * libm::sinf(t as f32 * 0.105 - j as f32 * 0.9)
}

#[entry]
fn main() -> ! {
    let mut out = HostOut::open();
    let mut ok = true;
    out.write(
        concat!(
            "ncap-firmware: NCAP on board ",
            env!("NCAP_BOARD"),
            " (scripts/boards.tsv), weights baked by ncap bake\n"
        )
        .as_bytes(),
    );
    #[cfg(feature = "defmt")]
    defmt::println!(
        "ncap-firmware: {} joints baked, capacity {}",
        weights::JOINTS,
        weights::CAPACITY
    );
    let mut line = Line::new();
    line.str("baked: joints ")
        .u32(weights::JOINTS as u32)
        .str(", capacity ")
        .u32(weights::CAPACITY as u32)
        .str(", effective");
    for w in weights::EFFECTIVE {
        line.str(" ").fixed3(w);
    }
    out.write(line.newline().as_bytes());

    // 1. The trained body: 5 joints, one oscillator period.
    let mut ncap = baked_controller();
    let mut a = [0.0f32; weights::CAPACITY];
    for t in 0..60u32 {
        let q: [f32; 5] = core::array::from_fn(|j| wave(t, j));
        if ncap.step(&q, &mut a[..5]).is_err() {
            ok = false;
        }
        if t % 15 == 0 {
            out.write(actions_line("N=5 step", &a[..5]).as_bytes());
        }
    }
    ok &= a[..5].iter().all(|x| x.is_finite() && x.abs() <= 1.0);

    // 2. Transfer at run time: 8 joints, then 3, same weights.
    for n in [8usize, 3] {
        ok &= ncap.set_modules(n).is_ok();
        ncap.reset();
        let q: [f32; weights::CAPACITY] = core::array::from_fn(|j| wave(7, j));
        let (Some(q), Some(act)) = (q.get(..n), a.get_mut(..n)) else {
            exit(false)
        };
        ok &= ncap.step(q, act).is_ok();
        let mut label = Line::new();
        label.str("N=").u32(n as u32).str(" step");
        let s = core::str::from_utf8(label.as_bytes()).unwrap_or("N=? step");
        out.write(actions_line(s, act).as_bytes());
    }
    // Out-of-range module counts are refused and change nothing.
    ok &= ncap.set_modules(weights::CAPACITY + 1).is_err() && ncap.modules() == 3;
    ok &= ncap.set_modules(0).is_err();
    // Non-finite joint angles still give finite actions.
    ok &= ncap
        .step(&[f32::NAN, f32::INFINITY, f32::NEG_INFINITY], &mut a[..3])
        .is_ok();
    ok &= a[..3].iter().all(|x| x.is_finite());

    // 3. Turn and speed inputs (a swim controller has them switched off, so
    //    use the baked shared values plus w_turn = 1, w_speed = -1).
    let arch = Architecture {
        turn: true,
        speed: true,
        ..weights::ARCHITECTURE
    };
    let e = weights::EFFECTIVE;
    let values = [e[0], e[1], e[2], e[3], 1.0, -1.0];
    match Weights::<{ weights::CAPACITY }>::from_effective(arch, 5, &values) {
        Ok(w) => {
            let mut steer = Controller::new(w, Oscillator::SWIM);
            let q = [0.0f32; 5];
            // Ventral phase of the oscillator (t >= 30) with a right turn:
            // the dorsal head B-neuron is driven by r alone.
            for _ in 0..30 {
                ok &= steer.step(&q, &mut a[..5]).is_ok();
            }
            ok &= steer.set_turn(1.0, 0.0).is_ok();
            ok &= steer.step(&q, &mut a[..5]).is_ok();
            out.write(actions_line("turn r=1  ", &a[..5]).as_bytes());
            ok &= steer.set_speed(0.0).is_ok();
            ok &= steer.step(&q, &mut a[..5]).is_ok();
            out.write(actions_line("speed s=0 ", &a[..5]).as_bytes());
            // s = 0 silences every B-neuron: the body stops.
            ok &= a[..5].iter().all(|x| *x == 0.0);
            ok &= steer.set_speed(f32::NAN).is_err();
            // The steering law: a target 1 m to the right, 3 m ahead (a
            // quarter of a quarter turn) gives half a right turn at full
            // speed; a failed sensor (NaN) stops.
            let law = ncap_core::Steering::FIXED;
            let c = steer.steer(&law, [-1.0, -3.0]);
            ok &= c.is_ok_and(|c| (c.turn_right, c.turn_left, c.speed) == (0.5, 0.0, 1.0));
            ok &= steer.step(&q, &mut a[..5]).is_ok();
            out.write(actions_line("steer r=.5", &a[..5]).as_bytes());
            let c = steer.steer(&law, [f32::NAN, f32::NAN]);
            ok &= c.is_ok_and(|c| c.speed == 0.0 && c.turn_right == 0.0 && c.turn_left == 0.0);
        }
        Err(_) => ok = false,
    }

    let mut t = Line::new();
    t.str("stack high-water mark: ")
        .u32(stack::high_water_mark() as u32)
        .str(" bytes\n");
    out.write(t.as_bytes());
    out.write(if ok {
        b"all checks passed\n"
    } else {
        b"CHECK FAILED\n"
    });
    #[cfg(feature = "defmt")]
    defmt::println!("checks passed: {=bool}", ok);
    exit(ok)
}
