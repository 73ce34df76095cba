//! Every controller the paper compares, behind two small interfaces:
//!
//! * [`Policy`] — acting: which observation it reads, reset at an episode's
//!   start, observation → actions. Evaluation, tracing, rendering, the
//!   firmware in the loop and the trainers' rollouts all drive this.
//! * [`Parametric`] — a flat raw parameter vector, as ES moves it.
//!
//! [`AnyPolicy`] is the one enum of loadable policies (NCAP and MLPs); the
//! weights file ([`crate::weights_file`]) stores and restores it. The
//! differentiable forms that PPO and DDPG train live in
//! the training crate (`ncap-train`), and convert to and from these.

pub mod dense;
pub mod mlp;
pub mod ncap;
pub mod observation;

pub use dense::DensePolicy;
pub use mlp::{Activation, MlpPolicy, Normaliser};
pub use ncap::{NcapPolicy, HOST_CAPACITY};
pub use observation::{ObservationKind, TimeFeature};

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
    /// A parameter vector of the wrong length.
    #[error("{policy} has {expected} parameters, got {found}")]
    ParamCount {
        /// The policy, e.g. `MLP [23, 64, 64, 5]`.
        policy: String,
        /// Its parameter count.
        expected: usize,
        /// The count given.
        found: usize,
    },
    /// A non-finite value where a finite one is needed.
    #[error("{what} {index} is not finite")]
    NonFinite {
        /// `parameter`, `normaliser mean`, …
        what: &'static str,
        /// Its index.
        index: usize,
    },
    /// A normaliser whose sizes do not fit the observation, or whose
    /// deviation is not positive.
    #[error("normaliser: {0}")]
    Normaliser(String),
    /// Layer widths or depth outside the stated limits.
    #[error("layer widths must lie in 1..={max_width}, with at most {max_depth} hidden layers: {inputs} → {hidden:?} → {outputs}")]
    Shape {
        /// Observation width.
        inputs: usize,
        /// Hidden widths.
        hidden: Vec<usize>,
        /// Action width.
        outputs: usize,
        /// `limits::MAX_WIDTH`.
        max_width: usize,
        /// `limits::MAX_DEPTH`.
        max_depth: usize,
    },
    /// A policy whose shape is fixed by its body asked to drive another.
    #[error("{policy} trained for {trained} joints cannot drive {asked} ({why})")]
    Joints {
        /// `an MLP`, `a dense circuit`.
        policy: &'static str,
        /// The joints it has.
        trained: usize,
        /// The joints asked for.
        asked: usize,
        /// Why not.
        why: &'static str,
    },
    /// A joint count outside the project's range.
    #[error(transparent)]
    JointCount(#[from] crate::joints::JointsError),
    /// A combination this policy does not support.
    #[error("{0}")]
    Unsupported(&'static str),
    /// The controller behind the policy failed (e.g. the firmware link).
    #[error("{0}")]
    Device(String),
}

impl From<ncap_core::Error> for PolicyError {
    fn from(e: ncap_core::Error) -> Self {
        PolicyError::Core(e)
    }
}

/// A controller stepped once per control step.
pub trait Policy {
    /// Number of actions (joints).
    fn joints(&self) -> usize;
    /// Which observation it reads.
    fn observation_kind(&self) -> ObservationKind;
    /// Start of an episode (e.g. the oscillator back to step 0).
    fn reset(&mut self);
    /// Map an observation to actions in [−1, 1].
    fn act(&mut self, observation: &[f64], actions: &mut [f64]) -> Result<(), PolicyError>;
}

/// A policy whose behaviour is a flat vector of raw parameters (what ES moves).
pub trait Parametric {
    /// The flat parameter vector.
    fn params(&self) -> Vec<f32>;
    /// Replace the flat parameter vector; on error nothing changes.
    fn set_params(&mut self, params: &[f32]) -> Result<(), PolicyError>;
}

/// Every policy a weights file can hold.
// NCAP is the large variant (fixed arrays, no heap) and the common one;
// boxing it would only add an indirection to every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum AnyPolicy {
    /// The NCAP circuit.
    Ncap(NcapPolicy),
    /// An MLP baseline.
    Mlp(MlpPolicy),
    /// The circuit's shape, densely connected (the sparsity ablation).
    Dense(DensePolicy),
}

impl AnyPolicy {
    /// As an acting policy.
    pub fn as_policy(&mut self) -> &mut dyn Policy {
        match self {
            AnyPolicy::Ncap(p) => p,
            AnyPolicy::Mlp(p) => p,
            AnyPolicy::Dense(p) => p,
        }
    }

    /// As a flat parameter vector.
    pub fn as_parametric(&mut self) -> &mut dyn Parametric {
        match self {
            AnyPolicy::Ncap(p) => p,
            AnyPolicy::Mlp(p) => p,
            AnyPolicy::Dense(p) => p,
        }
    }

    /// The flat raw parameters.
    pub fn params(&self) -> Vec<f32> {
        match self {
            AnyPolicy::Ncap(p) => p.params(),
            AnyPolicy::Mlp(p) => p.params(),
            AnyPolicy::Dense(p) => p.params(),
        }
    }

    /// Joints it drives.
    pub fn joints(&self) -> usize {
        match self {
            AnyPolicy::Ncap(p) => p.joints(),
            AnyPolicy::Mlp(p) => p.joints(),
            AnyPolicy::Dense(p) => p.joints(),
        }
    }

    /// Which observation it reads.
    pub fn observation_kind(&self) -> ObservationKind {
        match self {
            AnyPolicy::Ncap(p) => p.observation_kind(),
            AnyPolicy::Mlp(p) => p.observation_kind(),
            AnyPolicy::Dense(p) => p.observation_kind(),
        }
    }

    /// A short description for plots and logs, e.g. `NCAP shared/constrained
    /// (4 params)`, `MLP [64, 64] tanh (6 021 params)` or `dense circuit
    /// constrained (220 params)`.
    pub fn label(&self) -> String {
        match self {
            AnyPolicy::Ncap(p) => {
                let a = p.controller().weights().architecture();
                format!(
                    "NCAP {}/{} ({} params)",
                    a.sharing,
                    a.signs,
                    p.params().len()
                )
            }
            AnyPolicy::Mlp(p) => {
                let s = p.sizes();
                format!(
                    "MLP {:?} {} ({} params)",
                    &s[1..s.len() - 1],
                    p.activation(),
                    p.params().len()
                )
            }
            AnyPolicy::Dense(p) => {
                format!("dense circuit {} ({} params)", p.signs(), p.params().len())
            }
        }
    }

    /// The same policy for a body with `joints` joints: NCAP adds or removes
    /// modules (shared weights unchanged); an MLP's sizes are fixed.
    pub fn adapt(&self, joints: usize) -> Result<AnyPolicy, PolicyError> {
        match self {
            AnyPolicy::Ncap(p) => {
                let mut p = p.clone();
                p.controller_mut().set_modules(joints)?;
                Ok(AnyPolicy::Ncap(p))
            }
            AnyPolicy::Mlp(p) if p.joints() == joints => Ok(AnyPolicy::Mlp(p.clone())),
            AnyPolicy::Dense(p) if p.joints() == joints => Ok(AnyPolicy::Dense(p.clone())),
            AnyPolicy::Dense(p) => Err(PolicyError::Joints {
                policy: "a dense circuit",
                trained: p.joints(),
                asked: joints,
                why: "its layers are sized for the body",
            }),
            AnyPolicy::Mlp(p) => Err(PolicyError::Joints {
                policy: "an MLP",
                trained: p.joints(),
                asked: joints,
                why: "its input and output sizes are fixed",
            }),
        }
    }
}
