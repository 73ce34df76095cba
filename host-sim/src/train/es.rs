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

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::episode::{episode_return, EpisodeError};
use crate::eval::{evaluate_on, EvalConfig};
use crate::parallel::map_indexed;
use crate::swimmer::{Start, SwimTask, TaskError};
use crate::train::adam::Adam;
use crate::train::config::{ConfigError, EsConfig};
use crate::weights_file::{LoadedPolicy, Provenance, WeightsFile, WeightsFileError};

/// File names inside a run directory.
pub const CHECKPOINT: &str = "checkpoint.json";
/// Final (and, during the run, current) mean policy.
pub const WEIGHTS: &str = "weights.json";
/// One row per generation.
pub const METRICS: &str = "metrics.csv";
/// Learning curve.
pub const CURVE: &str = "learning_curve.png";

const CHECKPOINT_FORMAT: &str = "ncap-es-checkpoint";
/// Seeds of the evaluation episodes: far from any training start seed.
const EVAL_SEED_BASE: u64 = 1 << 62;

/// Why training stopped.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// Invalid configuration (nothing was run).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The simulation failed outside a candidate episode.
    #[error(transparent)]
    Episode(#[from] EpisodeError),
    /// Reading or writing the run directory.
    #[error("{path}: {message}")]
    Io {
        /// File or directory.
        path: String,
        /// What failed.
        message: String,
    },
    /// Weights file problem.
    #[error(transparent)]
    Weights(#[from] WeightsFileError),
    /// A fresh run into a directory that already holds one.
    #[error("{0} already holds a training run (checkpoint.json); use --resume {0} to continue it, or choose another --out")]
    Exists(String),
    /// The mean policy's evaluation went unstable: the run cannot be trusted.
    #[error("generation {generation}: the mean policy's evaluation failed: {source}")]
    Evaluation {
        /// Generation.
        generation: usize,
        /// Why.
        source: EpisodeError,
    },
}

fn io(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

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
    pub population_mean: f64,
    /// Lowest candidate return.
    pub population_min: f64,
    /// Highest candidate return.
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

/// How to run (none of this changes the result).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Worker threads.
    pub threads: usize,
    /// Print a progress bar (terminal) or log lines.
    pub progress: bool,
}

/// A finished run.
#[derive(Debug, Clone)]
pub struct TrainSummary {
    /// The run directory.
    pub dir: PathBuf,
    /// Generations completed.
    pub generations: usize,
    /// Training environment steps.
    pub env_steps: u64,
    /// Final evaluation return.
    pub final_return: f64,
    /// The trained parameters.
    pub theta: Vec<f32>,
}

/// Mix a seed with two indices into an independent stream seed.
pub fn derive_seed(seed: u64, a: u64, b: u64) -> u64 {
    let mut r = ncap_core::rng::SplitMix64::new(seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    let x = r.next_u64();
    let mut r = ncap_core::rng::SplitMix64::new(x ^ b.wrapping_mul(0xD1B5_4A32_D192_ED03));
    r.next_u64()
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

/// The git revision this binary was built from (`-dirty` if the tree had
/// uncommitted changes), recorded by the build script; `None` outside git.
pub fn git_revision() -> Option<String> {
    let rev = env!("NCAP_GIT_REVISION");
    (!rev.is_empty()).then(|| rev.to_owned())
}

/// Start a fresh run in `dir` (which must not already hold one).
pub fn train(
    config: EsConfig,
    dir: &Path,
    command: String,
    opts: &RunOptions,
) -> Result<TrainSummary, TrainError> {
    config.validate()?;
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    if dir.join(CHECKPOINT).exists() {
        return Err(TrainError::Exists(dir.display().to_string()));
    }
    let mut policy = config.initial_policy().map_err(EpisodeError::from)?;
    let theta = policy.as_policy().params();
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
    write_checkpoint(dir, &ckpt)?;
    run(ckpt, dir, opts)
}

/// Continue the run in `dir` from its last checkpoint.
pub fn resume(dir: &Path, opts: &RunOptions) -> Result<TrainSummary, TrainError> {
    let path = dir.join(CHECKPOINT);
    let text = std::fs::read_to_string(&path).map_err(|e| io(&path, e))?;
    let ckpt: Checkpoint =
        serde_json::from_str(&text).map_err(|e| io(&path, format!("malformed checkpoint: {e}")))?;
    if ckpt.format != CHECKPOINT_FORMAT {
        return Err(io(
            &path,
            format!("not an ES checkpoint (format {:?})", ckpt.format),
        ));
    }
    ckpt.config.validate()?;
    if ckpt.theta.len() != ckpt.config.param_count().map_err(EpisodeError::from)?
        || ckpt.theta.iter().any(|t| !t.is_finite())
    {
        return Err(io(
            &path,
            "parameters do not fit the configured policy, or are not finite",
        ));
    }
    run(ckpt, dir, opts)
}

fn write_checkpoint(dir: &Path, ckpt: &Checkpoint) -> Result<(), TrainError> {
    let path = dir.join(CHECKPOINT);
    let text = serde_json::to_string(ckpt).map_err(|e| io(&path, e))?;
    crate::atomic::write(&path, text.as_bytes()).map_err(|e| io(&path, e))
}

fn metrics_csv(rows: &[MetricsRow]) -> String {
    let mut s = String::from("generation,env_steps,wall_seconds,eval_return,population_mean,population_min,population_max,unstable\n");
    for r in rows {
        s.push_str(&format!(
            "{},{},{:.3},{},{},{},{},{}\n",
            r.generation,
            r.env_steps,
            r.wall_seconds,
            r.eval_return,
            r.population_mean,
            r.population_min,
            r.population_max,
            r.unstable
        ));
    }
    s
}

fn policy_with(base: &LoadedPolicy, theta: &[f32]) -> Result<LoadedPolicy, EpisodeError> {
    let mut p = base.clone();
    p.as_policy().set_params(theta)?;
    Ok(p)
}

fn write_outputs(
    dir: &Path,
    ckpt: &Checkpoint,
    base: &LoadedPolicy,
    final_run: bool,
) -> Result<(), TrainError> {
    let mut policy = policy_with(base, &ckpt.theta)?;
    let provenance = Provenance {
        command: ckpt.command.clone(),
        seed: Some(ckpt.config.seed),
        git_revision: ckpt.git_revision.clone(),
        config: serde_json::to_value(&ckpt.config).unwrap_or_default(),
    };
    let file = match &mut policy {
        LoadedPolicy::Ncap(p) => WeightsFile::from_ncap(p, provenance),
        LoadedPolicy::Mlp(p) => WeightsFile::from_mlp(p, provenance),
    };
    file.write(&dir.join(WEIGHTS))?;
    let metrics = dir.join(METRICS);
    crate::atomic::write(&metrics, metrics_csv(&ckpt.metrics).as_bytes())
        .map_err(|e| io(&metrics, e))?;
    if final_run || ckpt.generation % 10 == 0 {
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
        crate::plot::curve_plot(
            &[("mean policy (eval)", curve), ("population mean", pop)],
            &title,
            "environment steps",
            "episode return",
            &dir.join(CURVE),
        )
        .map_err(|e| io(&dir.join(CURVE), e))?;
    }
    Ok(())
}

/// Evaluate parameters on the fixed evaluation seeds (`ncap eval --seed
/// 2^62 --episodes K` reproduces the logged value).
fn evaluate_mean(
    model: &std::sync::Arc<crate::mujoco::Model>,
    base: &LoadedPolicy,
    theta: &[f32],
    config: &EsConfig,
    threads: usize,
) -> Result<f64, EpisodeError> {
    let eval = EvalConfig {
        episodes: config.eval_episodes,
        seed: EVAL_SEED_BASE,
        zero_state: false,
        steps: config.episode_steps,
        threads,
    };
    let report = evaluate_on(model, &policy_with(base, theta)?, config.joints, &eval)?;
    Ok(report.mean_return)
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
    let mut progress = Progress::new(opts.progress, total, ckpt.generation);

    while ckpt.generation < total {
        let g = ckpt.generation;
        let eps: Vec<Vec<f32>> = (0..pairs).map(|j| noise(&config, g, j, dim)).collect();
        let theta = ckpt.theta.clone();
        // Candidate returns; an unstable episode is NaN (ranked last, counted).
        let fitness: Vec<f64> = map_indexed(
            config.population,
            opts.threads,
            || -> Result<_, EpisodeError> {
                Ok((
                    SwimTask::with_model(&model, config.joints)?,
                    base.clone(),
                    vec![0.0f32; dim],
                ))
            },
            |(task, policy, params), i| {
                let (j, sign) = (i / 2, if i % 2 == 0 { 1.0 } else { -1.0 });
                for ((p, t), e) in params.iter_mut().zip(&theta).zip(&eps[j]) {
                    *p = t + sign * e;
                }
                policy.as_policy().set_params(params)?;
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
        )?;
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
            return Err(io(
                dir,
                format!("generation {}: parameters became non-finite", g + 1),
            ));
        }
        let eval_return = evaluate_mean(&model, &base, &ckpt.theta, &config, opts.threads)
            .map_err(|source| TrainError::Evaluation {
                generation: g + 1,
                source,
            })?;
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
        write_checkpoint(dir, &ckpt)?;
        if ckpt.generation < total {
            write_outputs(dir, &ckpt, &base, false)?;
        }
        progress.update(&ckpt, config.steps_per_generation());
    }
    // Once, after the last generation, and also when resuming a run whose
    // final checkpoint was written but whose outputs may not have been.
    write_outputs(dir, &ckpt, &base, true)?;
    progress.finish();
    Ok(TrainSummary {
        dir: dir.to_path_buf(),
        generations: ckpt.generation,
        env_steps: ckpt.generation as u64 * config.steps_per_generation(),
        final_return: ckpt
            .metrics
            .last()
            .map(|m| m.eval_return)
            .unwrap_or(f64::NAN),
        theta: ckpt.theta,
    })
}

/// A progress bar on a terminal, plain log lines otherwise (both on stderr).
struct Progress {
    enabled: bool,
    tty: bool,
    total: usize,
    start_gen: usize,
    start: Instant,
}

impl Progress {
    fn new(enabled: bool, total: usize, start_gen: usize) -> Self {
        Progress {
            enabled,
            tty: std::io::stderr().is_terminal(),
            total,
            start_gen,
            start: Instant::now(),
        }
    }

    fn update(&mut self, ckpt: &Checkpoint, steps_per_gen: u64) {
        if !self.enabled {
            return;
        }
        let Some(m) = ckpt.metrics.last() else { return };
        let done = ckpt.generation - self.start_gen;
        let secs = self.start.elapsed().as_secs_f64().max(1e-9);
        let rate = (done as u64 * steps_per_gen) as f64 / secs;
        let eta = (self.total - ckpt.generation) as f64 * secs / done.max(1) as f64;
        if self.tty {
            let width = 30;
            let filled = width * ckpt.generation / self.total.max(1);
            eprint!(
                "\r[{}{}] gen {}/{} | return {:7.2} | {:6.0} steps/s | ETA {:5.0} s ",
                "#".repeat(filled),
                "-".repeat(width - filled),
                ckpt.generation,
                self.total,
                m.eval_return,
                rate,
                eta
            );
        } else {
            eprintln!(
                "gen {}/{} env_steps {} eval_return {:.3} pop_mean {:.3} steps/s {:.0} eta_s {:.0}",
                ckpt.generation,
                self.total,
                m.env_steps,
                m.eval_return,
                m.population_mean,
                rate,
                eta
            );
        }
    }

    fn finish(&self) {
        if self.enabled && self.tty {
            eprintln!();
        }
    }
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

    #[test]
    fn derived_seeds_differ() {
        let a = derive_seed(0, 1, 0);
        assert_ne!(a, derive_seed(0, 1, 1));
        assert_ne!(a, derive_seed(0, 2, 0));
        assert_ne!(a, derive_seed(1, 1, 0));
        assert_eq!(a, derive_seed(0, 1, 0));
    }
}
