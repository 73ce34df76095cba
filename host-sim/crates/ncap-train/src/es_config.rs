//! ES training configuration: the paper's defaults (SWIMMER.md §5), every
//! field settable from a flag or a JSON config file, validated before a run
//! starts.

use serde::{Deserialize, Serialize};

use crate::config::{bad, positive, ConfigError, PolicyConfig};
use crate::policy::{AnyPolicy, ObservationKind};
use crate::run::TrainError;
use crate::swimmer::{Scenario, Task, EPISODE_STEPS};

/// OpenAI-ES settings (SWIMMER.md §5). Defaults are the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EsConfig {
    /// Joints of the swimmer trained on.
    pub joints: usize,
    /// The task trained for (`swim`, the paper's; `navigate`, the Control
    /// Suite's target reaching).
    pub task: Task,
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
            task: Task::Swim,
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

impl EsConfig {
    /// The task and body it trains in, the joint count checked.
    pub fn scenario(&self) -> Result<Scenario, ConfigError> {
        crate::config::check_scenario(self.task, self.joints)
    }

    /// This configuration, checked ([`EsConfig::validate`]): what trainers take.
    pub fn validated(self) -> Result<crate::config::Valid<Self>, ConfigError> {
        crate::config::Valid::checked(self, Self::validate)
    }

    /// Check every field before a long run starts.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let scenario = self.scenario()?;
        if self.population < 2
            || self.population % 2 != 0
            || self.population > crate::limits::MAX_POPULATION
        {
            return Err(bad(
                "population",
                format!(
                    "= {} must be even and in 2..={} (candidates come in antithetic pairs)",
                    self.population,
                    crate::limits::MAX_POPULATION
                ),
            ));
        }
        positive("sigma", self.sigma)?;
        positive("lr", self.lr)?;
        if !(self.l2.is_finite() && self.l2 >= 0.0) {
            return Err(bad(
                "l2",
                format!(
                    "= {} must be a finite number >= 0",
                    crate::config::number(self.l2)
                ),
            ));
        }
        crate::limits::check(self.episode_steps, crate::limits::MAX_EPISODE_STEPS)
            .map_err(|m| bad("episode-steps", m))?;
        crate::limits::check(self.eval_episodes, crate::limits::MAX_TEST_EPISODES)
            .map_err(|m| bad("eval-episodes", m))?;
        match (self.generations, self.env_steps) {
            (Some(0), _) => return Err(bad("generations", "must be at least 1")),
            (Some(g), _) => {
                // Population and episode length are bounded above, so this
                // product cannot overflow; a budget past 1e10 steps (a year
                // of this machine) could never finish.
                let steps = g as f64 * (self.population * self.episode_steps) as f64;
                if steps > 1e10 {
                    return Err(bad(
                        "generations",
                        format!("= {g} means {steps:e} environment steps, past the limit of 1e10"),
                    ));
                }
            }
            (None, Some(e)) => {
                let per_gen = (self.population * self.episode_steps) as f64;
                if !e.is_finite() || e < per_gen || e > 1e10 {
                    return Err(bad(
                        "env-steps",
                        format!("= {} must lie in [one generation ({per_gen} steps = population x episode steps), 1e10]", crate::config::number(e)),
                    ));
                }
            }
            (None, None) => return Err(bad("generations", "or `env-steps` must be given")),
        }
        self.policy.validate()?;
        let params = self.policy.param_estimate(scenario, false);
        crate::config::check_footprint(&crate::limits::RunFootprint {
            weights_numbers: params,
            // θ and both Adam moments.
            checkpoint_numbers: 3 * params,
            metrics_rows: self.total_generations() as u64 + 1,
            // The population's candidates and noise, and the moments.
            memory_bytes: 4 * params * (2 * self.population as u64 + 4),
            action_log_bytes: 0,
        })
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

    /// The initial policy, from the seed. ES MLPs read joint angles,
    /// (navigate) `to_target` and body velocities, without time feature or
    /// normaliser; a navigating NCAP gets its command inputs and the fixed
    /// steering law.
    pub fn initial_policy(&self) -> Result<AnyPolicy, TrainError> {
        Ok(self.policy.initial_policy(
            self.scenario()?,
            ObservationKind::Full { time: None },
            self.seed,
        )?)
    }

    /// Number of trainable parameters.
    pub fn param_count(&self) -> Result<usize, TrainError> {
        Ok(self.initial_policy()?.params().len())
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

    /// A configuration's scenario is its task on its checked body, and a
    /// joint count out of range never becomes one.
    #[test]
    fn a_config_trains_in_its_scenario() {
        let c = EsConfig {
            joints: 8,
            task: Task::Navigate,
            ..Default::default()
        };
        c.clone().validated().unwrap();
        assert_eq!(
            c.scenario().unwrap(),
            Scenario::checked(Task::Navigate, 8).unwrap()
        );
        let e = EsConfig {
            joints: ncap_sim::joints::MAX + 1,
            ..Default::default()
        }
        .validated()
        .unwrap_err();
        assert_eq!(e.field, "joints");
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
        let mlp = PolicyConfig::mlp(&[], crate::policy::Activation::Tanh);
        assert_eq!(
            field(EsConfig {
                policy: mlp,
                ..Default::default()
            }),
            "hidden"
        );
    }
}
