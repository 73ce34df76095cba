//! What the training benchmarks share: flags and the bare-physics baseline.

use std::time::Instant;

use host_sim::mujoco::{Data, Model};
use host_sim::swimmer::{EPISODE_STEPS, PHYSICS_STEPS_PER_CONTROL};

/// `--name N` from the command line, or `default`.
pub fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// Bare loop: control steps per second on this thread (15 `mj_step`s
/// each), with swimming-like controls.
pub fn bare(model: &std::sync::Arc<Model>, control_steps: usize) -> f64 {
    let mut d = Data::new(model).expect("data");
    let t = Instant::now();
    for k in 0..control_steps {
        if k % EPISODE_STEPS == 0 {
            d.reset().expect("reset");
        }
        // A travelling wave like NCAP's, so joint limits are hit as often.
        let phase = k as f64 * 0.105;
        for (j, c) in d.ctrl_mut().iter_mut().enumerate() {
            *c = (phase - j as f64 * 0.9).sin();
        }
        for _ in 0..PHYSICS_STEPS_PER_CONTROL {
            d.step().expect("step");
        }
    }
    control_steps as f64 / t.elapsed().as_secs_f64()
}

/// The median of a non-empty sample.
pub fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}
