//! How PPO and DDPG test their policy every epoch: the curve a run draws.
//!
//! * [`TestProtocol::Tonic`] is the reference's (SWIMMER.md §7): a test
//!   environment of its own, whose episodes continue one random stream
//!   from test to test (Tonic seeds it once, with `seed + 10000`), and the
//!   agent's `test_step` actions: PPO *samples* from its policy (σ 0.1
//!   around NCAP's action, the learned σ for an MLP), DDPG acts greedily.
//! * [`TestProtocol::Fixed`] is this project's earlier test: the mean action
//!   on the same fixed evaluation episodes every time (less noisy, and the
//!   protocol of every curve committed before the correction).
//!
//! Either way the test touches nothing of the training stream: its
//! episode starts and its action noise come from streams of their own,
//! indexed by the test's number and the episode within it, so the trained
//! weights are identical to the bit under both protocols, and a resumed run
//! continues the test stream where it stood. Each run's `final.json`
//! evaluation (deterministic, episode seeds 0–9, what the chip runs) does
//! not depend on the protocol either.

use std::sync::Arc;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::EvalStats;
use crate::episode::{episode_return, EpisodeError};
use crate::mujoco::Model;
use crate::policy::{AnyPolicy, ObservationKind, Policy, PolicyError};
use crate::run::derive_seed;
use crate::swimmer::{EpisodeStarts, Scenario, SwimTask};

/// Stream of the test environment's episode starts (Tonic's separately
/// seeded test environment; a stream of its own rather than `seed + 10000`,
/// so no run's test episodes are another seed's training episodes).
const TEST_EPISODE_STREAM: u64 = 0x5445_5354_4550_4953;
/// Stream of the sampled test actions' noise.
const TEST_NOISE_STREAM: u64 = 0x5445_5354_4e4f_4953;

/// Which test draws a run's curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TestProtocol {
    /// The reference's: a separate, continuing test stream; PPO samples,
    /// DDPG acts greedily.
    #[default]
    Tonic,
    /// The mean action on the fixed evaluation episodes.
    Fixed,
}

ncap_core::named!(TestProtocol, "test protocol", {
    Tonic => "tonic",
    Fixed => "fixed",
});
ncap_core::named_serde!(TestProtocol);

/// One test of a run: what [`test()`] needs besides the policy.
#[derive(Debug, Clone, Copy)]
pub struct TestSpec<'a> {
    /// The protocol.
    pub protocol: TestProtocol,
    /// The run's master seed.
    pub seed: u64,
    /// Which test this is (0 for the untrained policy's, then one per
    /// metrics row): its episodes follow those of the tests before it.
    pub index: u64,
    /// Episodes per test.
    pub episodes: usize,
    /// Control steps per episode.
    pub steps: usize,
    /// The task and body.
    pub scenario: Scenario,
    /// σ per joint of the sampled actions (PPO under `tonic`); `None` acts
    /// with the mean (DDPG, and every agent under `fixed`).
    pub sigma: Option<&'a [f32]>,
}

/// Test `policy` (the deterministic actor) under `spec`'s protocol,
/// episodes in parallel; identical for any thread count.
pub fn test(
    model: &Arc<Model>,
    policy: &AnyPolicy,
    spec: &TestSpec<'_>,
    threads: usize,
) -> Result<EvalStats, EpisodeError> {
    if spec.protocol == TestProtocol::Fixed {
        return super::evaluate_policy(
            model,
            policy,
            spec.scenario,
            spec.episodes,
            spec.steps,
            threads,
        );
    }
    let first = spec
        .index
        .checked_mul(spec.episodes as u64)
        .ok_or_else(|| {
            EpisodeError::Limit(format!("test {} overflows the episode count", spec.index))
        })?;
    let returns = crate::parallel::map_indexed(
        spec.episodes,
        threads,
        || -> Result<_, EpisodeError> {
            SwimTask::with_model(model, spec.scenario).map_err(EpisodeError::from)
        },
        |task, j| {
            let episode = first + j as u64;
            let start = EpisodeStarts::Stream {
                seed: spec.seed,
                stream: TEST_EPISODE_STREAM,
            }
            .start(episode);
            let mut actor = Sampled {
                policy: policy.clone(),
                sigma: spec.sigma,
                rng: ChaCha8Rng::seed_from_u64(derive_seed(spec.seed, TEST_NOISE_STREAM, episode)),
            };
            episode_return(task, &mut actor, start, spec.steps)
        },
    )?;
    Ok(EvalStats {
        mean: returns.iter().sum::<f64>() / returns.len().max(1) as f64,
        min: returns.iter().copied().fold(f64::INFINITY, f64::min),
        max: returns.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    })
}

/// The deterministic actor, with Gaussian noise of σ per joint added to
/// each action when `sigma` is given, composed in f32 exactly as PPO's
/// rollout composes its training actions (`mean + σ·z`).
struct Sampled<'a> {
    policy: AnyPolicy,
    sigma: Option<&'a [f32]>,
    rng: ChaCha8Rng,
}

impl Policy for Sampled<'_> {
    fn joints(&self) -> usize {
        self.policy.joints()
    }

    fn observation_kind(&self) -> ObservationKind {
        self.policy.observation_kind()
    }

    fn reset(&mut self) {
        self.policy.as_policy().reset();
    }

    fn act(&mut self, observation: &[f64], actions: &mut [f64]) -> Result<(), PolicyError> {
        self.policy.as_policy().act(observation, actions)?;
        if let Some(sigma) = self.sigma {
            for (a, &s) in actions.iter_mut().zip(sigma) {
                let z: f64 = rand::RngExt::sample(&mut self.rng, rand_distr::StandardNormal);
                *a = f64::from(*a as f32 + s * z as f32);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::NcapPolicy;

    fn spec(protocol: TestProtocol, index: u64, sigma: Option<&[f32]>) -> TestSpec<'_> {
        TestSpec {
            protocol,
            seed: 3,
            index,
            episodes: 2,
            steps: 200,
            scenario: Scenario::swim(5).unwrap(),
            sigma,
        }
    }

    /// Under `tonic` each test plays new episodes, the sampled actions
    /// differ from the mean's, the same spec gives the same numbers for
    /// any thread count; `fixed` replays the same episodes every time.
    #[test]
    fn tonic_continues_its_stream_and_samples() {
        let model = Scenario::swim(5).unwrap().model().unwrap();
        let policy = AnyPolicy::Ncap(NcapPolicy::swim(5).unwrap());
        let sigma = [0.1f32; 5];
        let run = |s: &TestSpec<'_>, threads| test(&model, &policy, s, threads).unwrap();
        let greedy0 = run(&spec(TestProtocol::Tonic, 0, None), 1);
        let greedy1 = run(&spec(TestProtocol::Tonic, 1, None), 1);
        assert_ne!(greedy0.mean, greedy1.mean, "a new test, new episodes");
        let sampled0 = run(&spec(TestProtocol::Tonic, 0, Some(&sigma)), 1);
        assert_ne!(sampled0.mean, greedy0.mean, "sampling changes the return");
        assert_eq!(
            sampled0,
            run(&spec(TestProtocol::Tonic, 0, Some(&sigma)), 2)
        );
        let fixed0 = run(&spec(TestProtocol::Fixed, 0, Some(&sigma)), 1);
        let fixed1 = run(&spec(TestProtocol::Fixed, 1, Some(&sigma)), 2);
        assert_eq!(fixed0, fixed1, "fixed: the same episodes, the mean action");
    }
}
