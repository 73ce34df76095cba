//! OpenAI-ES (Salimans et al. 2017) as the paper ran it (SWIMMER.md §5).
//!
//! Per generation `g`, with θ the current mean policy and `P` candidates:
//! 1. `P/2` noise vectors `ε_j ~ N(0, σ²)`; candidates `θ + ε_j` and `θ − ε_j`.
//! 2. One deterministic episode each; both members of a pair start from the
//!    same seeded state, so their difference measures the noise, not the start.
//! 3. Centred ranks: fitness ranks mapped linearly to [−0.5, 0.5].
//! 4. `ĝ = Σ_i shaped_i · ε_i / (P σ)`, each component clamped to [−1, 1].
//! 5. Adam on the loss `−ĝ` with L2 weight decay added to the gradient
//!    (PyTorch style), learning rate `lr`.
//! 6. The new mean policy is evaluated on fixed seeds and logged.
//!
//! Every random number is a function of `(seed, generation, index)` alone, so
//! a generation can be recomputed exactly after an interruption, and workers
//! write results by index, so the run is bit-identical for any thread count.

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::adam::Adam;
use crate::clock::{RunTime, SessionClock};
use crate::config::Valid;
use crate::episode::{episode_return, EpisodeError};
use crate::es_config::EsConfig;
use crate::policy::AnyPolicy;
use crate::ranks::RankFailure;
use crate::run::{
    self, derive_seed, git_revision, MpiTiming, Progress, RunOptions, TrainError, TrainSummary,
    EVAL_SEED_BASE,
};
use crate::swimmer::{EpisodeStarts, Scenario, SwimTask, TaskError};
use crate::trainer::{self, Curves, Record, Trainer};

/// The `format` field of this trainer's checkpoints.
pub const CHECKPOINT_FORMAT: &str = "ncap-es-checkpoint";

/// One row of `metrics.csv`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MetricsRow {
    /// Generation (1-based: after this many updates).
    pub generation: usize,
    /// Training environment steps so far.
    pub env_steps: u64,
    /// Wall time so far (summed over resumed sessions), s.
    pub wall_seconds: f64,
    /// CPU time so far, s; NaN where not counted ([`crate::clock`]).
    #[serde(default = "crate::clock::unmeasured", with = "crate::run::nan_as_null")]
    pub cpu_seconds: f64,
    /// Mean return of the updated mean policy on the evaluation seeds.
    pub eval_return: f64,
    /// Mean candidate return this generation.
    #[serde(with = "crate::run::nan_as_null")]
    pub population_mean: f64,
    /// Lowest candidate return.
    #[serde(with = "crate::run::nan_as_null")]
    pub population_min: f64,
    /// Highest candidate return.
    #[serde(with = "crate::run::nan_as_null")]
    pub population_max: f64,
    /// Candidates whose episode went unstable (ranked last, not scored).
    pub unstable: usize,
}

/// Everything needed to continue a run exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checkpoint {
    /// Always `ncap-es-checkpoint`.
    pub format: String,
    /// The run's configuration.
    pub config: EsConfig,
    /// The command that started the run.
    pub command: String,
    /// Git revision of the code that started the run.
    pub git_revision: Option<String>,
    /// Completed generations.
    pub generation: usize,
    /// The mean policy's raw parameters.
    pub theta: Vec<f32>,
    /// Optimiser state.
    pub adam: Adam,
    /// Metrics so far.
    pub metrics: Vec<MetricsRow>,
}

/// The noise vector `ε_j ~ N(0, σ²)` of pair `j` in generation `g`.
fn noise(config: &EsConfig, g: usize, j: usize, dim: usize) -> Vec<f32> {
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(config.seed, 1 + g as u64, j as u64));
    (0..dim)
        .map(|_| {
            let z: f64 = rng.sample(rand_distr::StandardNormal);
            (z * config.sigma) as f32
        })
        .collect()
}

/// Where generation `g`'s episodes start: pair `j` (both of its
/// antithetic candidates) from episode `j` of the generation's stream.
fn training_starts(config: &EsConfig, g: usize) -> EpisodeStarts {
    EpisodeStarts::Stream {
        seed: config.seed ^ 0x5354_4152_5453,
        stream: 1 + g as u64,
    }
}

/// Where the test episodes after each generation start: the same fixed
/// seeds every generation, away from any seed a user would pick.
const TEST_STARTS: EpisodeStarts = EpisodeStarts::Consecutive {
    first: EVAL_SEED_BASE,
};

/// Centred ranks in [−0.5, 0.5]; ties broken by index, NaN/−∞ rank lowest.
pub fn centred_ranks(fitness: &[f64]) -> Vec<f64> {
    let n = fitness.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        let fa = if fitness[a].is_nan() {
            f64::NEG_INFINITY
        } else {
            fitness[a]
        };
        let fb = if fitness[b].is_nan() {
            f64::NEG_INFINITY
        } else {
            fitness[b]
        };
        fa.total_cmp(&fb).then(a.cmp(&b))
    });
    let mut shaped = vec![0.0; n];
    let denom = (n.max(2) - 1) as f64;
    for (rank, &i) in order.iter().enumerate() {
        shaped[i] = rank as f64 / denom - 0.5;
    }
    shaped
}

/// OpenAI-ES, as the shared run lifecycle ([`crate::trainer`]) drives it.
#[derive(Debug, Clone, Copy)]
pub struct Es;

impl Trainer for Es {
    const NAME: &'static str = "es";
    const CHECKPOINT_FORMAT: &'static str = CHECKPOINT_FORMAT;
    /// The population's episodes are shared out over the ranks.
    const MPI: bool = true;
    const ABOUT: &'static str =
        "OpenAI-ES as in the paper (population 256, σ 0.02, Adam lr 0.01, L2 0.005)";
    const FLAGS: &'static [&'static [crate::flags::Flag]] = &[crate::flags::ES];
    type Config = EsConfig;
    type Checkpoint = Checkpoint;
    type Row = MetricsRow;
    /// The initial policy, whose parameters θ replaces.
    type Nets = AnyPolicy;

    fn validated(config: EsConfig) -> Result<Valid<EsConfig>, crate::config::ConfigError> {
        config.validated()
    }

    fn default_mlp() -> crate::config::PolicyConfig {
        crate::config::PolicyConfig::mlp(&[64, 64], crate::policy::Activation::Tanh)
    }

    fn initial_policy(config: &EsConfig) -> Result<AnyPolicy, TrainError> {
        config.initial_policy()
    }

    fn test_description(_: &EsConfig) -> String {
        "ES's test of the updated parameters on fixed episodes after each generation".into()
    }

    fn fresh(config: EsConfig, command: String) -> Result<Checkpoint, TrainError> {
        let policy = config.initial_policy()?;
        let theta = policy.params();
        Ok(Checkpoint {
            format: CHECKPOINT_FORMAT.into(),
            adam: Adam::new(theta.len(), config.lr, config.l2),
            config,
            command,
            git_revision: git_revision(),
            generation: 0,
            theta,
            metrics: Vec::new(),
        })
    }

    fn check(ckpt: &Checkpoint, path: &Path) -> Result<(), TrainError> {
        ckpt.config.validate()?;
        if ckpt.theta.len() != ckpt.config.param_count()?
            || ckpt.theta.iter().any(|t| !t.is_finite())
        {
            return Err(run::inconsistent(
                path,
                "parameters do not fit the configured policy, or are not finite",
            ));
        }
        // The rest must agree with itself: one metrics row per generation done,
        // optimiser state of the parameters' size that took one step per
        // generation, and its settings those of the run.
        let inconsistent = |what: String| Err(run::inconsistent(path, what));
        let total = ckpt.config.total_generations();
        if ckpt.generation > total {
            return inconsistent(format!(
                "generation {} of a {total}-generation run",
                ckpt.generation
            ));
        }
        if ckpt.metrics.len() != ckpt.generation
            || ckpt
                .metrics
                .iter()
                .enumerate()
                .any(|(i, m)| m.generation != i + 1)
        {
            return inconsistent(format!(
                "{} metrics rows for {} generations",
                ckpt.metrics.len(),
                ckpt.generation
            ));
        }
        let a = &ckpt.adam;
        if let Err(what) = a.check(ckpt.theta.len(), ckpt.config.lr, ckpt.config.l2) {
            return inconsistent(format!("the optimiser: {what}"));
        }
        if a.t != ckpt.generation as u64 {
            return inconsistent(format!(
                "the optimiser took {} steps in {} generations",
                a.t, ckpt.generation
            ));
        }
        Ok(())
    }

    fn run(ckpt: Checkpoint, dir: &Path, opts: &RunOptions) -> Result<TrainSummary, TrainError> {
        run(ckpt, dir, opts)
    }

    fn record(ckpt: &Checkpoint) -> Record<'_, Es> {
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

    fn policy(ckpt: &Checkpoint, base: &AnyPolicy) -> Result<AnyPolicy, TrainError> {
        Ok(policy_with(base, &ckpt.theta)?)
    }

    fn curves(ckpt: &Checkpoint, _: &AnyPolicy) -> Curves {
        let curve: Vec<(f64, f64)> = ckpt
            .metrics
            .iter()
            .map(|m| (m.env_steps as f64, m.eval_return))
            .collect();
        let pop: Vec<(f64, f64)> = ckpt
            .metrics
            .iter()
            .map(|m| (m.env_steps as f64, m.population_mean))
            .collect();
        let title = format!(
            "ES, N = {} joints, population {}, σ {}",
            ckpt.config.joints, ckpt.config.population, ckpt.config.sigma
        );
        (
            title,
            vec![("mean policy (eval)", curve), ("population mean", pop)],
        )
    }
}

/// Start a fresh run in `dir` (which must not already hold one).
pub fn train(
    config: Valid<EsConfig>,
    dir: &Path,
    command: String,
    opts: &RunOptions,
) -> Result<TrainSummary, TrainError> {
    trainer::train::<Es>(config, dir, command, opts)
}

/// Continue the run in `dir` from its last checkpoint.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<TrainSummary, TrainError> {
    trainer::resume::<Es>(dir, opts)
}

fn policy_with(base: &AnyPolicy, theta: &[f32]) -> Result<AnyPolicy, EpisodeError> {
    let mut p = base.clone();
    p.as_parametric().set_params(theta)?;
    Ok(p)
}

/// Evaluate parameters on the fixed evaluation seeds (`ncap eval --seed
/// 2^62 --episodes K` reproduces the logged value).
/// The mean return of θ over the evaluation episodes, shared out over the
/// ranks like the population (the same returns as `eval::evaluate_on`, in
/// the same order, so the same mean to the bit).
fn evaluate_mean(
    model: &std::sync::Arc<crate::mujoco::Model>,
    scenario: Scenario,
    base: &AnyPolicy,
    theta: &[f32],
    config: &EsConfig,
    opts: &RunOptions,
    at: String,
) -> Result<f64, TrainError> {
    let policy = policy_with(base, theta)?;
    let returns = opts
        .ranks
        .map(
            config.eval_episodes,
            opts.threads,
            || -> Result<_, EpisodeError> {
                Ok((SwimTask::with_model(model, scenario)?, policy.clone()))
            },
            |(task, policy), k| {
                episode_return(
                    task,
                    policy.as_policy(),
                    TEST_STARTS.start(k as u64),
                    config.episode_steps,
                )
            },
        )
        .map_err(|e| rank_failure(e, at, |source, at| TrainError::Evaluation { at, source }))?;
    Ok(crate::eval::mean_std(&returns).0)
}

/// A failed share of the work as a training error: this rank's own error
/// as `here` makes it, another rank's as [`TrainError::Rank`].
fn rank_failure(
    e: RankFailure<EpisodeError>,
    at: String,
    here: impl FnOnce(EpisodeError, String) -> TrainError,
) -> TrainError {
    match e {
        RankFailure::Here(source) => here(source, at),
        RankFailure::Elsewhere { rank } => TrainError::Rank { at, rank },
    }
}

fn run(mut ckpt: Checkpoint, dir: &Path, opts: &RunOptions) -> Result<TrainSummary, TrainError> {
    let config = ckpt.config.clone();
    let total = config.total_generations();
    let base = config.initial_policy()?;
    let scenario = config.scenario()?;
    let model = scenario.model().map_err(EpisodeError::from)?;
    let dim = ckpt.theta.len();
    let pairs = config.population / 2;
    let clock = SessionClock::start(
        ckpt.metrics.last().map_or(RunTime::ZERO, |m| RunTime {
            wall_seconds: m.wall_seconds,
            cpu_seconds: m.cpu_seconds,
        }),
        opts,
    );
    let mut progress = Progress::new(
        opts.progress && opts.ranks.is_root(),
        "gen",
        total as u64,
        ckpt.generation as u64,
    );
    let first_generation = ckpt.generation;

    while ckpt.generation < total {
        let g = ckpt.generation;
        let eps: Vec<Vec<f32>> = (0..pairs).map(|j| noise(&config, g, j, dim)).collect();
        let theta = ckpt.theta.clone();
        // Candidate returns; an unstable episode is NaN (ranked last, counted).
        let fitness: Vec<f64> = opts
            .ranks
            .map(
                config.population,
                opts.threads,
                || -> Result<_, EpisodeError> {
                    Ok((
                        SwimTask::with_model(&model, scenario)?,
                        base.clone(),
                        vec![0.0f32; dim],
                    ))
                },
                |(task, policy, params), i| {
                    let (j, sign) = (i / 2, if i % 2 == 0 { 1.0 } else { -1.0 });
                    for ((p, t), e) in params.iter_mut().zip(&theta).zip(&eps[j]) {
                        *p = t + sign * e;
                    }
                    policy.as_parametric().set_params(params)?;
                    match episode_return(
                        task,
                        policy.as_policy(),
                        training_starts(&config, g).start(j as u64),
                        config.episode_steps,
                    ) {
                        Ok(r) => Ok(r),
                        Err(EpisodeError::Task(
                            TaskError::Unstable { .. } | TaskError::NonFiniteAction { .. },
                        )) => Ok(f64::NAN),
                        Err(e) => Err(e),
                    }
                },
            )
            .map_err(|e| rank_failure(e, format!("generation {}", g + 1), |e, _| e.into()))?;
        let shaped = centred_ranks(&fitness);
        // ĝ = Σ_i shaped_i ε_i / (P σ), summed in index order in f64.
        let scale = 1.0 / (config.population as f64 * config.sigma);
        let grad: Vec<f32> = (0..dim)
            .map(|d| {
                let s: f64 = (0..pairs)
                    .map(|j| (shaped[2 * j] - shaped[2 * j + 1]) * f64::from(eps[j][d]))
                    .sum();
                (s * scale).clamp(-1.0, 1.0) as f32
            })
            .collect();
        ckpt.adam.ascend(&mut ckpt.theta, &grad);
        if ckpt.theta.iter().any(|t| !t.is_finite()) {
            return Err(TrainError::Diverged {
                at: format!("generation {}", g + 1),
                what: "the parameters",
            });
        }
        let at = format!("generation {}", g + 1);
        let eval_return = evaluate_mean(&model, scenario, &base, &ckpt.theta, &config, opts, at)?;
        let stable: Vec<f64> = fitness.iter().copied().filter(|f| f.is_finite()).collect();
        let (mean, min, max) = if stable.is_empty() {
            (f64::NAN, f64::NAN, f64::NAN)
        } else {
            (
                stable.iter().sum::<f64>() / stable.len() as f64,
                stable.iter().copied().fold(f64::INFINITY, f64::min),
                stable.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            )
        };
        ckpt.generation += 1;
        let time = clock.now();
        ckpt.metrics.push(MetricsRow {
            generation: ckpt.generation,
            env_steps: ckpt.generation as u64 * config.steps_per_generation(),
            wall_seconds: time.wall_seconds,
            cpu_seconds: time.cpu_seconds,
            eval_return,
            population_mean: mean,
            population_min: min,
            population_max: max,
            unstable: fitness.len() - stable.len(),
        });
        // Checkpoint first: if we die after it, the outputs are rewritten on resume.
        if opts.ranks.is_root() {
            run::write_checkpoint(dir, &ckpt)?;
            if ckpt.generation < total {
                let plot = opts.curve.filter(|_| ckpt.generation % 10 == 0);
                trainer::write_outputs::<Es>(dir, &ckpt, &base, plot)?;
            }
        }
        let m = &ckpt.metrics[ckpt.metrics.len() - 1];
        progress.update(
            ckpt.generation as u64,
            (ckpt.generation - first_generation) as u64 * config.steps_per_generation(),
            m.eval_return,
            &format!("pop_mean {:.3}", m.population_mean),
        );
    }
    // Once, after the last generation, and also when resuming a run whose
    // final checkpoint was written but whose outputs may not have been.
    if opts.ranks.is_root() {
        trainer::write_outputs::<Es>(dir, &ckpt, &base, opts.curve)?;
    }
    progress.finish();
    // Under an MPI launcher (any number of ranks, one included), for
    // scripts/bench-mpi.sh and the scaling model; the command prints it.
    let mpi =
        (crate::ranks::launched_by_mpi() && opts.ranks.is_root() && opts.progress).then(|| {
            let generations = (ckpt.generation - first_generation).max(1) as f64;
            let seconds = clock.session_seconds();
            let (waiting, exchanging) = crate::ranks::communication_seconds();
            MpiTiming {
                ranks: opts.ranks.size(),
                seconds_per_generation: seconds / generations,
                env_steps_per_second: generations * config.steps_per_generation() as f64 / seconds,
                waiting_per_generation: waiting / generations,
                exchanging_per_generation: exchanging / generations,
            }
        });
    Ok(TrainSummary {
        dir: dir.to_path_buf(),
        progress: format!("{} generations", ckpt.generation),
        generations: ckpt.generation,
        env_steps: ckpt.generation as u64 * config.steps_per_generation(),
        final_return: ckpt
            .metrics
            .last()
            .map(|m| m.eval_return)
            .unwrap_or(f64::NAN),
        theta: ckpt.theta,
        mpi,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centred_ranks_span_half_to_half() {
        let r = centred_ranks(&[3.0, 1.0, 2.0, f64::NAN]);
        // rank / (n - 1) - 0.5, exactly as computed.
        assert_eq!(r, vec![0.5, 1.0 / 3.0 - 0.5, 2.0 / 3.0 - 0.5, -0.5]);
        let tie = centred_ranks(&[1.0, 1.0]);
        assert_eq!(tie, vec![-0.5, 0.5]);
    }
}
