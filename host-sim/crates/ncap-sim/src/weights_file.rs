//! The one weights file format (`weights.json`), read and written only here:
//! versioned, self-describing JSON shared by eval, transfer, trace, render,
//! training and bake.
//!
//! ```json
//! { "format": "ncap-weights", "version": 2, "joints": 5,
//!   "policy": { "kind": "ncap", "sharing": "shared", "signs": "constrained",
//!               "turn": false, "speed": false,
//!               "oscillator": { "waveform": "square", "period": 60, "width": 30 } },
//!   "params": [1.0, 1.0, 1.0, -1.0],
//!   "effective": [1.0, 1.0, 1.0, -1.0],
//!   "param_names": ["prop", "osc", "ipsi", "contra"],
//!   "provenance": { "command": "...", "seed": 0, "git_revision": "...", "config": {} } }
//! ```
//! `params` are the raw values a trainer moves; `effective` are the values
//! the forward pass uses (sign-constrained), checked against `params` on load.
//! An MLP's `policy` is `{ "kind": "mlp", "inputs", "hidden", "activation" }`
//! plus, when trained by PPO or DDPG, the `time_feature` it reads and the
//! frozen observation `normaliser` (`mean`, `std`), so every consumer runs it
//! exactly as it was trained.
//!
//! `task` says what the weights were made for (`swim`, or `navigate`: the
//! Control Suite's target reaching). A navigating NCAP has `"steering":
//! true` and its turn and speed inputs on; the steering law's three
//! parameters (`steer.turn_gain`, `steer.speed_bias`, `steer.speed_gain`)
//! follow the circuit's in `params` (raw and effective alike). A navigating
//! MLP reads `to_target` after the joint angles, so its `inputs` are two more.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::policy::AnyPolicy;
// The weights-file forms of the policies are declared by their families;
// they are named here as well, where the format is described.
pub use crate::policy::ncap::{ncap_param_names, STEERING_NAMES};
pub use crate::policy::{MlpSpec, NcapSpec, OscillatorSpec, PolicySpec};
use crate::swimmer::{Scenario, Task};

/// The `format` field's value.
pub const FORMAT: &str = "ncap-weights";
/// The current `version`. Version 2 added the MLP's `time_feature` and
/// `normaliser` (RL-trained MLPs); version 3 the `task` and NCAP's
/// `steering`. Older files read unchanged (as the swim task's).
pub const VERSION: u32 = 3;

/// A weights file that cannot be used; the message names the field.
#[derive(Debug, thiserror::Error)]
pub enum WeightsFileError {
    /// Reading or writing the file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// Not valid JSON, or a field of the wrong type or missing.
    #[error("{path}: malformed weights file: {message}")]
    Parse {
        /// The file.
        path: String,
        /// serde's message, with line and column.
        message: String,
    },
    /// Well-formed JSON with a value that is not acceptable.
    #[error("{path}: field `{field}`: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// The field, as a JSON path.
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// Where a weights file came from.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// The training algorithm (`es`, `ppo`, `ddpg`), if trained.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub algorithm: Option<String>,
    /// The command line that produced it.
    #[serde(default)]
    pub command: String,
    /// The seed.
    #[serde(default)]
    pub seed: Option<u64>,
    /// `git rev-parse HEAD` (with `-dirty` if the tree had changes).
    #[serde(default)]
    pub git_revision: Option<String>,
    /// The full training configuration.
    #[serde(default)]
    pub config: serde_json::Value,
}

/// The contents of a weights file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightsFile {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// Joints of the body the weights were made for.
    pub joints: usize,
    /// The task the weights were made for (absent in files before version 3: swim).
    #[serde(default)]
    pub task: Task,
    /// The architecture.
    pub policy: PolicySpec,
    /// Raw parameters.
    pub params: Vec<f32>,
    /// Effective parameters (NCAP: sign-constrained; MLP: equal to `params`).
    pub effective: Vec<f32>,
    /// A name per parameter (NCAP: `prop`, `osc[d]@0`, …).
    #[serde(default)]
    pub param_names: Vec<String>,
    /// Where it came from.
    #[serde(default)]
    pub provenance: Provenance,
}

impl WeightsFile {
    /// Describe a policy made for `task`.
    pub fn from_policy(policy: &AnyPolicy, task: Task, provenance: Provenance) -> WeightsFile {
        WeightsFile {
            format: FORMAT.into(),
            version: VERSION,
            joints: policy.joints(),
            task,
            policy: policy.spec(),
            param_names: policy.param_names(),
            params: policy.params(),
            effective: policy.effective(),
            provenance,
        }
    }

    /// Parse and validate JSON text; `path` only labels errors.
    pub fn parse(text: &str, path: &str) -> Result<WeightsFile, WeightsFileError> {
        Self::parse_loaded(text, path).map(|(file, _)| file)
    }

    /// Parse, validate and build the policy JSON text describes, once:
    /// the file and its policy. `path` only labels errors.
    pub fn parse_loaded(
        text: &str,
        path: &str,
    ) -> Result<(WeightsFile, AnyPolicy), WeightsFileError> {
        // serde_path_to_error names the field (e.g. `params[2]`) in the message.
        let de = &mut serde_json::Deserializer::from_str(text);
        let file: WeightsFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let field = e.path().to_string();
            let inner = e.into_inner();
            WeightsFileError::Parse {
                path: path.into(),
                message: if field == "." {
                    inner.to_string()
                } else {
                    format!("field `{field}`: {inner}")
                },
            }
        })?;
        let policy = file.checked_policy(path)?;
        Ok((file, policy))
    }

    /// Read and validate a file.
    pub fn read(path: &Path) -> Result<WeightsFile, WeightsFileError> {
        Self::load(path).map(|(file, _)| file)
    }

    /// Read a file and build its policy, each check done once: what a
    /// command that runs the weights wants.
    pub fn load(path: &Path) -> Result<(WeightsFile, AnyPolicy), WeightsFileError> {
        let p = path.display().to_string();
        let text =
            crate::files::read_text(path, crate::files::WEIGHTS_LIMIT).map_err(|source| {
                WeightsFileError::Io {
                    path: p.clone(),
                    source,
                }
            })?;
        Self::parse_loaded(&text, &p)
    }

    /// Write atomically: to a temporary file beside `path`, then rename, so a
    /// crash never leaves a half-written weights file.
    pub fn write(&self, path: &Path) -> Result<(), WeightsFileError> {
        let text = serde_json::to_string_pretty(self).map_err(|e| WeightsFileError::Parse {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        crate::atomic::write(path, text.as_bytes()).map_err(|source| WeightsFileError::Io {
            path: path.display().to_string(),
            source,
        })
    }

    fn invalid(
        path: &str,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> WeightsFileError {
        WeightsFileError::Invalid {
            path: path.into(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self, path: &str) -> Result<(), WeightsFileError> {
        self.checked_policy(path).map(|_| ())
    }

    /// Check every field, then build the policy (which checks counts and
    /// signs): the error names the first bad field.
    fn checked_policy(&self, path: &str) -> Result<AnyPolicy, WeightsFileError> {
        let bad = |field: &str, msg: String| Self::invalid(path, field, msg);
        if self.format != FORMAT {
            return Err(bad(
                "format",
                format!("expected {FORMAT:?}, found {:?}", self.format),
            ));
        }
        if !(1..=VERSION).contains(&self.version) {
            return Err(bad(
                "version",
                format!(
                    "unsupported version {} (this build reads 1..={VERSION})",
                    self.version
                ),
            ));
        }
        self.scenario_at(path)?;
        if let Some(i) = self.params.iter().position(|v| !v.is_finite()) {
            return Err(bad(&format!("params[{i}]"), "not a finite number".into()));
        }
        if let Some(i) = self.effective.iter().position(|v| !v.is_finite()) {
            return Err(bad(
                &format!("effective[{i}]"),
                "not a finite number".into(),
            ));
        }
        if self.effective.len() != self.params.len() {
            return Err(bad(
                "effective",
                format!(
                    "{} values for {} params",
                    self.effective.len(),
                    self.params.len()
                ),
            ));
        }
        // Building the policy checks counts and signs.
        self.build_policy(path)
    }

    /// The policy these weights describe, at the file's joint count.
    pub fn policy(&self) -> Result<AnyPolicy, WeightsFileError> {
        self.build_policy("weights")
    }

    /// The task and body the weights were made for.
    pub fn scenario(&self) -> Result<Scenario, WeightsFileError> {
        self.scenario_at("weights")
    }

    fn scenario_at(&self, path: &str) -> Result<Scenario, WeightsFileError> {
        Scenario::checked(self.task, self.joints)
            .map_err(|e| Self::invalid(path, "joints", e.to_string()))
    }

    fn build_policy(&self, path: &str) -> Result<AnyPolicy, WeightsFileError> {
        self.policy
            .build(self.scenario_at(path)?, &self.params, &self.effective)
            .map_err(|e| Self::invalid(path, e.field, e.message))
    }
}
