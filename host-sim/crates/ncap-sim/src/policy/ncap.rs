//! NCAP as a policy: ncap-core's controller, f64 observations in, f64 actions
//! out; for the navigate task with a steering law in front of it.

use ncap_core::{Controller, Oscillator, Steering, Weights};

use super::{ObservationKind, Parametric, Policy, PolicyError};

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
