//! The reference's actors, from a Tonic checkpoint to our weights file: its
//! NCAP swimmer and its MLP baselines.
//!
//! The reference (`nikhilxb/ncap-swimmer`, on Tonic) trains a PyTorch
//! `SwimmerModule` whose parameters sit in a `ParameterDict` named
//! `params`; a Tonic agent saves `model.state_dict()`, so in a checkpoint
//! they are `actor.swimmer.params.<name>` (and again under `target_actor.`
//! for DDPG, which is not the policy). Each is a one-element `float32`
//! tensor holding the *raw* parameter: the module applies the sign
//! constraint (`clamp(min=0)` excitatory, `clamp(max=0)` inhibitory) in its
//! forward pass, as ncap-core does, so raw values carry over unchanged.
//!
//! | reference name (shared)        | ours (flat order)     |
//! |--------------------------------|-----------------------|
//! | `bneuron_prop`                 | `prop`                |
//! | `bneuron_osc`                  | `osc`                 |
//! | `muscle_ipsi`                  | `ipsi`                |
//! | `muscle_contra`                | `contra`              |
//!
//! Unshared, per module `i` and side `s` (`d`, `v`; `o` the other side):
//! `bneuron_{s}_prop_{i}` (i ≥ 1) is `prop[s]@i`, `bneuron_{s}_osc_0` is
//! `osc[s]@0`, `muscle_{s}_{s}_{i}` is `ipsi[s]@i` and `muscle_{s}_{o}_{i}`
//! (onto side `s`'s muscle from the other side's B-neuron) is
//! `contra[s]@i`. The names are generated from ncap-core's own description
//! of each flat parameter ([`ncap_core::Weights::param_info`]), so the two
//! orders cannot drift apart.
//!
//! What a checkpoint does not say is asked for or defaulted: the joint
//! count of a shared circuit comes from the observation normaliser's width
//! when the checkpoint has one (`observation_normalizer._mean`, N joint
//! angles, 3(N + 1) body velocities and perhaps the time feature), else
//! from the caller; sign constraints default to the reference's default
//! (`use_weight_constraints=True`), since a raw value cannot tell; the
//! oscillator is the reference's default (period 60, square, half on).
//! The reference's navigation inputs (speed, turn) and its ablations
//! without proprioception or head oscillators have no counterpart in our
//! circuit's parameters and are refused by name.
//!
//! # MLP actors
//!
//! Tonic's `Actor(ObservationEncoder(), MLP(sizes, activation), head)`
//! saves its torso as `actor.torso.model.<2k>.weight` / `.bias` (a
//! `Sequential` of `Linear` and activation, so the linear layers sit at
//! even indices) and its head's mean layer as
//! `actor.head.action_layer.0` (`DeterministicPolicyHead`, DDPG) or
//! `actor.head.loc_layer.0` (the Gaussian heads of PPO; their scale is not
//! part of the mean action and is not read), each followed by tanh. A
//! `Linear` weight is `[out, in]` row-major, our MLP's flat order. The
//! actor reads the observation raw (only Tonic's critics normalise it), so
//! the weights file has no normaliser; its input width tells the body's
//! joint count, the task (`to_target` when navigating) and whether it
//! reads the time feature. The hidden activation is not in a state dict:
//! it defaults to the reference's for that head (ReLU for DDPG's, tanh for
//! PPO's), and [`ImportOptions::activation`] overrides it.

use std::path::Path;

use ncap_core::{
    Architecture, Oscillator, ParamInfo, Sharing, Side, SignConstraint, Synapse, Weights,
};

use super::torch_file::{DType, StateDict, TorchFileError};
use crate::joints::{full_observation_len, Joints};
use crate::policy::{
    Activation, AnyPolicy, NcapPolicy, ObservationKind, TimeFeature, HOST_CAPACITY,
};
use crate::swimmer::{Scenario, Task};
use crate::weights_file::{MlpSpec, PolicySpec};
use crate::weights_file::{Provenance, WeightsFile};

/// Where the swimmer's parameters can sit, most specific first: a Tonic
/// agent's `model.state_dict()`, a `SwimmerActor`'s, a `SwimmerModule`'s.
pub const PREFIXES: [&str; 3] = ["actor.swimmer.params.", "swimmer.params.", "params."];

/// A checkpoint that cannot be imported; the message names the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TonicError {
    /// The file is not a state dict this can read.
    #[error(transparent)]
    File(#[from] TorchFileError),
    /// A state dict, but not of the reference's actors.
    #[error("{path}: not a checkpoint of the reference's actors: no key `{}*` (NCAP) or `{MLP_FIRST}` (MLP); its {count} keys begin {found}", PREFIXES[0])]
    Foreign {
        /// The file.
        path: String,
        /// How many tensors it holds.
        count: usize,
        /// Its first few keys.
        found: String,
    },
    /// A key that is missing, unknown, or holds an unusable value.
    #[error("{path}: key `{key}`: {message}")]
    Key {
        /// The file.
        path: String,
        /// The key, in full.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// The joint count is unknown or contradicts the checkpoint.
    #[error("{path}: {message}")]
    Joints {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// The first key of a Tonic MLP actor.
pub const MLP_FIRST: &str = "actor.torso.model.0.weight";

/// What the caller says about the checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ImportOptions {
    /// The body's joint count: required for a shared circuit without an
    /// observation normaliser; otherwise checked against the checkpoint.
    pub joints: Option<Joints>,
    /// NCAP: whether the module was built with `use_weight_constraints`.
    pub signs: SignConstraint,
    /// MLP: the hidden activation (default: the reference's for the head).
    pub activation: Option<Activation>,
}

impl Default for ImportOptions {
    fn default() -> Self {
        ImportOptions {
            joints: None,
            signs: SignConstraint::Constrained,
            activation: None,
        }
    }
}

/// The reference's name for flat parameter `info` (shared when it has no
/// module); `None` for the navigation inputs, which it names differently.
pub fn reference_name(info: ParamInfo) -> Option<String> {
    let side = |s: Side| match s {
        Side::Dorsal => ('d', 'v'),
        Side::Ventral => ('v', 'd'),
    };
    Some(match (info.module, info.side) {
        (Some(m), Some(s)) => {
            let (s, o) = side(s);
            match info.synapse {
                Synapse::Prop => format!("bneuron_{s}_prop_{m}"),
                Synapse::Osc => format!("bneuron_{s}_osc_{m}"),
                Synapse::Ipsi => format!("muscle_{s}_{s}_{m}"),
                Synapse::Contra => format!("muscle_{s}_{o}_{m}"),
                Synapse::Turn | Synapse::Speed => return None,
            }
        }
        _ => match info.synapse {
            Synapse::Prop => "bneuron_prop".into(),
            Synapse::Osc => "bneuron_osc".into(),
            Synapse::Ipsi => "muscle_ipsi".into(),
            Synapse::Contra => "muscle_contra".into(),
            Synapse::Turn | Synapse::Speed => return None,
        },
    })
}

/// Read the checkpoint at `path` and convert its actor (NCAP or MLP).
pub fn import(path: &Path, options: ImportOptions) -> Result<WeightsFile, TonicError> {
    let dict = StateDict::read(path)?;
    convert(&dict, &path.display().to_string(), options)
}

/// Convert a state dict already read; `path` labels errors and provenance.
pub fn convert(
    dict: &StateDict,
    path: &str,
    options: ImportOptions,
) -> Result<WeightsFile, TonicError> {
    let prefix = PREFIXES
        .into_iter()
        .find(|p| dict.names().any(|n| n.starts_with(p)));
    match prefix {
        Some(prefix) => convert_ncap(dict, path, prefix, options),
        None if dict.get(MLP_FIRST).is_some() => convert_mlp(dict, path, options),
        None => {
            let found: Vec<&str> = dict.names().take(4).collect();
            Err(TonicError::Foreign {
                path: path.into(),
                count: dict.len(),
                found: if found.is_empty() {
                    "(none)".into()
                } else {
                    found.join(", ")
                },
            })
        }
    }
}

/// The NCAP swimmer, whose parameters sit under `prefix`.
fn convert_ncap(
    dict: &StateDict,
    path: &str,
    prefix: &str,
    options: ImportOptions,
) -> Result<WeightsFile, TonicError> {
    let key_error = |key: &str, message: String| TonicError::Key {
        path: path.into(),
        key: key.into(),
        message,
    };
    let ours: Vec<&str> = dict
        .names()
        .filter_map(|n| n.strip_prefix(prefix))
        .collect();
    for name in &ours {
        if name.contains("speed") || name.contains("turn") {
            return Err(key_error(
                &format!("{prefix}{name}"),
                "the reference's speed and turn inputs (its navigation controller) are not \
                 imported: our navigating circuit is driven by its own steering law \
                 (docs/navigate.md)"
                    .into(),
            ));
        }
    }
    let shared = [
        "bneuron_prop",
        "bneuron_osc",
        "muscle_ipsi",
        "muscle_contra",
    ];
    let sharing = if ours.iter().any(|n| shared.contains(n)) {
        Sharing::Shared
    } else {
        Sharing::Unshared
    };
    let joints = joint_count(dict, path, prefix, &ours, sharing, options.joints)?;
    let arch = Architecture {
        sharing,
        signs: options.signs,
        ..Architecture::SWIM
    };
    let mut weights =
        Weights::<HOST_CAPACITY>::constant(arch, joints.get()).map_err(|e| TonicError::Joints {
            path: path.into(),
            message: e.to_string(),
        })?;
    let mut raw = Vec::with_capacity(weights.param_count());
    let mut used = Vec::with_capacity(weights.param_count());
    for index in 0..weights.param_count() {
        let info = weights.param_info(index).map_err(|e| TonicError::Joints {
            path: path.into(),
            message: e.to_string(),
        })?;
        let Some(name) = reference_name(info) else {
            continue;
        };
        let key = format!("{prefix}{name}");
        let tensor = dict.get(&key).ok_or_else(|| {
            key_error(
                &key,
                format!(
                    "missing: a {} circuit of {} joints has it (the reference's ablations \
                     without proprioception or head oscillators are not imported)",
                    sharing,
                    joints.get()
                ),
            )
        })?;
        if tensor.dtype != DType::F32 {
            return Err(key_error(
                &key,
                format!(
                    "{} where the reference's float32 parameter belongs",
                    tensor.dtype.name()
                ),
            ));
        }
        let [value] = tensor.values[..] else {
            return Err(key_error(
                &key,
                format!(
                    "shape {:?}, not one value (a different architecture)",
                    tensor.shape
                ),
            ));
        };
        if !value.is_finite() {
            return Err(key_error(
                &key,
                format!("the weight is {value}, not finite"),
            ));
        }
        // Exact: the value was a float32 widened to f64.
        raw.push(value as f32);
        used.push(name);
    }
    if let Some(extra) = ours.iter().find(|n| !used.iter().any(|u| u == *n)) {
        return Err(key_error(
            &format!("{prefix}{extra}"),
            format!(
                "not a parameter of a {sharing} circuit of {} joints (a different architecture)",
                joints.get()
            ),
        ));
    }
    weights
        .write_params(&raw)
        .map_err(|e| key_error(prefix, e.to_string()))?;
    let policy = AnyPolicy::Ncap(NcapPolicy::new(weights, Oscillator::SWIM));
    let provenance = provenance(
        path,
        serde_json::json!({
            "prefix": prefix,
            "signs": options.signs.to_string(),
        }),
    );
    Ok(WeightsFile::from_policy(&policy, Task::Swim, provenance))
}

/// Where an imported file came from: the checkpoint and what was read from
/// it (`details`, an object), for the weights file's provenance; the
/// command overwrites `command` with its own command line.
fn provenance(path: &str, details: serde_json::Value) -> Provenance {
    let mut config = serde_json::json!({ "imported_from": "tonic", "checkpoint": path });
    if let (Some(c), serde_json::Value::Object(d)) = (config.as_object_mut(), details) {
        c.extend(d);
    }
    Provenance {
        algorithm: None,
        command: format!("ncap import tonic {path}"),
        seed: None,
        git_revision: None,
        config,
    }
}

/// One float32 tensor of `shape`, finite, as f32 values.
fn weights_of(
    dict: &StateDict,
    path: &str,
    key: &str,
    shape: &[usize],
) -> Result<Vec<f32>, TonicError> {
    let fail = |message: String| TonicError::Key {
        path: path.into(),
        key: key.into(),
        message,
    };
    let t = dict
        .get(key)
        .ok_or_else(|| fail("missing (a different architecture)".into()))?;
    if t.dtype != DType::F32 {
        return Err(fail(format!("{}, not float32", t.dtype.name())));
    }
    if t.shape != shape {
        return Err(fail(format!(
            "shape {:?} where {shape:?} follows from the layers before it",
            t.shape
        )));
    }
    if let Some(v) = t.values.iter().find(|v| !v.is_finite()) {
        return Err(fail(format!("a weight is {v}, not finite")));
    }
    // Exact: float32 values widened to f64.
    Ok(t.values.iter().map(|&v| v as f32).collect())
}

/// Tonic's MLP actor.
fn convert_mlp(
    dict: &StateDict,
    path: &str,
    options: ImportOptions,
) -> Result<WeightsFile, TonicError> {
    let shape_of = |key: &str| dict.get(key).map(|t| t.shape.clone());
    let Some([_, inputs]) = shape_of(MLP_FIRST).and_then(|s| <[usize; 2]>::try_from(s).ok()) else {
        return Err(TonicError::Key {
            path: path.into(),
            key: MLP_FIRST.into(),
            message: "not a matrix (a different architecture)".into(),
        });
    };
    let mut params = Vec::new();
    let mut sizes = vec![inputs];
    let mut used = Vec::new();
    let mut layer = 0;
    loop {
        let key = format!("actor.torso.model.{}.weight", 2 * layer);
        let Some(shape) = shape_of(&key) else { break };
        let out = match shape.as_slice() {
            [out, _] => *out,
            _ => 0,
        };
        let last = sizes[sizes.len() - 1];
        params.extend(weights_of(dict, path, &key, &[out, last])?);
        let bias = format!("actor.torso.model.{}.bias", 2 * layer);
        params.extend(weights_of(dict, path, &bias, &[out])?);
        used.extend([key, bias]);
        sizes.push(out);
        layer += 1;
    }
    let (head, activation) = if dict.get("actor.head.action_layer.0.weight").is_some() {
        ("actor.head.action_layer.0", Activation::Relu)
    } else {
        ("actor.head.loc_layer.0", Activation::Tanh)
    };
    let head_weight = format!("{head}.weight");
    let joints = match shape_of(&head_weight).as_deref() {
        Some([out, _]) => *out,
        Some(_) | None => {
            return Err(TonicError::Key {
                path: path.into(),
                key: head_weight,
                message: "missing or not a matrix: an MLP actor needs its head's mean layer                           (`actor.head.action_layer.0`, DDPG; `actor.head.loc_layer.0`, PPO)"
                    .into(),
            })
        }
    };
    let last = sizes[sizes.len() - 1];
    params.extend(weights_of(dict, path, &head_weight, &[joints, last])?);
    params.extend(weights_of(dict, path, &format!("{head}.bias"), &[joints])?);
    used.extend([head_weight.clone(), format!("{head}.bias")]);
    sizes.push(joints);
    if let Some(extra) = dict
        .names()
        .find(|n| n.starts_with("actor.torso.") && !used.iter().any(|u| u == n))
    {
        return Err(TonicError::Key {
            path: path.into(),
            key: extra.into(),
            message: "not a layer of a Linear-and-activation torso (a different architecture)"
                .into(),
        });
    }
    let fail = |message: String| TonicError::Joints {
        path: path.into(),
        message,
    };
    let n = Joints::new(joints).map_err(|e| fail(format!("the head's {joints} actions: {e}")))?;
    if let Some(g) = options.joints {
        if g != n {
            return Err(fail(format!(
                "the head gives {joints} actions, not the {} joints asked for (an MLP's sizes \
                 are fixed)",
                g.get()
            )));
        }
    }
    let layouts = [
        (Task::Swim, None),
        (Task::Swim, Some(TimeFeature::SWIM)),
        (Task::Navigate, None),
        (Task::Navigate, Some(TimeFeature::SWIM)),
    ];
    let Some(&(task, time_feature)) = layouts.iter().find(|(task, time)| {
        ObservationKind::Full { time: *time }.len(Scenario::new(*task, n)) == inputs
    }) else {
        return Err(fail(format!(
            "the actor reads {inputs} inputs, which is no {joints}-joint swimmer's observation \
             (swim: {}, navigate: {}, each one more with the time feature)",
            ObservationKind::Full { time: None }.len(Scenario::new(Task::Swim, n)),
            ObservationKind::Full { time: None }.len(Scenario::new(Task::Navigate, n)),
        )));
    };
    let activation = options.activation.unwrap_or(activation);
    let file = WeightsFile {
        format: crate::weights_file::FORMAT.into(),
        version: crate::weights_file::VERSION,
        joints,
        task,
        policy: PolicySpec::Mlp(MlpSpec {
            inputs,
            hidden: sizes[1..sizes.len() - 1].to_vec(),
            activation,
            time_feature,
            normaliser: None,
        }),
        effective: params.clone(),
        params,
        param_names: Vec::new(),
        provenance: provenance(
            path,
            serde_json::json!({
                "head": head,
                "activation": activation.to_string(),
                "activation_given": options.activation.is_some(),
            }),
        ),
    };
    // Build it once: every limit of our MLPs (widths, depth) is checked there.
    file.policy().map_err(|e| fail(e.to_string()))?;
    Ok(file)
}

/// The joint count: from the unshared keys or the normaliser's width,
/// checked against the caller's; the caller's alone for a bare shared
/// circuit.
fn joint_count(
    dict: &StateDict,
    path: &str,
    prefix: &str,
    ours: &[&str],
    sharing: Sharing,
    given: Option<Joints>,
) -> Result<Joints, TonicError> {
    let fail = |message: String| TonicError::Joints {
        path: path.into(),
        message,
    };
    // Unshared: every module has its ipsilateral muscle weights.
    let from_keys = match sharing {
        Sharing::Shared => None,
        Sharing::Unshared => {
            let modules = ours
                .iter()
                .filter_map(|n| n.strip_prefix("muscle_d_d_"))
                .filter_map(|i| i.parse::<usize>().ok())
                .max()
                .map(|m| m + 1)
                .ok_or_else(|| {
                    fail(format!(
                        "keys under `{prefix}` but none of the reference's muscle weights \
                         (`{prefix}muscle_ipsi` or `{prefix}muscle_d_d_0`)"
                    ))
                })?;
            Some(("its unshared weights", modules))
        }
    };
    // The normaliser sits beside the actor in a Tonic agent's state dict.
    let from_normaliser = match prefix.strip_suffix("actor.swimmer.params.") {
        Some(root) => {
            let key = format!("{root}observation_normalizer._mean");
            match dict.get(&key) {
                None => None,
                Some(t) => {
                    let width = t.values.len();
                    let n = (crate::joints::MIN..=crate::joints::MAX)
                        .find(|&n| {
                            let len = full_observation_len(n);
                            width == len || width == len + 1
                        })
                        .ok_or_else(|| {
                            fail(format!(
                                "`{key}` has {width} values, the width of no swimmer's \
                                 observation (N joint angles, 3(N + 1) body velocities, \
                                 perhaps the time feature)"
                            ))
                        })?;
                    Some(("its observation normaliser's width", n))
                }
            }
        }
        None => None,
    };
    let mut found: Option<(&str, usize)> = None;
    for source in [from_keys, from_normaliser].into_iter().flatten() {
        if let Some((what, n)) = found {
            if n != source.1 {
                return Err(fail(format!(
                    "{what} give {n} joints but {} gives {}",
                    source.0, source.1
                )));
            }
        }
        found = found.or(Some(source));
    }
    match (found, given) {
        (Some((what, n)), Some(g)) if g.get() != n => Err(fail(format!(
            "{what} give {n} joints, not the {} asked for: import at {n}, then transfer \
             (`ncap transfer`)",
            g.get()
        ))),
        (Some((_, n)), _) => Joints::new(n).map_err(|e| fail(e.to_string())),
        (None, Some(g)) => Ok(g),
        (None, None) => Err(fail(
            "a shared circuit does not say the body's joint count and the checkpoint has no \
             observation normaliser to tell it: give the joints (--joints N)"
                .into(),
        )),
    }
}
