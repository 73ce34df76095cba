//! Every controller the paper compares, behind two small interfaces:
//!
//! * [`Policy`] — acting: which observation it reads, reset at an episode's
//!   start, observation → actions. Evaluation, tracing, rendering, the
//!   firmware in the loop and the trainers' rollouts all drive this.
//! * [`Parametric`] — a flat raw parameter vector, as ES moves it.
//!
//! Each family (NCAP, MLP, the dense circuit) is one module implementing
//! [`PolicyFamily`] ([`family`]): [`AnyPolicy`], the one enum of loadable
//! policies, and [`PolicySpec`], its form in the weights file
//! ([`crate::weights_file`]), are generated from the list of families. The
//! differentiable forms that PPO and DDPG train live in
//! the training crate (`ncap-train`), and convert to and from these.

pub mod dense;
pub mod family;
pub mod mlp;
pub mod ncap;
pub mod observation;

pub use dense::{DensePolicy, DenseSpec};
pub use family::{FieldError, FileParts, PolicyFamily};
pub use mlp::{Activation, MlpPolicy, MlpSpec, Normaliser};
pub use ncap::{NcapPolicy, NcapSpec, OscillatorSpec, HOST_CAPACITY};
pub use observation::{ObservationKind, TimeFeature};

/// The one list of policy families (a family is its module, declared
/// above, and its line here), handed to a generator macro: each
/// entry is the variant's doc, its name, its policy type and its name in
/// files and flags. `ncap-sim` generates [`AnyPolicy`](crate::policy::AnyPolicy)
/// and [`PolicySpec`](crate::policy::PolicySpec) from it; the layers above
/// generate their own enums from it the same way.
#[macro_export]
macro_rules! policy_families {
    ($generate:ident) => {
        $generate! {
            /// The NCAP circuit.
            Ncap($crate::policy::ncap::NcapPolicy) = "ncap",
            /// An MLP baseline.
            Mlp($crate::policy::mlp::MlpPolicy) = "mlp",
            /// The circuit's shape, densely connected (the sparsity ablation).
            Dense($crate::policy::dense::DensePolicy) = "dense",
        }
    };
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

/// Generates, from the list of families ([`crate::policy_families!`]),
/// [`AnyPolicy`], [`PolicySpec`] and the calls that hand each to its
/// family.
macro_rules! any_policy {
    ($($(#[$doc:meta])* $family:ident($policy:ty) = $kind:literal,)+) => {
        /// Every policy a weights file can hold: one variant per family.
        // NCAP is the large variant (fixed arrays, no heap) and the common
        // one; boxing it would only add an indirection to every step.
        #[allow(clippy::large_enum_variant)]
        #[derive(Debug, Clone)]
        pub enum AnyPolicy {
            $($(#[$doc])* $family($policy),)+
        }

        /// Which policy a weights file's parameters belong to: its
        /// family's spec, tagged by `kind`.
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        #[serde(tag = "kind")]
        pub enum PolicySpec {
            $($(#[$doc])* #[serde(rename = $kind)] $family(<$policy as PolicyFamily>::Spec),)+
        }

        impl AnyPolicy {
            /// As an acting policy.
            pub fn as_policy(&mut self) -> &mut dyn Policy {
                match self { $(AnyPolicy::$family(p) => p,)+ }
            }

            /// As a flat parameter vector.
            pub fn as_parametric(&mut self) -> &mut dyn Parametric {
                match self { $(AnyPolicy::$family(p) => p,)+ }
            }

            /// The flat raw parameters.
            pub fn params(&self) -> Vec<f32> {
                match self { $(AnyPolicy::$family(p) => Parametric::params(p),)+ }
            }

            /// The values the forward pass uses, one per raw parameter.
            pub fn effective(&self) -> Vec<f32> {
                match self { $(AnyPolicy::$family(p) => PolicyFamily::effective(p),)+ }
            }

            /// A name per parameter, or none.
            pub fn param_names(&self) -> Vec<String> {
                match self { $(AnyPolicy::$family(p) => PolicyFamily::param_names(p),)+ }
            }

            /// Joints it drives.
            pub fn joints(&self) -> usize {
                match self { $(AnyPolicy::$family(p) => Policy::joints(p),)+ }
            }

            /// Which observation it reads.
            pub fn observation_kind(&self) -> ObservationKind {
                match self { $(AnyPolicy::$family(p) => Policy::observation_kind(p),)+ }
            }

            /// Its family's name in files and flags (`ncap`, `mlp`, `dense`).
            pub fn kind(&self) -> &'static str {
                match self { $(AnyPolicy::$family(_) => $kind,)+ }
            }

            /// How a weights file describes it.
            pub fn spec(&self) -> PolicySpec {
                match self { $(AnyPolicy::$family(p) => PolicySpec::$family(p.spec()),)+ }
            }

            /// A short description for plots and logs, e.g. `NCAP
            /// shared/constrained (4 params)`, `MLP [64, 64] tanh (6 021
            /// params)` or `dense circuit constrained (220 params)`.
            pub fn label(&self) -> String {
                match self { $(AnyPolicy::$family(p) => PolicyFamily::label(p),)+ }
            }

            /// The same policy for a body with `joints` joints: NCAP adds or
            /// removes modules (shared weights unchanged); an MLP's and the
            /// dense circuit's sizes are fixed.
            pub fn adapt(&self, joints: $crate::joints::Joints) -> Result<AnyPolicy, PolicyError> {
                match self { $(AnyPolicy::$family(p) => p.adapt(joints).map(AnyPolicy::$family),)+ }
            }
        }

        impl PolicySpec {
            /// Its family's name in files and flags.
            pub fn kind(&self) -> &'static str {
                match self { $(PolicySpec::$family(_) => $kind,)+ }
            }

            /// The policy a weights file with this spec describes, checked
            /// by its family (the file's own fields are checked before).
            pub fn build(
                &self,
                scenario: $crate::swimmer::Scenario,
                params: &[f32],
                effective: &[f32],
            ) -> Result<AnyPolicy, FieldError> {
                match self {
                    $(PolicySpec::$family(spec) => <$policy as PolicyFamily>::from_file(FileParts {
                        spec,
                        scenario,
                        params,
                        effective,
                    })
                    .map(AnyPolicy::$family),)+
                }
            }
        }
    };
}

crate::policy_families!(any_policy);
