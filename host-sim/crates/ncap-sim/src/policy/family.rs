//! What a policy family declares, and the one list of families.
//!
//! A family (the NCAP circuit, the MLP, the dense circuit) is one module of
//! [`crate::policy`] whose policy type implements [`PolicyFamily`]: how a
//! weights file describes it ([`PolicyFamily::Spec`], the `policy` object
//! beside `kind`), how it is rebuilt from one with every field checked, its
//! label and how it moves to another body. The enums that every consumer
//! matches on are generated from the list in [`policy_families!`](crate::policy_families):
//! [`AnyPolicy`](super::AnyPolicy) (the loaded policy) and
//! [`PolicySpec`](super::PolicySpec) (its weights-file form) here, and the
//! training layer's `PolicyConfig` and the command's `--policy` names
//! above, which pass their own generator to the same list. So adding a
//! family is its module (with its training switches in `ncap-train`) and
//! one line of that list.

use serde::de::DeserializeOwned;
use serde::Serialize;

use super::{Parametric, Policy, PolicyError};
use crate::joints::Joints;
use crate::swimmer::Scenario;

/// A weights file's fields as a family reads them.
#[derive(Debug, Clone, Copy)]
pub struct FileParts<'a, S> {
    /// The family's `policy` object.
    pub spec: &'a S,
    /// `task` and `joints`.
    pub scenario: Scenario,
    /// `params` (raw), finite.
    pub params: &'a [f32],
    /// `effective`, finite and as many as `params`.
    pub effective: &'a [f32],
}

/// A weights-file field a family refuses: the field, as a JSON path, and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldError {
    /// E.g. `policy.hidden`, `effective[3]`.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl FieldError {
    /// `field` is wrong because of `message`.
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        FieldError {
            field: field.into(),
            message: message.into(),
        }
    }
}

/// A policy family: a policy the weights file stores and every consumer
/// runs.
pub trait PolicyFamily: Policy + Parametric + Clone + std::fmt::Debug + Sized {
    /// Its `policy` object in a weights file, without `kind` (the list
    /// names the family).
    type Spec: Serialize + DeserializeOwned + Clone + PartialEq + std::fmt::Debug;

    /// How a weights file describes this policy.
    fn spec(&self) -> Self::Spec;

    /// The values the forward pass uses, one per raw parameter (the
    /// sign-constrained ones where signs are constrained).
    fn effective(&self) -> Vec<f32> {
        self.params()
    }

    /// A name per parameter, or none.
    fn param_names(&self) -> Vec<String> {
        Vec::new()
    }

    /// The policy a weights file describes, every field checked against
    /// the others; the error names the first bad field.
    fn from_file(file: FileParts<'_, Self::Spec>) -> Result<Self, FieldError>;

    /// A short description for plots and logs, e.g. `NCAP shared/constrained
    /// (4 params)`.
    fn label(&self) -> String;

    /// The same policy for a body with `joints` joints, or why there is none.
    fn adapt(&self, joints: Joints) -> Result<Self, PolicyError>;
}

/// `effective[i]` must be exactly `want[i]` (either zero for a zero):
/// what a family whose effective values follow from its raw ones checks.
pub fn check_effective(want: &[f32], got: &[f32]) -> Result<(), FieldError> {
    match want
        .iter()
        .zip(got)
        .position(|(a, b)| a.to_bits() != b.to_bits() && !(*a == 0.0 && *b == 0.0))
    {
        Some(i) => Err(FieldError::new(
            format!("effective[{i}]"),
            format!("{} is not the constrained value of params[{i}]", got[i]),
        )),
        None => Ok(()),
    }
}
