//! Evaluation over episodes, and zero-shot transfer to other body lengths
//! (the paper's Figure 6). Episodes run in parallel, one MuJoCo data per
//! thread over a shared model; results are reduced in index order, so the
//! report is identical for any thread count.

use std::sync::Arc;

use serde::Serialize;

use crate::episode::{episode_return, EpisodeError};
use crate::joints::Joints;
use crate::mujoco::Model;
use crate::parallel::map_indexed;
use crate::policy::AnyPolicy;
use crate::swimmer::{EpisodeStarts, Scenario, SwimTask, Task, EPISODE_STEPS};

/// How to run an evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EvalConfig {
    /// Episodes to run.
    pub episodes: usize,
    /// Episode `k` starts from seed `seed + k` (unless `zero_state`).
    pub seed: u64,
    /// Start every episode from the all-zero rest state instead.
    pub zero_state: bool,
    /// Control steps per episode.
    pub steps: usize,
    /// Worker threads.
    pub threads: usize,
}

impl EvalConfig {
    /// How episode `k` starts: from seed `seed + k`, or from the zero state.
    pub fn starts(&self) -> EpisodeStarts {
        if self.zero_state {
            EpisodeStarts::Zero
        } else {
            EpisodeStarts::Consecutive { first: self.seed }
        }
    }
}

impl Default for EvalConfig {
    fn default() -> Self {
        EvalConfig {
            episodes: 10,
            seed: 0,
            zero_state: false,
            steps: EPISODE_STEPS,
            threads: crate::parallel::available_threads(),
        }
    }
}

/// The result of an evaluation, as `ncap eval --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalReport {
    /// Joints of the body.
    pub joints: usize,
    /// The task.
    pub task: Task,
    /// Each episode's return, in episode order.
    pub returns: Vec<f64>,
    /// Mean return.
    pub mean_return: f64,
    /// Population standard deviation of the returns (ddof = 0, as NumPy).
    pub std_return: f64,
    /// Seed of episode 0.
    pub seed: u64,
    /// Whether episodes started from the zero state.
    pub zero_state: bool,
    /// Control steps per episode.
    pub steps: usize,
}

/// Mean and population standard deviation.
pub fn mean_std(xs: &[f64]) -> (f64, f64) {
    if xs.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / n;
    (mean, var.sqrt())
}

/// Evaluate `policy` in `scenario` (adapted to its body first).
pub fn evaluate(
    policy: &AnyPolicy,
    scenario: Scenario,
    config: &EvalConfig,
) -> Result<EvalReport, EpisodeError> {
    let policy = policy.adapt(scenario.body())?;
    let model = scenario.model()?;
    evaluate_on(&model, &policy, scenario, config)
}

/// [`evaluate`] on an already compiled model of the scenario's body, with a
/// policy that already drives that many joints (training reuses one model
/// for every generation's evaluation).
pub fn evaluate_on(
    model: &Arc<Model>,
    policy: &AnyPolicy,
    scenario: Scenario,
    config: &EvalConfig,
) -> Result<EvalReport, EpisodeError> {
    use crate::limits::{check, MAX_EPISODES, MAX_EPISODE_STEPS, MAX_THREADS};
    fn limit(what: &'static str) -> impl Fn(String) -> EpisodeError {
        move |m| EpisodeError::Limit(format!("{what} {m}"))
    }
    check(config.episodes, MAX_EPISODES).map_err(limit("episodes"))?;
    check(config.steps, MAX_EPISODE_STEPS).map_err(limit("episode steps"))?;
    check(config.threads, MAX_THREADS).map_err(limit("threads"))?;
    let starts = config.starts();
    starts.check(config.episodes).map_err(EpisodeError::Limit)?;
    let returns = map_indexed(
        config.episodes,
        config.threads,
        || -> Result<_, EpisodeError> {
            Ok((SwimTask::with_model(model, scenario)?, policy.clone()))
        },
        |(task, policy), k| {
            let start = starts.start(k as u64);
            episode_return(task, policy.as_policy(), start, config.steps)
        },
    )?;
    let (mean_return, std_return) = mean_std(&returns);
    Ok(EvalReport {
        joints: scenario.joints(),
        task: scenario.task(),
        returns,
        mean_return,
        std_return,
        seed: config.seed,
        zero_state: config.zero_state,
        steps: config.steps,
    })
}

/// One row of a transfer table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TransferRow {
    /// Joints of the body.
    pub joints: usize,
    /// Mean return.
    pub mean_return: f64,
    /// Standard deviation.
    pub std_return: f64,
    /// Each episode's return.
    pub returns: Vec<f64>,
}

/// Zero-shot transfer: evaluate the same controller on each body, in
/// `task`.
pub fn transfer(
    policy: &AnyPolicy,
    task: Task,
    bodies: impl IntoIterator<Item = Joints>,
    config: &EvalConfig,
) -> Result<Vec<TransferRow>, EpisodeError> {
    bodies
        .into_iter()
        .map(|n| {
            let r = evaluate(policy, Scenario::new(task, n), config)?;
            Ok(TransferRow {
                joints: n.get(),
                mean_return: r.mean_return,
                std_return: r.std_return,
                returns: r.returns,
            })
        })
        .collect()
}
