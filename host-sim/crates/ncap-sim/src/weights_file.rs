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

use ncap_core::{Architecture, Oscillator, Sharing, SignConstraint, Steering, Waveform, Weights};
use serde::{Deserialize, Serialize};

use crate::policy::{
    Activation, AnyPolicy, DensePolicy, MlpPolicy, NcapPolicy, Normaliser, ObservationKind,
    Parametric, Policy, TimeFeature, HOST_CAPACITY,
};
use crate::swimmer::Task;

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

/// The oscillator settings as stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OscillatorSpec {
    /// `"square"` or `"sine"`.
    pub waveform: Waveform,
    /// Period in control steps.
    pub period: u32,
    /// Width in control steps.
    pub width: u32,
}

impl From<&Oscillator> for OscillatorSpec {
    fn from(o: &Oscillator) -> Self {
        OscillatorSpec {
            waveform: o.waveform(),
            period: o.period(),
            width: o.width(),
        }
    }
}

/// Which policy the parameters belong to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum PolicySpec {
    /// The NCAP circuit.
    Ncap {
        /// `"shared"` or `"unshared"`.
        sharing: Sharing,
        /// `"constrained"` or `"unconstrained"`.
        signs: SignConstraint,
        /// Turn inputs present.
        turn: bool,
        /// Speed input present.
        speed: bool,
        /// Oscillator settings.
        oscillator: OscillatorSpec,
        /// A steering law from `to_target` drives the turn and speed inputs
        /// (navigate); its parameters end `params`.
        #[serde(default, skip_serializing_if = "std::ops::Not::not")]
        steering: bool,
    },
    /// An MLP baseline.
    Mlp {
        /// Observation length.
        inputs: usize,
        /// Hidden widths.
        hidden: Vec<usize>,
        /// Hidden activation.
        activation: Activation,
        /// Tonic's time feature as the last input (RL-trained MLPs).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        time_feature: Option<TimeFeature>,
        /// Frozen observation normaliser (RL-trained MLPs).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        normaliser: Option<Normaliser>,
    },
    /// The circuit's shape, densely connected (`policy::dense`).
    Dense {
        /// `"constrained"` or `"unconstrained"`.
        signs: SignConstraint,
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

/// The names of the steering law's parameters, in `params` order.
pub const STEERING_NAMES: [&str; 3] = ["steer.turn_gain", "steer.speed_bias", "steer.speed_gain"];

/// A name for each NCAP flat parameter, e.g. `prop`, `ipsi[v]@3`.
pub fn ncap_param_names(w: &Weights<HOST_CAPACITY>) -> Vec<String> {
    (0..w.param_count())
        .map(|i| match w.param_info(i) {
            Ok(info) => {
                let mut s = info.synapse.name().to_owned();
                if let (Some(m), Some(side)) = (info.module, info.side) {
                    let side = match side {
                        ncap_core::Side::Dorsal => "d",
                        ncap_core::Side::Ventral => "v",
                    };
                    s.push_str(&format!("[{side}]@{m}"));
                }
                s
            }
            Err(_) => format!("param{i}"),
        })
        .collect()
}

impl WeightsFile {
    /// Describe a policy made for `task`.
    pub fn from_policy(policy: &AnyPolicy, task: Task, provenance: Provenance) -> WeightsFile {
        match policy {
            AnyPolicy::Ncap(p) => Self::from_ncap(p, task, provenance),
            AnyPolicy::Mlp(p) => Self::from_mlp(p, task, provenance),
            AnyPolicy::Dense(p) => WeightsFile {
                format: FORMAT.into(),
                version: VERSION,
                joints: p.joints(),
                task,
                policy: PolicySpec::Dense { signs: p.signs() },
                param_names: Vec::new(),
                params: p.params(),
                effective: p.effective().to_vec(),
                provenance,
            },
        }
    }

    fn from_ncap(policy: &NcapPolicy, task: Task, provenance: Provenance) -> WeightsFile {
        let c = policy.controller();
        let w = c.weights();
        let a = w.architecture();
        let mut params = vec![0.0; w.param_count()];
        let mut effective = vec![0.0; w.param_count()];
        // Lengths equal param_count, so these cannot fail.
        let _ = w.read_params(&mut params);
        let _ = w.read_effective(&mut effective);
        let mut param_names = ncap_param_names(w);
        if let Some(law) = policy.steering() {
            params.extend_from_slice(&law.params());
            effective.extend_from_slice(&law.params());
            param_names.extend(STEERING_NAMES.iter().map(|n| n.to_string()));
        }
        WeightsFile {
            format: FORMAT.into(),
            version: VERSION,
            joints: w.modules(),
            task,
            policy: PolicySpec::Ncap {
                sharing: a.sharing,
                signs: a.signs,
                turn: a.turn,
                speed: a.speed,
                oscillator: OscillatorSpec::from(c.oscillator()),
                steering: policy.steering().is_some(),
            },
            param_names,
            params,
            effective,
            provenance,
        }
    }

    fn from_mlp(policy: &MlpPolicy, task: Task, provenance: Provenance) -> WeightsFile {
        let sizes = policy.sizes();
        let params = policy.params();
        WeightsFile {
            format: FORMAT.into(),
            version: VERSION,
            joints: policy.joints(),
            task,
            policy: PolicySpec::Mlp {
                inputs: sizes[0],
                hidden: sizes[1..sizes.len() - 1].to_vec(),
                activation: policy.activation(),
                time_feature: policy.time_feature(),
                normaliser: policy.normaliser().cloned(),
            },
            param_names: Vec::new(),
            effective: params.clone(),
            params,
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
        if let Err(e) = crate::joints::Joints::new(self.joints) {
            return Err(bad("joints", e.to_string()));
        }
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

    fn build_policy(&self, path: &str) -> Result<AnyPolicy, WeightsFileError> {
        let bad = |field: &str, msg: String| Self::invalid(path, field, msg);
        match &self.policy {
            PolicySpec::Ncap {
                sharing,
                signs,
                turn,
                speed,
                oscillator,
                steering,
            } => {
                match (self.task, *steering) {
                    (Task::Swim, true) => {
                        return Err(bad(
                            "policy.steering",
                            "a steering law needs the navigate task (`task`)".into(),
                        ))
                    }
                    (Task::Navigate, false) => {
                        return Err(bad(
                            "policy.steering",
                            "an NCAP for the navigate task needs its steering law".into(),
                        ))
                    }
                    _ => {}
                }
                if *steering && !(*turn && *speed) {
                    return Err(bad(
                        "policy.steering",
                        "a steering law needs the turn and speed inputs (`turn`, `speed`) on"
                            .into(),
                    ));
                }
                let arch = Architecture {
                    sharing: *sharing,
                    signs: *signs,
                    turn: *turn,
                    speed: *speed,
                };
                let osc = Oscillator::new(oscillator.waveform, oscillator.period, oscillator.width)
                    .map_err(|e| bad("policy.oscillator", e.to_string()))?;
                let mut w = Weights::<HOST_CAPACITY>::constant(arch, self.joints)
                    .map_err(|e| bad("joints", e.to_string()))?;
                let need = w.param_count();
                let law_params = if *steering { Steering::PARAMS } else { 0 };
                if self.params.len() != need + law_params {
                    return Err(bad(
                        "params",
                        format!(
                            "{} values, but this architecture at {} joints has {}",
                            self.params.len(),
                            self.joints,
                            need + law_params
                        ),
                    ));
                }
                let (circuit, law) = self.params.split_at(need);
                w.write_params(circuit)
                    .map_err(|e| bad("params", e.to_string()))?;
                let law = match law {
                    &[a, b, c] => Some(
                        Steering::new([a, b, c])
                            .map_err(|e| bad("params", format!("steering law: {e}")))?,
                    ),
                    _ => None,
                };
                if let Some(i) = (need..self.params.len())
                    .find(|&i| self.params[i].to_bits() != self.effective[i].to_bits())
                {
                    return Err(bad(
                        &format!("effective[{i}]"),
                        "a steering parameter's effective value equals its raw one".into(),
                    ));
                }
                let mut eff = vec![0.0; need];
                let _ = w.read_effective(&mut eff);
                for (i, (want, got)) in eff.iter().zip(&self.effective).enumerate() {
                    let info = w.param_info(i).ok();
                    if let (Some(info), SignConstraint::Constrained) = (info, signs) {
                        if !info.synapse.sign().admits(*got) {
                            return Err(bad(
                                &format!("effective[{i}]"),
                                format!(
                                    "{got} has the wrong sign for an {:?} `{}` synapse",
                                    info.synapse.sign(),
                                    info.synapse.name()
                                ),
                            ));
                        }
                    }
                    if want.to_bits() != got.to_bits() && !(*want == 0.0 && *got == 0.0) {
                        return Err(bad(
                            &format!("effective[{i}]"),
                            format!("{got} is not the constrained value {want} of params[{i}]"),
                        ));
                    }
                }
                let p = NcapPolicy::new(w, osc);
                Ok(AnyPolicy::Ncap(match law {
                    Some(law) => p
                        .with_steering(law)
                        .map_err(|e| bad("policy.steering", e.to_string()))?,
                    None => p,
                }))
            }
            PolicySpec::Mlp {
                inputs,
                hidden,
                activation,
                time_feature,
                normaliser,
            } => {
                let observed = ObservationKind::Full {
                    time: *time_feature,
                }
                .len(self.joints, self.task);
                if *inputs != observed {
                    return Err(bad(
                        "policy.inputs",
                        format!(
                            "{inputs}, but a {}-joint swimmer's observation has {observed} values",
                            self.joints
                        ),
                    ));
                }
                if let Some(t) = time_feature {
                    if t.horizon == 0 {
                        return Err(bad(
                            "policy.time_feature.horizon",
                            "must be at least 1".into(),
                        ));
                    }
                }
                // Check the count the shape implies against the values the
                // file holds before allocating the network: a short file
                // must not make us reserve memory for a huge one.
                crate::limits::check_widths(hidden).map_err(|m| bad("policy.hidden", m))?;
                let mut sizes = vec![*inputs];
                sizes.extend_from_slice(hidden);
                sizes.push(self.joints);
                let expected = MlpPolicy::param_count_for(&sizes);
                if expected != self.params.len() {
                    return Err(bad(
                        "params",
                        format!(
                            "{} values, but an MLP {sizes:?} has {expected}",
                            self.params.len()
                        ),
                    ));
                }
                let mut p = MlpPolicy::new(*inputs, hidden, self.joints, *activation, 0)
                    .map_err(|e| bad("policy", e.to_string()))?
                    .with_time_feature(*time_feature)
                    .with_normaliser(normaliser.clone())
                    .map_err(|e| bad("policy.normaliser", e.to_string()))?;
                p.set_params(&self.params)
                    .map_err(|e| bad("params", e.to_string()))?;
                if self.effective != self.params {
                    return Err(bad(
                        "effective",
                        "an MLP's effective values must equal params".into(),
                    ));
                }
                Ok(AnyPolicy::Mlp(p))
            }
            PolicySpec::Dense { .. } if self.task != Task::Swim => {
                Err(bad("task", "the dense circuit swims forward only".into()))
            }
            PolicySpec::Dense { signs } => {
                let mut p = DensePolicy::new(self.joints, *signs, 0)
                    .map_err(|e| bad("joints", e.to_string()))?;
                p.set_params(&self.params)
                    .map_err(|e| bad("params", e.to_string()))?;
                if let Some(i) = p
                    .effective()
                    .iter()
                    .zip(&self.effective)
                    .position(|(a, b)| a.to_bits() != b.to_bits() && !(*a == 0.0 && *b == 0.0))
                {
                    return Err(bad(
                        &format!("effective[{i}]"),
                        format!(
                            "{} is not the constrained value of params[{i}]",
                            self.effective[i]
                        ),
                    ));
                }
                Ok(AnyPolicy::Dense(p))
            }
        }
    }
}
