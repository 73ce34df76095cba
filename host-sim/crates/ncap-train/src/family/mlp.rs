//! The MLP baselines' training switches: hidden widths and activation. An
//! MLP trains under ES, PPO and DDPG; under RL it ends in tanh and reads the
//! observation as the run's `mlp_actor_input` says.

use serde::{Deserialize, Serialize};

use super::{Switches, TrainFamily};
use crate::config::ConfigError;
use crate::policy::{Activation, MlpPolicy, ObservationKind, PolicyError, TimeFeature};
use crate::rl::actor::{ActorNet, MlpActorInput};
use crate::rl::nn::{MlpLayout, Output};
use crate::run::TrainError;
use crate::swimmer::Scenario;

/// An MLP on joint angles and body velocities (and, for RL, the time
/// feature).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpConfig {
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Hidden activation.
    pub activation: Activation,
}

impl Default for MlpConfig {
    /// The paper's MLP(64, 64) with tanh (a trainer may default otherwise).
    fn default() -> Self {
        MlpConfig {
            hidden: vec![64, 64],
            activation: Activation::Tanh,
        }
    }
}

impl TrainFamily for MlpPolicy {
    type Config = MlpConfig;
    const SWITCHES: &'static [&'static str] = &["hidden", "activation"];
    const DIFFERENTIABLE: bool = true;

    fn with_switches(c: MlpConfig, s: &Switches) -> MlpConfig {
        MlpConfig {
            hidden: s.hidden.clone().unwrap_or(c.hidden),
            activation: s.activation.unwrap_or(c.activation),
        }
    }

    fn validate(c: &MlpConfig) -> Result<(), ConfigError> {
        crate::config::check_widths("hidden", &c.hidden)
    }

    /// Exact: weights and biases of every layer.
    fn param_estimate(c: &MlpConfig, scenario: Scenario, time: bool) -> u64 {
        let inputs = scenario.full_observation_len() + usize::from(time);
        let mut sizes = vec![inputs];
        sizes.extend_from_slice(&c.hidden);
        sizes.push(scenario.joints());
        sizes
            .windows(2)
            .map(|w| (w[0] as u64) * (w[1] as u64) + w[1] as u64)
            .sum()
    }

    /// It reads the full `observation`, initialised like PyTorch's
    /// `nn.Linear` from `seed`.
    fn initial(
        c: &MlpConfig,
        scenario: Scenario,
        observation: ObservationKind,
        seed: u64,
    ) -> Result<MlpPolicy, PolicyError> {
        let ObservationKind::Full { time } = observation else {
            return Err(PolicyError::Unsupported(
                "an MLP reads the full observation",
            ));
        };
        let inputs = observation.len(scenario);
        Ok(
            MlpPolicy::new(inputs, &c.hidden, scenario.joints(), c.activation, seed)?
                .with_time_feature(time),
        )
    }

    fn actor(
        p: &MlpPolicy,
        time: TimeFeature,
        input: MlpActorInput,
    ) -> Result<ActorNet, TrainError> {
        Ok(ActorNet::Mlp {
            layout: MlpLayout::new(p.sizes().to_vec(), p.activation(), Output::Tanh),
            time,
            input,
        })
    }
}
