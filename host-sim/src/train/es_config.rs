//! ES training configuration: the paper's defaults, every field settable from
//! a flag or a JSON config file, validated before a run starts.

use serde::{Deserialize, Serialize};

use crate::policy::{Activation, MlpPolicy, NcapPolicy, HOST_CAPACITY};
use crate::swimmer::mjcf::{MAX_JOINTS, MIN_JOINTS};
use crate::swimmer::EPISODE_STEPS;
use crate::weights_file::{architecture, LoadedPolicy, SharingName, SignsName};

/// NCAP initialisation names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum InitName {
    /// Magnitude 1 with correct signs (the paper's default).
    Constant,
    /// Magnitudes uniform in [0, 1).
    Uniform,
}

/// Which policy to train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum PolicyConfig {
    /// NCAP with its ablation switches.
    Ncap {
        /// Weight sharing.
        sharing: SharingName,
        /// Sign constraints.
        signs: SignsName,
        /// Initialisation.
        init: InitName,
    },
    /// An MLP on the full observation (joint angles + body velocities).
    Mlp {
        /// Hidden widths.
        hidden: Vec<usize>,
        /// Hidden activation.
        activation: Activation,
    },
}

impl Default for PolicyConfig {
    fn default() -> Self {
        PolicyConfig::Ncap {
            sharing: SharingName::Shared,
            signs: SignsName::Constrained,
            init: InitName::Constant,
        }
    }
}

/// OpenAI-ES settings (SWIMMER.md §5). Defaults are the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EsConfig {
    /// Joints of the swimmer trained on.
    pub joints: usize,
    /// Candidates per generation (antithetic pairs, so even).
    pub population: usize,
    /// Noise standard deviation σ.
    pub sigma: f64,
    /// Adam learning rate.
    pub lr: f64,
    /// L2 weight decay, added to the gradient (PyTorch style).
    pub l2: f64,
    /// Budget in generations (takes precedence over `env_steps`).
    pub generations: Option<usize>,
    /// Budget in training environment steps (the paper's is 5e7); the run
    /// stops at the last whole generation within it.
    pub env_steps: Option<f64>,
    /// Master seed: initial weights, noise and episode starts derive from it.
    pub seed: u64,
    /// Control steps per training episode.
    pub episode_steps: usize,
    /// Episodes used to evaluate the mean policy after each generation
    /// (fixed seeds, the same every generation, so the curve is comparable).
    pub eval_episodes: usize,
    /// The policy.
    pub policy: PolicyConfig,
}

impl Default for EsConfig {
    fn default() -> Self {
        EsConfig {
            joints: 5,
            population: 256,
            sigma: 0.02,
            lr: 0.01,
            l2: 0.005,
            generations: None,
            env_steps: Some(5e7),
            seed: 0,
            episode_steps: EPISODE_STEPS,
            eval_episodes: 5,
            policy: PolicyConfig::default(),
        }
    }
}

/// A configuration value that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid ES configuration: `{field}` {message}")]
pub struct ConfigError {
    /// The field (as flag and config key).
    pub field: &'static str,
    /// What is wrong.
    pub message: String,
}

fn bad(field: &'static str, message: impl Into<String>) -> ConfigError {
    ConfigError {
        field,
        message: message.into(),
    }
}

impl EsConfig {
    /// Check every field before a long run starts.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(MIN_JOINTS..=MAX_JOINTS.min(HOST_CAPACITY)).contains(&self.joints) {
            return Err(bad(
                "joints",
                format!("= {} is outside {MIN_JOINTS}..={MAX_JOINTS}", self.joints),
            ));
        }
        if self.population < 2 || self.population % 2 != 0 {
            return Err(bad(
                "population",
                format!(
                    "= {} must be even and at least 2 (candidates come in antithetic pairs)",
                    self.population
                ),
            ));
        }
        let positive = |field, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(bad(field, format!("= {v} must be a finite number > 0")))
            }
        };
        positive("sigma", self.sigma)?;
        positive("lr", self.lr)?;
        if !(self.l2.is_finite() && self.l2 >= 0.0) {
            return Err(bad(
                "l2",
                format!("= {} must be a finite number >= 0", self.l2),
            ));
        }
        if self.episode_steps == 0 {
            return Err(bad("episode-steps", "must be at least 1"));
        }
        if self.eval_episodes == 0 {
            return Err(bad("eval-episodes", "must be at least 1"));
        }
        match (self.generations, self.env_steps) {
            (Some(0), _) => return Err(bad("generations", "must be at least 1")),
            (Some(_), _) => {}
            (None, Some(e)) => {
                let per_gen = (self.population * self.episode_steps) as f64;
                if !e.is_finite() || e < per_gen {
                    return Err(bad(
                        "env-steps",
                        format!("= {e} is less than one generation ({per_gen} steps = population x episode steps)"),
                    ));
                }
            }
            (None, None) => return Err(bad("generations", "or `env-steps` must be given")),
        }
        if let PolicyConfig::Mlp { hidden, .. } = &self.policy {
            if hidden.is_empty() || hidden.contains(&0) {
                return Err(bad(
                    "hidden",
                    format!("= {hidden:?} needs one or more positive widths"),
                ));
            }
        }
        Ok(())
    }

    /// Generations the budget allows.
    pub fn total_generations(&self) -> usize {
        match (self.generations, self.env_steps) {
            (Some(g), _) => g,
            (None, Some(e)) => {
                ((e / (self.population * self.episode_steps) as f64).floor() as usize).max(1)
            }
            (None, None) => 1,
        }
    }

    /// Environment steps one generation uses for training.
    pub fn steps_per_generation(&self) -> u64 {
        (self.population * self.episode_steps) as u64
    }

    /// The initial policy, from the seed.
    pub fn initial_policy(&self) -> Result<LoadedPolicy, crate::policy::PolicyError> {
        match &self.policy {
            PolicyConfig::Ncap {
                sharing,
                signs,
                init,
            } => {
                let arch = architecture(*sharing, *signs, false, false);
                let init = match init {
                    InitName::Constant => ncap_core::Init::Constant,
                    InitName::Uniform => ncap_core::Init::Uniform,
                };
                let w =
                    ncap_core::Weights::<HOST_CAPACITY>::new(arch, self.joints, init, self.seed)?;
                Ok(LoadedPolicy::Ncap(NcapPolicy::new(
                    w,
                    ncap_core::Oscillator::SWIM,
                )))
            }
            PolicyConfig::Mlp { hidden, activation } => {
                let inputs = self.joints + 3 * (self.joints + 1);
                let p = MlpPolicy::new(inputs, hidden, self.joints, *activation, self.seed)?;
                Ok(LoadedPolicy::Mlp(p))
            }
        }
    }

    /// Number of trainable parameters.
    pub fn param_count(&self) -> Result<usize, crate::policy::PolicyError> {
        let mut p = self.initial_policy()?;
        Ok(p.as_policy().params().len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let c = EsConfig::default();
        c.validate().unwrap();
        assert_eq!(
            (c.population, c.sigma, c.lr, c.l2),
            (256, 0.02, 0.01, 0.005)
        );
        // 5e7 / (256 x 1000) = 195.3 -> 195 whole generations.
        assert_eq!(c.total_generations(), 195);
        assert_eq!(c.param_count().unwrap(), 4);
    }

    #[test]
    fn bad_values_name_their_field() {
        let field = |c: EsConfig| c.validate().unwrap_err().field;
        assert_eq!(
            field(EsConfig {
                population: 255,
                ..Default::default()
            }),
            "population"
        );
        assert_eq!(
            field(EsConfig {
                population: 0,
                ..Default::default()
            }),
            "population"
        );
        assert_eq!(
            field(EsConfig {
                sigma: 0.0,
                ..Default::default()
            }),
            "sigma"
        );
        assert_eq!(
            field(EsConfig {
                sigma: f64::NAN,
                ..Default::default()
            }),
            "sigma"
        );
        assert_eq!(
            field(EsConfig {
                lr: -1.0,
                ..Default::default()
            }),
            "lr"
        );
        assert_eq!(
            field(EsConfig {
                l2: f64::INFINITY,
                ..Default::default()
            }),
            "l2"
        );
        assert_eq!(
            field(EsConfig {
                joints: 0,
                ..Default::default()
            }),
            "joints"
        );
        assert_eq!(
            field(EsConfig {
                generations: Some(0),
                ..Default::default()
            }),
            "generations"
        );
        assert_eq!(
            field(EsConfig {
                env_steps: Some(10.0),
                ..Default::default()
            }),
            "env-steps"
        );
        assert_eq!(
            field(EsConfig {
                env_steps: None,
                ..Default::default()
            }),
            "generations"
        );
        let mlp = PolicyConfig::Mlp {
            hidden: vec![],
            activation: Activation::Tanh,
        };
        assert_eq!(
            field(EsConfig {
                policy: mlp,
                ..Default::default()
            }),
            "hidden"
        );
    }
}
