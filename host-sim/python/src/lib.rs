//! # `ncap._native` — the Rust half of `import ncap`
//!
//! The swimmer (`env::Swimmer`), many swimmers stepped on Rust threads
//! with the GIL released (`env::VecSwimmer`), and the controller from a
//! weights file (`controller::Controller`), over the same `ncap-sim` code
//! that `ncap eval` and the trainers run, so an episode here is an episode
//! there, to the bit. The Gymnasium classes are Python (`ncap/env.py`) and
//! only arrange these.
//!
//! Arrays cross the boundary as little-endian `f64` bytes, which NumPy
//! reads without a copy per element (`numpy.frombuffer`) and which need no
//! NumPy on this side. Every failure is a Python exception with the Rust
//! error's message: `ValueError` for bad input, `error::SimulationError`
//! when the physics fails; nothing here panics on input.

use pyo3::prelude::*;

mod bench;
mod controller;
mod env;
mod error;

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<env::Swimmer>()?;
    m.add_class::<env::VecSwimmer>()?;
    m.add_class::<controller::Controller>()?;
    m.add_function(wrap_pyfunction!(controller::bake, m)?)?;
    m.add_function(wrap_pyfunction!(bench::bare_physics_rate, m)?)?;
    m.add_function(wrap_pyfunction!(controller::read_weights, m)?)?;
    m.add_function(wrap_pyfunction!(controller::write_weights, m)?)?;
    m.add(
        "SimulationError",
        m.py().get_type::<error::SimulationError>(),
    )?;
    m.add("EPISODE_STEPS", ncap_sim::swimmer::EPISODE_STEPS)?;
    m.add("MIN_JOINTS", ncap_sim::joints::MIN)?;
    m.add("MAX_JOINTS", ncap_sim::joints::MAX)?;
    m.add("DEFAULT_BAKE_CAPACITY", ncap_hil::bake::DEFAULT_CAPACITY)?;
    Ok(())
}
