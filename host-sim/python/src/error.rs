//! Rust errors as Python exceptions: what the caller got wrong is a
//! `ValueError`, what the physics did is a [`SimulationError`].

use ncap_sim::swimmer::TaskError;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::PyErr;

pyo3::create_exception!(
    _native,
    SimulationError,
    pyo3::exceptions::PyRuntimeError,
    "The simulation failed (it went unstable, or MuJoCo raised an error); reset() the environment."
);

/// Bad input: a `ValueError` with the message.
pub fn bad(message: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(message.to_string())
}

/// A file that could not be read or written: an `OSError` with the message.
pub fn io(message: impl std::fmt::Display) -> PyErr {
    PyOSError::new_err(message.to_string())
}

/// Whether a task's error is the simulation's (the physics went unstable,
/// MuJoCo raised) rather than the caller's (a wrong length, a non-finite
/// action, a bad joint count or target).
pub fn is_simulation(e: &TaskError) -> bool {
    !matches!(
        e,
        TaskError::ActionLength { .. }
            | TaskError::NonFiniteAction { .. }
            | TaskError::Joints(_)
            | TaskError::Target { .. }
    )
}

/// A step's error as its exception, with `context` before the message:
/// a `ValueError` if it is the caller's, a [`SimulationError`] if it is
/// the simulation's.
pub fn task_in(context: &str, e: &TaskError) -> PyErr {
    let message = format!("{context}{e}");
    if is_simulation(e) {
        SimulationError::new_err(message)
    } else {
        bad(message)
    }
}

/// A step's error: the caller's (a wrong length, a non-finite action) or
/// the simulation's.
pub fn task(e: TaskError) -> PyErr {
    task_in("", &e)
}

/// Little-endian `f64`s from `bytes`, exactly `expected` of them (`what`
/// names them in the error).
pub fn f64s(bytes: &[u8], expected: usize, what: &str) -> Result<Vec<f64>, PyErr> {
    if bytes.len() != expected * 8 {
        return Err(bad(format!(
            "{what}: expected {expected} values, got {}",
            if bytes.len() % 8 == 0 {
                format!("{}", bytes.len() / 8)
            } else {
                format!("{} bytes (not whole f64 values)", bytes.len())
            }
        )));
    }
    Ok(bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect())
}

/// `values` as little-endian bytes.
pub fn bytes_of(values: &[f64]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}
