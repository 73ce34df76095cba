//! PPO settings: Tonic's defaults as the paper ran them (SWIMMER.md §5, §7),
//! every field settable from a flag or a JSON config file, validated before
//! a run starts.

use serde::{Deserialize, Serialize};

use crate::policy::Activation;
use crate::swimmer::{Task, EPISODE_STEPS};
use crate::train::config::{
    bad, check_joints, check_widths, positive, within, ConfigError, PolicyConfig,
};

/// PPO settings. Defaults are the paper's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PpoConfig {
    /// Joints of the swimmer trained on.
    pub joints: usize,
    /// The task trained for (`swim`, or `navigate`: NCAP then trains its
    /// steering law with the circuit).
    pub task: Task,
    /// Budget in environment steps; the run stops at the last whole segment within it.
    pub env_steps: f64,
    /// Master seed: initial weights, action noise and episode starts derive from it.
    pub seed: u64,
    /// The actor.
    pub policy: PolicyConfig,
    /// Environment steps per segment (the on-policy batch).
    pub segment: usize,
    /// Iterations over the full segment per update.
    pub batch_iterations: usize,
    /// Discount γ.
    pub discount: f64,
    /// GAE λ.
    pub trace_decay: f64,
    /// Ratio clip ε.
    pub ratio_clip: f64,
    /// The actor stops for this update once the approximate KL exceeds this.
    pub kl_threshold: f64,
    /// Adam learning rate of the actor.
    pub actor_lr: f64,
    /// Adam learning rate of the critic.
    pub critic_lr: f64,
    /// Fixed Gaussian action noise σ around the NCAP actor's action.
    pub ncap_action_noise: f64,
    /// Initial σ of an MLP actor's learned scale (Tonic's 0.6).
    pub mlp_scale_init: f64,
    /// Critic hidden widths.
    pub critic_hidden: Vec<usize>,
    /// Critic hidden activation.
    pub critic_activation: Activation,
    /// Control steps per episode (the time limit).
    pub episode_steps: usize,
    /// Environment steps between test evaluations (Tonic's epoch).
    pub epoch_steps: u64,
    /// Test episodes of the deterministic policy per evaluation.
    pub test_episodes: usize,
}

impl Default for PpoConfig {
    fn default() -> Self {
        PpoConfig {
            joints: 5,
            task: Task::Swim,
            env_steps: 5e6,
            seed: 0,
            policy: PolicyConfig::default(),
            segment: 4096,
            batch_iterations: 80,
            discount: 0.99,
            trace_decay: 0.97,
            ratio_clip: 0.2,
            kl_threshold: 0.015,
            actor_lr: 3e-4,
            critic_lr: 1e-3,
            ncap_action_noise: 0.1,
            mlp_scale_init: 0.6,
            critic_hidden: vec![64, 64],
            critic_activation: Activation::Tanh,
            episode_steps: EPISODE_STEPS,
            epoch_steps: 20_000,
            test_episodes: 5,
        }
    }
}

/// Check a budget in environment steps: finite, whole, at least `min`, and
/// at most 1e10 (a year of this machine).
pub fn check_budget(env_steps: f64, min: u64, what: &str) -> Result<u64, ConfigError> {
    if !(env_steps.is_finite() && env_steps >= min as f64 && env_steps <= 1e10) {
        return Err(bad(
            "env-steps",
            format!("= {env_steps} must lie in [{min} ({what}), 1e10]"),
        ));
    }
    Ok(env_steps as u64)
}

/// What PPO and DDPG check alike: the joints, an actor they can
/// differentiate (sizes in bounds), the critic's widths, and the episode,
/// epoch and test settings.
pub fn check_common(
    joints: usize,
    policy: &PolicyConfig,
    critic_hidden: &[usize],
    episode_steps: usize,
    epoch_steps: u64,
    test_episodes: usize,
) -> Result<(), ConfigError> {
    check_joints(joints)?;
    policy.validate()?;
    if let PolicyConfig::Dense { .. } = policy {
        return Err(bad(
            "policy",
            "dense trains with ES only (it has no differentiable form here)",
        ));
    }

    check_widths("critic-hidden", critic_hidden)?;
    if !(1..=100_000).contains(&episode_steps) {
        return Err(bad("episode-steps", "must lie in 1..=100000"));
    }
    if epoch_steps == 0 {
        return Err(bad("epoch-steps", "must be at least 1"));
    }
    crate::limits::check(test_episodes, crate::limits::MAX_TEST_EPISODES).map_err(|_| {
        bad(
            "test-episodes",
            format!("must lie in 1..={}", crate::limits::MAX_TEST_EPISODES),
        )
    })?;
    Ok(())
}

impl PpoConfig {
    /// This configuration, checked ([`PpoConfig::validate`]): what trainers take.
    pub fn validated(self) -> Result<crate::train::config::Valid<Self>, ConfigError> {
        crate::train::config::Valid::checked(self, Self::validate)
    }

    /// Check every field before a long run starts.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_common(
            self.joints,
            &self.policy,
            &self.critic_hidden,
            self.episode_steps,
            self.epoch_steps,
            self.test_episodes,
        )?;
        if !(2..=1 << 20).contains(&self.segment) {
            return Err(bad(
                "segment",
                format!("= {} must lie in 2..=1048576", self.segment),
            ));
        }
        if !(1..=10_000).contains(&self.batch_iterations) {
            return Err(bad("batch-iterations", "must lie in 1..=10000"));
        }
        within("discount", self.discount, 0.0, 1.0)?;
        within("trace-decay", self.trace_decay, 0.0, 1.0)?;
        within("ratio-clip", self.ratio_clip, 0.0, 1.0)?;
        positive("kl-threshold", self.kl_threshold)?;
        positive("actor-lr", self.actor_lr)?;
        positive("critic-lr", self.critic_lr)?;
        positive("ncap-action-noise", self.ncap_action_noise)?;
        within("mlp-scale-init", self.mlp_scale_init, 1e-4, 1.0)?;
        check_budget(self.env_steps, self.segment as u64, "one segment")?;
        Ok(())
    }

    /// Updates (segments) the budget allows.
    pub fn total_updates(&self) -> u64 {
        (self.env_steps.max(0.0) as u64) / self.segment.max(1) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_tonic_s() {
        let c = PpoConfig::default();
        c.validate().unwrap();
        assert_eq!((c.segment, c.batch_iterations), (4096, 80));
        assert_eq!((c.discount, c.trace_decay), (0.99, 0.97));
        assert_eq!((c.ratio_clip, c.kl_threshold), (0.2, 0.015));
        assert_eq!((c.actor_lr, c.critic_lr), (3e-4, 1e-3));
        // 5e6 / 4096 = 1220.7: 1220 whole segments.
        assert_eq!(c.total_updates(), 1220);
    }

    #[test]
    fn bad_values_name_their_field() {
        let field = |c: PpoConfig| c.validate().unwrap_err().field;
        let d = PpoConfig::default;
        assert_eq!(field(PpoConfig { segment: 1, ..d() }), "segment");
        assert_eq!(
            field(PpoConfig {
                discount: 1.5,
                ..d()
            }),
            "discount"
        );
        assert_eq!(
            field(PpoConfig {
                trace_decay: f64::NAN,
                ..d()
            }),
            "trace-decay"
        );
        assert_eq!(
            field(PpoConfig {
                kl_threshold: 0.0,
                ..d()
            }),
            "kl-threshold"
        );
        assert_eq!(
            field(PpoConfig {
                env_steps: 100.0,
                ..d()
            }),
            "env-steps"
        );
        assert_eq!(
            field(PpoConfig {
                env_steps: f64::INFINITY,
                ..d()
            }),
            "env-steps"
        );
        assert_eq!(
            field(PpoConfig {
                critic_hidden: vec![],
                ..d()
            }),
            "critic-hidden"
        );
        assert_eq!(
            field(PpoConfig {
                critic_hidden: vec![1 << 20],
                ..d()
            }),
            "critic-hidden"
        );
        assert_eq!(
            field(PpoConfig {
                policy: PolicyConfig::mlp(&[64, 0], Activation::Tanh),
                ..d()
            }),
            "hidden"
        );
        assert_eq!(field(PpoConfig { joints: 100, ..d() }), "joints");
    }
}
