//! DDPG (Lillicrap et al. 2016) as Tonic runs it (SWIMMER.md §5, §7).
//!
//! At global step `k` (0-based):
//! 1. The action is uniform in [−1, 1] while `k ≤ random_steps`, then the
//!    deterministic actor plus N(0, σ²) noise, clipped to [−1, 1].
//! 2. The transition goes into the replay; the observation is recorded for
//!    the normaliser.
//! 3. From `k = steps_before_batches` on, every `steps_between_batches`
//!    steps: `batch_iterations` batches of `batch_size`, each a critic step
//!    on `r + γ·Q'(s', μ'(s'))`, an actor step on `−Q(s, μ(s))` through the
//!    just-updated critic, and a Polyak update of both target networks;
//!    then the normaliser folds in the recorded observations.
//! 4. Every `epoch_steps` steps the deterministic actor is tested on the
//!    fixed evaluation seeds and the run is checkpointed.
//!
//! Determinism and resumption: every random number is a function of (seed,
//! stream, index) — the exploration of step `k`, the batches of update `u`,
//! the start of episode `e`. The replay is not stored: every action taken is
//! appended to `actions.bin` (little-endian f32), and on resume the episodes
//! that the replay window covers are re-simulated from their seeded starts
//! with those actions, which rebuilds the replay and the episode in progress
//! bit for bit. The checkpoint holds the networks, the target networks, the
//! optimiser moments and the normaliser.

use std::io::Write;
use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use candle_core::Tensor;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::actor::ActorNet;
use super::ddpg_config::DdpgConfig;
use super::env::{TrainEnv, Transition};
use super::nn::{matrix, scalar, MlpLayout, DEVICE};
use super::normaliser::{normalise_batch, MeanStd};
use super::replay::{Replay, TransitionRef};
use super::test_protocol::{test, TestSpec};
use super::EvalStats;
use crate::adam::Adam;
use crate::clock::{RunTime, SessionClock};
use crate::files::RunFileMode;
use crate::mujoco::Model;
use crate::policy::{AnyPolicy, Normaliser, ObservationKind, TimeFeature};
use crate::run::{
    self, derive_seed, git_revision, io, Progress, RunOptions, TrainError, TrainSummary,
};
use crate::swimmer::Scenario;
use crate::trainer::{self, Curves, Record, Trainer};

/// The `format` field of this trainer's checkpoints.
pub const CHECKPOINT_FORMAT: &str = "ncap-ddpg-checkpoint";
/// The action log of a run directory.
pub const ACTIONS: &str = "actions.bin";
const EXPLORE_STREAM: u64 = 0x4558_504c_4f52_4544;
const REPLAY_STREAM: u64 = 0x5245_504c_4159_4444;
const CRITIC_STREAM: u64 = 0x4352_4954_4943_4444;

/// One row of `metrics.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DdpgMetrics {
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
    /// Updates (groups of batches) so far.
    pub updates: u64,
    /// Training episodes finished since the previous row.
    pub train_episodes: u64,
    /// Their mean return (NaN if none).
    #[serde(with = "crate::run::nan_as_null")]
    pub train_return: f64,
    /// Mean critic loss over the batches since the previous row.
    #[serde(with = "crate::run::nan_as_null")]
    pub critic_loss: f64,
    /// Mean actor loss (−Q) over those batches.
    #[serde(with = "crate::run::nan_as_null")]
    pub actor_loss: f64,
    /// Mean Q of the replayed actions over those batches.
    #[serde(with = "crate::run::nan_as_null")]
    pub q: f64,
    /// Training episodes ended by an unstable simulation since the previous row.
    pub unstable: u64,
}

/// Sums since the last metrics row.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EpochSums {
    episodes: u64,
    return_sum: f64,
    unstable: u64,
    batches: u64,
    critic_loss: f64,
    actor_loss: f64,
    q: f64,
}

/// Everything needed to continue a run exactly (with `actions.bin`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DdpgCheckpoint {
    /// Always `ncap-ddpg-checkpoint`.
    pub format: String,
    /// The configuration.
    #[serde(deserialize_with = "super::ddpg_config::legacy_checkpoint_config")]
    pub config: DdpgConfig,
    /// The command line of the fresh run.
    pub command: String,
    /// Revision of the binary that started the run.
    pub git_revision: Option<String>,
    /// Environment steps taken.
    pub env_steps: u64,
    /// Updates done.
    pub updates: u64,
    /// Step index of the last update (Tonic's `last_steps`; 0 before any).
    pub last_update: u64,
    /// Start step of every episode begun so far.
    pub episode_starts: Vec<u64>,
    /// Actor parameters.
    pub actor: Vec<f32>,
    /// Its optimiser.
    pub actor_adam: Adam,
    /// Critic parameters.
    pub critic: Vec<f32>,
    /// Its optimiser.
    pub critic_adam: Adam,
    /// Target actor.
    pub target_actor: Vec<f32>,
    /// Target critic.
    pub target_critic: Vec<f32>,
    /// Observation statistics.
    pub normaliser: MeanStd,
    /// Metrics so far.
    pub metrics: Vec<DdpgMetrics>,
    /// Sums since the last metrics row.
    pub epoch: EpochSums,
    /// Wall time of all sessions so far, s.
    pub wall_seconds: f64,
    /// CPU time of all sessions so far, s; NaN where not counted
    /// ([`crate::clock`]; absent in checkpoints from before stop 27).
    #[serde(default = "crate::clock::unmeasured", with = "crate::run::nan_as_null")]
    pub cpu_seconds: f64,
    /// CRC-32 of the action log's first `env_steps` actions, so a log that
    /// changed since (one flipped byte) is refused on resume. Absent in
    /// checkpoints from before stop 19, whose log is taken as it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actions_crc32: Option<u32>,
}

impl DdpgCheckpoint {
    /// A run of `config` before its first step: targets equal to the
    /// online networks `actor` and `critic`, fresh optimisers, an empty
    /// normaliser of `dim` values and no action logged yet. Its command and
    /// revision are empty; a real run sets them.
    pub fn fresh(config: DdpgConfig, dim: usize, actor: Vec<f32>, critic: Vec<f32>) -> Self {
        DdpgCheckpoint {
            format: CHECKPOINT_FORMAT.into(),
            actor_adam: Adam::new(actor.len(), config.actor_lr, 0.0),
            critic_adam: Adam::new(critic.len(), config.critic_lr, 0.0),
            target_actor: actor.clone(),
            target_critic: critic.clone(),
            normaliser: MeanStd::new(dim),
            command: String::new(),
            git_revision: None,
            env_steps: 0,
            updates: 0,
            last_update: 0,
            episode_starts: vec![0],
            actor,
            critic,
            metrics: Vec::new(),
            epoch: EpochSums::default(),
            wall_seconds: 0.0,
            cpu_seconds: 0.0,
            actions_crc32: Some(0),
            config,
        }
    }
}

/// The networks of a run.
#[derive(Debug, Clone)]
pub struct Networks {
    /// The deterministic actor.
    pub actor: ActorNet,
    /// Q(s, a).
    pub critic: MlpLayout,
    /// Observation length.
    pub dim: usize,
    /// The task and body it trains in.
    pub scenario: Scenario,
}

impl Networks {
    /// The networks for `config` and their initial parameters.
    pub fn new(config: &DdpgConfig) -> Result<(Networks, Vec<f32>, Vec<f32>), TrainError> {
        let time = TimeFeature {
            horizon: config.episode_steps,
        };
        let scenario = config.scenario()?;
        let (actor, actor_params) =
            config
                .policy
                .actor(scenario, time, config.mlp_actor_input, config.seed)?;
        let dim = ObservationKind::Full { time: Some(time) }.len(scenario);
        // Q(s, a) reads the observation and the action.
        let (critic, critic_params) = super::critic(
            dim + config.joints,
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

    /// The deterministic policy.
    pub fn policy(&self, actor: &[f32], normaliser: &Normaliser) -> Result<AnyPolicy, TrainError> {
        self.actor.policy(actor, normaliser)
    }
}

/// The deterministic policy a fresh run of `config` starts from: the
/// actor's initial weights and an empty normaliser, before any update.
pub fn initial_policy(config: &DdpgConfig) -> Result<AnyPolicy, TrainError> {
    let (nets, actor, _) = Networks::new(config)?;
    nets.policy(&actor, &MeanStd::new(nets.dim).frozen())
}

/// DDPG, as the shared run lifecycle ([`crate::trainer`]) drives it.
#[derive(Debug, Clone, Copy)]
pub struct Ddpg;

impl Trainer for Ddpg {
    const NAME: &'static str = "ddpg";
    const CHECKPOINT_FORMAT: &'static str = CHECKPOINT_FORMAT;
    const RUN_FILES: &'static [&'static str] = &[ACTIONS];
    const ABOUT: &'static str =
        "DDPG with Tonic's defaults (replay 1e6, 50 batches of 100 every 50 steps)";
    const FLAGS: &'static [&'static [crate::flags::Flag]] = &[crate::flags::RL, crate::flags::DDPG];
    type Config = DdpgConfig;
    type Checkpoint = DdpgCheckpoint;
    type Row = DdpgMetrics;
    type Nets = Networks;

    fn validated(
        config: DdpgConfig,
    ) -> Result<crate::config::Valid<DdpgConfig>, crate::config::ConfigError> {
        config.validated()
    }

    fn default_mlp() -> crate::config::PolicyConfig {
        crate::config::PolicyConfig::mlp(&[256, 256], crate::policy::Activation::Relu)
    }

    fn initial_policy(config: &DdpgConfig) -> Result<AnyPolicy, TrainError> {
        initial_policy(config)
    }

    fn read_config(stored: serde_json::Value) -> Result<DdpgConfig, serde_json::Error> {
        super::ddpg_config::legacy_checkpoint_config(stored)
    }

    fn test_description(config: &DdpgConfig) -> String {
        match config.test_protocol {
            super::TestProtocol::Tonic => {
                "the tonic test (greedy, a continuing test stream)".into()
            }
            super::TestProtocol::Fixed => "the fixed test (greedy on fixed episodes)".into(),
        }
    }

    fn preflight() -> Result<(), TrainError> {
        crate::process::check()
    }

    fn fresh(config: DdpgConfig, command: String) -> Result<DdpgCheckpoint, TrainError> {
        let (nets, actor, critic) = Networks::new(&config)?;
        Ok(DdpgCheckpoint {
            command,
            git_revision: git_revision(),
            ..DdpgCheckpoint::fresh(config, nets.dim, actor, critic)
        })
    }

    /// A fresh, empty action log.
    fn create_run_files(dir: &Path) -> Result<(), TrainError> {
        crate::files::open_run_file(&dir.join(ACTIONS), RunFileMode::CreateNew)
            .map(|_| ())
            .map_err(|e| io(&dir.join(ACTIONS), e))
    }

    fn check(ckpt: &DdpgCheckpoint, path: &Path) -> Result<(), TrainError> {
        let config = &ckpt.config;
        config.validate()?;
        let bad = |what: &str| run::inconsistent(path, what);
        let (nets, a0, c0) = Networks::new(config)?;
        for (v, n, what) in [
            (&ckpt.actor, a0.len(), "actor"),
            (&ckpt.target_actor, a0.len(), "target actor"),
            (&ckpt.critic, c0.len(), "critic"),
            (&ckpt.target_critic, c0.len(), "target critic"),
        ] {
            if v.len() != n || v.iter().any(|x| !x.is_finite()) {
                return Err(bad(&format!(
                    "{what} parameters that do not fit the configuration"
                )));
            }
        }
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
        if ckpt.env_steps > config.total_steps()
            || ckpt.episode_starts.first() != Some(&0)
            || ckpt.episode_starts.windows(2).any(|w| w[0] >= w[1])
            || ckpt
                .episode_starts
                .last()
                .is_some_and(|&s| s > ckpt.env_steps)
        {
            return Err(bad("step counts"));
        }
        Ok(())
    }

    /// A fresh run and a resumed one start alike: the replay and the
    /// episode in progress are re-simulated from the action log (empty
    /// for a fresh run), after checking it is the log the checkpoint counted.
    fn run(
        mut ckpt: DdpgCheckpoint,
        dir: &Path,
        opts: &RunOptions,
    ) -> Result<TrainSummary, TrainError> {
        let config = ckpt.config.clone();
        let (nets, _, _) = Networks::new(&config)?;
        let (actions, crc) = read_actions(dir, ckpt.env_steps, config.joints)?;
        match ckpt.actions_crc32 {
            Some(want) if want != crc => {
                return Err(io(
                    &dir.join(ACTIONS),
                    format!(
                        "its first {} actions have CRC-32 {crc:08x}, the checkpoint recorded {want:08x}: the log changed since",
                        ckpt.env_steps
                    ),
                ))
            }
            _ => ckpt.actions_crc32 = Some(crc),
        }
        let model = nets.scenario.model()?;
        let (env, replay) = rebuild(&ckpt, &nets, &model, &actions)?;
        run_ddpg(ckpt, nets, model, env, replay, dir, opts)
    }

    fn record(ckpt: &DdpgCheckpoint) -> Record<'_, Ddpg> {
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

    fn policy(ckpt: &DdpgCheckpoint, nets: &Networks) -> Result<AnyPolicy, TrainError> {
        nets.policy(&ckpt.actor, &ckpt.normaliser.frozen())
    }

    fn curves(ckpt: &DdpgCheckpoint, policy: &AnyPolicy) -> Curves {
        let title = format!(
            "DDPG, N = {} joints, {}",
            ckpt.config.joints,
            policy.label()
        );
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
    config: crate::config::Valid<DdpgConfig>,
    dir: &Path,
    command: String,
    opts: &RunOptions,
) -> Result<TrainSummary, TrainError> {
    trainer::train::<Ddpg>(config, dir, command, opts)
}

/// Continue the run in `dir` from its last checkpoint.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<TrainSummary, TrainError> {
    trainer::resume::<Ddpg>(dir, opts)
}

/// The first `steps` actions of the log, which is cut back to them (a run
/// killed after its last checkpoint may have logged more), and their CRC-32.
fn read_actions(dir: &Path, steps: u64, joints: usize) -> Result<(Vec<f32>, u32), TrainError> {
    let path = dir.join(ACTIONS);
    let need = steps
        .checked_mul(joints as u64 * 4)
        .ok_or_else(|| io(&path, "step count overflows"))?;
    let file =
        crate::files::open_run_file(&path, RunFileMode::ReadWrite).map_err(|e| io(&path, e))?;
    let have = file.metadata().map_err(|e| io(&path, e))?.len();
    if have < need {
        return Err(io(
            &path,
            format!("holds {have} bytes, the checkpoint needs {need}: the log is not this run's"),
        ));
    }
    file.set_len(need).map_err(|e| io(&path, e))?;
    drop(file);
    let bytes = crate::files::read_run_bytes(&path, need).map_err(|e| io(&path, e))?;
    let crc = crc32fast::hash(&bytes);
    Ok((
        bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect(),
        crc,
    ))
}

/// Re-simulate the episodes the replay window covers with the logged
/// actions: the replay and the episode in progress, as they were.
fn rebuild(
    ckpt: &DdpgCheckpoint,
    nets: &Networks,
    model: &Arc<Model>,
    actions: &[f32],
) -> Result<(TrainEnv, Replay), TrainError> {
    let c = &ckpt.config;
    let n = c.joints;
    let window = ckpt.env_steps.saturating_sub(c.replay_size as u64);
    // The episode holding the window's first step.
    let first = ckpt
        .episode_starts
        .iter()
        .rposition(|&s| s <= window)
        .unwrap_or(0);
    let time = TimeFeature {
        horizon: c.episode_steps,
    };
    let mut env = TrainEnv::restore(
        model,
        nets.scenario,
        c.seed,
        c.episode_steps,
        time,
        &super::env::EpisodeCursor {
            episode: first as u64,
            actions: Vec::new(),
            episode_return: 0.0,
        },
    )?;
    let mut replay = Replay::new(c.replay_size, nets.dim, n);
    let mut next_episode = first + 1;
    for k in ckpt.episode_starts[first]..ckpt.env_steps {
        let obs = env.observation().to_vec();
        let a = &actions[k as usize * n..(k as usize + 1) * n];
        let t = env.act(a)?;
        if k >= window {
            store(&mut replay, &obs, a, &t, c.discount);
        }
        if t.reset {
            // The episode boundaries must be the ones the run saw.
            if ckpt.episode_starts.get(next_episode) != Some(&(k + 1)) {
                return Err(io(
                    Path::new(ACTIONS),
                    format!(
                        "re-simulation ended an episode at step {} where the run did not",
                        k + 1
                    ),
                ));
            }
            next_episode += 1;
        }
    }
    if next_episode != ckpt.episode_starts.len() {
        return Err(io(
            Path::new(ACTIONS),
            "re-simulation did not reach the run's last episode",
        ));
    }
    Ok((env, replay))
}

fn store(replay: &mut Replay, obs: &[f32], action: &[f32], t: &Transition, discount: f64) {
    replay.push(&TransitionRef {
        observation: obs,
        action,
        reward: t.reward as f32,
        next_observation: &t.next_observation,
        discount: if t.terminal { 0.0 } else { discount as f32 },
    });
}

fn run_ddpg(
    mut ckpt: DdpgCheckpoint,
    nets: Networks,
    model: Arc<Model>,
    mut env: TrainEnv,
    mut replay: Replay,
    dir: &Path,
    opts: &RunOptions,
) -> Result<TrainSummary, TrainError> {
    let config = ckpt.config.clone();
    let total = config.total_steps();
    let clock = SessionClock::start(
        RunTime {
            wall_seconds: ckpt.wall_seconds,
            cpu_seconds: ckpt.cpu_seconds,
        },
        opts,
    );
    let start_steps = ckpt.env_steps;
    let mut progress = Progress::new(opts.progress, "step", total, ckpt.env_steps);
    let log_path = dir.join(ACTIONS);
    let mut log = std::io::BufWriter::new(
        crate::files::open_run_file(&log_path, RunFileMode::Append)
            .map_err(|e| io(&log_path, e))?,
    );
    // The log's CRC-32 so far, carried on as it grows.
    let mut log_crc = crc32fast::Hasher::new_with_initial(ckpt.actions_crc32.unwrap_or(0));
    if ckpt.metrics.is_empty() {
        let row = metrics_row(&ckpt, &nets, &model, opts, clock.at_start())?;
        ckpt.metrics.push(row);
    }
    let mut policy = nets.policy(&ckpt.actor, &ckpt.normaliser.frozen())?;
    let mut mean = vec![0.0f64; config.joints];
    while ckpt.env_steps < total {
        let k = ckpt.env_steps;
        let obs = env.observation().to_vec();
        // Tonic's `NormalActionNoise`: uniform actions while k ≤ random_steps.
        let action = if k > config.random_steps {
            // NCAP's oscillator stands at the episode's step (the random
            // phase does not step the actor).
            seek(&mut policy, env.episode_step());
            let obs64: Vec<f64> = obs.iter().map(|&x| f64::from(x)).collect();
            let act_obs = super::rollout_observation(&policy, &obs64, nets.scenario);
            policy.as_policy().act(act_obs, &mut mean)?;
            let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(config.seed, EXPLORE_STREAM, k));
            mean.iter()
                .map(|&m| {
                    let z: f64 = rng.sample(rand_distr::StandardNormal);
                    ((m + config.exploration_noise * z) as f32).clamp(-1.0, 1.0)
                })
                .collect::<Vec<f32>>()
        } else {
            let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(config.seed, EXPLORE_STREAM, k));
            (0..config.joints)
                .map(|_| (2.0 * crate::random::unit_f64(&mut rng) - 1.0) as f32)
                .collect()
        };
        if action.iter().any(|a| !a.is_finite()) {
            return Err(TrainError::Diverged {
                at: format!("step {k}"),
                what: "the actor's action",
            });
        }
        for a in &action {
            log.write_all(&a.to_le_bytes())
                .map_err(|e| io(&log_path, e))?;
            log_crc.update(&a.to_le_bytes());
        }
        ckpt.normaliser.record(&obs);
        let t = env.act(&action)?;
        store(&mut replay, &obs, &action, &t, config.discount);
        ckpt.env_steps += 1;
        if let Some(r) = t.finished_return {
            ckpt.epoch.episodes += 1;
            ckpt.epoch.return_sum += r;
            ckpt.epoch.unstable += u64::from(t.terminal);
            ckpt.episode_starts.push(ckpt.env_steps);
        }
        // Tonic's `Buffer.ready(steps)` with steps = k.
        if k >= config.steps_before_batches && k - ckpt.last_update >= config.steps_between_batches
        {
            update(&mut ckpt, &nets, &replay)?;
            ckpt.last_update = k;
            ckpt.normaliser.update();
            policy = nets.policy(&ckpt.actor, &ckpt.normaliser.frozen())?;
        }
        if ckpt.env_steps % config.epoch_steps == 0 || ckpt.env_steps == total {
            let time = clock.now();
            let row = metrics_row(&ckpt, &nets, &model, opts, time)?;
            ckpt.metrics.push(row);
            ckpt.epoch = EpochSums::default();
            ckpt.wall_seconds = time.wall_seconds;
            ckpt.cpu_seconds = time.cpu_seconds;
            // The log first, then the checkpoint that counts it.
            log.flush().map_err(|e| io(&log_path, e))?;
            log.get_ref().sync_data().map_err(|e| io(&log_path, e))?;
            ckpt.actions_crc32 = Some(log_crc.clone().finalize());
            run::write_checkpoint(dir, &ckpt)?;
            trainer::write_outputs::<Ddpg>(dir, &ckpt, &nets, opts.curve)?;
            let m = &ckpt.metrics[ckpt.metrics.len() - 1];
            progress.update(
                ckpt.env_steps,
                ckpt.env_steps - start_steps,
                m.eval_return,
                &format!("q {:.2}", m.q),
            );
        }
    }
    trainer::write_outputs::<Ddpg>(dir, &ckpt, &nets, opts.curve)?;
    progress.finish();
    Ok(TrainSummary {
        dir: dir.to_path_buf(),
        progress: format!("{} steps, {} updates", ckpt.env_steps, ckpt.updates),
        generations: ckpt.updates as usize,
        env_steps: ckpt.env_steps,
        final_return: ckpt.metrics.last().map_or(f64::NAN, |m| m.eval_return),
        theta: ckpt.actor,
        mpi: None,
    })
}

/// Put an NCAP policy's oscillator at step `t` of its episode.
fn seek(policy: &mut AnyPolicy, t: usize) {
    if let AnyPolicy::Ncap(p) = policy {
        p.controller_mut().seek(t as u64);
    }
}

/// The critic input: normalised observations beside the actions.
fn critic_input(normalised: &Tensor, actions: &Tensor) -> candle_core::Result<Tensor> {
    Tensor::cat(&[normalised, actions], 1)
}

/// One update: `batch_iterations` batches (critic, actor, targets).
fn update(ckpt: &mut DdpgCheckpoint, nets: &Networks, replay: &Replay) -> Result<(), TrainError> {
    let c = ckpt.config.clone();
    let frozen = ckpt.normaliser.frozen();
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(c.seed, REPLAY_STREAM, ckpt.updates));
    for _ in 0..c.batch_iterations {
        let batch = replay.sample(c.batch_size, &mut rng);
        let (stats, _) = train_batch(ckpt, nets, &batch, &frozen)?;
        let e = &mut ckpt.epoch;
        e.batches += 1;
        e.critic_loss += stats.critic_loss;
        e.actor_loss += stats.actor_loss;
        e.q += stats.q;
    }
    ckpt.updates += 1;
    if !ckpt.actor.iter().chain(&ckpt.critic).all(|v| v.is_finite()) {
        return Err(TrainError::Diverged {
            at: format!("update {}", ckpt.updates),
            what: "the parameters",
        });
    }
    Ok(())
}

/// What one batch reports.
#[derive(Debug, Clone, Copy)]
struct BatchStats {
    critic_loss: f64,
    actor_loss: f64,
    q: f64,
}

/// Where a batch's time goes, s.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BatchTimes {
    /// Critic step: target actor and critic forward, critic forward and backward, Adam.
    pub critic: f64,
    /// Actor step: actor and critic forward, backward through both, Adam.
    pub actor: f64,
    /// Polyak update of the target networks.
    pub targets: f64,
}

/// Multiply-adds of the weight matrices in one batch of `config`, the model
/// the benchmark's efficiency figure divides by. Per sample, with `A` and
/// `C` the actor's and the critic's forward multiply-adds
/// ([`super::nn::multiply_adds`]; the NCAP actor's are counted as 0, a few
/// dozen), and a backward pass costing twice its forward one:
///
/// * critic step: target actor and target critic forward (`A + C`), the
///   critic's forward and backward (`3C`);
/// * actor step: actor and critic forward (`A + C`), backward through the
///   critic to its input only (`C`: its weights are constant here, and
///   [`super::constant_product`] skips their gradient, which candle's own
///   product would compute and discard) and through the actor (`2A`).
///
/// In all `4A + 6C` per sample, times the batch size.
pub fn batch_multiply_adds(config: &DdpgConfig) -> Result<f64, TrainError> {
    let (nets, _, _) = Networks::new(config)?;
    let actor = match &nets.actor {
        ActorNet::Mlp { layout, .. } => super::nn::multiply_adds(&layout.sizes),
        ActorNet::Ncap(_) => 0,
    };
    let critic = super::nn::multiply_adds(&nets.critic.sizes);
    Ok((4 * actor + 6 * critic) as f64 * config.batch_size as f64)
}

/// One batch: a critic step, an actor step through the updated critic, and
/// the target update.
fn train_batch(
    ckpt: &mut DdpgCheckpoint,
    nets: &Networks,
    batch: &super::replay::Batch,
    frozen: &Normaliser,
) -> Result<(BatchStats, BatchTimes), TrainError> {
    batch_step(ckpt, nets, batch, frozen).map(|(stats, times, _)| (stats, times))
}

/// The gradients one batch stepped on (for the checks against an
/// independent computation).
#[derive(Debug, Clone)]
#[cfg_attr(not(test), allow(dead_code))]
struct BatchGrads {
    critic: Vec<f32>,
    actor: Vec<f32>,
}

/// [`train_batch`], also returning the gradients it stepped on.
fn batch_step(
    ckpt: &mut DdpgCheckpoint,
    nets: &Networks,
    batch: &super::replay::Batch,
    frozen: &Normaliser,
) -> Result<(BatchStats, BatchTimes, BatchGrads), TrainError> {
    let c = &ckpt.config;
    let (b, d, n) = (c.batch_size, nets.dim, c.joints);
    let tau = c.target_coeff as f32;
    let keep = 1.0 - tau;
    let t0 = Instant::now();
    let obs_norm = normalise_batch(frozen, &batch.observations);
    let next_norm = normalise_batch(frozen, &batch.next_observations);
    let obs_t = matrix(&obs_norm, b, d)?;
    let next_t = matrix(&next_norm, b, d)?;
    // Critic: regress Q(s, a) on r + γ·Q'(s', μ'(s')).
    let next_input = nets
        .actor
        .prepare(&batch.next_observations, &next_norm, d)?;
    let next_actions = nets.actor.forward(&ckpt.target_actor, &next_input)?;
    let target_critic = nets.critic.tensors(&ckpt.target_critic, false)?;
    let next_q = nets
        .critic
        .forward(&target_critic, &critic_input(&next_t, &next_actions)?)?
        .flatten_all()?;
    let rewards = Tensor::from_slice(&batch.rewards, b, &DEVICE)?;
    let discounts = Tensor::from_slice(&batch.discounts, b, &DEVICE)?;
    let targets = rewards.add(&discounts.mul(&next_q)?)?.detach();
    let critic_t = nets.critic.tensors(&ckpt.critic, true)?;
    let actions = matrix(&batch.actions, b, n)?;
    let q = nets
        .critic
        .forward(&critic_t, &critic_input(&obs_t, &actions)?)?
        .flatten_all()?;
    let critic_loss = q.sub(&targets)?.sqr()?.mean_all()?;
    let critic_grad = critic_t.flat_grad(&critic_loss.backward()?)?;
    ckpt.critic_adam.descend(&mut ckpt.critic, &critic_grad);
    let t1 = Instant::now();
    // Actor: ascend Q(s, μ(s)) through the updated critic (held constant).
    let input = nets.actor.prepare(&batch.observations, &obs_norm, d)?;
    let (mu, trainable) = nets.actor.forward_trainable(&ckpt.actor, &input)?;
    let critic_now = nets.critic.tensors(&ckpt.critic, false)?;
    let actor_loss = nets
        .critic
        .forward(&critic_now, &critic_input(&obs_t, &mu)?)?
        .mean_all()?
        .neg()?;
    let actor_grad = trainable.flat_grad(&actor_loss.backward()?)?;
    ckpt.actor_adam.descend(&mut ckpt.actor, &actor_grad);
    let t2 = Instant::now();
    // Targets: t ← (1 − τ)·t + τ·o, as torch's `mul_` then `add_` in f32.
    for (t, o) in ckpt
        .target_actor
        .iter_mut()
        .zip(&ckpt.actor)
        .chain(ckpt.target_critic.iter_mut().zip(&ckpt.critic))
    {
        *t = *t * keep + tau * *o;
    }
    let t3 = Instant::now();
    Ok((
        BatchStats {
            critic_loss: scalar(&critic_loss)?,
            actor_loss: scalar(&actor_loss)?,
            q: scalar(&q.mean_all()?)?,
        },
        BatchTimes {
            critic: (t1 - t0).as_secs_f64(),
            actor: (t2 - t1).as_secs_f64(),
            targets: (t3 - t2).as_secs_f64(),
        },
        BatchGrads {
            critic: critic_grad,
            actor: actor_grad,
        },
    ))
}

/// For benchmarks: fill a replay with `config.batch_size · 10` random
/// transitions, then time `batches` batches and return the mean time of
/// each part. The run directory is not touched.
pub fn profile_batches(config: &DdpgConfig, batches: usize) -> Result<BatchTimes, TrainError> {
    config.validate()?;
    crate::process::check()?;
    let (nets, actor, critic) = Networks::new(config)?;
    let model = nets.scenario.model()?;
    let time = TimeFeature {
        horizon: config.episode_steps,
    };
    let mut env = TrainEnv::new(
        &model,
        nets.scenario,
        config.seed,
        config.episode_steps,
        time,
    )?;
    let mut replay = Replay::new(config.replay_size, nets.dim, config.joints);
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    for _ in 0..config.batch_size * 10 {
        let obs = env.observation().to_vec();
        let a: Vec<f32> = (0..config.joints)
            .map(|_| (2.0 * crate::random::unit_f64(&mut rng) - 1.0) as f32)
            .collect();
        let t = env.act(&a)?;
        store(&mut replay, &obs, &a, &t, config.discount);
    }
    let mut ckpt = DdpgCheckpoint::fresh(config.clone(), nets.dim, actor, critic);
    let frozen = ckpt.normaliser.frozen();
    let mut total = BatchTimes::default();
    for _ in 0..batches {
        let batch = replay.sample(config.batch_size, &mut rng);
        let (_, t) = train_batch(&mut ckpt, &nets, &batch, &frozen)?;
        total.critic += t.critic;
        total.actor += t.actor;
        total.targets += t.targets;
    }
    let k = batches.max(1) as f64;
    Ok(BatchTimes {
        critic: total.critic / k,
        actor: total.actor / k,
        targets: total.targets / k,
    })
}

fn metrics_row(
    ckpt: &DdpgCheckpoint,
    nets: &Networks,
    model: &Arc<Model>,
    opts: &RunOptions,
    time: RunTime,
) -> Result<DdpgMetrics, TrainError> {
    let c = &ckpt.config;
    let policy = nets.policy(&ckpt.actor, &ckpt.normaliser.frozen())?;
    // Tonic's DDPG tests greedily: no action noise.
    let spec = TestSpec {
        protocol: c.test_protocol,
        seed: c.seed,
        index: ckpt.metrics.len() as u64,
        episodes: c.test_episodes,
        steps: c.episode_steps,
        scenario: nets.scenario,
        sigma: None,
    };
    let EvalStats { mean, min, max } =
        test(model, &policy, &spec, opts.threads).map_err(|source| TrainError::Evaluation {
            at: format!("{} env steps", ckpt.env_steps),
            source,
        })?;
    let e = &ckpt.epoch;
    let per_batch = |v: f64| {
        if e.batches == 0 {
            f64::NAN
        } else {
            v / e.batches as f64
        }
    };
    Ok(DdpgMetrics {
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
        critic_loss: per_batch(e.critic_loss),
        actor_loss: per_batch(e.actor_loss),
        q: per_batch(e.q),
        unstable: e.unstable,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// After a batch, every target parameter is `(1 − τ)·t + τ·o` of the
    /// target before and the online parameter after the batch's steps, in
    /// f32 as torch's `mul_(1 − τ)` then `add_(τ·o)`.
    #[test]
    fn polyak_targets_follow_the_updated_networks() {
        crate::process::check().unwrap();
        let config = DdpgConfig {
            policy: crate::config::PolicyConfig::mlp(&[8], crate::policy::Activation::Relu),
            critic_hidden: vec![16],
            batch_size: 16,
            target_coeff: 0.25,
            ..DdpgConfig::default()
        };
        let (nets, actor, critic) = Networks::new(&config).unwrap();
        // Targets apart from the online networks, so the mix shows.
        let mut ckpt = DdpgCheckpoint {
            target_actor: actor.iter().map(|v| v * 0.5 + 0.01).collect(),
            target_critic: critic.iter().map(|v| v * 0.5 - 0.01).collect(),
            ..DdpgCheckpoint::fresh(config.clone(), nets.dim, actor, critic)
        };
        let d = nets.dim;
        let batch = super::super::replay::Batch {
            observations: (0..16 * d).map(|i| ((i % 11) as f32 - 5.0) * 0.1).collect(),
            actions: (0..16 * 5).map(|i| ((i % 7) as f32 - 3.0) * 0.2).collect(),
            rewards: (0..16).map(|i| i as f32 * 0.05).collect(),
            next_observations: (0..16 * d).map(|i| ((i % 13) as f32 - 6.0) * 0.1).collect(),
            discounts: vec![0.99; 16],
        };
        let before = ckpt.clone();
        let frozen = ckpt.normaliser.frozen();
        train_batch(&mut ckpt, &nets, &batch, &frozen).unwrap();
        assert_ne!(ckpt.actor, before.actor);
        assert_ne!(ckpt.critic, before.critic);
        let (tau, keep) = (0.25f32, 0.75f32);
        for (t, (t0, o)) in ckpt
            .target_actor
            .iter()
            .zip(before.target_actor.iter().zip(&ckpt.actor))
        {
            assert_eq!(t.to_bits(), (t0 * keep + tau * o).to_bits());
        }
        for (t, (t0, o)) in ckpt
            .target_critic
            .iter()
            .zip(before.target_critic.iter().zip(&ckpt.critic))
        {
            assert_eq!(t.to_bits(), (t0 * keep + tau * o).to_bits());
        }
        // No hidden state: the same batch from the same state gives the same networks.
        let mut again = before.clone();
        train_batch(&mut again, &nets, &batch, &frozen).unwrap();
        assert_eq!(again.actor, ckpt.actor);
    }

    /// One batch against an independent NumPy computation of the
    /// reference's formulas (`scripts/ddpg_one_update.py`, its output
    /// committed in `tests/data/ddpg-one-update/case.json`): the critic's
    /// loss and gradient, the actor's loss and gradient through the updated
    /// critic, Adam's first step on both, and both Polyak targets. A change
    /// of order (actor before critic), of the target (no discount, online
    /// instead of target networks), of the normalisation or of Adam fails it;
    /// the actor reading normalised observations, as ours did before stop
    /// 23, is checked to fail it.
    #[test]
    fn one_update_matches_numpy() {
        crate::process::check().unwrap();
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/ddpg-one-update/case.json"
        );
        let case: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let f32s = |v: &serde_json::Value| -> Vec<f32> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect()
        };
        let f64s = |v: &serde_json::Value| -> Vec<f64> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        };
        let widths = |v: &serde_json::Value| -> Vec<usize> {
            v.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_u64().unwrap() as usize)
                .collect()
        };
        let (inp, want) = (&case["inputs"], &case["expected"]);
        let joints = case["joints"].as_u64().unwrap() as usize;
        let config = DdpgConfig {
            joints,
            policy: crate::config::PolicyConfig::mlp(
                &widths(&case["actor_hidden"]),
                crate::policy::Activation::Relu,
            ),
            critic_hidden: widths(&case["critic_hidden"]),
            batch_size: inp["rewards"].as_array().unwrap().len(),
            target_coeff: case["tau"].as_f64().unwrap(),
            actor_lr: case["lr"].as_f64().unwrap(),
            critic_lr: case["lr"].as_f64().unwrap(),
            ..DdpgConfig::default()
        };
        let (nets, actor, critic) = Networks::new(&config).unwrap();
        assert_eq!(nets.dim, case["dim"].as_u64().unwrap() as usize);
        let (actor0, critic0) = (f32s(&inp["actor"]), f32s(&inp["critic"]));
        assert_eq!((actor0.len(), critic0.len()), (actor.len(), critic.len()));
        let mut ckpt = DdpgCheckpoint {
            target_actor: f32s(&inp["target_actor"]),
            target_critic: f32s(&inp["target_critic"]),
            ..DdpgCheckpoint::fresh(config.clone(), nets.dim, actor0, critic0)
        };
        let frozen = Normaliser {
            mean: f32s(&inp["normaliser_mean"]),
            std: f32s(&inp["normaliser_std"]),
        };
        let batch = super::super::replay::Batch {
            observations: f32s(&inp["observations"]),
            actions: f32s(&inp["actions"]),
            rewards: f32s(&inp["rewards"]),
            next_observations: f32s(&inp["next_observations"]),
            discounts: f32s(&inp["discounts"]),
        };
        // The actor this project had before stop 23 (reading normalised
        // observations) misses the reference's actor gradient.
        {
            let old = DdpgConfig {
                mlp_actor_input: super::super::MlpActorInput::Normalised,
                ..config.clone()
            };
            let (old_nets, _, _) = Networks::new(&old).unwrap();
            let mut c = DdpgCheckpoint {
                config: old,
                ..ckpt.clone()
            };
            let (_, _, g) = batch_step(&mut c, &old_nets, &batch, &frozen).unwrap();
            let want = f64s(&want["actor_grad"]);
            let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let worst = g
                .actor
                .iter()
                .zip(&want)
                .map(|(g, w)| (f64::from(*g) - w).abs() / scale)
                .fold(0.0f64, f64::max);
            assert!(
                worst > 1e-2,
                "a normalised actor input went unnoticed ({worst})"
            );
        }
        let (stats, _, grads) = batch_step(&mut ckpt, &nets, &batch, &frozen).unwrap();
        // f32 against f64: a relative tolerance on the scale of each vector.
        let close = |what: &str, got: &[f32], want: &[f64]| {
            assert_eq!(got.len(), want.len(), "{what}");
            let scale = want.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-6);
            for (i, (g, w)) in got.iter().zip(want).enumerate() {
                let err = (f64::from(*g) - w).abs() / scale;
                assert!(err < 2e-5, "{what}[{i}]: {g} vs {w} (scale {scale})");
            }
        };
        let scalar = |what: &str, got: f64, want: f64| {
            assert!(
                (got - want).abs() <= 1e-5 * want.abs().max(1.0),
                "{what}: {got} vs {want}"
            );
        };
        scalar(
            "critic loss",
            stats.critic_loss,
            want["critic_loss"].as_f64().unwrap(),
        );
        scalar(
            "actor loss",
            stats.actor_loss,
            want["actor_loss"].as_f64().unwrap(),
        );
        close(
            "critic gradient",
            &grads.critic,
            &f64s(&want["critic_grad"]),
        );
        close("actor gradient", &grads.actor, &f64s(&want["actor_grad"]));
        close("critic", &ckpt.critic, &f64s(&want["critic"]));
        close("actor", &ckpt.actor, &f64s(&want["actor"]));
        close(
            "target actor",
            &ckpt.target_actor,
            &f64s(&want["target_actor"]),
        );
        close(
            "target critic",
            &ckpt.target_critic,
            &f64s(&want["target_critic"]),
        );

        // The normaliser after two updates of a known sequence.
        let n = &case["normaliser"];
        let mut ms = MeanStd::new(nets.dim);
        for block in n["observations"].as_array().unwrap() {
            for row in block.as_array().unwrap() {
                ms.record(&f32s(row));
            }
            ms.update();
        }
        assert_eq!(ms.count, n["count"].as_u64().unwrap());
        for (what, got, want) in [
            ("mean", &ms.mean, f64s(&n["mean"])),
            ("mean_sq", &ms.mean_sq, f64s(&n["mean_sq"])),
            ("std", &ms.std, f64s(&n["std"])),
        ] {
            for (g, w) in got.iter().zip(&want) {
                assert!(
                    (g - w).abs() <= 1e-12 * w.abs().max(1.0),
                    "{what}: {g} vs {w}"
                );
            }
        }
    }
}
