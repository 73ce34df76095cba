//! The controller on its own, open loop: one oscillator period of a 5-joint
//! NCAP fed a travelling bending wave, then the same weights on 9 joints.
//! `cargo run -p ncap-core --example swim_demo`

use ncap_core::{Controller, Error};

fn main() -> Result<(), Error> {
    let mut ncap = Controller::<16>::swim(5)?;
    println!("NCAP at its initial weights (4 parameters), N = 5, open loop");
    println!(" step  od ov | actions (joint 0 = head)");
    let mut actions = [0.0f32; 5];
    for t in 0..60u32 {
        // A bending wave travelling head to tail, as a swimming body shows.
        let angles: [f32; 5] =
            core::array::from_fn(|j| 0.6 * ((t as f32) * 0.105 - j as f32 * 0.9).sin());
        ncap.step(&angles, &mut actions)?;
        if t % 6 == 0 {
            let (od, ov) = ncap.activity().oscillator();
            let row: Vec<String> = actions.iter().map(|a| format!("{a:+.2}")).collect();
            println!(" {t:>4}  {od:.0}  {ov:.0} | {}", row.join(" "));
        }
    }
    ncap.set_modules(9)?;
    let mut longer = [0.0f32; 9];
    ncap.step(
        &[0.3, -0.3, 0.3, -0.3, 0.3, -0.3, 0.3, -0.3, 0.3],
        &mut longer,
    )?;
    let row: Vec<String> = longer.iter().map(|a| format!("{a:+.2}")).collect();
    println!("transferred to N = 9 (same weights): {}", row.join(" "));
    println!(
        "controller size: {} bytes for capacity 16",
        core::mem::size_of::<Controller<16>>()
    );
    Ok(())
}
