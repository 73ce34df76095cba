//! The baseline the Python benchmark divides by, measured in the same run:
//! MuJoCo alone, a bare loop of `mj_step` on the swimmer model.

use std::time::Instant;

use ncap_sim::mujoco::Data;
use ncap_sim::swimmer::{SwimTask, PHYSICS_STEPS_PER_CONTROL};
use pyo3::prelude::*;

use crate::error::{bad, task as task_error};

/// Control steps per second (each `PHYSICS_STEPS_PER_CONTROL` calls of
/// `mj_step`, nothing else) of `threads` bare loops at once, each
/// `control_steps` long on its own data over one shared model, with the
/// GIL released: the physics rate a swimmer environment can at best reach.
#[pyfunction]
#[pyo3(signature = (joints = 5, control_steps = 20_000, threads = 1))]
pub fn bare_physics_rate(
    py: Python<'_>,
    joints: usize,
    control_steps: usize,
    threads: usize,
) -> PyResult<f64> {
    if threads == 0 || threads > ncap_sim::limits::MAX_THREADS || control_steps == 0 {
        return Err(bad("threads and control_steps must be positive"));
    }
    let body = ncap_sim::joints::Joints::new(joints).map_err(bad)?;
    let model = SwimTask::model(body).map_err(task_error)?;
    let data = (0..threads)
        .map(|_| Data::new(&model).map_err(|e| bad(e.to_string())))
        .collect::<PyResult<Vec<_>>>()?;
    let seconds = py.detach(|| {
        let t = Instant::now();
        std::thread::scope(|scope| {
            for mut d in data {
                scope.spawn(move || {
                    // Uniform random commands in [-1, 1], as the Python
                    // rows step with: how much the solver works depends on
                    // how often the joints sit at their limits.
                    let mut state = 0x9E37_79B9_7F4A_7C15_u64;
                    for _ in 0..control_steps {
                        for c in d.ctrl_mut().iter_mut() {
                            state ^= state << 13;
                            state ^= state >> 7;
                            state ^= state << 17;
                            *c = (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0;
                        }
                        for _ in 0..PHYSICS_STEPS_PER_CONTROL {
                            if d.step().is_err() {
                                return;
                            }
                        }
                    }
                });
            }
        });
        t.elapsed().as_secs_f64()
    });
    Ok((threads * control_steps) as f64 / seconds)
}
