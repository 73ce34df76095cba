//! Host benchmark of one controller step: `cargo bench -p ncap-core --bench step`.
//!
//! Prints the median ns per step over repeated batches for N = 5, 13 and the
//! full capacity (32), and, measured in the same run, the same N = 5 function
//! computed as the dense (12, 10, 10) MLP of Appendix B — the baseline a
//! generic MLP runtime would pay. Ratios, not absolute times, are what carry
//! over between runs on a shared machine.

use ncap_core::{Controller, SwimMlp5, Weights};
use std::hint::black_box;
use std::time::Instant;

const CAP: usize = 32;
const BATCH: usize = 20_000;
const REPEATS: usize = 31;

/// Median ns per call of `f` over `REPEATS` batches of `BATCH` calls.
fn median_ns(mut f: impl FnMut(usize)) -> f64 {
    for i in 0..BATCH {
        f(i); // warm-up
    }
    let mut samples: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let t = Instant::now();
            for i in 0..BATCH {
                f(i);
            }
            t.elapsed().as_nanos() as f64 / BATCH as f64
        })
        .collect();
    samples.sort_by(f64::total_cmp);
    samples[REPEATS / 2]
}

/// A deterministic table of joint angles in about ±1.2 rad.
fn angle_table(n: usize) -> Vec<f32> {
    (0..1024 * n)
        .map(|k| ((k as f32) * 0.618_034).sin() * 1.2)
        .collect()
}

fn bench_controller(n: usize) -> f64 {
    let mut c = Controller::<CAP>::swim(n).expect("n within capacity");
    let table = angle_table(n);
    let mut actions = vec![0.0f32; n];
    median_ns(|i| {
        let q = &table[(i % 1024) * n..(i % 1024 + 1) * n];
        c.step(black_box(q), &mut actions).expect("lengths match");
        black_box(&actions);
    })
}

fn main() {
    println!("ncap-core step benchmark (median of {REPEATS} batches of {BATCH} steps)");
    println!("{:<28} {:>10}", "case", "ns/step");
    let mut results = Vec::new();
    for n in [5, 13, CAP] {
        let ns = bench_controller(n);
        println!("{:<28} {:>10.1}", format!("controller N = {n}"), ns);
        results.push((n, ns));
    }

    let w = Weights::<CAP>::swim(5).expect("5 <= CAP");
    let mlp = SwimMlp5::from_weights(&w).expect("swim weights at N = 5");
    let table = angle_table(5);
    let mlp_ns = median_ns(|i| {
        let q = &table[(i % 1024) * 5..(i % 1024 + 1) * 5];
        let od = if i % 60 < 30 { 1.0 } else { 0.0 };
        let input = [q[0], q[1], q[2], q[3], q[4], od, 1.0 - od];
        black_box(mlp.forward(black_box(&input)));
    });
    println!("{:<28} {:>10.1}", "dense MLP(12,10,10), N = 5", mlp_ns);
    let n5 = results[0].1;
    println!("ratio dense MLP / controller at N = 5: {:.2}x", mlp_ns / n5);
    for &(n, ns) in &results[1..] {
        println!(
            "ns per module: N = {n}: {:.2} (N = 5: {:.2})",
            ns / n as f64,
            n5 / 5.0
        );
    }
}
