//! PPO and DDPG as the paper ran them with Tonic (SWIMMER.md §5, §7), on
//! the autodiff library candle: the NCAP actor (every ablation switch) and
//! MLP actors, MLP critics, Tonic's observation normaliser and time feature.
//!
//! * [`nn`] — MLPs over flat parameter vectors; PyTorch's clamp gradient.
//! * [`ops`] — `clamp` with PyTorch's gradient at the bounds, a vectorised `tanh`.
//! * [`constant_product`] — a layer's product when its weights are held
//!   constant: candle's bits, without the gradient nothing reads.
//! * [`ncap_actor`] — the circuit as a differentiable function of its weights.
//! * [`actor`] — NCAP or MLP actor, and the rollout policy it corresponds to.
//! * [`gaussian`] — PPO's stochastic actor.
//! * [`normaliser`] — Tonic's `MeanStd`.
//! * [`returns`] — λ-returns and advantages.
//! * [`mod@env`] — back-to-back training episodes, resumable mid-episode.
//! * [`replay`] — DDPG's replay buffer.
//! * [`test_protocol`] — the test that draws a run's curve: Tonic's, or fixed episodes.
//! * [`ppo`], [`ppo_config`], [`ddpg`], [`ddpg_config`] — the algorithms.
//!
//! Rollouts never run the autodiff library: the NCAP actor rolls out as
//! ncap-core itself (whose actions the differentiable form equals bit for
//! bit) and an MLP as [`crate::policy::MlpPolicy`] (equal to the library's
//! forward pass within 2e-6 relative), which is several times faster for
//! one observation at a time.

pub mod actor;
pub mod constant_product;
pub mod ddpg;
pub mod ddpg_config;
pub mod env;
pub mod gaussian;
pub mod ncap_actor;
pub mod nn;
pub mod normaliser;
pub mod ops;
pub mod ppo;
pub mod ppo_config;
pub mod replay;
pub mod returns;
pub mod test_protocol;

use std::sync::Arc;

pub use actor::MlpActorInput;
pub use ddpg_config::DdpgConfig;
pub use ppo_config::PpoConfig;
pub use test_protocol::TestProtocol;

use crate::episode::EpisodeError;
use crate::eval::{evaluate_on, EvalConfig};
use crate::mujoco::Model;
use crate::policy::AnyPolicy;
use crate::run::EVAL_SEED_BASE;
use crate::swimmer::Scenario;

/// A critic: an MLP from `inputs` through `hidden` (`activation`) to one
/// linear output, and its initial parameters, drawn from the run's
/// `seed` on the stream `stream` (PPO's value network and DDPG's Q
/// network differ only in their inputs).
pub fn critic(
    inputs: usize,
    hidden: &[usize],
    activation: crate::policy::Activation,
    seed: u64,
    stream: u64,
) -> (nn::MlpLayout, Vec<f32>) {
    let mut sizes = vec![inputs];
    sizes.extend_from_slice(hidden);
    sizes.push(1);
    let layout = nn::MlpLayout::new(sizes, activation, nn::Output::Linear);
    let params = layout.init(crate::run::derive_seed(seed, stream, 0));
    (layout, params)
}

/// Test returns of a deterministic policy.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalStats {
    /// Mean.
    pub mean: f64,
    /// Lowest.
    pub min: f64,
    /// Highest.
    pub max: f64,
}

/// The part of a training observation (the scenario's joint angles,
/// (navigate) `to_target`, body velocities, the time feature) the rollout
/// `policy` acts on: an MLP reads all of it, NCAP the joint angles and, navigating,
/// `to_target`, which follows them.
pub fn rollout_observation<'a>(
    policy: &AnyPolicy,
    observation: &'a [f64],
    scenario: Scenario,
) -> &'a [f64] {
    match policy {
        AnyPolicy::Ncap(p) => {
            let n = crate::policy::Policy::observation_kind(p).len(scenario);
            observation.get(..n).unwrap_or(observation)
        }
        _ => observation,
    }
}

/// Test `policy` on the fixed evaluation seeds (the same as ES's), episodes
/// in parallel; identical for any thread count.
pub fn evaluate_policy(
    model: &Arc<Model>,
    policy: &AnyPolicy,
    scenario: Scenario,
    episodes: usize,
    steps: usize,
    threads: usize,
) -> Result<EvalStats, EpisodeError> {
    let report = evaluate_on(
        model,
        policy,
        scenario,
        &EvalConfig {
            episodes,
            seed: EVAL_SEED_BASE,
            zero_state: false,
            steps,
            threads,
        },
    )?;
    Ok(EvalStats {
        mean: report.mean_return,
        min: report.returns.iter().copied().fold(f64::INFINITY, f64::min),
        max: report
            .returns
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max),
    })
}

/// What PPO's and DDPG's checkpoints must agree on beyond their own
/// counts: both optimisers fit their networks (`dims`) and carry the run's
/// learning rates (`lrs`), and the metrics rows (their `env_steps`) come in
/// step order, none past the checkpoint's `env_steps`. The error says what
/// disagrees.
pub(crate) fn check_checkpoint(
    optimisers: [(&crate::adam::Adam, usize, f64, &str); 2],
    metrics_steps: &[u64],
    env_steps: u64,
) -> Result<(), String> {
    for (adam, dim, lr, what) in optimisers {
        adam.check(dim, lr, 0.0)
            .map_err(|e| format!("the {what}'s optimiser: {e}"))?;
    }
    if metrics_steps.windows(2).any(|w| w[0] > w[1])
        || metrics_steps.last().is_some_and(|&s| s > env_steps)
    {
        return Err("metrics rows out of step order, or past the checkpoint".into());
    }
    Ok(())
}

/// A PPO or DDPG checkpoint's config from before the MLP actor's input was
/// a field (stop 23): an MLP actor then read normalised observations, so a
/// missing field of an MLP run means that. Other actors never read the
/// normaliser and keep today's default.
fn legacy_mlp_actor_input(config: &mut serde_json::Map<String, serde_json::Value>) {
    let mlp = config
        .get("policy")
        .and_then(|p| p.get("kind"))
        .and_then(|k| k.as_str())
        == Some("mlp");
    if mlp {
        config
            .entry("mlp_actor_input")
            .or_insert("normalised".into());
    }
}

/// The two learning curves of an RL run, from its metrics rows (`point`
/// gives a row's env steps, test return and training return): the test at
/// every row, and the training episodes' mean return where any finished.
pub(crate) fn test_and_training_curves<R>(
    rows: &[R],
    point: impl Fn(&R) -> (u64, f64, f64),
) -> Vec<(&'static str, Vec<(f64, f64)>)> {
    let points: Vec<(u64, f64, f64)> = rows.iter().map(point).collect();
    let test = points.iter().map(|&(s, t, _)| (s as f64, t)).collect();
    let train = points
        .iter()
        .filter(|(_, _, r)| r.is_finite())
        .map(|&(s, _, r)| (s as f64, r))
        .collect();
    vec![("test (deterministic)", test), ("training episodes", train)]
}
