//! The crate's one error type: small, `Copy`, and carrying the rejected input.

use core::fmt;

/// Which command input a [`Error::Command`] or [`Error::InputDisabled`] is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum CommandInput {
    /// The right turn signal `r` (SMB, excites the dorsal head B-neuron).
    TurnRight,
    /// The left turn signal `l` (SMB, excites the ventral head B-neuron).
    TurnLeft,
    /// The speed signal `s` (AVB; `1 - s` inhibits every B-neuron).
    Speed,
}

/// Everything that can go wrong in `ncap-core`.
///
/// No call in this crate panics; every fallible call returns this type and
/// leaves the value it was called on unchanged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum Error {
    /// A module count outside `1..=capacity` was requested.
    ModuleCount {
        /// The rejected count.
        requested: usize,
        /// The largest count this controller type can hold.
        capacity: usize,
    },
    /// A raw weight was NaN or infinite. Nothing was written.
    NonFiniteWeight {
        /// Index of the offending value in the flat parameter vector.
        index: usize,
    },
    /// An effective weight had the wrong sign for its synapse (a constrained
    /// excitatory weight below 0 or inhibitory above 0).
    WrongSign {
        /// Index of the offending value in the flat parameter vector.
        index: usize,
    },
    /// A flat parameter vector had the wrong length for the layout.
    ParamCount {
        /// Length the layout needs.
        expected: usize,
        /// Length that was given.
        found: usize,
    },
    /// A parameter index past the end of the flat parameter vector.
    ParamIndex {
        /// The rejected index.
        index: usize,
        /// Number of parameters in the layout.
        count: usize,
    },
    /// The joint-angle slice did not have one entry per module.
    ObservationLength {
        /// Number of modules.
        expected: usize,
        /// Length that was given.
        found: usize,
    },
    /// The action slice did not have one entry per module.
    ActionLength {
        /// Number of modules.
        expected: usize,
        /// Length that was given.
        found: usize,
    },
    /// Oscillator period/width that do not describe two anti-phase waves
    /// (square: `0 < width < period`; sine: `2 <= period <= 2^30`).
    Oscillator {
        /// The rejected period, in control steps.
        period: u32,
        /// The rejected width, in control steps.
        width: u32,
    },
    /// A command signal was non-finite or outside `[0, 1]`.
    Command {
        /// Which signal.
        input: CommandInput,
    },
    /// A command signal was set, but the architecture has that input switched off.
    InputDisabled {
        /// Which signal.
        input: CommandInput,
    },
    /// Two values that must describe the same network disagree (e.g. an
    /// embedding built from weights with a different module count or inputs).
    Architecture,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::ModuleCount {
                requested,
                capacity,
            } => write!(
                f,
                "module count {requested} is outside 1..={capacity} (the controller's capacity)"
            ),
            Error::NonFiniteWeight { index } => {
                write!(f, "weight {index} is not finite (NaN or infinite)")
            }
            Error::WrongSign { index } => write!(
                f,
                "weight {index} has the wrong sign for its synapse (excitatory < 0 or inhibitory > 0)"
            ),
            Error::ParamCount { expected, found } => write!(
                f,
                "parameter vector has {found} values, the layout needs {expected}"
            ),
            Error::ParamIndex { index, count } => write!(
                f,
                "parameter index {index} is out of range (the layout has {count})"
            ),
            Error::ObservationLength { expected, found } => write!(
                f,
                "got {found} joint angles for a controller with {expected} modules"
            ),
            Error::ActionLength { expected, found } => write!(
                f,
                "action buffer holds {found} values for a controller with {expected} modules"
            ),
            Error::Oscillator { period, width } => write!(
                f,
                "oscillator period {period} / width {width} invalid (need 0 < width < period)"
            ),
            Error::Command { input } => {
                write!(f, "command {input:?} must be a finite value in [0, 1]")
            }
            Error::InputDisabled { input } => write!(
                f,
                "command {input:?} is switched off in this architecture"
            ),
            Error::Architecture => write!(f, "networks disagree in architecture"),
        }
    }
}

impl core::error::Error for Error {}
