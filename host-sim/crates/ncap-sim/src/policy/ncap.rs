//! NCAP as a policy: ncap-core's controller, f64 observations in, f64 actions
//! out; for the navigate task with a steering law in front of it.

use ncap_core::{
    Architecture, Controller, Oscillator, Sharing, SignConstraint, Steering, Waveform, Weights,
};
use serde::{Deserialize, Serialize};

use super::family::{FieldError, FileParts, PolicyFamily};
use super::{ObservationKind, Parametric, Policy, PolicyError};
use crate::joints::Joints;
use crate::swimmer::Task;

/// Module capacity of host-side controllers: every joint count there is
/// ([`crate::joints::MAX`], which is also the MJCF generator's range).
pub const HOST_CAPACITY: usize = crate::joints::MAX;

/// The NCAP controller from ncap-core, as a [`Policy`].
#[derive(Debug, Clone)]
pub struct NcapPolicy {
    controller: Controller<HOST_CAPACITY>,
    /// The steering law from `to_target` to the turn and speed commands
    /// (the navigate task); its parameters follow the circuit's in the flat
    /// parameter vector.
    steering: Option<Steering>,
    angles: [f32; HOST_CAPACITY],
    actions: [f32; HOST_CAPACITY],
}

impl NcapPolicy {
    /// A policy from weights and an oscillator.
    pub fn new(weights: Weights<HOST_CAPACITY>, oscillator: Oscillator) -> Self {
        NcapPolicy {
            controller: Controller::new(weights, oscillator),
            steering: None,
            angles: [0.0; HOST_CAPACITY],
            actions: [0.0; HOST_CAPACITY],
        }
    }

    /// The paper's initial controller for a `joints`-joint swimmer.
    pub fn swim(joints: usize) -> Result<Self, PolicyError> {
        Ok(NcapPolicy::new(Weights::swim(joints)?, Oscillator::SWIM))
    }

    /// This policy steering with `law`: it then reads the joint angles and
    /// `to_target` and sets its turn and speed commands from them every
    /// step. The circuit needs both inputs switched on.
    pub fn with_steering(mut self, law: Steering) -> Result<Self, PolicyError> {
        let a = self.controller.weights().architecture();
        if !(a.turn && a.speed) {
            return Err(PolicyError::Unsupported(
                "a steering law needs the circuit's turn and speed inputs switched on",
            ));
        }
        self.steering = Some(law);
        Ok(self)
    }

    /// The initial navigation controller: the paper's circuit with its turn
    /// and speed inputs at their initial weights (`+1`, `−1`), shared and
    /// sign-constrained, behind the fixed steering law.
    pub fn navigate(joints: usize) -> Result<Self, PolicyError> {
        let arch = ncap_core::Architecture {
            turn: true,
            speed: true,
            ..ncap_core::Architecture::SWIM
        };
        let w = Weights::constant(arch, joints)?;
        NcapPolicy::new(w, Oscillator::SWIM).with_steering(Steering::FIXED)
    }

    /// The steering law, if the policy steers to a target.
    pub fn steering(&self) -> Option<&Steering> {
        self.steering.as_ref()
    }

    /// The wrapped controller (unit activities, weights, oscillator).
    pub fn controller(&self) -> &Controller<HOST_CAPACITY> {
        &self.controller
    }

    /// The wrapped controller, mutable (commands, module count).
    pub fn controller_mut(&mut self) -> &mut Controller<HOST_CAPACITY> {
        &mut self.controller
    }
}

impl Policy for NcapPolicy {
    fn joints(&self) -> usize {
        self.controller.modules()
    }

    fn observation_kind(&self) -> ObservationKind {
        if self.steering.is_some() {
            ObservationKind::JointsToTarget
        } else {
            ObservationKind::JointAngles
        }
    }

    fn reset(&mut self) {
        self.controller.reset();
    }

    fn act(&mut self, observation: &[f64], actions: &mut [f64]) -> Result<(), PolicyError> {
        let n = self.controller.modules();
        let expected = n + if self.steering.is_some() { 2 } else { 0 };
        if observation.len() != expected {
            return Err(PolicyError::Length {
                what: "observations",
                expected,
                found: observation.len(),
            });
        }
        if actions.len() != n {
            return Err(PolicyError::Length {
                what: "actions",
                expected: n,
                found: actions.len(),
            });
        }
        // The controller runs in f32, as on the microcontroller.
        if let (Some(law), [x, y]) = (&self.steering, &observation[n..]) {
            self.controller.steer(law, [*x as f32, *y as f32])?;
        }
        for (a, &q) in self.angles.iter_mut().zip(&observation[..n]) {
            *a = q as f32;
        }
        self.controller
            .step(&self.angles[..n], &mut self.actions[..n])?;
        for (out, &a) in actions.iter_mut().zip(&self.actions[..n]) {
            *out = f64::from(a);
        }
        Ok(())
    }
}

impl Parametric for NcapPolicy {
    /// The circuit's raw parameters, then (when steering) the law's three.
    fn params(&self) -> Vec<f32> {
        let w = self.controller.weights();
        let mut p = vec![0.0; w.param_count()];
        // Length matches param_count by construction.
        let _ = w.read_params(&mut p);
        if let Some(law) = &self.steering {
            p.extend_from_slice(&law.params());
        }
        p
    }

    fn set_params(&mut self, params: &[f32]) -> Result<(), PolicyError> {
        let circuit = self.controller.weights().param_count();
        let expected = circuit + self.steering.map_or(0, |_| Steering::PARAMS);
        if params.len() != expected {
            return Err(PolicyError::ParamCount {
                policy: "this NCAP".into(),
                expected,
                found: params.len(),
            });
        }
        let (weights, law) = params.split_at(circuit);
        // Check the law first, so that on error nothing changes.
        let law = match (self.steering, law) {
            (Some(_), &[a, b, c]) => Some(Steering::new([a, b, c]).map_err(|_| {
                let index = law.iter().position(|v| !v.is_finite()).unwrap_or(0);
                PolicyError::NonFinite {
                    what: "parameter",
                    index: circuit + index,
                }
            })?),
            _ => None,
        };
        self.controller.write_params(weights)?;
        if law.is_some() {
            self.steering = law;
        }
        Ok(())
    }
}

/// The oscillator settings as a weights file stores them.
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

/// An NCAP circuit in a weights file: its architecture switches and
/// oscillator; `params` hold its raw weights (then the steering law's).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NcapSpec {
    /// `"shared"` or `"unshared"`.
    pub sharing: Sharing,
    /// `"constrained"` or `"unconstrained"`.
    pub signs: SignConstraint,
    /// Turn inputs present.
    pub turn: bool,
    /// Speed input present.
    pub speed: bool,
    /// Oscillator settings.
    pub oscillator: OscillatorSpec,
    /// A steering law from `to_target` drives the turn and speed inputs
    /// (navigate); its parameters end `params`.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub steering: bool,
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

impl PolicyFamily for NcapPolicy {
    type Spec = NcapSpec;

    fn spec(&self) -> NcapSpec {
        let a = self.controller.weights().architecture();
        NcapSpec {
            sharing: a.sharing,
            signs: a.signs,
            turn: a.turn,
            speed: a.speed,
            oscillator: OscillatorSpec::from(self.controller.oscillator()),
            steering: self.steering.is_some(),
        }
    }

    /// The circuit's sign-constrained weights, then the steering law's
    /// parameters (unconstrained: effective equals raw).
    fn effective(&self) -> Vec<f32> {
        let w = self.controller.weights();
        let mut e = vec![0.0; w.param_count()];
        // The length equals param_count, so this cannot fail.
        let _ = w.read_effective(&mut e);
        if let Some(law) = &self.steering {
            e.extend_from_slice(&law.params());
        }
        e
    }

    fn param_names(&self) -> Vec<String> {
        let mut names = ncap_param_names(self.controller.weights());
        if self.steering.is_some() {
            names.extend(STEERING_NAMES.iter().map(|n| n.to_string()));
        }
        names
    }

    fn from_file(file: FileParts<'_, NcapSpec>) -> Result<Self, FieldError> {
        let spec = file.spec;
        match (file.scenario.task(), spec.steering) {
            (Task::Swim, true) => {
                return Err(FieldError::new(
                    "policy.steering",
                    "a steering law needs the navigate task (`task`)",
                ))
            }
            (Task::Navigate, false) => {
                return Err(FieldError::new(
                    "policy.steering",
                    "an NCAP for the navigate task needs its steering law",
                ))
            }
            _ => {}
        }
        if spec.steering && !(spec.turn && spec.speed) {
            return Err(FieldError::new(
                "policy.steering",
                "a steering law needs the turn and speed inputs (`turn`, `speed`) on",
            ));
        }
        let arch = Architecture {
            sharing: spec.sharing,
            signs: spec.signs,
            turn: spec.turn,
            speed: spec.speed,
        };
        let o = spec.oscillator;
        let osc = Oscillator::new(o.waveform, o.period, o.width)
            .map_err(|e| FieldError::new("policy.oscillator", e.to_string()))?;
        let mut w = Weights::<HOST_CAPACITY>::constant(arch, file.scenario.joints())
            .map_err(|e| FieldError::new("joints", e.to_string()))?;
        let need = w.param_count();
        let law_params = if spec.steering { Steering::PARAMS } else { 0 };
        let params = file.params;
        if params.len() != need + law_params {
            return Err(FieldError::new(
                "params",
                format!(
                    "{} values, but this architecture at {} joints has {}",
                    params.len(),
                    file.scenario.joints(),
                    need + law_params
                ),
            ));
        }
        let (circuit, law) = params.split_at(need);
        w.write_params(circuit)
            .map_err(|e| FieldError::new("params", e.to_string()))?;
        let law = match law {
            &[a, b, c] => Some(
                Steering::new([a, b, c])
                    .map_err(|e| FieldError::new("params", format!("steering law: {e}")))?,
            ),
            _ => None,
        };
        let effective = file.effective;
        if let Some(i) =
            (need..params.len()).find(|&i| params[i].to_bits() != effective[i].to_bits())
        {
            return Err(FieldError::new(
                format!("effective[{i}]"),
                "a steering parameter's effective value equals its raw one",
            ));
        }
        let mut eff = vec![0.0; need];
        let _ = w.read_effective(&mut eff);
        for (i, (want, got)) in eff.iter().zip(effective).enumerate() {
            let info = w.param_info(i).ok();
            if let (Some(info), SignConstraint::Constrained) = (info, spec.signs) {
                if !info.synapse.sign().admits(*got) {
                    return Err(FieldError::new(
                        format!("effective[{i}]"),
                        format!(
                            "{got} has the wrong sign for an {:?} `{}` synapse",
                            info.synapse.sign(),
                            info.synapse.name()
                        ),
                    ));
                }
            }
            if want.to_bits() != got.to_bits() && !(*want == 0.0 && *got == 0.0) {
                return Err(FieldError::new(
                    format!("effective[{i}]"),
                    format!("{got} is not the constrained value {want} of params[{i}]"),
                ));
            }
        }
        let p = NcapPolicy::new(w, osc);
        match law {
            Some(law) => p
                .with_steering(law)
                .map_err(|e| FieldError::new("policy.steering", e.to_string())),
            None => Ok(p),
        }
    }

    fn label(&self) -> String {
        let a = self.controller.weights().architecture();
        format!(
            "NCAP {}/{} ({} params)",
            a.sharing,
            a.signs,
            self.params().len()
        )
    }

    /// NCAP adds or removes modules; shared weights are unchanged.
    fn adapt(&self, joints: Joints) -> Result<Self, PolicyError> {
        let mut p = self.clone();
        p.controller_mut().set_modules(joints.get())?;
        Ok(p)
    }
}
