//! DDPG settings: Tonic's defaults as the paper ran them (SWIMMER.md §5,
//! §7), every field settable from a flag or a JSON config file, validated
//! before a run starts.

use serde::{Deserialize, Serialize};

use super::actor::MlpActorInput;
use super::ppo_config::{check_budget, check_common};
use super::test_protocol::TestProtocol;
use crate::config::{bad, positive, within, ConfigError, PolicyConfig};
use crate::policy::Activation;
use crate::swimmer::{Scenario, Task, EPISODE_STEPS};

/// Largest replay buffer accepted: 1e7 transitions (≈ 2.2 GB at N = 5).
pub const MAX_REPLAY: usize = 10_000_000;

/// DDPG settings. Defaults are the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DdpgConfig {
    /// Joints of the swimmer trained on.
    pub joints: usize,
    /// The task trained for (`swim`, or `navigate`: NCAP then trains its
    /// steering law with the circuit).
    pub task: Task,
    /// Budget in environment steps.
    pub env_steps: f64,
    /// Master seed: initial weights, exploration, replay sampling and
    /// episode starts derive from it.
    pub seed: u64,
    /// The actor (an MLP actor ends in tanh).
    pub policy: PolicyConfig,
    /// What an MLP actor (and its target) reads: `raw` observations (the
    /// reference's; only the critics normalise) or `normalised` ones (this
    /// project's before stop 23).
    pub mlp_actor_input: MlpActorInput,
    /// Replay capacity in transitions.
    pub replay_size: usize,
    /// Transitions per batch (drawn uniformly, with replacement).
    pub batch_size: usize,
    /// Batches per update.
    pub batch_iterations: usize,
    /// Environment steps before the first update.
    pub steps_before_batches: u64,
    /// Environment steps between updates.
    pub steps_between_batches: u64,
    /// Discount γ.
    pub discount: f64,
    /// Adam learning rate of the actor.
    pub actor_lr: f64,
    /// Adam learning rate of the critic.
    pub critic_lr: f64,
    /// Polyak coefficient τ of the target networks, applied after every batch.
    pub target_coeff: f64,
    /// σ of the Gaussian exploration noise (actions clipped to [−1, 1]).
    pub exploration_noise: f64,
    /// Uniformly random actions until this step (inclusive, as Tonic).
    pub random_steps: u64,
    /// Critic hidden widths (on the observation and the action).
    pub critic_hidden: Vec<usize>,
    /// Critic hidden activation.
    pub critic_activation: Activation,
    /// Control steps per episode (the time limit).
    pub episode_steps: usize,
    /// Environment steps between test evaluations (Tonic's epoch).
    pub epoch_steps: u64,
    /// Test episodes of the deterministic policy per evaluation.
    pub test_episodes: usize,
    /// The test that draws the curve: `tonic` (the reference's: a separate
    /// continuing episode stream, greedy actions) or `fixed` (the fixed
    /// evaluation episodes).
    pub test_protocol: TestProtocol,
}

impl Default for DdpgConfig {
    fn default() -> Self {
        DdpgConfig {
            joints: 5,
            task: Task::Swim,
            env_steps: 5e6,
            seed: 0,
            policy: PolicyConfig::default(),
            mlp_actor_input: MlpActorInput::Raw,
            replay_size: 1_000_000,
            batch_size: 100,
            batch_iterations: 50,
            steps_before_batches: 10_000,
            steps_between_batches: 50,
            discount: 0.99,
            actor_lr: 1e-3,
            critic_lr: 1e-3,
            target_coeff: 0.005,
            exploration_noise: 0.1,
            random_steps: 20_000,
            critic_hidden: vec![256, 256],
            critic_activation: Activation::Relu,
            episode_steps: EPISODE_STEPS,
            epoch_steps: 20_000,
            test_episodes: 5,
            test_protocol: TestProtocol::Tonic,
        }
    }
}

/// A checkpoint's configuration, read as the binary that wrote it meant it:
/// checkpoints from before the test protocol was a field (stop 19) ran the
/// `fixed` test, and those from before the MLP actor's input was one (stop
/// 23) ran MLP actors on normalised observations, so a missing field there
/// means that.
pub fn legacy_checkpoint_config<'de, D>(d: D) -> Result<DdpgConfig, D::Error>
where
    D: serde::Deserializer<'de>,
{
    let mut v = serde_json::Value::deserialize(d)?;
    if let Some(o) = v.as_object_mut() {
        o.entry("test_protocol").or_insert("fixed".into());
        super::legacy_mlp_actor_input(o);
    }
    serde_json::from_value(v).map_err(serde::de::Error::custom)
}

impl DdpgConfig {
    /// The task and body it trains in, the joint count checked.
    pub fn scenario(&self) -> Result<Scenario, ConfigError> {
        crate::config::check_scenario(self.task, self.joints)
    }

    /// This configuration, checked ([`DdpgConfig::validate`]): what trainers take.
    pub fn validated(self) -> Result<crate::config::Valid<Self>, ConfigError> {
        crate::config::Valid::checked(self, Self::validate)
    }

    /// Check every field before a long run starts.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let scenario = self.scenario()?;
        check_common(
            &self.policy,
            &self.critic_hidden,
            self.episode_steps,
            self.epoch_steps,
            self.test_episodes,
        )?;
        if !(1..=MAX_REPLAY).contains(&self.replay_size) {
            return Err(bad(
                "replay-size",
                format!("= {} must lie in 1..={MAX_REPLAY}", self.replay_size),
            ));
        }
        if !(1..=100_000).contains(&self.batch_size) {
            return Err(bad("batch-size", "must lie in 1..=100000"));
        }
        if !(1..=10_000).contains(&self.batch_iterations) {
            return Err(bad("batch-iterations", "must lie in 1..=10000"));
        }
        if self.steps_between_batches == 0 {
            return Err(bad("steps-between-batches", "must be at least 1"));
        }
        within("discount", self.discount, 0.0, 1.0)?;
        positive("actor-lr", self.actor_lr)?;
        positive("critic-lr", self.critic_lr)?;
        within("target-coeff", self.target_coeff, 0.0, 1.0)?;
        within("exploration-noise", self.exploration_noise, 0.0, 10.0)?;
        check_budget(self.env_steps, 1, "one step")?;
        let dim = scenario.full_observation_len() + 1;
        let actor = self.policy.param_estimate(scenario, true);
        let critic = crate::config::critic_params(dim + self.joints, &self.critic_hidden);
        let steps = self.env_steps.max(0.0) as u64;
        crate::config::check_footprint(&crate::limits::RunFootprint {
            weights_numbers: actor + 2 * dim as u64,
            // Networks, targets and both Adam moments, the normaliser.
            checkpoint_numbers: 4 * (actor + critic) + 7 * dim as u64,
            metrics_rows: steps / self.epoch_steps.max(1) + 2,
            // The replay (observation, next observation, action, reward,
            // discount per transition) and the networks' buffers.
            memory_bytes: 4
                * ((self.replay_size as u64) * (2 * dim + self.joints + 2) as u64
                    + 6 * (actor + critic)),
            action_log_bytes: steps.saturating_mul(4 * self.joints as u64),
        })
    }

    /// Environment steps of the budget.
    pub fn total_steps(&self) -> u64 {
        self.env_steps.max(0.0) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_tonic_s() {
        let c = DdpgConfig::default();
        c.validate().unwrap();
        assert_eq!(
            (c.replay_size, c.batch_size, c.batch_iterations),
            (1_000_000, 100, 50)
        );
        assert_eq!(
            (c.steps_before_batches, c.steps_between_batches),
            (10_000, 50)
        );
        assert_eq!(
            (c.target_coeff, c.exploration_noise, c.random_steps),
            (0.005, 0.1, 20_000)
        );
        assert_eq!(c.critic_hidden, vec![256, 256]);
        assert_eq!(c.mlp_actor_input, MlpActorInput::Raw);
    }

    /// A checkpoint of an MLP run from before the actor's input was a field
    /// resumes reading normalised observations, as it trained; NCAP's, which
    /// never read the normaliser, and new checkpoints keep what they say.
    #[test]
    fn legacy_mlp_checkpoints_keep_their_normalised_actor() {
        let mut old = serde_json::to_value(DdpgConfig {
            policy: PolicyConfig::mlp(&[256, 256], Activation::Relu),
            ..DdpgConfig::default()
        })
        .unwrap();
        old.as_object_mut().unwrap().remove("mlp_actor_input");
        let c = legacy_checkpoint_config(old.clone()).unwrap();
        assert_eq!(c.mlp_actor_input, MlpActorInput::Normalised);
        old["policy"] = serde_json::to_value(PolicyConfig::default()).unwrap();
        let c = legacy_checkpoint_config(old).unwrap();
        assert_eq!(c.mlp_actor_input, MlpActorInput::Raw);
        let new = serde_json::to_value(DdpgConfig::default()).unwrap();
        assert_eq!(
            legacy_checkpoint_config(new).unwrap(),
            DdpgConfig::default()
        );
    }

    #[test]
    fn bad_values_name_their_field() {
        let field = |c: DdpgConfig| c.validate().unwrap_err().field;
        let d = DdpgConfig::default;
        assert_eq!(
            field(DdpgConfig {
                replay_size: 0,
                ..d()
            }),
            "replay-size"
        );
        assert_eq!(
            field(DdpgConfig {
                replay_size: usize::MAX,
                ..d()
            }),
            "replay-size"
        );
        assert_eq!(
            field(DdpgConfig {
                batch_size: 0,
                ..d()
            }),
            "batch-size"
        );
        assert_eq!(
            field(DdpgConfig {
                target_coeff: 2.0,
                ..d()
            }),
            "target-coeff"
        );
        assert_eq!(
            field(DdpgConfig {
                steps_between_batches: 0,
                ..d()
            }),
            "steps-between-batches"
        );
        assert_eq!(
            field(DdpgConfig {
                env_steps: -1.0,
                ..d()
            }),
            "env-steps"
        );
    }
}
