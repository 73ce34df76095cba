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
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::adam::Adam;
use crate::config::Valid;
use crate::episode::{episode_return, EpisodeError};
use crate::es_config::EsConfig;
use crate::policy::AnyPolicy;
use crate::ranks::RankFailure;
use crate::run::{
    self, derive_seed, git_revision, io, MpiTiming, Progress, RunOptions, TrainError, TrainSummary,
    EVAL_SEED_BASE,
};
use crate::swimmer::{Start, SwimTask, TaskError};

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

/// Start seed of pair `j`'s episodes in generation `g`.
fn start_seed(config: &EsConfig, g: usize, j: usize) -> u64 {
    derive_seed(config.seed ^ 0x5354_4152_5453, 1 + g as u64, j as u64)
}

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

/// How a rank was started: what every rank must share with rank 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct RankStart {
    /// `fresh` or `resume`.
    mode: String,
    /// The validated configuration of a fresh run (a resumed one takes
    /// rank 0's checkpoint).
    config: Option<serde_json::Value>,
}

/// Before any other collective, every rank checks that it runs rank 0's
/// run: the same kind of start and, for a fresh run, the same validated
/// configuration. A rank started otherwise (another `--generations`,
/// `--seed` or `--sigma`, a fresh run beside a resume, another population)
/// would hang a collective or train weights under another run's label; the
/// whole job fails instead, the differing rank naming the first field.
fn agree_with_root(opts: &RunOptions, mine: &RankStart) -> Result<(), TrainError> {
    let ranks = &opts.ranks;
    if ranks.size() == 1 {
        return Ok(());
    }
    let text = serde_json::to_vec(mine).map_err(|e| TrainError::Mpi(e.to_string()))?;
    let root: Option<RankStart> = serde_json::from_slice(&ranks.broadcast(text)).ok();
    let here = match &root {
        None => Some("rank 0's start could not be read".to_string()),
        Some(r) if r.mode != mine.mode => Some(format!(
            "this rank was started to {} the run, rank 0 to {} it",
            mine.mode, r.mode
        )),
        Some(r) => match (&r.config, &mine.config) {
            (Some(a), Some(b)) => {
                crate::config::first_difference(a, b, "").map(|(field, root_value, mine_value)| {
                    format!("{field} is {mine_value} here and {root_value} on rank 0")
                })
            }
            _ => None,
        },
    };
    let flags = ranks.all_gather(&[f64::from(u8::from(here.is_some()))]);
    match (here, flags.iter().position(|&f| f != 0.0)) {
        (Some(why), _) => Err(TrainError::Mpi(format!(
            "MPI rank {} does not run rank 0's run: {why}",
            ranks.rank()
        ))),
        (None, Some(rank)) => Err(TrainError::Mpi(format!(
            "MPI rank {rank} does not run rank 0's run (its own error names what differs)"
        ))),
        (None, None) => Ok(()),
    }
}

/// Start a fresh run in `dir` (which must not already hold one).
pub fn train(
    config: Valid<EsConfig>,
    dir: &Path,
    command: String,
    opts: &RunOptions,
) -> Result<TrainSummary, TrainError> {
    let config = config.into_inner();
    agree_with_root(
        opts,
        &RankStart {
            mode: "fresh".into(),
            config: Some(
                serde_json::to_value(&config).map_err(|e| TrainError::Mpi(e.to_string()))?,
            ),
        },
    )?;
    // Rank 0 alone owns the run directory; the others hold everything in
    // memory (on a cluster they may not even see the directory).
    let _lock = if opts.ranks.is_root() {
        Some(run::create_fresh(dir, &[])?)
    } else {
        None
    };
    let policy = config.initial_policy().map_err(EpisodeError::from)?;
    let theta = policy.params();
    let ckpt = Checkpoint {
        format: CHECKPOINT_FORMAT.into(),
        adam: Adam::new(theta.len(), config.lr, config.l2),
        config,
        command,
        git_revision: git_revision(),
        generation: 0,
        theta,
        metrics: Vec::new(),
    };
    if opts.ranks.is_root() {
        run::write_checkpoint(dir, &ckpt)?;
    }
    run(ckpt, dir, opts)
}

/// Continue the run in `dir` from its last checkpoint.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<TrainSummary, TrainError> {
    agree_with_root(
        opts,
        &RankStart {
            mode: "resume".into(),
            config: None,
        },
    )?;
    let path = dir.join(run::CHECKPOINT);
    // Rank 0 reads the checkpoint and sends its text to the others, so a
    // resume works with any number of ranks, whatever wrote it.
    let (_lock, text) = if opts.ranks.is_root() {
        let lock = run::lock(dir)?;
        let text = crate::files::read_run_text(&path, crate::files::CHECKPOINT_LIMIT)
            .map_err(|e| io(&path, e))?;
        (Some(lock), opts.ranks.broadcast(text.into_bytes()))
    } else {
        (None, opts.ranks.broadcast(Vec::new()))
    };
    let text = String::from_utf8(text).map_err(|_| io(&path, "checkpoint is not UTF-8"))?;
    let ckpt: Checkpoint =
        run::parse_checkpoint(&text, &path, CHECKPOINT_FORMAT, |c: &Checkpoint| &c.format)?;
    ckpt.config.validate()?;
    if ckpt.theta.len() != ckpt.config.param_count().map_err(EpisodeError::from)?
        || ckpt.theta.iter().any(|t| !t.is_finite())
    {
        return Err(run::inconsistent(
            &path,
            "parameters do not fit the configured policy, or are not finite",
        ));
    }
    // The rest must agree with itself: one metrics row per generation done,
    // optimiser state of the parameters' size that took one step per
    // generation, and its settings those of the run.
    let inconsistent = |what: String| Err(run::inconsistent(&path, what));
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
    run(ckpt, dir, opts)
}

const METRICS_HEADER: [&str; 8] = [
    "generation",
    "env_steps",
    "wall_seconds",
    "eval_return",
    "population_mean",
    "population_min",
    "population_max",
    "unstable",
];

fn metrics_rows(rows: &[MetricsRow]) -> Vec<Vec<String>> {
    rows.iter()
        .map(|r| {
            vec![
                r.generation.to_string(),
                r.env_steps.to_string(),
                format!("{:.3}", r.wall_seconds),
                r.eval_return.to_string(),
                r.population_mean.to_string(),
                r.population_min.to_string(),
                r.population_max.to_string(),
                r.unstable.to_string(),
            ]
        })
        .collect()
}

fn policy_with(base: &AnyPolicy, theta: &[f32]) -> Result<AnyPolicy, EpisodeError> {
    let mut p = base.clone();
    p.as_parametric().set_params(theta)?;
    Ok(p)
}

fn write_outputs(
    dir: &Path,
    ckpt: &Checkpoint,
    base: &AnyPolicy,
    final_run: bool,
    curve_plot: Option<run::CurvePlot>,
) -> Result<(), TrainError> {
    let policy = policy_with(base, &ckpt.theta)?;
    let provenance = run::provenance(
        "es",
        &ckpt.command,
        ckpt.config.seed,
        &ckpt.git_revision,
        &ckpt.config,
    );
    run::write_weights(dir, &policy, ckpt.config.task, provenance)?;
    run::write_metrics(dir, &METRICS_HEADER, &metrics_rows(&ckpt.metrics))?;
    if let Some(plot) = curve_plot.filter(|_| final_run || ckpt.generation % 10 == 0) {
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
        run::write_curve(
            plot,
            dir,
            &title,
            &[("mean policy (eval)", curve), ("population mean", pop)],
        )?;
    }
    Ok(())
}

/// Evaluate parameters on the fixed evaluation seeds (`ncap eval --seed
/// 2^62 --episodes K` reproduces the logged value).
/// The mean return of θ over the evaluation episodes, shared out over the
/// ranks like the population (the same returns as `eval::evaluate_on`, in
/// the same order, so the same mean to the bit).
fn evaluate_mean(
    model: &std::sync::Arc<crate::mujoco::Model>,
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
                Ok((
                    SwimTask::with_model(model, config.joints)?.with_task(config.task),
                    policy.clone(),
                ))
            },
            |(task, policy), k| {
                episode_return(
                    task,
                    policy.as_policy(),
                    Start::Seed(EVAL_SEED_BASE + k as u64),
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
    let base = config.initial_policy().map_err(EpisodeError::from)?;
    let model = SwimTask::model(config.joints).map_err(EpisodeError::from)?;
    let dim = ckpt.theta.len();
    let pairs = config.population / 2;
    let session = Instant::now();
    let wall0 = ckpt.metrics.last().map(|m| m.wall_seconds).unwrap_or(0.0);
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
                        SwimTask::with_model(&model, config.joints)?.with_task(config.task),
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
                        Start::Seed(start_seed(&config, g, j)),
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
        let eval_return = evaluate_mean(&model, &base, &ckpt.theta, &config, opts, at)?;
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
        ckpt.metrics.push(MetricsRow {
            generation: ckpt.generation,
            env_steps: ckpt.generation as u64 * config.steps_per_generation(),
            wall_seconds: wall0 + session.elapsed().as_secs_f64(),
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
                write_outputs(dir, &ckpt, &base, false, opts.curve)?;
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
        write_outputs(dir, &ckpt, &base, true, opts.curve)?;
    }
    progress.finish();
    // Under an MPI launcher (any number of ranks, one included), for
    // scripts/bench-mpi.sh and the scaling model; the command prints it.
    let mpi =
        (crate::ranks::launched_by_mpi() && opts.ranks.is_root() && opts.progress).then(|| {
            let generations = (ckpt.generation - first_generation).max(1) as f64;
            let seconds = session.elapsed().as_secs_f64();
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
