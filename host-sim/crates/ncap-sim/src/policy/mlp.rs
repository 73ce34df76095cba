//! MLP policies for the baselines: configurable hidden sizes and activation,
//! a tanh output squashing actions into [−1, 1], and one flat f32 parameter
//! vector (layer by layer: weights row-major `[out][in]`, then biases).
//!
//! An MLP trained by PPO or DDPG also reads Tonic's time feature and
//! normalises its observation with the statistics it was trained with
//! ([`Normaliser`]); both are part of the policy, so a weights file runs
//! exactly as trained.
//!
//! f32 throughout and `libm::tanhf` (not std's), so the same forward pass on a
//! microcontroller gives the same bits.

use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use super::family::{FieldError, FileParts, PolicyFamily};
use super::{ObservationKind, Parametric, Policy, PolicyError, TimeFeature};
use crate::joints::Joints;

/// Hidden-layer nonlinearity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Activation {
    /// `tanh` (the PPO baseline's choice).
    Tanh,
    /// `max(x, 0)` (the DDPG baseline's choice).
    Relu,
}

ncap_core::named!(Activation, "activation", {
    Tanh => "tanh",
    Relu => "relu",
});
ncap_core::named_serde!(Activation);

impl Activation {
    /// The activation applied in f32 (`libm::tanhf`, so host and MCU agree).
    pub fn apply(self, x: f32) -> f32 {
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

/// Tonic's `MeanStd` observation normaliser as the policy applies it:
/// `(x − mean) / std` per component, in f32. The statistics are learnt
/// during training (the trainers' observation normaliser) and frozen here.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normaliser {
    /// Per-component mean.
    pub mean: Vec<f32>,
    /// Per-component standard deviation (Tonic floors it at 0.01).
    pub std: Vec<f32>,
}

impl Normaliser {
    /// Check lengths and values: finite means, finite positive deviations.
    pub fn validate(&self, inputs: usize) -> Result<(), PolicyError> {
        if self.mean.len() != inputs || self.std.len() != inputs {
            return Err(PolicyError::Normaliser(format!(
                "{} means and {} deviations for {inputs} inputs",
                self.mean.len(),
                self.std.len()
            )));
        }
        if let Some(i) = self.mean.iter().position(|m| !m.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "normaliser mean",
                index: i,
            });
        }
        if let Some(i) = self.std.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(PolicyError::Normaliser(format!(
                "std {i} must be finite and > 0"
            )));
        }
        Ok(())
    }

    /// Normalise one value (component `i`).
    #[inline]
    pub fn apply(&self, i: usize, x: f32) -> f32 {
        (x - self.mean[i]) / self.std[i]
    }
}

/// Parameters of an MLP with these layer widths, initialised like PyTorch's
/// `nn.Linear` (weights and biases uniform in ±1/√fan_in), layer by layer in
/// the flat order (weights row-major `[out][in]`, then biases), from `seed`.
pub fn linear_init(sizes: &[usize], seed: u64) -> Vec<f32> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut params = Vec::with_capacity(MlpPolicy::param_count_for(sizes));
    for w in sizes.windows(2) {
        let bound = 1.0 / (w[0] as f64).sqrt();
        for _ in 0..(w[0] * w[1] + w[1]) {
            let u = crate::random::unit_f64(&mut rng);
            params.push(((2.0 * u - 1.0) * bound) as f32);
        }
    }
    params
}

/// A multi-layer perceptron policy.
#[derive(Debug, Clone)]
pub struct MlpPolicy {
    joints: usize,
    /// Layer widths: input, hidden…, output.
    sizes: Vec<usize>,
    activation: Activation,
    params: Vec<f32>,
    time: Option<TimeFeature>,
    normaliser: Option<Normaliser>,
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
        use crate::limits::{MAX_DEPTH, MAX_WIDTH};
        let widths_ok = |w: usize| (1..=MAX_WIDTH).contains(&w);
        if !widths_ok(inputs)
            || !widths_ok(joints)
            || hidden.len() > MAX_DEPTH
            || !hidden.iter().all(|&w| widths_ok(w))
        {
            return Err(PolicyError::Shape {
                inputs,
                hidden: hidden.to_vec(),
                outputs: joints,
                max_width: MAX_WIDTH,
                max_depth: MAX_DEPTH,
            });
        }
        let mut sizes = vec![inputs];
        sizes.extend_from_slice(hidden);
        sizes.push(joints);
        let params = linear_init(&sizes, seed);
        let widest = sizes.iter().copied().max().unwrap_or(0);
        Ok(MlpPolicy {
            joints,
            sizes,
            activation,
            params,
            time: None,
            normaliser: None,
            scratch: [vec![0.0; widest], vec![0.0; widest]],
        })
    }

    /// Read Tonic's time feature as the last observation component (RL
    /// policies); the input width must already count it.
    pub fn with_time_feature(mut self, time: Option<TimeFeature>) -> Self {
        self.time = time;
        self
    }

    /// Normalise observations with frozen statistics (RL policies).
    pub fn with_normaliser(mut self, normaliser: Option<Normaliser>) -> Result<Self, PolicyError> {
        if let Some(n) = &normaliser {
            n.validate(self.sizes[0])?;
        }
        self.normaliser = normaliser;
        Ok(self)
    }

    /// The time feature it reads, if any.
    pub fn time_feature(&self) -> Option<TimeFeature> {
        self.time
    }

    /// The observation normaliser, if any.
    pub fn normaliser(&self) -> Option<&Normaliser> {
        self.normaliser.as_ref()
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
        ObservationKind::Full { time: self.time }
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
        for (i, (x, &o)) in a.iter_mut().zip(observation).enumerate() {
            // The observation reaches the network as f32 (as in Tonic, which
            // stores observations in float32), then is normalised in f32.
            *x = match &self.normaliser {
                Some(n) => n.apply(i, o as f32),
                None => o as f32,
            };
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
}

impl Parametric for MlpPolicy {
    fn params(&self) -> Vec<f32> {
        self.params.clone()
    }

    fn set_params(&mut self, params: &[f32]) -> Result<(), PolicyError> {
        if params.len() != self.params.len() {
            return Err(PolicyError::ParamCount {
                policy: format!("MLP {:?}", self.sizes),
                expected: self.params.len(),
                found: params.len(),
            });
        }
        if let Some(i) = params.iter().position(|p| !p.is_finite()) {
            return Err(PolicyError::NonFinite {
                what: "parameter",
                index: i,
            });
        }
        self.params.copy_from_slice(params);
        Ok(())
    }
}

/// An MLP in a weights file: its shape and what it reads; `params` hold
/// its layers as [`MlpPolicy`] orders them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpSpec {
    /// Observation length.
    pub inputs: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Hidden activation.
    pub activation: Activation,
    /// Tonic's time feature as the last input (RL-trained MLPs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_feature: Option<TimeFeature>,
    /// Frozen observation normaliser (RL-trained MLPs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normaliser: Option<Normaliser>,
}

impl PolicyFamily for MlpPolicy {
    type Spec = MlpSpec;

    fn spec(&self) -> MlpSpec {
        let sizes = &self.sizes;
        MlpSpec {
            inputs: sizes[0],
            hidden: sizes[1..sizes.len() - 1].to_vec(),
            activation: self.activation,
            time_feature: self.time,
            normaliser: self.normaliser.clone(),
        }
    }

    fn from_file(file: FileParts<'_, MlpSpec>) -> Result<Self, FieldError> {
        let MlpSpec {
            inputs,
            hidden,
            activation,
            time_feature,
            normaliser,
        } = file.spec;
        let observed = ObservationKind::Full {
            time: *time_feature,
        }
        .len(file.scenario);
        if *inputs != observed {
            return Err(FieldError::new(
                "policy.inputs",
                format!(
                    "{inputs}, but a {}-joint swimmer's observation has {observed} values",
                    file.scenario.joints()
                ),
            ));
        }
        if let Some(t) = time_feature {
            if t.horizon == 0 {
                return Err(FieldError::new(
                    "policy.time_feature.horizon",
                    "must be at least 1",
                ));
            }
        }
        // Check the count the shape implies against the values the file
        // holds before allocating the network: a short file must not make
        // us reserve memory for a huge one.
        crate::limits::check_widths(hidden).map_err(|m| FieldError::new("policy.hidden", m))?;
        let mut sizes = vec![*inputs];
        sizes.extend_from_slice(hidden);
        sizes.push(file.scenario.joints());
        let expected = MlpPolicy::param_count_for(&sizes);
        if expected != file.params.len() {
            return Err(FieldError::new(
                "params",
                format!(
                    "{} values, but an MLP {sizes:?} has {expected}",
                    file.params.len()
                ),
            ));
        }
        let mut p = MlpPolicy::new(*inputs, hidden, file.scenario.joints(), *activation, 0)
            .map_err(|e| FieldError::new("policy", e.to_string()))?
            .with_time_feature(*time_feature)
            .with_normaliser(normaliser.clone())
            .map_err(|e| FieldError::new("policy.normaliser", e.to_string()))?;
        p.set_params(file.params)
            .map_err(|e| FieldError::new("params", e.to_string()))?;
        if file.effective != file.params {
            return Err(FieldError::new(
                "effective",
                "an MLP's effective values must equal params",
            ));
        }
        Ok(p)
    }

    fn label(&self) -> String {
        let s = &self.sizes;
        format!(
            "MLP {:?} {} ({} params)",
            &s[1..s.len() - 1],
            self.activation,
            self.params.len()
        )
    }

    /// An MLP's input and output sizes are fixed by its body.
    fn adapt(&self, joints: Joints) -> Result<Self, PolicyError> {
        let joints = joints.get();
        if self.joints == joints {
            Ok(self.clone())
        } else {
            Err(PolicyError::Joints {
                policy: "an MLP",
                trained: self.joints,
                asked: joints,
                why: "its input and output sizes are fixed",
            })
        }
    }
}
