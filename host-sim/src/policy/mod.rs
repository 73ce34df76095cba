//! One policy interface for every controller the paper compares: NCAP
//! (wrapping ncap-core) and MLPs (the baselines).

pub mod mlp;
pub mod ncap;

pub use mlp::{Activation, MlpPolicy};
pub use ncap::{NcapPolicy, HOST_CAPACITY};

/// What a policy reads from the task.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObservationKind {
    /// The N joint angles only (NCAP: it has its own oscillator).
    JointAngles,
    /// Joint angles, then each body's local (vx, vy, ωz): N + 3(N + 1) values.
    Full,
}

/// Errors a policy can raise.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PolicyError {
    /// From ncap-core.
    #[error("NCAP controller: {0}")]
    Core(ncap_core::Error),
    /// Observation or action buffers of the wrong length.
    #[error("policy expects {expected} {what}, got {found}")]
    Length {
        /// "observations" or "actions".
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Given length.
        found: usize,
    },
    /// A parameter vector of the wrong length or with non-finite values.
    #[error("bad parameters: {0}")]
    Params(String),
}

impl From<ncap_core::Error> for PolicyError {
    fn from(e: ncap_core::Error) -> Self {
        PolicyError::Core(e)
    }
}

/// A deterministic controller stepped once per control step.
pub trait Policy {
    /// Number of actions (joints).
    fn joints(&self) -> usize;
    /// Which observation it reads.
    fn observation_kind(&self) -> ObservationKind;
    /// Start of an episode (e.g. the oscillator back to step 0).
    fn reset(&mut self);
    /// Map an observation to actions in [−1, 1].
    fn act(&mut self, observation: &[f64], actions: &mut [f64]) -> Result<(), PolicyError>;
    /// The flat parameter vector (raw values, as a trainer moves them).
    fn params(&self) -> Vec<f32>;
    /// Replace the flat parameter vector; on error nothing changes.
    fn set_params(&mut self, params: &[f32]) -> Result<(), PolicyError>;
}
