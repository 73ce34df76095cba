//! MLP policies for the baselines: configurable hidden sizes and activation,
//! a tanh output squashing actions into [−1, 1], and one flat f32 parameter
//! vector (layer by layer: weights row-major `[out][in]`, then biases).
//!
//! f32 throughout and `libm::tanhf` (not std's), so the same forward pass on a
//! microcontroller gives the same bits.

use rand::SeedableRng;

use super::{ObservationKind, Policy, PolicyError};

/// Hidden-layer nonlinearity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// `tanh` (the PPO baseline's choice).
    Tanh,
    /// `max(x, 0)` (the DDPG baseline's choice).
    Relu,
}

impl Activation {
    fn apply(self, x: f32) -> f32 {
        match self {
            Activation::Tanh => libm::tanhf(x),
            Activation::Relu => {
                if x > 0.0 {
                    x
                } else {
                    0.0
                }
            }
        }
    }
}

/// A multi-layer perceptron policy.
#[derive(Debug, Clone)]
pub struct MlpPolicy {
    joints: usize,
    /// Layer widths: input, hidden…, output.
    sizes: Vec<usize>,
    activation: Activation,
    params: Vec<f32>,
    scratch: [Vec<f32>; 2],
}

impl MlpPolicy {
    /// Number of parameters of an MLP with these layer widths.
    pub fn param_count_for(sizes: &[usize]) -> usize {
        sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }

    /// An MLP from `inputs` observations through `hidden` layers to `joints`
    /// actions, initialised like PyTorch's `nn.Linear` (weights and biases
    /// uniform in ±1/√fan_in) from `seed`.
    pub fn new(
        inputs: usize,
        hidden: &[usize],
        joints: usize,
        activation: Activation,
        seed: u64,
    ) -> Result<Self, PolicyError> {
        if inputs == 0 || joints == 0 || hidden.contains(&0) {
            return Err(PolicyError::Params(format!(
                "layer widths must be positive: {inputs} → {hidden:?} → {joints}"
            )));
        }
        let mut sizes = vec![inputs];
        sizes.extend_from_slice(hidden);
        sizes.push(joints);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut params = Vec::with_capacity(Self::param_count_for(&sizes));
        for w in sizes.windows(2) {
            let bound = 1.0 / (w[0] as f64).sqrt();
            for _ in 0..(w[0] * w[1] + w[1]) {
                let u = crate::random::unit_f64(&mut rng);
                params.push(((2.0 * u - 1.0) * bound) as f32);
            }
        }
        let widest = sizes.iter().copied().max().unwrap_or(0);
        Ok(MlpPolicy {
            joints,
            sizes,
            activation,
            params,
            scratch: [vec![0.0; widest], vec![0.0; widest]],
        })
    }

    /// Layer widths, input first.
    pub fn sizes(&self) -> &[usize] {
        &self.sizes
    }

    /// The hidden activation.
    pub fn activation(&self) -> Activation {
        self.activation
    }
}

impl Policy for MlpPolicy {
    fn joints(&self) -> usize {
        self.joints
    }

    fn observation_kind(&self) -> ObservationKind {
        ObservationKind::Full
    }

    fn reset(&mut self) {}

    fn act(&mut self, observation: &[f64], actions: &mut [f64]) -> Result<(), PolicyError> {
        let inputs = self.sizes[0];
        if observation.len() != inputs {
            return Err(PolicyError::Length {
                what: "observations",
                expected: inputs,
                found: observation.len(),
            });
        }
        if actions.len() != self.joints {
            return Err(PolicyError::Length {
                what: "actions",
                expected: self.joints,
                found: actions.len(),
            });
        }
        let [a, b] = &mut self.scratch;
        for (x, &o) in a.iter_mut().zip(observation) {
            *x = o as f32;
        }
        let mut offset = 0;
        let layers = self.sizes.len() - 1;
        for (layer, w) in self.sizes.windows(2).enumerate() {
            let (fan_in, fan_out) = (w[0], w[1]);
            let weights = &self.params[offset..offset + fan_in * fan_out];
            let biases =
                &self.params[offset + fan_in * fan_out..offset + fan_in * fan_out + fan_out];
            offset += fan_in * fan_out + fan_out;
            let last = layer + 1 == layers;
            for (o, (row, bias)) in b[..fan_out]
                .iter_mut()
                .zip(weights.chunks_exact(fan_in).zip(biases))
            {
                let z = row
                    .iter()
                    .zip(&a[..fan_in])
                    .fold(*bias, |acc, (w, x)| acc + w * x);
                *o = if last {
                    libm::tanhf(z)
                } else {
                    self.activation.apply(z)
                };
            }
            std::mem::swap(a, b);
        }
        for (out, &y) in actions.iter_mut().zip(&a[..self.joints]) {
            *out = f64::from(y);
        }
        Ok(())
    }

    fn params(&self) -> Vec<f32> {
        self.params.clone()
    }

    fn set_params(&mut self, params: &[f32]) -> Result<(), PolicyError> {
        if params.len() != self.params.len() {
            return Err(PolicyError::Params(format!(
                "MLP {:?} has {} parameters, got {}",
                self.sizes,
                self.params.len(),
                params.len()
            )));
        }
        if let Some(i) = params.iter().position(|p| !p.is_finite()) {
            return Err(PolicyError::Params(format!("parameter {i} is not finite")));
        }
        self.params.copy_from_slice(params);
        Ok(())
    }
}
