//! NCAP as a policy: ncap-core's controller, f64 observations in, f64 actions out.

use ncap_core::{Controller, Oscillator, Weights};

use super::{ObservationKind, Parametric, Policy, PolicyError};

/// Module capacity of host-side controllers: every body the MJCF generator makes.
pub const HOST_CAPACITY: usize = 64;

/// The NCAP controller from ncap-core, as a [`Policy`].
#[derive(Debug, Clone)]
pub struct NcapPolicy {
    controller: Controller<HOST_CAPACITY>,
    angles: [f32; HOST_CAPACITY],
    actions: [f32; HOST_CAPACITY],
}

impl NcapPolicy {
    /// A policy from weights and an oscillator.
    pub fn new(weights: Weights<HOST_CAPACITY>, oscillator: Oscillator) -> Self {
        NcapPolicy {
            controller: Controller::new(weights, oscillator),
            angles: [0.0; HOST_CAPACITY],
            actions: [0.0; HOST_CAPACITY],
        }
    }

    /// The paper's initial controller for a `joints`-joint swimmer.
    pub fn swim(joints: usize) -> Result<Self, PolicyError> {
        Ok(NcapPolicy::new(Weights::swim(joints)?, Oscillator::SWIM))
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
        ObservationKind::JointAngles
    }

    fn reset(&mut self) {
        self.controller.reset();
    }

    fn act(&mut self, observation: &[f64], actions: &mut [f64]) -> Result<(), PolicyError> {
        let n = self.controller.modules();
        if observation.len() != n {
            return Err(PolicyError::Length {
                what: "observations",
                expected: n,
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
        for (a, &q) in self.angles.iter_mut().zip(observation) {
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
    fn params(&self) -> Vec<f32> {
        let w = self.controller.weights();
        let mut p = vec![0.0; w.param_count()];
        // Length matches param_count by construction.
        let _ = w.read_params(&mut p);
        p
    }

    fn set_params(&mut self, params: &[f32]) -> Result<(), PolicyError> {
        Ok(self.controller.write_params(params)?)
    }
}
