//! PPO settings: Tonic's defaults as the paper ran them (SWIMMER.md §5, §7),
//! every field settable from a flag or a JSON config file, validated before
//! a run starts.

use serde::{Deserialize, Serialize};

use super::actor::MlpActorInput;
use super::gaussian::ScaleHead;
use super::test_protocol::TestProtocol;
use crate::config::{bad, check_widths, positive, within, ConfigError, PolicyConfig};
use crate::policy::Activation;
use crate::swimmer::{Scenario, Task, EPISODE_STEPS};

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
    /// How an MLP actor's learned `log_scale` becomes σ: `softplus`
    /// (Tonic's `DetachedScaleGaussianPolicyHead`) or `exp` (this project's
    /// head before the correction).
    pub mlp_scale_head: ScaleHead,
    /// The `softplus` head's initial `log_scale` (Tonic's 0: σ₀ = ln 2).
    pub mlp_log_scale_init: f64,
    /// The `exp` head's initial σ (0.6; unused by the `softplus` head).
    pub mlp_scale_init: f64,
    /// What an MLP actor reads: `raw` observations (the reference's; only
    /// the critic normalises) or `normalised` ones (this project's before
    /// stop 23).
    pub mlp_actor_input: MlpActorInput,
    /// Critic hidden widths.
    pub critic_hidden: Vec<usize>,
    /// Critic hidden activation.
    pub critic_activation: Activation,
    /// Control steps per episode (the time limit).
    pub episode_steps: usize,
    /// Environment steps between test evaluations (Tonic's epoch).
    pub epoch_steps: u64,
    /// Test episodes per evaluation.
    pub test_episodes: usize,
    /// The test that draws the curve: `tonic` (the reference's: a separate
    /// continuing episode stream, actions sampled) or `fixed` (the mean
    /// action on the fixed evaluation episodes).
    pub test_protocol: TestProtocol,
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
            mlp_scale_head: ScaleHead::Softplus,
            mlp_log_scale_init: 0.0,
            mlp_scale_init: 0.6,
            mlp_actor_input: MlpActorInput::Raw,
            critic_hidden: vec![64, 64],
            critic_activation: Activation::Tanh,
            episode_steps: EPISODE_STEPS,
            epoch_steps: 20_000,
            test_episodes: 5,
            test_protocol: TestProtocol::Tonic,
        }
    }
}

/// A checkpoint's configuration, read as the binary that wrote it meant it.
///
/// Checkpoints written before the σ head and the test protocol were
/// fields (stop 19) ran the `exp` head and the `fixed` test, and those from
/// before the MLP actor's input was one (stop 23) ran MLP actors on
/// normalised observations; a missing field there means that, not today's
/// defaults, so such a run resumes exactly as it would have. (Config files
/// given by hand are laid over the defaults instead, where a missing field
/// means the default.)
pub fn legacy_checkpoint_config<'de, D>(d: D) -> Result<PpoConfig, D::Error>
where
    D: serde::Deserializer<'de>,
{
    let mut v = serde_json::Value::deserialize(d)?;
    if let Some(o) = v.as_object_mut() {
        o.entry("mlp_scale_head").or_insert("exp".into());
        o.entry("test_protocol").or_insert("fixed".into());
        super::legacy_mlp_actor_input(o);
    }
    serde_json::from_value(v).map_err(serde::de::Error::custom)
}

/// Check a budget in environment steps: finite, whole, at least `min`, and
/// at most 1e10 (a year of this machine).
pub fn check_budget(env_steps: f64, min: u64, what: &str) -> Result<u64, ConfigError> {
    if !(env_steps.is_finite() && env_steps >= min as f64 && env_steps <= 1e10) {
        return Err(bad(
            "env-steps",
            format!(
                "= {} must lie in [{min} ({what}), 1e10]",
                crate::config::number(env_steps)
            ),
        ));
    }
    Ok(env_steps as u64)
}

/// What PPO and DDPG check alike besides the scenario: an actor they can
/// differentiate (sizes in bounds), the critic's widths, and the episode,
/// epoch and test settings.
pub fn check_common(
    policy: &PolicyConfig,
    critic_hidden: &[usize],
    episode_steps: usize,
    epoch_steps: u64,
    test_episodes: usize,
) -> Result<(), ConfigError> {
    policy.validate()?;
    if !policy.differentiable() {
        return Err(crate::family::es_only(policy.kind()));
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
    /// The task and body it trains in, the joint count checked.
    pub fn scenario(&self) -> Result<Scenario, ConfigError> {
        crate::config::check_scenario(self.task, self.joints)
    }

    /// This configuration, checked ([`PpoConfig::validate`]): what trainers take.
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
        within("mlp-log-scale-init", self.mlp_log_scale_init, -9.0, 0.5)?;
        check_budget(self.env_steps, self.segment as u64, "one segment")?;
        let dim = scenario.full_observation_len() + 1;
        let actor = self.policy.param_estimate(scenario, true) + self.joints as u64;
        let critic = crate::config::critic_params(dim, &self.critic_hidden);
        let segment = self.segment as u64 * (2 * dim + self.joints + 4) as u64;
        crate::config::check_footprint(&crate::limits::RunFootprint {
            weights_numbers: actor + 2 * dim as u64,
            // Networks and both Adam moments, the normaliser, the episode in progress.
            checkpoint_numbers: 3 * (actor + critic)
                + 7 * dim as u64
                + (self.episode_steps * self.joints) as u64,
            metrics_rows: (self.env_steps.max(0.0) as u64) / self.epoch_steps.max(1) + 2,
            // Networks, moments and gradients, and the segment's arrays.
            memory_bytes: 4 * (5 * (actor + critic) + segment),
            action_log_bytes: 0,
        })
    }

    /// The initial raw `log_scale` of an MLP actor's σ head.
    pub fn log_scale_init(&self) -> f32 {
        match self.mlp_scale_head {
            ScaleHead::Softplus => self.mlp_log_scale_init as f32,
            ScaleHead::Exp => (self.mlp_scale_init as f32).ln(),
        }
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
        assert_eq!(
            (c.mlp_scale_head, c.log_scale_init()),
            (ScaleHead::Softplus, 0.0)
        );
        assert_eq!(c.test_protocol, TestProtocol::Tonic);
        assert_eq!(c.mlp_actor_input, MlpActorInput::Raw);
        // 5e6 / 4096 = 1220.7: 1220 whole segments.
        assert_eq!(c.total_updates(), 1220);
    }

    /// A checkpoint from before the σ head and the test protocol were
    /// fields resumes with what it ran (exp head, fixed test); a new
    /// checkpoint keeps what it says.
    #[test]
    fn legacy_checkpoints_keep_their_head_and_protocol() {
        let mut old = serde_json::to_value(PpoConfig::default()).unwrap();
        let o = old.as_object_mut().unwrap();
        o.remove("mlp_scale_head");
        o.remove("test_protocol");
        o.remove("mlp_log_scale_init");
        o.remove("mlp_actor_input");
        let c = legacy_checkpoint_config(old.clone()).unwrap();
        assert_eq!(c.mlp_scale_head, ScaleHead::Exp);
        assert_eq!(c.test_protocol, TestProtocol::Fixed);
        assert_eq!(c.log_scale_init(), (0.6f32).ln());
        // NCAP never read the normaliser: its old runs read as today's.
        assert_eq!(c.mlp_actor_input, MlpActorInput::Raw);
        old["policy"] =
            serde_json::to_value(PolicyConfig::mlp(&[64, 64], Activation::Tanh)).unwrap();
        let c = legacy_checkpoint_config(old).unwrap();
        assert_eq!(c.mlp_actor_input, MlpActorInput::Normalised);
        let new = serde_json::to_value(PpoConfig::default()).unwrap();
        assert_eq!(legacy_checkpoint_config(new).unwrap(), PpoConfig::default());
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
        // A tiny budget is shown in exponent form, not as 300 digits.
        let e = PpoConfig {
            env_steps: 1e-300,
            ..d()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("1e-300") && e.len() < 200, "{e}");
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

    /// A network whose weights file or checkpoint the readers would refuse
    /// is refused before training, with the estimate; the paper's largest
    /// is accepted.
    #[test]
    fn outputs_the_readers_refuse_are_refused_up_front() {
        let mlp = |h: &[usize]| PpoConfig {
            policy: PolicyConfig::mlp(h, Activation::Tanh),
            ..PpoConfig::default()
        };
        mlp(&[256, 256]).validate().unwrap();
        let e = mlp(&[2048, 2048]).validate().unwrap_err();
        assert_eq!(e.field, "policy");
        assert!(e.to_string().contains("weights file of about"), "{e}");
        let e = crate::rl::DdpgConfig {
            policy: PolicyConfig::mlp(&[1024, 1024, 1024], Activation::Relu),
            ..crate::rl::DdpgConfig::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("MiB"), "{e}");
        let es = |population: usize, h: &[usize]| crate::EsConfig {
            population,
            policy: PolicyConfig::mlp(h, Activation::Tanh),
            ..crate::EsConfig::default()
        };
        es(256, &[256, 256]).validate().unwrap();
        let e = es(2048, &[1024, 1024]).validate().unwrap_err();
        assert!(e.to_string().contains("buffers"), "{e}");
        // The action log of a DDPG run past what a resume reads back.
        let e = crate::rl::DdpgConfig {
            env_steps: 5e9,
            joints: 16,
            ..crate::rl::DdpgConfig::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.field, "env-steps", "{e}");
    }
}
