//! PPO (Schulman et al. 2017) as Tonic runs it (SWIMMER.md §5, §7).
//!
//! Per update `k`:
//! 1. Collect a segment of `segment` steps with the stochastic actor (one
//!    environment; episodes run back to back), recording observations for
//!    the normaliser. Every `epoch_steps` steps the deterministic actor is
//!    tested on the fixed evaluation seeds.
//! 2. Values of the segment's observations and next observations under the
//!    critic (normalised with the statistics of the previous update),
//!    λ-returns ([`super::returns`]) and normalised advantages.
//! 3. Up to `batch_iterations` passes over the full segment: while the
//!    actor has not stopped, one clipped-ratio actor step (stopping for this
//!    update once the approximate KL of the pre-step policy exceeds
//!    `kl_threshold`) and one critic step; then critic steps alone.
//! 4. Fold the segment's observations into the normaliser.
//!
//! Determinism: every random number is a function of (seed, stream, index):
//! the action noise of global step `t`, the start of episode `e`. The
//! networks run on one thread each, and the only concurrency (the actor and
//! critic steps of an iteration run side by side, and the critic-only
//! iterations overlap the next segment's rollout, which does not read the
//! critic) never changes what is computed. So a run gives the same weights
//! to the bit for any `--threads`, and a resumed run equals an uninterrupted
//! one: the checkpoint after update `k` holds the networks, the optimiser
//! moments, the normaliser and the episode in progress (replayed on resume).

use std::path::Path;
use std::sync::Arc;

use candle_core::Tensor;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::actor::ActorNet;
use super::env::{EpisodeCursor, TrainEnv};
use super::gaussian::{GaussianActor, Scale};
use super::nn::{matrix, minimum, scalar, MlpLayout};
use super::normaliser::{normalise_batch, MeanStd};
use super::ppo_config::PpoConfig;
use super::returns::{lambda_returns, normalised_advantages};
use super::test_protocol::{test, TestSpec};
use super::EvalStats;
use crate::adam::Adam;
use crate::clock::{RunTime, SessionClock};
use crate::mujoco::Model;
use crate::policy::{AnyPolicy, Normaliser, Policy, TimeFeature};
use crate::run::{self, derive_seed, git_revision, Progress, RunOptions, TrainError, TrainSummary};
use crate::swimmer::Scenario;
use crate::trainer::{self, Curves, Record, Trainer};

/// The `format` field of this trainer's checkpoints.
pub const CHECKPOINT_FORMAT: &str = "ncap-ppo-checkpoint";
/// Stream of the action noise.
const NOISE_STREAM: u64 = 0x4e4f_4953_4550_504f;
/// Stream of the critic's initial weights.
const CRITIC_STREAM: u64 = 0x4352_4954_4943_5050;

/// One row of `metrics.csv`: a test of the deterministic actor, and what
/// training did since the previous row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PpoMetrics {
    /// Environment steps so far.
    pub env_steps: u64,
    /// Wall time so far (summed over resumed sessions), s.
    pub wall_seconds: f64,
    /// CPU time so far, s; NaN where not counted ([`crate::clock`]).
    #[serde(default = "crate::clock::unmeasured", with = "crate::run::nan_as_null")]
    pub cpu_seconds: f64,
    /// Mean test return on the fixed evaluation seeds.
    pub eval_return: f64,
    /// Lowest test return.
    pub eval_min: f64,
    /// Highest test return.
    pub eval_max: f64,
    /// Updates so far.
    pub updates: u64,
    /// Training episodes finished since the previous row.
    pub train_episodes: u64,
    /// Their mean return (NaN if none).
    #[serde(with = "crate::run::nan_as_null")]
    pub train_return: f64,
    /// Mean actor iterations per update since the previous row.
    #[serde(with = "crate::run::nan_as_null")]
    pub actor_iterations: f64,
    /// Mean approximate KL at the actor's last iteration.
    #[serde(with = "crate::run::nan_as_null")]
    pub kl: f64,
    /// Mean clipped-surrogate loss.
    #[serde(with = "crate::run::nan_as_null")]
    pub actor_loss: f64,
    /// Mean critic loss (MSE).
    #[serde(with = "crate::run::nan_as_null")]
    pub critic_loss: f64,
    /// Mean fraction of clipped ratios.
    #[serde(with = "crate::run::nan_as_null")]
    pub clip_fraction: f64,
    /// Entropy per action dimension at the row.
    pub entropy: f64,
    /// Mean action σ at the row.
    pub std: f64,
    /// Training episodes ended by an unstable simulation since the previous row.
    pub unstable: u64,
}

/// Sums since the last metrics row.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EpochSums {
    episodes: u64,
    return_sum: f64,
    unstable: u64,
    updates: u64,
    actor_iterations: u64,
    kl: f64,
    actor_loss: f64,
    critic_loss: f64,
    clip_fraction: f64,
}

/// Everything needed to continue a run exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PpoCheckpoint {
    /// Always `ncap-ppo-checkpoint`.
    pub format: String,
    /// The configuration.
    #[serde(deserialize_with = "super::ppo_config::legacy_checkpoint_config")]
    pub config: PpoConfig,
    /// The command line of the fresh run.
    pub command: String,
    /// Revision of the binary that started the run.
    pub git_revision: Option<String>,
    /// Environment steps collected (a multiple of the segment).
    pub env_steps: u64,
    /// Updates done.
    pub updates: u64,
    /// Actor parameters (network, then learned log-scales for an MLP).
    pub actor: Vec<f32>,
    /// Its optimiser.
    pub actor_adam: Adam,
    /// Critic parameters.
    pub critic: Vec<f32>,
    /// Its optimiser.
    pub critic_adam: Adam,
    /// Observation statistics.
    pub normaliser: MeanStd,
    /// The training episode in progress.
    pub cursor: EpisodeCursor,
    /// Metrics so far.
    pub metrics: Vec<PpoMetrics>,
    /// Sums since the last metrics row.
    pub epoch: EpochSums,
    /// Wall time of all sessions so far, s.
    pub wall_seconds: f64,
    /// CPU time of all sessions so far, s; NaN where not counted
    /// ([`crate::clock`]; absent in checkpoints from before stop 27).
    #[serde(default = "crate::clock::unmeasured", with = "crate::run::nan_as_null")]
    pub cpu_seconds: f64,
    /// The critic loss of the last update, not yet counted in `epoch`
    /// (it is counted after the next rollout).
    pub pending_critic_loss: Option<f64>,
    /// The critic loss of the update just joined (not part of the state).
    #[serde(skip)]
    pub last_critic_loss: Option<f64>,
}

/// The networks of a run, built from its configuration.
#[derive(Debug, Clone)]
pub struct Networks {
    /// The stochastic actor.
    pub actor: GaussianActor,
    /// The value network.
    pub critic: MlpLayout,
    /// Observation length.
    pub dim: usize,
    /// The task and body it trains in.
    pub scenario: Scenario,
}

/// The run's time feature (its episode length).
pub fn time_feature(config: &PpoConfig) -> TimeFeature {
    TimeFeature {
        horizon: config.episode_steps,
    }
}

impl Networks {
    /// The networks for `config`, with their initial parameters.
    pub fn new(config: &PpoConfig) -> Result<(Networks, Vec<f32>, Vec<f32>), TrainError> {
        let time = time_feature(config);
        let scenario = config.scenario()?;
        let (net, net_params) =
            config
                .policy
                .actor(scenario, time, config.mlp_actor_input, config.seed)?;
        // As in the reference: the circuit explores with a fixed σ, an MLP
        // with a learned one.
        let scale = match net {
            ActorNet::Ncap(_) => Scale::Fixed(config.ncap_action_noise as f32),
            ActorNet::Mlp { .. } => Scale::Learned(config.mlp_scale_head),
        };
        let actor = GaussianActor {
            net,
            scale,
            joints: config.joints,
        };
        let actor_params = actor.initial_params(net_params, config.log_scale_init());
        let dim = crate::policy::ObservationKind::Full { time: Some(time) }.len(scenario);
        let (critic, critic_params) = super::critic(
            dim,
            &config.critic_hidden,
            config.critic_activation,
            config.seed,
            CRITIC_STREAM,
        );
        let nets = Networks {
            actor,
            critic,
            dim,
            scenario,
        };
        Ok((nets, actor_params, critic_params))
    }

    /// The deterministic rollout/test policy (the Gaussian's mean).
    pub fn policy(&self, actor: &[f32], normaliser: &Normaliser) -> Result<AnyPolicy, TrainError> {
        self.actor
            .net
            .policy(self.actor.net_params(actor), normaliser)
    }
}

/// The deterministic policy a fresh run of `config` starts from: the
/// actor's initial weights and an empty normaliser, before any update.
pub fn initial_policy(config: &PpoConfig) -> Result<AnyPolicy, TrainError> {
    let (nets, actor, _) = Networks::new(config)?;
    nets.policy(&actor, &MeanStd::new(nets.dim).frozen())
}

/// A collected segment.
#[derive(Debug, Default)]
struct Segment {
    observations: Vec<f32>,
    next_observations: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f64>,
    resets: Vec<bool>,
    terminations: Vec<bool>,
}

/// What one update's actor phase did.
#[derive(Debug, Clone, Copy, Default)]
struct UpdateStats {
    actor_iterations: u64,
    kl: f64,
    actor_loss: f64,
    clip_fraction: f64,
}

/// PPO, as the shared run lifecycle ([`crate::trainer`]) drives it.
#[derive(Debug, Clone, Copy)]
pub struct Ppo;

impl Trainer for Ppo {
    const NAME: &'static str = "ppo";
    const CHECKPOINT_FORMAT: &'static str = CHECKPOINT_FORMAT;
    const ABOUT: &'static str =
        "PPO with Tonic's defaults (segments of 4096 steps, 80 iterations, KL stop 0.015)";
    const FLAGS: &'static [&'static [crate::flags::Flag]] = &[crate::flags::RL, crate::flags::PPO];
    type Config = PpoConfig;
    type Checkpoint = PpoCheckpoint;
    type Row = PpoMetrics;
    type Nets = Networks;

    fn validated(
        config: PpoConfig,
    ) -> Result<crate::config::Valid<PpoConfig>, crate::config::ConfigError> {
        config.validated()
    }

    fn default_mlp() -> crate::config::PolicyConfig {
        crate::config::PolicyConfig::mlp(&[64, 64], crate::policy::Activation::Tanh)
    }

    fn initial_policy(config: &PpoConfig) -> Result<AnyPolicy, TrainError> {
        initial_policy(config)
    }

    fn read_config(stored: serde_json::Value) -> Result<PpoConfig, serde_json::Error> {
        super::ppo_config::legacy_checkpoint_config(stored)
    }

    fn test_description(config: &PpoConfig) -> String {
        match config.test_protocol {
            super::TestProtocol::Tonic => {
                "the tonic test (sampled actions, a continuing test stream)".into()
            }
            super::TestProtocol::Fixed => {
                "the fixed test (the mean action on fixed episodes)".into()
            }
        }
    }

    fn preflight() -> Result<(), TrainError> {
        crate::process::check()
    }

    fn fresh(config: PpoConfig, command: String) -> Result<PpoCheckpoint, TrainError> {
        let (nets, actor, critic) = Networks::new(&config)?;
        Ok(PpoCheckpoint {
            format: CHECKPOINT_FORMAT.into(),
            actor_adam: Adam::new(actor.len(), config.actor_lr, 0.0),
            critic_adam: Adam::new(critic.len(), config.critic_lr, 0.0),
            normaliser: MeanStd::new(nets.dim),
            command,
            git_revision: git_revision(),
            env_steps: 0,
            updates: 0,
            actor,
            critic,
            cursor: EpisodeCursor {
                episode: 0,
                actions: Vec::new(),
                episode_return: 0.0,
            },
            metrics: Vec::new(),
            epoch: EpochSums::default(),
            wall_seconds: 0.0,
            cpu_seconds: 0.0,
            pending_critic_loss: None,
            last_critic_loss: None,
            config,
        })
    }

    fn check(ckpt: &PpoCheckpoint, path: &Path) -> Result<(), TrainError> {
        ckpt.config.validate()?;
        let (nets, a0, c0) = Networks::new(&ckpt.config)?;
        let bad = |what: &str| run::inconsistent(path, what);
        if ckpt.actor.len() != a0.len() || ckpt.actor.iter().any(|v| !v.is_finite()) {
            return Err(bad("actor parameters that do not fit the configured actor"));
        }
        if ckpt.critic.len() != c0.len() || ckpt.critic.iter().any(|v| !v.is_finite()) {
            return Err(bad(
                "critic parameters that do not fit the configured critic",
            ));
        }
        let config = &ckpt.config;
        let steps: Vec<u64> = ckpt.metrics.iter().map(|m| m.env_steps).collect();
        super::check_checkpoint(
            [
                (&ckpt.actor_adam, a0.len(), config.actor_lr, "actor"),
                (&ckpt.critic_adam, c0.len(), config.critic_lr, "critic"),
            ],
            &steps,
            ckpt.env_steps,
        )
        .map_err(|e| bad(&e))?;
        ckpt.normaliser.validate(nets.dim).map_err(|e| bad(&e))?;
        if ckpt.env_steps != ckpt.updates * config.segment as u64
            || ckpt.updates > config.total_updates()
        {
            return Err(bad("step and update counts"));
        }
        Ok(())
    }

    fn run(ckpt: PpoCheckpoint, dir: &Path, opts: &RunOptions) -> Result<TrainSummary, TrainError> {
        run_ppo(ckpt, dir, opts)
    }

    fn record(ckpt: &PpoCheckpoint) -> Record<'_, Ppo> {
        Record {
            format: &ckpt.format,
            command: &ckpt.command,
            git_revision: &ckpt.git_revision,
            config: &ckpt.config,
            seed: ckpt.config.seed,
            task: ckpt.config.task,
            metrics: &ckpt.metrics,
        }
    }

    fn policy(ckpt: &PpoCheckpoint, nets: &Networks) -> Result<AnyPolicy, TrainError> {
        nets.policy(&ckpt.actor, &ckpt.normaliser.frozen())
    }

    fn curves(ckpt: &PpoCheckpoint, policy: &AnyPolicy) -> Curves {
        let title = format!("PPO, N = {} joints, {}", ckpt.config.joints, policy.label());
        (
            title,
            super::test_and_training_curves(&ckpt.metrics, |m| {
                (m.env_steps, m.eval_return, m.train_return)
            }),
        )
    }
}

/// Start a fresh run in `dir` (which must not already hold one).
pub fn train(
    config: crate::config::Valid<PpoConfig>,
    dir: &Path,
    command: String,
    opts: &RunOptions,
) -> Result<TrainSummary, TrainError> {
    trainer::train::<Ppo>(config, dir, command, opts)
}

/// Continue the run in `dir` from its last checkpoint.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<TrainSummary, TrainError> {
    trainer::resume::<Ppo>(dir, opts)
}

fn run_ppo(
    mut ckpt: PpoCheckpoint,
    dir: &Path,
    opts: &RunOptions,
) -> Result<TrainSummary, TrainError> {
    let config = ckpt.config.clone();
    let (nets, _, _) = Networks::new(&config)?;
    let model = nets.scenario.model()?;
    let time = time_feature(&config);
    let mut env = TrainEnv::restore(
        &model,
        nets.scenario,
        config.seed,
        config.episode_steps,
        time,
        &ckpt.cursor,
    )?;
    let total = config.total_updates();
    let clock = SessionClock::start(
        RunTime {
            wall_seconds: ckpt.wall_seconds,
            cpu_seconds: ckpt.cpu_seconds,
        },
        opts,
    );
    let start_steps = ckpt.env_steps;
    let mut progress = Progress::new(opts.progress, "update", total, ckpt.updates);
    if ckpt.metrics.is_empty() {
        // The untrained actor, so every curve starts at step 0.
        let row = metrics_row(&ckpt, &nets, &model, &config, opts, clock.at_start())?;
        ckpt.metrics.push(row);
    }
    // The critic's iterations of update k run while the actor's iterations
    // of update k and the rollout of update k + 1 proceed: neither reads the
    // critic. `pending` is that computation; the state between update k and
    // rollout k + 1 (`snapshot`) becomes checkpoint k once it is joined.
    let mut pending: Option<CriticJob> = None;
    let mut snapshot: Option<PpoCheckpoint> = None;
    while ckpt.updates < total {
        let policy = nets.policy(&ckpt.actor, &ckpt.normaliser.frozen())?;
        let segment = collect(
            &mut ckpt, &nets, policy, &mut env, &model, &config, opts, &clock,
        )?;
        if let Some(job) = pending.take() {
            finish_critic(&mut ckpt, job.join()?)?;
        } else if let Some(loss) = ckpt.pending_critic_loss.take() {
            // Resumed between an update and the next rollout: the critic's
            // loss of that update is counted here, as it would have been.
            ckpt.epoch.critic_loss += loss;
        }
        if let Some(mut s) = snapshot.take() {
            s.critic.clone_from(&ckpt.critic);
            s.critic_adam = ckpt.critic_adam.clone();
            s.pending_critic_loss = ckpt.last_critic_loss;
            checkpoint(dir, &mut s, &nets, total, &clock, opts.curve)?;
        }
        let prepared = prepare(&ckpt, &nets, &segment, &config)?;
        // Critic phase: on another thread when there is one; either way its
        // result is taken at the same point of the loop, so the run is the
        // same for any thread count.
        let job = CriticJob::start(
            opts.threads > 1,
            nets.critic.clone(),
            ckpt.critic.clone(),
            ckpt.critic_adam.clone(),
            prepared.critic_input.clone(),
            prepared.returns.clone(),
            config.batch_iterations,
        )?;
        let stats = actor_phase(&mut ckpt, &nets, &prepared, &config)?;
        ckpt.normaliser.update();
        ckpt.updates += 1;
        let e = &mut ckpt.epoch;
        e.updates += 1;
        e.actor_iterations += stats.actor_iterations;
        e.kl += stats.kl;
        e.actor_loss += stats.actor_loss;
        e.clip_fraction += stats.clip_fraction;
        if !ckpt.actor.iter().all(|v| v.is_finite()) {
            return Err(TrainError::Diverged {
                at: format!("update {}", ckpt.updates),
                what: "the actor's parameters",
            });
        }
        ckpt.cursor = env.cursor().clone();
        let last = ckpt.metrics.last().map_or(f64::NAN, |m| m.eval_return);
        progress.update(
            ckpt.updates,
            ckpt.env_steps - start_steps,
            last,
            &format!("kl {:.4} iters {}", stats.kl, stats.actor_iterations),
        );
        pending = Some(job);
        snapshot = Some(ckpt.clone());
    }
    if let Some(job) = pending.take() {
        finish_critic(&mut ckpt, job.join()?)?;
    }
    if ckpt.metrics.last().map(|m| m.updates) != Some(ckpt.updates) {
        // The delivered actor's test, after the last update.
        let row = metrics_row(&ckpt, &nets, &model, &config, opts, clock.now())?;
        ckpt.metrics.push(row);
        ckpt.epoch = EpochSums::default();
        checkpoint(dir, &mut ckpt, &nets, total, &clock, opts.curve)?;
    }
    ckpt.last_critic_loss = None;
    trainer::write_outputs::<Ppo>(dir, &ckpt, &nets, opts.curve)?;
    progress.finish();
    Ok(TrainSummary {
        dir: dir.to_path_buf(),
        progress: format!("{} updates", ckpt.updates),
        generations: ckpt.updates as usize,
        env_steps: ckpt.env_steps,
        final_return: ckpt.metrics.last().map_or(f64::NAN, |m| m.eval_return),
        theta: ckpt.actor,
        mpi: None,
    })
}

/// Action noise of global step `t`: `joints` standard normals.
fn noise(seed: u64, t: u64, joints: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, NOISE_STREAM, t));
    (0..joints)
        .map(|_| {
            let z: f64 = rand::RngExt::sample(&mut rng, rand_distr::StandardNormal);
            z as f32
        })
        .collect()
}

/// Collect one segment with the stochastic actor, testing the deterministic
/// one at every epoch boundary.
#[allow(clippy::too_many_arguments)]
fn collect(
    ckpt: &mut PpoCheckpoint,
    nets: &Networks,
    mut policy: AnyPolicy,
    env: &mut TrainEnv,
    model: &Arc<Model>,
    config: &PpoConfig,
    opts: &RunOptions,
    clock: &SessionClock,
) -> Result<Segment, TrainError> {
    let (n, dim, steps) = (config.joints, nets.dim, config.segment);
    let sigma = nets.actor.sigma(&ckpt.actor);
    let mut seg = Segment {
        observations: Vec::with_capacity(steps * dim),
        next_observations: Vec::with_capacity(steps * dim),
        actions: Vec::with_capacity(steps * n),
        rewards: Vec::with_capacity(steps),
        resets: Vec::with_capacity(steps),
        terminations: Vec::with_capacity(steps),
    };
    let mut obs64 = vec![0.0f64; dim];
    let mut mean = vec![0.0f64; n];
    if env.episode_step() == 0 {
        policy.as_policy().reset();
    } else {
        // NCAP's oscillator must stand at the episode's step.
        seek(&mut policy, env.episode_step());
    }
    for _ in 0..steps {
        let obs = env.observation().to_vec();
        for (o, &x) in obs64.iter_mut().zip(&obs) {
            *o = f64::from(x);
        }
        let act_obs = super::rollout_observation(&policy, &obs64, nets.scenario);
        policy.as_policy().act(act_obs, &mut mean)?;
        let z = noise(config.seed, ckpt.env_steps, n);
        let action: Vec<f32> = mean
            .iter()
            .zip(&z)
            .zip(&sigma)
            .map(|((&m, &z), &s)| m as f32 + s * z)
            .collect();
        if action.iter().any(|a| !a.is_finite()) {
            return Err(TrainError::Diverged {
                at: format!("step {}", ckpt.env_steps),
                what: "the actor's action",
            });
        }
        ckpt.normaliser.record(&obs);
        let t = env.act(&action)?;
        seg.observations.extend_from_slice(&obs);
        seg.next_observations.extend_from_slice(&t.next_observation);
        seg.actions.extend_from_slice(&action);
        seg.rewards.push(t.reward);
        seg.resets.push(t.reset);
        seg.terminations.push(t.terminal);
        if let Some(r) = t.finished_return {
            ckpt.epoch.episodes += 1;
            ckpt.epoch.return_sum += r;
            ckpt.epoch.unstable += u64::from(t.terminal);
            policy.as_policy().reset();
        }
        ckpt.env_steps += 1;
        if ckpt.env_steps % config.epoch_steps == 0 {
            let row = metrics_row(ckpt, nets, model, config, opts, clock.now())?;
            ckpt.metrics.push(row);
            ckpt.epoch = EpochSums::default();
        }
    }
    Ok(seg)
}

/// Put an NCAP policy's oscillator at step `t` of its episode.
fn seek(policy: &mut AnyPolicy, t: usize) {
    if let AnyPolicy::Ncap(p) = policy {
        p.reset();
        p.controller_mut().seek(t as u64);
    }
}

/// Test the deterministic actor and summarise the epoch.
fn metrics_row(
    ckpt: &PpoCheckpoint,
    nets: &Networks,
    model: &Arc<Model>,
    config: &PpoConfig,
    opts: &RunOptions,
    time: RunTime,
) -> Result<PpoMetrics, TrainError> {
    let policy = nets.policy(&ckpt.actor, &ckpt.normaliser.frozen())?;
    let sigma = nets.actor.sigma(&ckpt.actor);
    // Tonic's PPO tests its stochastic policy: the actions are sampled.
    let spec = TestSpec {
        protocol: config.test_protocol,
        seed: config.seed,
        index: ckpt.metrics.len() as u64,
        episodes: config.test_episodes,
        steps: config.episode_steps,
        scenario: nets.scenario,
        sigma: Some(&sigma),
    };
    let EvalStats { mean, min, max } =
        test(model, &policy, &spec, opts.threads).map_err(|source| TrainError::Evaluation {
            at: format!("{} env steps", ckpt.env_steps),
            source,
        })?;
    let e = &ckpt.epoch;
    let per_update = |v: f64| {
        if e.updates == 0 {
            f64::NAN
        } else {
            v / e.updates as f64
        }
    };
    Ok(PpoMetrics {
        env_steps: ckpt.env_steps,
        wall_seconds: time.wall_seconds,
        cpu_seconds: time.cpu_seconds,
        eval_return: mean,
        eval_min: min,
        eval_max: max,
        updates: ckpt.updates,
        train_episodes: e.episodes,
        train_return: if e.episodes == 0 {
            f64::NAN
        } else {
            e.return_sum / e.episodes as f64
        },
        actor_iterations: per_update(e.actor_iterations as f64),
        kl: per_update(e.kl),
        actor_loss: per_update(e.actor_loss),
        critic_loss: per_update(e.critic_loss),
        clip_fraction: per_update(e.clip_fraction),
        entropy: nets.actor.entropy(&ckpt.actor),
        std: sigma.iter().map(|&s| f64::from(s)).sum::<f64>() / sigma.len().max(1) as f64,
        unstable: e.unstable,
    })
}

/// The critic's values of a normalised batch.
fn values(critic: &MlpLayout, params: &[f32], normalised: &Tensor) -> Result<Vec<f64>, TrainError> {
    let v = critic.forward(&critic.tensors(params, false)?, normalised)?;
    Ok(v.flatten_all()?
        .to_vec1::<f32>()?
        .into_iter()
        .map(f64::from)
        .collect())
}

/// One critic step on the full segment; returns the loss before the step.
fn critic_step(
    critic: &MlpLayout,
    params: &mut [f32],
    adam: &mut Adam,
    normalised: &Tensor,
    returns: &Tensor,
) -> Result<f64, TrainError> {
    let t = critic.tensors(params, true)?;
    let v = critic.forward(&t, normalised)?.flatten_all()?;
    let loss = v.sub(returns)?.sqr()?.mean_all()?;
    let grad = t.flat_grad(&loss.backward()?)?;
    adam.descend(params, &grad);
    scalar(&loss).map_err(TrainError::from)
}

/// What one actor step reports.
#[derive(Debug, Clone, Copy)]
struct ActorStep {
    kl: f64,
    loss: f64,
    clip_fraction: f64,
}

/// Inputs of the clipped-ratio objective that do not change within an update.
struct ActorBatch {
    input: super::actor::ActorInput,
    actions: Tensor,
    advantages: Tensor,
    old_log_prob: Tensor,
    all_zero: bool,
}

/// One clipped-ratio step (Tonic's `ClippedRatio`); the KL is that of the
/// policy before the step.
fn actor_step(
    actor: &GaussianActor,
    params: &mut [f32],
    adam: &mut Adam,
    b: &ActorBatch,
    clip: f64,
) -> Result<ActorStep, TrainError> {
    if b.all_zero {
        // Tonic skips the step when every advantage is 0.
        return Ok(ActorStep {
            kl: 0.0,
            loss: 0.0,
            clip_fraction: 0.0,
        });
    }
    let lp = actor.log_probs(params, &b.input, &b.actions, true)?;
    let ratio = lp.log_prob.sub(&b.old_log_prob)?.exp()?;
    let s1 = b.advantages.mul(&ratio)?;
    let s2 = b.advantages.mul(&super::nn::clamp(
        &ratio,
        (1.0 - clip) as f32,
        (1.0 + clip) as f32,
    )?)?;
    let loss = minimum(&s1, &s2)?.mean_all()?.neg()?;
    let grads = loss.backward()?;
    let grad = actor.flat_grad(&lp, &grads)?;
    adam.descend(params, &grad);
    let kl = scalar(&b.old_log_prob.sub(&lp.log_prob)?.mean_all()?)?;
    let r = ratio.to_vec1::<f32>()?;
    let (lo, hi) = ((1.0 - clip) as f32, (1.0 + clip) as f32);
    let clipped = r.iter().filter(|&&x| x > hi || x < lo).count();
    Ok(ActorStep {
        kl,
        loss: scalar(&loss)?,
        clip_fraction: clipped as f64 / r.len().max(1) as f64,
    })
}

/// What an update computes from its segment before any iteration.
struct Prepared {
    /// The critic's input: normalised observations.
    critic_input: Tensor,
    /// λ-returns, the critic's regression target.
    returns: Tensor,
    /// The actor's batch.
    actor: ActorBatch,
}

/// Step 2: values under the critic of the previous update, λ-returns,
/// advantages, and the log-probabilities of the actions taken.
fn prepare(
    ckpt: &PpoCheckpoint,
    nets: &Networks,
    seg: &Segment,
    config: &PpoConfig,
) -> Result<Prepared, TrainError> {
    let dim = nets.dim;
    let len = seg.rewards.len();
    let frozen = ckpt.normaliser.frozen();
    let obs_norm = normalise_batch(&frozen, &seg.observations);
    let next_norm = normalise_batch(&frozen, &seg.next_observations);
    let critic_input = matrix(&obs_norm, len, dim)?;
    let values_now = values(&nets.critic, &ckpt.critic, &critic_input)?;
    let values_next = values(&nets.critic, &ckpt.critic, &matrix(&next_norm, len, dim)?)?;
    let returns = lambda_returns(
        &values_now,
        &values_next,
        &seg.rewards,
        &seg.resets,
        &seg.terminations,
        config.discount,
        config.trace_decay,
    );
    let adv = normalised_advantages(&returns, &values_now);
    let f32s = |v: &[f64]| -> Vec<f32> { v.iter().map(|&x| x as f32).collect() };
    let input = nets.actor.net.prepare(&seg.observations, &obs_norm, dim)?;
    let actions = matrix(&seg.actions, len, config.joints)?;
    let old_log_prob = nets
        .actor
        .log_probs(&ckpt.actor, &input, &actions, false)?
        .log_prob;
    Ok(Prepared {
        critic_input,
        returns: Tensor::from_slice(&f32s(&returns), len, &super::nn::DEVICE)?,
        actor: ActorBatch {
            input,
            actions,
            advantages: Tensor::from_slice(&f32s(&adv), len, &super::nn::DEVICE)?,
            old_log_prob,
            all_zero: adv.iter().all(|&a| a == 0.0),
        },
    })
}

/// Step 3 for the actor: clipped-ratio steps until the KL stop or the
/// iteration budget.
fn actor_phase(
    ckpt: &mut PpoCheckpoint,
    nets: &Networks,
    prepared: &Prepared,
    config: &PpoConfig,
) -> Result<UpdateStats, TrainError> {
    let mut stats = UpdateStats::default();
    for _ in 0..config.batch_iterations {
        let a = actor_step(
            &nets.actor,
            &mut ckpt.actor,
            &mut ckpt.actor_adam,
            &prepared.actor,
            config.ratio_clip,
        )?;
        stats.actor_iterations += 1;
        stats.kl = a.kl;
        stats.actor_loss = a.loss;
        stats.clip_fraction = a.clip_fraction;
        if a.kl > config.kl_threshold {
            break;
        }
    }
    Ok(stats)
}

/// The critic's result of one update.
struct CriticResult {
    params: Vec<f32>,
    adam: Adam,
    mean_loss: f64,
}

/// Step 3 for the critic: `batch_iterations` regression steps on the full
/// segment, running on its own thread or already done.
enum CriticJob {
    Running(std::thread::JoinHandle<Result<CriticResult, TrainError>>),
    Done(Result<CriticResult, TrainError>),
}

impl CriticJob {
    fn start(
        spawn: bool,
        layout: MlpLayout,
        mut params: Vec<f32>,
        mut adam: Adam,
        input: Tensor,
        returns: Tensor,
        iterations: usize,
    ) -> Result<CriticJob, TrainError> {
        let work = move || -> Result<CriticResult, TrainError> {
            let mut total = 0.0;
            for _ in 0..iterations {
                total += critic_step(&layout, &mut params, &mut adam, &input, &returns)?;
            }
            Ok(CriticResult {
                params,
                adam,
                mean_loss: total / iterations as f64,
            })
        };
        if spawn {
            let handle = std::thread::Builder::new()
                .name("ppo-critic".into())
                .spawn(work)
                .map_err(|e| TrainError::Worker(format!("cannot start the critic thread: {e}")))?;
            Ok(CriticJob::Running(handle))
        } else {
            Ok(CriticJob::Done(work()))
        }
    }

    fn join(self) -> Result<CriticResult, TrainError> {
        match self {
            CriticJob::Done(r) => r,
            CriticJob::Running(h) => h
                .join()
                .map_err(|_| TrainError::Worker("the critic thread panicked".into()))?,
        }
    }
}

/// Take the critic's result into the run.
fn finish_critic(ckpt: &mut PpoCheckpoint, r: CriticResult) -> Result<(), TrainError> {
    if !(r.params.iter().all(|v| v.is_finite()) && r.mean_loss.is_finite()) {
        return Err(TrainError::Diverged {
            at: format!("update {}", ckpt.updates),
            what: "the critic's parameters or loss",
        });
    }
    ckpt.critic = r.params;
    ckpt.critic_adam = r.adam;
    ckpt.epoch.critic_loss += r.mean_loss;
    ckpt.last_critic_loss = Some(r.mean_loss);
    Ok(())
}

/// Write checkpoint `s` (the state between an update and the next rollout)
/// and the outputs derived from it.
fn checkpoint(
    dir: &Path,
    s: &mut PpoCheckpoint,
    nets: &Networks,
    total: u64,
    clock: &SessionClock,
    curve: Option<run::CurvePlot>,
) -> Result<(), TrainError> {
    let time = clock.now();
    s.wall_seconds = time.wall_seconds;
    s.cpu_seconds = time.cpu_seconds;
    s.last_critic_loss = None;
    // Checkpoint first: if we die after it, the outputs are rewritten on resume.
    run::write_checkpoint(dir, s)?;
    let plot = curve.filter(|_| s.updates == total || s.updates % 10 == 0);
    trainer::write_outputs::<Ppo>(dir, s, nets, plot)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PPO run's networks and a prepared batch from real episodes.
    fn setup() -> (Networks, PpoCheckpoint, Prepared, PpoConfig) {
        crate::process::check().unwrap();
        let config = PpoConfig {
            segment: 64,
            episode_steps: 50,
            epoch_steps: 1 << 40,
            critic_hidden: vec![8],
            ..PpoConfig::default()
        };
        let (nets, actor, critic) = Networks::new(&config).unwrap();
        let model = nets.scenario.model().unwrap();
        let mut env = TrainEnv::new(&model, nets.scenario, 1, 50, time_feature(&config)).unwrap();
        let mut ckpt = PpoCheckpoint {
            format: CHECKPOINT_FORMAT.into(),
            actor_adam: Adam::new(actor.len(), config.actor_lr, 0.0),
            critic_adam: Adam::new(critic.len(), config.critic_lr, 0.0),
            normaliser: MeanStd::new(nets.dim),
            command: String::new(),
            git_revision: None,
            env_steps: 0,
            updates: 0,
            actor,
            critic,
            cursor: env.cursor().clone(),
            metrics: vec![],
            epoch: EpochSums::default(),
            wall_seconds: 0.0,
            cpu_seconds: 0.0,
            pending_critic_loss: None,
            last_critic_loss: None,
            config: config.clone(),
        };
        let policy = nets.policy(&ckpt.actor, &ckpt.normaliser.frozen()).unwrap();
        let opts = RunOptions {
            threads: 1,
            progress: false,
            ranks: crate::ranks::Ranks::LOCAL,
            curve: None,
            sole_run: false,
        };
        let seg = collect(
            &mut ckpt,
            &nets,
            policy,
            &mut env,
            &model,
            &config,
            &opts,
            &SessionClock::start(RunTime::ZERO, &opts),
        )
        .unwrap();
        let prepared = prepare(&ckpt, &nets, &seg, &config).unwrap();
        (nets, ckpt, prepared, config)
    }

    /// The batch with old log-probabilities set so that the ratios at the
    /// current parameters are `ratios`, and with advantages `adv`.
    fn with_ratios(
        nets: &Networks,
        ckpt: &PpoCheckpoint,
        p: &Prepared,
        ratios: &[f32],
        adv: &[f32],
    ) -> ActorBatch {
        let lp = nets
            .actor
            .log_probs(&ckpt.actor, &p.actor.input, &p.actor.actions, false)
            .unwrap()
            .log_prob
            .to_vec1::<f32>()
            .unwrap();
        let old: Vec<f32> = lp.iter().zip(ratios).map(|(l, r)| l - r.ln()).collect();
        let n = old.len();
        ActorBatch {
            input: p.actor.input.clone(),
            actions: p.actor.actions.clone(),
            advantages: Tensor::from_slice(adv, n, &super::super::nn::DEVICE).unwrap(),
            old_log_prob: Tensor::from_slice(&old, n, &super::super::nn::DEVICE).unwrap(),
            all_zero: false,
        }
    }

    /// The clipped surrogate against its definition, for chosen ratios and
    /// advantages; the KL of the pre-step policy; and no gradient from
    /// samples clipped on their inactive side.
    #[test]
    fn clipped_ratio_loss_kl_and_gradient() {
        let (nets, ckpt, prepared, _) = setup();
        let n = 64;
        let pick = [0.5f32, 1.0, 1.1, 1.5];
        let ratios: Vec<f32> = (0..n).map(|i| pick[i % 4]).collect();
        let adv: Vec<f32> = (0..n)
            .map(|i| if (i / 4) % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let batch = with_ratios(&nets, &ckpt, &prepared, &ratios, &adv);
        let mut params = ckpt.actor.clone();
        let mut adam = Adam::new(params.len(), 3e-4, 0.0);
        let step = actor_step(&nets.actor, &mut params, &mut adam, &batch, 0.2).unwrap();
        // −mean(min(A·r, A·clip(r, 0.8, 1.2))), worked in f64.
        let want = -(0..n)
            .map(|i| {
                let (a, r) = (f64::from(adv[i]), f64::from(ratios[i]));
                (a * r).min(a * r.clamp(0.8, 1.2))
            })
            .sum::<f64>()
            / n as f64;
        assert!(
            (step.loss - want).abs() < 1e-5,
            "loss {} vs {want}",
            step.loss
        );
        // Ratios 0.5 and 1.5 lie outside [0.8, 1.2]: half the batch.
        assert_eq!(step.clip_fraction, 0.5);
        // Approximate KL: mean(old − new) = −mean(ln r).
        let kl = -ratios.iter().map(|&r| f64::from(r).ln()).sum::<f64>() / n as f64;
        assert!((step.kl - kl).abs() < 1e-5, "kl {} vs {kl}", step.kl);
        assert_ne!(params, ckpt.actor, "unclipped samples move the actor");

        // Every sample clipped on its inactive side (A > 0 with r > 1.2,
        // A < 0 with r < 0.8): the objective is flat there, nothing moves.
        let ratios: Vec<f32> = (0..n).map(|i| if i % 2 == 0 { 1.5 } else { 0.5 }).collect();
        let adv: Vec<f32> = (0..n)
            .map(|i| if i % 2 == 0 { 1.0 } else { -1.0 })
            .collect();
        let batch = with_ratios(&nets, &ckpt, &prepared, &ratios, &adv);
        let mut params = ckpt.actor.clone();
        let mut adam = Adam::new(params.len(), 3e-4, 0.0);
        actor_step(&nets.actor, &mut params, &mut adam, &batch, 0.2).unwrap();
        assert_eq!(params, ckpt.actor, "clipped samples moved the actor");
    }

    /// The actor stops at the first iteration whose pre-step KL exceeds the
    /// threshold: the first iteration's KL is 0 (its policy is the one that
    /// collected the segment), so a tiny threshold stops after 2.
    #[test]
    fn kl_stop() {
        let (nets, ckpt, prepared, config) = setup();
        let run = |threshold: f64| {
            let mut c = ckpt.clone();
            let config = PpoConfig {
                kl_threshold: threshold,
                ..config.clone()
            };
            actor_phase(&mut c, &nets, &prepared, &config).unwrap()
        };
        let tiny = run(1e-12);
        assert_eq!(tiny.actor_iterations, 2);
        assert!(tiny.kl > 1e-12);
        let huge = run(1e9);
        assert_eq!(huge.actor_iterations, config.batch_iterations as u64);
    }
}
